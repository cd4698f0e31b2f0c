"""Bad stages: a clear message naming the prim, the rest still rendered, a non-zero exit from the
CLI where the render cannot be trusted, and never a crash or a hang (every subprocess has a
timeout)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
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


def textured_material(s):
    """/mat: a UsdPreviewSurface (/mat/pbs) and a UsdUVTexture (/mat/tex) with no file yet."""
    mat = UsdShade.Material.Define(s, "/mat")
    sh = UsdShade.Shader.Define(s, "/mat/pbs")
    sh.CreateIdAttr("UsdPreviewSurface")
    tex = UsdShade.Shader.Define(s, "/mat/tex")
    tex.CreateIdAttr("UsdUVTexture")
    mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
    return mat, sh, tex


def finite_image(path) -> bool:
    import OpenImageIO as oiio

    img = oiio.ImageInput.open(str(path))
    pixels = img.read_image("float")
    img.close()
    return bool(np.isfinite(pixels).all())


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
    mat, sh, tex = textured_material(s)
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set("./missing.png")
    sh.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(tex.ConnectableAPI(), "rgb")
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


@pytest.mark.parametrize(
    ("node", "name", "type_name", "value", "words"),
    [
        ("pbs", "roughness", Sdf.ValueTypeNames.String, "rough", "str 'rough', expected a finite float"),
        ("pbs", "ior", Sdf.ValueTypeNames.Float, float("nan"), "expected a finite float"),
        # fuzzer seed 20587: an ior of -1 divided by zero on its way to the specular level
        ("pbs", "ior", Sdf.ValueTypeNames.Float, -1.0, "an ior that is not above 0"),
        ("pbs", "metallic", Sdf.ValueTypeNames.Bool, True, "bool True, expected a finite float"),
        ("pbs", "diffuseColor", Sdf.ValueTypeNames.Float, 0.5, "expected float3"),
        ("pbs", "emissiveColor", Sdf.ValueTypeNames.Color3f, (1.0, float("inf"), 0.0), "finite"),
        ("pbs", "useSpecularWorkflow", Sdf.ValueTypeNames.String, "yes", "expected an int"),
        ("tex", "scale", Sdf.ValueTypeNames.String, "big", "expected float4"),
        ("tex", "wrapS", Sdf.ValueTypeNames.Float, 3.0, "expected a token"),
        ("tex", "file", Sdf.ValueTypeNames.Float, 1.0, "expected an asset"),
    ],
)
def test_inputs_of_another_type_than_the_spec_use_its_fallback_and_exit_2(
    tmp_path, node, name, type_name, value, words
):
    """A shader input authored with another type than the UsdPreviewSurface spec's (or with a
    non-finite component) is named with its attribute path and the spec's fallback is used; the
    render completes with exit code 2 and a finite image, not a traceback."""
    import OpenImageIO as oiio

    s = good_stage(tmp_path / "s.usda")
    mat, sh, tex = textured_material(s)
    png = oiio.ImageOutput.create(str(tmp_path / "t.png"))
    png.open(str(tmp_path / "t.png"), oiio.ImageSpec(2, 2, 4, "uint8"))
    png.write_image(np.full((2, 2, 4), 200, np.uint8))
    png.close()
    if name != "file":
        tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set("./t.png")
    sh.CreateInput("opacity", Sdf.ValueTypeNames.Float).ConnectToSource(tex.ConnectableAPI(), "a")
    bind(s.GetPrimAtPath("/ok"), mat)
    prim = (sh if node == "pbs" else tex).GetPrim()
    prim.CreateAttribute(f"inputs:{name}", type_name).Set(value)
    s.Save()
    out = tmp_path / "out.exr"
    r = cli("render", tmp_path / "s.usda", "-o", out, "--res", 8, 8, "--spp", 1)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    assert f"/mat/{node}.inputs:{name}" in r.stderr, r.stderr
    assert words in r.stderr, r.stderr
    assert finite_image(out)


@pytest.mark.parametrize(
    ("attr", "authored", "words"),
    [
        ("points", "int points = 7", "points holds int, not point3f[]"),
        ("points", "int[] points = [0, 1, 2, 3, 4, 5, 6, 7, 8]", "points holds IntArray"),
        ("points", "point3f points = (0, 0, 0)", "points holds Vec3f"),
        ("faceVertexCounts", "float[] faceVertexCounts = [3]", "faceVertexCounts holds FloatArray"),
        ("faceVertexIndices", 'string faceVertexIndices = "0 1 2"', "faceVertexIndices holds str"),
    ],
)
def test_mesh_attributes_of_another_type_skip_the_mesh_naming_it(tmp_path, attr, authored, words):
    """Mesh data authored with another type than the schema's (as in the public usd-wg
    points_types and normals_types test assets; the USD API refuses to author it, a .usda file
    can) skips that mesh with a message naming what it holds, instead of a TypeError traceback.
    Points authored as color3f[] are valid numbers and render."""
    good_stage(tmp_path / "s.usda").Save()
    lines = {
        "points": "point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0)]",
        "faceVertexCounts": "int[] faceVertexCounts = [3]",
        "faceVertexIndices": "int[] faceVertexIndices = [0, 1, 2]",
    }
    bad = "\n".join(f"    {authored if k == attr else v}" for k, v in lines.items())
    colours = "\n".join(f"    {v}" for v in lines.values()).replace("point3f[]", "color3f[]")
    path = tmp_path / "s.usda"
    path.write_text(
        path.read_text() + f'\ndef Mesh "bad"\n{{\n{bad}\n}}\n\ndef Mesh "colours"\n{{\n{colours}\n}}\n'
    )
    tr = usd.read_stage(str(path), resolution=(8, 8))
    assert sorted(i["name"] for i in tr.desc["instances"]) == ["/colours", "/ok"]
    (line,) = [ln for ln in tr.summary.lines() if "/bad" in ln]
    assert words in line, line
    r = cli("render", path, "-o", tmp_path / "out.exr", "--res", 8, 8, "--spp", 1)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr


def test_geom_subset_indices_of_another_type_ignore_the_subset(tmp_path):
    """Found by the fuzzer (seed 1082): GeomSubset indices re-authored as a string raised a
    ValueError; the subset is ignored, named, and the mesh renders with its own material."""
    good_stage(tmp_path / "s.usda").Save()
    path = tmp_path / "s.usda"
    path.write_text(
        path.read_text()
        + """
def Mesh "tri" (prepend apiSchemas = ["MaterialBindingAPI"])
{
    point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0)]
    int[] faceVertexCounts = [3]
    int[] faceVertexIndices = [0, 1, 2]
    def GeomSubset "part" (prepend apiSchemas = ["MaterialBindingAPI"])
    {
        uniform token elementType = "face"
        uniform token familyName = "materialBind"
        string indices = "garbage"
        rel material:binding = </Looks/M>
    }
}
def Scope "Looks"
{
    def Material "M"
    {
    }
}
"""
    )
    r = cli("render", path, "-o", tmp_path / "out.exr", "--res", 8, 8, "--spp", 1)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    assert "/tri/part" in r.stderr, r.stderr
    assert "indices holds str" in r.stderr, r.stderr


@pytest.mark.parametrize(
    ("damage", "words"),
    [
        ("rect_scale_inf", "lights with non-finite transforms"),
        ("rect_scale_1e30", "beyond 1e+12 scene units (light skipped)"),
        ("rect_intensity_1e30", "light intensities beyond covray's bound (clamped to 1e+18)"),
        ("rect_intensity_max", "light intensities beyond covray's bound"),
        ("rect_intensity_string", "light inputs of another type"),
        ("prim_scale_1e30", "prims placed beyond 1e+12 scene units (prim skipped)"),
        ("sphere_radius_max", "geometry beyond 1e+12 scene units (prim skipped)"),
        # 1e12 itself: above covray's f32 bound (1e12 rounds down in f32), so it is skipped here
        # rather than refused by validation (the Blender fuzzer's seed 12188 found this edge)
        ("prim_at_1e12", "prims placed beyond 1e+12 scene units (prim skipped)"),
    ],
)
def test_damaged_lights_and_placements_are_skipped_or_clamped(tmp_path, damage, words):
    """The damage a mutation fuzzer found to crash the reader (numpy's SVD on an infinite light
    transform), the BVH build (a prim scaled 1e30, a Sphere of radius 3.4e38) or the film (a
    RectLight of intensity 1e30 or 3.4e38: NaN/Inf pixels): each is named, skipped or clamped,
    and the render completes with exit 2 and a finite image."""
    from pxr import Gf, UsdLux

    s = good_stage(tmp_path / "s.usda")
    rect = UsdLux.RectLight.Define(s, "/rect")
    UsdGeom.XformCommonAPI(rect).SetTranslate(Gf.Vec3d(0, 0, 0.5))
    rect.CreateIntensityAttr(5.0)
    if damage == "rect_scale_inf":
        UsdGeom.Xformable(rect).AddScaleOp(UsdGeom.XformOp.PrecisionDouble, "s").Set(Gf.Vec3d(float("inf")))
    elif damage == "rect_scale_1e30":
        UsdGeom.Xformable(rect).AddScaleOp(UsdGeom.XformOp.PrecisionDouble, "s").Set(Gf.Vec3d(1e30))
    elif damage == "rect_intensity_1e30":
        rect.GetIntensityAttr().Set(1e30)
    elif damage == "rect_intensity_max":
        rect.GetIntensityAttr().Set(3.4e38)
    elif damage == "prim_scale_1e30":
        UsdGeom.Xformable(s.GetPrimAtPath("/ok")).AddScaleOp().Set(Gf.Vec3f(1e30))
    elif damage == "sphere_radius_max":
        UsdGeom.Sphere.Define(s, "/ball").CreateRadiusAttr(3.4e38)
    elif damage == "prim_at_1e12":
        UsdGeom.XformCommonAPI(s.GetPrimAtPath("/ok")).SetTranslate(Gf.Vec3d(1e12, 0, 0))
    s.Save()
    if damage == "rect_intensity_string":
        path = tmp_path / "s.usda"
        path.write_text(
            path.read_text().replace("float inputs:intensity = 5", 'string inputs:intensity = "bright"')
        )
    out = tmp_path / "out.exr"
    r = cli("render", tmp_path / "s.usda", "-o", out, "--res", 8, 8, "--spp", 2)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr, r.stderr
    assert "panicked" not in r.stderr, r.stderr
    assert words in r.stderr, r.stderr
    assert finite_image(out)


@pytest.mark.parametrize(
    ("extra", "code", "words"),
    [
        # Fuzzer seed 2013: a TypeError on len() of an asset.
        (
            'def PointInstancer "pi"\n{\n    asset protoIndices = @x.usda@\n    rel prototypes = </ok>\n}\n',
            2,
            "/pi (protoIndices holds AssetPath)",
        ),
        # Fuzzer seed 3363: a ValueError converting an implicit shape's size.
        ('def Cube "box"\n{\n    float3[] size = [(1, 2, 3)]\n}\n', 2, "/box (size holds Vec3fArray"),
        # Fuzzer seed 2147: Tf.ErrorException from the camera's transform.
        (
            'over "cam"\n{\n    string xformOp:translate = "garbage"\n}\n',
            1,
            "camera /cam: USD cannot compute its transform",
        ),
    ],
)
def test_instancers_shapes_and_cameras_of_another_type(tmp_path, extra, code, words):
    good_stage(tmp_path / "s.usda").Save()
    # A stronger layer over the good stage: its opinions may have another type than the
    # weaker layer's, which one layer cannot hold.
    path = tmp_path / "top.usda"
    path.write_text("#usda 1.0\n(\n    subLayers = [@./s.usda@]\n)\n\n" + extra)
    r = cli("render", path, "-o", tmp_path / "out.exr", "--res", 8, 8, "--spp", 1)
    assert r.returncode == code, r.stderr
    assert "Traceback" not in r.stderr
    assert words in r.stderr, r.stderr


def test_unreadable_stages_and_bad_flags_exit_1(tmp_path):
    (tmp_path / "junk.usda").write_text("#usda 1.0\ndef Xform {{{ not usd\n")
    r = cli("render", tmp_path / "junk.usda", "-o", tmp_path / "o.exr")
    assert r.returncode == 1
    assert "junk.usda" in r.stderr
    # USD's own message, without its "Error in <function> at line ..." preamble: where the
    # parse failed.
    assert "junk.usda:2:" in r.stderr, r.stderr
    assert "Error in" not in r.stderr, r.stderr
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
