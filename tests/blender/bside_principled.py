"""The Blender side of the Principled BSDF comparison with Cycles: a large plane under a white
world, seen through a narrow camera at a chosen angle, so that every pixel is the BSDF's
directional albedo from that direction (the world is the only light and the plane sees
nothing but the world). Run inside headless Blender by ``_bootstrap.py`` as
``bside_principled:<function>``."""

import math
from pathlib import Path
from typing import Any

import bpy
import numpy as np
from blender_addon import engine as covray_engine
from bside import (
    camera,
    comparable,
    image_from_rows,
    new_material,
    output,
    quad,
    render,
    render_both,
    startup_file,
    world_color,
)

from conftest import read_exr_layers


def _principled(params: dict[str, Any]) -> Any:
    mat, nt, out = new_material("Probe")
    p = nt.nodes.new("ShaderNodeBsdfPrincipled")
    p.distribution = params.get("distribution", "MULTI_GGX")
    p.inputs["Base Color"].default_value = (*params.get("color", (0.8, 0.8, 0.8)), 1.0)
    p.inputs["Roughness"].default_value = params.get("roughness", 0.5)
    p.inputs["Metallic"].default_value = params.get("metallic", 0.0)
    p.inputs["IOR"].default_value = params.get("ior", 1.5)
    if "coat" in params:
        weight, roughness, tint = params["coat"]
        p.inputs["Coat Weight"].default_value = weight
        p.inputs["Coat Roughness"].default_value = roughness
        p.inputs["Coat Tint"].default_value = (*tint, 1.0)
    nt.links.new(p.outputs[0], out.inputs["Surface"])
    return mat


def _glossy(params: dict[str, Any]) -> Any:
    mat, nt, out = new_material("Probe")
    g = nt.nodes.new("ShaderNodeBsdfAnisotropic")  # Blender 4+: the Glossy BSDF
    g.distribution = params.get("distribution", "MULTI_GGX")
    g.inputs["Color"].default_value = (*params.get("color", (0.8, 0.8, 0.8)), 1.0)
    g.inputs["Roughness"].default_value = params.get("roughness", 0.5)
    nt.links.new(g.outputs[0], out.inputs["Surface"])
    return mat


def albedo_probe(out: Path, cases: list[dict[str, Any]], spp: int = 256, res: int = 8) -> dict[str, Any]:
    """For each case (a ``bsdf`` of ``principled`` or ``glossy`` with its parameters and a view
    angle ``view_deg`` from the normal) the mean pixel of Cycles' and covray's render, RGB. A
    case's ``covray_distribution`` renders covray with another distribution than Cycles."""
    scene = bpy.context.scene
    scene.render.resolution_x = scene.render.resolution_y = res
    scene.render.resolution_percentage = 100
    world_color((1.0, 1.0, 1.0), 1.0)
    comparable(scene, 2, spp)
    plane = quad("Plane", 200.0)
    results = []
    for k, case in enumerate(cases):
        plane.data.materials.clear()
        make = _glossy if case.get("bsdf") == "glossy" else _principled
        mat = make(case)
        plane.data.materials.append(mat)
        theta = math.radians(case["view_deg"])
        camera((0.0, -20.0 * math.sin(theta), 20.0 * math.cos(theta)), (0, 0, 0), 1.0)
        means = {}
        for engine in ("CYCLES", "COVRAY"):
            if engine == "COVRAY" and "covray_distribution" in case:
                node = next(n for n in mat.node_tree.nodes if hasattr(n, "distribution"))
                node.distribution = case["covray_distribution"]  # a deliberate mismatch
            scene.render.engine = engine
            path = out / f"probe_{k}_{engine.lower()}.exr"
            output(scene, path, multilayer=False)
            errors, _ = render(scene)
            if errors:
                return {"errors": errors}
            ch = read_exr_layers(path)
            means[engine.lower()] = [float(np.mean(ch[c])) for c in "RGB"]
        results.append({**case, **means})
    return {"errors": [], "results": results}


def startup_untouched(
    out: Path, spp: int = 256, res: tuple[int, int] = (96, 54), bounces: int = 8
) -> dict[str, Any]:
    """Blender's factory startup file as it opens (Principled cube with Multiscatter GGX, the
    point light with Soft Falloff, grey world), rendered by Cycles and covray, two seeds each, at
    ``bounces`` in both and with Cycles' biasing defaults off."""
    scene = startup_file(res)
    comparable(scene, bounces, spp, filter_textures=True)
    files, errors = render_both(scene, out, "untouched", spp)
    if errors:
        return {"errors": errors}
    return {"errors": [], "files": files, "reports": list(covray_engine.last_reports)}


def alpha_vs_cycles(out: Path, spp: int = 256, res: tuple[int, int] = (48, 36)) -> dict[str, Any]:
    """Three cards in front of a coloured world, nothing else in the scene (so no shadow can
    differ: covray's shadow rays stop at partly covered surfaces, Cycles' pass): a Principled
    BSDF with Alpha 0.35, a Mix Shader of a Transparent BSDF and a Diffuse BSDF (factor 0.6), and
    a Principled BSDF whose Alpha is an image's alpha (a ramp from 0 to 1 across the card).
    Cycles and covray, two seeds each."""
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = res
    scene.render.resolution_percentage = 100
    world_color((0.2, 0.4, 0.9), 1.0)
    mat, nt, o = new_material("AlphaConstant")
    p = nt.nodes.new("ShaderNodeBsdfPrincipled")
    p.inputs["Base Color"].default_value = (0.9, 0.2, 0.1, 1.0)
    p.inputs["Alpha"].default_value = 0.35
    nt.links.new(p.outputs[0], o.inputs["Surface"])
    quad("A", 1.6, mat).location = (-1.8, 0.0, 0.0)
    mat, nt, o = new_material("AlphaMix")
    t = nt.nodes.new("ShaderNodeBsdfTransparent")
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    d.inputs["Color"].default_value = (0.1, 0.8, 0.2, 1.0)
    mix = nt.nodes.new("ShaderNodeMixShader")
    mix.inputs[0].default_value = 0.6
    nt.links.new(t.outputs[0], mix.inputs[1])
    nt.links.new(d.outputs[0], mix.inputs[2])
    nt.links.new(mix.outputs[0], o.inputs["Surface"])
    quad("B", 1.6, mat).location = (0.0, 0.0, 0.0)
    mat, nt, o = new_material("AlphaImage")
    rows = np.ones((4, 16, 4), np.float32)
    rows[..., 3] = np.linspace(0.0, 1.0, 16)[None, :]
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = image_from_rows("ramp", rows)
    tex.interpolation = "Closest"
    p = nt.nodes.new("ShaderNodeBsdfPrincipled")
    p.inputs["Base Color"].default_value = (0.9, 0.9, 0.2, 1.0)
    nt.links.new(tex.outputs["Alpha"], p.inputs["Alpha"])
    nt.links.new(p.outputs[0], o.inputs["Surface"])
    quad("C", 1.6, mat).location = (1.8, 0.0, 0.0)
    for name in ("A", "B", "C"):
        bpy.data.objects[name].rotation_euler = (math.radians(90), 0, 0)
    camera((0, -6.0, 0.0), (0, 0, 0), 45.0)
    comparable(scene, 4, spp)
    files, errors = render_both(scene, out, "alpha", spp)
    if errors:
        return {"errors": errors}
    return {"errors": [], "files": files, "reports": list(covray_engine.last_reports)}
