"""State shared by the exporters of one scene: the description being built, caches, options."""

from dataclasses import dataclass, field
from typing import Any

from .color import ColorConverter
from .report import Report


@dataclass
class Options:
    """Export choices that come from ``scene.covray``."""

    filter_textures: bool = True


@dataclass
class ExportContext:
    """The SceneDesc lists under construction and the lookups that keep them shared."""

    report: Report = field(default_factory=Report)
    color: ColorConverter = field(default_factory=ColorConverter)
    options: Options = field(default_factory=Options)
    textures: list[dict[str, Any]] = field(default_factory=list)
    materials: list[dict[str, Any]] = field(default_factory=list)
    meshes: list[dict[str, Any]] = field(default_factory=list)
    instances: list[dict[str, Any]] = field(default_factory=list)
    lights: list[dict[str, Any]] = field(default_factory=list)
    # caches: key -> name in the description
    texture_names: dict[Any, str] = field(default_factory=dict)
    image_sources: dict[Any, tuple[dict[str, Any], str]] = field(default_factory=dict)
    material_names: dict[Any, str] = field(default_factory=dict)
    mesh_names: dict[Any, str | None] = field(default_factory=dict)
    mesh_digests: dict[str, str] = field(default_factory=dict)
    mesh_extent: dict[str, float] = field(default_factory=dict)  # max |coordinate| per mesh
    # materials that use a normal map need tangents on their meshes
    needs_tangents: set[str] = field(default_factory=set)
    # mesh attributes a material's Attribute / Color Attribute nodes read ("" = the mesh's
    # render colour attribute), by material label
    needs_attributes: dict[str, set[str]] = field(default_factory=dict)
    # shader nodes on the path being mapped (a cyclic link must not recurse for ever)
    visiting: set[int] = field(default_factory=set)
    # the pattern graph of the material being mapped (pattern.Graph), and the object it is
    # mapped for (Generated and Object coordinates follow it)
    graph: Any = None
    current_object: Any = None
    # materials whose graph follows an object: material key -> that object's name
    object_materials: dict[Any, str] = field(default_factory=dict)
    _used_names: set[str] = field(default_factory=set)

    def unique_name(self, base: str) -> str:
        """``base``, or ``base.1``, ``base.2``... if taken (names are unique per kind and scene)."""
        name, k = base, 0
        while name in self._used_names:
            k += 1
            name = f"{base}.{k}"
        self._used_names.add(name)
        return name
