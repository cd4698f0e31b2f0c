"""The value types the UsdPreviewSurface specification gives the inputs of its nodes, and the
check every authored value passes where it enters the reader.

A value authored with another type than the spec's (``inputs:roughness`` as a string, a colour
as one float), or with a non-finite component, is not used: the reader takes the spec's fallback
and records a finding naming the attribute, so the render completes and exits with 2. Inputs of
nodes outside the spec (MaterialX nodes, say) are passed through unchecked.

Spec: "UsdPreviewSurface Specification" (openusd.org, release 2.5): UsdPreviewSurface,
UsdUVTexture, UsdTransform2d and the UsdPrimvarReader family.
"""

from __future__ import annotations

import math
from typing import Any

from pxr import Sdf

# kind: "float", "int", "token", "asset", or ("float", n) for float2/3/4 and colours.
_F2, _F3, _F4 = ("float", 2), ("float", 3), ("float", 4)
SPEC: dict[str, dict[str, Any]] = {
    "UsdPreviewSurface": {
        "diffuseColor": _F3,
        "emissiveColor": _F3,
        "useSpecularWorkflow": "int",
        "specularColor": _F3,
        "metallic": "float",
        "roughness": "float",
        "clearcoat": "float",
        "clearcoatRoughness": "float",
        "opacity": "float",
        "opacityMode": "token",
        "opacityThreshold": "float",
        "ior": "float",
        "normal": _F3,
        "displacement": "float",
        "occlusion": "float",
    },
    "UsdUVTexture": {
        "file": "asset",
        "st": _F2,
        "wrapS": "token",
        "wrapT": "token",
        "fallback": _F4,
        "scale": _F4,
        "bias": _F4,
        "sourceColorSpace": "token",
    },
    "UsdTransform2d": {"in": _F2, "rotation": "float", "scale": _F2, "translation": _F2},
    "UsdPrimvarReader_float": {"varname": "token", "fallback": "float"},
    "UsdPrimvarReader_float2": {"varname": "token", "fallback": _F2},
    "UsdPrimvarReader_float3": {"varname": "token", "fallback": _F3},
    "UsdPrimvarReader_float4": {"varname": "token", "fallback": _F4},
    "UsdPrimvarReader_int": {"varname": "token", "fallback": "int"},
    "UsdPrimvarReader_string": {"varname": "token", "fallback": "token"},
    "UsdPrimvarReader_normal": {"varname": "token", "fallback": _F3},
    "UsdPrimvarReader_point": {"varname": "token", "fallback": _F3},
    "UsdPrimvarReader_vector": {"varname": "token", "fallback": _F3},
}

# Writers commonly author the float4 texture inputs with three components: the fourth (alpha)
# is then the spec's default.
_ALPHA_PAD = {"scale": 1.0, "fallback": 1.0, "bias": 0.0}


def _number(v: Any) -> float | None:
    # bool is an int in Python but a different USD type.
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    f = float(v)
    return f if math.isfinite(f) else None


def checked(shader_id: str, name: str, value: Any) -> tuple[Any, str | None]:
    """``(value, None)`` when ``value`` fits the spec's type for input ``name`` of a node
    ``shader_id`` (converted to plain Python: float, int, str, a list of floats), otherwise
    ``(None, why)``. Inputs the spec does not list pass unchanged."""
    kind = SPEC.get(shader_id, {}).get(name)
    if kind is None:
        return value, None
    if kind == ("float", 4) and name in _ALPHA_PAD and hasattr(value, "__len__") and len(value) == 3:
        value = [*value, _ALPHA_PAD[name]]
    return conform(value, kind)


def conform(value: Any, kind: Any) -> tuple[Any, str | None]:
    """``(value, None)`` when ``value`` is of `kind` ("float", "int", "bool", "token",
    "asset", or ("float", n) / ("int", n) for tuples), converted to plain Python; otherwise
    ``(None, why)``. Floats must be finite."""
    if kind == "float":
        f = _number(value)
        return (f, None) if f is not None else (None, _why("a finite float", value))
    if kind == "int":
        ok = isinstance(value, int) and not isinstance(value, bool)
        return (int(value), None) if ok else (None, _why("an int", value))
    if kind == "bool":
        return (value, None) if isinstance(value, bool) else (None, _why("a bool", value))
    if kind == "token":
        return (str(value), None) if isinstance(value, str) else (None, _why("a token", value))
    if kind == "asset":
        if isinstance(value, Sdf.AssetPath):
            return value, None
        return (Sdf.AssetPath(value), None) if isinstance(value, str) else (None, _why("an asset", value))
    elem, n = kind
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        return None, _why(f"{elem}{n}", value)
    try:
        comps = list(value)
    except TypeError:
        return None, _why(f"{elem}{n}", value)
    if elem == "int":
        ok = len(comps) == n and all(isinstance(c, int) and not isinstance(c, bool) for c in comps)
        return ([int(c) for c in comps], None) if ok else (None, _why(f"int{n}", value))
    nums = [_number(c) for c in comps]
    if len(nums) != n or any(c is None for c in nums):
        return None, _why(f"float{n} with finite components", value)
    return nums, None


def _why(expected: str, value: Any) -> str:
    text = repr(value)
    if len(text) > 40:
        text = text[:37] + "..."
    return f"{type(value).__name__} {text}, expected {expected}"


BAD_ATTRIBUTE = "attributes of another type than the schema's, or not finite (the schema's fallback used)"


def read(attr: Any, time: Any, kind: Any, summary: Any) -> Any:
    """The authored value of `attr` at `time` conformed to `kind` (see :func:`conform`), or None
    when nothing is authored or what is authored does not fit (recorded in `summary`)."""
    if not attr or not attr.HasAuthoredValue():
        return None
    v = attr.Get(time)
    if v is None:
        return None
    v, why = conform(v, kind)
    if why is not None:
        summary.missing(BAD_ATTRIBUTE, attr.GetPath(), why)
        return None
    return v
