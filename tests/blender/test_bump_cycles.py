"""covray's Bump against Cycles': the shading normal of a plane under two stacked Bumps of noise
(the second inverted, at part strength, on the first's normal), under a Bump of an image read
through a rotated, scaled Mapping, or under a Bump of noise over a tangent-space Normal Map,
baked by Cycles in object space at texel centres, against covray's export of the same material
evaluated at the same points with
``covray.pattern.evaluate`` (a point evaluation, no footprint). Cycles differences the height
over a tenth of the texel's differential, covray over 10⁻⁴ units: both the gradient in the
limit, so the normals agree to a fraction of a degree (but where the differences straddle a
bilinear image's texel edges). Measured: noise median 0.15 deg, max 0.66 (tilts to 34 deg);
image median 0.03 deg, p99 1.5, max 2.3 (tilts to 10 deg); normal map and Bump median 0.03
deg, max 0.12 (tilts to 24 deg)."""

import numpy as np
import pytest

from covray.pattern import evaluate


@pytest.mark.parametrize("height", ["noise", "image", "normal_map"])
def test_bumps_match_cycles_baked_normals(run_blender, height):
    r = run_blender("bside_graph:bump_bake", timeout=300.0, height=height)
    assert not any("Bump" in line for line in r["reports"]), r["reports"]
    baked = np.asarray(r["normals"], dtype=np.float32)  # rows from v = 0
    n = baked.shape[0]
    name = {"noise": "Bumped", "image": "ImageBumped", "normal_map": "MappedBump"}[height]
    (mat,) = [m for m in r["materials"] if m["name"] == name]
    assert "normal" in mat, mat
    assert "normal_map" not in mat, mat
    t = (np.arange(n, dtype=np.float32) + 0.5) / n
    u, v = np.meshgrid(t, t)  # v varies along rows, as the baked image's
    uv = np.stack([u.ravel(), v.ravel()], axis=1)
    position = np.stack([2 * uv[:, 0] - 1, 2 * uv[:, 1] - 1, np.zeros(len(uv))], axis=1)
    k = len(uv)
    ours, var = evaluate(
        mat["nodes"],
        mat["normal"],
        uv=uv,
        position=position,
        normal=np.tile([0.0, 0.0, 1.0], (k, 1)),
        dpdu=np.tile([2.0, 0.0, 0.0], (k, 1)),
        dpdv=np.tile([0.0, 2.0, 0.0], (k, 1)),
        textures=r["textures"],
    )
    theirs = baked.reshape(-1, 3)
    theirs = theirs / np.linalg.norm(theirs, axis=1, keepdims=True)
    cos = np.clip(np.sum(ours * theirs, axis=1), -1.0, 1.0)
    angle = np.degrees(np.arccos(cos))
    tilt = np.degrees(np.arccos(np.clip(theirs[:, 2], -1.0, 1.0)))
    print(
        f"{height} bump normals vs Cycles: median {np.median(angle):.3f} deg, "
        f"p90 {np.percentile(angle, 90):.3f}, p99 {np.percentile(angle, 99):.3f}, max {angle.max():.3f}; "
        f"Cycles' tilt median {np.median(tilt):.1f} deg, max {tilt.max():.1f}"
    )
    assert np.median(tilt) > 5.0, "the bumps tilt the normal visibly"
    if height == "normal_map":
        # LEAN at a point: the bilinear blend of the texels' moments spreads a little.
        assert float(var.max()) < 0.01, var.max()
    else:
        assert np.all(var == 0.0), "a point evaluation hands the lobe no slope variance"
    assert np.median(angle) < 0.3, angle
    # A bilinear image's slope jumps at texel edges, and Cycles' difference over a tenth of the
    # texel's differential (a fifth of an image texel here) straddles them: degrees there.
    assert np.percentile(angle, 90 if height == "image" else 99) < 1.0, angle
    assert angle.max() < (3.0 if height == "image" else 1.0), angle
