"""Progressive rendering of a scene that changes while it renders: viewports and scripts.

::

    session = covray.interactive.Session(scene, samples=64)
    session.set_view(camera={...})          # the camera moved: restarts, nothing is rebuilt
    image = session.wait_image(min_samples=16)
    session.close()

A background thread renders the current view in batches and publishes an image after each: a
first image of one sample at a reduced resolution (at least 1/``divider`` per side, less when
the last such image took longer than ``preview_seconds``; skipped when ``divider`` is 1), then the full
resolution as consecutive ranges of one frame's sample indices (the same sampler and seed,
footprints sized for ``samples``; the sums merge exactly), each batch sized to about
``batch_seconds``, until ``samples`` are done; then it waits. An edit (:meth:`set_view`,
:meth:`set_scene`) cancels the batch in flight (the render stops within one pixel's samples)
and starts over. The camera and film go through :meth:`covray.Scene.with_view`, which shares
everything built; anything else is a new scene from the caller (a re-export and build).

The finished image is the one-shot ``covray.render(scene, spp=samples, seed=seed)`` of the
current view, pixel for pixel. Every published image records the latency from the edit that
started its restart to its publication (``latency``), which is what a user feels;
``on_image``, if given, is called with each (from the render thread: a viewport asks for a
redraw there).
"""

from __future__ import annotations

import math
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Self

import numpy as np

import covray


def batch_size(left: int, rate: float | None, seconds: float, last: int) -> int:
    """Samples per pixel of the next progressive batch: one first (an image at once), then about
    `seconds` at `rate` (spp per second of the last batch), growing at most fourfold from `last`
    so that the first, overhead-bound speed estimates do not overshoot, and never past `left`."""
    if rate is None:
        return 1
    return int(max(1, min(left, rate * seconds, 4 * last)))


@dataclass(frozen=True)
class Image:
    """A published image: the ``beauty`` layer (float32, (H, W, 4), row 0 on top)."""

    pixels: np.ndarray
    samples: int
    preview: bool  # the reduced-resolution first image of a restart
    generation: int  # how many restarts came before it
    latency: float  # seconds from the edit that started this generation to this image
    version: int  # increases with every published image


class Session:
    """See the module notes. Thread-safe: edits may come from any thread."""

    def __init__(
        self,
        scene: Any,
        samples: int = 64,
        *,
        threads: int = 0,
        seed: int = 0,
        divider: int = 4,
        batch_seconds: float = 0.1,
        preview_seconds: float | None = 0.025,
        on_image: Callable[[Image], object] | None = None,
    ) -> None:
        if samples < 1:
            raise ValueError(f"samples={samples}: at least 1")
        if divider < 1:
            raise ValueError(f"divider={divider}: at least 1")
        self._samples, self._threads, self._seed = int(samples), int(threads), int(seed)
        self._divider, self._batch_seconds = int(divider), float(batch_seconds)
        self._on_image = on_image
        self._preview_seconds = preview_seconds
        self._preview_rate: float | None = None  # samples per second of the last preview
        self._cond = threading.Condition()
        self._scene = scene
        self._generation = 0
        self._edit_time = time.perf_counter()
        self._image: Image | None = None
        self._version = 0
        self._closed = False
        self._error: BaseException | None = None
        self._session: Any = None
        self._acc: Any = None  # the merged result of the current generation's batches
        self._acc_samples = 0
        self._thread = threading.Thread(target=self._run, name="covray-interactive", daemon=True)
        self._thread.start()

    # ---- edits ---------------------------------------------------------------------------

    def set_scene(self, scene: Any) -> None:
        """Replaces the scene (after a re-export) and starts over."""
        with self._cond:
            self._restart_locked(scene)

    def set_view(
        self,
        camera: dict[str, Any] | None = None,
        film: dict[str, Any] | None = None,
        *,
        resolution: tuple[int, int] | None = None,
    ) -> None:
        """A new camera and/or film over the same built scene; starts over. Raises
        `covray.SceneError` (and keeps the current view) when the view is invalid."""
        while True:
            with self._cond:
                scene = self._scene
            new = scene.with_view(camera, film, resolution=resolution)
            with self._cond:
                if self._scene is not scene:
                    continue  # a set_scene came in between: view the new scene
                self._restart_locked(new)
                return

    def set_samples(self, samples: int) -> None:
        """A new sample target; starts over (footprints are sized for the target, so batches
        of two targets are not parts of one frame)."""
        if samples < 1:
            raise ValueError(f"samples={samples}: at least 1")
        with self._cond:
            self._samples = int(samples)
            self._restart_locked(self._scene)

    def _restart_locked(self, scene: Any) -> None:
        """Starts a new generation on `scene` (the lock held): the batch in flight is cancelled
        and the render thread woken."""
        self._scene = scene
        self._generation += 1
        self._edit_time = time.perf_counter()
        if self._session is not None:
            self._session.cancel()
        self._cond.notify_all()

    # ---- reading ---------------------------------------------------------------------------

    @property
    def image(self) -> Image | None:
        """The latest published image (None before the first)."""
        with self._cond:
            return self._image

    def wait_image(
        self, *, after: int = 0, min_samples: int = 1, full: bool = True, timeout: float = 60.0
    ) -> Image:
        """Blocks until an image newer than version `after` of the current generation with at
        least `min_samples` (at full resolution unless `full` is False) is published; raises
        TimeoutError, or the render thread's error."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                if self._error is not None:
                    raise self._error
                im = self._image
                if (
                    im is not None
                    and im.version > after
                    and im.generation == self._generation
                    and im.samples >= min_samples
                    and (not full or not im.preview)
                ):
                    return im
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"no image with {min_samples} samples within {timeout} s")
                self._cond.wait(left)

    @property
    def error(self) -> BaseException | None:
        """What stopped the render thread, if anything did (then no image comes any more)."""
        with self._cond:
            return self._error

    @property
    def idle(self) -> bool:
        """True when the current view has all its samples."""
        with self._cond:
            return self._idle_locked()

    def close(self) -> None:
        """Stops the render thread (and the batch in flight)."""
        with self._cond:
            self._closed = True
            if self._session is not None:
                self._session.cancel()
            self._cond.notify_all()
        self._thread.join(timeout=30)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- the render thread ---------------------------------------------------------------------

    def _publish(self, pixels: np.ndarray, samples: int, preview: bool, generation: int) -> bool:
        with self._cond:
            if generation != self._generation:
                return False  # an edit came while this rendered: drop it
            self._version += 1
            im = Image(
                pixels, samples, preview, generation, time.perf_counter() - self._edit_time, self._version
            )
            self._image = im
            self._cond.notify_all()
        if self._on_image is not None:
            try:
                self._on_image(im)  # outside the lock: a viewport asks for a redraw here
            except Exception:
                traceback.print_exc()  # the caller's callback must not stop the render
        return True

    def _batch(self, scene: Any, spp: int, samples: tuple[int, int] | None, generation: int) -> Any:
        """One native batch; None when an edit cancelled it."""
        kw = {"samples": samples} if samples else {}
        session = covray.RenderSession(scene, spp=spp, threads=self._threads, seed=self._seed, **kw)
        with self._cond:
            self._session = session
            if generation != self._generation or self._closed:
                session.cancel()  # the edit came while the batch was starting
        try:
            result = session.wait()
        finally:
            with self._cond:
                self._session = None
        return None if result.stats["cancelled"] else result

    def _run(self) -> None:
        try:
            self._loop()
        except BaseException as e:  # reaches the caller through wait_image
            with self._cond:
                self._error = e
                self._cond.notify_all()

    def _loop(self) -> None:
        while True:
            with self._cond:
                while not self._closed and self._idle_locked():
                    self._cond.wait()
                if self._closed:
                    return
                scene, generation = self._scene, self._generation
                restarting = self._image is None or self._image.generation != generation
                acc, done = (None, 0) if restarting else (self._acc, self._acc_samples)
            if restarting and self._divider > 1:
                d = self._preview_divider(scene.width * scene.height)
                w, h = max(1, scene.width // d), max(1, scene.height // d)
                small = scene.with_view(resolution=(w, h))
                r = self._batch(small, 1, None, generation)
                if r is not None:
                    self._preview_rate = w * h / max(float(r.stats["seconds"]), 1e-4)
                if r is None or not self._publish(r.layers["beauty"], 1, True, generation):
                    continue
            rate: float | None = None
            last = 1
            while True:
                with self._cond:
                    target = self._samples
                    stale = generation != self._generation or self._closed
                if stale or done >= target:
                    break
                n = batch_size(target - done, rate, self._batch_seconds, last)
                r = self._batch(scene, target, (done, n), generation)
                if r is None:
                    break
                acc = r if acc is None else covray.RenderResult.merged([acc, r])
                done += n
                rate = n / max(float(r.stats["seconds"]), 1e-4)
                last = n
                with self._cond:
                    if generation != self._generation:
                        break
                    self._acc, self._acc_samples = acc, done
                if not self._publish(acc.layers["beauty"], done, False, generation):
                    break

    def _preview_divider(self, pixels: int) -> int:
        """The divider of the next preview: `divider`, or more so that one sample a pixel takes
        about `preview_seconds` at the last preview's speed (edits keep their latency on heavy
        scenes, as a viewport's start resolution does)."""
        d = self._divider
        if self._preview_seconds and self._preview_rate:
            budget = self._preview_rate * self._preview_seconds  # pixels affordable
            d = max(d, math.ceil(math.sqrt(pixels / max(budget, 1.0))))
        return min(d, 64)

    def _idle_locked(self) -> bool:
        im = self._image
        return (
            im is not None
            and im.generation == self._generation
            and not im.preview
            and im.samples >= self._samples
        )
