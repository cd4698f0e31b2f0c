"""The bundled demo stage: ``python -m covray.usd.demo FOLDER`` writes demo.usda and its texture.

In the spirit of the TWO PLANES and TEXTURE figures of Belcour et al. 2017: a checkerboard floor
running to the horizon (seen at a grazing angle, where unfiltered lookups alias) and a
checkerboard wall behind, with two glossy spheres and a rough metal slab reflecting the floor,
under a sky dome and a sun. Z up, metres; small and text, so it diffs in review.
scenes/demo.usda in the repository is this module's output (a test keeps them in step).
"""

from __future__ import annotations

import struct
import sys
import zlib
from pathlib import Path

from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade

TEXTURE = "demo_checker.png"


def checker_png(path: Path, size: int = 256, checks: int = 16) -> None:
    """An 8-bit sRGB checkerboard PNG (light and dark grey squares), no dependencies."""
    cell = size // checks
    rows = []
    for y in range(size):
        row = bytearray([0])  # filter: none
        for x in range(size):
            v = 220 if ((x // cell) + (y // cell)) % 2 == 0 else 40
            row += bytes((v, v, v))
        rows.append(bytes(row))
    raw = zlib.compress(b"".join(rows), 9)

    def chunk(tag: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
        )

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", size, size, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", raw) + chunk(b"IEND", b"")
    path.write_bytes(png)


def _preview(stage: Usd.Stage, path: str, **inputs: object) -> UsdShade.Material:
    mat = UsdShade.Material.Define(stage, path)
    sh = UsdShade.Shader.Define(stage, f"{path}/surface")
    sh.CreateIdAttr("UsdPreviewSurface")
    types = {"diffuseColor": Sdf.ValueTypeNames.Color3f, "emissiveColor": Sdf.ValueTypeNames.Color3f}
    for k, v in inputs.items():
        sh.CreateInput(k, types.get(k, Sdf.ValueTypeNames.Float)).Set(v)
    mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
    return mat


def _checker_material(stage: Usd.Stage, path: str, repeat: float) -> UsdShade.Material:
    mat = UsdShade.Material.Define(stage, path)
    sh = UsdShade.Shader.Define(stage, f"{path}/surface")
    sh.CreateIdAttr("UsdPreviewSurface")
    sh.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(0.6)
    reader = UsdShade.Shader.Define(stage, f"{path}/st")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
    xf = UsdShade.Shader.Define(stage, f"{path}/repeat")
    xf.CreateIdAttr("UsdTransform2d")
    xf.CreateInput("in", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(), "result")
    xf.CreateInput("scale", Sdf.ValueTypeNames.Float2).Set(Gf.Vec2f(repeat, repeat))
    tex = UsdShade.Shader.Define(stage, f"{path}/checker")
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(f"./{TEXTURE}")
    tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("sRGB")
    tex.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set("repeat")
    tex.CreateInput("wrapT", Sdf.ValueTypeNames.Token).Set("repeat")
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(xf.ConnectableAPI(), "result")
    tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    sh.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(tex.ConnectableAPI(), "rgb")
    mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
    return mat


def _quad(
    stage: Usd.Stage, path: str, corners: list[tuple[float, float, float]], mat: UsdShade.Material
) -> None:
    m = UsdGeom.Mesh.Define(stage, path)
    m.CreatePointsAttr(corners)
    m.CreateFaceVertexCountsAttr([4])
    m.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    m.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    st = UsdGeom.PrimvarsAPI(m).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex)
    st.Set([(0, 0), (1, 0), (1, 1), (0, 1)])
    UsdShade.MaterialBindingAPI.Apply(m.GetPrim()).Bind(mat)


def build(stage: Usd.Stage) -> None:
    """Authors the demo scene on `stage`."""
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    floor = _checker_material(stage, "/World/Looks/floor", 40.0)
    wall = _checker_material(stage, "/World/Looks/wall", 4.0)
    glossy = _preview(stage, "/World/Looks/glossy", diffuseColor=Gf.Vec3f(0.6, 0.1, 0.08), roughness=0.15)
    metal = _preview(
        stage, "/World/Looks/metal", diffuseColor=Gf.Vec3f(0.9, 0.8, 0.6), metallic=1.0, roughness=0.25
    )
    _quad(stage, "/World/floor", [(-20, -2, 0), (20, -2, 0), (20, 38, 0), (-20, 38, 0)], floor)
    _quad(stage, "/World/wall", [(-20, 38, 0), (20, 38, 0), (20, 38, 12), (-20, 38, 12)], wall)
    for name, x, r, mat in (("ball_left", -1.2, 0.6, glossy), ("ball_right", 1.1, 0.5, metal)):
        s = UsdGeom.Sphere.Define(stage, f"/World/{name}")
        s.CreateRadiusAttr(r)
        UsdGeom.XformCommonAPI(s).SetTranslate(Gf.Vec3d(x, 3.0, r))
        UsdShade.MaterialBindingAPI.Apply(s.GetPrim()).Bind(mat)
    slab = UsdGeom.Cube.Define(stage, "/World/slab")
    UsdGeom.XformCommonAPI(slab).SetTranslate(Gf.Vec3d(0.0, 6.0, 0.05))
    UsdGeom.XformCommonAPI(slab).SetScale(Gf.Vec3f(2.0, 0.6, 0.05))
    UsdShade.MaterialBindingAPI.Apply(slab.GetPrim()).Bind(metal)
    sky = UsdLux.DomeLight.Define(stage, "/World/sky")
    sky.CreateIntensityAttr(0.6)
    sky.CreateColorAttr(Gf.Vec3f(0.55, 0.7, 1.0))
    sun = UsdLux.DistantLight.Define(stage, "/World/sun")
    sun.CreateIntensityAttr(3.0)
    sun.CreateAngleAttr(0.0)
    UsdGeom.XformCommonAPI(sun).SetRotate(Gf.Vec3f(50.0, 0.0, 30.0))
    cam = UsdGeom.Camera.Define(stage, "/World/camera")
    cam.CreateFocalLengthAttr(28.0)
    cam.CreateHorizontalApertureAttr(36.0)
    cam.CreateVerticalApertureAttr(24.0)
    cam.CreateClippingRangeAttr(Gf.Vec2f(0.05, 1000.0))
    # 0.9 m above the floor, looking along +Y and 8 degrees down: the floor recedes to a grazing angle.
    UsdGeom.XformCommonAPI(cam).SetTranslate(Gf.Vec3d(0.0, -1.5, 0.9))
    UsdGeom.XformCommonAPI(cam).SetRotate(Gf.Vec3f(82.0, 0.0, 0.0))
    settings = stage.DefinePrim("/Render/settings", "RenderSettings")
    from pxr import UsdRender

    rs = UsdRender.Settings(settings)
    rs.CreateResolutionAttr(Gf.Vec2i(480, 320))
    rs.CreateCameraRel().SetTargets([cam.GetPath()])
    stage.SetMetadata("renderSettingsPrimPath", "/Render/settings")


def write_demo(folder: Path | str) -> Path:
    """Writes demo.usda and its checker texture into `folder`; returns the stage's path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    checker_png(folder / TEXTURE)
    path = folder / "demo.usda"
    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    build(stage)
    text = layer.ExportToString()
    path.write_text(text)
    return path


if __name__ == "__main__":
    out = write_demo(sys.argv[1] if len(sys.argv) > 1 else "scenes")
    print(out)
