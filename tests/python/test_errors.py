"""Errors are Python exceptions that say where: SceneError, FileError, InternalError."""

from __future__ import annotations

import errno
import json

import numpy as np
import pytest

import covray
from conftest import quad, top_down_scene
from covray import _native


def bad_scene() -> dict:
    d = top_down_scene()
    p, i = quad(1.0)
    i = i.copy()
    i[1, 2] = 9  # out of range: the mesh has 4 vertices
    d["materials"].append({"name": "m", "bsdf": {"type": "diffuse", "reflectance": 0.5}})
    d["meshes"].append({"name": "plane", "positions": p, "indices": i})
    d["instances"].append({"mesh": "plane", "materials": ["missing"]})
    d["sampler"]["spp"] = 0
    return d


def test_invalid_scene_lists_every_error_with_its_json_pointer():
    with pytest.raises(covray.SceneError) as info:
        covray.Scene.from_dict(bad_scene())
    e = info.value
    assert isinstance(e, ValueError)
    pointers = [at for at, _ in e.errors]
    assert set(pointers) == {"/sampler/spp", "/meshes/0/indices/5", "/instances/0/materials/0"}, e.errors
    message = str(e)
    assert message.startswith("the scene has 3 error(s):")
    for at, what in e.errors:
        assert f"error: {at}: {what}" in message
    assert "missing" in message


def test_schema_errors_name_the_json_pointer():
    d = top_down_scene()
    d["materials"].append({"name": "m", "bsdf": {"type": "diffuse", "reflectance": 0.5, "roughnes": 1}})
    with pytest.raises(covray.SceneError, match="/materials/0/bsdf") as info:
        covray.Scene.from_dict(d)
    assert "roughnes" in str(info.value)
    d = top_down_scene()
    d["film"]["width"] = "wide"
    with pytest.raises(covray.SceneError) as info:
        covray.Scene.from_dict(d)
    assert info.value.errors[0][0] == "/film/width"
    assert "line 1 column" not in str(info.value)  # positions in generated JSON mean nothing


def test_json_text_errors_keep_their_line_and_column():
    with pytest.raises(covray.SceneError, match="line 1 column"):
        covray.Scene.from_json('{"camera": {"fov_deg": "x"}}')


@pytest.mark.parametrize(
    ("field", "value", "at"),
    [
        ("indices", np.int64([0, 1, 2, 0, -2, 3]), "/meshes/0/indices/4"),
        ("indices", np.int64([0, 1, 2, 0, 2**33, 3]), "/meshes/0/indices/4"),
        ("indices", np.float32([0, 1, 2, 0, 2, 3]), "/meshes/0/indices"),
        ("indices", [0, 1, 2, 0, -1, 3], "/meshes/0/indices/4"),
        ("positions", np.array(["a"] * 12), "/meshes/0/positions"),
        ("positions", [0.0] * 5 + ["x"] + [0.0] * 6, "/meshes/0/positions/5"),
        ("normals", "up", "/meshes/0/normals"),
    ],
)
def test_bad_arrays_name_their_element(field, value, at):
    d = top_down_scene()
    p, i = quad(1.0)
    d["meshes"].append({"name": "plane", "positions": p, "indices": i, field: value})
    with pytest.raises(covray.SceneError) as info:
        covray.Scene.from_dict(d)
    assert info.value.errors[0][0] == at, info.value.errors


def test_unsupported_values_and_nan_are_scene_errors():
    d = top_down_scene()
    d["camera"]["fov_deg"] = float("nan")
    d["film"]["crop"] = object()
    with pytest.raises(covray.SceneError) as info:
        covray.Scene.from_dict(d)
    assert [at for at, _ in info.value.errors] == ["/camera/fov_deg", "/film/crop"]
    with pytest.raises(TypeError):
        covray.Scene.from_dict([1, 2])  # type: ignore[arg-type]


def test_self_containing_values_are_scene_errors_not_crashes():
    d = top_down_scene()
    loop: list = []
    loop.append(loop)
    d["film"]["crop"] = loop

    class Forever:
        def tolist(self) -> Forever:
            return self

    d["camera"]["shift"] = Forever()
    with pytest.raises(covray.SceneError) as info:
        covray.Scene.from_dict(d)
    pointers = [at for at, _ in info.value.errors]
    assert pointers[0] == "/camera/shift"
    assert pointers[1].startswith("/film/crop/0/0/0")


def test_missing_file_is_a_file_error(tmp_path):
    missing = tmp_path / "missing.json"
    with pytest.raises(covray.FileError) as info:
        covray.load_scene(missing)
    e = info.value
    assert isinstance(e, OSError)
    assert e.errno == errno.ENOENT
    assert e.filename == str(missing)


def test_unwritable_output_is_a_file_error(tmp_path, plane_dict):
    r = covray.render(covray.Scene.from_dict(plane_dict), spp=1)
    target = tmp_path / "no" / "such" / "dir" / "out.exr"
    with pytest.raises(covray.FileError) as info:
        r.write_exr(target)
    assert info.value.filename == str(target)
    with pytest.raises(OSError, match=r"out\.png"):
        r.write_png(tmp_path / "no" / "out.png")


def test_a_malformed_scene_file_is_a_scene_error(tmp_path):
    f = tmp_path / "bad.json"
    f.write_text(json.dumps({"camera": {"fov_deg": 40}, "film": {"width": -1, "height": 2}}))
    with pytest.raises(covray.SceneError, match="/film/width"):
        covray.load_scene(f)


def test_bad_render_options_are_value_errors(plane_dict):
    scene = covray.Scene.from_dict(plane_dict)
    with pytest.raises(ValueError, match="spp"):
        covray.render(scene, spp=0)
    with pytest.raises(OverflowError):
        covray.render(scene, threads=-1)
    with pytest.raises(TypeError):
        covray.render(scene, progress=3)  # type: ignore[arg-type]


def test_a_panic_in_the_calling_thread_is_an_internal_error():
    with pytest.raises(covray.InternalError, match="test panic in the calling thread"):
        _native._test_panic("call")


def test_a_panic_on_a_render_thread_is_an_internal_error():
    session = _native._test_panic("worker")
    assert session is not None
    with pytest.raises(covray.InternalError, match="test panic on a render thread"):
        session.wait()
    with pytest.raises(covray.InternalError):  # and stays one
        session.wait()
    assert issubclass(covray.InternalError, Exception)  # unlike pyo3's PanicException
