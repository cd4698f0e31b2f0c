"""The engine in headless Blender: registration, a multi-layer EXR with every pass, progress
and batches, cancellation, and errors reaching the user."""

import itertools
from pathlib import Path

import numpy as np

from conftest import read_exr_layers

FOOTPRINT = ("footprint0", "footprint1", "footprint_texels", "filtered_depth")


def test_register_select_unregister(run_blender):
    r = run_blender("engine_registration")
    assert "COVRAY" in r["engines"]
    assert r["selected"] == "COVRAY"
    assert r["label"] == "covray"
    assert r["postprocess"] is True
    assert r["custom_nodes"] is False
    assert r["integrators"] == ["auto", "pt", "cpt", "bdpt", "cbdpt"]
    assert r["settings"]["samples"] >= 1
    assert "COVRAY_VIEW_LAYER_PT_passes" in r["panels"]
    assert r["output_panel_compat"]
    assert r["material_panel_compat"]
    after = r["after_unregister"]
    assert not after["has_settings"]
    assert "COVRAY" not in after["engines"]
    assert not after["can_select"]
    assert not after["output_panel_compat"]
    assert r["reregistered"]


def test_multilayer_exr_passes(run_blender):
    r = run_blender("render_passes")
    assert r["errors"] == []
    ch = read_exr_layers(Path(r["path"]))
    lay = "ViewLayer"
    for name, chans in [
        ("Combined", "RGBA"),
        ("Depth", "Z"),
        ("Normal", "XYZ"),
        ("Denoising Normal", "XYZ"),
        ("Denoising Albedo", "RGB"),
        ("footprint0", "XYZ"),
        ("footprint1", "XYZ"),
        ("footprint_texels", "XYZ"),
        ("filtered_depth", "X"),
    ]:
        for c in chans:
            key = f"{lay}.{name}.{c}"
            assert key in ch, f"{key} missing from {sorted(ch)}"
            assert np.all(np.isfinite(ch[key])), key
    rgb = np.stack([ch[f"{lay}.Combined.{c}"] for c in "RGB"], -1)
    assert rgb.shape == (36, 48, 3)
    assert 0.02 < rgb.mean() < 5.0
    assert rgb.min() >= 0.0
    assert np.allclose(ch[f"{lay}.Combined.A"], 1.0)
    # Depth: the camera sees the floor below the horizon at 2.5..~40 units; sky is "far".
    depth = ch[f"{lay}.Depth.Z"]
    hit = depth < 1e9
    assert hit.mean() > 0.4
    assert np.all((depth[hit] > 2.0) & (depth[hit] < 60.0))
    assert np.allclose(depth[~hit], 1e10)
    n = np.stack([ch[f"{lay}.Normal.{c}"] for c in "XYZ"], -1)
    length = np.linalg.norm(n, axis=-1)
    assert np.median(length[hit]) > 0.95
    # The floor's normal is +Z at the bottom rows (row 0 is the image top in OIIO).
    assert np.allclose(n[-1, :, 2], 1.0, atol=1e-3)
    assert np.array_equal(n, np.stack([ch[f"{lay}.Denoising Normal.{c}"] for c in "XYZ"], -1))
    albedo = np.stack([ch[f"{lay}.Denoising Albedo.{c}"] for c in "RGB"], -1)
    assert albedo.min() >= 0.0
    assert albedo.max() <= 1.0 + 1e-5
    assert albedo[-1].mean() > 0.1  # the textured floor
    # cpt's footprints: on the textured floor (bottom rows) the first-hit footprint is a
    # positive ellipse (major >= minor), and most paths filtered at least one lookup there.
    major, minor = ch[f"{lay}.footprint0.X"], ch[f"{lay}.footprint0.Y"]
    floor = hit & (np.arange(hit.shape[0])[:, None] >= hit.shape[0] - 6)
    assert np.all(major[floor] > 0.0), "no first-hit footprint on the floor"
    assert np.all(minor[floor] <= major[floor] * (1 + 1e-5) + 1e-9)
    # One pixel at 2.5..60 units with a ~40 degree field of view on 48 pixels spans about
    # 0.04..1 unit; the 1-sigma footprint is of that order (grazing stretches the major axis).
    assert 1e-3 < float(np.median(minor[floor])) < 1.0
    # The texel footprint grows towards the horizon: far floor rows read coarser mip levels
    # than the near ones.
    lod0 = ch[f"{lay}.footprint_texels.X"]
    on_floor = hit & (n[..., 2] > 0.999)
    rows = [int(i) for i in np.flatnonzero(on_floor.sum(axis=1) >= 4)]
    far, near = rows[0], rows[-1]
    assert np.median(lod0[far][on_floor[far]]) > np.median(lod0[near][on_floor[near]]) + 1.0
    # The 8-texel checker is coarser than the first-hit footprint at this resolution, so
    # lookups are filtered only after bounces (wide indirect footprints): a small positive mean.
    depth_f = ch[f"{lay}.filtered_depth.X"]
    assert depth_f.min() >= 0.0
    assert 0.0 < float(depth_f[hit].mean()) < 2.0
    outputs = r["node_outputs"]
    for name in ("Image", "Depth", "Normal", "Denoising Albedo", "footprint0", "filtered_depth"):
        assert name in outputs, outputs


def test_progress_batches_and_stats(run_blender):
    r = run_blender("progress")
    assert r["errors"] == []
    f = r["fractions"]
    assert len(f) >= 5
    assert all(b >= a - 1e-9 for a, b in itertools.pairwise(f)), "progress went backwards"
    assert f[-1] == 1.0
    b = r["batches"]
    assert b[0] == 1
    assert b[-1] == 96
    assert len(b) >= 3
    assert any("Sample" in s and "Remaining" in s for s in r["stats"])
    assert any("96/96 samples" in s for s in r["stats"])


def test_progressive_batches_give_the_one_shot_render(run_blender):
    """F12's batches are consecutive sample ranges of one sampler with footprints sized for the
    whole frame, merged by exact sums: the image equals one covray render of the same exported
    scene and seed (to f32 rounding), not an average of differently filtered estimates."""
    r = run_blender("progressive_one_shot")
    assert r["errors"] == []
    assert len(r["batches"]) >= 3, r["batches"]
    assert r["batches"][0] == 1
    assert r["batches"][-1] == 40
    f12 = read_exr_layers(Path(r["f12"]))
    rgb = np.stack([f12["R"], f12["G"], f12["B"]], axis=-1)
    one = np.load(r["one_shot"])[..., :3]
    assert rgb.shape == one.shape
    np.testing.assert_allclose(rgb, one, rtol=1e-5, atol=1e-6)


def test_cancel_returns_promptly_and_blender_stays_usable(run_blender):
    r = run_blender("cancel", timeout=60.0, after=1.0)
    assert r["errors"] == []
    assert r["render_seconds"] < 10.0
    assert r["cancel_to_return"] < 1.0, r
    print(f"cancel: render op returned {r['cancel_to_return']:.3f} s after the stop request")
    assert r["after_errors"] == []
    assert r["after_written"]


def test_errors_reach_the_user(run_blender):
    r = run_blender("errors")
    # cbdpt renders (it used to be refused with a message): no error for a supported choice.
    assert r["integrator"] == [], r["integrator"]
    assert len(r["texture"]) == 1
    assert "covray_missing.png" in r["texture"][0]
    assert "cannot be read" in r["texture"][0]
