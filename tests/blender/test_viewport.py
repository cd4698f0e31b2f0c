"""The Rendered viewport, headless: the camera a view's matrices give matches the exported
camera object (lens, sensor fits, shifts), real depsgraph updates are classified as the
viewport needs (navigation and camera edits rebuild nothing), and a viewport session finishes
on the one-shot render of each view. The gpu drawing is checked by hand (docs/blender.md)."""

from pathlib import Path

import numpy as np
import pytest


def test_the_view_camera_matches_the_exported_camera(run_blender):
    r = run_blender("bside_viewport:camera_mapping")
    for c in r["cases"]:
        np.testing.assert_allclose(c["got"], c["want"], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(c["got_matrix"], c["want_matrix"], atol=1e-5)
    o = r["ortho"]
    assert o["projection"] == "orthographic"
    assert o["ortho_size"] == pytest.approx(7.0, rel=1e-5)
    assert o["shift"][0] == pytest.approx(0.1, rel=1e-4)
    # A camera object keeps its clip range; a free orthographic view sees [-50, 50] around the
    # view point, so its camera moves back 50 and clips at 100.
    assert (o["near_clip"], o["far_clip"]) == (pytest.approx(0.5), pytest.approx(40.0))
    f = r["free_ortho"]
    assert (f["near_clip"], f["far_clip"]) == (0.0, pytest.approx(100.0))
    moved = np.array(f["placement"]["matrix"]).reshape(4, 4)[:3, 3]
    kept = np.array(o["placement"]["matrix"]).reshape(4, 4)[:3, 3]
    assert np.linalg.norm(moved - kept) == pytest.approx(50.0, rel=1e-5)


def test_depsgraph_updates_are_classified(run_blender):
    r = run_blender("bside_viewport:classify_updates")
    for edit in ("move a mesh", "light power", "hide a mesh", "show it again", "material colour"):
        assert "rebuild" in r[edit], (edit, r)
    for edit in ("move the camera", "change a lens", "select a mesh"):
        assert r[edit], (edit, "no update came")
        assert set(r[edit]) == {"nothing"}, (edit, r)


def test_a_viewport_session_ends_on_the_one_shot_render_of_each_view(run_blender):
    r = run_blender("bside_viewport:session")
    assert r["first_preview"]
    assert r["first_shape"] == [10, 16, 4]  # 1/4 of 64x40
    assert r["status_preview"].startswith("covray | Preview (")
    assert r["status_done"].startswith("covray | Done | Sample 8/8 | last rebuild ")
    assert r["status_none"] == "covray | Building scene"
    assert r["view_preview"]
    assert r["view_generation"] == 1
    assert r["rebuilt_generation"] == 2
    folder = Path(run_blender.out_dir)
    for k in (1, 2):
        im = np.load(folder / f"vp_im{k}.npy")
        ref = np.load(folder / f"vp_ref{k}.npy")
        np.testing.assert_allclose(im, ref, rtol=1e-5, atol=1e-6)
    buf = np.load(folder / "vp_buf.npy")
    assert buf.shape == (40, 64, 4)
    assert np.all(buf[..., 3] == 1.0)
    assert np.all(np.isfinite(buf))
