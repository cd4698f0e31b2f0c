"""The Blender side of the shading-graph tests that go beyond single nodes: Bump normals baked
by Cycles, and Blender's startup file with a bumped procedural material. Run inside headless
Blender by ``_bootstrap.py`` as ``bside_graph:<function>``."""

from pathlib import Path
from typing import Any

import bpy
import numpy as np
from blender_addon import engine as covray_engine
from bside import _cycles_settings, _export, camera, new_material, quad, render_seeds, startup_file

#: Bake resolution (texels per side) of the bump test's plane.
BAKE = 48


def _plain(x: Any) -> Any:
    """``x`` with numpy arrays as flat lists (JSON-able; SceneDesc texels are flat)."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    return x.ravel().tolist() if isinstance(x, np.ndarray) else x


def _noise(nt: Any, scale: float, detail: float) -> Any:
    n = nt.nodes.new("ShaderNodeTexNoise")
    n.inputs["Scale"].default_value = scale
    n.inputs["Detail"].default_value = detail
    return n


def _bumped_material() -> Any:
    """Diffuse whose Normal is two stacked Bumps of noise on Generated coordinates: a broad one
    (distance 0.4) under a fine, inverted, part-strength one (the second's Normal is the
    first's output)."""
    mat, nt, out = new_material("Bumped")
    diffuse = nt.nodes.new("ShaderNodeBsdfDiffuse")
    nt.links.new(diffuse.outputs[0], out.inputs["Surface"])
    broad, fine = _noise(nt, 2.0, 2.0), _noise(nt, 7.0, 1.0)
    b1, b2 = nt.nodes.new("ShaderNodeBump"), nt.nodes.new("ShaderNodeBump")
    b1.inputs["Distance"].default_value = 0.4
    b2.inputs["Distance"].default_value = 0.08
    b2.inputs["Strength"].default_value = 0.7
    b2.invert = True
    nt.links.new(broad.outputs["Fac"], b1.inputs["Height"])
    nt.links.new(fine.outputs["Fac"], b2.inputs["Height"])
    nt.links.new(b1.outputs["Normal"], b2.inputs["Normal"])
    nt.links.new(b2.outputs["Normal"], diffuse.inputs["Normal"])
    return mat


def _image_bumped_material() -> Any:
    """Diffuse whose Normal is a Bump of a smooth greyscale image (Linear interpolation) read
    through UV -> Mapping (rotated 30 degrees, scaled 1.5): an Image Texture inside a chain."""
    mat, nt, out = new_material("ImageBumped")
    diffuse = nt.nodes.new("ShaderNodeBsdfDiffuse")
    nt.links.new(diffuse.outputs[0], out.inputs["Surface"])
    n = 64
    x, y = np.meshgrid((np.arange(n) + 0.5) / n, (np.arange(n) + 0.5) / n)
    h = 0.5 + 0.25 * np.sin(2 * np.pi * 3 * x) * np.cos(2 * np.pi * 2 * y)
    img = bpy.data.images.new("heights", n, n, float_buffer=True)
    img.colorspace_settings.is_data = True
    img.pixels.foreach_set(np.stack([h, h, h, np.ones_like(h)], axis=-1).astype(np.float32).ravel())
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = img
    tex.interpolation = "Linear"
    coords = nt.nodes.new("ShaderNodeTexCoord")
    mapping = nt.nodes.new("ShaderNodeMapping")
    mapping.inputs["Rotation"].default_value = (0.0, 0.0, np.radians(30.0))
    mapping.inputs["Scale"].default_value = (1.5, 1.5, 1.0)
    nt.links.new(coords.outputs["UV"], mapping.inputs["Vector"])
    nt.links.new(mapping.outputs["Vector"], tex.inputs["Vector"])
    bump = nt.nodes.new("ShaderNodeBump")
    bump.inputs["Distance"].default_value = 0.05
    nt.links.new(tex.outputs["Color"], bump.inputs["Height"])
    nt.links.new(bump.outputs["Normal"], diffuse.inputs["Normal"])
    return mat


def _mapped_bump_material() -> Any:
    """Diffuse whose Normal is a Bump of noise over a tangent-space Normal Map of a smooth
    normal image (the Bump's Normal input)."""
    mat, nt, out = new_material("MappedBump")
    diffuse = nt.nodes.new("ShaderNodeBsdfDiffuse")
    nt.links.new(diffuse.outputs[0], out.inputs["Surface"])
    n = 64
    x, y = np.meshgrid((np.arange(n) + 0.5) / n, (np.arange(n) + 0.5) / n)
    v = np.stack([0.3 * np.sin(2 * np.pi * 2 * x), 0.2 * np.cos(2 * np.pi * 3 * y), np.ones_like(x)], axis=-1)
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    img = bpy.data.images.new("normals", n, n, float_buffer=True)
    img.colorspace_settings.is_data = True
    rgba = np.concatenate([0.5 * (v + 1.0), np.ones_like(x)[..., None]], -1)
    img.pixels.foreach_set(rgba.astype(np.float32).ravel())
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = img
    nmap = nt.nodes.new("ShaderNodeNormalMap")
    nt.links.new(tex.outputs["Color"], nmap.inputs["Color"])
    bump = nt.nodes.new("ShaderNodeBump")
    bump.inputs["Distance"].default_value = 0.1
    nt.links.new(_noise(nt, 3.0, 1.0).outputs["Fac"], bump.inputs["Height"])
    nt.links.new(nmap.outputs["Normal"], bump.inputs["Normal"])
    nt.links.new(bump.outputs["Normal"], diffuse.inputs["Normal"])
    return mat


def bump_bake(out: Path, height: str = "noise") -> dict[str, Any]:
    """A 2 x 2 plane bumped by ``height`` (``noise``: the stacked Bumps of noise; ``image``: the
    image Bump; ``normal_map``: a noise Bump over a Normal Map), its shading normal baked by
    Cycles in object space (1 sample per texel, no margin), and the material and textures as
    covray's export writes them."""
    scene = bpy.context.scene
    mat = {"noise": _bumped_material, "image": _image_bumped_material, "normal_map": _mapped_bump_material}[
        height
    ]()
    ob = quad("Plane", 2.0, mat)
    nt = mat.node_tree
    target = nt.nodes.new("ShaderNodeTexImage")
    image = bpy.data.images.new("bake", BAKE, BAKE, float_buffer=True)
    image.colorspace_settings.is_data = True
    target.image = image
    nt.nodes.active = target
    bpy.context.view_layer.objects.active = ob
    ob.select_set(True)
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 1
    scene.render.bake.margin = 0
    bpy.ops.object.bake(type="NORMAL", normal_space="OBJECT", margin=0)
    pixels = np.array(image.pixels[:], dtype=np.float32).reshape(BAKE, BAKE, 4)[..., :3]
    nt.nodes.remove(target)  # the export must not see the bake target
    camera((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), 40.0)
    exp = _export()
    return {
        "normals": (pixels * 2.0 - 1.0).tolist(),
        "materials": exp.desc["materials"],
        "textures": [_plain(t) for t in exp.desc["textures"]],
        "reports": exp.report.summary(),
    }


def startup_procedural(
    out: Path,
    spp: int = 128,
    res: tuple[int, int] = (64, 36),
    bump: bool = False,
    subdivide: bool = False,
    bump_scale: float = 4.0,
    bump_detail: float = 1.0,
) -> dict[str, Any]:
    """Blender's factory startup file with the cube's surface a Diffuse BSDF whose colour is
    Noise -> Math -> Color Ramp (the Noise on its default Generated coordinates), rendered by
    Cycles and by covray, two seeds each. With ``bump`` a second Noise (``bump_scale``,
    ``bump_detail``) drives a Bump on the Diffuse's Normal, and covray renders the scene once
    more without it (``covray_flat``); with ``subdivide`` the cube carries a Subdivision
    Surface modifier (level 2). A Diffuse BSDF keeps the pattern apart from the Principled
    BSDF, which test_principled_cycles judges."""
    scene = startup_file(res)
    nt = bpy.data.materials["Material"].node_tree
    out_node = next(n for n in nt.nodes if n.bl_idname == "ShaderNodeOutputMaterial")
    diffuse = nt.nodes.new("ShaderNodeBsdfDiffuse")
    nt.links.new(diffuse.outputs[0], out_node.inputs["Surface"])
    noise = nt.nodes.new("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = 4.0
    noise.inputs["Detail"].default_value = 3.0
    stretch = nt.nodes.new("ShaderNodeMath")
    stretch.operation = "MULTIPLY_ADD"
    stretch.inputs[1].default_value = 1.2
    stretch.inputs[2].default_value = -0.1
    ramp = nt.nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.elements[0].position = 0.4
    ramp.color_ramp.elements[0].color = (0.05, 0.1, 0.4, 1.0)
    ramp.color_ramp.elements[1].position = 0.6
    ramp.color_ramp.elements[1].color = (0.9, 0.5, 0.1, 1.0)
    nt.links.new(noise.outputs["Fac"], stretch.inputs[0])
    nt.links.new(stretch.outputs[0], ramp.inputs["Fac"])
    nt.links.new(ramp.outputs["Color"], diffuse.inputs["Color"])
    if bump:
        # A Noise of its own, smoother than the colour's: Cycles differences the height over a
        # tenth of a pixel, covray takes the gradient, and on fine octaves that differs.
        hills = _noise(nt, bump_scale, bump_detail)
        b = nt.nodes.new("ShaderNodeBump")
        b.inputs["Distance"].default_value = 0.15
        nt.links.new(hills.outputs["Fac"], b.inputs["Height"])
        nt.links.new(b.outputs["Normal"], diffuse.inputs["Normal"])
    if subdivide:
        mod = bpy.data.objects["Cube"].modifiers.new("Subdivision", "SUBSURF")
        mod.levels = mod.render_levels = 2
    _cycles_settings(scene, 4)
    s = scene.covray
    s.samples, s.max_bounces, s.pixel_filter, s.filter_width = spp, 4, "BOX", 1.0
    s.filter_textures = False  # Cycles evaluates the pattern at each sample's point
    s.threads = 2
    files: dict[str, list[str]] = {"cycles": [], "covray": []}
    runs = [("CYCLES", "cycles"), ("COVRAY", "covray")]
    if bump:
        runs.append(("COVRAY", "covray_flat"))  # the same without the Bump: what it changes
    for engine, key in runs:
        scene.render.engine = engine
        if key == "covray_flat":
            nt.links.remove(diffuse.inputs["Normal"].links[0])
        files[key], errors = render_seeds(scene, out, f"startup_{key}", spp)
        if errors:
            return {"errors": errors}
        if key == "covray":
            reports = list(covray_engine.last_reports)  # the material as built, Bump included
    return {"errors": [], "files": files, "reports": reports}


def _group(name: str, inputs: dict[str, str], outputs: dict[str, str]) -> tuple[Any, Any, Any]:
    """A shader node group with the given (name: socket type) inputs and outputs, and its
    Group Input and Group Output nodes."""
    ng = bpy.data.node_groups.new(name, "ShaderNodeTree")
    for n, t in inputs.items():
        ng.interface.new_socket(name=n, in_out="INPUT", socket_type=t)
    for n, t in outputs.items():
        ng.interface.new_socket(name=n, in_out="OUTPUT", socket_type=t)
    return ng, ng.nodes.new("NodeGroupInput"), ng.nodes.new("NodeGroupOutput")


def _pattern_into(nt: Any, scale_from: Any, target: Any) -> None:
    """Noise (its Scale from ``scale_from``) -> Color Ramp -> ``target`` in tree ``nt``."""
    noise = _noise(nt, 1.0, 3.0)
    ramp = nt.nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.elements[0].color = (0.05, 0.1, 0.4, 1.0)
    ramp.color_ramp.elements[1].color = (0.9, 0.5, 0.1, 1.0)
    nt.links.new(scale_from, noise.inputs["Scale"])
    nt.links.new(noise.outputs["Fac"], ramp.inputs["Fac"])
    nt.links.new(ramp.outputs["Color"], target)


def node_groups(out: Path) -> dict[str, Any]:
    """The same material twice: built flat (Value -> Noise Scale, Noise -> Color Ramp ->
    Principled Base Color, Roughness 0.35), and through nested node groups (a "Pattern" group
    whose Scale input is fed from outside and whose Noise reaches its output through a reroute;
    its Color into a "Shade" group that holds the Principled BSDF and whose Roughness input
    keeps the group node's own value). Returns both exported materials and the report."""
    mats = {}
    for kind in ("flat", "grouped"):
        mat, nt, out_node = new_material(kind)
        scale = nt.nodes.new("ShaderNodeValue")
        scale.outputs[0].default_value = 6.0
        if kind == "flat":
            bsdf = nt.nodes.new("ShaderNodeBsdfPrincipled")
            bsdf.inputs["Roughness"].default_value = 0.35
            _pattern_into(nt, scale.outputs[0], bsdf.inputs["Base Color"])
            nt.links.new(bsdf.outputs[0], out_node.inputs["Surface"])
        else:
            pat, gin, gout = _group("Pattern", {"Scale": "NodeSocketFloat"}, {"Color": "NodeSocketColor"})
            reroute = pat.nodes.new("NodeReroute")
            _pattern_into(pat, gin.outputs["Scale"], reroute.inputs[0])
            pat.links.new(reroute.outputs[0], gout.inputs["Color"])
            shade, sin, sout = _group(
                "Shade",
                {"Color": "NodeSocketColor", "Roughness": "NodeSocketFloat"},
                {"Shader": "NodeSocketShader"},
            )
            inner = shade.nodes.new("ShaderNodeBsdfPrincipled")
            shade.links.new(sin.outputs["Color"], inner.inputs["Base Color"])
            shade.links.new(sin.outputs["Roughness"], inner.inputs["Roughness"])
            shade.links.new(inner.outputs[0], sout.inputs["Shader"])
            g1 = nt.nodes.new("ShaderNodeGroup")
            g1.node_tree = pat
            g2 = nt.nodes.new("ShaderNodeGroup")
            g2.node_tree = shade
            g2.inputs["Roughness"].default_value = 0.35
            nt.links.new(scale.outputs[0], g1.inputs["Scale"])
            nt.links.new(g1.outputs["Color"], g2.inputs["Color"])
            nt.links.new(g2.outputs["Shader"], out_node.inputs["Surface"])
        mats[kind] = mat
    quad("Flat", 2.0, mats["flat"])
    quad("Grouped", 2.0, mats["grouped"])  # the same place: the same Generated coordinates
    camera((0, -6, 3), (0, 0, 0), 40.0)
    exp = _export()
    by_name = {m["name"]: m for m in exp.desc["materials"]}
    return {
        "flat": _plain(by_name["flat"]),
        "grouped": _plain(by_name["grouped"]),
        "warnings": exp.report.summary(max_sources=10),
    }
