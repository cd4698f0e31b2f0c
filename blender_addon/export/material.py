"""Blender materials (the Cycles node tree) to SceneDesc materials.

What maps: Principled BSDF (base colour, metallic, roughness, IOR, Specular IOR Level,
transmission, emission), Diffuse, Glossy (a Schlick conductor tinted by its colour), Glass,
Refraction, Transparent (an index-matched dielectric), Emission, Holdout (black), and Mix or Add
Shader where one side is emission or the factor is 0 or 1. Colour inputs may be constants,
Image Texture or Checker Texture nodes; float inputs constants or one channel of an image.
A tangent-space Normal Map node on a BSDF's Normal becomes the material's ``normal_map`` (the
mesh then carries Blender's MikkTSpace tangents), and a Bump node a ``bump`` in the pattern
graph that the material's ``normal`` links to; the material output's Displacement, with method
Displacement or Both, becomes ``displacement``. Everything else degrades to a stated
approximation and is listed in the export report.
"""

from dataclasses import dataclass
from typing import Any

from . import bounds
from .context import ExportContext
from .nodes import constant_float, input_named, upstream, value
from .pattern import Graph
from .textures import checker_texture, image_texture, normal_map_texture

DEFAULT_GREY = [0.8, 0.8, 0.8]
MAGENTA = [1.0, 0.0, 1.0]


@dataclass
class Shader:
    """The result of mapping a shader node: a BSDF (None = black) and emission."""

    bsdf: dict[str, Any] | None
    emission: Any = None  # ColorInput
    strength: float = 1.0
    #: The shading normal as SceneDesc material fields: ``{"normal_map": NormalMapDesc}`` or
    #: ``{"normal": link}`` (None: the interpolated normal).
    normal: dict[str, Any] | None = None
    #: Coverage as a SceneDesc FloatInput (None: opaque): Principled Alpha, or the weight of
    #: the BSDF in a Mix Shader with a Transparent BSDF.
    opacity: Any = None


def default_material(ctx: ExportContext) -> str:
    """Blender's default surface (grey diffuse) for objects and slots without a material."""
    key = "__default__"
    name = ctx.material_names.get(key)
    if name is None:
        name = ctx.unique_name("default")
        ctx.material_names[key] = name
        ctx.materials.append({"name": name, "bsdf": {"type": "diffuse", "reflectance": DEFAULT_GREY}})
    return name


def black_material(ctx: ExportContext, key: str = "__black__") -> str:
    """A black, non-emissive surface (holdouts on an opaque film)."""
    name = ctx.material_names.get(key)
    if name is None:
        name = ctx.unique_name("holdout")
        ctx.material_names[key] = name
        ctx.materials.append({"name": name, "bsdf": {"type": "diffuse", "reflectance": 0.0}})
    return name


def export_material(mat: Any, ctx: ExportContext) -> str:
    """The SceneDesc material name for ``mat`` (exported once per scene)."""
    if mat is None:
        return default_material(ctx)
    key = mat.as_pointer()
    where = f"material '{mat.name_full}'"
    name = ctx.material_names.get(key)
    if name is not None:
        first = ctx.object_materials.get(key)
        ob = ctx.current_object
        if first is not None and ob is not None and ob.name != first:
            ctx.report.warn(
                f"{where} on object '{ob.name}'",
                f"Generated and Object coordinates follow object '{first}', the first using the material",
            )
        return name
    name = ctx.unique_name(mat.name_full)
    ctx.material_names[key] = name
    tree = mat.node_tree if getattr(mat, "use_nodes", True) else None
    out = tree.get_output_node("CYCLES") if tree is not None else None
    ctx.graph = Graph(ctx, where, ctx.current_object)
    if out is None:
        shader = Shader({"type": "diffuse", "reflectance": ctx.color.rgb(mat.diffuse_color)})
    else:
        node, _ = upstream(out.inputs["Surface"])
        shader = surface(node, ctx, where) if node is not None else Shader(None)
        disp, _ = upstream(out.inputs["Displacement"])
        displacement = _displacement(disp, mat, ctx, where) if disp is not None else None
    graph, ctx.graph = ctx.graph, None
    desc: dict[str, Any] = {"name": name, "bsdf": shader.bsdf or {"type": "diffuse", "reflectance": 0.0}}
    if graph.nodes:
        desc["nodes"] = graph.nodes
        if graph.object_dependent and ctx.current_object is not None:
            ctx.object_materials[key] = ctx.current_object.name
    if out is not None:
        if shader.normal is not None and shader.bsdf is not None:
            desc.update(shader.normal)
            if "normal_map" in shader.normal:
                ctx.needs_tangents.add(where)
            cycles = getattr(mat, "cycles", None)
            desc["bump_correction"] = bool(getattr(cycles, "use_bump_map_correction", True))
        if displacement is not None:
            desc["displacement"] = displacement
    if shader.opacity is not None and shader.bsdf is not None:
        # Coverage: camera and scattered paths pass; shadow rays are blocked (docs/blender.md).
        desc["opacity"] = shader.opacity
    if shader.emission is not None and shader.strength > 0.0:
        desc["emission"] = shader.emission
        desc["emission_strength"] = shader.strength
        desc["emission_two_sided"] = True  # Blender emits from both faces
    bounds.conform_material(desc, ctx.report, where)
    ctx.materials.append(desc)
    return name


def surface(node: Any, ctx: ExportContext, where: str) -> Shader:
    """Maps the shader node plugged into the material output's Surface. A node reached again
    through its own output (a cyclic link Blender has not yet marked invalid) renders black."""
    key = node.as_pointer()
    if key in ctx.visiting:
        ctx.report.warn(f"{where}: node '{node.name}'", "cyclic shader links (black used)")
        return Shader(None)
    ctx.visiting.add(key)
    try:
        return _surface(node, ctx, where)
    finally:
        ctx.visiting.discard(key)


def _surface(node: Any, ctx: ExportContext, where: str) -> Shader:
    kind = node.bl_idname
    mapper = _SHADERS.get(kind)
    if mapper is not None:
        return mapper(node, ctx, where)
    if kind == "ShaderNodeMixShader":
        return _mix(node, ctx, where)
    if kind == "ShaderNodeAddShader":
        return _add(node, ctx, where)
    if kind == "ShaderNodeHoldout":
        return Shader(None)
    ctx.report.unsupported_node(where, node.name, kind, "grey diffuse used")
    return Shader({"type": "diffuse", "reflectance": DEFAULT_GREY})


def color_input(socket: Any, ctx: ExportContext, where: str, linkable: bool = True) -> Any:
    """A ColorInput for a colour socket: a constant, a texture, or a link into the material's
    pattern graph (not for emission, which cannot be linked yet: ``linkable`` False)."""
    node, out = upstream(socket)
    if node is None:
        return ctx.color.rgb(value(socket))
    if linkable and ctx.graph is not None and ctx.graph.maps(node, out):
        return ctx.graph.link(node, out)
    kind = node.bl_idname
    if kind == "ShaderNodeTexImage" and linkable and _placed_by_graph(node, ctx):
        return ctx.graph.link(node, out)
    if kind == "ShaderNodeTexImage":
        if out.identifier == "Alpha":
            ctx.report.warn(f"{where}: node '{node.name}'", "image Alpha used as a colour is not supported")
        name = image_texture(node, ctx, where)
        return {"texture": name} if name else MAGENTA
    if kind == "ShaderNodeTexChecker" and out.identifier == "Color":
        return {"texture": checker_texture(node, ctx, where)}
    if kind == "ShaderNodeRGB":
        return ctx.color.rgb(value(out))
    if kind == "ShaderNodeValue":
        return [float(out.default_value)] * 3
    ctx.report.unsupported_node(where, node.name, kind, "the socket's own value used")
    return ctx.color.rgb(value(socket))


def _placed_by_graph(node: Any, ctx: ExportContext) -> bool:
    """True when an Image Texture's Vector needs the pattern graph: a Mapping with a rotation,
    or coordinates other than UV (a texture's own placement is uv scale and offset only)."""
    if ctx.graph is None:
        return False
    src, out = upstream(node.inputs["Vector"])
    while src is not None and src.bl_idname == "ShaderNodeMapping":
        rot = src.inputs.get("Rotation")
        if rot is not None and (upstream(rot)[0] is not None or any(abs(r) > 1e-6 for r in value(rot))):
            return True
        src, out = upstream(src.inputs["Vector"])
    if src is None or src.bl_idname == "ShaderNodeUVMap":
        return False
    return not (src.bl_idname == "ShaderNodeTexCoord" and out.identifier == "UV") and ctx.graph.maps(src, out)


def float_input(socket: Any, ctx: ExportContext, where: str) -> Any:
    """A FloatInput for a float socket: a constant or one channel of an image texture."""
    node, out = upstream(socket)
    if node is None:
        return float(socket.default_value)
    image_channel = node.bl_idname == "ShaderNodeSeparateColor" and node.mode == "RGB"
    image_channel = image_channel and upstream(node.inputs[0])[0] is not None
    image_channel = image_channel and upstream(node.inputs[0])[0].bl_idname == "ShaderNodeTexImage"
    if not image_channel and ctx.graph is not None and ctx.graph.maps(node, out):
        return ctx.graph.link(node, out)
    if node.bl_idname == "ShaderNodeTexImage" and out.identifier == "Alpha" and _placed_by_graph(node, ctx):
        return ctx.graph.link(node, out)
    channel = 0
    if node.bl_idname == "ShaderNodeSeparateColor" and node.mode == "RGB":
        channel = {"Red": 0, "Green": 1, "Blue": 2}.get(out.identifier, 0)
        node, out = upstream(node.inputs[0])
    if node is not None and node.bl_idname == "ShaderNodeTexImage":
        if out.identifier == "Alpha":
            channel = 3
        name = image_texture(node, ctx, where)
        if name is not None:
            return {"texture": name, "channel": channel}
    elif node is not None and node.bl_idname == "ShaderNodeValue":
        return float(out.default_value)
    elif node is not None:
        ctx.report.unsupported_node(where, node.name, node.bl_idname, "the socket's own value used")
    return float(socket.default_value)


def normal_input(socket: Any, ctx: ExportContext, where: str) -> dict[str, Any] | None:
    """The shading normal for a BSDF's Normal socket as SceneDesc material fields (None if
    nothing usable is plugged in). A tangent-space Normal Map node on an Image Texture is a
    ``normal_map``, exact but for ``strength`` between 0 and 1 (covray scales slopes, Blender
    blends normals); a Bump node is a ``bump`` of the pattern graph, linked as ``normal``, when
    the graph computes its height (otherwise it is dropped, reported, for the normal under it).
    A Normal Map under a Bump of a graph height is not supported yet (reported)."""
    node, out = upstream(socket) if socket is not None else (None, None)
    if node is None:
        return None
    if node.bl_idname == "ShaderNodeBump":
        height, height_out = upstream(input_named(node, "Height"))
        if height is None or ctx.graph is None or not ctx.graph.maps(height, height_out, nested=True):
            # A flat Bump, or one whose height the graph cannot compute: the normal under it.
            if height is not None:
                ctx.report.unsupported_node(
                    where, height.name, height.bl_idname, f"the Bump '{node.name}' on it is dropped"
                )
            return normal_input(input_named(node, "Normal"), ctx, where)
    if ctx.graph is not None and ctx.graph.maps(node, out):
        return {"normal": ctx.graph.link(node, out)}
    nm = normal_map_texture(node, ctx, where)
    return {"normal_map": nm} if nm is not None else None


def _constant_height(ctx: ExportContext, height: float) -> str:
    """A one-texel raw texture holding ``height`` (a constant displacement)."""
    key = ("height", float(height))
    name = ctx.texture_names.get(key)
    if name is None:
        name = ctx.unique_name("tex:constant_height")
        ctx.texture_names[key] = name
        ctx.textures.append(
            {
                "type": "image",
                "name": name,
                "source": {"inline": {"width": 1, "height": 1, "channels": 1, "data": [float(height)]}},
                "color_space": "raw",
                "filter": "bilinear",
            }
        )
    return name


def _displacement(node: Any, mat: Any, ctx: ExportContext, where: str) -> dict[str, Any] | None:
    """The material output's Displacement as a SceneDesc ``displacement``: a Displacement node
    with method Displacement or Both moves the surface by (height - midlevel) * scale along the
    normal, in object space, as Cycles does; the height is an image's first channel."""
    method = getattr(mat, "displacement_method", None) or getattr(mat.cycles, "displacement_method", "BUMP")
    label = f"{where}: node '{node.name}'"
    if method == "BUMP":
        ctx.report.warn(
            label,
            "displacement (method BUMP) is not supported (ignored: covray displaces geometry with "
            "method Displacement or Both)",
        )
        return None
    if node.bl_idname != "ShaderNodeDisplacement":
        ctx.report.unsupported_node(where, node.name, node.bl_idname, "no displacement")
        return None
    if method == "BOTH":
        ctx.report.warn(
            where,
            "displacement method Both: the geometry is displaced; detail finer than covray's dicing "
            "widens the lobes (LEADR) instead of Cycles' bump",
        )
    if node.space != "OBJECT":
        ctx.report.warn(label, f"{node.space} space displacement is applied in object space")
    if upstream(node.inputs["Normal"])[0] is not None:
        ctx.report.warn(label, "the Displacement node's Normal input is ignored (the mesh normal is used)")
    midlevel = constant_float(node, "Midlevel", 0.5, where, ctx.report)
    scale = constant_float(node, "Scale", 1.0, where, ctx.report)
    height = float_input(node.inputs["Height"], ctx, where)
    if isinstance(height, dict):
        if height.get("channel", 0) != 0:
            ctx.report.warn(label, "the height is read from the image's first channel")
        return {"texture": height["texture"], "midlevel": midlevel, "scale": scale}
    if abs((float(height) - midlevel) * scale) <= 0.0:
        return None
    return {"texture": _constant_height(ctx, float(height)), "midlevel": midlevel, "scale": scale}


def _principled(node: Any, ctx: ExportContext, where: str) -> Shader:
    rep = ctx.report
    base = color_input(node.inputs["Base Color"], ctx, where)
    bsdf: dict[str, Any] = {
        "type": "principled",
        "base_color": base,
        "metallic": float_input(node.inputs["Metallic"], ctx, where),
        "roughness": float_input(node.inputs["Roughness"], ctx, where),
        "ior": constant_float(node, "IOR", 1.5, where, rep),
        "specular": constant_float(node, "Specular IOR Level", 0.5, where, rep),
        "transmission": float_input(node.inputs["Transmission Weight"], ctx, where),
    }
    tint_socket = input_named(node, "Specular Tint")
    tint = value(tint_socket) if tint_socket is not None else (1.0, 1.0, 1.0)
    if isinstance(tint, tuple) and any(abs(t - 1.0) > 1e-3 for t in tint[:3]):
        bsdf["specular_tint"] = 1.0 if isinstance(base, list) and _close(tint, base) else 0.0
        if bsdf["specular_tint"] == 0.0:
            rep.warn(where, "a coloured Specular Tint is approximated as white")
    # Cycles' Principled layers its diffuse base by the specular layer's albedo, and its default
    # Multiscatter GGX adds the energy of multiple scattering to the metal and specular lobes.
    bsdf["layering"] = "albedo"
    if node.distribution == "MULTI_GGX":
        bsdf["multiscatter"] = True
        transmission = node.inputs["Transmission Weight"]
        if upstream(transmission)[0] is not None or float(transmission.default_value) > 0.0:
            rep.warn(where, "rough transmission is rendered single-scattering (darker than Multiscatter GGX)")
    coat = input_named(node, "Coat Weight")
    if coat is not None and (upstream(coat)[0] is not None or float(coat.default_value) > 0.0):
        bsdf["coat"] = {
            "weight": float_input(coat, ctx, where),
            "roughness": float_input(node.inputs["Coat Roughness"], ctx, where),
            "ior": constant_float(node, "Coat IOR", 1.5, where, rep),
            "tint": color_input(node.inputs["Coat Tint"], ctx, where),
        }
        if upstream(node.inputs["Coat Normal"])[0] is not None:
            rep.warn(where, "a Coat Normal is not supported (the coat uses the surface's normal)")
    for socket, label in (
        ("Sheen Weight", "Sheen"),
        ("Subsurface Weight", "Subsurface"),
        ("Anisotropic", "Anisotropic"),
        ("Thin Film Thickness", "Thin Film"),
    ):
        s = input_named(node, socket)
        if s is not None and (upstream(s)[0] is not None or float(s.default_value) > 0.0):
            rep.warn(where, f"Principled {label} is not supported yet (ignored)")
    alpha = input_named(node, "Alpha")
    opacity = None
    if alpha is not None and (upstream(alpha)[0] is not None or alpha.default_value < 1.0):
        opacity = float_input(alpha, ctx, where)
    nm = normal_input(input_named(node, "Normal"), ctx, where)
    emission = color_input(node.inputs["Emission Color"], ctx, where, linkable=False)
    strength = constant_float(node, "Emission Strength", 0.0, where, rep)
    if strength <= 0.0 or emission == [0.0, 0.0, 0.0]:
        return Shader(bsdf, normal=nm, opacity=opacity)
    return Shader(bsdf, emission, strength, normal=nm, opacity=opacity)


def _close(a: Any, b: Any) -> bool:
    return all(abs(float(x) - float(y)) < 1e-3 for x, y in zip(a[:3], b[:3], strict=False))


def _diffuse(node: Any, ctx: ExportContext, where: str) -> Shader:
    if upstream(node.inputs["Roughness"])[0] is not None or node.inputs["Roughness"].default_value > 0:
        ctx.report.warn(where, "Diffuse roughness (Oren-Nayar) is rendered as Lambertian")
    nm = normal_input(input_named(node, "Normal"), ctx, where)
    return Shader(
        {"type": "diffuse", "reflectance": color_input(node.inputs["Color"], ctx, where)}, normal=nm
    )


def _glossy(node: Any, ctx: ExportContext, where: str) -> Shader:
    aniso = input_named(node, "Anisotropy")
    anisotropy = float(aniso.default_value) if aniso is not None else 0.0
    if anisotropy < 0.0:
        ctx.report.warn(where, "negative anisotropy is rendered as isotropic")
    nm = normal_input(input_named(node, "Normal"), ctx, where)
    bsdf = {
        "type": "conductor",
        "roughness": float_input(node.inputs["Roughness"], ctx, where),
        "anisotropy": min(max(anisotropy, 0.0), 0.99),
        # Cycles' Glossy BSDF reflects its colour at every angle (no Fresnel curve).
        "fresnel": {"constant": color_input(node.inputs["Color"], ctx, where)},
    }
    distribution = getattr(node, "distribution", "GGX")
    if distribution == "MULTI_GGX":
        bsdf["multiscatter"] = True
    elif distribution in ("BECKMANN", "ASHIKHMIN_SHIRLEY"):
        ctx.report.warn(where, f"the {distribution.title()} distribution is rendered as GGX")
    return Shader(bsdf, normal=nm)


def _glass(node: Any, ctx: ExportContext, where: str) -> Shader:
    ior = constant_float(node, "IOR", 1.45, where, ctx.report)
    nm = normal_input(input_named(node, "Normal"), ctx, where)
    return Shader(
        {
            "type": "dielectric",
            "roughness": float_input(node.inputs["Roughness"], ctx, where),
            "ior": ior,
            "transmittance": color_input(node.inputs["Color"], ctx, where),
        },
        normal=nm,
    )


def _transparent(node: Any, ctx: ExportContext, where: str) -> Shader:
    ctx.report.warn(where, "Transparent BSDF is rendered as index-matched glass (shadows are dark)")
    return Shader(
        {
            "type": "dielectric",
            "ior": 1.0,
            "transmittance": color_input(node.inputs["Color"], ctx, where),
        }
    )


def _emission(node: Any, ctx: ExportContext, where: str) -> Shader:
    strength = constant_float(node, "Strength", 1.0, where, ctx.report)
    return Shader(None, color_input(node.inputs["Color"], ctx, where, linkable=False), strength)


def _clear(node: Any) -> bool:
    """True for a white, unlinked Transparent BSDF (light passes unchanged)."""
    if node is None or node.bl_idname != "ShaderNodeBsdfTransparent":
        return False
    color = node.inputs["Color"]
    return upstream(color)[0] is None and all(abs(c - 1.0) < 1e-6 for c in value(color)[:3])


def _transparent_mix(node: Any, ctx: ExportContext, where: str) -> Shader | None:
    """A Mix Shader of a white Transparent BSDF and another shader: that shader with the
    coverage of its weight (None for other mixes)."""
    sides = [upstream(node.inputs[k])[0] for k in (1, 2)]
    clear = [
        n is not None
        and n.bl_idname == "ShaderNodeBsdfTransparent"
        and upstream(n.inputs["Color"])[0] is None
        and all(abs(c - 1.0) < 1e-6 for c in value(n.inputs["Color"])[:3])
        for n in sides
    ]
    if clear[0] == clear[1]:
        return None
    other = sides[1] if clear[0] else sides[0]
    shader = surface(other, ctx, where) if other is not None else Shader(None)
    fac_socket = node.inputs[0]
    if upstream(fac_socket)[0] is not None and clear[0]:
        coverage: Any = float_input(fac_socket, ctx, where)  # mix = (1 - fac) clear + fac other
    else:
        if upstream(fac_socket)[0] is not None:
            ctx.report.warn(
                f"{where}: node '{node.name}'",
                "a linked factor with the Transparent BSDF in the second slot is read at its own value",
            )
        fac = min(max(float(fac_socket.default_value), 0.0), 1.0)
        coverage = fac if clear[0] else 1.0 - fac
    if shader.opacity is not None:
        if isinstance(shader.opacity, float) and isinstance(coverage, float):
            coverage *= shader.opacity
        else:
            ctx.report.warn(f"{where}: node '{node.name}'", "two coverages in series keep the Mix Shader's")
    return Shader(shader.bsdf, shader.emission, shader.strength, shader.normal, coverage)


def _mix(node: Any, ctx: ExportContext, where: str) -> Shader:
    transparent = _transparent_mix(node, ctx, where)
    if transparent is not None:
        return transparent
    fac_socket = node.inputs[0]
    fac = float(fac_socket.default_value)
    if upstream(fac_socket)[0] is not None:
        ctx.report.warn(f"{where}: node '{node.name}'", "a linked Mix Shader factor is read as 0.5")
        fac = 0.5
    a_node, _ = upstream(node.inputs[1])
    b_node, _ = upstream(node.inputs[2])
    a = surface(a_node, ctx, where) if a_node is not None else Shader(None)
    b = surface(b_node, ctx, where) if b_node is not None else Shader(None)
    if fac <= 0.0:
        return a
    if fac >= 1.0:
        return b
    # One side only emits: keep the other side's BSDF, scale the emission by its weight.
    if a.bsdf is None and a.emission is not None and b.emission is None:
        return Shader(b.bsdf, a.emission, a.strength * (1.0 - fac), b.normal)
    if b.bsdf is None and b.emission is not None and a.emission is None:
        return Shader(a.bsdf, b.emission, b.strength * fac, a.normal)
    ctx.report.warn(
        f"{where}: node '{node.name}'", "a Mix Shader of two BSDFs is rendered as its stronger input"
    )
    return b if fac >= 0.5 else a


def _add(node: Any, ctx: ExportContext, where: str) -> Shader:
    a_node, _ = upstream(node.inputs[0])
    b_node, _ = upstream(node.inputs[1])
    a = surface(a_node, ctx, where) if a_node is not None else Shader(None)
    b = surface(b_node, ctx, where) if b_node is not None else Shader(None)
    if a.emission is None or b.emission is None:
        bsdf = a.bsdf or b.bsdf
        if a.bsdf is not None and b.bsdf is not None:
            ctx.report.warn(f"{where}: node '{node.name}'", "an Add Shader of two BSDFs keeps the first")
        em = a if a.emission is not None else b
        return Shader(bsdf, em.emission, em.strength, a.normal if a.bsdf is not None else b.normal)
    ctx.report.warn(f"{where}: node '{node.name}'", "an Add Shader of two emissions keeps the first")
    return Shader(a.bsdf or b.bsdf, a.emission, a.strength, a.normal if a.bsdf is not None else b.normal)


_SHADERS = {
    "ShaderNodeBsdfPrincipled": _principled,
    "ShaderNodeBsdfDiffuse": _diffuse,
    "ShaderNodeBsdfAnisotropic": _glossy,  # the Glossy BSDF since Blender 4.0
    "ShaderNodeBsdfGlossy": _glossy,
    "ShaderNodeBsdfGlass": _glass,
    "ShaderNodeBsdfRefraction": _glass,
    "ShaderNodeBsdfTransparent": _transparent,
    "ShaderNodeEmission": _emission,
}
