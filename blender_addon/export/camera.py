"""The scene camera and render region to the SceneDesc camera and film."""

import math
from typing import Any

import numpy as np

from . import bounds
from .context import ExportContext
from .report import ExportError

FIT = {"AUTO": "larger", "HORIZONTAL": "x", "VERTICAL": "y"}


def render_size(render: Any) -> tuple[int, int]:
    """The full frame in pixels (resolution x percentage)."""
    s = render.resolution_percentage / 100.0
    return max(1, int(render.resolution_x * s)), max(1, int(render.resolution_y * s))


def render_region(render: Any, width: int, height: int) -> tuple[int, int, int, int] | None:
    """The render region as ``(x0, y0, x1, y1)`` pixels, row 0 at the top (None = whole frame)."""
    if not render.use_border:
        return None
    x0 = round(render.border_min_x * width)
    x1 = round(render.border_max_x * width)
    # Blender measures the border from the bottom edge.
    y0 = height - round(render.border_max_y * height)
    y1 = height - round(render.border_min_y * height)
    x0, x1 = max(0, min(x0, width)), max(0, min(x1, width))
    y0, y1 = max(0, min(y0, height)), max(0, min(y1, height))
    if x1 <= x0 or y1 <= y0:
        return None
    if (x0, y0, x1, y1) == (0, 0, width, height):
        return None
    return x0, y0, x1, y1


def _unscaled(matrix: Any, where: str) -> list[float]:
    """``matrix`` with unit axes (a scaled camera must not change its rays), row-major. An axis
    scaled to zero is rebuilt from the other two, as the view through the camera shows it."""
    m = np.array(matrix, dtype=np.float64)
    if not np.all(np.isfinite(m)) or np.max(np.abs(m[:3, 3])) > bounds.MAX_COORDINATE:
        raise ExportError(
            f"{where} has a non-finite transform or lies beyond {bounds.MAX_COORDINATE:g} units"
        )
    axes = m[:3, :3].T.copy()  # rows: the camera's x, y and z axes
    norms = np.linalg.norm(axes, axis=1)
    flat = [c for c in range(3) if not norms[c] > 1e-30]
    if len(flat) > 1:
        raise ExportError(f"{where} is scaled to zero along more than one axis")
    for c in range(3):
        if c not in flat:
            axes[c] /= norms[c]
    if flat:
        c = flat[0]
        axes[c] = np.cross(axes[(c + 1) % 3], axes[(c + 2) % 3])
        n = np.linalg.norm(axes[c])
        if not n > 1e-12:
            raise ExportError(f"{where} is scaled to zero along more than one axis")
        axes[c] /= n
    m[:3, :3] = axes.T
    return [float(x) for x in m.ravel()]


def export_camera(scene: Any, cam_ob: Any, width: int, height: int, ctx: ExportContext) -> dict[str, Any]:
    """The SceneDesc camera for ``cam_ob`` (evaluated) rendering a ``width`` x ``height`` frame."""
    if cam_ob is None:
        raise ExportError("the scene has no active camera")
    cd = cam_ob.data
    where = f"camera '{cam_ob.name}'"
    if cd.type not in ("PERSP", "ORTHO"):
        ctx.report.warn(where, f"{cd.type} cameras are rendered as perspective")
    render = scene.render
    if abs(render.pixel_aspect_x - render.pixel_aspect_y) > 1e-6:
        ctx.report.warn(where, "non-square pixel aspect is not supported")
    fit = cd.sensor_fit
    sensor = cd.sensor_height if fit == "VERTICAL" else cd.sensor_width
    fov = 2.0 * math.atan(0.5 * sensor / cd.lens)
    if not cd.clip_start < cd.clip_end:
        raise ExportError(f"{where}: Clip Start ({cd.clip_start:g}) is not before Clip End ({cd.clip_end:g})")
    desc: dict[str, Any] = {
        "placement": {"matrix": _unscaled(cam_ob.matrix_world, where)},
        "fov_deg": math.degrees(fov),
        "fov_axis": FIT[fit],
        "shift": [float(cd.shift_x), float(cd.shift_y)],
        "near_clip": float(cd.clip_start),
        "far_clip": float(cd.clip_end),
    }
    if cd.type == "ORTHO":
        # Orthographic Scale spans the fitted side, as the field of view does.
        if not (cd.ortho_scale > 0.0 and math.isfinite(cd.ortho_scale)):
            raise ExportError(f"{where}: Orthographic Scale must be positive")
        del desc["fov_deg"]
        desc.update({"projection": "orthographic", "ortho_size": float(cd.ortho_scale)})
        if cd.dof.use_dof:
            ctx.report.warn(where, "depth of field of an orthographic camera is not rendered")
        return desc
    dof = cd.dof
    if dof.use_dof:
        if dof.focus_object is not None:
            cam_pos = np.array(cam_ob.matrix_world.translation)
            target = np.array(dof.focus_object.matrix_world.translation)
            axis = -np.array(cam_ob.matrix_world.to_3x3().col[2])
            axis /= max(np.linalg.norm(axis), 1e-12)
            focus = float(np.dot(target - cam_pos, axis))
        else:
            focus = float(dof.focus_distance)
        unit = float(scene.unit_settings.scale_length) or 1.0
        desc["lens_radius"] = 0.5 * (cd.lens * 1e-3) / max(dof.aperture_fstop, 1e-6) / unit
        desc["focus_distance"] = max(focus, 1e-4)
        if dof.aperture_blades > 0 or abs(dof.aperture_ratio - 1.0) > 1e-6:
            ctx.report.warn(where, "aperture blades and ratio are not supported (round aperture)")
    return desc
