"""UsdLux lights as covray lights, emissive meshes and the world.

Units follow the UsdLux spec ("Quantities and Units"): the emitted radiance is
``intensity * 2^exposure * color * blackbody(colorTemperature)`` in nits, divided, when
``normalize`` is on, by the light's world-space area (area lights) or by
``pi sin^2(angle/2)`` (a distant light, whose intensity is then its illuminance in lux).

- RectLight, DiskLight and CylinderLight are one-sided emissive meshes: a rect or disk in the
  local XY plane emitting toward local -Z, a cylinder around local X emitting outward (no caps).
  A RectLight's texture becomes the emission texture.
- SphereLight is a covray point light of the sphere's radiant intensity ``L pi r^2`` with the
  sphere's world radius (an emitting sphere of radiance ``L``, sampled by the cone it subtends);
  with treatAsPoint (or radius 0) the radius is 0 (a delta light). With a ShapingAPI cone it is
  a spot light of the same radius.
- DistantLight emits along its local -Z with irradiance ``L pi sin^2(angle/2)`` (``L`` when the
  angle is 0, or when normalized) and its angle: a disk of radiance ``L`` (unnormalized) in the
  cone of that angular diameter, delta when the angle is 0.
- DomeLight is the world: constant radiance, or a lat-long texture oriented as the spec says
  (top pole +Y of the light's frame, image centre toward local +Z, longitude +pi/2 at +X).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pxr import Sdf, UsdLux

from covray.usd import _mesh
from covray.usd._frame import MAX_COORDINATE, MAX_RADIANCE, StageFrame, decompose, reach, row_major
from covray.usd._inputs import conform
from covray.usd._material import CORE_FORMATS, _image_info, _read_with_oiio, blackbody_rgb
from covray.usd._summary import Summary

LIGHT_TYPES = frozenset(
    {"RectLight", "DiskLight", "SphereLight", "DistantLight", "DomeLight", "DomeLight_1", "CylinderLight"}
)
_DISK_SEGMENTS = 64


@dataclass
class LightOutput:
    """What the lights add to a SceneDesc."""

    lights: list[dict[str, Any]] = field(default_factory=list)
    meshes: list[dict[str, Any]] = field(default_factory=list)
    materials: list[dict[str, Any]] = field(default_factory=list)
    instances: list[dict[str, Any]] = field(default_factory=list)
    textures: list[dict[str, Any]] = field(default_factory=list)
    world: dict[str, Any] | None = None


BAD_LIGHT_INPUT = "light inputs of another type than the schema's, or not finite (the schema's fallback used)"


def _get(summary: Summary, prim: Any, time: Any, name: str, default: Any) -> Any:
    """The attribute's value, checked against the type of the schema fallback `default` (a
    finite float, a bool, a token or asset, a float triple); a value of another type is
    recorded in `summary` and the fallback is used."""
    a = prim.GetAttribute(name)
    if not a:
        return default
    v = a.Get(time)
    if v is None:
        return default
    kind = _kind(default)
    if kind is None:
        return v
    v, why = conform(v, kind)
    if why is not None:
        summary.missing(BAD_LIGHT_INPUT, a.GetPath(), f"{why}; fallback {default!r}")
        return default
    return v


def _kind(default: Any) -> Any:
    """The value kind of :func:`conform` that a schema fallback stands for (None: unchecked)."""
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, (int, float)):
        return "float"
    if isinstance(default, str):
        return "token"
    if isinstance(default, tuple):
        return ("float", len(default))
    return None


def _fmt3(v: Any) -> str:
    return "(" + ", ".join(f"{float(x):.3g}" for x in v) + ")"


def base_radiance(prim: Any, time: Any, summary: Summary) -> np.ndarray:
    """intensity * 2^exposure * color * colorTemperature, before normalisation."""
    get = functools.partial(_get, summary, prim, time)
    intensity = float(get("inputs:intensity", 1.0))
    exposure = float(get("inputs:exposure", 0.0))
    color = np.array(get("inputs:color", (1.0, 1.0, 1.0)), dtype=np.float64)
    if bool(get("inputs:enableColorTemperature", False)):
        color = color * np.array(blackbody_rgb(float(get("inputs:colorTemperature", 6500.0))))
    return intensity * 2.0**exposure * color


def _emitter_material(name: str, radiance: np.ndarray, texture: str | None = None) -> dict[str, Any]:
    emission: Any = [float(x) for x in radiance]
    if texture is not None:
        emission = {"texture": texture, "scale": [float(x) for x in radiance]}
    return {
        "name": name,
        "bsdf": {"type": "diffuse", "reflectance": 0.0},
        "emission": emission,
        "emission_two_sided": False,
    }


def _area_scale(world: np.ndarray) -> tuple[float, float, float]:
    _, _, s = decompose(world)
    return float(s[0]), float(s[1]), float(s[2])


def translate_light(
    prim: Any, world: np.ndarray, frame: StageFrame, time: Any, summary: Summary, out: LightOutput
) -> None:
    """Adds the light at `prim` (stage world matrix `world`, column vectors) to `out`."""
    get = functools.partial(_get, summary, prim, time)
    t = str(prim.GetTypeName())
    path = str(prim.GetPath())
    L = base_radiance(prim, time, summary)
    if not np.all(L <= MAX_RADIANCE):
        summary.missing(
            f"light intensities beyond covray's bound (clamped to {MAX_RADIANCE:g})", path, _fmt3(L)
        )
        L = np.minimum(L, MAX_RADIANCE)
    normalize = bool(get("inputs:normalize", False))
    cw = frame.matrix(world)  # covray world-from-light, metres
    directional = t in ("DomeLight", "DomeLight_1", "DistantLight")
    if not np.all(np.isfinite(cw)) or (not directional and reach(cw, 1.0) > MAX_COORDINATE):
        summary.missing(
            f"lights with non-finite transforms or beyond {MAX_COORDINATE:g} scene units (light skipped)",
            path,
        )
        return
    if prim.GetRelationship("light:filters") and prim.GetRelationship("light:filters").GetTargets():
        summary.unsupported("light filters (ignored)", path)
    for api in ("ShadowAPI",):
        if prim.HasAPI(getattr(UsdLux, api)) and not bool(get("inputs:shadow:enable", True)):
            summary.unsupported("lights with shadows disabled (shadows rendered)", path)
    if prim.GetAttribute("inputs:shaping:ies:file") and get("inputs:shaping:ies:file", None):
        summary.unsupported("IES profiles (ignored)", path)
    focus = float(get("inputs:shaping:focus", 0.0))
    if focus > 0:
        summary.unsupported("shaping focus (ignored)", path)
    cone = float(get("inputs:shaping:cone:angle", 180.0))
    if t in ("DomeLight", "DomeLight_1"):
        _dome(prim, world, frame, time, summary, out, L, t)
        return
    if t == "DistantLight":
        angle = max(float(get("inputs:angle", 0.53)), 0.0)
        if angle >= MAX_DISTANT_ANGLE:
            summary.unsupported(
                f"DistantLight angles of {MAX_DISTANT_ANGLE:g} deg or more (rendered at that angle)",
                path,
                f"{angle:g} deg",
            )
            angle = MAX_DISTANT_ANGLE
        e = L if normalize or angle == 0.0 else L * cone_projected_solid_angle(math.radians(angle) / 2.0)
        d = cw[:3, :3] @ np.array([0.0, 0.0, -1.0])
        out.lights.append(
            {
                "type": "distant",
                "direction": _unit(d),
                "irradiance": [float(x) for x in e],
                "angle_deg": angle,
            }
        )
        return
    sx, sy, sz = _area_scale(cw)
    if t == "SphereLight":
        r = float(get("inputs:radius", 0.5))
        point = bool(get("treatAsPoint", False)) or r <= 0.0
        rw = max(r, 0.0) * max(sx, sy, sz)
        if max(sx, sy, sz) - min(sx, sy, sz) > 1e-6 * max(sx, sy, sz) and not point:
            summary.unsupported("non-uniformly scaled sphere lights (the largest scale used)", path)
        area = 4 * math.pi * rw * rw
        L2 = L / area if normalize and area > 0 else L
        intensity = L2 * math.pi * rw * rw if rw > 0 else L2
        light: dict[str, Any] = {
            "position": [float(x) for x in cw[:3, 3]],
            "intensity": [float(x) for x in intensity],
            "radius": 0.0 if point else rw,
        }
        if cone < 180.0:
            soft = min(max(float(get("inputs:shaping:cone:softness", 0.0)), 0.0), 1.0)
            axis = cw[:3, :3] @ np.array([0.0, 0.0, -1.0])
            light.update(
                type="spot", direction=_unit(axis), cone_angle_deg=2.0 * cone, cone_delta_deg=soft * cone
            )
        else:
            light["type"] = "point"
        out.lights.append(light)
        return
    if cone < 180.0:
        summary.unsupported("shaping cones on area lights (ignored)", path)
    if t == "RectLight":
        w = float(get("inputs:width", 1.0))
        h = float(get("inputs:height", 1.0))
        p = np.array(
            [[-w / 2, -h / 2, 0], [w / 2, -h / 2, 0], [w / 2, h / 2, 0], [-w / 2, h / 2, 0]], dtype=np.float32
        )
        # Front face toward -Z: clockwise seen from +Z.
        idx = np.array([[0, 2, 1], [0, 3, 2]], dtype=np.uint32)
        uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float32)
        md = _mesh.MeshData(p, idx, np.tile([0.0, 0.0, -1.0], (4, 1)).astype(np.float32), uv)
        tex = _light_texture(prim, time, summary, out)
        area = _mesh_area(md, cw)
        _emitter(path, md, cw, L / area if normalize else L, out, tex)
        return
    if t == "DiskLight":
        r = float(get("inputs:radius", 0.5))
        n = _DISK_SEGMENTS
        # Polygon radius chosen so the polygon's area is the disk's.
        rp = r * math.sqrt(2 * math.pi / (n * math.sin(2 * math.pi / n)))
        ang = np.arange(n) * 2 * math.pi / n
        ring = np.stack([rp * np.cos(ang), rp * np.sin(ang), np.zeros(n)], axis=1)
        p = np.concatenate([[[0.0, 0.0, 0.0]], ring]).astype(np.float32)
        k = np.arange(n)
        idx = np.stack([np.zeros(n, dtype=np.int64), (k + 1) % n + 1, k + 1], axis=1).astype(np.uint32)
        md = _mesh.MeshData(p, idx, np.tile([0.0, 0.0, -1.0], (n + 1, 1)).astype(np.float32))
        area = _mesh_area(md, cw)
        _emitter(path, md, cw, L / area if normalize else L, out)
        return
    if t == "CylinderLight":
        r = float(get("inputs:radius", 0.5))
        length = float(get("inputs:length", 1.0))
        md = _mesh._assemble([_mesh._tube_part(r, r, -length / 2, length / 2)], "X")
        area = _mesh_area(md, cw)
        _emitter(path, md, cw, L / area if normalize else L, out)
        return
    summary.unsupported("light types covray does not know (ignored)", path, t)


#: covray's distant lights take angular diameters below 180 degrees.
MAX_DISTANT_ANGLE = 179.0


def cone_projected_solid_angle(half_angle: float) -> float:
    """pi sin^2(theta) for a cone of half-angle theta facing a plane (pi past 90 degrees): the
    irradiance of unit radiance from the cone, as covray's core defines a sun's irradiance."""
    return math.pi if half_angle >= math.pi / 2 else math.pi * math.sin(half_angle) ** 2


def _unit(v: np.ndarray) -> list[float]:
    n = float(np.linalg.norm(v))
    return [float(x) / n for x in v] if n > 0 else [0.0, 0.0, -1.0]


def _mesh_area(md: _mesh.MeshData, cw: np.ndarray) -> float:
    p = md.positions.astype(np.float64) @ cw[:3, :3].T
    t = md.indices.astype(np.int64)
    return float(
        0.5 * np.linalg.norm(np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]]), axis=1).sum()
    )


def _emitter(
    path: str, md: _mesh.MeshData, cw: np.ndarray, L: np.ndarray, out: LightOutput, texture: str | None = None
) -> None:
    name = f"{path}#light"
    out.meshes.append(md.desc(name))
    out.materials.append(_emitter_material(name, L, texture))
    out.instances.append(
        {"name": path, "mesh": name, "materials": [name], "world_from_object": row_major(cw)}
    )


def _light_texture(prim: Any, time: Any, summary: Summary, out: LightOutput) -> str | None:
    get = functools.partial(_get, summary, prim, time)
    asset = get("inputs:texture:file", None)
    if asset is None or not str(getattr(asset, "path", "")):
        return None
    path = str(asset.resolvedPath or "")
    if not path:
        summary.missing("missing textures (light rendered untextured)", prim.GetPath(), str(asset.path))
        return None
    name = f"{prim.GetPath()}#texture"
    info = _image_info(path)
    if info.get("error"):
        summary.missing("unreadable textures (light rendered untextured)", prim.GetPath(), info["error"])
        return None
    out.textures.append(_image_texture(name, path, info, summary, prim.GetPath()))
    return name


def _image_texture(
    name: str, path: str, info: dict[str, Any], summary: Summary, owner: Any
) -> dict[str, Any]:
    from pathlib import Path

    cs = "linear" if info.get("float") else "srgb"
    if Path(path).suffix.lower() in CORE_FORMATS:
        source: Any = {"path": path}
    else:
        data = _read_with_oiio(path)
        if data is None:
            summary.missing("textures in formats only OpenImageIO reads, without OpenImageIO", owner, path)
            data = np.zeros((1, 1, 3), np.float32)
        source = {
            "inline": {
                "width": data.shape[1],
                "height": data.shape[0],
                "channels": data.shape[2],
                "data": data,
            }
        }
    return {
        "type": "image",
        "name": name,
        "source": source,
        "color_space": cs,
        "filter": "bilinear",
        "wrap": "repeat",
    }


# Maps a direction in the dome's frame (USD: +Y pole, image centre at +Z, +X at longitude pi/2)
# to covray's environment frame (+Z pole, image centre at +X, u growing toward -Y).
_USD_DOME_TO_COVRAY_ENV = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], dtype=np.float64)


def _dome(
    prim: Any,
    world: np.ndarray,
    frame: StageFrame,
    time: Any,
    summary: Summary,
    out: LightOutput,
    L: np.ndarray,
    t: str,
) -> None:
    get = functools.partial(_get, summary, prim, time)
    path = prim.GetPath()
    if out.world is not None:
        summary.unsupported("more than one DomeLight (the first used)", path)
        return
    asset = get("inputs:texture:file", None)
    if asset is None or not str(getattr(asset, "path", "")):
        out.world = {"type": "constant", "radiance": [float(x) for x in L]}
        return
    file = str(asset.resolvedPath or "")
    info = _image_info(file) if file else {"error": "not found"}
    if not file or info.get("error"):
        summary.missing("missing textures (dome rendered as its colour)", path, str(asset.path))
        out.world = {"type": "constant", "radiance": [float(x) for x in L]}
        return
    fmt = str(get("inputs:texture:format", "automatic"))
    if fmt not in ("automatic", "latlong"):
        summary.unsupported("dome texture formats other than latlong (read as latlong)", path, fmt)
    if max(L) - min(L) > 1e-6 * max(max(L), 1e-30):
        summary.unsupported("tinted textured domes (the tint's mean used)", path)
    # Rotation: world (covray) direction -> dome frame -> covray env frame must be a turn about Z.
    _, r, _ = decompose(frame.rotation @ world)
    pole = np.eye(3)
    if t == "DomeLight_1":
        axis = str(get("poleAxis", "scene"))
        if axis == "Z" or (axis == "scene" and frame.up_axis == "Z"):
            pole = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=np.float64)  # +90 deg about X
    m = _USD_DOME_TO_COVRAY_ENV @ (r @ pole).T
    if abs(m[2, 2] - 1.0) > 1e-4:
        summary.unsupported("dome orientations whose pole is not covray's +Z (the turn about Z kept)", path)
    rotation = -math.degrees(math.atan2(m[1, 0], m[0, 0]))
    name = f"{path}#texture"
    tex = _image_texture(name, file, info, summary, path)
    tex["color_space"] = "linear" if info.get("float") else "srgb"
    out.textures.append(tex)
    out.world = {
        "type": "environment",
        "texture": name,
        "strength": float(np.mean(L)),
        "rotation_deg": rotation,
    }


__all__ = ["LIGHT_TYPES", "LightOutput", "Sdf", "translate_light"]
