"""UsdGeomMesh and the implicit gprims as covray triangle meshes (numpy arrays, object space).

Faces are fan-triangulated (what USD's own triangulation does for convex n-gons); holes are
dropped; ``orientation = "leftHanded"`` flips the winding so covray's front face (counter-
clockwise, docs/conventions.md) is the stage's. Normals and ``primvars:st`` are read with every
interpolation (constant, uniform, vertex, varying, faceVarying) and indexed primvars are
flattened; so are authored ``primvars:tangents`` (float4 xyz + bitangent sign, or float3). When
some attribute varies per face or per face-vertex the mesh is unrolled to one vertex per distinct
(point, normal, uv, tangent) corner; otherwise the stage's points are used as they are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from pxr import UsdGeom

from covray.usd._inputs import conform
from covray.usd._summary import Summary


class MeshError(ValueError):
    """The mesh's data is invalid (the message names the prim)."""


@dataclass
class MeshData:
    positions: np.ndarray  # (V, 3) float32
    indices: np.ndarray  # (T, 3) uint32
    normals: np.ndarray | None = None  # (V, 3) float32
    uvs: np.ndarray | None = None  # (V, 2) float32
    face_materials: np.ndarray | None = None  # (T,) uint32
    tangents: np.ndarray | None = None  # (V, 4) float32, xyz + bitangent sign

    def desc(self, name: str) -> dict[str, Any]:
        d: dict[str, Any] = {"name": name, "positions": self.positions, "indices": self.indices}
        if self.normals is not None:
            d["normals"] = self.normals
        if self.uvs is not None:
            d["uvs"] = self.uvs
        if self.face_materials is not None:
            d["face_materials"] = self.face_materials
        if self.tangents is not None:
            d["tangents"] = self.tangents
        return d

    @property
    def triangle_count(self) -> int:
        return int(self.indices.shape[0])


def triangulate(counts: np.ndarray, holes: np.ndarray, left_handed: bool) -> tuple[np.ndarray, np.ndarray]:
    """Fan triangles as face-vertex (corner) indices (T, 3), and the face of each triangle."""
    counts = counts.astype(np.int64)
    offsets = np.cumsum(counts) - counts
    ntri = np.maximum(counts - 2, 0)
    if holes.size:
        keep = np.ones(counts.size, dtype=bool)
        keep[holes[(holes >= 0) & (holes < counts.size)]] = False
        ntri = np.where(keep, ntri, 0)
    total = int(ntri.sum())
    face = np.repeat(np.arange(counts.size, dtype=np.int64), ntri)
    first_tri = np.cumsum(ntri) - ntri
    k = np.arange(total, dtype=np.int64) - np.repeat(first_tri, ntri)
    start = offsets[face]
    c1, c2 = start + k + 1, start + k + 2
    if left_handed:
        c1, c2 = c2, c1
    return np.stack([start, c1, c2], axis=1), face


def _per_corner(
    values: np.ndarray, interp: str, corners: np.ndarray, fvi: np.ndarray, face_of_corner: np.ndarray
) -> np.ndarray | None:
    """Values per face-vertex corner for the given interpolation; None when the size is wrong."""
    n_points = int(fvi.max()) + 1 if fvi.size else 0
    if interp == UsdGeom.Tokens.constant:
        return np.broadcast_to(values[:1], (corners.size, values.shape[1])) if len(values) >= 1 else None
    if interp == UsdGeom.Tokens.uniform:
        if len(values) <= int(face_of_corner.max(initial=0)):
            return None
        return values[face_of_corner[corners]]
    if interp in (UsdGeom.Tokens.vertex, UsdGeom.Tokens.varying):
        if len(values) < n_points:
            return None
        return values[fvi[corners]]
    if interp == UsdGeom.Tokens.faceVarying:
        if len(values) != fvi.size:
            return None
        return values[corners]
    return None


def _vectors(raw: Any, width: int) -> np.ndarray | None:
    """An array value as (N, width) float64, or None when it is not an array of float tuples
    of that width (a scalar, an int[] or a float2[] where float3[] is read)."""
    try:
        a = np.asarray(raw)
    except (TypeError, ValueError):
        return None
    if a.ndim != 2 or a.shape[1] != width or a.dtype.kind not in "fiu":
        return None
    return a.astype(np.float64)


def _held(raw: Any) -> str:
    """What an authored value is, for messages: its USD value type (``IntArray``, ``Vec3f``)."""
    return type(raw).__name__


def int_array(raw: Any) -> np.ndarray | None:
    """An int[] value as int64, or None when it is anything else."""
    try:
        a = np.asarray(raw)
    except (TypeError, ValueError):
        return None
    if a.ndim != 1 or a.dtype.kind not in "iu":
        return None
    return a.astype(np.int64)


def _read_primvar(
    prim: Any, name: str, time: Any, width: int, summary: Summary
) -> tuple[np.ndarray, str] | None:
    """An authored primvar flattened to (N, width) float32, with its interpolation."""
    pv = UsdGeom.PrimvarsAPI(prim).GetPrimvar(name)
    if not pv or not pv.HasValue():
        return None
    raw = pv.Get(time)
    if raw is None:
        return None
    vals = _vectors(raw, width)
    if vals is None:
        summary.missing(
            f"primvars of another type than float{width}[] (primvar ignored)",
            prim.GetPath(),
            f"primvars:{name} holds {_held(raw)}",
        )
        return None
    if pv.IsIndexed():
        idx = np.asarray(pv.GetIndices(time), dtype=np.int64)
        if idx.size and (idx.min() < 0 or idx.max() >= len(vals)):
            summary.missing(
                "primvar indices out of range (primvar ignored)", prim.GetPath(), f"primvars:{name}"
            )
            return None
        vals = vals[idx]
    return vals.astype(np.float32), str(pv.GetInterpolation())


def read_mesh(prim: Any, time: Any, uv_name: str, summary: Summary) -> tuple[MeshData, np.ndarray]:
    """Triangulates a UsdGeomMesh. Returns the mesh and the face index of each triangle."""
    mesh = UsdGeom.Mesh(prim)
    path = prim.GetPath()
    pts = mesh.GetPointsAttr().Get(time)
    counts = mesh.GetFaceVertexCountsAttr().Get(time)
    fvi = mesh.GetFaceVertexIndicesAttr().Get(time)
    if pts is None or counts is None or fvi is None:
        raise MeshError(f"mesh {path}: no points or faces at this time")
    points = _vectors(pts, 3)
    if points is None:
        raise MeshError(f"mesh {path}: points holds {_held(pts)}, not point3f[]")
    counts_a, fvi_a = int_array(counts), int_array(fvi)
    for name, raw, a in (("faceVertexCounts", counts, counts_a), ("faceVertexIndices", fvi, fvi_a)):
        if a is None:
            raise MeshError(f"mesh {path}: {name} holds {_held(raw)}, not int[]")
    if len(points) == 0 or len(counts_a) == 0:
        raise MeshError(f"mesh {path}: no points or faces at this time")
    if not np.all(np.isfinite(points)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(points), axis=1))[0])
        raise MeshError(f"mesh {path}: point {bad} is not finite ({points[bad].tolist()})")
    if counts_a.min() < 0 or int(counts_a.sum()) != fvi_a.size:
        raise MeshError(
            f"mesh {path}: faceVertexCounts sum to {int(counts_a.sum())} but there are "
            f"{fvi_a.size} faceVertexIndices"
        )
    if fvi_a.size and (fvi_a.min() < 0 or fvi_a.max() >= len(points)):
        k = int(np.flatnonzero((fvi_a < 0) | (fvi_a >= len(points)))[0])
        raise MeshError(
            f"mesh {path}: faceVertexIndices[{k}] = {int(fvi_a[k])} is out of range "
            f"(the mesh has {len(points)} points)"
        )
    if np.any(counts_a < 3):
        summary.unsupported("faces with fewer than 3 vertices (dropped)", path)
    holes = np.asarray(mesh.GetHoleIndicesAttr().Get(time) or [], dtype=np.int64)
    left = mesh.GetOrientationAttr().Get(time) == UsdGeom.Tokens.leftHanded
    tri_corners, tri_face = triangulate(counts_a, holes, left)
    if tri_corners.shape[0] == 0:
        raise MeshError(f"mesh {path}: no triangles after triangulation")
    face_of_corner = np.repeat(np.arange(counts_a.size, dtype=np.int64), counts_a)

    # Normals: primvars:normals wins over the normals attribute.
    normals = _read_primvar(prim, "normals", time, 3, summary)
    if normals is None:
        n_attr = mesh.GetNormalsAttr()
        raw = n_attr.Get(time) if n_attr.HasAuthoredValue() else None
        vals = _vectors(raw, 3) if raw is not None else None
        if raw is not None and vals is None:
            summary.missing(
                "normals of another type than normal3f[] (computed from the faces instead)",
                path,
                f"normals holds {_held(raw)}",
            )
        elif vals is not None and len(vals):
            normals = (vals.astype(np.float32), str(mesh.GetNormalsInterpolation()))
    uv = _read_primvar(prim, uv_name, time, 2, summary) if uv_name else None
    tangents = _read_tangents(prim, time, summary)

    attrs: list[tuple[str, np.ndarray, str]] = []
    for label, item in (("normals", normals), ("uv", uv), ("tangents", tangents)):
        if item is not None:
            attrs.append((label, item[0], item[1]))
    shared = all(
        i in (UsdGeom.Tokens.vertex, UsdGeom.Tokens.varying, UsdGeom.Tokens.constant) for _, _, i in attrs
    )
    if shared:
        positions = points.astype(np.float32)
        indices = fvi_a[tri_corners]
        out: dict[str, np.ndarray] = {}
        for label, vals, interp in attrs:
            if interp == UsdGeom.Tokens.constant:
                out[label] = np.broadcast_to(vals[:1], (len(points), vals.shape[1])).copy()
            elif len(vals) >= len(points):
                out[label] = vals[: len(points)]
            else:
                summary.unsupported(f"{label} with the wrong element count (ignored)", path)
        md = MeshData(
            positions,
            indices.astype(np.uint32),
            out.get("normals"),
            out.get("uv"),
            tangents=out.get("tangents"),
        )
    else:
        used = np.unique(tri_corners)
        cols = [points[fvi_a[used]].astype(np.float32)]
        names = ["p"]
        for label, vals, interp in attrs:
            pc = _per_corner(vals, interp, used, fvi_a, face_of_corner)
            if pc is None:
                summary.unsupported(f"{label} with the wrong element count (ignored)", path)
                continue
            cols.append(np.asarray(pc, dtype=np.float32))
            names.append(label)
        table = np.ascontiguousarray(np.concatenate(cols, axis=1))
        key = table.view(np.dtype((np.void, table.dtype.itemsize * table.shape[1]))).ravel()
        _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
        remap = np.empty(int(used.max()) + 1, dtype=np.int64)
        remap[used] = inverse.ravel()
        verts = table[first]
        off = 3
        got: dict[str, np.ndarray] = {}
        for label in names[1:]:
            w = _WIDTH[label]
            got[label] = verts[:, off : off + w]
            off += w
        md = MeshData(
            np.ascontiguousarray(verts[:, :3]),
            remap[tri_corners].astype(np.uint32),
            got.get("normals"),
            got.get("uv"),
            tangents=got.get("tangents"),
        )
    if md.normals is not None:
        md.normals = np.ascontiguousarray(md.normals, dtype=np.float32)
        lengths = np.linalg.norm(md.normals, axis=1)
        if not np.all(np.isfinite(lengths)) or np.any(lengths < 1e-12):
            summary.unsupported("zero or non-finite normals (normals ignored)", path)
            md.normals = None
    if md.uvs is not None:
        md.uvs = np.ascontiguousarray(md.uvs, dtype=np.float32)
        if not np.all(np.isfinite(md.uvs)):
            summary.unsupported("non-finite uvs (uvs ignored)", path)
            md.uvs = None
    if md.tangents is not None:
        md.tangents = np.ascontiguousarray(md.tangents, dtype=np.float32)
        xyz = np.linalg.norm(md.tangents[:, :3], axis=1)
        if not np.all(np.isfinite(md.tangents)) or np.any(xyz < 1e-12):
            summary.unsupported("zero or non-finite tangents (computed at build instead)", path)
            md.tangents = None
    scheme = mesh.GetSubdivisionSchemeAttr().Get(time)
    if md.normals is None and scheme not in (None, UsdGeom.Tokens.none):
        summary.unsupported("subdivision surfaces (rendered as the control cage, smooth normals)", path)
        md.normals = smooth_normals(md.positions, md.indices)
    return md, tri_face


_WIDTH = {"normals": 3, "uv": 2, "tangents": 4}


def _read_tangents(prim: Any, time: Any, summary: Summary) -> tuple[np.ndarray, str] | None:
    """Authored ``primvars:tangents`` as (N, 4): float4 values are xyz + the bitangent sign (the
    MikkTSpace layout); float3 values get w = sign(dot(N x T, B)) from ``primvars:bitangents``
    when those are authored with the same layout, else w = +1. (covray takes the bitangent sign
    at a hit from the triangle's uv orientation, so w only matters to other readers.)"""
    pv = UsdGeom.PrimvarsAPI(prim).GetPrimvar("tangents")
    if not pv or not pv.HasValue():
        return None
    raw = pv.Get(time)
    shape = np.asarray(raw).shape if raw is not None else ()
    width = int(shape[1]) if len(shape) == 2 else 0
    if width not in (3, 4):
        summary.unsupported(
            "primvars:tangents that are not float3[] or float4[] (computed at build instead)",
            prim.GetPath(),
            str(pv.GetTypeName()),
        )
        return None
    item = _read_primvar(prim, "tangents", time, width, summary)
    if item is None:
        return None
    vals, interp = item
    if width == 4:
        vals = vals.copy()
        vals[:, 3] = np.where(vals[:, 3] < 0.0, -1.0, 1.0)
        return vals, interp
    w = np.ones((len(vals), 1), dtype=np.float32)
    bit = _read_primvar(prim, "bitangents", time, 3, summary)
    normals = _read_primvar(prim, "normals", time, 3, summary)
    if normals is None:
        n_attr = UsdGeom.Mesh(prim).GetNormalsAttr()
        raw = n_attr.Get(time) if n_attr.HasAuthoredValue() else None
        if raw is not None and len(raw):
            normals = (
                np.asarray(raw, dtype=np.float32).reshape(-1, 3),
                str(UsdGeom.Mesh(prim).GetNormalsInterpolation()),
            )
    if (
        bit is not None
        and normals is not None
        and bit[1] == interp == normals[1]
        and len(bit[0]) == len(vals) == len(normals[0])
    ):
        d = np.sum(np.cross(normals[0], vals) * bit[0], axis=1)
        w[:, 0] = np.where(d < 0.0, -1.0, 1.0)
    return np.concatenate([vals, w], axis=1), interp


def smooth_normals(positions: np.ndarray, indices: np.ndarray) -> np.ndarray | None:
    """Area-weighted vertex normals; None where a vertex has no area around it."""
    p = positions.astype(np.float64)
    t = indices.astype(np.int64)
    fn = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    vn = np.zeros_like(p)
    for k in range(3):
        np.add.at(vn, t[:, k], fn)
    lengths = np.linalg.norm(vn, axis=1)
    if np.any(lengths[np.unique(t)] < 1e-30):
        return None
    lengths[lengths == 0] = 1.0
    return (vn / lengths[:, None]).astype(np.float32)


# ---- implicit gprims ---------------------------------------------------------------------------

_SEGMENTS = 64
_RINGS = 32


def _axis_perm(axis: str) -> np.ndarray:
    """Maps a shape built around +Z onto `axis` (a cyclic permutation: handedness kept)."""
    if axis == "X":
        return np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], dtype=np.float64)
    if axis == "Y":
        return np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], dtype=np.float64)
    return np.eye(3)


def _grid(rows: int, cols: int, fn: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A (rows+1) x (cols+1) parametric grid: fn(s, t) -> (positions, normals); uv = (s, t)."""
    s, t = np.meshgrid(np.linspace(0, 1, cols + 1), np.linspace(0, 1, rows + 1))
    p, n = fn(s.ravel(), t.ravel())
    uv = np.stack([s.ravel(), t.ravel()], axis=1)
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    a = (r * (cols + 1) + c).ravel()
    b, d = a + 1, a + cols + 1
    tri = np.concatenate([np.stack([a, b, d + 1], 1), np.stack([a, d + 1, d], 1)])
    return p, n, uv, tri


def _orient(p: np.ndarray, n: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Flips triangles whose winding disagrees with the analytic vertex normals."""
    g = np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]])
    flip = np.einsum("ij,ij->i", g, n[tri].sum(axis=1)) < 0
    tri = tri.copy()
    tri[flip, 1], tri[flip, 2] = tri[flip, 2].copy(), tri[flip, 1].copy()
    area = np.linalg.norm(g, axis=1)
    return tri[area > 1e-14 * max(float(area.max(initial=0)), 1e-30)]


def _assemble(parts: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]], axis: str) -> MeshData:
    perm = _axis_perm(axis)
    ps, ns, uvs, tris, base = [], [], [], [], 0
    for p, n, uv, tri in parts:
        tri = _orient(p, n, tri)
        ps.append(p @ perm.T)
        ns.append(n @ perm.T)
        uvs.append(uv)
        tris.append(tri + base)
        base += len(p)
    return MeshData(
        np.concatenate(ps).astype(np.float32),
        np.concatenate(tris).astype(np.uint32),
        np.concatenate(ns).astype(np.float32),
        np.concatenate(uvs).astype(np.float32),
    )


def _sphere_part(r: float, z0: float = 0.0, th0: float = 0.0, th1: float = math.pi) -> Any:
    def fn(s: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        phi = 2 * math.pi * s
        th = th1 - (th1 - th0) * t  # t = 0 at the bottom of the band
        n = np.stack([np.cos(phi) * np.sin(th), np.sin(phi) * np.sin(th), np.cos(th)], axis=1)
        return n * r + np.array([0, 0, z0]), n

    rings = max(2, round(_RINGS * (th1 - th0) / math.pi))
    return _grid(rings, _SEGMENTS, fn)


def _tube_part(r0: float, r1: float, z0: float, z1: float) -> Any:
    slope = (r0 - r1) / (z1 - z0) if z1 != z0 else 0.0

    def fn(s: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        phi = 2 * math.pi * s
        r = r0 + (r1 - r0) * t
        p = np.stack([r * np.cos(phi), r * np.sin(phi), z0 + (z1 - z0) * t], axis=1)
        n = np.stack([np.cos(phi), np.sin(phi), np.full_like(phi, slope)], axis=1)
        return p, n / np.linalg.norm(n, axis=1, keepdims=True)

    return _grid(1, _SEGMENTS, fn)


def _cap_part(r: float, z: float, up: bool) -> Any:
    def fn(s: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        phi = 2 * math.pi * s
        rr = r * t
        p = np.stack([rr * np.cos(phi), rr * np.sin(phi), np.full_like(phi, z)], axis=1)
        n = np.tile([0.0, 0.0, 1.0 if up else -1.0], (len(s), 1))
        return p, n

    p, n, uv, tri = _grid(1, _SEGMENTS, fn)
    uv = np.stack([0.5 + 0.5 * p[:, 0] / r, 0.5 + 0.5 * p[:, 1] / r], axis=1) if r > 0 else uv
    return p, n, uv, tri


def _box_part(size: float) -> Any:
    h = size / 2
    ps, ns, uvs, tris = [], [], [], []
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[axis] = sign
            u = np.zeros(3)
            u[(axis + 1) % 3] = 1.0
            v = np.cross(n, u)
            c = n * h
            quad = [c - u * h - v * h, c + u * h - v * h, c + u * h + v * h, c - u * h + v * h]
            base = len(ps) * 4
            ps.append(np.array(quad))
            ns.append(np.tile(n, (4, 1)))
            uvs.append(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float64))
            tris.append(np.array([[0, 1, 2], [0, 2, 3]]) + base)
    return np.concatenate(ps), np.concatenate(ns), np.concatenate(uvs), np.concatenate(tris)


def implicit_shape(prim: Any, time: Any) -> tuple[MeshData, tuple[Any, ...]] | None:
    """Tessellates an implicit gprim; also returns a key identifying its shape (for sharing)."""

    def get(name: str, default: float) -> float:
        a = prim.GetAttribute(name)
        v = a.Get(time) if a else None
        if v is None:
            return default
        f, why = conform(v, "float")
        if why is not None:
            raise MeshError(f"{prim.GetTypeName()} {prim.GetPath()}: {name} holds {why}")
        return f

    def axis() -> str:
        a = prim.GetAttribute("axis")
        v = a.Get(time) if a else None
        return str(v or "Z")

    t = prim.GetTypeName()
    if t == "Sphere":
        r = get("radius", 1.0)
        key: tuple[Any, ...] = ("sphere", r)
        return _assemble([_sphere_part(r)], "Z"), key
    if t == "Cube":
        s = get("size", 2.0)
        return _assemble([_box_part(s)], "Z"), ("cube", s)
    if t in ("Cylinder", "Cylinder_1"):
        h = get("height", 2.0)
        if t == "Cylinder_1":
            r0, r1 = get("radiusBottom", 1.0), get("radiusTop", 1.0)
        else:
            r0 = r1 = get("radius", 1.0)
        parts = [_tube_part(r0, r1, -h / 2, h / 2), _cap_part(r1, h / 2, True), _cap_part(r0, -h / 2, False)]
        return _assemble(parts, axis()), ("cylinder", r0, r1, h, axis())
    if t == "Cone":
        h, r = get("height", 2.0), get("radius", 1.0)
        parts = [_tube_part(r, 0.0, -h / 2, h / 2), _cap_part(r, -h / 2, False)]
        return _assemble(parts, axis()), ("cone", r, h, axis())
    if t in ("Capsule", "Capsule_1"):
        h = get("height", 1.0)
        if t == "Capsule_1":
            r0, r1 = get("radiusBottom", 0.5), get("radiusTop", 0.5)
        else:
            r0 = r1 = get("radius", 0.5)
        parts = [
            _tube_part(r0, r1, -h / 2, h / 2),
            _sphere_part(r1, h / 2, 0.0, math.pi / 2),
            _sphere_part(r0, -h / 2, math.pi / 2, math.pi),
        ]
        return _assemble(parts, axis()), ("capsule", r0, r1, h, axis())
    if t == "Plane":
        w, length = get("width", 2.0), get("length", 2.0)

        def fn(s: np.ndarray, tt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            p = np.stack([(s - 0.5) * w, (tt - 0.5) * length, np.zeros_like(s)], axis=1)
            return p, np.tile([0.0, 0.0, 1.0], (len(s), 1))

        return _assemble([_grid(1, 1, fn)], axis()), ("plane", w, length, axis())
    return None


IMPLICIT_TYPES = frozenset(
    {"Sphere", "Cube", "Cylinder", "Cylinder_1", "Cone", "Capsule", "Capsule_1", "Plane"}
)
