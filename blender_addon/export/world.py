"""The Blender world (Background node, optionally fed by an Environment Texture)."""

from typing import Any

from . import bounds
from .context import ExportContext
from .nodes import upstream, value
from .textures import environment_texture


def export_world(world: Any, ctx: ExportContext) -> dict[str, Any]:
    """The SceneDesc world for ``world`` (None is black)."""
    if world is None:
        return {"type": "none"}
    where = f"world '{world.name}'"
    tree = world.node_tree if getattr(world, "use_nodes", True) else None
    out = tree.get_output_node("CYCLES") if tree is not None else None
    if out is None:
        return _constant(ctx.color.rgb(world.color), 1.0, ctx, where)
    node, _ = upstream(out.inputs["Surface"])
    if node is None:
        return {"type": "none"}
    if node.bl_idname != "ShaderNodeBackground":
        ctx.report.unsupported_node(where, node.name, node.bl_idname, "black world used")
        return {"type": "none"}
    if upstream(node.inputs["Strength"])[0] is not None:
        ctx.report.warn(where, "a linked Background Strength is not supported (its own value used)")
    checked = bounds.radiance(
        [node.inputs["Strength"].default_value], ctx.report, where, "Background Strength"
    )
    if checked is None:
        return {"type": "none"}
    strength = checked[0]
    src, out_socket = upstream(node.inputs["Color"])
    if src is None:
        return _constant(ctx.color.rgb(value(node.inputs["Color"])), strength, ctx, where)
    if src.bl_idname == "ShaderNodeTexEnvironment":
        texture, rotation = environment_texture(src, ctx, where)
        if texture is None:
            return {"type": "none"}
        return {"type": "environment", "texture": texture, "strength": strength, "rotation_deg": rotation}
    if src.bl_idname == "ShaderNodeRGB":
        return _constant(ctx.color.rgb(value(out_socket)), strength, ctx, where)
    ctx.report.unsupported_node(where, src.name, src.bl_idname, "the Background colour used")
    return _constant(ctx.color.rgb(value(node.inputs["Color"])), strength, ctx, where)


def _constant(rgb: list[float], strength: float, ctx: ExportContext, where: str) -> dict[str, Any]:
    radiance = bounds.radiance([c * strength for c in rgb], ctx.report, where, "colour")
    if radiance is None or max(radiance) <= 0.0:
        return {"type": "none"}
    return {"type": "constant", "radiance": radiance}
