"""covray's bounds on scene values, applied where Blender's values enter the export.

SceneDesc validation rejects non-finite numbers, coordinates beyond ``MAX_COORDINATE`` and
radiance beyond ``MAX_RADIANCE`` (docs/robustness.md; ``rust/scene/src/validate.rs``). Blender
lets a user type any of those, so the exporter checks them itself and skips or clamps what it
cannot render with a warning that names the object, instead of handing validation a scene it
refuses as a whole.
"""

from typing import Any

import numpy as np

from .report import Report

# The core's bounds are f32 (rust/scene/src/validate.rs): 1e12 and 1e18 rounded to f32 lie just
# below their decimal values, and a value between passed here but not there.
MAX_COORDINATE = float(np.float32(1e12))
MAX_RADIANCE = float(np.float32(1e18))


def radiance(values: Any, report: Report, where: str, what: str) -> list[float] | None:
    """``values`` (a colour x power) as covray takes it: None, with a warning, if a component is
    not finite; negative components clamped to 0 and those above ``MAX_RADIANCE`` to it."""
    a = np.asarray(values, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        report.warn(where, f"non-finite {what} (skipped)")
        return None
    if np.any(a < 0.0):
        report.warn(where, f"negative {what} is not supported (clamped to 0)")
        a = np.maximum(a, 0.0)
    if np.any(a > MAX_RADIANCE):
        report.warn(where, f"{what} beyond covray's bound of {MAX_RADIANCE:g} (clamped)")
        a = np.minimum(a, MAX_RADIANCE)
    return [float(x) for x in a]


def length(value: float, report: Report, where: str, what: str) -> float:
    """A radius or size: non-finite and negative become 0, huge ones ``MAX_COORDINATE``."""
    v = float(value)
    if not v >= 0.0:  # negative or NaN
        report.warn(where, f"a negative or non-finite {what} is rendered as 0")
        return 0.0
    if v > MAX_COORDINATE:
        report.warn(where, f"{what} beyond covray's bound of {MAX_COORDINATE:g} (clamped)")
        return MAX_COORDINATE
    return v


def coordinates_ok(points: np.ndarray) -> bool:
    """All finite and within ``MAX_COORDINATE``."""
    return bool(np.all(np.abs(points) <= MAX_COORDINATE))  # NaN compares False


def reach(matrix: Any, extent: float) -> float:
    """An upper bound on |M p| over points with |p_i| <= ``extent``: how far an instance of a
    mesh reaches from the origin."""
    m = np.asarray(matrix, dtype=np.float64).reshape(4, 4)
    return float(np.max(np.abs(m[:3, :3]).sum(axis=1) * extent + np.abs(m[:3, 3])))


#: SceneDesc's ranges for a material's scalar parameters: (low, high, fallback when non-finite).
_UNIT = (0.0, 1.0)
_FLOATS = {
    "roughness": (*_UNIT, 0.5),
    "metallic": (*_UNIT, 0.0),
    "transmission": (*_UNIT, 0.0),
    "specular_tint": (*_UNIT, 0.0),
    "anisotropy": (0.0, 0.99, 0.0),
    "specular": (0.0, 1e6, 0.5),
    "ior": (1e-3, 1e6, 1.5),
}
_COLORS = ("reflectance", "base_color", "transmittance")
#: Blender's default surface grey, for a colour that is not a number.
_FALLBACK_GREY = 0.8


def _conform_color(value: Any, report: Report, where: str, what: str) -> Any:
    if isinstance(value, dict):
        return value  # a texture (its scale and bias come from the exporter, not the user)
    a = np.atleast_1d(np.asarray(value, dtype=np.float64))
    if not np.all(np.isfinite(a)):
        report.warn(where, f"a non-finite {what} (Blender's default grey used)")
        return [_FALLBACK_GREY] * 3
    if np.any(a < 0.0) or np.any(a > MAX_RADIANCE):
        report.warn(where, f"a {what} outside [0, {MAX_RADIANCE:g}] (clamped)")
        a = np.clip(a, 0.0, MAX_RADIANCE)
    return [float(x) for x in a] if a.size > 1 else float(a[0])


def conform_material(desc: dict[str, Any], report: Report, where: str) -> None:
    """Brings the numbers of a material description into SceneDesc's ranges in place: Blender
    sockets take any value a user types (NaN, 1e30, a negative IOR), validation none of them.
    Each change is a warning naming the material."""
    bsdf = desc.get("bsdf", {})
    for key, (lo, hi, fallback) in _FLOATS.items():
        v = bsdf.get(key)
        if v is None or isinstance(v, dict):
            continue
        v = float(v)
        if not np.isfinite(v):
            report.warn(where, f"a non-finite {key} (the default {fallback:g} used)")
            bsdf[key] = fallback
        elif not lo <= v <= hi:
            report.warn(where, f"{key} outside [{lo:g}, {hi:g}] (clamped)")
            bsdf[key] = min(max(v, lo), hi)
    for key in _COLORS:
        if key in bsdf:
            bsdf[key] = _conform_color(bsdf[key], report, where, key.replace("_", " "))
    fresnel = bsdf.get("fresnel")
    if isinstance(fresnel, dict) and "schlick" in fresnel:
        fresnel["schlick"] = _conform_color(fresnel["schlick"], report, where, "specular colour")
    strength = float(desc.get("emission_strength", 1.0))
    emission = desc.get("emission")
    if emission is not None:
        if not np.isfinite(strength) or strength < 0.0:
            report.warn(where, "a non-finite or negative emission strength (emission dropped)")
            desc.pop("emission")
            desc.pop("emission_strength", None)
        elif not isinstance(emission, dict):
            rgb = radiance(np.atleast_1d(emission) * strength, report, where, "emission")
            if rgb is None:
                desc.pop("emission")
            else:
                desc["emission"], desc["emission_strength"] = rgb if len(rgb) > 1 else rgb[0], 1.0
        elif strength > MAX_RADIANCE:
            report.warn(where, f"emission strength beyond covray's bound of {MAX_RADIANCE:g} (clamped)")
            desc["emission_strength"] = MAX_RADIANCE
    nm = desc.get("normal_map")
    if nm is not None and not (np.isfinite(nm.get("strength", 1.0)) and nm.get("strength", 1.0) >= 0.0):
        report.warn(where, "a non-finite or negative normal map strength (normal map dropped)")
        desc.pop("normal_map")
    disp = desc.get("displacement")
    if disp is not None and not all(np.isfinite(float(disp.get(k, 0.0))) for k in ("scale", "midlevel")):
        report.warn(where, "a non-finite displacement scale or midlevel (displacement dropped)")
        desc.pop("displacement")
