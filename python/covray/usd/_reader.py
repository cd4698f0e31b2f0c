"""Stage traversal: gprims, instances, point instancers, lights, camera and settings."""

from __future__ import annotations

import math
import time as _clock
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pxr import Sdf, Tf, Usd, UsdGeom, UsdLux, UsdShade

from covray.usd import _camera, _lights, _mesh
from covray.usd._frame import MAX_COORDINATE, StageFrame, from_gf, reach, row_major
from covray.usd._inputs import BAD_ATTRIBUTE, conform
from covray.usd._material import Materials
from covray.usd._summary import Summary, first_line

# Gprim types covray cannot render yet, named for the summary.
_OTHER_GPRIMS = {
    "BasisCurves": "curves",
    "NurbsCurves": "curves",
    "HermiteCurves": "curves",
    "Points": "points",
    "NurbsPatch": "NURBS patches",
    "TetMesh": "tetrahedral meshes",
}


class UsdReadError(RuntimeError):
    """The stage cannot be read (the message names the file or prim)."""


@dataclass
class Translation:
    """A stage read into a covray SceneDesc dict."""

    desc: dict[str, Any]
    summary: Summary
    frame: StageFrame
    time: float | None
    camera: str | None
    settings: _camera.RenderSettings
    seconds: float = 0.0
    stats: dict[str, int] = field(default_factory=dict)

    @property
    def aovs(self) -> list[str]:
        """Passes the stage's RenderSettings ask for (RenderVar sourceNames), in order."""
        return list(self.settings.aovs)


def open_stage(source: Any) -> Any:
    """A Usd.Stage from a stage or a file path; UsdReadError when it cannot be opened."""
    if isinstance(source, Usd.Stage):
        return source
    path = Path(source)
    if not path.is_file():
        raise UsdReadError(f"{path}: no such stage file")
    try:
        stage = Usd.Stage.Open(str(path))
    except Exception as e:  # pxr raises Tf.ErrorException
        raise UsdReadError(f"{path}: cannot open the stage: {first_line(e)}") from e
    if stage is None:
        raise UsdReadError(f"{path}: cannot open the stage")
    return stage


def _time_code(stage: Any, time: float | None) -> Any:
    if time is not None:
        return Usd.TimeCode(float(time))
    if stage.HasAuthoredTimeCodeRange():
        return Usd.TimeCode(stage.GetStartTimeCode())
    return Usd.TimeCode.Default()


class _Reader:
    def __init__(self, stage: Any, time: Any, summary: Summary, purpose: str) -> None:
        self.stage = stage
        self.time = time
        self.summary = summary
        self.frame = StageFrame(stage)
        self.xf = UsdGeom.XformCache(time)
        self.materials = Materials(stage, time, summary, purpose)
        self.meshes: dict[tuple[Any, ...], str] = {}
        self.mesh_descs: list[dict[str, Any]] = []
        self.instances: list[dict[str, Any]] = []
        self.light_out = _lights.LightOutput()
        self.unique_triangles = 0
        self.placed_triangles = 0
        self.tri_count: dict[str, int] = {}
        self.mesh_radius: dict[str, float] = {}  # largest |object-space coordinate|

    def world(self, prim: Any) -> np.ndarray:
        """The prim's stage world matrix; NaN (which every consumer skips) when USD cannot
        compute it, as for an xformOp authored with a value of another type."""
        try:
            return from_gf(self.xf.GetLocalToWorldTransform(prim))
        except Tf.ErrorException as e:
            self.summary.missing(
                "transforms USD cannot compute (prim skipped)", prim.GetPath(), first_line(e)
            )
            return np.full((4, 4), np.nan)

    def relative(self, prim: Any, ancestor: Any) -> np.ndarray:
        """The prim's matrix relative to `ancestor` (the ancestor's own transform excluded), by
        composing the transforms between them rather than inverting the ancestor's, which may
        be singular; NaN when USD cannot compute it."""
        try:
            m, _reset = self.xf.ComputeRelativeTransform(prim, ancestor)
            return from_gf(m)
        except Tf.ErrorException as e:
            self.summary.missing(
                "transforms USD cannot compute (prim skipped)", prim.GetPath(), first_line(e)
            )
            return np.full((4, 4), np.nan)

    # ---- traversal -----------------------------------------------------------------------------

    def run(self) -> None:
        pred = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
        it = iter(Usd.PrimRange(self.stage.GetPseudoRoot(), pred))
        for prim in it:
            if prim.IsPseudoRoot():
                continue
            if prim.IsA(UsdShade.Material) or prim.IsA(UsdShade.NodeGraph) or prim.IsA(UsdShade.Shader):
                it.PruneChildren()
                continue
            if not self._visible(prim):
                it.PruneChildren()
                continue
            t = str(prim.GetTypeName())
            if t in _lights.LIGHT_TYPES:
                _lights.translate_light(
                    prim, self.world(prim), self.frame, self.time, self.summary, self.light_out
                )
                it.PruneChildren()
                continue
            if prim.IsA(UsdGeom.PointInstancer):
                self._point_instancer(prim)
                it.PruneChildren()
                continue
            if prim.HasAPI(UsdLux.MeshLightAPI) or t == "GeometryLight":
                self.summary.unsupported(
                    "mesh lights (MeshLightAPI / GeometryLight; use an emissive material)", prim.GetPath()
                )
            if prim.IsA(UsdGeom.Gprim):
                self._gprim(prim, self.world(prim))
            elif t in _OTHER_GPRIMS:
                self.summary.unsupported(_OTHER_GPRIMS[t] + " (not rendered)", prim.GetPath())

    def _visible(self, prim: Any) -> bool:
        if not prim.IsA(UsdGeom.Imageable):
            return True
        img = UsdGeom.Imageable(prim)
        if img.GetVisibilityAttr().Get(self.time) == UsdGeom.Tokens.invisible:
            return False
        purpose = img.GetPurposeAttr().Get(self.time)
        return purpose not in (UsdGeom.Tokens.proxy, UsdGeom.Tokens.guide)

    # ---- gprims --------------------------------------------------------------------------------

    def _gprim(self, prim: Any, stage_world: np.ndarray) -> None:
        """Places the gprim `prim` with stage world matrix `stage_world`."""
        path = prim.GetPath()
        t = str(prim.GetTypeName())
        if t not in _mesh.IMPLICIT_TYPES and not prim.IsA(UsdGeom.Mesh):
            self.summary.unsupported(f"{t} gprims (not rendered)", path)
            return
        material = self.materials.bound(prim)
        uv_name = self.materials.uv_name(material)
        double_sided = bool(UsdGeom.Gprim(prim).GetDoubleSidedAttr().Get(self.time))
        display = _display_color(prim, self.time, self.summary)
        subsets: list[Any] = []
        if prim.IsA(UsdGeom.Mesh):
            subsets = [
                s
                for s in UsdShade.MaterialBindingAPI(prim).GetMaterialBindSubsets()
                if s.GetElementTypeAttr().Get() == UsdGeom.Tokens.face
            ]
        proto = prim.GetPrimInPrototype() if prim.IsInstanceProxy() else prim
        key: tuple[Any, ...] = (str(proto.GetPath()), uv_name, len(subsets))
        mesh_name = self.meshes.get(key)
        if mesh_name is None:
            try:
                if prim.IsA(UsdGeom.Mesh):
                    md, tri_face = _mesh.read_mesh(prim, self.time, uv_name, self.summary)
                    if subsets:
                        md.face_materials = self._face_materials(prim, subsets, tri_face)
                    mesh_name = str(proto.GetPath())
                else:
                    shape = _mesh.implicit_shape(prim, self.time)
                    if shape is None:
                        return
                    md, shape_key = shape
                    key = ("implicit", shape_key)
                    mesh_name = self.meshes.get(key)
                    if mesh_name is None:
                        mesh_name = "covray:" + ":".join(str(x) for x in shape_key)
            except _mesh.MeshError as e:
                self.summary.missing("invalid meshes (skipped)", path, str(e).split(": ", 1)[-1])
                self.meshes[key] = ""
                return
            radius = float(np.abs(md.positions).max(initial=0.0))
            if not radius <= MAX_COORDINATE:
                self.summary.missing(
                    f"geometry beyond {MAX_COORDINATE:g} scene units (prim skipped)",
                    path,
                    f"|p| up to {radius:.3g}",
                )
                self.meshes[key] = ""
                return
            if mesh_name not in self.tri_count:
                self.mesh_radius[mesh_name] = radius
                self.mesh_descs.append(md.desc(mesh_name))
                self.tri_count[mesh_name] = md.triangle_count
                self.unique_triangles += md.triangle_count
            self.meshes[key] = mesh_name
        if not mesh_name:
            return
        names = [self.materials.name_for(prim, material, double_sided, display)]
        for s in subsets:
            names.append(
                self.materials.name_for(s.GetPrim(), self.materials.bound(s.GetPrim()), double_sided, display)
            )
        w = self.frame.matrix(stage_world)
        if not np.all(np.isfinite(w)) or abs(np.linalg.det(w[:3, :3])) < 1e-30:
            self.summary.missing("singular or non-finite transforms (prim skipped)", path)
            return
        far = reach(w, self.mesh_radius.get(mesh_name, 0.0))
        if far > MAX_COORDINATE:
            self.summary.missing(
                f"prims placed beyond {MAX_COORDINATE:g} scene units (prim skipped)", path, f"up to {far:.3g}"
            )
            return
        self.instances.append(
            {"name": str(path), "mesh": mesh_name, "materials": names, "world_from_object": row_major(w)}
        )
        self.placed_triangles += self.tri_count.get(mesh_name, 0)

    def _face_materials(self, prim: Any, subsets: list[Any], tri_face: np.ndarray) -> np.ndarray:
        n_faces = len(UsdGeom.Mesh(prim).GetFaceVertexCountsAttr().Get(self.time))
        face_mat = np.zeros(n_faces, dtype=np.uint32)
        for k, s in enumerate(subsets):
            raw = s.GetIndicesAttr().Get(self.time)
            idx = _mesh.int_array(raw) if raw is not None else np.zeros(0, dtype=np.int64)
            if idx is None:
                self.summary.missing(
                    "GeomSubset indices of another type than int[] (subset ignored)",
                    s.GetPrim().GetPath(),
                    f"indices holds {type(raw).__name__}",
                )
                continue
            bad = (idx < 0) | (idx >= n_faces)
            if np.any(bad):
                self.summary.missing("GeomSubset face indices out of range (ignored)", s.GetPrim().GetPath())
                idx = idx[~bad]
            face_mat[idx] = k + 1
        return face_mat[tri_face]

    # ---- point instancers ----------------------------------------------------------------------

    def _point_instancer(self, prim: Any) -> None:
        pi = UsdGeom.PointInstancer(prim)
        path = prim.GetPath()
        protos = pi.GetPrototypesRel().GetForwardedTargets()
        raw = pi.GetProtoIndicesAttr().Get(self.time)
        indices = _mesh.int_array(raw) if raw is not None else None
        if raw is not None and indices is None:
            self.summary.missing(
                "point instancers with arrays of another type than the schema's (ignored)",
                path,
                f"protoIndices holds {type(raw).__name__}",
            )
            return
        if not protos or indices is None or len(indices) == 0:
            self.summary.unsupported("point instancers without prototypes or instances (ignored)", path)
            return
        try:
            xforms = pi.ComputeInstanceTransformsAtTime(
                self.time,
                self.time,
                UsdGeom.PointInstancer.IncludeProtoXform,
                UsdGeom.PointInstancer.IgnoreMask,
            )
        except Tf.ErrorException as e:
            kind = "point instancers with arrays of another type than the schema's (ignored)"
            self.summary.missing(kind, path, first_line(e))
            return
        if xforms is None or len(xforms) != len(indices):
            self.summary.missing("point instancers with inconsistent arrays (ignored)", path)
            return
        mask = list(pi.ComputeMaskAtTime(self.time) or [])
        idx = np.asarray(indices, dtype=np.int64)
        if idx.min() < 0 or idx.max() >= len(protos):
            self.summary.missing("point instancer protoIndices out of range (those instances skipped)", path)
        inst_world = self.world(prim)
        # Gprims of each prototype, relative to the prototype root (computed once per prototype).
        proto_gprims: list[list[tuple[Any, np.ndarray]]] = []
        for pp in protos:
            root = self.stage.GetPrimAtPath(pp)
            gl: list[tuple[Any, np.ndarray]] = []
            if not root:
                self.summary.missing("point instancer prototypes that do not exist", path, str(pp))
            else:
                for g in self._proto_gprims(root):
                    gl.append((g, self.relative(g, root)))
            proto_gprims.append(gl)
        mats = np.array(xforms, dtype=np.float64).reshape(-1, 4, 4).transpose(0, 2, 1)
        for i, k in enumerate(idx):
            if (mask and not mask[i]) or k < 0 or k >= len(protos):
                continue
            base = inst_world @ mats[i]
            for g, rel in proto_gprims[k]:
                self._gprim(g, base @ rel)

    def _proto_gprims(self, root: Any) -> list[Any]:
        out = []
        it = iter(Usd.PrimRange(root, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)))
        for p in it:
            if not self._visible(p):
                it.PruneChildren()
                continue
            if p.IsA(UsdGeom.PointInstancer):
                self.summary.unsupported("nested point instancers (ignored)", p.GetPath())
                it.PruneChildren()
                continue
            if str(p.GetTypeName()) in _lights.LIGHT_TYPES:
                self.summary.unsupported("lights inside point instancer prototypes (ignored)", p.GetPath())
                it.PruneChildren()
                continue
            if p.IsA(UsdGeom.Gprim):
                out.append(p)
        return out


def _display_color(prim: Any, time: Any, summary: Summary) -> Any:
    pv = UsdGeom.Gprim(prim).GetDisplayColorPrimvar()
    if not pv or not pv.HasAuthoredValue():
        return None
    v = pv.Get(time)
    if v is None or not hasattr(v, "__len__") or isinstance(v, str) or len(v) == 0:
        if v is not None:
            summary.missing(BAD_ATTRIBUTE, pv.GetAttr().GetPath(), f"{type(v).__name__}, expected color3f[]")
        return None
    if len(v) > 1 and pv.GetInterpolation() != UsdGeom.Tokens.constant:
        return None
    c, why = conform(v[0], ("float", 3))
    if why is not None:
        summary.missing(BAD_ATTRIBUTE, pv.GetAttr().GetPath(), why)
    return c


def _composition_errors(stage: Any, summary: Summary) -> None:
    # Each Pcp error names the prim whose arc failed by its root site (`rootSite.path`).
    # Without it every error would be listed under "/", and a summary keeps one detail per
    # prim: only the first of several broken arcs would be named.
    for err in stage.GetCompositionErrors():
        site = getattr(err, "rootSite", None)
        path = getattr(site, "path", None) if site is not None else None
        summary.missing(
            "broken composition arcs (references, payloads, sublayers not found)",
            path or Sdf.Path.absoluteRootPath,
            first_line(Exception(err.GetErrorText() if hasattr(err, "GetErrorText") else str(err))),
        )


def read_stage(
    source: Any,
    *,
    time: float | None = None,
    camera: str | None = None,
    settings: str | None = None,
    resolution: tuple[int, int] | None = None,
    spp: int | None = None,
    seed: int | None = None,
    integrator: str | None = None,
    purpose: str = "full",
) -> Translation:
    """Reads a stage (a path or a Usd.Stage) into a covray SceneDesc dict.

    `time` is the time code (default: the stage's start time code, or the default time when the
    stage has no animation). `camera` and `settings` are prim paths; flags override what the
    RenderSettings say. Whatever cannot be translated is listed in the returned summary.
    """
    t0 = _clock.perf_counter()
    stage = open_stage(source)
    summary = Summary()
    _composition_errors(stage, summary)
    tc = _time_code(stage, time)
    try:
        rs = _camera.find_settings(stage, settings, summary)
    except ValueError as e:
        raise UsdReadError(str(e)) from e
    width, height = resolution or rs.resolution or (640, 480)
    if width < 1 or height < 1:
        raise UsdReadError(f"resolution {width}x{height}: both sides must be at least 1")
    r = _Reader(stage, tc, summary, purpose)
    try:
        cam_prim = _camera.find_camera(stage, camera, rs)
    except ValueError as e:
        raise UsdReadError(str(e)) from e
    r.run()
    if cam_prim is not None:
        try:
            cam = _camera.translate_camera(cam_prim, tc, r.frame, width, height, rs.conform, summary)
        except ValueError as e:
            raise UsdReadError(str(e)) from e
    else:
        summary.unsupported("stages without a camera (a camera framing the stage used)", "/")
        cam = _camera.default_camera(stage, tc, r.frame)
    film: dict[str, Any] = {"width": int(width), "height": int(height)}
    if rs.crop_ndc is not None:
        x0, y0, x1, y1 = rs.crop_ndc
        cx0 = max(0, min(width, math.floor(x0 * width)))
        cx1 = max(0, min(width, math.ceil(x1 * width)))
        cy0 = max(0, min(height, math.floor((1.0 - y1) * height)))
        cy1 = max(0, min(height, math.ceil((1.0 - y0) * height)))
        if cx1 > cx0 and cy1 > cy0:
            film["crop"] = [cx0, cy0, cx1, cy1]
    lo = r.light_out
    desc: dict[str, Any] = {
        "camera": cam,
        "film": film,
        "textures": list(r.materials.textures.values()) + lo.textures,
        "materials": list(r.materials.materials.values()) + lo.materials,
        "meshes": r.mesh_descs + lo.meshes,
        "instances": r.instances + lo.instances,
        "lights": lo.lights,
    }
    if lo.world is not None:
        desc["world"] = lo.world
    # A stage says nothing about light transport: `auto` picks from what it contains.
    desc["integrator"] = {"type": integrator if integrator is not None else "auto"}
    sampler: dict[str, Any] = {}
    if spp is not None:
        sampler["spp"] = int(spp)
    if seed is not None:
        sampler["seed"] = int(seed)
    if sampler:
        desc["sampler"] = sampler
    tr = Translation(
        desc,
        summary,
        r.frame,
        None if tc.IsDefault() else float(tc.GetValue()),
        str(cam_prim.GetPath()) if cam_prim is not None else None,
        rs,
    )
    tr.stats = {
        "meshes": len(r.mesh_descs),
        "instances": len(r.instances),
        "unique_triangles": r.unique_triangles,
        "placed_triangles": r.placed_triangles,
        "materials": len(desc["materials"]),
        "textures": len(desc["textures"]),
        "lights": len(lo.lights) + len(lo.meshes) + (1 if lo.world is not None else 0),
    }
    tr.seconds = _clock.perf_counter() - t0
    return tr
