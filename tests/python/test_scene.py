"""Scene construction: dicts with numpy arrays, JSON text, files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import covray
from conftest import quad, top_down_scene

REPO = Path(__file__).resolve().parents[2]


def one_triangle_dict(**mesh: object) -> dict:
    d = top_down_scene()
    d["materials"].append({"name": "m", "bsdf": {"type": "diffuse", "reflectance": 0.5}})
    d["meshes"].append({"name": "tri", **mesh})
    d["instances"].append({"mesh": "tri", "materials": ["m"]})
    d["world"] = {"type": "constant", "radiance": [1, 1, 1]}
    return d


def test_dict_with_numpy_arrays_builds_and_renders(plane_dict):
    p, i = quad(1000.0)
    plane_dict["meshes"][0].update(
        positions=p,
        indices=i,
        normals=np.tile(np.float32([0, 0, 1]), (4, 1)),
        uvs=np.float32([[0, 0], [1, 0], [1, 1], [0, 1]]),
        tangents=np.tile(np.float32([1, 0, 0, 1]), (4, 1)),
    )
    scene = covray.Scene.from_dict(plane_dict)
    assert (scene.width, scene.height, scene.spp) == (32, 24, 16)
    assert scene.stats["unique_triangles"] == 2
    assert scene.stats["lights"] == 1
    assert scene.warnings == []
    result = covray.render(scene, spp=4)
    assert result.layers["beauty"].shape == (24, 32, 4)
    assert np.all(result.layers["beauty"][..., 3] == 1.0)


@pytest.mark.parametrize(
    ("positions", "indices"),
    [
        (np.float64([0, 0, 0, 1, 0, 0, 0, 1, 0]), np.int64([0, 1, 2])),  # converted by numpy
        (np.asfortranarray(np.float32([[0, 0, 0], [1, 0, 0], [0, 1, 0]])), np.uint32([[0, 1, 2]])),
        (np.float32([[0, 0, 0, 9], [1, 0, 0, 9], [0, 1, 0, 9]])[:, :3], np.uint16([0, 1, 2])),  # strided
        ([0, 0, 0, 1, 0, 0, 0, 1, 0], (0, 1, 2)),  # plain sequences
    ],
)
def test_array_dtypes_and_layouts_are_read_flat_in_c_order(positions, indices):
    reference = one_triangle_dict(
        positions=np.float32([0, 0, 0, 1, 0, 0, 0, 1, 0]), indices=np.uint32([0, 1, 2])
    )
    scene = covray.Scene.from_dict(one_triangle_dict(positions=positions, indices=indices))
    assert scene.stats["unique_triangles"] == 1
    assert scene.warnings == []
    want = covray.render(covray.Scene.from_dict(reference), spp=2).layers["beauty"]
    got = covray.render(scene, spp=2).layers["beauty"]
    assert want[..., 3].sum() > 10  # the triangle is in view
    np.testing.assert_array_equal(got, want)


def test_numpy_values_outside_meshes_are_flattened():
    d = one_triangle_dict(positions=np.float32([0, 0, 0, 1, 0, 0, 0, 1, 0]), indices=np.uint32([0, 1, 2]))
    m = np.eye(4)
    m[:3, 3] = [0.1, 0.2, 0.0]
    d["instances"][0]["world_from_object"] = m  # a 4x4 array stands for its 16 entries
    d["film"]["width"] = np.int64(16)  # a numpy scalar
    d["camera"]["fov_deg"] = np.float32(30.0)
    scene = covray.Scene.from_dict(d)
    assert scene.width == 16


def test_inline_texture_data_may_be_an_array():
    d = one_triangle_dict(
        positions=np.float32([0, 0, 0, 1, 0, 0, 0, 1, 0]),
        indices=np.uint32([0, 1, 2]),
        uvs=np.float32([0, 0, 1, 0, 0, 1]),
    )
    texels = np.random.default_rng(1).random((4, 8, 3), dtype=np.float32)
    d["textures"] = [
        {
            "type": "image",
            "name": "t",
            "source": {"inline": {"width": 8, "height": 4, "channels": 3, "data": texels}},
            "color_space": "linear",
        }
    ]
    d["materials"][0]["bsdf"]["reflectance"] = {"texture": "t"}
    scene = covray.Scene.from_dict(d)
    assert scene.stats["textures_loaded"] == 1


def test_from_json_and_load_scene_agree(tmp_path, plane_dict):
    def jsonable(o):
        return o.ravel().tolist() if isinstance(o, np.ndarray) else o

    text = json.dumps(plane_dict, default=jsonable)
    a = covray.Scene.from_json(text)
    f = tmp_path / "plane.json"
    f.write_text(text)
    b = covray.load_scene(f)  # os.PathLike
    c = covray.Scene.load(str(f))
    for s in (a, b, c):
        assert s.stats["unique_triangles"] == 2
    ra, rb = covray.render(a, spp=2, seed=3), covray.render(b, spp=2, seed=3)
    np.testing.assert_array_equal(ra.layers["beauty"], rb.layers["beauty"])


def test_bundled_demo_scene_loads():
    scene = covray.load_scene(REPO / "scenes" / "demo.json")
    assert scene.stats["placed_triangles"] > 1000
    assert scene.stats["shared_instances"] == 3
    assert "covray.Scene 480x270" in repr(scene)
    # The checkered floor is filterable, so `auto` resolves to covariance path tracing.
    assert scene.stats["integrator"] == "cpt", scene.stats["integrator_reason"]


def test_build_warnings_are_reported():
    # A degenerate triangle is dropped with a warning naming it.
    d = one_triangle_dict(positions=np.float32([0, 0, 0, 1, 0, 0, 2, 0, 0]), indices=np.uint32([0, 1, 2]))
    scene = covray.Scene.from_dict(d)
    assert scene.stats["dropped_triangles"] == 1
    assert any("/meshes/0" in w for w in scene.warnings), scene.warnings
