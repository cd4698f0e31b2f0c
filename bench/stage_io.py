"""Bench scenes as USD stages: SceneDesc dict -> stage (+ texture files), and back through
``covray.usd`` so that covray and the peers read the same stage.

Conventions (those of ``covray.usd``, docs/usd.md): Z up, metresPerUnit 1; a UsdPreviewSurface
per material (``diffuse`` as the specular workflow with specularColor 0, which covray reads as
exactly Lambertian; ``conductor`` as metallic 1 with diffuseColor = F0); textures as 8-bit PNG
files next to the stage (colour sRGB-encoded, normal maps raw with scale 2 bias -1), the
environment as a Radiance .hdr on a DomeLight turned so its pole is +Z and its image centre +X
(covray's environment frame, rotation 0); emissive meshes ``doubleSided`` when their material
emits from both faces; distant lights as DistantLight (angle 0, intensity = irradiance).

UsdPreviewSurface has no transmission: a ``dielectric`` material is written as opacity 0, ior
1.5, and its exact covray BSDF is kept in the material prim's customData ``bench:bsdf`` (a JSON
string), which ``read_stage`` puts back. covray.usd reports the opacity in its summary; that
line is expected (``EXPECTED_SUMMARY``).
"""

from __future__ import annotations

import json
import math
import struct
import zlib
from pathlib import Path
from typing import Any

import numpy as np

EXPECTED_SUMMARY = ("opacity below 1",)


# ------------------------------------------------------------------------ image files


def write_png(path: Path, img: np.ndarray) -> None:
    """8-bit PNG of an (H, W, C) array in [0, 1] (C = 1 or 3), row 0 at the top; no dependencies."""
    a = np.clip(np.round(np.asarray(img, dtype=np.float64) * 255.0), 0, 255).astype(np.uint8)
    if a.ndim == 2:
        a = a[..., None]
    h, w, c = a.shape
    color_type = {1: 0, 3: 2, 4: 6}[c]
    raw = b"".join(b"\x00" + a[y].tobytes() for y in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(tag + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", crc)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, color_type, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    path.write_bytes(png)


def write_hdr(path: Path, img: np.ndarray) -> None:
    """Radiance RGBE (.hdr, flat scanlines) of an (H, W, 3) linear array, row 0 at the top."""
    a = np.asarray(img, dtype=np.float64)
    h, w, _ = a.shape
    m = a.max(axis=-1)
    e = np.where(m > 1e-32, np.floor(np.log2(np.maximum(m, 1e-32))) + 1, 0)
    scale = np.where(m > 1e-32, 256.0 / np.exp2(e), 0.0)
    rgbe = np.zeros((h, w, 4), dtype=np.uint8)
    rgbe[..., :3] = np.clip(np.floor(a * scale[..., None]), 0, 255).astype(np.uint8)
    rgbe[..., 3] = np.where(m > 1e-32, e + 128, 0).astype(np.uint8)
    header = f"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {h} +X {w}\n".encode()
    path.write_bytes(header + rgbe.tobytes())


def srgb_encode(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def texture_image(tex: dict) -> np.ndarray:
    """The texels of an inline image texture, or a procedural checker baked at 4 texels per check."""
    if tex["type"] == "checker":
        cu, cv = tex["checks"]
        n = 4
        u = (np.arange(cu * n) // n) % 2
        v = (np.arange(cv * n) // n) % 2
        par = (v[::-1, None] + u[None, :]) % 2  # row 0 at the top; uv (0, 0) is bottom-left
        c0, c1 = np.asarray(tex["color0"], float), np.asarray(tex["color1"], float)
        return np.where(par[..., None] == 0, c0, c1)
    src = tex["source"]["inline"]
    return np.asarray(src["data"], dtype=np.float64).reshape(src["height"], src["width"], src["channels"])


# ------------------------------------------------------------------------ writing


def _look_at_matrix(origin, target, up) -> np.ndarray:
    o, t, u = (np.asarray(v, dtype=np.float64) for v in (origin, target, up))
    f = t - o
    f /= np.linalg.norm(f)
    r = np.cross(f, u)
    r /= np.linalg.norm(r)
    uu = np.cross(r, f)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = r, uu, -f, o  # column vectors: camera looks down -Z
    return m


def _frame_z(direction) -> np.ndarray:
    """A rotation (column-vector 4x4) whose local +Z is `direction`."""
    z = np.asarray(direction, dtype=np.float64)
    z /= np.linalg.norm(z)
    a = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(a, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, y, z
    return m


def _gf(m: np.ndarray) -> Any:
    from pxr import Gf

    return Gf.Matrix4d(*[float(v) for v in np.asarray(m).T.ravel()])  # USD: row vectors


def write_stage(desc: dict, folder: Path | str, name: str) -> Path:
    """Writes `desc` as FOLDER/NAME.usdc (binary: the meshes are large) with its textures as files; "
    "returns the stage path."""
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdRender, UsdShade, Vt

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.usdc"
    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())

    textures = {t["name"]: t for t in desc.get("textures", [])}
    tex_files: dict[str, str] = {}

    def tex_file(tname: str, raw: bool) -> str:
        if tname not in tex_files:
            img = texture_image(textures[tname])
            fname = f"{name}_{tname}.png"
            write_png(folder / fname, img if raw else srgb_encode(img))
            tex_files[tname] = f"./{fname}"
        return tex_files[tname]

    def uv_texture(mat_path: str, label: str, tname: str, raw: bool) -> Any:
        reader = stage.GetPrimAtPath(f"{mat_path}/st")
        if not reader:
            r = UsdShade.Shader.Define(stage, f"{mat_path}/st")
            r.CreateIdAttr("UsdPrimvarReader_float2")
            r.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
            r.CreateOutput("result", Sdf.ValueTypeNames.Float2)
            reader = r.GetPrim()
        tex = textures[tname]
        sh = UsdShade.Shader.Define(stage, f"{mat_path}/{label}")
        sh.CreateIdAttr("UsdUVTexture")
        sh.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(tex_file(tname, raw))
        sh.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("raw" if raw else "sRGB")
        wrap = tex.get("wrap", "repeat")
        wrap = {"clamp": "clamp", "mirror": "mirror"}.get(wrap, "repeat")
        sh.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set(wrap)
        sh.CreateInput("wrapT", Sdf.ValueTypeNames.Token).Set(wrap)
        sh.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(
            UsdShade.Shader(reader).ConnectableAPI(), "result"
        )
        if raw:
            sh.CreateInput("scale", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(2, 2, 2, 1))
            sh.CreateInput("bias", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(-1, -1, -1, 0))
        sh.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
        return sh

    def color_in(sh: Any, mat_path: str, inp: str, value: Any, label: str) -> None:
        i = sh.CreateInput(inp, Sdf.ValueTypeNames.Color3f)
        if isinstance(value, dict):
            t = uv_texture(mat_path, label, value["texture"], raw=False)
            i.ConnectToSource(t.ConnectableAPI(), "rgb")
        else:
            v = [float(value)] * 3 if np.isscalar(value) else [float(x) for x in value]
            i.Set(Gf.Vec3f(*v))

    materials: dict[str, Any] = {}
    for m in desc.get("materials", []):
        mp = f"/World/Looks/{m['name']}"
        mat = UsdShade.Material.Define(stage, mp)
        sh = UsdShade.Shader.Define(stage, f"{mp}/surface")
        sh.CreateIdAttr("UsdPreviewSurface")
        b = m["bsdf"]
        f = Sdf.ValueTypeNames.Float
        if b["type"] == "diffuse":
            color_in(sh, mp, "diffuseColor", b.get("reflectance", 0.5), "albedo")
            sh.CreateInput("useSpecularWorkflow", Sdf.ValueTypeNames.Int).Set(1)
            sh.CreateInput("specularColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0, 0, 0))
        elif b["type"] == "conductor":
            f0 = b.get("fresnel", {}).get("schlick", 1.0)
            color_in(sh, mp, "diffuseColor", f0, "f0")
            sh.CreateInput("metallic", f).Set(1.0)
            sh.CreateInput("roughness", f).Set(float(b.get("roughness", 0.0)))
        elif b["type"] == "dielectric":
            sh.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(1, 1, 1))
            sh.CreateInput("opacity", f).Set(0.0)
            sh.CreateInput("ior", f).Set(float(b.get("ior", 1.5)))
            sh.CreateInput("roughness", f).Set(float(b.get("roughness", 0.0)))
            mat.GetPrim().SetCustomDataByKey("bench:bsdf", json.dumps(b))
        else:
            raise ValueError(
                f"write_stage: material {m['name']!r}: bsdf type {b['type']!r} has no bench mapping"
            )
        if "emission" in m:
            color_in(sh, mp, "emissiveColor", m["emission"], "emission")
        if "normal_map" in m:
            nm = m["normal_map"]
            if abs(float(nm.get("strength", 1.0)) - 1.0) > 1e-9:
                # strength k: scale (2k, 2k, 2) bias (-k, -k, -1) (docs/usd.md).
                t = uv_texture(mp, "normal_map", nm["texture"], raw=True)
                k = float(nm["strength"])
                t.GetInput("scale").Set(Gf.Vec4f(2 * k, 2 * k, 2, 1))
                t.GetInput("bias").Set(Gf.Vec4f(-k, -k, -1, 0))
            else:
                t = uv_texture(mp, "normal_map", nm["texture"], raw=True)
            sh.CreateInput("normal", Sdf.ValueTypeNames.Normal3f).ConnectToSource(t.ConnectableAPI(), "rgb")
        mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
        materials[m["name"]] = (mat, m)

    meshes = {m["name"]: m for m in desc.get("meshes", [])}
    for k, inst in enumerate(desc.get("instances", [])):
        md = meshes[inst["mesh"]]
        prim_name = (
            inst["mesh"]
            if sum(i["mesh"] == inst["mesh"] for i in desc["instances"]) == 1
            else f"{inst['mesh']}_{k}"
        )
        g = UsdGeom.Mesh.Define(stage, f"/World/Geom/{prim_name}")
        pts = np.asarray(md["positions"], dtype=np.float32).reshape(-1, 3)
        idx = np.asarray(md["indices"], dtype=np.int32)
        g.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts))
        g.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(idx) // 3, 3, dtype=np.int32)))
        g.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(idx))
        g.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        if md.get("normals") is not None:
            g.CreateNormalsAttr(
                Vt.Vec3fArray.FromNumpy(np.asarray(md["normals"], dtype=np.float32).reshape(-1, 3))
            )
            g.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
        if md.get("uvs") is not None:
            st = UsdGeom.PrimvarsAPI(g).CreatePrimvar(
                "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex
            )
            st.Set(Vt.Vec2fArray.FromNumpy(np.asarray(md["uvs"], dtype=np.float32).reshape(-1, 2)))
        if "transform" in inst:
            g.AddTransformOp().Set(_gf(np.asarray(inst["transform"], dtype=np.float64).reshape(4, 4)))
        mat, mdesc = materials[inst["materials"][0]]
        if mdesc.get("emission_two_sided"):
            g.CreateDoubleSidedAttr(True)
        UsdShade.MaterialBindingAPI.Apply(g.GetPrim()).Bind(mat)

    for k, light in enumerate(desc.get("lights", [])):
        if light["type"] != "distant":
            raise ValueError(f"write_stage: light {k}: type {light['type']!r} has no bench mapping")
        dl = UsdLux.DistantLight.Define(stage, f"/World/Lights/distant{k}")
        irr = np.asarray(light["irradiance"], dtype=np.float64)
        s = float(irr.max())
        dl.CreateIntensityAttr(s)
        dl.CreateColorAttr(Gf.Vec3f(*(irr / s)))
        dl.CreateAngleAttr(0.0)
        dl.CreateNormalizeAttr(True)
        dl.AddTransformOp().Set(_gf(_frame_z(-np.asarray(light["direction"], dtype=np.float64))))

    w = desc.get("world", {"type": "none"})
    if w["type"] == "constant":
        rad = np.asarray(w["radiance"], dtype=np.float64) * np.ones(3)
        s = float(rad.max())
        dome = UsdLux.DomeLight.Define(stage, "/World/Lights/dome")
        dome.CreateIntensityAttr(s)
        dome.CreateColorAttr(Gf.Vec3f(*(rad / s)))
    elif w["type"] == "environment":
        dome = UsdLux.DomeLight.Define(stage, "/World/Lights/dome")
        fname = f"{name}_{w['texture']}.hdr"
        write_hdr(folder / fname, texture_image(textures[w["texture"]]))
        dome.CreateTextureFileAttr(Sdf.AssetPath(f"./{fname}"))
        dome.CreateTextureFormatAttr("latlong")
        dome.CreateIntensityAttr(float(w.get("strength", 1.0)))
        # Dome frame (+Y pole, centre +Z) onto covray's (+Z pole, centre +X): local X->Y, Y->Z, Z->X.
        rot = np.eye(4)
        rot[:3, :3] = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], dtype=np.float64)
        dome.AddTransformOp().Set(_gf(rot))

    cam_d = desc["camera"]
    la = cam_d["placement"]["look_at"]
    cam = UsdGeom.Camera.Define(stage, "/World/camera")
    focal = 50.0
    width, height = desc["film"]["width"], desc["film"]["height"]
    hap = 2 * focal * math.tan(math.radians(cam_d["fov_deg"]) / 2)
    if cam_d.get("fov_axis", "x") != "x":
        raise ValueError("write_stage: only fov_axis 'x' cameras have a bench mapping")
    cam.CreateFocalLengthAttr(focal)
    cam.CreateHorizontalApertureAttr(hap)
    cam.CreateVerticalApertureAttr(hap * height / width)
    cam.CreateClippingRangeAttr(Gf.Vec2f(1e-4, 1e7))
    cam.AddTransformOp().Set(_gf(_look_at_matrix(la["origin"], la["target"], la.get("up", [0, 0, 1]))))
    rs = UsdRender.Settings(stage.DefinePrim("/Render/settings", "RenderSettings"))
    rs.CreateResolutionAttr(Gf.Vec2i(width, height))
    rs.CreateCameraRel().SetTargets([cam.GetPath()])
    stage.SetMetadata("renderSettingsPrimPath", "/Render/settings")
    integ = desc.get("integrator", {})
    layer.customLayerData = {
        "bench:max_depth": int(integ.get("max_depth", 8)),
        "bench:rr_depth": int(integ.get("rr_depth", 5)),
    }
    layer.Export(str(path))
    return path


# ------------------------------------------------------------------------ reading


def read_stage(path: Path | str, res: int | None = None) -> tuple[dict, list[str]]:
    """The SceneDesc covray renders for the stage at `path` (covray.usd, then the bench's
    customData: exact dielectric BSDFs, max depth, box pixel filter) and the summary lines that
    are not expected."""
    from pxr import Sdf, Usd

    from covray import usd

    tr = usd.read_stage(str(path), resolution=(res, res) if res else None)
    desc = tr.desc
    stage = Usd.Stage.Open(str(path))
    for m in desc["materials"]:
        prim = stage.GetPrimAtPath(Sdf.Path(m["name"].split("#")[0])) if m["name"].startswith("/") else None
        if prim and prim.GetCustomDataByKey("bench:bsdf"):
            m["bsdf"] = json.loads(prim.GetCustomDataByKey("bench:bsdf"))
    data = stage.GetRootLayer().customLayerData
    desc["integrator"] = {
        "type": "pt",
        "max_depth": int(data.get("bench:max_depth", 8)),
        "rr_depth": int(data.get("bench:rr_depth", 5)),
    }
    desc["film"]["filter"] = {"type": "box", "radius": 0.5}
    lines = [ln for ln in tr.summary.lines() if not any(e in ln for e in EXPECTED_SUMMARY)]
    return desc, lines


def counts(desc: dict) -> dict[str, int]:
    """What must survive the round trip: meshes, instances, triangles, distinct bound materials,
    emissive instances, image textures, lights and whether there is an environment."""
    mats = {m["name"]: m for m in desc.get("materials", [])}
    bound = {n for i in desc.get("instances", []) for n in i["materials"]}
    tris = {m["name"]: np.asarray(m["indices"]).size // 3 for m in desc.get("meshes", [])}
    world = desc.get("world", {"type": "none"})["type"]
    return {
        "meshes": len(desc.get("meshes", [])),
        "instances": len(desc.get("instances", [])),
        "triangles": sum(tris[i["mesh"]] for i in desc.get("instances", [])),
        "materials": len(bound),
        "emissive_instances": sum(
            1 for i in desc.get("instances", []) if "emission" in mats[i["materials"][0]]
        ),
        "normal_mapped": sum(1 for n in bound if "normal_map" in mats[n]),
        "textures": len(desc.get("textures", [])),
        "lights": len(desc.get("lights", [])),
        "world": {"none": 0, "constant": 1, "environment": 2}.get(world, 3),
    }
