"""Normal maps, displacement and tangents through the Blender export: the SceneDesc fields, a
render that responds to the map in the expected direction, the depth moved by a displacement,
and covray's build-time tangents against Blender's MikkTSpace (renders that must agree within
noise, with a control that a wrong tangent frame is caught)."""

import math
from pathlib import Path

import numpy as np
import pytest

from conftest import read_exr_layers


def test_normal_map_and_displacement_export(run_blender):
    r = run_blender("surface_maps_export")
    mats, text = r["materials"], "\n".join(r["report"])
    nm = mats["NM"]["normal_map"]
    assert math.isclose(nm["strength"], 0.7, rel_tol=1e-6)
    assert not nm.get("flip_y", False)  # Blender's maps are OpenGL (green = +B)
    assert nm["tex_filter"] == "ewa"
    assert nm["tex_color_space"] == "raw"  # Non-Color: data
    want = np.round((np.array([math.sin(math.radians(20)), 0.0, math.cos(math.radians(20))]) + 1) * 127.5)
    np.testing.assert_allclose(nm["first_texel"], want / 255.0, atol=1e-6)
    assert "normal_map" not in mats["Disp"]
    d = mats["Disp"]["displacement"]
    assert math.isclose(d["midlevel"], 0.3, rel_tol=1e-6)
    assert math.isclose(d["scale"], 0.2, rel_tol=1e-6)
    assert d["tex_color_space"] == "raw"
    np.testing.assert_allclose(d["first_texel"], 0.8, atol=1e-6)
    # The sRGB normal image still maps (read as data) and is reported.
    assert "normal_map" in mats["SRGB"]
    assert "image 'srgb_img'" in text
    assert "should be Non-Color" in text
    # A Bump without a height tilts nothing: the Normal Map under it is kept.
    assert "normal_map" in mats["Bumpy"]
    assert "normal" not in mats["Bumpy"]
    # Tangents only on meshes whose material reads a normal map.
    assert r["tangents"] == {"Q_NM": True, "Q_SRGB": True, "Q_Disp": False, "Q_Bumpy": True, "Plain": False}
    assert "not supported yet" not in text


def test_normal_map_tilted_toward_the_sun_brightens_a_metal_plane(run_blender):
    r = run_blender("normal_map_render")
    for k in ("flat", "toward", "away"):
        assert r[k]["has_normal_map"], k
        assert r[k]["has_tangents"], k
    flat, toward, away = (r[k]["radiance"] for k in ("flat", "toward", "away"))
    # Normals 25 degrees toward +X lie 5 degrees from the half vector of the camera (up) and the
    # sun (30 degrees above +X): the highlight; 25 degrees toward -X: 55 degrees away from it.
    assert toward > 10.0 * flat, (flat, toward)
    assert away < 0.8 * flat, (flat, away)
    assert r["engine"]["errors"] == []
    ch = read_exr_layers(Path(r["engine"]["path"]))
    engine = float(np.mean([ch[c] for c in "RGB"]))
    assert engine == pytest.approx(toward, rel=0.05)  # the engine renders what was exported


def test_displacement_moves_the_depth_by_the_height(run_blender):
    r = run_blender("displacement_depth")
    d = r["displacement"]
    assert (d["midlevel"], d["scale"]) == (pytest.approx(0.3), pytest.approx(0.2))
    assert r["depth"] == pytest.approx(2.0 - (0.8 - 0.3) * 0.2, abs=2e-4)
    assert r["depth_bump"] == pytest.approx(2.0, abs=2e-4)  # method Bump: not displaced
    assert any("method Both" in line for line in r["report"])
    assert any("method BUMP" in line for line in r["report_bump"])


def _mean_abs(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).mean())


@pytest.mark.parametrize("shape", ["sphere", "mirrored_plane"])
def test_build_time_tangents_match_blender_mikktspace(run_blender, shape):
    r = run_blender("tangent_crosscheck", shape=shape)
    img = dict(np.load(r["path"]))
    # Noise: the same tangents, two seeds.
    noise = max(_mean_abs(img["blender1"], img["blender2"]), _mean_abs(img["covray1"], img["covray2"]))
    scale = float(img["blender1"].mean())
    assert noise > 0.0
    # Blender's tangents against covray's, at different seeds: no more than noise.
    cross = 0.5 * (_mean_abs(img["blender1"], img["covray2"]) + _mean_abs(img["blender2"], img["covray1"]))
    assert cross < 1.15 * noise, (cross, noise, scale)
    # Same seed: the images agree far below the noise level (samples take the same paths).
    assert _mean_abs(img["blender1"], img["covray1"]) < 0.25 * noise
    # Control: a tangent frame turned by 90 degrees is far outside the noise.
    turned = 0.5 * (_mean_abs(img["blender1"], img["turned2"]) + _mean_abs(img["blender2"], img["turned1"]))
    assert turned > 2.0 * noise, (turned, noise)
    if shape == "mirrored_plane":
        assert r["w_signs"] == [-1.0, 1.0]  # the mirrored island's bitangent sign is exported
