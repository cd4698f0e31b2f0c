"""Orthographic UsdGeomCamera, UsdUVTexture per-axis wrap and rotated UsdTransform2d, UDIM sets
beyond tile 1001, UsdPreviewSurface opacity / clearcoat and texture scale/bias: checked on the
exported SceneDesc and by small renders with known answers.

The renders look straight down at a 2 x 2 self-lit (or black, opacity) plane through an
orthographic camera that frames it exactly, so pixel (i, j) sees the uv square
[i/N, (i+1)/N] x [1 - (j+1)/N, 1 - j/N]; textures are 8-bit raw PNGs of constant blocks, and
only pixels at least one texel from a block edge are compared (the EWA lookups reconstruct
bilinearly there).
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Sdf, UsdGeom, UsdShade

import covray
from covray import usd
from usd_helpers import bind, dome, new_stage, preview_material, quad_mesh

N = 16


def gray_png(path: Path, rows: list[list[int]]) -> Path:
    """An 8-bit grey PNG, rows top to bottom."""
    h, w = len(rows), len(rows[0])
    raw = b"".join(b"\x00" + bytes(r) for r in rows)

    def chunk(tag: bytes, data: bytes) -> bytes:
        crc = struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
        return struct.pack(">I", len(data)) + tag + data + crc

    path.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0))
        + chunk(b"IDAT", zlib.compress(raw))
        + chunk(b"IEND", b"")
    )
    return path


def halves_png(path: Path, left: int, right: int, n: int = 8) -> Path:
    return gray_png(path, [[left] * (n // 2) + [right] * (n // 2) for _ in range(n)])


def ortho_camera(stage, height: float = 3.0, aperture: float = 20.0, path: str = "/cam"):
    """Looks down -Z from `height`, image up = +Y; the aperture (tenths of a unit) is the view."""
    cam = UsdGeom.Camera.Define(stage, path)
    UsdGeom.XformCommonAPI(cam).SetTranslate(Gf.Vec3d(0, 0, height))
    cam.CreateProjectionAttr(UsdGeom.Tokens.orthographic)
    cam.CreateHorizontalApertureAttr(aperture)
    cam.CreateVerticalApertureAttr(aperture)
    return cam


def plane(stage, uv_max: float = 1.0):
    m = quad_mesh(stage, "/plane")
    UsdGeom.PrimvarsAPI(m).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, "vertex").Set(
        [(0, 0), (uv_max, 0), (uv_max, uv_max), (0, uv_max)]
    )
    return m


def texture_network(stage, file: str, target: str = "emissiveColor", output: str = "rgb", **inputs):
    """/mat: a UsdPreviewSurface (black Lambertian unless `target` is diffuseColor) whose
    `target` reads a UsdUVTexture of `file` through a UsdTransform2d (inputs prefixed ``xf_``)
    from the st primvar."""
    mat = UsdShade.Material.Define(stage, "/mat")
    sh = UsdShade.Shader.Define(stage, "/mat/pbs")
    sh.CreateIdAttr("UsdPreviewSurface")
    if target != "diffuseColor":
        sh.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0, 0, 0))
        sh.CreateInput("useSpecularWorkflow", Sdf.ValueTypeNames.Int).Set(1)
        sh.CreateInput("specularColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0, 0, 0))
    rd = UsdShade.Shader.Define(stage, "/mat/uv")
    rd.CreateIdAttr("UsdPrimvarReader_float2")
    rd.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
    xf = UsdShade.Shader.Define(stage, "/mat/xf")
    xf.CreateIdAttr("UsdTransform2d")
    xf.CreateInput("in", Sdf.ValueTypeNames.Float2).ConnectToSource(rd.ConnectableAPI(), "result")
    tex = UsdShade.Shader.Define(stage, "/mat/tex")
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(file)
    tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("raw")
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(xf.ConnectableAPI(), "result")
    for k, v in inputs.items():
        if k.startswith("xf_"):
            t = Sdf.ValueTypeNames.Float if k == "xf_rotation" else Sdf.ValueTypeNames.Float2
            xf.CreateInput(k[3:], t).Set(v)
        elif isinstance(v, str):
            tex.CreateInput(k, Sdf.ValueTypeNames.Token).Set(v)
        else:
            tex.CreateInput(k, Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*v))
    kind = Sdf.ValueTypeNames.Color3f if output == "rgb" else Sdf.ValueTypeNames.Float
    sh.CreateInput(target, kind).ConnectToSource(tex.ConnectableAPI(), output)
    mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
    return mat, sh


def render(stage, spp: int = 16, **kw):
    tr = usd.read_stage(stage, resolution=(N, N), spp=spp, **kw)
    return tr, covray.render(covray.Scene.from_dict(tr.desc))["beauty"][..., 0]


def texture(desc, name="/mat/tex"):
    return next(t for t in desc["textures"] if t["name"] == name)


def material(desc, name="/mat"):
    return next(m for m in desc["materials"] if m["name"] == name)


# ---- orthographic cameras ---------------------------------------------------------------------


def test_orthographic_camera_desc_is_the_aperture_in_metres():
    s = new_stage(mpu=0.01)
    cam = ortho_camera(s, aperture=40.0)
    cam.CreateVerticalApertureAttr(30.0)
    cam.CreateHorizontalApertureOffsetAttr(4.0)
    d = usd.read_stage(s, resolution=(40, 30)).desc["camera"]
    assert d["projection"] == "orthographic"
    # 40 tenths of a unit = 4 units = 0.04 m; the offset is a tenth of the extent.
    assert d["ortho_size"] == pytest.approx(0.04)
    assert d["fov_axis"] == "x"
    assert d["shift"] == pytest.approx([0.1, 0.0])
    assert "fov_deg" not in d


def test_orthographic_render_frames_the_same_rectangle_at_any_distance():
    # A self-lit 1 x 1 square in a 4 x 4 view: exactly the central 4 x 4 pixels of 16 x 16.
    s = new_stage()
    lit = preview_material(s, "/lit", diffuseColor=(0, 0, 0), emissiveColor=(1, 1, 1))
    bind(quad_mesh(s, "/sq", half=0.5), lit)
    cam = ortho_camera(s, height=2.0, aperture=40.0)
    _, near = render(s)
    want = np.zeros((N, N))
    want[6:10, 6:10] = 1.0
    assert np.array_equal(near, want)
    UsdGeom.XformCommonAPI(cam).SetTranslate(Gf.Vec3d(0, 0, 50.0))
    _, far = render(s)
    assert np.array_equal(far, want)


def test_bdpt_is_refused_with_an_orthographic_camera():
    s = new_stage()
    bind(quad_mesh(s, "/sq"), preview_material(s, "/m"))
    ortho_camera(s)
    tr = usd.read_stage(s, resolution=(8, 8))
    tr.desc["integrator"] = {"type": "bdpt"}
    with pytest.raises(covray.SceneError, match="orthographic"):
        covray.Scene.from_dict(tr.desc)


# ---- wrap modes and UsdTransform2d rotation ---------------------------------------------------


def test_rotated_transform2d_renders_rotated(tmp_path):
    # Left texels 51, right 204 (raw: 0.2, 0.8); rotated 90 deg then moved by (1, 0):
    # st = (1 - v, u), so the left texels show where v > 1/2, the image's top half.
    halves_png(tmp_path / "h.png", 51, 204)
    s = new_stage(path=str(tmp_path / "s.usda"))
    bind(plane(s), texture_network(s, "./h.png", xf_rotation=90.0, xf_translation=Gf.Vec2f(1, 0))[0])
    ortho_camera(s)
    s.Save()
    tr, img = render(s)
    t = texture(tr.desc)
    assert (t["uv_scale"], t["uv_rotation_deg"], t["uv_offset"]) == ([1.0, 1.0], 90.0, [1.0, 0.0])
    assert not [x for x in tr.summary.lines() if "rotat" in x]
    assert np.allclose(img[2:6, :], 0.2, atol=1e-3), img
    assert np.allclose(img[10:14, :], 0.8, atol=1e-3), img


def test_wrap_s_and_wrap_t_are_separate_and_black_is_black(tmp_path):
    # uv scaled by (1, 2): st.y in [0, 2]; wrapT black: the top half of the plane is 0.
    halves_png(tmp_path / "h.png", 51, 204)
    s = new_stage(path=str(tmp_path / "s.usda"))
    net = texture_network(s, "./h.png", wrapS="repeat", wrapT="black", xf_scale=Gf.Vec2f(1, 2))
    bind(plane(s), net[0])
    ortho_camera(s)
    s.Save()
    tr, img = render(s)
    t = texture(tr.desc)
    assert (t["wrap"], t["wrap_v"]) == ("repeat", "black")
    assert not tr.summary.lines(), tr.summary.lines()
    assert np.allclose(img[1:6, :], 0.0, atol=1e-4), img
    assert np.allclose(img[10:15, 1:6], 0.2, atol=1e-3), img
    assert np.allclose(img[10:15, 10:15], 0.8, atol=1e-3), img


# ---- UDIM ---------------------------------------------------------------------------------------


def test_udim_set_renders_every_tile_and_names_the_missing_ones(tmp_path):
    # uv [0, 2]^2 covers 1001 (0.2), 1002 (0.8), 1011 (absent: the fallback 0.5), 1012 (0.4);
    # the tiles have different resolutions.
    gray_png(tmp_path / "t.1001.png", [[51] * 4] * 4)
    gray_png(tmp_path / "t.1002.png", [[204] * 16] * 16)
    gray_png(tmp_path / "t.1012.png", [[102] * 2] * 2)
    s = new_stage(path=str(tmp_path / "s.usda"))
    bind(plane(s, uv_max=2.0), texture_network(s, "./t.<UDIM>.png", fallback=(0.5, 0.5, 0.5, 1.0))[0])
    ortho_camera(s)
    s.Save()
    tr, img = render(s)
    t = texture(tr.desc)
    assert t["type"] == "udim"
    assert [x["tile"] for x in t["tiles"]] == [1001, 1002, 1012]
    assert t["tiles"][2]["source"] == {"path": str(tmp_path / "t.1012.png")}
    assert t["missing"] == [0.5, 0.5, 0.5, 1.0]
    (line,) = [x for x in tr.summary.lines() if "UDIM" in x]
    assert "/mat/tex" in line, line
    assert "1011" in line, line
    assert not tr.summary.has_missing
    h = N // 2
    assert np.allclose(img[h:, :h], 0.2, atol=1e-3), img  # bottom left: 1001
    assert np.allclose(img[h:, h:], 0.8, atol=1e-3), img  # bottom right: 1002
    assert np.allclose(img[:h, :h], 0.5, atol=1e-3), img  # top left: 1011, missing
    assert np.allclose(img[:h, h:], 0.4, atol=1e-3), img  # top right: 1012


# ---- UsdPreviewSurface opacity, clearcoat, scale/bias -------------------------------------------


def test_fractional_opacity_shows_the_dome_behind():
    s = new_stage()
    bind(plane(s), preview_material(s, "/mat", diffuseColor=(0, 0, 0), opacity=0.25))
    dome(s, 1.0)
    ortho_camera(s)
    tr, img = render(s, spp=64)
    assert material(tr.desc)["opacity"] == 0.25
    assert "opacity_threshold" not in material(tr.desc)
    # 16 x 16 x 64 Bernoulli(3/4) samples: sigma 0.0034.
    assert img.mean() == pytest.approx(0.75, abs=0.015)


def test_opacity_threshold_cuts_out(tmp_path):
    # Coverage 0 on the left half, 1 on the right; threshold 0.5: the left shows the dome.
    halves_png(tmp_path / "a.png", 0, 255)
    s = new_stage(path=str(tmp_path / "s.usda"))
    mat, sh = texture_network(s, "./a.png", target="opacity", output="r")
    sh.CreateInput("opacityThreshold", Sdf.ValueTypeNames.Float).Set(0.5)
    bind(plane(s), mat)
    dome(s, 1.0)
    ortho_camera(s)
    s.Save()
    tr, img = render(s)
    m = material(tr.desc)
    assert m["opacity"] == {"texture": "/mat/tex", "channel": 0, "scale": 1.0}
    assert m["opacity_threshold"] == 0.5
    assert np.array_equal(img[:, :6], np.ones((N, 6)))
    assert np.array_equal(img[:, 10:], np.zeros((N, 6)))


def test_clearcoat_is_folded_into_the_specular_layer():
    s = new_stage()
    bind(quad_mesh(s, "/m"), preview_material(s, "/mat", clearcoat=1.0, clearcoatRoughness=0.2))
    tr = usd.read_stage(s, resolution=(8, 8))
    # F0 0.04 (ior 1.5) + 0.04 coat: twice the IOR's F0, level 1.
    assert material(tr.desc)["bsdf"]["specular"] == pytest.approx(1.0)
    assert any("clearcoat" in e.kind for e in tr.summary)


def test_scale_and_bias_on_colour_and_scalar_inputs(tmp_path):
    # texel 0.2 (51/255) read as 0.5 * 0.2 + 0.3 = 0.4 by diffuseColor (emission takes no
    # bias), checked on the albedo pass (the base colour), and by roughness (channel g).
    halves_png(tmp_path / "h.png", 51, 51)
    s = new_stage(path=str(tmp_path / "s.usda"))
    mat, sh = texture_network(
        s, "./h.png", target="diffuseColor", scale=(0.5, 0.5, 0.5, 1.0), bias=(0.3, 0.3, 0.3, 0.0)
    )
    sh.CreateInput("roughness", Sdf.ValueTypeNames.Float).ConnectToSource(
        UsdShade.Shader.Get(s, "/mat/tex").ConnectableAPI(), "g"
    )
    bind(plane(s), mat)
    ortho_camera(s)
    s.Save()
    tr = usd.read_stage(s, resolution=(N, N), spp=4)
    bsdf = material(tr.desc)["bsdf"]
    tex = "/mat/tex"
    assert bsdf["base_color"] == {"texture": tex, "scale": [0.5] * 3, "bias": pytest.approx([0.3] * 3)}
    assert bsdf["roughness"] == {"texture": tex, "channel": 1, "scale": 0.5, "bias": pytest.approx(0.3)}
    assert not [x for x in tr.summary.lines() if "bias" in x]
    albedo = covray.render(covray.Scene.from_dict(tr.desc))["albedo"]
    assert np.allclose(albedo[2:-2, 2:-2, :3], 0.5 * 0.2 + 0.3, atol=1e-3), albedo[..., 0]
