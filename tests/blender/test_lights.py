"""Lights with an extent from Blender: the sun's Angle, point and spot Radius (spheres), Soft
Falloff and camera ray visibility, as exported and as rendered against Cycles."""

import math

import numpy as np
from test_cycles import _agrees, _compare, _rgb


def test_sun_angle_radius_and_visibility_are_exported(run_blender):
    r = run_blender("light_extents_export")
    by_type: dict[str, list[dict]] = {}
    for light in r["lights"]:
        by_type.setdefault(light["type"], []).append(light)
    (sun,) = by_type["distant"]
    assert math.isclose(sun["angle_deg"], 10.0, rel_tol=1e-5)
    np.testing.assert_allclose(sun["irradiance"], [3.0] * 3, rtol=1e-6)  # strength, whatever the angle
    bulb, soft, _seen = by_type["point"]
    assert math.isclose(bulb["radius"], 0.3, rel_tol=1e-6)
    assert math.isclose(soft["radius"], 0.3, rel_tol=1e-6)
    np.testing.assert_allclose(bulb["intensity"], [100.0 / (4 * math.pi)] * 3, rtol=1e-5)
    (spot,) = by_type["spot"]
    assert math.isclose(spot["radius"], 0.2, rel_tol=1e-6)
    warnings = "\n".join(r["warnings"])
    assert soft.get("soft_falloff") is True, soft
    assert "soft_falloff" not in bulb, bulb
    assert "soft_falloff" not in spot, spot
    assert "Soft Falloff" not in warnings, warnings
    camera_on = [w for w in r["warnings"] if "Camera is on" in w]
    assert len(camera_on) == 1, warnings
    assert "'Seen'" in camera_on[0], warnings
    camera_off = [w for w in r["warnings"] if "Camera is off" in w]
    # Blender's default (camera visibility off): covray shows the sun disk and the area light.
    assert len(camera_off) == 1, warnings
    assert "'Sun'" in camera_off[0], warnings
    assert "'Area'" in camera_off[0], warnings
    assert "'Bulb'" not in "".join(camera_off + camera_on)


def test_sun_angle_and_sphere_lights_match_cycles(run_blender):
    r = run_blender("extended_lights_vs_cycles", timeout=300.0, spp=256)
    assert r["errors"] == []
    cycles = [_rgb(p) for p in r["files"]["cycles"]]
    covray = [_rgb(p) for p in r["files"]["covray"]]
    stats = _compare(cycles, covray)
    print(f"covray vs Cycles, extended lights: {stats}")
    assert _agrees(stats), stats
    assert abs(stats["mean_ratio"] - 1.0) < 0.02, stats
    # Neither engine draws the small sphere light in view (camera visibility off): its pixels
    # are as dark as the floor around them, in both.
    x, y = (int(v) for v in r["in_view_px"])
    for img in (cycles[0], covray[0]):
        spot = img[y - 1 : y + 2, x - 1 : x + 2].mean()
        ring = np.concatenate([img[y - 5 : y + 6, x - 5].ravel(), img[y - 5 : y + 6, x + 5].ravel()]).mean()
        assert spot < 3.0 * ring, (spot, ring)
    # The comparison can fail: covray 3% too bright, or with a delta sun (hard shadows), is caught.
    assert not _agrees(_compare(cycles, [x * 1.03 for x in covray]))
    delta = _compare(cycles, [_rgb(p) for p in r["files"]["covray_delta_sun"]])
    print(f"covray with a delta sun vs Cycles: {delta}")
    assert not _agrees(delta), delta
    sphere = _compare(cycles, [_rgb(p) for p in r["files"]["covray_sphere"]])
    print(f"covray with the Soft Falloff light as a sphere vs Cycles: {sphere}")
    assert not _agrees(sphere), sphere
