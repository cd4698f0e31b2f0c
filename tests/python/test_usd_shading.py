"""UsdShade: bindings, UsdPreviewSurface parameters, UsdUVTexture / UsdTransform2d / primvar
readers, missing textures, unknown shaders, and the unsupported-feature summary."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, UsdShade

from covray import usd
from usd_helpers import bind, instance_of, new_stage, preview_material, quad_mesh


def png(path: Path, w: int = 4, h: int = 4, value: int = 128) -> Path:
    raw = b"".join(b"\x00" + bytes([value, value, value]) * w for _ in range(h))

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


def read(stage):
    return usd.read_stage(stage, resolution=(8, 8))


def material(desc, name):
    return next(m for m in desc["materials"] if m["name"] == name)


def textured(stage, tex_file: str, **tex_inputs):
    mat = UsdShade.Material.Define(stage, "/mat")
    sh = UsdShade.Shader.Define(stage, "/mat/pbs")
    sh.CreateIdAttr("UsdPreviewSurface")
    rd = UsdShade.Shader.Define(stage, "/mat/uv")
    rd.CreateIdAttr("UsdPrimvarReader_float2")
    rd.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("myuv")
    xf = UsdShade.Shader.Define(stage, "/mat/xf")
    xf.CreateIdAttr("UsdTransform2d")
    xf.CreateInput("in", Sdf.ValueTypeNames.Float2).ConnectToSource(rd.ConnectableAPI(), "result")
    xf.CreateInput("scale", Sdf.ValueTypeNames.Float2).Set(Gf.Vec2f(4, 2))
    xf.CreateInput("translation", Sdf.ValueTypeNames.Float2).Set(Gf.Vec2f(0.25, 0.5))
    tex = UsdShade.Shader.Define(stage, "/mat/tex")
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(tex_file)
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(xf.ConnectableAPI(), "result")
    for k, v in tex_inputs.items():
        t = Sdf.ValueTypeNames.Token if isinstance(v, str) else Sdf.ValueTypeNames.Float4
        tex.CreateInput(k, t).Set(v)
    sh.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(tex.ConnectableAPI(), "rgb")
    sh.CreateInput("roughness", Sdf.ValueTypeNames.Float).ConnectToSource(tex.ConnectableAPI(), "g")
    mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
    m = quad_mesh(stage, "/m")
    from pxr import UsdGeom

    UsdGeom.PrimvarsAPI(m).CreatePrimvar("myuv", Sdf.ValueTypeNames.TexCoord2fArray, "vertex").Set(
        [(0, 0), (1, 0), (1, 1), (0, 1)]
    )
    bind(m, mat)
    return mat


def test_preview_surface_parameters_map_to_principled():
    s = new_stage()
    bind(
        quad_mesh(s, "/m"),
        preview_material(
            s,
            "/mat",
            diffuseColor=(0.5, 0.25, 0.125),
            metallic=0.75,
            roughness=0.3,
            ior=1.33,
            emissiveColor=(2.0, 1.0, 0.0),
        ),
    )
    d = read(s).desc
    m = material(d, "/mat")
    assert m["bsdf"] == {
        "type": "principled",
        "base_color": [0.5, 0.25, 0.125],
        "metallic": 0.75,
        "roughness": 0.30000001192092896,
        "ior": 1.3300000429153442,
    }
    assert m["emission"] == [2.0, 1.0, 0.0]
    assert instance_of(d, "/m")["materials"] == ["/mat"]


def test_zero_specular_is_lambertian_and_specular_workflow_scales_f0():
    s = new_stage()
    bind(
        quad_mesh(s, "/a"),
        preview_material(
            s, "/diffuse", diffuseColor=(0.7, 0.7, 0.7), useSpecularWorkflow=1, specularColor=(0.0, 0.0, 0.0)
        ),
    )
    bind(
        quad_mesh(s, "/b"),
        preview_material(s, "/spec", useSpecularWorkflow=1, specularColor=(0.08, 0.08, 0.08)),
    )
    d = read(s).desc
    assert material(d, "/diffuse")["bsdf"] == {"type": "diffuse", "reflectance": [0.699999988079071] * 3}
    spec = material(d, "/spec")["bsdf"]
    # F0 of ior 1.5 is 0.04; covray's specular level 0.5 keeps it, so 0.08 is level 1.
    assert np.isclose(spec["specular"], 1.0, rtol=1e-5)


def test_texture_uv_transform_color_space_and_outputs(tmp_path):
    png(tmp_path / "t.png")
    s = new_stage(path=str(tmp_path / "s.usda"))
    textured(s, "./t.png", wrapS="mirror", wrapT="mirror", sourceColorSpace="raw", scale=Gf.Vec4f(2, 3, 4, 1))
    s.Save()
    tr = read(s)
    d = tr.desc
    (tex,) = d["textures"]
    assert tex["source"] == {"path": str(tmp_path / "t.png")}
    assert tex["color_space"] == "raw"
    assert tex["wrap"] == "mirror"
    assert tex["uv_scale"] == [4.0, 2.0]
    assert tex["uv_offset"] == [0.25, 0.5]
    bsdf = material(d, "/mat")["bsdf"]
    assert bsdf["base_color"] == {"texture": tex["name"], "scale": [2.0, 3.0, 4.0]}
    assert bsdf["roughness"] == {"texture": tex["name"], "channel": 1, "scale": 3.0}
    # The mesh exports the primvar the material reads.
    assert np.asarray(d["meshes"][0]["uvs"]).reshape(-1, 2).tolist()[2] == [1.0, 1.0]
    assert [e.kind for e in tr.summary if "camera" not in e.kind] == [], tr.summary.lines()


def test_auto_color_space_is_srgb_for_8_bit_colour(tmp_path):
    png(tmp_path / "t.png")
    s = new_stage(path=str(tmp_path / "s.usda"))
    textured(s, "./t.png")
    assert read(s).desc["textures"][0]["color_space"] == "srgb"


def test_missing_texture_uses_the_fallback_and_is_reported(tmp_path):
    s = new_stage(path=str(tmp_path / "s.usda"))
    textured(s, "./nope.png", fallback=Gf.Vec4f(0.1, 0.2, 0.3, 1.0))
    tr = read(s)
    bsdf = material(tr.desc, "/mat")["bsdf"]
    assert np.allclose(bsdf["base_color"], [0.1, 0.2, 0.3])
    assert np.isclose(bsdf["roughness"], 0.2)
    assert tr.summary.has_missing
    (line,) = [x for x in tr.summary.lines() if "missing textures" in x]
    assert "/mat/tex" in line
    assert "nope.png" in line


def test_udim_sets_resolve_to_every_tile(tmp_path):
    png(tmp_path / "t.1001.png")
    png(tmp_path / "t.1002.png")
    s = new_stage(path=str(tmp_path / "s.usda"))
    textured(s, "./t.<UDIM>.png")
    tr = read(s)
    (tex,) = tr.desc["textures"]
    assert tex["type"] == "udim"
    assert [t["tile"] for t in tex["tiles"]] == [1001, 1002]
    assert tex["tiles"][1]["source"] == {"path": str(tmp_path / "t.1002.png")}
    assert not any("UDIM" in x for x in tr.summary.lines())
    assert not tr.summary.has_missing


def test_unknown_shaders_fall_back_and_are_reported():
    s = new_stage()
    mat = UsdShade.Material.Define(s, "/mat")
    sh = UsdShade.Shader.Define(s, "/mat/weird")
    sh.CreateIdAttr("ND_standard_surface_surfaceshader")
    mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
    bind(quad_mesh(s, "/m"), mat)
    tr = read(s)
    assert material(tr.desc, "/mat")["bsdf"]["base_color"] == [0.18, 0.18, 0.18]
    assert tr.summary.has_missing
    assert any("/mat/weird" in x and "ND_standard_surface" in x for x in tr.summary.lines())


def test_unsupported_inputs_are_listed_once_per_kind_with_paths():
    s = new_stage()
    for k in range(3):
        bind(quad_mesh(s, f"/m{k}"), preview_material(s, f"/mat{k}", opacity=0.5, clearcoat=1.0))
    tr = read(s)
    assert not tr.summary.has_missing
    kinds = {e.kind: e.paths for e in tr.summary}
    coat = "clearcoat (folded into the specular layer: F0 + 0.04 clearcoat; clearcoatRoughness not used)"
    assert kinds[coat] == ["/mat0/pbs", "/mat1/pbs", "/mat2/pbs"]


def test_display_color_colours_unbound_prims():
    s = new_stage()
    m = quad_mesh(s, "/m")
    m.CreateDisplayColorPrimvar().Set([(0.25, 0.5, 0.75)])
    d = read(s).desc
    name = instance_of(d, "/m")["materials"][0]
    assert material(d, name)["bsdf"]["base_color"] == [0.25, 0.5, 0.75]
