"""Blender's procedural shader nodes to a SceneDesc pattern graph (docs/pattern_graph.md).

A BSDF's colour or float input fed by Noise, Voronoi, Gradient, Wave or Brick Texture, Color Ramp, RGB Curves,
Math, Vector Math, Mix, Map Range, Clamp, Invert, Gamma, Bright/Contrast, Hue/Saturation/Value,
Mapping, Separate/Combine XYZ or Color (RGB, HSV, HSL), Texture Coordinate (UV, Object,
Generated), Geometry (Position, Normal), UV Map, Value or RGB nodes becomes a link into the
material's ``nodes`` (an Image Texture inside such a chain too: a ``texture`` node on the
unplaced exported texture, the Vector's chain carrying the placement), and so does a Bump on
its Normal (the Filter Width of Blender 4.4+, the finite-difference width in pixels, has no
counterpart: covray differences at the footprint's scale; before 4.4 Cycles differenced over a
whole pixel, which is reported): the nodes between are translated one for one, so
covray evaluates and prefilters the same pattern Cycles renders. A node of another kind inside
such a chain is reported once and its input socket's own value stands in.

Generated and Object coordinates are the world position through Mapping nodes built from the
object's transform (and its mesh's texture space for Generated): a material that reads them
follows the first object it is exported for, and another object using it is named in the
report.
"""

import math
from typing import Any

from .nodes import upstream, value
from .textures import image_texture, normal_map_texture

#: Blender Math operations whose covray names are not their lower-case names.
_MATH_NAMES = {"TRUNC": "truncate", "FRACT": "fraction"}
_RAMP_MODES = {"LINEAR": "linear", "CONSTANT": "constant", "EASE": "ease"}
_MAP_RANGE = {
    "LINEAR": "linear",
    "STEPPED": "stepped",
    "SMOOTHSTEP": "smoothstep",
    "SMOOTHERSTEP": "smootherstep",
}

#: Node types the graph maps; the value is how their outputs are named in covray.
OUTPUTS: dict[str, dict[str, str]] = {
    "ShaderNodeTexNoise": {"Fac": "fac", "Color": "color"},
    "ShaderNodeValToRGB": {"Color": "color", "Alpha": "alpha"},
    "ShaderNodeMath": {"Value": "value"},
    "ShaderNodeMix": {"Result_Float": "result", "Result_Vector": "result", "Result_Color": "result"},
    "ShaderNodeMapRange": {"Result": "result"},
    "ShaderNodeClamp": {"Result": "result"},
    "ShaderNodeInvert": {"Color": "color"},
    "ShaderNodeMapping": {"Vector": "vector"},
    "ShaderNodeSeparateXYZ": {"X": "x", "Y": "y", "Z": "z"},
    "ShaderNodeCombineXYZ": {"Vector": "vector"},
    "ShaderNodeSeparateColor": {"Red": "r", "Green": "g", "Blue": "b"},
    "ShaderNodeCombineColor": {"Color": "color"},
    "ShaderNodeTexCoord": {"UV": "uv", "Object": "vector", "Generated": "vector"},
    "ShaderNodeNewGeometry": {"Position": "position", "Normal": "normal"},
    "ShaderNodeUVMap": {"UV": "uv"},
    "ShaderNodeBump": {"Normal": "normal"},
    "ShaderNodeTexImage": {"Color": "color", "Alpha": "alpha"},
    "ShaderNodeGamma": {"Color": "color"},
    "ShaderNodeBrightContrast": {"Color": "color"},
    "ShaderNodeHueSaturation": {"Color": "color"},
    "ShaderNodeVectorMath": {"Vector": "vector", "Value": "value"},
    "ShaderNodeTexGradient": {"Color": "color", "Fac": "fac"},
    "ShaderNodeTexWave": {"Color": "color", "Fac": "fac"},
    "ShaderNodeRGBCurve": {"Color": "color"},
    "ShaderNodeTexBrick": {"Color": "color", "Fac": "fac"},
    "ShaderNodeAttribute": {"Color": "color", "Vector": "vector", "Fac": "fac"},
    "ShaderNodeVertexColor": {"Color": "color"},
    "ShaderNodeTexVoronoi": {
        "Distance": "distance",
        "Color": "color",
        "Position": "position",
        "W": "w",
        "Radius": "radius",
    },
}

#: Separate/Combine Color modes: covray's node types and channel names.
_COLOR_MODES = {"RGB": ("rgb", "rgb"), "HSV": ("hsv", "hsv"), "HSL": ("hsl", "hsl")}

#: Samples of a baked RGB Curves table (Blender bakes 257 for Cycles: RAMP_TABLE_SIZE + 1).
CURVE_SAMPLES = 257

#: Nodes the graph maps only inside a chain: on a BSDF input directly they stay material slots.
_NESTED_ONLY = {"ShaderNodeTexImage"}


#: Largest magnitude written as a node input (validation takes ramp stops up to 1e18).
_LIMIT = 1e18


def _ok(x: float) -> bool:
    """Finite and within ``_LIMIT``: a number a node input may hold."""
    return math.isfinite(x) and abs(x) <= _LIMIT


def _sockets(node: Any) -> dict[str, Any]:
    """A node's inputs by identifier (sockets a mode hides have no name key)."""
    return {s.identifier: s for s in node.inputs}


class Graph:
    """The pattern nodes of one material, built as its BSDF inputs are mapped."""

    def __init__(self, ctx: Any, where: str, ob: Any) -> None:
        self.ctx = ctx
        self.where = where
        self.ob = ob
        self.nodes: list[dict[str, Any]] = []
        self._ids: dict[Any, str] = {}
        self.object_dependent = False

    def maps(self, node: Any, socket: Any, nested: bool = False) -> bool:
        """True when ``socket`` of ``node`` can be a link into the graph (``nested``: from inside
        a chain, where an Image Texture is a graph node too)."""
        names = OUTPUTS.get(node.bl_idname)
        if names is None or socket.identifier not in names:
            return False
        if node.bl_idname in _NESTED_ONLY and not nested:
            return False
        if node.bl_idname in {"ShaderNodeSeparateColor", "ShaderNodeCombineColor"}:
            return node.mode in _COLOR_MODES
        if node.bl_idname == "ShaderNodeAttribute":
            return node.attribute_type == "GEOMETRY"
        return not (node.bl_idname == "ShaderNodeMix" and node.data_type == "ROTATION")

    def link(self, node: Any, socket: Any) -> dict[str, Any]:
        """The link to ``socket`` of ``node`` (which :meth:`maps`), translating the chain."""
        if node.bl_idname == "ShaderNodeTexCoord" and socket.identifier in {"Object", "Generated"}:
            return {"node": self._coordinates(socket.identifier)}
        output = OUTPUTS[node.bl_idname][socket.identifier]
        if node.bl_idname == "ShaderNodeSeparateColor":
            output = _COLOR_MODES[node.mode][1]["rgb".index(output)]
        return {"node": self._node(node), "output": output}

    # -- nodes ------------------------------------------------------------------------------

    def _add(self, key: Any, desc: dict[str, Any]) -> str:
        ident = f"n{len(self.nodes)}"
        desc["id"] = ident
        self.nodes.append(desc)
        self._ids[key] = ident
        return ident

    def _coords(self) -> str:
        if "coords" not in self._ids:
            self._add("coords", {"type": "texture_coordinate"})
        return self._ids["coords"]

    def _coordinates(self, which: str) -> str:
        """Object or Generated coordinates: the world position through the object's inverse
        transform (a texture-type Mapping), and for Generated the mesh's texture space."""
        key = ("coordinates", which)
        if key in self._ids:
            return self._ids[key]
        self.object_dependent = True
        position = {"node": self._coords(), "output": "position"}
        if self.ob is None:
            return self._add(key, {"type": "mapping", "inputs": {"vector": position}})
        loc, rot, scale = self.ob.matrix_world.decompose()
        trs = [[float(x) for x in loc], [float(x) for x in rot.to_euler("XYZ")], [float(x) for x in scale]]
        if not all(_ok(x) for v in trs for x in v):
            # An object scaled past f32 (its decomposition overflows) is skipped anyway; its
            # material must still be a valid description.
            self.ctx.report.warn(
                f"{self.where}: object '{self.ob.name}'",
                "a transform too large to decompose (Object and Generated coordinates read world positions)",
            )
            trs = [[0.0] * 3, [0.0] * 3, [1.0] * 3]
        local = {
            "type": "mapping",
            "params": {"type": "texture"},
            "inputs": {"vector": position, "location": trs[0], "rotation": trs[1], "scale": trs[2]},
        }
        if which == "Object":
            return self._add(key, local)
        object_id = (
            self._add(("coordinates", "Object"), local)
            if ("coordinates", "Object") not in self._ids
            else (self._ids[("coordinates", "Object")])
        )
        data = self.ob.data
        tloc = [float(x) for x in getattr(data, "texspace_location", (0.0, 0.0, 0.0))]
        tsize = [float(x) or 1.0 for x in getattr(data, "texspace_size", (1.0, 1.0, 1.0))]
        if not all(_ok(x) and abs(x) >= 1.0 / _LIMIT for x in tsize) or not all(_ok(x) for x in tloc):
            tloc, tsize = [0.0] * 3, [1.0] * 3  # a degenerate texture space (NaN or collapsed mesh)
        # generated = (p_object - loc) / (2 size) + 1/2
        k = [1.0 / (2.0 * s) for s in tsize]
        return self._add(
            key,
            {
                "type": "mapping",
                "inputs": {
                    "vector": {"node": object_id},
                    "scale": k,
                    "location": [0.5 - tloc[i] * k[i] for i in range(3)],
                },
            },
        )

    def _value(self, socket: Any, color: bool) -> Any:
        """An input socket as a covray input: a link, or the socket's own value."""
        src, out = upstream(socket)
        if src is not None:
            if self._ids.get(src.as_pointer()) == "pending":
                self.ctx.report.warn(
                    f"{self.where}: node '{src.name}'", "cyclic links (the socket's own value used)"
                )
            elif self.maps(src, out, nested=True):
                return self.link(src, out)
            elif src.bl_idname == "ShaderNodeValue":
                return float(out.default_value)
            elif src.bl_idname == "ShaderNodeRGB":
                return self.ctx.color.rgb(list(out.default_value)[:3])
            else:
                self.ctx.report.unsupported_node(
                    self.where, src.name, src.bl_idname, "the socket's own value used"
                )
        v = value(socket)
        v = 0.0 if v is None else v
        try:
            items = [float(x) for x in v][:3]
        except TypeError:
            items = [float(v)]
        if not all(_ok(x) for x in items):
            # SceneDesc takes finite node inputs only; Blender stores whatever is typed.
            self.ctx.report.warn(
                f"{self.where}: node '{socket.node.name}'", "a non-finite or huge input value (0 used)"
            )
            items = [x if _ok(x) else 0.0 for x in items]
        if len(items) == 1:
            return items[0]
        return self.ctx.color.rgb(items) if color else items

    def _inputs(self, node: Any, names: dict[str, str], colors: tuple[str, ...] = ()) -> dict[str, Any]:
        ins = _sockets(node)
        return {
            ours: self._value(ins[theirs], theirs in colors)
            for theirs, ours in names.items()
            if theirs in ins
        }

    def _node(self, node: Any) -> str:
        key = node.as_pointer()
        if key in self._ids:
            return self._ids[key]
        self._ids[key] = "pending"  # a cycle back to here reads the socket's own value
        kind = node.bl_idname
        desc = getattr(self, "_" + kind[len("ShaderNode") :].lower())(node)
        del self._ids[key]
        return self._add(key, desc)

    def _texnoise(self, node: Any) -> dict[str, Any]:
        if node.noise_type != "FBM":
            self.ctx.report.warn(
                f"{self.where}: node '{node.name}'", f"noise type {node.noise_type} is rendered as fBm"
            )
        names = {"W": "w", "Scale": "scale", "Detail": "detail", "Roughness": "roughness"}
        names.update({"Lacunarity": "lacunarity", "Distortion": "distortion"})
        inputs = self._inputs(node, names)
        vec = _sockets(node)["Vector"]
        if upstream(vec)[0] is None:
            inputs["vector"] = {"node": self._coordinates("Generated")}  # Blender's default
        else:
            inputs["vector"] = self._value(vec, False)
        params = {"dimensions": node.noise_dimensions.lower(), "normalize": bool(node.normalize)}
        return {"type": "noise", "inputs": inputs, "params": params}

    def _valtorgb(self, node: Any) -> dict[str, Any]:
        ramp = node.color_ramp
        mode = _RAMP_MODES.get(ramp.interpolation)
        if mode is None:
            self.ctx.report.warn(
                f"{self.where}: node '{node.name}'", f"Color Ramp {ramp.interpolation} is rendered as linear"
            )
            mode = "linear"
        stops = [
            [float(e.position), *self.ctx.color.rgb(list(e.color)[:3]), float(e.color[3])]
            for e in ramp.elements
        ]
        if not all(_ok(x) for st in stops for x in st):
            self.ctx.report.warn(f"{self.where}: node '{node.name}'", "non-finite Color Ramp stops (0 used)")
            stops = [[x if _ok(x) else 0.0 for x in st] for st in stops]
        return {
            "type": "color_ramp",
            "inputs": self._inputs(node, {"Fac": "fac"}),
            "params": {"interpolation": mode, "stops": stops},
        }

    def _math(self, node: Any) -> dict[str, Any]:
        op = _MATH_NAMES.get(node.operation, node.operation.lower())
        ins = [s for s in node.inputs]
        inputs = {k: self._value(s, False) for k, s in zip("abc", ins, strict=False)}
        return {"type": "math", "inputs": inputs, "params": {"operation": op, "clamp": bool(node.use_clamp)}}

    def _mix(self, node: Any) -> dict[str, Any]:
        kind = {"FLOAT": "Float", "VECTOR": "Vector", "RGBA": "Color"}[node.data_type]
        if node.data_type == "VECTOR" and node.factor_mode != "UNIFORM":
            self.ctx.report.warn(
                f"{self.where}: node '{node.name}'", "a non-uniform Mix factor uses its mean"
            )
        factor = (
            "Factor_Float" if node.data_type != "VECTOR" or node.factor_mode == "UNIFORM" else "Factor_Vector"
        )
        color = (f"A_{kind}", f"B_{kind}") if kind == "Color" else ()
        inputs = self._inputs(node, {factor: "factor", f"A_{kind}": "a", f"B_{kind}": "b"}, color)
        blend = node.blend_type.lower() if kind == "Color" else "mix"
        params = {"blend": blend, "clamp_factor": bool(node.clamp_factor)}
        if kind == "Color":
            params["clamp_result"] = bool(node.clamp_result)
        return {"type": "mix", "inputs": inputs, "params": params}

    def _maprange(self, node: Any) -> dict[str, Any]:
        if node.data_type != "FLOAT":
            self.ctx.report.warn(
                f"{self.where}: node '{node.name}'", "a vector Map Range maps its first component"
            )
        names = {"Value": "value", "From Min": "from_min", "From Max": "from_max", "To Min": "to_min"}
        names.update({"To Max": "to_max", "Steps": "steps"})
        params = {"interpolation": _MAP_RANGE[node.interpolation_type], "clamp": bool(node.clamp)}
        return {"type": "map_range", "inputs": self._inputs(node, names), "params": params}

    def _clamp(self, node: Any) -> dict[str, Any]:
        mode = "range" if node.clamp_type == "RANGE" else "min_max"
        inputs = self._inputs(node, {"Value": "value", "Min": "min", "Max": "max"})
        return {"type": "clamp", "inputs": inputs, "params": {"mode": mode}}

    def _invert(self, node: Any) -> dict[str, Any]:
        return {"type": "invert", "inputs": self._inputs(node, {"Fac": "fac", "Color": "color"}, ("Color",))}

    def _mapping(self, node: Any) -> dict[str, Any]:
        names = {"Vector": "vector", "Location": "location", "Rotation": "rotation", "Scale": "scale"}
        return {
            "type": "mapping",
            "inputs": self._inputs(node, names),
            "params": {"type": node.vector_type.lower()},
        }

    def _separatexyz(self, node: Any) -> dict[str, Any]:
        return {"type": "separate_xyz", "inputs": self._inputs(node, {"Vector": "vector"})}

    def _combinexyz(self, node: Any) -> dict[str, Any]:
        return {"type": "combine_xyz", "inputs": self._inputs(node, {"X": "x", "Y": "y", "Z": "z"})}

    def _separatecolor(self, node: Any) -> dict[str, Any]:
        kind = _COLOR_MODES[node.mode][0]
        return {"type": f"separate_{kind}", "inputs": self._inputs(node, {"Color": "color"}, ("Color",))}

    def _combinecolor(self, node: Any) -> dict[str, Any]:
        kind, names = _COLOR_MODES[node.mode]
        inputs = self._inputs(node, dict(zip(("Red", "Green", "Blue"), names, strict=True)))
        return {"type": f"combine_{kind}", "inputs": inputs}

    def _gamma(self, node: Any) -> dict[str, Any]:
        return {
            "type": "gamma",
            "inputs": self._inputs(node, {"Color": "color", "Gamma": "gamma"}, ("Color",)),
        }

    def _brightcontrast(self, node: Any) -> dict[str, Any]:
        names = {"Color": "color", "Bright": "bright", "Contrast": "contrast"}
        return {"type": "bright_contrast", "inputs": self._inputs(node, names, ("Color",))}

    def _huesaturation(self, node: Any) -> dict[str, Any]:
        names = {"Hue": "hue", "Saturation": "saturation", "Value": "value", "Fac": "fac", "Color": "color"}
        return {"type": "hue_saturation", "inputs": self._inputs(node, names, ("Color",))}

    def _vectormath(self, node: Any) -> dict[str, Any]:
        names = {"Vector": "a", "Vector_001": "b", "Vector_002": "c", "Scale": "scale"}
        return {
            "type": "vector_math",
            "inputs": self._inputs(node, names),
            "params": {"operation": node.operation.lower()},
        }

    def _texture_vector(self, node: Any) -> Any:
        """A texture node's Vector: its link, or Generated coordinates (Blender's default)."""
        vec = _sockets(node)["Vector"]
        if upstream(vec)[0] is None:
            return {"node": self._coordinates("Generated")}
        return self._value(vec, False)

    def _texgradient(self, node: Any) -> dict[str, Any]:
        return {
            "type": "gradient",
            "inputs": {"vector": self._texture_vector(node)},
            "params": {"gradient_type": node.gradient_type.lower()},
        }

    def _texwave(self, node: Any) -> dict[str, Any]:
        names = {"Scale": "scale", "Distortion": "distortion", "Detail": "detail"}
        names.update({"Detail Scale": "detail_scale", "Detail Roughness": "detail_roughness"})
        names["Phase Offset"] = "phase"
        inputs = self._inputs(node, names)
        inputs["vector"] = self._texture_vector(node)
        profile = {"SIN": "sine", "SAW": "saw", "TRI": "triangle"}[node.wave_profile]
        params = {
            "wave_type": node.wave_type.lower(),
            "bands_direction": node.bands_direction.lower(),
            "rings_direction": node.rings_direction.lower(),
            "profile": profile,
        }
        return {"type": "wave", "inputs": inputs, "params": params}

    def _texbrick(self, node: Any) -> dict[str, Any]:
        names = {"Scale": "scale", "Mortar Size": "mortar_size", "Mortar Smooth": "mortar_smooth"}
        names.update({"Bias": "bias", "Brick Width": "brick_width", "Row Height": "row_height"})
        names.update({"Color1": "color1", "Color2": "color2", "Mortar": "mortar"})
        inputs = self._inputs(node, names, ("Color1", "Color2", "Mortar"))
        inputs["vector"] = self._texture_vector(node)
        inputs["offset"] = float(node.offset)
        inputs["offset_frequency"] = float(node.offset_frequency)
        inputs["squash"] = float(node.squash)
        inputs["squash_frequency"] = float(node.squash_frequency)
        return {"type": "brick", "inputs": inputs}

    def _texvoronoi(self, node: Any) -> dict[str, Any]:
        import bpy  # the export runs inside Blender; the version picks Cycles' cell hash

        names = {"W": "w", "Scale": "scale", "Detail": "detail", "Roughness": "roughness"}
        names.update({"Lacunarity": "lacunarity", "Smoothness": "smoothness", "Exponent": "exponent"})
        names["Randomness"] = "randomness"
        inputs = self._inputs(node, names)
        inputs["vector"] = self._texture_vector(node)
        params = {
            "dimensions": node.voronoi_dimensions.lower(),
            "feature": node.feature.lower(),
            "distance": node.distance.lower(),
            "normalize": bool(getattr(node, "normalize", False)),
            # Cycles hashes cells by their integer coordinates from Blender 5 on.
            "hash": "pcg" if bpy.app.version >= (5, 0, 0) else "float",
        }
        return {"type": "voronoi", "inputs": inputs, "params": params}

    def _attribute_node(self, name: str) -> dict[str, Any]:
        """An ``attribute`` node reading mesh attribute ``name`` (the meshes of objects using
        this material export it)."""
        self.ctx.needs_attributes.setdefault(self.where, set()).add(name)
        return {"type": "attribute", "params": {"name": name}}

    def _attribute(self, node: Any) -> dict[str, Any]:
        return self._attribute_node(node.attribute_name)

    def _vertexcolor(self, node: Any) -> dict[str, Any]:
        return self._attribute_node(node.layer_name)

    def _rgbcurve(self, node: Any) -> dict[str, Any]:
        params = curve_table(node.mapping)
        if params is None:
            self.ctx.report.warn(
                f"{self.where}: node '{node.name}'", "RGB Curves with non-finite points (identity used)"
            )
            params = {}
        inputs = self._inputs(node, {"Fac": "fac", "Color": "color"}, ("Color",))
        return {"type": "rgb_curves", "inputs": inputs, "params": params}

    def _texcoord(self, node: Any) -> dict[str, Any]:
        return {"type": "texture_coordinate"}

    def _newgeometry(self, node: Any) -> dict[str, Any]:
        return {"type": "texture_coordinate"}

    def _teximage(self, node: Any) -> dict[str, Any]:
        name = image_texture(node, self.ctx, self.where, placement=False)
        if name is None:  # no image (reported): magenta, as a slot would read
            return {"type": "color_ramp", "params": {"stops": [[0.0, 1.0, 0.0, 1.0, 1.0]]}}
        vec = _sockets(node)["Vector"]
        inputs = {} if upstream(vec)[0] is None else {"vector": self._value(vec, False)}
        return {"type": "texture", "inputs": inputs, "params": {"texture": name}}

    def _bump(self, node: Any) -> dict[str, Any]:
        label = f"{self.where}: node '{node.name}'"
        inputs = self._inputs(node, {"Strength": "strength", "Distance": "distance", "Height": "height"})
        normal = _sockets(node).get("Normal")
        src, out = upstream(normal) if normal is not None else (None, None)
        if src is not None:
            if self.maps(src, out):
                inputs["normal"] = self.link(src, out)
            elif src.bl_idname == "ShaderNodeNormalMap":
                nm = normal_map_texture(src, self.ctx, self.where)  # reported when unusable
                if nm is not None:
                    self.ctx.needs_tangents.add(self.where)
                    desc = {"type": "normal_map", "inputs": {"strength": nm["strength"]}}
                    desc["params"] = {"texture": nm["texture"]}
                    inputs["normal"] = {"node": self._add(("normal_map", src.as_pointer()), desc)}
            else:
                self.ctx.report.warn(
                    label,
                    f"a {src.bl_idname} under a Bump is not supported yet (the bump tilts the shading"
                    " normal)",
                )
        if upstream(_sockets(node)["Height"])[0] is None:
            self.ctx.report.warn(label, "Bump with an unlinked Height tilts nothing")
        width = _sockets(node).get("Filter Width")
        if width is None:
            self.ctx.report.warn(
                label,
                "Cycles before Blender 4.4 differences a Bump's height over a whole pixel: its bumps"
                " are softer than covray's, which follows the height's gradient",
            )
        elif float(width.default_value) > 0.5:
            self.ctx.report.warn(
                label,
                f"a Bump Filter Width of {float(width.default_value):g} px is not modelled (covray"
                " follows the height's gradient: sharper than Cycles)",
            )
        return {"type": "bump", "inputs": inputs, "params": {"invert": bool(node.invert)}}

    def _uvmap(self, node: Any) -> dict[str, Any]:
        if node.uv_map:
            self.ctx.report.warn(
                f"{self.where}: node '{node.name}'", "a named UV map reads the active render UV map"
            )
        return {"type": "texture_coordinate"}


def curve_table(mapping: Any) -> dict[str, Any] | None:
    """An RGB Curves mapping as Cycles bakes it (``curvemapping_color_to_array``): the combined
    curve, then each channel's, sampled at ``CURVE_SAMPLES`` points over the x range of all
    four curves' points; None when a point or sample is not finite."""
    mapping.initialize()
    curves = list(mapping.curves)[:4]
    xs = [float(p.location[0]) for c in curves for p in (c.points[0], c.points[-1])]
    lo, hi = min(xs), max(xs)
    if not (_ok(lo) and _ok(hi)):
        return None
    if not hi > lo:
        hi = lo + 1.0
    table = []
    for i in range(CURVE_SAMPLES):
        x = lo + (hi - lo) * i / (CURVE_SAMPLES - 1)
        intensity = mapping.evaluate(curves[3], x)
        table.append([float(mapping.evaluate(curves[k], intensity)) for k in range(3)])
    if not all(_ok(v) for row in table for v in row):
        return None
    return {"curves": table, "range": [lo, hi], "extrapolate": mapping.extend == "EXTRAPOLATED"}
