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
from bside import _export, _top_down, comparable, covray_setup, new_material, quad, render_both, world_color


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


def color_nodes_baked(
    out: Path, cases: list[dict[str, Any]], seed: int = 3, low: float = -0.1, high: float = 1.3
) -> dict[str, Any]:
    """Each case's node (Gamma, Bright/Contrast or Hue/Saturation/Value on its Color input, a
    texture on its Vector: the case's ``socket``; its other inputs and ``props`` constants) fed
    by an image of random values in [``low``, ``high``) read with Closest interpolation, so each
    texel's input is one exact value, and baked by Cycles (Emission of the case's ``output``,
    EMIT bake, one sample per texel): the inputs and, per case, the output per texel."""
    rng = np.random.default_rng(seed)
    n = COLOR_TEXELS
    colors = rng.uniform(low, high, (n, n, 3)).astype(np.float32)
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
        for name, v in case.get("props", {}).items():
            setattr(node, name, v)
        nt.links.new(tex.outputs["Color"], node.inputs[case.get("socket", "Color")])
        nt.links.new(node.outputs[case.get("output", "Color")], emit.inputs["Color"])
        image = bpy.data.images.new(f"bake{i}", n, n, float_buffer=True)
        image.colorspace_settings.is_data = True
        target.image = image
        nt.nodes.active = target
        bpy.ops.object.bake(type="EMIT", margin=0)
        baked.append(np.array(image.pixels[:], np.float32).reshape(n, n, 4)[..., :3].tolist())
        nt.nodes.remove(node)
    return {"inputs": colors.tolist(), "baked": baked}


def attributes_vs_cycles(out: Path, spp: int = 64, res: tuple[int, int] = (32, 32)) -> dict[str, Any]:
    """A 2 x 2 grid plane (4 x 4 faces) with a byte Color Attribute painted per corner (each
    face its own colour) and a float vector attribute "paint" per point (a gradient), seen from
    above under a white world: the left half's Diffuse colour is the Color Attribute node (the
    render colour), the right half's an Attribute node reading "paint" times 0.8. Cycles and
    covray, two seeds each; also the exported mesh attribute names."""
    scene = bpy.context.scene
    covray_setup(scene, res, spp)
    world_color((1.0, 1.0, 1.0), 1.0)
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=5, y_subdivisions=5, size=2.0)
    ob = bpy.context.active_object
    me = ob.data
    rng = np.random.default_rng(5)
    paint_corner = me.color_attributes.new("Paint", "BYTE_COLOR", "CORNER")
    face_colors = rng.uniform(0.05, 0.95, (len(me.polygons), 3))
    rgba = np.zeros((len(me.loops), 4), np.float32)
    for poly, c in zip(me.polygons, face_colors, strict=True):
        rgba[poly.loop_start : poly.loop_start + poly.loop_total] = [*c, 1.0]
    paint_corner.data.foreach_set("color", rgba.ravel())
    me.color_attributes.render_color_index = 0
    grad = me.attributes.new("paint", "FLOAT_VECTOR", "POINT")
    co = np.array([v.co[:] for v in me.vertices], np.float32)
    grad.data.foreach_set(
        "vector", np.stack([0.5 + 0.4 * co[:, 0], 0.5 + 0.4 * co[:, 1], 0.3 + 0.0 * co[:, 0]], -1).ravel()
    )
    mat, nt, o = new_material("Painted")
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    nt.links.new(d.outputs[0], o.inputs["Surface"])
    geo = nt.nodes.new("ShaderNodeNewGeometry")
    xyz = nt.nodes.new("ShaderNodeSeparateXYZ")
    nt.links.new(geo.outputs["Position"], xyz.inputs[0])
    side = nt.nodes.new("ShaderNodeMath")
    side.operation = "GREATER_THAN"
    side.inputs[1].default_value = 0.0
    nt.links.new(xyz.outputs[0], side.inputs[0])
    vc = nt.nodes.new("ShaderNodeVertexColor")  # layer_name "": the render colour attribute
    attr = nt.nodes.new("ShaderNodeAttribute")
    attr.attribute_name = "paint"
    scale = nt.nodes.new("ShaderNodeVectorMath")
    scale.operation = "SCALE"
    scale.inputs["Scale"].default_value = 0.8
    nt.links.new(attr.outputs["Vector"], scale.inputs[0])
    mix = nt.nodes.new("ShaderNodeMix")
    mix.data_type = "RGBA"
    ins = {s.identifier: s for s in mix.inputs}
    nt.links.new(side.outputs[0], ins["Factor_Float"])
    nt.links.new(vc.outputs["Color"], ins["A_Color"])
    nt.links.new(scale.outputs["Vector"], ins["B_Color"])
    result = next(s for s in mix.outputs if s.identifier == "Result_Color")
    nt.links.new(result, d.inputs["Color"])
    ob.data.materials.append(mat)
    _top_down(4.0, 1.0)
    comparable(scene, 2, spp)
    exp = _export()
    names = sorted(a for m in exp.desc["meshes"] for a in m.get("attributes", {}))
    files, errors = render_both(scene, out, "attributes", spp)
    if errors:
        return {"errors": errors}
    return {"errors": [], "files": files, "attributes": names, "warnings": exp.report.summary(max_sources=10)}
