"""The Blender side of the per-node tests (test_pattern_cycles.py, test_converter_cycles.py):
each case's node evaluated by Blender at given points. Texture and converter nodes that Geometry
Nodes has (Noise, Gradient, Wave, Math, Vector Math, Color Ramp, RGB Curves, Map Range, Clamp,
Mix, Separate/Combine Color) run on a point cloud through Geometry Nodes, whose nodes share
Cycles' definitions; the colour nodes it lacks (Gamma, Bright/Contrast, Hue/Saturation/Value)
are baked by Cycles itself. Run inside headless Blender by ``_bootstrap.py`` as
``bside_nodes:<function>``."""

from pathlib import Path
from typing import Any

import bpy
import numpy as np
from blender_addon.export.pattern import curve_table
from bside import new_material, quad


def _combined(nodes: Any, links: Any, xyz: Any, order: tuple[int, int, int]) -> Any:
    """A Combine XYZ of the point's coordinates in ``order``: the b and c vectors of a case."""
    comb = nodes.new("ShaderNodeCombineXYZ")
    for k, j in enumerate(order):
        links.new(xyz.outputs[j], comb.inputs[k])
    return comb


def _curve_mapping(n: Any) -> None:
    """Bends an RGB Curves node's curves: an S on the combined curve, a lift on red, a dip on
    blue (points added, so the curves are Blender's own Bezier interpolation)."""
    m = n.mapping
    m.curves[3].points.new(0.3, 0.2)
    m.curves[3].points.new(0.7, 0.85)
    m.curves[0].points.new(0.5, 0.65)
    m.curves[2].points.new(0.4, 0.25)
    m.update()


def _gn_case(tree: Any, case: dict[str, Any]) -> tuple[Any, str]:
    """The Blender nodes of one pattern case in a Geometry Nodes ``tree``, fed by the point's
    position (x, y, z as a, b, c); returns the output socket and the attribute type."""
    nodes, links = tree.nodes, tree.links
    pos = nodes.new("GeometryNodeInputPosition")
    xyz = nodes.new("ShaderNodeSeparateXYZ")
    links.new(pos.outputs[0], xyz.inputs[0])
    kind = case["kind"]
    if kind == "noise":
        n = nodes.new("ShaderNodeTexNoise")
        n.noise_dimensions = case["dims"]
        n.normalize = case["normalize"]
        # By identifier: a socket the dimensions hide (W in 2D/3D, Vector in 1D) has no name key.
        sockets = {s.identifier: s for s in n.inputs}
        links.new(pos.outputs[0], sockets["Vector"])
        for name in ("W", "Scale", "Detail", "Roughness", "Lacunarity", "Distortion"):
            sockets[name].default_value = case[name.lower()]
        return n.outputs[case["output"]], "FLOAT" if case["output"] == "Fac" else "FLOAT_COLOR"
    if kind == "math":
        n = nodes.new("ShaderNodeMath")
        n.operation = case["op"]
        n.use_clamp = case["clamp"]
        for k in range(3):
            links.new(xyz.outputs[k], n.inputs[k])
        return n.outputs[0], "FLOAT"
    if kind == "ramp":
        n = nodes.new("ShaderNodeValToRGB")
        ramp = n.color_ramp
        ramp.interpolation = case["interp"]
        stops = case["stops"]
        while len(ramp.elements) < len(stops):
            ramp.elements.new(0.5)
        for e, s in zip(ramp.elements, sorted(stops), strict=True):
            e.position = s[0]
            e.color = s[1:5]
        links.new(xyz.outputs[0], n.inputs["Fac"])
        return n.outputs["Color" if case["output"] == "color" else "Alpha"], (
            "FLOAT_COLOR" if case["output"] == "color" else "FLOAT"
        )
    if kind == "map_range":
        n = nodes.new("ShaderNodeMapRange")
        n.interpolation_type = case["interp"]
        n.clamp = case["clamp"]
        links.new(xyz.outputs[0], next(s for s in n.inputs if s.identifier == "Value"))
        sockets = {s.identifier: s for s in n.inputs}  # Steps is hidden unless stepped
        for name, v in zip(("From Min", "From Max", "To Min", "To Max", "Steps"), case["args"], strict=True):
            sockets[name].default_value = v
        return n.outputs["Result"], "FLOAT"
    if kind == "clamp":
        n = nodes.new("ShaderNodeClamp")
        n.clamp_type = case["mode"]
        for k in range(3):
            links.new(xyz.outputs[k], n.inputs[k])
        return n.outputs[0], "FLOAT"
    if kind == "vector_math":
        n = nodes.new("ShaderNodeVectorMath")
        n.operation = case["op"]
        ins = {s.identifier: s for s in n.inputs}
        links.new(pos.outputs[0], ins["Vector"])
        links.new(_combined(nodes, links, xyz, (2, 0, 1)).outputs[0], ins["Vector_001"])
        links.new(_combined(nodes, links, xyz, (1, 2, 0)).outputs[0], ins["Vector_002"])
        links.new(xyz.outputs[0], ins["Scale"])
        if case["output"] == "value":
            return n.outputs["Value"], "FLOAT"
        return n.outputs["Vector"], "FLOAT_COLOR"
    if kind == "voronoi":
        n = nodes.new("ShaderNodeTexVoronoi")
        n.voronoi_dimensions, n.feature, n.distance = case["dims"], case["feature"], case["metric"]
        n.normalize = case["normalize"]
        sockets = {s.identifier: s for s in n.inputs}  # W, Smoothness, Exponent hide by mode
        links.new(pos.outputs[0], sockets["Vector"])
        links.new(xyz.outputs[2], sockets["W"])
        for name, v in case["inputs"].items():
            sockets[name].default_value = v
        out = {s.identifier: s for s in n.outputs}[case["output"]]
        return out, {"Color": "FLOAT_COLOR", "Position": "FLOAT_COLOR"}.get(case["output"], "FLOAT")
    if kind == "gradient":
        n = nodes.new("ShaderNodeTexGradient")
        n.gradient_type = case["type"]
        links.new(pos.outputs[0], n.inputs["Vector"])
        return n.outputs["Fac"], "FLOAT"
    if kind == "wave":
        n = nodes.new("ShaderNodeTexWave")
        n.wave_type, n.wave_profile = case["wave_type"], case["profile"]
        n.bands_direction, n.rings_direction = case["bands"], case["rings"]
        links.new(pos.outputs[0], n.inputs["Vector"])
        for name, v in case["inputs"].items():
            n.inputs[name].default_value = v
        return n.outputs["Fac"], "FLOAT"
    if kind in ("separate_color", "combine_color"):
        sep = kind == "separate_color"
        n = nodes.new("FunctionNodeSeparateColor" if sep else "FunctionNodeCombineColor")
        n.mode = case["mode"]
        if sep:
            links.new(pos.outputs[0], n.inputs["Color"])
            return n.outputs[case["channel"]], "FLOAT"
        for k in range(3):
            links.new(xyz.outputs[k], n.inputs[k])
        return n.outputs["Color"], "FLOAT_COLOR"
    if kind == "rgb_curves":
        n = nodes.new("ShaderNodeRGBCurve")
        _curve_mapping(n)
        n.mapping.extend = case["extend"]
        n.inputs["Fac"].default_value = case["fac"]
        links.new(pos.outputs[0], n.inputs["Color"])
        return n.outputs["Color"], "FLOAT_COLOR"
    if kind == "mix":
        n = nodes.new("ShaderNodeMix")
        n.data_type = "RGBA"
        n.blend_type = case["blend"]
        n.clamp_result = case["clamp_result"]
        comb = nodes.new("ShaderNodeCombineXYZ")
        for k, j in enumerate((2, 0, 1)):
            links.new(xyz.outputs[j], comb.inputs[k])
        ins = {s.identifier: s for s in n.inputs}
        links.new(xyz.outputs[0], ins["Factor_Float"])
        links.new(pos.outputs[0], ins["A_Color"])
        links.new(comb.outputs[0], ins["B_Color"])
        return next(s for s in n.outputs if s.identifier == "Result_Color"), "FLOAT_COLOR"
    raise ValueError(kind)


def pattern_nodes_in_blender(
    out: Path, cases: list[dict[str, Any]], points: list[list[float]]
) -> dict[str, Any]:
    """Each case's node evaluated by Blender (Geometry Nodes, whose texture and converter
    nodes share Cycles' definitions) at ``points``: one value (or RGB) per point."""
    me = bpy.data.meshes.new("Points")
    me.from_pydata([tuple(p) for p in points], [], [])
    ob = bpy.data.objects.new("Points", me)
    bpy.context.scene.collection.objects.link(ob)
    mod = ob.modifiers.new("Pattern", "NODES")
    values, tables = [], []
    for case in cases:
        tree = bpy.data.node_groups.new("Pattern", "GeometryNodeTree")
        tree.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
        tree.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
        gin, gout = tree.nodes.new("NodeGroupInput"), tree.nodes.new("NodeGroupOutput")
        socket, kind = _gn_case(tree, case)
        curves = next((n for n in tree.nodes if n.bl_idname == "ShaderNodeRGBCurve"), None)
        tables.append(None if curves is None else curve_table(curves.mapping))
        store = tree.nodes.new("GeometryNodeStoreNamedAttribute")
        store.data_type = kind
        store.domain = "POINT"
        store.inputs["Name"].default_value = "value"
        tree.links.new(gin.outputs[0], store.inputs["Geometry"])
        tree.links.new(socket, store.inputs["Value"])
        tree.links.new(store.outputs[0], gout.inputs[0])
        mod.node_group = tree
        ev = ob.evaluated_get(bpy.context.evaluated_depsgraph_get())
        attr = ev.data.attributes["value"]
        width = 4 if kind == "FLOAT_COLOR" else 1
        buf = np.empty(len(points) * width, np.float32)
        attr.data.foreach_get("color" if width == 4 else "value", buf)
        values.append(buf.reshape(len(points), width)[:, :3].tolist() if width == 4 else buf.tolist())
        mod.node_group = None
        bpy.data.node_groups.remove(tree)
    return {"values": values, "tables": tables}


#: Bake resolution of the colour-node test: one random input colour per texel.
COLOR_TEXELS = 16


def color_nodes_baked(out: Path, cases: list[dict[str, Any]], seed: int = 3) -> dict[str, Any]:
    """Each case's colour node (Gamma, Bright/Contrast or Hue/Saturation/Value, its other inputs
    constants) applied to an image of random colours read with Closest interpolation, so each
    texel's input is one exact colour, and baked by Cycles (Emission, EMIT bake, one sample per
    texel): the input colours and, per case, the node's output per texel."""
    rng = np.random.default_rng(seed)
    n = COLOR_TEXELS
    colors = rng.uniform(-0.1, 1.3, (n, n, 3)).astype(np.float32)
    src = bpy.data.images.new("inputs", n, n, float_buffer=True)
    src.colorspace_settings.is_data = True
    src.pixels.foreach_set(np.concatenate([colors, np.ones((n, n, 1), np.float32)], -1).ravel())
    mat, nt, out_node = new_material("ColorNode")
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image, tex.interpolation = src, "Closest"
    emit = nt.nodes.new("ShaderNodeEmission")
    nt.links.new(emit.outputs[0], out_node.inputs["Surface"])
    target = nt.nodes.new("ShaderNodeTexImage")
    ob = quad("Plane", 2.0, mat)
    bpy.context.view_layer.objects.active = ob
    ob.select_set(True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 1
    baked = []
    for i, case in enumerate(cases):
        node = nt.nodes.new(case["node"])
        for name, v in case["inputs"].items():
            node.inputs[name].default_value = v
        nt.links.new(tex.outputs["Color"], node.inputs["Color"])
        nt.links.new(node.outputs["Color"], emit.inputs["Color"])
        image = bpy.data.images.new(f"bake{i}", n, n, float_buffer=True)
        image.colorspace_settings.is_data = True
        target.image = image
        nt.nodes.active = target
        bpy.ops.object.bake(type="EMIT", margin=0)
        baked.append(np.array(image.pixels[:], np.float32).reshape(n, n, 4)[..., :3].tolist())
        nt.nodes.remove(node)
    return {"inputs": colors.tolist(), "baked": baked}
