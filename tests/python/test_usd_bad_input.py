"""Bad stages: a clear message naming the prim, the rest still rendered, a non-zero exit from the
CLI where the render cannot be trusted, and never a crash or a hang (every subprocess has a
timeout)."""

from __future__ import annotations

import subprocess
import sys

import pytest
from pxr import Sdf, UsdGeom, UsdShade

from covray import usd
from usd_helpers import bind, new_stage, quad_mesh, top_down_camera

TIMEOUT = 120


def cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "covray", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        cwd=cwd,
        check=False,
    )


def good_stage(path):
    s = new_stage(path=str(path))
    quad_mesh(s, "/ok", half=10)
    top_down_camera(s)
    from usd_helpers import dome

    dome(s, 1.0)
    return s


@pytest.mark.parametrize(
    ("breakage", "words"),
    [
        ("nan", "point 1 is not finite"),
        ("index", "faceVertexIndices[2] = 99 is out of range"),
        ("counts", "faceVertexCounts sum to 5"),
    ],
)
def test_invalid_meshes_are_skipped_and_named(tmp_path, breakage, words):
    s = good_stage(tmp_path / "s.usda")
    m = UsdGeom.Mesh.Define(s, "/bad")
    m.CreatePointsAttr([(0, 0, 0), (float("nan") if breakage == "nan" else 1, 0, 0), (1, 1, 0)])
    m.CreateFaceVertexCountsAttr([5 if breakage == "counts" else 3])
    m.CreateFaceVertexIndicesAttr([0, 1, 99 if breakage == "index" else 2])
    s.Save()
    tr = usd.read_stage(s, resolution=(8, 8))
    assert [i["name"] for i in tr.desc["instances"]] == ["/ok"]
    assert tr.summary.has_missing
    (line,) = tr.summary.lines()
    assert "/bad" in line
    assert words in line
    r = cli("render", tmp_path / "s.usda", "-o", tmp_path / "out.exr", "--res", 8, 8, "--spp", 1)
    assert r.returncode == 2, r.stderr
    assert "/bad" in r.stderr
    assert (tmp_path / "out.exr").is_file()
    strict = cli(
        "render", tmp_path / "s.usda", "-o", tmp_path / "s.exr", "--res", 8, 8, "--spp", 1, "--strict"
    )
    assert strict.returncode == 1
    assert not (tmp_path / "s.exr").exists()


def test_broken_and_cyclic_references_are_reported(tmp_path):
    s = good_stage(tmp_path / "s.usda")
    s.DefinePrim("/ref").GetReferences().AddReference("./does_not_exist.usda")
    s.Save()
    # a.usda references b.usda which references a.usda.
    a, b = tmp_path / "a.usda", tmp_path / "b.usda"
    a.write_text('#usda 1.0\ndef "x" (references = @./b.usda@</x>) {}\n')
    b.write_text('#usda 1.0\ndef "x" (references = @./a.usda@</x>) {}\n')
    s.DefinePrim("/cycle").GetReferences().AddReference("./a.usda", "/x")
    s.Save()
    tr = usd.read_stage(str(tmp_path / "s.usda"), resolution=(8, 8))
    assert tr.summary.has_missing
    text = "\n".join(tr.summary.lines())
    assert "broken composition arcs" in text
    # Both arcs are named, each under its own prim (Pcp reports them in no fixed order).
    assert "does_not_exist.usda" in text
    assert "/ref (" in text, text
    assert "/cycle (" in text, text
    r = cli("render", tmp_path / "s.usda", "-o", tmp_path / "out.exr", "--res", 8, 8, "--spp", 1)
    assert r.returncode == 2, r.stderr


def test_missing_texture_and_unknown_shader_exit_2_naming_the_prims(tmp_path):
    s = good_stage(tmp_path / "s.usda")
    mat = UsdShade.Material.Define(s, "/mat")
    sh = UsdShade.Shader.Define(s, "/mat/pbs")
    sh.CreateIdAttr("UsdPreviewSurface")
    tex = UsdShade.Shader.Define(s, "/mat/tex")
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set("./missing.png")
    sh.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(tex.ConnectableAPI(), "rgb")
    mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
    bind(s.GetPrimAtPath("/ok"), mat)
    other = UsdShade.Material.Define(s, "/osl")
    osl = UsdShade.Shader.Define(s, "/osl/shader")
    osl.CreateIdAttr("PxrSurface")
    other.CreateSurfaceOutput().ConnectToSource(osl.ConnectableAPI(), "surface")
    bind(quad_mesh(s, "/second", z=-1), other)
    s.Save()
    r = cli("render", tmp_path / "s.usda", "-o", tmp_path / "out.exr", "--res", 8, 8, "--spp", 1)
    assert r.returncode == 2, r.stderr
    assert "/mat/tex" in r.stderr
    assert "missing.png" in r.stderr
    assert "/osl/shader" in r.stderr
    assert "PxrSurface" in r.stderr


def test_unreadable_stages_and_bad_flags_exit_1(tmp_path):
    (tmp_path / "junk.usda").write_text("#usda 1.0\ndef Xform {{{ not usd\n")
    r = cli("render", tmp_path / "junk.usda", "-o", tmp_path / "o.exr")
    assert r.returncode == 1
    assert "junk.usda" in r.stderr
    r = cli("render", tmp_path / "nothing.usda")
    assert r.returncode == 1
    assert "nothing.usda" in r.stderr
    good_stage(tmp_path / "s.usda").Save()
    r = cli("render", tmp_path / "s.usda", "--camera", "/no/such/cam", "-o", tmp_path / "o.exr")
    assert r.returncode == 1
    assert "/no/such/cam" in r.stderr
    r = cli("render", tmp_path / "s.usda", "--aov", "beauty,sparkle", "-o", tmp_path / "o.exr")
    assert r.returncode == 1
    assert "sparkle" in r.stderr
    assert not (tmp_path / "o.exr").exists()
