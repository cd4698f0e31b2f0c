"""UsdPreviewSurface ``normal`` and ``displacement`` fed by UsdUVTexture, and authored
``primvars:tangents``: the SceneDesc fields they become (strength / flip_y from the texture's
scale and bias, midlevel / scale of the height), and renders that show them working (a plane
whose normals tilt toward a distant light gets brighter; a constant height moves the depth AOV
by the height, in metres)."""

from __future__ import annotations

import math
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Sdf, UsdGeom, UsdLux, UsdShade

import covray
from covray import usd
from usd_helpers import bind, dome, instance_of, mesh_by_name, new_stage, quad_mesh, top_down_camera


def png_rgb(path: Path, rgb: tuple[int, int, int], w: int = 4, h: int = 4) -> Path:
    """A constant 8-bit RGB PNG."""
    raw = b"".join(b"\x00" + bytes(rgb) * w for _ in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
        )

    path.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
        + chunk(b"IDAT", zlib.compress(raw))
        + chunk(b"IEND", b"")
    )
    return path


def encode(n: tuple[float, float, float]) -> tuple[int, int, int]:
    """A unit tangent-space normal as 8-bit texels (t = (n + 1) / 2)."""
    return tuple(round((c + 1.0) * 0.5 * 255.0) for c in n)  # type: ignore[return-value]


def uv_plane(stage, path: str, half: float = 1.0, z: float = 0.0):
    m = quad_mesh(stage, path, half=half, z=z)
    st = UsdGeom.PrimvarsAPI(m).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex)
    st.Set([(0, 0), (1, 0), (1, 1), (0, 1)])
    return m


def surface_with_map(
    stage, path: str, tex_file: str, socket: str, output: str = "rgb", scale=None, bias=None
) -> UsdShade.Material:
    """A Lambertian UsdPreviewSurface (white, zero specular) whose `socket` reads a UsdUVTexture."""
    mat = UsdShade.Material.Define(stage, path)
    sh = UsdShade.Shader.Define(stage, f"{path}/pbs")
    sh.CreateIdAttr("UsdPreviewSurface")
    sh.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(1, 1, 1))
    sh.CreateInput("useSpecularWorkflow", Sdf.ValueTypeNames.Int).Set(1)
    sh.CreateInput("specularColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0, 0, 0))
    rd = UsdShade.Shader.Define(stage, f"{path}/uv")
    rd.CreateIdAttr("UsdPrimvarReader_float2")
    rd.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
    tex = UsdShade.Shader.Define(stage, f"{path}/tex")
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(tex_file)
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(rd.ConnectableAPI(), "result")
    tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("raw")
    if scale is not None:
        tex.CreateInput("scale", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*scale))
    if bias is not None:
        tex.CreateInput("bias", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*bias))
    kind = Sdf.ValueTypeNames.Float3 if output == "rgb" else Sdf.ValueTypeNames.Float
    tex.CreateOutput(output, kind)
    in_type = Sdf.ValueTypeNames.Normal3f if socket == "normal" else Sdf.ValueTypeNames.Float
    sh.CreateInput(socket, in_type).ConnectToSource(tex.ConnectableAPI(), output)
    mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
    if socket == "displacement":
        mat.CreateDisplacementOutput().ConnectToSource(sh.ConnectableAPI(), "displacement")
    return mat


NORMAL_SCALE = (2.0, 2.0, 2.0, 1.0)
NORMAL_BIAS = (-1.0, -1.0, -1.0, 0.0)


def material(desc, name):
    return next(m for m in desc["materials"] if m["name"] == name)


def texture(desc, name):
    return next(t for t in desc["textures"] if t["name"] == name)


# ---- normal maps: the SceneDesc fields --------------------------------------------------------


@pytest.mark.parametrize(
    ("scale", "bias", "want"),
    [
        (NORMAL_SCALE, NORMAL_BIAS, {"strength": 1.0}),  # the common 8-bit encoding
        ((2.0, -2.0, 2.0, 1.0), (-1.0, 1.0, -1.0, 0.0), {"strength": 1.0, "flip_y": True}),  # DirectX
        ((1.0, 1.0, 2.0, 1.0), (-0.5, -0.5, -1.0, 0.0), {"strength": 0.5}),  # halved slopes
        ((6.0, 6.0, 4.0, 1.0), (-3.0, -3.0, -2.0, 0.0), {"strength": 1.5}),  # slopes x 3/2
    ],
)
def test_normal_map_scale_and_bias_become_strength_and_flip_y(tmp_path, scale, bias, want):
    s = new_stage()
    f = png_rgb(tmp_path / "n.png", encode((0.0, 0.0, 1.0)))
    bind(uv_plane(s, "/plane"), surface_with_map(s, "/mat", str(f), "normal", scale=scale, bias=bias))
    top_down_camera(s)
    tr = usd.read_stage(s, resolution=(4, 4))
    nm = dict(material(tr.desc, "/mat")["normal_map"])
    assert nm.pop("texture") == "/mat/tex"
    assert nm.get("flip_y", False) == want.get("flip_y", False)
    assert math.isclose(nm["strength"], want["strength"], rel_tol=1e-6)
    tex = texture(tr.desc, "/mat/tex")
    assert tex["color_space"] == "raw"  # data
    assert tex["filter"] == "ewa"  # footprint-filtered
    assert tex["source"] == {"path": str(f)}  # expressible: the file itself, not a copy
    assert not list(tr.summary), tr.summary.lines()
    covray.Scene.from_dict(tr.desc)  # the core accepts it


def test_other_normal_encodings_are_baked_exactly(tmp_path):
    """scale 1, bias 0 (a map already in [-1, 1]) has no strength that says the same: the
    texels are baked so covray's 2 t' - 1 equals scale * t + bias."""
    s = new_stage()
    texel = (200, 100, 250)
    f = png_rgb(tmp_path / "n.png", texel)
    sc, bi = (1.0, 1.0, 1.0, 1.0), (0.0, 0.1, 0.0, 0.0)
    bind(uv_plane(s, "/plane"), surface_with_map(s, "/mat", str(f), "normal", scale=sc, bias=bi))
    top_down_camera(s)
    tr = usd.read_stage(s, resolution=(4, 4))
    nm = material(tr.desc, "/mat")["normal_map"]
    baked = texture(tr.desc, nm["texture"])
    data = np.asarray(baked["source"]["inline"]["data"]).reshape(4, 4, 3)
    t = np.array(texel) / 255.0
    want = np.broadcast_to(t * np.array(sc[:3]) + np.array(bi[:3]), data.shape)
    np.testing.assert_allclose(2.0 * data - 1.0, want, atol=1e-6)
    assert baked["filter"] == "ewa"
    assert nm.get("strength", 1.0) == 1.0
    assert not nm.get("flip_y", False)
    assert not list(tr.summary), tr.summary.lines()
    covray.Scene.from_dict(tr.desc)


def test_normal_maps_that_cannot_be_used_are_reported(tmp_path):
    s = new_stage()
    f = png_rgb(tmp_path / "n.png", encode((0.0, 0.0, 1.0)))
    down = surface_with_map(s, "/down", str(f), "normal", scale=(2, 2, -2, 1), bias=(-1, -1, 0, 0))
    bind(uv_plane(s, "/a"), down)
    one = surface_with_map(s, "/one", str(f), "normal", output="r")
    bind(uv_plane(s, "/b", z=1.0), one)
    top_down_camera(s)
    tr = usd.read_stage(s, resolution=(4, 4))
    assert "normal_map" not in material(tr.desc, "/down")
    assert "normal_map" not in material(tr.desc, "/one")
    kinds = {e.kind: e.paths for e in tr.summary}
    assert kinds["normal maps whose z is never positive (ignored)"] == ["/down/pbs"]
    assert kinds["normal maps from fewer than three texture channels (ignored)"] == ["/one/pbs"]
    assert not tr.summary.has_missing


# ---- normal maps: a render ---------------------------------------------------------------------


def lit_plane_radiance(tmp_path: Path, normal: tuple[float, float, float] | None, metal: bool) -> float:
    """Mean radiance of a plane (z = 0) seen from straight above, lit by a distant light 30
    degrees above the +X horizon (irradiance 1 normal to it) and a dim dome (L = 0.001). The
    plane is a white metal (roughness 0.4) or a white Lambertian surface."""
    s = new_stage()
    tag = "metal" if metal else "matte"
    if normal is None:
        f = png_rgb(tmp_path / f"flat_{tag}.png", encode((0.0, 0.0, 1.0)))
        strength = (0.0, 0.0, 2.0, 1.0)  # strength 0: the interpolated normal as is
        mat = surface_with_map(s, "/mat", str(f), "normal", scale=strength, bias=(0, 0, -1, 0))
    else:
        f = png_rgb(tmp_path / f"n{normal}_{tag}.png", encode(normal))
        mat = surface_with_map(s, "/mat", str(f), "normal", scale=NORMAL_SCALE, bias=NORMAL_BIAS)
    if metal:
        sh = UsdShade.Shader(s.GetPrimAtPath("/mat/pbs"))
        sh.GetInput("useSpecularWorkflow").Set(0)
        sh.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(1.0)
        sh.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(0.4)
    bind(uv_plane(s, "/plane", half=100.0), mat)
    sun = UsdLux.DistantLight.Define(s, "/sun")
    sun.CreateIntensityAttr(1.0)
    sun.CreateAngleAttr(0.0)
    UsdGeom.XformCommonAPI(sun).SetRotate(Gf.Vec3f(0.0, 60.0, 0.0))  # -Z -> -(cos 30, 0, sin 30)
    dome(s, 0.001)
    top_down_camera(s)
    tr = usd.read_stage(s, resolution=(8, 8), spp=16)
    assert "normal_map" in material(tr.desc, "/mat")
    return float(covray.render(covray.Scene.from_dict(tr.desc))["beauty"][..., :3].mean())


def test_normal_map_tilted_toward_the_light_brightens_a_glossy_plane(tmp_path):
    """Normals tilted 25 degrees toward +X lie 5 degrees from the half vector between the camera
    (straight up) and the light (30 degrees above +X): the metal shows its highlight. Tilted
    toward -X they move 55 degrees away from it: darker than the flat plane."""
    tilt = math.radians(25.0)
    flat = lit_plane_radiance(tmp_path, None, metal=True)
    toward = lit_plane_radiance(tmp_path, (math.sin(tilt), 0.0, math.cos(tilt)), metal=True)
    away = lit_plane_radiance(tmp_path, (-math.sin(tilt), 0.0, math.cos(tilt)), metal=True)
    assert toward > 10.0 * flat, (flat, toward)
    assert away < 0.8 * flat, (flat, away)


def test_normal_map_tilted_toward_the_light_brightens_a_lambertian_plane(tmp_path):
    tilt = math.radians(20.0)
    flat = lit_plane_radiance(tmp_path, None, metal=False)
    toward = lit_plane_radiance(tmp_path, (math.sin(tilt), 0.0, math.cos(tilt)), metal=False)
    away = lit_plane_radiance(tmp_path, (-math.sin(tilt), 0.0, math.cos(tilt)), metal=False)
    # Direct light: albedo / pi * cos(angle to the light); the dome adds at most 0.001.
    for got, angle in ((flat, 60.0), (toward, 40.0), (away, 80.0)):
        direct = math.cos(math.radians(angle)) / math.pi
        assert direct * 0.98 <= got <= direct * 1.02 + 0.001, (angle, got, direct)


# ---- displacement ------------------------------------------------------------------------------


def depth_of_displaced_plane(tmp_path: Path, mpu: float, **map_kw) -> tuple[dict, float]:
    """A plane at z = 0 seen from 2 m above (the default near clip is 1 stage unit), displaced by
    a constant 8-bit height of 0.8."""
    s = new_stage(mpu=mpu)
    units = 1.0 / mpu
    f = png_rgb(tmp_path / "h.png", (204, 204, 204))
    mat = surface_with_map(s, "/mat", str(f), "displacement", output="r", **map_kw)
    bind(uv_plane(s, "/plane", half=100.0 * units), mat)
    dome(s, 1.0)
    top_down_camera(s, height=2.0 * units)
    tr = usd.read_stage(s, resolution=(8, 8), spp=1)
    depth = covray.render(covray.Scene.from_dict(tr.desc)).layers["depth"]
    return tr, float(np.median(depth))


@pytest.mark.parametrize("mpu", [1.0, 0.01])
def test_constant_height_map_moves_the_depth_by_the_height(tmp_path, mpu):
    units = 1.0 / mpu
    # d = scale * 0.8 + bias = 0.11 m, in stage units
    tr, depth = depth_of_displaced_plane(
        tmp_path, mpu, scale=(0.2 * units, 1, 1, 1), bias=(-0.05 * units, 0, 0, 0)
    )
    d = material(tr.desc, "/mat")["displacement"]
    assert d["texture"] == "/mat/tex"
    assert math.isclose(d["scale"], 0.2 * units, rel_tol=1e-6)
    assert math.isclose(d["midlevel"], 0.25, rel_tol=1e-6)  # -bias / scale
    assert texture(tr.desc, "/mat/tex")["filter"] == "ewa"
    assert not list(tr.summary), tr.summary.lines()
    assert depth == pytest.approx(2.0 - (0.2 * 0.8 - 0.05), abs=2e-4)


def test_untextured_and_other_channel_displacement(tmp_path):
    s = new_stage()
    mat = UsdShade.Material.Define(s, "/const")
    sh = UsdShade.Shader.Define(s, "/const/pbs")
    sh.CreateIdAttr("UsdPreviewSurface")
    sh.CreateInput("displacement", Sdf.ValueTypeNames.Float).Set(0.3)
    mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
    bind(uv_plane(s, "/plane", half=100.0), mat)
    f = png_rgb(tmp_path / "h.png", (0, 51, 0))
    green = surface_with_map(s, "/green", str(f), "displacement", output="g", scale=(1, 2, 1, 1))
    bind(uv_plane(s, "/other", half=1.0, z=-5.0), green)
    dome(s, 1.0)
    top_down_camera(s, height=2.0)
    tr = usd.read_stage(s, resolution=(8, 8), spp=1)
    assert not list(tr.summary), tr.summary.lines()
    c = material(tr.desc, "/const")["displacement"]
    assert np.asarray(texture(tr.desc, c["texture"])["source"]["inline"]["data"]).ravel().tolist() == [
        pytest.approx(0.3)
    ]
    g = material(tr.desc, "/green")["displacement"]
    assert g["scale"] == 2.0
    assert g["midlevel"] == 0.0
    g_data = np.asarray(texture(tr.desc, g["texture"])["source"]["inline"]["data"])
    np.testing.assert_allclose(g_data, 0.2, atol=1e-6)  # the green channel, on its own
    depth = covray.render(covray.Scene.from_dict(tr.desc)).layers["depth"]
    assert float(np.median(depth)) == pytest.approx(2.0 - 0.3, abs=2e-4)


# ---- authored tangents -------------------------------------------------------------------------


def test_authored_tangents_are_exported_per_vertex(tmp_path):
    s = new_stage()
    m = uv_plane(s, "/a")
    pv = UsdGeom.PrimvarsAPI(m)
    pv.CreatePrimvar("tangents", Sdf.ValueTypeNames.Float4Array, UsdGeom.Tokens.vertex).Set(
        [(1, 0, 0, 1)] * 4
    )
    b = uv_plane(s, "/b", z=1.0)  # float3 tangents + bitangents, a mirrored (-v) frame
    pb = UsdGeom.PrimvarsAPI(b)
    pb.CreatePrimvar("normals", Sdf.ValueTypeNames.Normal3fArray, UsdGeom.Tokens.faceVarying).Set(
        [(0, 0, 1)] * 4
    )
    pb.CreatePrimvar("tangents", Sdf.ValueTypeNames.Float3Array, UsdGeom.Tokens.faceVarying).Set(
        [(1, 0, 0)] * 4
    )
    pb.CreatePrimvar("bitangents", Sdf.ValueTypeNames.Float3Array, UsdGeom.Tokens.faceVarying).Set(
        [(0, -1, 0)] * 4
    )
    c = uv_plane(s, "/c", z=2.0)  # none authored: computed by the core at build
    f = png_rgb(tmp_path / "n.png", encode((0.0, 0.0, 1.0)))
    mat = surface_with_map(s, "/mat", str(f), "normal", scale=NORMAL_SCALE, bias=NORMAL_BIAS)
    for prim in (m, b, c):
        bind(prim, mat)
    top_down_camera(s)
    tr = usd.read_stage(s, resolution=(4, 4))
    ta = np.asarray(mesh_by_name(tr.desc, instance_of(tr.desc, "/a")["mesh"])["tangents"]).reshape(-1, 4)
    tb = np.asarray(mesh_by_name(tr.desc, instance_of(tr.desc, "/b")["mesh"])["tangents"]).reshape(-1, 4)
    assert ta.tolist() == [[1, 0, 0, 1]] * 4
    assert tb.tolist() == [[1, 0, 0, -1]] * 4
    assert "tangents" not in mesh_by_name(tr.desc, instance_of(tr.desc, "/c")["mesh"])
    covray.Scene.from_dict(tr.desc)
