"""The GIL is released while covray works; sessions poll, cancel and wait."""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest

import covray
from conftest import grid_mesh, heavy_scene, top_down_scene


@pytest.fixture(scope="module")
def heavy() -> covray.Scene:
    return covray.Scene.from_dict(heavy_scene(spp=1024))


class Counter(threading.Thread):
    """Counts as fast as it can while it holds the GIL."""

    def __init__(self) -> None:
        super().__init__(daemon=True)
        self.count = 0
        self.stop = threading.Event()

    def run(self) -> None:
        while not self.stop.is_set():
            self.count += 1


def test_render_releases_the_gil():
    scene = covray.Scene.from_dict(heavy_scene(spp=64))
    counter = Counter()
    counter.start()
    try:
        time.sleep(0.05)
        before = counter.count
        r = covray.render(scene, threads=1)
        during = counter.count - before
    finally:
        counter.stop.set()
        counter.join()
    assert r.stats["seconds"] > 0.2, "the render should take long enough to measure"
    # Python counts millions per second; a render holding the GIL would leave it near zero.
    assert during > 10_000, during


def test_scene_build_releases_the_gil():
    d = top_down_scene()
    positions, indices = grid_mesh(300)
    d["materials"].append({"name": "m", "bsdf": {"type": "diffuse", "reflectance": 0.5}})
    d["meshes"].append({"name": "grid", "positions": positions, "indices": indices})
    d["instances"].append({"mesh": "grid", "materials": ["m"]})
    counter = Counter()
    counter.start()
    try:
        time.sleep(0.05)
        before = counter.count
        scene = covray.Scene.from_dict(d)
        during = counter.count - before
    finally:
        counter.stop.set()
        counter.join()
    assert scene.stats["unique_triangles"] == 2 * 300 * 300
    assert scene.stats["build_seconds"] > 0.01
    assert during > 10_000, during


def test_ctrl_c_cancels_a_render(heavy):
    # Real SIGINTs to the process from 0.2 s on, every 0.1 s until the render has returned;
    # the first one raises KeyboardInterrupt, later ones are absorbed. (One interrupt_main()
    # from a timer thread was once not seen in a full CI run; repeating the signal keeps the
    # test about the render's signal checks, not about one delivery.)
    raised = threading.Event()
    done = threading.Event()

    def handler(signum, frame):
        if not raised.is_set():
            raised.set()
            raise KeyboardInterrupt

    def pester():
        time.sleep(0.2)
        while not done.is_set():
            os.kill(os.getpid(), signal.SIGINT)
            done.wait(0.1)

    old = signal.signal(signal.SIGINT, handler)
    t = threading.Thread(target=pester, daemon=True)
    t0 = time.perf_counter()
    t.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            covray.render(heavy)
        elapsed = time.perf_counter() - t0
    finally:
        done.set()
        t.join()
        signal.signal(signal.SIGINT, old)
    assert elapsed < 2.0, elapsed


def test_session_polls_while_python_runs_and_cancel_returns_within_a_second(heavy):
    session = covray.RenderSession(heavy, threads=2)
    assert not session.done
    # Python keeps running while the render does.
    t0 = time.perf_counter()
    spins = 0
    while session.poll() == 0.0 and time.perf_counter() - t0 < 10:
        spins += 1
    assert 0.0 < session.poll() < 1.0
    assert spins > 0
    t1 = time.perf_counter()
    session.cancel()
    result = session.wait()
    assert time.perf_counter() - t1 < 1.0
    assert session.done
    assert result.stats["cancelled"] is True
    assert result.stats["samples"] < 128 * 128 * 1024
    assert session.wait() is result  # waiting again gives the same result
    assert "cancelled" in repr(result)


def test_wait_with_timeout_raises_and_the_render_goes_on(heavy):
    session = covray.RenderSession(heavy)
    with pytest.raises(TimeoutError):
        session.wait(timeout=0.05)
    assert not session.done
    session.cancel()
    assert session.wait(timeout=5).stats["cancelled"]


def test_an_error_in_the_progress_callback_cancels_the_render(heavy):
    class Stop(Exception):
        pass

    def progress(fraction: float) -> None:
        raise Stop

    t0 = time.perf_counter()
    with pytest.raises(Stop):
        covray.render(heavy, progress=progress)
    assert time.perf_counter() - t0 < 2.0


def test_one_scene_renders_on_several_python_threads_at_once():
    # A scene is shared by concurrent renders on several Python threads.
    scene = covray.Scene.from_dict(heavy_scene(spp=4))
    results: list[covray.RenderResult] = []
    threads = [
        threading.Thread(target=lambda: results.append(covray.render(scene, seed=1))) for _ in range(3)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(results) == 3
    assert all((r.layers["beauty"] == results[0].layers["beauty"]).all() for r in results)
