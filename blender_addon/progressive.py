"""Progressive rendering in short native batches, independent of Blender.

A frame of ``total`` samples per pixel is rendered as consecutive ranges of its sample indices,
each a :class:`covray.RenderSession` of ``samples=(first, count)``: one sampler and one seed for
the whole frame, footprints sized for its ``total`` samples, and the batches' sums merged
exactly (``covray.RenderResult.merged``). So the finished frame is the one-shot render of the
same seed, as ``covray render`` gives it, whatever the batch sizes. The first batch is one sample
(a first image at once); later ones are sized to last about ``batch_seconds`` at the measured
speed. Between batches the caller sees the image so far; while a batch runs the caller is polled
for cancellation several times a second, and a cancelled batch is dropped (the image keeps the
finished batches: the first samples of the frame, a valid image of fewer samples).

The GIL is free while a batch renders: the session runs on a native thread and this loop only
sleeps and polls.
"""

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

POLL_SECONDS = 0.05
BATCH_SECONDS = 1.0


@dataclass
class Accumulator:
    """The finished batches of one frame: their merged result (sums kept) and sample count."""

    samples: int = 0
    result: Any = None

    def add(self, covray: Any, result: Any, spp: int) -> None:
        self.result = result if self.result is None else covray.RenderResult.merged([self.result, result])
        self.samples += spp

    def mean(self, name: str) -> np.ndarray | None:
        """The named layer of the image so far (None before the first batch, or if the integrator
        makes no such layer)."""
        if self.result is None:
            return None
        return self.result.layers.get(name)

    def names(self) -> list[str]:
        return [] if self.result is None else list(self.result.layers)


@dataclass
class Progress:
    """What the caller is told while rendering."""

    samples_done: int
    samples_total: int
    fraction: float
    elapsed: float

    @property
    def remaining(self) -> float | None:
        """Estimated seconds left, once something is done."""
        if self.fraction <= 0.0:
            return None
        return self.elapsed * (1.0 - self.fraction) / self.fraction


@dataclass
class Outcome:
    accumulator: Accumulator
    cancelled: bool
    seconds: float
    batches: int
    stats: dict[str, Any] = field(default_factory=dict)


def render_progressive(
    covray: Any,
    scene: Any,
    total: int,
    seed: int = 0,
    threads: int = 0,
    should_stop: Callable[[], bool] = lambda: False,
    on_progress: Callable[[Progress], None] = lambda p: None,
    on_batch: Callable[[Accumulator, Progress], None] = lambda a, p: None,
    batch_seconds: float = BATCH_SECONDS,
    poll_seconds: float = POLL_SECONDS,
) -> Outcome:
    """Renders ``total`` spp of ``scene`` in batches; see the module docstring.

    ``covray`` is the imported package (passed in so this module imports without it).
    Raises whatever the core raises (``covray.RenderError``, ...); a cancelled render returns
    normally with ``cancelled`` set.
    """
    acc = Accumulator()
    t0 = time.perf_counter()
    rate = None  # samples per pixel per second, measured on finished batches
    last = 1
    stats: dict[str, Any] = {"rejected": 0, "samples": 0}
    batches = 0

    def progress(extra: float) -> Progress:
        done = acc.samples + extra
        return Progress(acc.samples, total, min(done / total, 1.0), time.perf_counter() - t0)

    from covray.interactive import batch_size  # the viewport's sizing, one rule for both

    while acc.samples < total:
        n = batch_size(total - acc.samples, rate, batch_seconds, last)
        session = covray.RenderSession(scene, spp=total, threads=threads, seed=seed, samples=(acc.samples, n))
        while not session.done:
            if should_stop():
                session.cancel()
                session.wait()
                return Outcome(acc, True, time.perf_counter() - t0, batches, stats)
            on_progress(progress(n * session.poll()))
            time.sleep(poll_seconds)
        result = session.wait()
        if result.stats["cancelled"]:  # cancelled from elsewhere: keep what is finished
            return Outcome(acc, True, time.perf_counter() - t0, batches, stats)
        acc.add(covray, result, n)
        batches += 1
        for k in ("rejected", "samples"):
            stats[k] += int(result.stats.get(k, 0))
        seconds = max(float(result.stats["seconds"]), 1e-3)
        rate = n / seconds
        last = n
        p = progress(0)
        on_progress(p)
        on_batch(acc, p)
    return Outcome(acc, False, time.perf_counter() - t0, batches, stats)
