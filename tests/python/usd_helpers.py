"""Stage builders shared by the USD tests (pxr API, in-memory stages unless a folder is given)."""

from __future__ import annotations

from typing import Any

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade


def new_stage(up: str = "Z", mpu: float = 1.0, path: str | None = None) -> Any:
    stage = Usd.Stage.CreateNew(path) if path else Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, up)
    UsdGeom.SetStageMetersPerUnit(stage, mpu)
    return stage


def quad_mesh(stage: Any, path: str, half: float = 1.0, z: float = 0.0) -> Any:
    m = UsdGeom.Mesh.Define(stage, path)
    m.CreatePointsAttr([(-half, -half, z), (half, -half, z), (half, half, z), (-half, half, z)])
    m.CreateFaceVertexCountsAttr([4])
    m.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    m.CreateSubdivisionSchemeAttr("none")
    return m


def preview_material(stage: Any, path: str, **inputs: Any) -> Any:
    mat = UsdShade.Material.Define(stage, path)
    sh = UsdShade.Shader.Define(stage, f"{path}/pbs")
    sh.CreateIdAttr("UsdPreviewSurface")
    for k, v in inputs.items():
        if isinstance(v, tuple):
            t = Sdf.ValueTypeNames.Color3f
        elif isinstance(v, int) and not isinstance(v, bool):
            t = Sdf.ValueTypeNames.Int
        else:
            t = Sdf.ValueTypeNames.Float
        sh.CreateInput(k, t).Set(v)
    mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
    return mat


def lambertian(stage: Any, path: str, albedo: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> Any:
    """A UsdPreviewSurface with no specular reflection: exactly Lambertian."""
    return preview_material(
        stage, path, diffuseColor=albedo, useSpecularWorkflow=1, specularColor=(0.0, 0.0, 0.0)
    )


def bind(prim: Any, mat: Any) -> None:
    UsdShade.MaterialBindingAPI.Apply(prim.GetPrim() if hasattr(prim, "GetPrim") else prim).Bind(mat)


def top_down_camera(stage: Any, height: float = 1.0, path: str = "/cam") -> Any:
    cam = UsdGeom.Camera.Define(stage, path)
    UsdGeom.XformCommonAPI(cam).SetTranslate(Gf.Vec3d(0, 0, height))
    return cam


def dome(
    stage: Any, intensity: float, color: tuple[float, float, float] = (1, 1, 1), path: str = "/dome"
) -> Any:
    d = UsdLux.DomeLight.Define(stage, path)
    d.CreateIntensityAttr(intensity)
    d.CreateColorAttr(Gf.Vec3f(*color))
    return d


def mesh_by_name(desc: dict[str, Any], name: str) -> dict[str, Any]:
    return next(m for m in desc["meshes"] if m["name"] == name)


def instance_of(desc: dict[str, Any], name: str) -> dict[str, Any]:
    return next(i for i in desc["instances"] if i["name"] == name)


def matrix(inst: dict[str, Any]) -> np.ndarray:
    return np.asarray(inst["world_from_object"], dtype=np.float64).reshape(4, 4)


def tri_normals(mesh: dict[str, Any], world: np.ndarray | None = None) -> np.ndarray:
    p = np.asarray(mesh["positions"], dtype=np.float64).reshape(-1, 3)
    if world is not None:
        p = p @ world[:3, :3].T
    t = np.asarray(mesh["indices"], dtype=np.int64).reshape(-1, 3)
    n = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    return n / np.linalg.norm(n, axis=1, keepdims=True)
