"""The evaluated depsgraph to a covray SceneDesc dict (what ``covray.Scene.from_dict`` takes).

``export_scene`` is a pure function of the depsgraph and the settings, so the interactive
viewport can reuse it. Each part lives in its own module: ``camera``, ``mesh``, ``material``,
``textures``, ``light``, ``world``. Approximations are collected in ``ExportResult.report``.
"""

import math
from dataclasses import dataclass
from typing import Any

from . import bounds
from .camera import export_camera, render_region, render_size
from .context import ExportContext, Options
from .light import export_light
from .material import black_material, default_material, export_material
from .mesh import export_mesh
from .report import ExportError, Report
from .world import export_world

__all__ = ["ExportError", "ExportResult", "Report", "export_scene", "render_region", "render_size"]

GEOMETRY = {"MESH", "CURVE", "SURFACE", "META", "FONT"}


@dataclass
class ExportResult:
    """The scene description and what the exporter had to approximate."""

    desc: dict[str, Any]
    report: Report
    width: int
    height: int
    crop: tuple[int, int, int, int] | None
    stats: dict[str, int]


def _integrator(settings: Any) -> dict[str, Any]:
    return {
        "type": settings.integrator,
        "max_depth": int(settings.max_bounces) + 2,  # Cycles' bounces N = covray depth N + 2
        "clamp": float(settings.clamp),
        "filter_textures": bool(settings.filter_textures),
    }


def _film(settings: Any, width: int, height: int, crop: Any) -> dict[str, Any]:
    half = 0.5 * float(settings.filter_width)
    if settings.pixel_filter == "BOX":
        filt = {"type": "box", "radius": half}
    else:
        filt = {"type": "gaussian", "radius": half, "sigma": float(settings.filter_width) / 6.0}
    film: dict[str, Any] = {"width": width, "height": height, "filter": filt}
    if crop is not None:
        film["crop"] = list(crop)
    return film


def _is_holdout(ob: Any, view_layer: Any) -> bool:
    if getattr(ob, "is_holdout", False):
        return True
    original = getattr(ob, "original", None)
    get = getattr(original, "holdout_get", None)
    if get is None or view_layer is None:
        return False
    try:
        return bool(get(view_layer=view_layer))
    except (TypeError, RuntimeError):
        return False


def _placeable(matrix: Any) -> bool:
    """Finite and not singular: what SceneDesc validation accepts as a placement."""
    m = [[float(matrix[r][c]) for c in range(4)] for r in range(4)]
    if not all(math.isfinite(x) for row in m for x in row):
        return False
    det = (
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    )
    return abs(det) >= 1e-30


def _instance(inst: Any, depsgraph: Any, ctx: ExportContext, stats: dict[str, int]) -> None:
    ob = inst.object
    if (ob.type in GEOMETRY or ob.type == "LIGHT") and not _placeable(inst.matrix_world):
        ctx.report.warn(f"object '{ob.name}'", "non-finite or singular transforms (object skipped)")
        return
    if ob.type == "LIGHT":
        export_light(ob, inst.matrix_world.copy(), ctx)
        return
    if ob.type not in GEOMETRY:
        if ob.type in {"CURVES", "POINTCLOUD", "VOLUME", "GREASEPENCIL"}:
            ctx.report.warn(f"object '{ob.name}'", f"{ob.type} objects are not supported (skipped)")
        return
    if not inst.is_instance and not inst.show_self:
        return
    where = f"object '{ob.name}'"
    holdout = _is_holdout(ob, depsgraph.view_layer)
    if holdout:
        ctx.report.warn(where, "holdout is rendered black and opaque (no alpha cut-out)")
        materials = [black_material(ctx)]
    else:
        slots = [s.material for s in ob.material_slots]
        ctx.current_object = ob
        materials = [export_material(m, ctx) for m in slots] or [default_material(ctx)]
    if not getattr(ob, "visible_camera", True):
        ctx.report.warn(where, "ray visibility is not supported (the object is visible to all rays)")
    labels = [f"material '{s.material.name_full}'" for s in ob.material_slots if s.material]
    tangents = any(m in ctx.needs_tangents for m in labels)
    attributes = tuple(sorted(set().union(*(ctx.needs_attributes.get(m, set()) for m in labels))))
    data = ob.data
    key = data.as_pointer() if data is not None and ob.type == "MESH" else ("object", ob.name)
    if ob.type == "MESH" and data is not None and not inst.is_instance and ob.modifiers:
        key = ("evaluated", ob.original.name)
    mesh = export_mesh(ob, depsgraph, key, tangents, ctx, attributes)
    if mesh is None:
        return
    m = inst.matrix_world
    if bounds.reach(m, ctx.mesh_extent.get(mesh, 0.0)) > bounds.MAX_COORDINATE:
        ctx.report.warn(where, f"placed beyond {bounds.MAX_COORDINATE:g} units (object skipped)")
        return
    stats["instances"] += 1
    ctx.instances.append(
        {
            "name": ob.name if not inst.is_instance else f"{inst.parent.name}/{ob.name}",
            "mesh": mesh,
            "materials": materials,
            "world_from_object": [float(m[r][c]) for r in range(4) for c in range(4)],
        }
    )


def export_scene(
    depsgraph: Any,
    settings: Any,
    options: Options | None = None,
    *,
    view: tuple[dict[str, Any], int, int] | None = None,
) -> ExportResult:
    """Exports the evaluated depsgraph with the engine settings ``settings`` (``scene.covray``).

    ``view`` = (camera desc, width, height) replaces the scene camera and the render size (the
    viewport's view: no camera object needed, no crop). Raises :class:`ExportError` when the
    scene cannot be rendered (no camera, an unreadable texture); everything else is
    approximated and reported.
    """
    scene = depsgraph.scene_eval
    if options is None:
        options = Options(filter_textures=bool(settings.filter_textures))
    ctx = ExportContext(options=options)
    if view is not None:
        camera, width, height = view
        crop = None
    else:
        width, height = render_size(scene.render)
        crop = render_region(scene.render, width, height)
        cam = scene.camera.evaluated_get(depsgraph) if scene.camera is not None else None
        camera = export_camera(scene, cam, width, height, ctx)
    stats = {"instances": 0}
    for inst in depsgraph.object_instances:
        _instance(inst, depsgraph, ctx, stats)
    world = export_world(scene.world, ctx)
    seed = int(settings.seed) + (scene.frame_current if settings.use_animated_seed else 0)
    desc = {
        "camera": camera,
        "film": _film(settings, width, height, crop),
        "integrator": _integrator(settings),
        "sampler": {"spp": int(settings.samples), "seed": seed},
        "textures": ctx.textures,
        "materials": ctx.materials,
        "meshes": ctx.meshes,
        "instances": ctx.instances,
        "lights": ctx.lights,
        "world": world,
    }
    stats["meshes"] = len(ctx.meshes)
    stats["materials"] = len(ctx.materials)
    stats["textures"] = len(ctx.textures)
    stats["lights"] = len(ctx.lights)
    return ExportResult(desc, ctx.report, width, height, crop, stats)
