"""BLOCK WORLD: a USD stage of the kind public voxel-game exports are (many small magnified
pixel-art textures, cutout plants, a sun), generated so that the textured-assets benchmark needs
no downloaded asset.

    python bench/block_world.py OUT_DIR [--blocks 12] [--seed 1]

Writes OUT_DIR/block_world.usda and its PNG textures (16x16, nearest-looking pixel art,
magnified on screen): a 12x12 grass floor, ``--blocks`` cubes of their own materials (base
colour, roughness and metallic maps, as the voxel exporters write them), a few crossed-quad
plants whose base colour's alpha is a cutout (opacity, opacityThreshold 0.5), a camera and a
DistantLight sun. Y is up and one block is one metre, as in such exports. Needs usd-core and
numpy.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from stage_io import write_png

TEX = 16  # texels per block side


def pixel_art(rng: np.random.Generator, base: np.ndarray, spread: float) -> np.ndarray:
    """A 16x16 RGB tile: a base colour with per-texel variations and a few darker blobs."""
    v = rng.normal(0.0, spread, (TEX, TEX, 1)) + rng.normal(0.0, spread * 0.3, (TEX, TEX, 3))
    blobs = rng.random((TEX, TEX, 1)) < 0.12
    img = base[None, None, :] * (1.0 + v) * np.where(blobs, 0.6, 1.0)
    return np.clip(img, 0.0, 1.0)


def plant(rng: np.random.Generator) -> np.ndarray:
    """A 16x16 RGBA plant: stems and leaves on transparent texels."""
    rgba = np.zeros((TEX, TEX, 4))
    for _ in range(5):
        x = int(rng.integers(2, TEX - 2))
        top = int(rng.integers(2, 8))
        for y in range(top, TEX):
            xx = min(max(x + round(math.sin(y * 0.7 + x) * 1.2), 0), TEX - 1)
            g = 0.35 + 0.3 * rng.random()
            rgba[y, xx] = (0.15 * g, g, 0.1 * g, 1.0)
            if rng.random() < 0.3 and xx + 1 < TEX:
                rgba[y, xx + 1] = (0.1, 0.8 * g, 0.05, 1.0)
    return rgba


def _texture(sdr, mat_path: str, name: str, file: str, st, out: str, raw: bool):
    from pxr import Sdf, UsdShade

    tex = UsdShade.Shader.Define(sdr, f"{mat_path}/{name}")
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(file)
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(st)
    tex.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set("repeat")
    tex.CreateInput("wrapT", Sdf.ValueTypeNames.Token).Set("repeat")
    if raw:
        tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("raw")
    kind = Sdf.ValueTypeNames.Float3 if out == "rgb" else Sdf.ValueTypeNames.Float
    return tex.CreateOutput(out, kind)


def _material(stage, path: str, tex_dir: Path, name: str, images: dict[str, np.ndarray], cutout: bool):
    from pxr import Sdf, UsdShade

    for key, img in images.items():
        write_png(tex_dir / f"{name}_{key}.png", img)
    mat = UsdShade.Material.Define(stage, path)
    shader = UsdShade.Shader.Define(stage, f"{path}/surface")
    shader.CreateIdAttr("UsdPreviewSurface")
    reader = UsdShade.Shader.Define(stage, f"{path}/uv")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
    st = reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    rel = f"./textures/{name}"
    color = _texture(stage, path, "color", f"{rel}_color.png", st, "rgb", raw=False)
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(color)
    rough = _texture(stage, path, "roughness", f"{rel}_rough.png", st, "r", raw=True)
    shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).ConnectToSource(rough)
    metal = _texture(stage, path, "metallic", f"{rel}_metal.png", st, "r", raw=True)
    shader.CreateInput("metallic", Sdf.ValueTypeNames.Float).ConnectToSource(metal)
    if cutout:
        tex = UsdShade.Shader(stage.GetPrimAtPath(f"{path}/color"))
        alpha = tex.CreateOutput("a", Sdf.ValueTypeNames.Float)
        shader.CreateInput("opacity", Sdf.ValueTypeNames.Float).ConnectToSource(alpha)
        shader.CreateInput("opacityThreshold", Sdf.ValueTypeNames.Float).Set(0.5)
    mat.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    return mat


def _cube(x0: float, y0: float, z0: float, size: float = 1.0):
    """Positions, face counts and indices, and per-corner uvs of an axis-aligned cube."""
    c = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], dtype=np.float64)
    pts = c * size + (x0, y0, z0)
    faces = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    uv = [(0, 0), (1, 0), (1, 1), (0, 1)]
    return pts, [4] * 6, [i for f in faces for i in f], [uv[k] for _ in faces for k in range(4)]


def _mesh(stage, path: str, pts, counts, idx, uvs, mat, double_sided: bool = False):
    from pxr import Sdf, UsdGeom, UsdShade, Vt

    m = UsdGeom.Mesh.Define(stage, path)
    m.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.asarray(pts, dtype=np.float32)))
    m.CreateFaceVertexCountsAttr(counts)
    m.CreateFaceVertexIndicesAttr(idx)
    m.CreateSubdivisionSchemeAttr("none")
    m.CreateDoubleSidedAttr(double_sided)
    pv = UsdGeom.PrimvarsAPI(m).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, "faceVarying")
    pv.Set(Vt.Vec2fArray.FromNumpy(np.asarray(uvs, dtype=np.float32)))
    UsdShade.MaterialBindingAPI.Apply(m.GetPrim()).Bind(mat)


def write_block_world(out: Path, blocks: int = 12, seed: int = 1) -> Path:
    from pxr import Gf, Usd, UsdGeom, UsdLux

    rng = np.random.default_rng(seed)
    tex_dir = out / "textures"
    tex_dir.mkdir(parents=True, exist_ok=True)
    path = out / "block_world.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    root = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(root.GetPrim())

    def maps(base, rough: float, metal: float) -> dict[str, np.ndarray]:
        return {
            "color": pixel_art(rng, np.asarray(base), 0.15),
            "rough": np.clip(rough + rng.normal(0, 0.1, (TEX, TEX)), 0.05, 1.0),
            "metal": np.full((TEX, TEX), metal) * (rng.random((TEX, TEX)) < 0.8),
        }

    grass = _material(stage, "/World/Looks/grass", tex_dir, "grass", maps((0.3, 0.6, 0.2), 0.8, 0.0), False)
    n = 12
    pts, counts, idx, uvs = [], [], [], []
    for i in range(n):
        for k in range(n):
            p, c, ix, uv = _cube(i - n / 2, -1.0, k - n / 2)
            idx += [j + 8 * (i * n + k) for j in ix]
            pts.append(p)
            counts += c
            uvs += uv
    _mesh(stage, "/World/Floor", np.concatenate(pts), counts, idx, uvs, grass)
    palette = [(0.8, 0.8, 0.75), (0.55, 0.35, 0.2), (0.9, 0.75, 0.2), (0.3, 0.5, 0.8), (0.6, 0.2, 0.6)]
    cells = rng.permutation(n * n)[:blocks]
    for b, cell in enumerate(cells):
        i, k = divmod(int(cell), n)
        metal = 1.0 if b % 4 == 2 else 0.0
        mat = _material(stage, f"/World/Looks/block{b}", tex_dir, f"block{b}",
                        maps(palette[b % len(palette)], 0.5 if metal else 0.7, metal), False)  # fmt: skip
        _mesh(stage, f"/World/Block{b}", *_cube(i - n / 2, 0.0, k - n / 2), mat)
    for p in range(6):
        name = f"plant{p}"
        rgba = plant(rng)
        imgs = {"color": rgba, "rough": np.full((TEX, TEX), 0.9), "metal": np.zeros((TEX, TEX))}
        mat = _material(stage, f"/World/Looks/{name}", tex_dir, name, imgs, True)
        x, z = rng.uniform(-n / 2 + 1, n / 2 - 1, 2)
        quads = []
        for a in (math.pi / 4, -math.pi / 4):
            dx, dz = 0.5 * math.cos(a), 0.5 * math.sin(a)
            quads += [(x - dx, 0, z - dz), (x + dx, 0, z + dz), (x + dx, 1, z + dz), (x - dx, 1, z - dz)]
        uv = [(0, 0), (1, 0), (1, 1), (0, 1)] * 2
        _mesh(stage, f"/World/Plant{p}", quads, [4, 4], list(range(8)), uv, mat, double_sided=True)
    cam = UsdGeom.Camera.Define(stage, "/World/Camera")
    cam.CreateFocalLengthAttr(18.0)
    cam.CreateHorizontalApertureAttr(20.955)
    cam.CreateVerticalApertureAttr(15.716)
    eye, target = Gf.Vec3d(7.5, 6.0, 9.0), Gf.Vec3d(0.0, 0.0, 0.0)
    view = Gf.Matrix4d().SetLookAt(eye, target, Gf.Vec3d(0, 1, 0))
    UsdGeom.Xformable(cam).AddTransformOp().Set(view.GetInverse())
    sun = UsdLux.DistantLight.Define(stage, "/World/Sun")
    sun.CreateIntensityAttr(3.0)
    sun.CreateAngleAttr(0.53)
    sun.CreateNormalizeAttr(True)  # intensity is the irradiance, whatever the angle
    UsdGeom.Xformable(sun).AddRotateXYZOp().Set(Gf.Vec3f(-55.0, 30.0, 0.0))
    stage.GetRootLayer().Save()
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--blocks", type=int, default=12)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    print(write_block_world(a.out, a.blocks, a.seed))


if __name__ == "__main__":
    main()
