"""Blender's own startup file with a procedural material (Noise -> Math -> Color Ramp -> the
cube's Diffuse colour, the Noise on Blender's default Generated coordinates): covray renders the
pattern Cycles renders, in the image mean and in block means, with the statistics of
test_cycles.py (two seeds per engine, Student-t block z-scores).

Its variants add a Bump of a second Noise on the Diffuse's Normal, with and without a
Subdivision Surface modifier on the cube. Those are judged pixel-block by pixel-block on the
cube (2 x 2 blocks, relative RMS against Cycles), not by z-scores: two known, small
differences would fail a test that detects 0.03% of the image mean. Cycles differences the
height over a tenth of a pixel (covray takes the gradient), which smooths the finest octaves a
little; and Cycles shades a diffuse lobe whose bumped normal faces away from the camera, where
covray (as pbrt and Mitsuba) returns black. Measured: relative RMS 0.004 (cube) and 0.009
(subdivided) against 0.054 and 0.079 for covray without the Bump; image means within 0.04%."""

import numpy as np
import pytest
from test_cycles import _agrees, _compare, _rgb


def test_startup_cube_with_noise_and_ramp_matches_cycles(run_blender):
    r = run_blender("bside_graph:startup_procedural", timeout=600.0, spp=256)
    assert r["errors"] == [], r["errors"]
    reports = "\n".join(m for _, m in r["reports"])
    for unsupported in ("ShaderNodeValToRGB", "ShaderNodeTexNoise", "ShaderNodeMath"):
        assert unsupported not in reports, reports
    cycles = [_rgb(p) for p in r["files"]["cycles"]]
    covray = [_rgb(p) for p in r["files"]["covray"]]
    stats = _compare(cycles, covray)
    print(f"startup procedural, covray vs Cycles: {stats}")
    assert abs(stats["mean_ratio"] - 1.0) < 0.03, stats
    assert _agrees(stats), stats
    # The comparison can fail: the same images 3% brighter are caught.
    assert not _agrees(_compare(cycles, [x * 1.03 for x in covray]))


def _blocks(x):
    """Means of 2 x 2 pixel blocks of the channel mean."""
    h, w = x.shape[0] // 2 * 2, x.shape[1] // 2 * 2
    return x[:h, :w].mean(axis=2).reshape(h // 2, 2, w // 2, 2).mean(axis=(1, 3))


@pytest.mark.parametrize("subdivide", [False, True])
def test_startup_cube_with_a_bump_matches_cycles(run_blender, subdivide):
    r = run_blender("bside_graph:startup_procedural", timeout=600.0, spp=256, bump=True, subdivide=subdivide)
    assert r["errors"] == [], r["errors"]
    reports = "\n".join(m for _, m in r["reports"])
    for unsupported in ("ShaderNodeBump", "ShaderNodeTexNoise", "not supported"):
        assert unsupported not in reports, reports
    # Before Blender 4.4 Cycles differences the height over a whole pixel (reported): softer.
    whole_pixel = "over a whole pixel" in reports
    image = {k: np.mean([_rgb(p) for p in files], axis=0) for k, files in r["files"].items()}
    cycles, covray, flat = (_blocks(image[k]) for k in ("cycles", "covray", "covray_flat"))
    background = cycles[0, 0]  # the world, uniform grey
    cube = np.abs(cycles - background) > 0.02 * background
    assert cube.sum() > 30, cube.sum()

    def rel(x):
        return float(np.sqrt(np.mean(((x - cycles) / cycles)[cube] ** 2)))

    ratio = image["covray"].mean() / image["cycles"].mean()
    print(f"bumped startup (subdivided {subdivide}): rel RMS {rel(covray):.4f}, no bump {rel(flat):.4f}")
    assert abs(ratio - 1.0) < 0.005, ratio
    # The comparison can fail: covray without the Bump is caught.
    assert rel(flat) > 0.04, rel(flat)
    if whole_pixel:  # measured on 4.2: 0.057 (cube) against 0.064 without the Bump
        assert rel(covray) < rel(flat), (rel(covray), rel(flat))
        return
    assert rel(covray) < 0.02, rel(covray)
