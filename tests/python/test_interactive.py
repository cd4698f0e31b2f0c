"""covray.interactive.Session: progressive rendering that restarts on edits. Its finished image
is the one-shot render of the current view (the reference: covray.render of a scene built from
scratch with that view, the same sampler and seed), a first reduced-resolution image comes
first, edits in quick succession end on the last one, and closing stops a long render."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import covray
from covray import interactive
from test_view import MOVED, demo


def one_shot(desc: dict, spp: int, seed: int) -> np.ndarray:
    return covray.render(covray.Scene.from_dict(desc), spp=spp, seed=seed, threads=2).layers["beauty"]


def test_the_finished_image_is_the_one_shot_render_and_an_edit_restarts():
    d = demo(64, 36)
    seen: list[interactive.Image] = []
    with interactive.Session(
        covray.Scene.from_dict(d), samples=12, seed=3, threads=2, batch_seconds=0.01, on_image=seen.append
    ) as s:
        im = s.wait_image(min_samples=12)
        np.testing.assert_allclose(im.pixels, one_shot(d, 12, 3), rtol=1e-6, atol=1e-7)
        assert s.idle
        assert seen[0].preview
        assert seen[0].pixels.shape == (9, 16, 4)  # 1/4 resolution, one sample
        assert seen[0].samples == 1
        assert [x.samples for x in seen[1:]] == sorted(x.samples for x in seen[1:])
        assert len(seen) >= 3  # batches were published on the way
        before = im.version
        s.set_view(camera=MOVED)
        im = s.wait_image(after=before, min_samples=12)
        assert im.generation == 1
        np.testing.assert_allclose(im.pixels, one_shot({**d, "camera": MOVED}, 12, 3), rtol=1e-6, atol=1e-7)
        assert 0.0 < im.latency < 30.0
        firsts = [x for x in seen if x.generation == 1]
        assert firsts[0].preview


def test_edits_in_quick_succession_end_on_the_last_view():
    d = demo(48, 27)
    with interactive.Session(covray.Scene.from_dict(d), samples=6, seed=1, threads=2) as s:
        cams = []
        for k in range(6):
            cam = {**MOVED, "fov_deg": 30.0 + 5.0 * k}
            cams.append(cam)
            s.set_view(camera=cam)
        im = s.wait_image(min_samples=6)
        assert im.generation == 6
        np.testing.assert_allclose(im.pixels, one_shot({**d, "camera": cams[-1]}, 6, 1), rtol=1e-6, atol=1e-7)


def test_a_bad_view_is_refused_and_the_session_goes_on():
    d = demo(32, 18)
    with interactive.Session(covray.Scene.from_dict(d), samples=4, threads=2) as s:
        with pytest.raises(covray.SceneError, match="fov_deg"):
            s.set_view(camera={**MOVED, "fov_deg": 0.0})
        im = s.wait_image(min_samples=4)
        assert im.generation == 0


def test_close_stops_a_long_render_promptly():
    s = interactive.Session(covray.Scene.from_dict(demo(96, 54)), samples=100000, threads=2, divider=1)
    s.wait_image(min_samples=1)
    t0 = time.perf_counter()
    s.close()
    assert time.perf_counter() - t0 < 5.0
    assert not any(t.name == "covray-interactive" and t.is_alive() for t in threading.enumerate())
