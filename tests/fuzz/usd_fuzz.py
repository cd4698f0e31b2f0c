"""A seeded mutation fuzzer for the USD front end: damaged stages through ``covray render``.

    python tests/fuzz/usd_fuzz.py [--cases 1000] [--first-seed 0] [--jobs 2] [--out DIR]

Each case builds one stage that uses every prim type and shader input the reader supports
(meshes with indexed primvars, normals, uvs and a GeomSubset; Sphere, Cube, Cylinder, Cone,
Capsule and Plane; a PointInstancer; a UsdPreviewSurface network with colour, roughness,
metallic, opacity, normal and displacement maps, a UsdTransform2d and a primvar reader; a
displayColor; every UsdLux light type, the dome textured; a camera and RenderSettings), applies
one to three mutations drawn from the case's seed, and renders it at 16x16, 1 or 2 spp with a
random integrator. Mutations: non-finite and extreme floats in any attribute, truncated and
padded arrays, out-of-range and negative indices, attributes re-authored with another type,
broken and cyclic connections, garbage, truncated, empty and huge-header image files, a folder
where a texture file should be, singular and NaN transforms, deleted prims, broken references.

A case passes when the render ends within ``TIMEOUT`` seconds with exit 0 or 2 and a finite
image, or with exit 1 and a message of covray's (``covray: error: ...``). A traceback, a panic
(caught or not), a signal, a timeout or a NaN/Inf pixel fails it. The failures are printed with
their seed, mutations and the end of stderr; ``--out`` keeps every failing stage.
"""

from __future__ import annotations

import argparse
import math
import random
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

TIMEOUT = 120.0
INTEGRATORS = ("pt", "cpt", "bdpt", "cbdpt", "auto")
EXTREMES = (math.nan, math.inf, -math.inf, 1e30, -1e30, 3.4e38, 1e-45, 0.0, -1.0, 1e12)


def _png(path: Path, w: int, h: int, channels: int, seed: int) -> None:
    rng = random.Random(seed)
    rows = b"".join(b"\x00" + bytes(rng.randrange(256) for _ in range(w * channels)) for _ in range(h))
    kind = {1: 0, 3: 2, 4: 6}[channels]

    def chunk(tag: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
        )

    ihdr = struct.pack(">IIBBBBB", w, h, 8, kind, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", ihdr)
        + chunk(b"IDAT", zlib.compress(rows))
        + chunk(b"IEND", b"")
    )


def build_stage(folder: Path) -> Path:
    """The undamaged stage (Z up, metres) and its textures."""
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdRender, UsdShade, Vt

    tex = folder / "tex"
    tex.mkdir()
    for name, ch in (("color", 3), ("rough", 1), ("normal", 3), ("height", 1), ("alpha", 4), ("dome", 3)):
        _png(tex / f"{name}.png", 8, 8, ch, hash(name) & 0xFFFF)
    path = folder / "stage.usda"
    s = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(s, "Z")
    UsdGeom.SetStageMetersPerUnit(s, 1.0)
    UsdGeom.Xform.Define(s, "/World")
    # Material network.
    mat = UsdShade.Material.Define(s, "/World/Looks/Mat")
    pbs = UsdShade.Shader.Define(s, "/World/Looks/Mat/pbs")
    pbs.CreateIdAttr("UsdPreviewSurface")
    reader = UsdShade.Shader.Define(s, "/World/Looks/Mat/uv")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
    xf = UsdShade.Shader.Define(s, "/World/Looks/Mat/place")
    xf.CreateIdAttr("UsdTransform2d")
    xf.CreateInput("in", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(), "result")
    xf.CreateInput("scale", Sdf.ValueTypeNames.Float2).Set(Gf.Vec2f(2, 2))
    xf.CreateInput("rotation", Sdf.ValueTypeNames.Float).Set(10.0)
    st = xf.CreateOutput("result", Sdf.ValueTypeNames.Float2)

    def texture(name: str, file: str, out: str, raw: bool) -> object:
        t = UsdShade.Shader.Define(s, f"/World/Looks/Mat/{name}")
        t.CreateIdAttr("UsdUVTexture")
        t.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(f"./tex/{file}.png")
        t.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(st)
        t.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set("repeat")
        t.CreateInput("wrapT", Sdf.ValueTypeNames.Token).Set("mirror")
        if raw:
            t.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("raw")
        if name == "normal_tex":
            t.CreateInput("scale", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(2, 2, 2, 1))
            t.CreateInput("bias", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(-1, -1, -1, 0))
        kind = Sdf.ValueTypeNames.Float3 if out == "rgb" else Sdf.ValueTypeNames.Float
        return t.CreateOutput(out, kind)

    pbs.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        texture("color_tex", "color", "rgb", False)
    )
    pbs.CreateInput("roughness", Sdf.ValueTypeNames.Float).ConnectToSource(
        texture("rough_tex", "rough", "r", True)
    )
    pbs.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(0.3)
    pbs.CreateInput("normal", Sdf.ValueTypeNames.Normal3f).ConnectToSource(
        texture("normal_tex", "normal", "rgb", True)
    )
    pbs.CreateInput("displacement", Sdf.ValueTypeNames.Float).ConnectToSource(
        texture("height_tex", "height", "r", True)
    )
    pbs.CreateInput("opacity", Sdf.ValueTypeNames.Float).ConnectToSource(
        texture("alpha_tex", "alpha", "a", False)
    )
    pbs.CreateInput("opacityThreshold", Sdf.ValueTypeNames.Float).Set(0.3)
    pbs.CreateInput("ior", Sdf.ValueTypeNames.Float).Set(1.4)
    pbs.CreateInput("clearcoat", Sdf.ValueTypeNames.Float).Set(0.2)
    pbs.CreateInput("emissiveColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.01, 0.0, 0.0))
    mat.CreateSurfaceOutput().ConnectToSource(pbs.ConnectableAPI(), "surface")
    mat.CreateDisplacementOutput().ConnectToSource(pbs.ConnectableAPI(), "displacement")
    plain = UsdShade.Material.Define(s, "/World/Looks/Plain")
    pp = UsdShade.Shader.Define(s, "/World/Looks/Plain/pbs")
    pp.CreateIdAttr("UsdPreviewSurface")
    dc = UsdShade.Shader.Define(s, "/World/Looks/Plain/dc")
    dc.CreateIdAttr("UsdPrimvarReader_float3")
    dc.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("displayColor")
    pp.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(dc.ConnectableAPI(), "result")
    pp.CreateInput("useSpecularWorkflow", Sdf.ValueTypeNames.Int).Set(1)
    pp.CreateInput("specularColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.2, 0.2, 0.2))
    plain.CreateSurfaceOutput().ConnectToSource(pp.ConnectableAPI(), "surface")
    # A grid mesh: indexed uvs, vertex normals, a subset, displayColor.
    n = 3
    pts = [(x - 1.5, y - 1.5, 0.0) for y in range(n + 1) for x in range(n + 1)]
    counts = [4] * (n * n)
    idx = [
        i
        for y in range(n)
        for x in range(n)
        for i in (y * (n + 1) + x, y * (n + 1) + x + 1, (y + 1) * (n + 1) + x + 1, (y + 1) * (n + 1) + x)
    ]
    grid = UsdGeom.Mesh.Define(s, "/World/Grid")
    grid.CreatePointsAttr(pts)
    grid.CreateFaceVertexCountsAttr(counts)
    grid.CreateFaceVertexIndicesAttr(idx)
    grid.CreateSubdivisionSchemeAttr("none")
    grid.CreateNormalsAttr([(0, 0, 1)] * len(pts))
    grid.SetNormalsInterpolation("vertex")
    pv = UsdGeom.PrimvarsAPI(grid).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, "vertex")
    pv.Set(Vt.Vec2fArray([(0, 0), (1, 0), (1, 1), (0, 1)]))
    pv.SetIndices(Vt.IntArray([k % 4 for k in range(len(pts))]))
    UsdGeom.PrimvarsAPI(grid).CreatePrimvar("displayColor", Sdf.ValueTypeNames.Color3fArray, "constant").Set(
        [(0.2, 0.5, 0.8)]
    )
    UsdShade.MaterialBindingAPI.Apply(grid.GetPrim()).Bind(mat)
    sub = UsdGeom.Subset.Define(s, "/World/Grid/half")
    sub.CreateElementTypeAttr("face")
    sub.CreateIndicesAttr([0, 1, 2, 3])
    sub.CreateFamilyNameAttr("materialBind")
    UsdShade.MaterialBindingAPI.Apply(sub.GetPrim()).Bind(plain)
    # Implicit shapes.
    for k, (t, cls) in enumerate(
        (("Sphere", UsdGeom.Sphere), ("Cube", UsdGeom.Cube), ("Cylinder", UsdGeom.Cylinder),
         ("Cone", UsdGeom.Cone), ("Capsule", UsdGeom.Capsule), ("Plane", UsdGeom.Plane))
    ):  # fmt: skip
        g = cls.Define(s, f"/World/{t}")
        UsdGeom.XformCommonAPI(g).SetTranslate(Gf.Vec3d(-1.2 + 0.5 * k, 0.8, 0.2))
        UsdGeom.XformCommonAPI(g).SetScale(Gf.Vec3f(0.15))
        UsdShade.MaterialBindingAPI.Apply(g.GetPrim()).Bind(plain if k % 2 else mat)
    # A PointInstancer of a small cube.
    pi = UsdGeom.PointInstancer.Define(s, "/World/Scatter")
    proto = UsdGeom.Cube.Define(s, "/World/Scatter/Protos/box")
    proto.CreateSizeAttr(0.1)
    pi.CreatePrototypesRel().SetTargets([proto.GetPath()])
    pi.CreateProtoIndicesAttr([0, 0, 0])
    pi.CreatePositionsAttr([(0.5, -0.5, 0.1), (0.7, -0.5, 0.1), (0.9, -0.5, 0.1)])
    pi.CreateOrientationsAttr([Gf.Quath(1, 0, 0, 0)] * 3)
    pi.CreateScalesAttr([(1, 1, 1)] * 3)
    # Lights.
    dome = UsdLux.DomeLight.Define(s, "/World/Dome")
    dome.CreateIntensityAttr(0.5)
    dome.CreateTextureFileAttr("./tex/dome.png")
    rect = UsdLux.RectLight.Define(s, "/World/Rect")
    rect.CreateIntensityAttr(5.0)
    rect.CreateWidthAttr(0.5)
    rect.CreateHeightAttr(0.5)
    UsdGeom.XformCommonAPI(rect).SetTranslate(Gf.Vec3d(0, 0, 2))
    sph = UsdLux.SphereLight.Define(s, "/World/Bulb")
    sph.CreateIntensityAttr(3.0)
    sph.CreateRadiusAttr(0.1)
    UsdGeom.XformCommonAPI(sph).SetTranslate(Gf.Vec3d(1, 1, 1))
    disk = UsdLux.DiskLight.Define(s, "/World/Disk")
    disk.CreateIntensityAttr(2.0)
    UsdGeom.XformCommonAPI(disk).SetTranslate(Gf.Vec3d(-1, 1, 1.5))
    cyl = UsdLux.CylinderLight.Define(s, "/World/Tube")
    cyl.CreateIntensityAttr(1.0)
    UsdGeom.XformCommonAPI(cyl).SetTranslate(Gf.Vec3d(0, -1, 1.2))
    sun = UsdLux.DistantLight.Define(s, "/World/Sun")
    sun.CreateIntensityAttr(1.0)
    sun.CreateAngleAttr(1.0)
    spot = UsdLux.SphereLight.Define(s, "/World/Spot")
    spot.CreateIntensityAttr(4.0)
    spot.CreateTreatAsPointAttr(True)
    UsdLux.ShapingAPI.Apply(spot.GetPrim()).CreateShapingConeAngleAttr(30.0)
    UsdGeom.XformCommonAPI(spot).SetTranslate(Gf.Vec3d(0.5, 0.5, 1.5))
    # Camera and settings.
    cam = UsdGeom.Camera.Define(s, "/World/Cam")
    UsdGeom.XformCommonAPI(cam).SetTranslate(Gf.Vec3d(0, 0, 4))
    cam.CreateFocalLengthAttr(30.0)
    settings = UsdRender.Settings.Define(s, "/Render/Settings")
    settings.CreateResolutionAttr(Gf.Vec2i(16, 16))
    settings.CreateCameraRel().SetTargets([cam.GetPath()])
    s.GetRootLayer().Save()
    return path


@dataclass
class Case:
    seed: int
    mutations: list[str] = field(default_factory=list)
    integrator: str = "pt"
    spp: int = 1


def _attributes(layer: object) -> list[object]:
    from pxr import Sdf

    out: list[object] = []

    def visit(p: object) -> None:
        spec = layer.GetObjectAtPath(p)
        if isinstance(spec, Sdf.AttributeSpec):
            out.append(spec)

    layer.Traverse(Sdf.Path.absoluteRootPath, visit)
    return out


def _prims(layer: object) -> list[object]:
    from pxr import Sdf

    out: list[object] = []

    def visit(p: object) -> None:
        spec = layer.GetObjectAtPath(p)
        if isinstance(spec, Sdf.PrimSpec) and p.pathString.count("/") >= 2:
            out.append(spec)

    layer.Traverse(Sdf.Path.absoluteRootPath, visit)
    return out


def _value_like(rng: random.Random, value: object, attr_type: object) -> object:
    """A damaged value of the same type as `value` (float-valued types only)."""
    x = rng.choice(EXTREMES)
    if isinstance(value, float):
        return x
    if hasattr(value, "__len__") and len(value) and not isinstance(value, str):
        items = list(value)
        k = rng.randrange(len(items))
        first = items[k]
        if isinstance(first, (int, float)) and not isinstance(first, bool):
            items[k] = x if isinstance(first, float) else rng.choice((-1, -(2**31), 2**31 - 1, 10**6))
        elif hasattr(first, "__len__") and not isinstance(first, str):
            comps = list(first)
            comps[rng.randrange(len(comps))] = x
            items[k] = type(first)(*comps)
        try:
            return type(value)(items)
        except Exception:
            return value
    return value


def mutate(layer: object, folder: Path, rng: random.Random) -> str:
    """Applies one random mutation to the stage's root layer (and files); returns what it did."""
    from pxr import Sdf

    attrs = _attributes(layer)
    kind = rng.choice(
        ("extreme", "extreme", "array_length", "index", "retype", "retype", "connection", "image",
         "transform", "delete", "reference")
    )  # fmt: skip
    if kind == "extreme":
        a = rng.choice([a for a in attrs if a.default is not None and not isinstance(a.default, str)])
        a.default = _value_like(rng, a.default, a.typeName)
        return f"extreme value in {a.path}"
    if kind == "array_length":
        arrays = [a for a in attrs if a.typeName.isArray and a.default is not None and len(a.default)]
        a = rng.choice(arrays)
        items = list(a.default)
        if rng.random() < 0.5:
            items = items[: rng.randrange(len(items))]
        else:
            items = items + items[: rng.randrange(1, len(items) + 1)]
        a.default = type(a.default)(items)
        return f"{len(items)} items in {a.path}"
    if kind == "index":
        idx_attrs = [
            a for a in attrs if a.name in ("faceVertexIndices", "indices", "protoIndices", "faceVertexCounts")
        ]
        a = rng.choice(idx_attrs)
        items = list(a.default or [])
        if items:
            items[rng.randrange(len(items))] = rng.choice((-1, -7, 10**6, 2**31 - 1, 0))
            a.default = type(a.default)(items)
        return f"bad index in {a.path}"
    if kind == "retype":
        a = rng.choice(attrs)
        owner, name = a.owner, a.name
        new_type, value = rng.choice(
            ((Sdf.ValueTypeNames.String, "garbage"), (Sdf.ValueTypeNames.Float, 0.5),
             (Sdf.ValueTypeNames.Int, 7), (Sdf.ValueTypeNames.Bool, True),
             (Sdf.ValueTypeNames.Float3Array, [(1, 2, 3)]), (Sdf.ValueTypeNames.Token, "x"),
             (Sdf.ValueTypeNames.IntArray, [1, 2]), (Sdf.ValueTypeNames.Asset, Sdf.AssetPath("./nope.png")))
        )  # fmt: skip
        connections = list(a.connectionPathList.explicitItems) if a.connectionPathList.isExplicit else []
        owner.RemoveProperty(a)
        spec = Sdf.AttributeSpec(owner, name, new_type)
        spec.default = value
        if connections and rng.random() < 0.5:
            spec.connectionPathList.explicitItems = connections
        return f"{name} of {owner.path} re-authored as {new_type}"
    if kind == "connection":
        inputs = [a for a in attrs if a.name.startswith("inputs:")]
        a = rng.choice(inputs)
        own = Sdf.Path(str(a.owner.path) + ".outputs:result")  # a cycle through its own node
        target = rng.choice(
            (Sdf.Path("/World/Looks/Mat/nowhere.outputs:rgb"), a.path, Sdf.Path("/World/Grid.points"),
             Sdf.Path("/World/Looks/Mat/pbs.outputs:surface"), own)
        )  # fmt: skip
        a.connectionPathList.explicitItems = [target]
        return f"{a.path} connected to {target}"
    if kind == "image":
        files = sorted((folder / "tex").glob("*.png"))
        f = rng.choice(files)
        damage = rng.choice(("garbage", "truncated", "empty", "huge_header", "folder"))
        data = f.read_bytes()
        f.unlink()
        if damage == "garbage":
            f.write_bytes(bytes(rng.randrange(256) for _ in range(200)))
        elif damage == "truncated":
            f.write_bytes(data[: rng.randrange(8, len(data))])
        elif damage == "empty":
            f.write_bytes(b"")
        elif damage == "huge_header":
            f.write_bytes(data[:16] + struct.pack(">II", 1 << 30, 1 << 30) + data[24:])
        else:
            f.mkdir()
        return f"{damage} image {f.name}"
    if kind == "transform":
        prims = [p for p in _prims(layer) if p.typeName not in ("Material", "Shader", "Scope", "GeomSubset")]
        p = rng.choice(prims)
        m = rng.choice(("singular", "nan", "huge", "inf_translate"))
        vals = {"singular": [0.0] * 9, "nan": [math.nan] * 9, "huge": [1e30, 0, 0, 0, 1e30, 0, 0, 0, 1e30]}
        row = vals.get(m, [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0])
        t = (math.inf, 0.0, 0.0) if m == "inf_translate" else (0.0, 0.0, 0.0)
        from pxr import Gf

        mat = Gf.Matrix4d(
            row[0], row[1], row[2], 0, row[3], row[4], row[5], 0, row[6], row[7], row[8], 0, *t, 1
        )
        op = Sdf.AttributeSpec(p, "xformOp:transform:fuzz", Sdf.ValueTypeNames.Matrix4d)
        op.default = mat
        order = (
            Sdf.AttributeSpec(p, "xformOpOrder", Sdf.ValueTypeNames.TokenArray)
            if "xformOpOrder" not in p.attributes
            else p.attributes["xformOpOrder"]
        )
        order.default = ["xformOp:transform:fuzz"]
        return f"{m} transform on {p.path}"
    if kind == "delete":
        p = rng.choice(_prims(layer))
        parent = p.nameParent
        del parent.nameChildren[p.name]
        return f"deleted {p.path}"
    p = rng.choice(_prims(layer))
    ref = rng.choice(
        (Sdf.Reference("./missing.usda"), Sdf.Reference("", p.path), Sdf.Reference("", "/Nowhere"))
    )
    p.referenceList.explicitItems = [ref]
    return f"reference {ref} on {p.path}"


def run_case(seed: int, work: Path, keep: Path | None = None) -> tuple[bool, Case, str]:
    """Builds, damages and renders case `seed`; returns (passed, case, what went wrong)."""
    from pxr import Sdf

    rng = random.Random(seed)
    case = Case(seed, integrator=rng.choice(INTEGRATORS), spp=rng.choice((1, 2)))
    folder = work / f"case{seed}"
    folder.mkdir(parents=True)
    try:
        stage = build_stage(folder)
        layer = Sdf.Layer.FindOrOpen(str(stage))
        for _ in range(rng.choice((1, 1, 2, 3))):
            try:
                case.mutations.append(mutate(layer, folder, rng))
            except Exception:  # a mutation that does not apply to what it drew: draw again
                continue
        layer.Save()
        out = folder / "out.exr"
        cmd = [sys.executable, "-m", "covray", "render", str(stage), "-o", str(out), "--res", "16", "16"]
        cmd += ["--spp", str(case.spp), "--integrator", case.integrator, "-q", "--threads", "1"]
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT, check=False)
        except subprocess.TimeoutExpired:
            return _fail(case, "timeout", folder, keep)
        why = judge(p.returncode, p.stderr, out)
        if why:
            return _fail(case, why, folder, keep)
        return True, case, ""
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def judge(code: int, stderr: str, out: Path) -> str:
    """What is wrong with one render's outcome, or "" when it passes."""
    if "Traceback" in stderr or "panicked" in stderr:
        return "traceback or panic:\n" + stderr[-2500:]
    if code < 0:
        return f"killed by signal {-code}:\n{stderr[-1500:]}"
    if code == 1:
        return "" if "covray: error:" in stderr else f"exit 1 without covray's message:\n{stderr[-1500:]}"
    if code not in (0, 2):
        return f"exit {code}:\n{stderr[-1500:]}"
    if not out.exists():
        return f"exit {code} but no image:\n{stderr[-1500:]}"
    import numpy as np
    import OpenImageIO as oiio

    img = oiio.ImageInput.open(str(out))
    if img is None:
        return f"unreadable image: {oiio.geterror()}"
    px = img.read_image("float")
    img.close()
    if px is None or not np.isfinite(px).all():
        return "NaN or Inf pixels"
    return ""


def _fail(case: Case, why: str, folder: Path, keep: Path | None) -> tuple[bool, Case, str]:
    if keep is not None:
        dest = keep / folder.name
        shutil.rmtree(dest, ignore_errors=True)
        shutil.copytree(folder, dest)
    return False, case, why


def campaign(seeds: range, jobs: int, keep: Path | None = None) -> list[tuple[Case, str]]:
    """Runs every seed; returns the failures."""
    with tempfile.TemporaryDirectory(prefix="covray-usd-fuzz-") as tmp, ThreadPoolExecutor(jobs) as pool:
        results = list(pool.map(lambda s: run_case(s, Path(tmp), keep), seeds))
    return [(case, why) for ok, case, why in results if not ok]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=1000)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, help="keep the failing stages here")
    a = ap.parse_args()
    if a.out:
        a.out.mkdir(parents=True, exist_ok=True)
    seeds = range(a.first_seed, a.first_seed + a.cases)
    failures = campaign(seeds, a.jobs, a.out)
    for case, why in failures:
        print(f"seed {case.seed} ({case.integrator}, {case.spp} spp): {'; '.join(case.mutations)}\n  {why}\n")
    print(f"{len(seeds) - len(failures)} passed, {len(failures)} failed")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
