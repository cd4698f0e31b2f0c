"""Evaluated Blender meshes to SceneDesc meshes (numpy ``foreach_get`` only).

Blender stores normals, uvs and tangents per face corner; covray per vertex. Corners are
merged into one vertex when they share the vertex and every exported attribute, so smooth
regions stay shared and sharp edges, custom normals and uv seams split.
"""

import hashlib
from typing import Any

import numpy as np

from . import bounds
from .context import ExportContext


def _get(coll: Any, attr: str, n: int, dtype: Any) -> np.ndarray:
    a = np.empty(n, dtype=dtype)
    if n:
        coll.foreach_get(attr, a)
    return a


def _attribute(me: Any, name: str, loop_vert: np.ndarray) -> np.ndarray | None:
    """Mesh attribute ``name`` per face corner as (corners, 3) floats (colours linear, a float
    repeated, a 2D vector padded with 0); "" is the render colour attribute. None when the
    mesh has no such attribute on a point, corner or face."""
    if name == "":
        colors = getattr(me, "color_attributes", None)
        if colors is None or len(colors) == 0:
            return None
        index = getattr(colors, "render_color_index", -1)
        attr = colors[index] if 0 <= index < len(colors) else colors.active_color
    else:
        attr = me.attributes.get(name)
    if attr is None or attr.domain not in {"POINT", "CORNER", "FACE"}:
        return None
    n = len(attr.data)
    if attr.data_type in {"FLOAT_COLOR", "BYTE_COLOR"}:
        v = _get(attr.data, "color", n * 4, np.float32).reshape(n, 4)[:, :3]
    elif attr.data_type in {"FLOAT_VECTOR", "FLOAT2"}:
        width = 3 if attr.data_type == "FLOAT_VECTOR" else 2
        v = np.zeros((n, 3), np.float32)
        v[:, :width] = _get(attr.data, "vector", n * width, np.float32).reshape(n, width)
    elif attr.data_type in {"FLOAT", "INT", "BOOLEAN", "INT8"}:
        raw = np.array([float(d.value) for d in attr.data], np.float32)
        v = np.repeat(raw[:, None], 3, axis=1)
    else:
        return None
    if attr.domain == "POINT":
        return v[loop_vert]
    if attr.domain == "FACE":
        starts = _get(me.polygons, "loop_total", len(me.polygons), np.int32)
        return np.repeat(v, starts, axis=0)
    return v


def mesh_arrays(me: Any, with_tangents: bool, attributes: tuple[str, ...] = ()) -> dict[str, Any] | None:
    """Positions, indices, normals, uvs, tangents, face materials and the named ``attributes``
    of a Blender mesh, or None if it has no triangles."""
    me.calc_loop_triangles()
    nt, nl, nv = len(me.loop_triangles), len(me.loops), len(me.vertices)
    if nt == 0:
        return None
    tri_loops = _get(me.loop_triangles, "loops", nt * 3, np.int32)
    tri_mat = _get(me.loop_triangles, "material_index", nt, np.int32)
    co = _get(me.vertices, "co", nv * 3, np.float32).reshape(nv, 3)
    loop_vert = _get(me.loops, "vertex_index", nl, np.int32)

    columns: list[np.ndarray] = []
    names: list[tuple[str, int]] = []
    domain = getattr(me, "normals_domain", "CORNER")
    if domain == "POINT":
        vn = _get(me.vertex_normals, "vector", nv * 3, np.float32).reshape(nv, 3)
        columns.append(vn[loop_vert])
        names.append(("normals", 3))
    elif domain == "CORNER":
        columns.append(_get(me.corner_normals, "vector", nl * 3, np.float32).reshape(nl, 3))
        names.append(("normals", 3))
    # domain FACE: flat shading, the geometric normal is exact: no normals exported

    uv_layer = next((u for u in me.uv_layers if u.active_render), None) or me.uv_layers.active
    if uv_layer is not None:
        columns.append(_get(uv_layer.uv, "vector", nl * 2, np.float32).reshape(nl, 2))
        names.append(("uvs", 2))
        if with_tangents:
            me.calc_tangents(uvmap=uv_layer.name)
            tan = _get(me.loops, "tangent", nl * 3, np.float32).reshape(nl, 3)
            sign = _get(me.loops, "bitangent_sign", nl, np.float32).reshape(nl, 1)
            columns.append(np.concatenate([tan, sign], axis=1))
            names.append(("tangents", 4))

    found: list[str] = []
    for name in attributes:
        a = _attribute(me, name, loop_vert)
        if a is not None and np.all(np.isfinite(a)):
            columns.append(a)
            names.append((f"attr:{name}", 3))
            found.append(name)

    out: dict[str, Any] = {}
    if columns:
        # One row per corner: the vertex index (bit-cast) and its attributes; equal rows merge.
        rows = np.ascontiguousarray(np.concatenate([loop_vert.view(np.float32)[:, None], *columns], axis=1))
        keys = rows.view(np.dtype((np.void, rows.dtype.itemsize * rows.shape[1]))).ravel()
        _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
        out["positions"] = co[loop_vert[first]]
        col = 1
        for name, width in names:
            out[name] = rows[first, col : col + width]
            col += width
        out["indices"] = inverse.reshape(-1).astype(np.uint32)[tri_loops]
        if found:
            out["attributes"] = {name: out.pop(f"attr:{name}") for name in found}
    else:
        out["positions"] = co
        out["indices"] = loop_vert[tri_loops].astype(np.uint32)
    slots = max(len(me.materials), 1)
    if np.any(tri_mat != 0):
        out["face_materials"] = np.clip(tri_mat, 0, slots - 1).astype(np.uint32)
    return out


def _digest(arrays: dict[str, Any]) -> str:
    h = hashlib.blake2b(digest_size=20)
    flat = {k: v for k, v in arrays.items() if k != "attributes"}
    flat.update({f"attributes/{k}": v for k, v in arrays.get("attributes", {}).items()})
    for key in sorted(flat):
        a = np.ascontiguousarray(flat[key])
        h.update(f"{key}:{a.dtype}:{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def export_mesh(
    ob: Any,
    depsgraph: Any,
    key: Any,
    with_tangents: bool,
    ctx: ExportContext,
    attributes: tuple[str, ...] = (),
) -> str | None:
    """The SceneDesc mesh name for the evaluated object ``ob`` (exported once per ``key``),
    with the mesh ``attributes`` its materials read."""
    cache_key = (key, with_tangents, attributes)
    if cache_key in ctx.mesh_names:
        return ctx.mesh_names[cache_key]
    try:
        me = ob.to_mesh(preserve_all_data_layers=False, depsgraph=depsgraph)
    except RuntimeError:
        me = None
    name = None
    if me is not None:
        try:
            arrays = mesh_arrays(me, with_tangents, attributes)
        finally:
            ob.to_mesh_clear()
        if arrays is not None and not bounds.coordinates_ok(arrays["positions"]):
            ctx.report.warn(
                f"object '{ob.name}'",
                f"vertices that are not finite or beyond {bounds.MAX_COORDINATE:g} units (object skipped)",
            )
            arrays = None
        if arrays is not None:
            # Geometry Nodes hand out a fresh copy of an instanced mesh: equal content, one mesh.
            digest = _digest(arrays)
            name = ctx.mesh_digests.get(digest)
            if name is None:
                base = ob.data.name if ob.data is not None else ob.name
                name = ctx.unique_name(f"mesh:{base}")
                ctx.mesh_digests[digest] = name
                ctx.meshes.append({"name": name, **arrays})
                ctx.mesh_extent[name] = float(np.abs(arrays["positions"]).max())
    ctx.mesh_names[cache_key] = name
    return name
