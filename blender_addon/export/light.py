"""Blender lights to SceneDesc lights, in Cycles' units (measured against Cycles 5.0):
point and spot intensity I = P / 4π W/sr, area radiance L = P / (π A), sun irradiance = strength
whatever its Angle.

Area lights become one-sided emissive meshes (a black surface emitting along the light's -Z);
points and spots become SceneDesc point and spot lights with the light's Radius (a sphere of
radiance I / (π r²), as Cycles' sphere lights with Soft Falloff off); suns become distant lights
with the sun's Angle.

Ray visibility: Cycles lights are not seen by camera rays unless Object > Visibility > Camera is
on (off by default, for every light type). covray never shows point, spot and sphere lights or a
delta sun to any ray; a sun with an angle and area lights are seen by every ray, camera rays
included. Where the two differ for the camera the light is named in the export report.
"""

import math
from typing import Any

import numpy as np

from . import bounds
from .context import ExportContext

DISK_SEGMENTS = 64


def _power(light: Any) -> np.ndarray:
    """Colour x power x 2^exposure (x blackbody colour when temperature is on), linear RGB."""
    color = np.array(light.color[:3], dtype=np.float64)
    if getattr(light, "use_temperature", False):
        color = color * np.array(light.temperature_color[:3])
    return color * float(light.energy) * 2.0 ** float(getattr(light, "exposure", 0.0))


def _axes(matrix: Any) -> tuple[list[float], list[float]]:
    m = np.array(matrix, dtype=np.float64)
    position = m[:3, 3]
    direction = -m[:3, 2]
    n = np.linalg.norm(direction)
    direction = direction / n if n > 0 else np.array([0.0, 0.0, -1.0])
    return [float(x) for x in position], [float(x) for x in direction]


def area_outline(shape: str, size_x: float, size_y: float) -> np.ndarray:
    """The light's outline in its local XY plane, clockwise seen from +Z (so the front face,
    counter-clockwise, looks down -Z, where Blender's area lights emit)."""
    if shape == "SQUARE":
        size_y = size_x
    if shape in {"SQUARE", "RECTANGLE"}:
        hx, hy = 0.5 * size_x, 0.5 * size_y
        return np.array([[-hx, -hy, 0], [-hx, hy, 0], [hx, hy, 0], [hx, -hy, 0]], dtype=np.float64)
    if shape == "DISK":
        size_y = size_x
    t = -np.arange(DISK_SEGMENTS) * (2.0 * math.pi / DISK_SEGMENTS)
    return np.stack([0.5 * size_x * np.cos(t), 0.5 * size_y * np.sin(t), np.zeros_like(t)], axis=1)


def _area(ob: Any, light: Any, matrix: Any, ctx: ExportContext, where: str) -> None:
    outline = area_outline(light.shape, light.size, light.size_y)
    n = len(outline)
    indices = np.array([[0, k, k + 1] for k in range(1, n - 1)], dtype=np.uint32)
    m = np.array(matrix, dtype=np.float64)
    world = outline @ m[:3, :3].T + m[:3, 3]
    # Validation bounds the placement by Σ|m_ij| max|p| + |t| row by row (bounds.reach), which
    # bounds every world corner too: the corners may lie inside while a huge scale along the
    # light's normal does not. A non-finite matrix makes the reach NaN or infinite.
    far = bounds.reach(m, float(np.abs(outline).max()))
    if not bounds.coordinates_ok(outline) or not far <= bounds.MAX_COORDINATE:
        ctx.report.warn(where, f"an area light beyond {bounds.MAX_COORDINATE:g} units is skipped")
        return
    tri = world[indices]
    area = 0.5 * float(np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum())
    if not area > 0.0:
        ctx.report.warn(where, "an area light of zero size is skipped")
        return
    if getattr(light, "spread", math.pi) < math.pi - 1e-4:
        ctx.report.warn(where, "area light Spread is not supported (rendered at 180°)")
    # Radiance from the polygon's own area keeps the light's total power exact (a 64-gon is
    # 0.16% smaller than its ellipse).
    normalize = getattr(light, "normalize", True)
    radiance = bounds.radiance(
        ctx.color.rgb(list(_power(light) / (math.pi * (area if normalize else 1.0)))),
        ctx.report,
        where,
        "power",
    )
    if radiance is None:
        return
    mesh = ctx.unique_name(f"light:{ob.name}")
    ctx.meshes.append({"name": mesh, "positions": outline.astype(np.float32), "indices": indices.ravel()})
    mat = ctx.unique_name(f"light:{ob.name}")
    ctx.materials.append(
        {
            "name": mat,
            "bsdf": {"type": "diffuse", "reflectance": 0.0},
            "emission": radiance,
            "emission_two_sided": False,
        }
    )
    ctx.instances.append(
        {"name": ob.name, "mesh": mesh, "materials": [mat], "world_from_object": m.ravel().tolist()}
    )


#: covray's distant lights take angular diameters below 180 degrees.
MAX_SUN_ANGLE_DEG = 179.0


def _visibility(ob: Any, light: Any, where: str, ctx: ExportContext) -> None:
    """Reports where covray's camera visibility of the light differs from Cycles'."""
    camera = bool(getattr(ob, "visible_camera", False))
    seen_by_covray = light.type == "AREA" or (light.type == "SUN" and float(light.angle) > 0.0)
    if camera and not seen_by_covray:
        ctx.report.warn(where, "Visibility > Camera is on, but covray does not show this light to the camera")
    elif seen_by_covray and not camera:
        ctx.report.warn(
            where,
            "Visibility > Camera is off, but covray shows this light to camera rays (it is seen if in view)",
        )


def export_light(ob: Any, matrix: Any, ctx: ExportContext) -> None:
    """Appends the light object ``ob`` placed at ``matrix`` to the description."""
    light = ob.data
    where = f"light '{ob.name}'"
    if getattr(light, "use_nodes", False) and light.node_tree is not None:
        ctx.report.warn(where, "light node trees are not supported (colour and power used)")
    position, direction = _axes(matrix)
    _visibility(ob, light, where, ctx)
    if light.type != "SUN" and not bounds.coordinates_ok(np.array(position)):
        ctx.report.warn(where, f"a light beyond {bounds.MAX_COORDINATE:g} units is skipped")
        return
    if light.type == "AREA":
        _area(ob, light, matrix, ctx, where)
        return
    if light.type == "SUN":
        irradiance = bounds.radiance(ctx.color.rgb(list(_power(light))), ctx.report, where, "strength")
        if irradiance is None:
            return
        angle = math.degrees(float(light.angle)) if float(light.angle) > 0.0 else 0.0  # NaN too
        if angle > MAX_SUN_ANGLE_DEG:
            ctx.report.warn(where, f"sun Angle above {MAX_SUN_ANGLE_DEG:g}° is rendered at that angle")
            angle = MAX_SUN_ANGLE_DEG
        ctx.lights.append(
            {"type": "distant", "direction": direction, "irradiance": irradiance, "angle_deg": angle}
        )
        return
    intensity = bounds.radiance(
        ctx.color.rgb(list(_power(light) / (4.0 * math.pi))), ctx.report, where, "power"
    )
    if intensity is None:
        return
    radius = bounds.length(light.shadow_soft_size, ctx.report, where, "Radius")
    # Cycles' Soft Falloff (on by default): a disk facing each lit point, I/(d² + r²).
    soft = {"soft_falloff": True} if radius > 0.0 and getattr(light, "use_soft_falloff", False) else {}
    if light.type == "POINT":
        ctx.lights.append(
            {"type": "point", "position": position, "intensity": intensity, "radius": radius, **soft}
        )
    elif light.type == "SPOT":
        half = 0.5 * float(light.spot_size)
        blend = float(light.spot_blend)
        if not (0.0 < half <= 0.5 * math.pi and 0.0 <= blend <= 1.0):  # NaN too
            ctx.report.warn(where, "a spot Size or Blend out of range (light skipped)")
            return
        cos_half = math.cos(half)
        # Cycles smooths over cos θ in [cos_half, cos_half + (1 - cos_half) · blend].
        inner = math.acos(min(1.0, cos_half + (1.0 - cos_half) * blend))
        ctx.lights.append(
            {
                "type": "spot",
                "position": position,
                "direction": direction,
                "intensity": intensity,
                "cone_angle_deg": math.degrees(2.0 * half),
                "cone_delta_deg": max(math.degrees(half - inner), 0.0),  # acos(cos x) may round below x
                "radius": radius,
                **soft,
            }
        )
    else:
        ctx.report.warn(where, f"{light.type} lights are not supported (skipped)")
