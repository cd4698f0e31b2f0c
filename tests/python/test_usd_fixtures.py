"""Committed USD fixtures: Blender's own export read back with its geometry counts, and the
bundled demo stage kept in step with its generator."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import covray
from covray import usd
from covray.usd import demo

REPO = Path(__file__).resolve().parents[2]


def test_blender_export_reads_back_with_the_same_geometry():
    """tests/usd/blender_export.usda is Blender 5.0's own USD export (bpy is not in CI, so the
    fixture is generated locally by tests/usd/make_blender_fixture.py and committed): a cube,
    a 16 x 8 UV sphere and a plane with a Principled material, a camera and a sun."""
    tr = usd.read_stage(REPO / "tests/usd/blender_export.usda", resolution=(32, 24), spp=1)
    d = tr.desc
    tris = {
        m["name"].rsplit("/", 1)[-1]: np.asarray(m["indices"]).reshape(-1, 3).shape[0] for m in d["meshes"]
    }
    # Cube: 6 quads; sphere: 16 x 6 quads + 2 x 16 pole triangles; plane: 1 quad.
    assert tris == {"Cube": 12, "Sphere": 16 * 6 * 2 + 32, "Plane": 2}
    floor = next(m for m in d["materials"] if m["name"].endswith("/floor"))
    assert np.allclose(floor["bsdf"]["base_color"], [0.8, 0.2, 0.1])
    assert np.isclose(floor["bsdf"]["roughness"], 0.3)
    assert tr.camera is not None
    assert tr.camera.endswith("/Camera")
    assert [light["type"] for light in d["lights"]] == ["distant"]
    assert not tr.summary.has_missing
    covray.render(covray.Scene.from_dict(d))


def test_demo_stage_is_the_generators_output(tmp_path):
    demo.write_demo(tmp_path)
    assert (tmp_path / "demo.usda").read_text() == (REPO / "scenes/demo.usda").read_text()
    assert (tmp_path / demo.TEXTURE).read_bytes() == (REPO / "scenes" / demo.TEXTURE).read_bytes()
    tr = usd.read_stage(REPO / "scenes/demo.usda")
    assert not tr.summary.has_missing
    assert tr.desc["film"] == {"width": 480, "height": 320}
