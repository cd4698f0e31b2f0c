"""Blender's own startup file with a procedural material (Noise -> Math -> Color Ramp -> the
cube's Diffuse colour, the Noise on Blender's default Generated coordinates): covray renders the
pattern Cycles renders, in the image mean and in block means, with the statistics of
test_cycles.py (two seeds per engine, Student-t block z-scores)."""

from test_cycles import _agrees, _compare, _rgb


def test_startup_cube_with_noise_and_ramp_matches_cycles(run_blender):
    r = run_blender("startup_procedural", timeout=600.0, spp=256)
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
