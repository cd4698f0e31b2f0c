"""covray against Cycles in the same Blender: a textured diffuse floor, a rough metal sphere,
an area light and a world colour, both engines converged enough for a statistical comparison
of the image mean and of block means (Cycles with Filter Glossy and clamps off, box filter).

Noise: each engine renders two seeds; the variance of an engine's two-seed block mean is
modelled as k * block mean, with k pooled from the seed differences over the block and its
eight neighbours (one difference per block is too noisy alone, and one k for the whole image
misjudges blocks of high-contrast texture or glossy highlights). With about 9 degrees of
freedom per engine, block z-scores are held to a Student-t quantile (Sidak-corrected over all
blocks and channels), not a normal one.
"""

import math
from pathlib import Path

import numpy as np

from conftest import read_exr_layers

BLOCK = 6
ALPHA = 1e-3


def _rgb(path):
    ch = read_exr_layers(Path(path))
    return np.stack([ch[c] for c in "RGB"], -1).astype(np.float64)


def _blocks(x):
    h, w, c = x.shape
    return (
        x[: h // BLOCK * BLOCK, : w // BLOCK * BLOCK]
        .reshape(h // BLOCK, BLOCK, w // BLOCK, BLOCK, c)
        .mean((1, 3))
    )


def _neighbourhood_sum(x):
    """Sum over each block's 3x3 neighbourhood (edges: the neighbours that exist)."""
    p = np.pad(x, ((1, 1), (1, 1), (0, 0)))
    h, w = x.shape[:2]
    return sum(p[i : i + h, j : j + w] for i in range(3) for j in range(3))


def _mean_and_var(images):
    """Two-seed block means and their variance (locally pooled variance model)."""
    b0, b1 = (_blocks(x) for x in images)
    mean = 0.5 * (b0 + b1)
    floor = 1e-6 * max(float(mean.max()), 1e-12)
    k = _neighbourhood_sum((b0 - b1) ** 2 / 4.0) / np.maximum(_neighbourhood_sum(mean), floor)
    return mean, k * np.maximum(mean, floor) + 1e-12, (images[0] + images[1]) / 2


DOF = 9  # pooled seed differences per engine and block


def _trapz(y, x):
    return float(np.sum((y[1:] + y[:-1]) * np.diff(x)) / 2.0)


def _t_tail(t, dof):
    """Two-sided tail probability of Student's t (numerical integral of the density)."""
    x = np.linspace(t, t + 400.0, 400001)
    c = math.gamma((dof + 1) / 2) / (math.sqrt(dof * math.pi) * math.gamma(dof / 2))
    return 2.0 * float(_trapz(c * (1 + x * x / dof) ** (-(dof + 1) / 2), x))


def _z_threshold(n):
    """Two-sided Student-t quantile for a Sidak-corrected family of n tests at ALPHA."""
    p = 1.0 - (1.0 - ALPHA) ** (1.0 / n)
    lo, hi = 0.0, 50.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if _t_tail(mid, DOF) > p:
            lo = mid
        else:
            hi = mid
    return hi


def _compare(cycles, covray):
    a, va, full_a = _mean_and_var(cycles)
    b, vb, full_b = _mean_and_var(covray)
    z = (a - b) / np.sqrt(va + vb)
    # The image means: the variance of a mean of blocks is the sum of the block variances / n^2.
    n = a.size
    z_mean = (a.mean() - b.mean()) / math.sqrt((va.sum() + vb.sum()) / n**2)
    return {
        "max_z": float(np.abs(z).max()),
        "threshold": _z_threshold(n),
        "z_mean": float(z_mean),
        "mean_ratio": float(full_b.mean() / full_a.mean()),
        "blocks": n,
    }


def _agrees(stats):
    return stats["max_z"] < stats["threshold"] and abs(stats["z_mean"]) < 4.0


def _agreeing(r, label):
    """The Cycles and covray images of a run (``render_both``'s files), asserted free of errors
    and equal block by block (``_agrees``); printed with ``label``."""
    assert r["errors"] == [], r["errors"]
    cycles = [_rgb(p) for p in r["files"]["cycles"]]
    covray = [_rgb(p) for p in r["files"]["covray"]]
    stats = _compare(cycles, covray)
    print(f"{label}, covray vs Cycles: {stats}")
    assert _agrees(stats), stats
    return cycles, covray


def test_matches_cycles_in_mean_and_block_means(run_blender):
    r = run_blender("cycles_compare", timeout=300.0, spp=512)
    assert r["errors"] == []
    cycles = [_rgb(p) for p in r["files"]["cycles"]]
    covray = [_rgb(p) for p in r["files"]["covray"]]
    stats = _compare(cycles, covray)
    print(f"covray vs Cycles: {stats}, seconds {r['seconds']}")
    assert _agrees(stats), stats
    assert abs(stats["mean_ratio"] - 1.0) < 0.02, stats
    # The comparison can fail: covray 3% too bright, or its metal sphere 10% brighter, is caught.
    assert not _agrees(_compare(cycles, [x * 1.03 for x in covray]))
    brighter = []
    for x in covray:
        y = x.copy()
        y[8:24, 18:34] *= 1.10
        brighter.append(y)
    assert not _agrees(_compare(cycles, brighter))


def test_orthographic_camera_matches_cycles(run_blender):
    """The same scene through an orthographic camera (Orthographic Scale 7, shifted): covray's
    image is Cycles' in every block."""
    r = run_blender("cycles_compare", timeout=300.0, spp=256, ortho_scale=7.0)
    assert not any("orthographic" in m or "ORTHO" in m for _, m in r["reports"]), r["reports"]
    cycles, covray = _agreeing(r, "orthographic")
    # The comparison can fail: covray's image one pixel to the side is caught.
    moved = [np.asarray(x)[:, 1:] for x in covray]
    assert not _agrees(_compare([np.asarray(x)[:, :-1] for x in cycles], moved))


def test_rotated_texture_mapping_matches_cycles(run_blender):
    """The floor's image through a Mapping rotated by 30 degrees (the texture then reads through
    the pattern graph, whose Mapping rotates): covray's image is Cycles' in every block."""
    r = run_blender("cycles_compare", timeout=300.0, spp=256, uv_rotation_deg=30.0, sphere=False)
    assert not any("rotation" in m for _, m in r["reports"]), r["reports"]
    cycles, _ = _agreeing(r, "rotated uv")
    # The comparison can fail: the unrotated floor is caught.
    plain = run_blender("cycles_compare", timeout=300.0, spp=16, sphere=False)
    assert not _agrees(_compare(cycles, [_rgb(p) for p in plain["files"]["covray"]]))


def test_udim_tiles_match_cycles(run_blender):
    """A UDIM image of four tiles on disk exports as a `udim` texture of those four tiles, and
    the floor spanning them renders as Cycles renders it, block for block."""
    r = run_blender("udim_vs_cycles", timeout=300.0, spp=64)
    assert r["textures"] == [{"type": "udim", "tiles": [1001, 1002, 1011, 1012]}], r["textures"]
    assert not any("UDIM" in w for w in r["warnings"]), r["warnings"]
    cycles, covray = _agreeing(r, "UDIM")
    # The comparison can fail: one tile's quarter stretched over the floor is caught.
    first = [np.repeat(np.repeat(x[x.shape[0] // 2 :, : x.shape[1] // 2], 2, 0), 2, 1) for x in covray]
    assert not _agrees(_compare(cycles, first))


def test_mesh_attributes_match_cycles(run_blender):
    """A Color Attribute painted per face corner (the render colour, read by a Color Attribute
    node) and a per-point vector attribute (read by an Attribute node by name) export as mesh
    attributes and render as Cycles renders them, block for block."""
    r = run_blender("bside_nodes:attributes_vs_cycles", timeout=300.0, spp=64)
    assert r["attributes"] == ["", "paint"], r["attributes"]
    assert not any("Attribute" in w for w in r["warnings"]), r["warnings"]
    cycles, covray = _agreeing(r, "attributes")
    # The comparison can fail: the painted faces read as grey are caught.
    grey = [np.full_like(x, x.mean()) for x in covray]
    assert not _agrees(_compare(cycles, grey))
