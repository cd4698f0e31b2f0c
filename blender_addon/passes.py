"""Which Blender render passes covray fills, and from which core layer.

Kept free of ``bpy`` so the table can be read by tests and tools. Names of the footprint
passes are the stable AOV names of the design (``footprint0``, ``footprint1``,
``footprint_texels``, ``filtered_depth``); Blender shows them under the same names on the
Render Layers node and in multi-layer EXR files.
"""

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class PassSpec:
    """One Blender pass: its name, channels and type, and the core layer it is read from."""

    name: str
    chan_id: str
    kind: str  # 'COLOR', 'VECTOR' or 'VALUE'
    layer: str

    @property
    def channels(self) -> int:
        return len(self.chan_id)


COMBINED = PassSpec("Combined", "RGBA", "COLOR", "beauty")
DEPTH = PassSpec("Depth", "Z", "VALUE", "depth")
NORMAL = PassSpec("Normal", "XYZ", "VECTOR", "normal")
DENOISING = (
    PassSpec("Denoising Normal", "XYZ", "VECTOR", "normal"),
    PassSpec("Denoising Albedo", "RGB", "COLOR", "albedo"),
)
FOOTPRINT = (
    PassSpec("footprint0", "XYZ", "VECTOR", "footprint0"),
    PassSpec("footprint1", "XYZ", "VECTOR", "footprint1"),
    PassSpec("footprint_texels", "XYZ", "VECTOR", "footprint_texels"),
    PassSpec("filtered_depth", "X", "VALUE", "filtered_depth"),
)

# Blender reports no-hit depth as "very far"; Cycles writes 1e10 there too.
DEPTH_NO_HIT = 1e10


def enabled_passes(settings: Any, view_layer: Any) -> list[PassSpec]:
    """The passes to register for ``view_layer`` with ``scene.covray`` = ``settings``."""
    out = [COMBINED]
    if getattr(view_layer, "use_pass_z", False):
        out.append(DEPTH)
    if getattr(view_layer, "use_pass_normal", False):
        out.append(NORMAL)
    if settings.use_pass_denoising:
        out.extend(DENOISING)
    out.extend(p for p in FOOTPRINT if getattr(settings, f"use_pass_{p.name}"))
    return out
