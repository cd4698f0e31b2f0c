"""A seeded mutation fuzzer for the Blender export: damaged Blender data through an F12 render.

    python tests/fuzz/blender_fuzz.py [--cases 1000] [--first-seed 0] [--python PY] [--out DIR]

``PY`` is an interpreter with the ``bpy`` module and covray's extension wheel installed (default
``.venv-blender/bin/python``). Each case starts from Blender's own factory startup file (the
cube with its Principled material, the point light, the camera), drives the cube's Principled
BSDF by a procedural chain (Texture Coordinate, Mapping, Noise, Color Ramp, Mix, Math, and a
Bump on its Normal), and adds what the exporter reads: an image-textured floor with a
tangent-space normal map and a node group, a subdivided metal sphere, a mixed emissive quad,
area, spot and sun lights, a text object, a bevelled curve and a world with an environment
texture. Then one to four mutations
drawn from the case's seed damage it (see ``MUTATIONS``): extreme and non-finite socket values,
deleted nodes and links, random and cyclic links, unknown nodes, group nodes without a tree or
an output, images that are missing, empty, garbage, a folder or full of NaN, meshes with NaN,
huge or collapsed vertices and no faces, non-finite and singular transforms, modifiers with
extreme settings, lights and cameras with out-of-range parameters, a missing camera or world,
empty material slots, odd render settings. The case renders at 16x16, 1 spp, with a random
integrator.

A case passes when the render ends in time, writes a finite image (or none, with a covray error
that names the object, material or file), and no report is an internal error (an exception in
the exporter) or a caught panic. A crash, a hang, a traceback or a NaN/Inf pixel fails it.
Cases run in batches, one Blender process a batch; when a process dies its unfinished cases are
rerun one process each, so the failure is pinned to its seed.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
CASE_TIMEOUT = 60.0
BATCH = 50
INTEGRATORS = ("pt", "cpt", "bdpt", "cbdpt", "auto")
EXTREMES = (math.nan, math.inf, -math.inf, 1e30, -1e30, 3.4e38, 1e-45, 0.0, -1.0, 1e12)


# -- the Blender side ---------------------------------------------------------------------


def _base_scene(bpy: Any, bside: Any, tmp: Path) -> None:
    """The factory startup file plus what the exporter reads."""
    import numpy as np

    bpy.ops.wm.read_factory_settings(use_empty=False)
    if not hasattr(bpy.types.Scene, "covray"):
        bside.blender_addon.register()
    scene = bpy.context.scene
    bside.covray_setup(scene, (16, 16), 1)
    floor_mat = bside.textured_plane_material("Floor", checks=4, interpolation="Linear")
    nt = floor_mat.node_tree
    diffuse = next(n for n in nt.nodes if n.bl_idname == "ShaderNodeBsdfDiffuse")
    normal_tex = nt.nodes.new("ShaderNodeTexImage")
    normal_tex.image = bside.image_from_rows("bumps.png", np.full((4, 4, 3), (0.5, 0.6, 1.0), np.float32))
    normal_tex.image.colorspace_settings.name = "Non-Color"
    nmap = nt.nodes.new("ShaderNodeNormalMap")
    nt.links.new(normal_tex.outputs["Color"], nmap.inputs["Color"])
    nt.links.new(nmap.outputs["Normal"], diffuse.inputs["Normal"])
    group = bpy.data.node_groups.new("Tint", "ShaderNodeTree")
    gin, gout = group.nodes.new("NodeGroupInput"), group.nodes.new("NodeGroupOutput")
    if hasattr(group, "interface"):
        group.interface.new_socket("Color", in_out="INPUT", socket_type="NodeSocketColor")
        group.interface.new_socket("Color", in_out="OUTPUT", socket_type="NodeSocketColor")
    group.links.new(gin.outputs[0], gout.inputs[0])
    gnode = nt.nodes.new("ShaderNodeGroup")
    gnode.node_tree = group
    tex = next(n for n in nt.nodes if n.bl_idname == "ShaderNodeTexImage")
    nt.links.new(tex.outputs["Color"], gnode.inputs[0])
    nt.links.new(gnode.outputs[0], diffuse.inputs["Color"])
    bside.quad("Floor", 6.0, floor_mat, z=-1.0)
    # The startup cube's Principled BSDF driven by a procedural chain (the pattern graph).
    cube_nt = bpy.data.materials["Material"].node_tree
    principled = next(n for n in cube_nt.nodes if n.bl_idname == "ShaderNodeBsdfPrincipled")
    noise = cube_nt.nodes.new("ShaderNodeTexNoise")
    ramp = cube_nt.nodes.new("ShaderNodeValToRGB")
    math_node = cube_nt.nodes.new("ShaderNodeMath")
    math_node.operation = "MULTIPLY_ADD"
    mix = cube_nt.nodes.new("ShaderNodeMix")
    mix.data_type = "RGBA"
    mix.blend_type = "OVERLAY"
    coords = cube_nt.nodes.new("ShaderNodeTexCoord")
    mapping = cube_nt.nodes.new("ShaderNodeMapping")
    mix_in = {s.identifier: s for s in mix.inputs}
    cube_nt.links.new(coords.outputs["Object"], mapping.inputs["Vector"])
    cube_nt.links.new(mapping.outputs["Vector"], noise.inputs["Vector"])
    cube_nt.links.new(noise.outputs["Fac"], ramp.inputs["Fac"])
    cube_nt.links.new(ramp.outputs["Color"], mix_in["A_Color"])
    cube_nt.links.new(noise.outputs["Color"], mix_in["B_Color"])
    result = next(s for s in mix.outputs if s.identifier == "Result_Color")
    cube_nt.links.new(result, principled.inputs["Base Color"])
    cube_nt.links.new(noise.outputs["Fac"], math_node.inputs[0])
    cube_nt.links.new(math_node.outputs[0], principled.inputs["Roughness"])
    bump = cube_nt.nodes.new("ShaderNodeBump")
    bump.inputs["Distance"].default_value = 0.1
    cube_nt.links.new(math_node.outputs[0], bump.inputs["Height"])
    cube_nt.links.new(bump.outputs["Normal"], principled.inputs["Normal"])
    ball = bside.uv_sphere("Ball", 0.5, (1.5, 0.0, 0.0), bside.metal_material())
    ball.modifiers.new("Subdivision", "SUBSURF").levels = 1
    lamp_mat, lnt, lout = bside.new_material("Lamp")
    mix = lnt.nodes.new("ShaderNodeMixShader")
    emit = lnt.nodes.new("ShaderNodeEmission")
    emit.inputs["Strength"].default_value = 5.0
    lnt.links.new(lnt.nodes.new("ShaderNodeBsdfDiffuse").outputs[0], mix.inputs[1])
    lnt.links.new(emit.outputs[0], mix.inputs[2])
    lnt.links.new(mix.outputs[0], lout.inputs["Surface"])
    bside.quad("Lamp", 0.5, lamp_mat, z=1.8)
    bside.area_light((-2.0, -1.0, 3.0), 1.0, 200.0)
    for kind, loc in (("SPOT", (2.0, -2.0, 3.0)), ("SUN", (0.0, 0.0, 5.0))):
        data = bpy.data.lights.new(kind.title(), kind)
        data.energy = 2.0 if kind == "SUN" else 300.0
        ob = bpy.data.objects.new(kind.title(), data)
        ob.location = loc
        scene.collection.objects.link(ob)
    text = bpy.data.objects.new("Text", bpy.data.curves.new("Text", "FONT"))
    text.data.body = "cov"
    text.location = (-2.0, 0.0, 0.0)
    scene.collection.objects.link(text)
    curve = bpy.data.curves.new("Wire", "CURVE")
    curve.bevel_depth = 0.05
    spline = curve.splines.new("POLY")
    spline.points.add(2)
    for i, p in enumerate(spline.points):
        p.co = (i * 0.5 - 0.5, -1.0, 0.2 * i, 1.0)
    scene.collection.objects.link(bpy.data.objects.new("Wire", curve))
    world = bside.world_color((0.1, 0.12, 0.15))
    env = world.node_tree.nodes.new("ShaderNodeTexEnvironment")
    env.image = bside.image_from_rows("sky.png", np.linspace(0, 1, 8 * 4 * 3).reshape(4, 8, 3))
    bg = next(n for n in world.node_tree.nodes if n.bl_idname == "ShaderNodeBackground")
    world.node_tree.links.new(env.outputs["Color"], bg.inputs["Color"])
    (tmp / "garbage.png").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 3)
    (tmp / "empty.png").write_bytes(b"")
    (tmp / "folder.png").mkdir(exist_ok=True)


def _trees(bpy: Any) -> list[Any]:
    trees = [m.node_tree for m in bpy.data.materials if m.node_tree is not None]
    trees += [w.node_tree for w in bpy.data.worlds if w.node_tree is not None]
    return trees + list(bpy.data.node_groups)


def _pick(rng: random.Random, items: Any) -> Any:
    items = list(items)
    if not items:
        raise LookupError("nothing to mutate")
    return rng.choice(items)


def _extreme(rng: random.Random) -> float:
    return rng.choice(EXTREMES)


def m_socket_value(bpy: Any, rng: random.Random, tmp: Path) -> str:
    tree = _pick(rng, _trees(bpy))
    node = _pick(rng, tree.nodes)
    sock = _pick(rng, [s for s in node.inputs if hasattr(s, "default_value")])
    v = _extreme(rng)
    try:
        n = len(sock.default_value)
        sock.default_value = [v if rng.random() < 0.7 else rng.random() for _ in range(n)]
    except TypeError:
        sock.default_value = v
    return f"{tree.name}/{node.name}.{sock.identifier} = {v}"


def m_remove_node(bpy: Any, rng: random.Random, tmp: Path) -> str:
    tree = _pick(rng, _trees(bpy))
    node = _pick(rng, tree.nodes)
    name = node.name
    tree.nodes.remove(node)
    return f"removed node {tree.name}/{name}"


def m_remove_link(bpy: Any, rng: random.Random, tmp: Path) -> str:
    tree = _pick(rng, _trees(bpy))
    link = _pick(rng, tree.links)
    desc = f"{link.from_node.name}->{link.to_node.name}"
    tree.links.remove(link)
    return f"unlinked {tree.name}/{desc}"


def m_random_link(bpy: Any, rng: random.Random, tmp: Path) -> str:
    tree = _pick(rng, _trees(bpy))
    a = _pick(rng, [s for n in tree.nodes for s in n.outputs])
    b = _pick(rng, [s for n in tree.nodes for s in n.inputs])
    tree.links.new(a, b)
    return f"linked {tree.name}/{a.node.name}.{a.identifier}->{b.node.name}.{b.identifier}"


def m_cycle(bpy: Any, rng: random.Random, tmp: Path) -> str:
    tree = _pick(rng, _trees(bpy))
    link = _pick(rng, tree.links)
    back = _pick(rng, [s for s in link.from_node.inputs])
    tree.links.new(link.to_node.outputs[0] if link.to_node.outputs else link.from_socket, back)
    return f"cycle {tree.name}/{link.to_node.name}->{link.from_node.name}"


UNKNOWN_NODES = (
    "ShaderNodeTexWave",
    "ShaderNodeTexVoronoi",
    "ShaderNodeValToRGB",
    "ShaderNodeBump",
    "ShaderNodeBsdfToon",
    "ShaderNodeVectorMath",
    "ShaderNodeScript",
    "ShaderNodeVolumePrincipled",
    "ShaderNodeShaderToRGB",
    "ShaderNodeHoldout",
    "ShaderNodeAttribute",
    "ShaderNodeVertexColor",
    "ShaderNodeTexCoord",
    "ShaderNodeDisplacement",
    "ShaderNodeBsdfHair",
)


def m_unknown_node(bpy: Any, rng: random.Random, tmp: Path) -> str:
    tree = _pick(rng, [t for t in _trees(bpy) if t.links])
    link = _pick(rng, tree.links)
    kind = rng.choice(UNKNOWN_NODES)
    node = tree.nodes.new(kind)
    if node.inputs and node.outputs:
        to = link.to_socket
        tree.links.new(link.from_socket, node.inputs[0])
        tree.links.new(node.outputs[rng.randrange(len(node.outputs))], to)
    if kind == "ShaderNodeAttribute":
        node.attribute_name = rng.choice(["missing", "", "UVMap", "Col"])
    return f"inserted {kind} in {tree.name}"


def m_group(bpy: Any, rng: random.Random, tmp: Path) -> str:
    gnode = _pick(rng, [n for t in _trees(bpy) for n in t.nodes if n.bl_idname == "ShaderNodeGroup"])
    what = rng.choice(("no tree", "no output", "nested"))
    if what == "no tree":
        gnode.node_tree = None
    elif what == "no output":
        tree = gnode.node_tree
        for n in [n for n in tree.nodes if n.bl_idname == "NodeGroupOutput"]:
            tree.nodes.remove(n)
    else:
        outer = bpy.data.node_groups.new("Outer", "ShaderNodeTree")
        inner = outer.nodes.new("ShaderNodeGroup")
        inner.node_tree = gnode.node_tree
        outer.nodes.new("NodeGroupOutput")
        gnode.node_tree = outer
    return f"group {gnode.name}: {what}"


def m_image(bpy: Any, rng: random.Random, tmp: Path) -> str:
    import numpy as np

    image = _pick(rng, [i for i in bpy.data.images if i.type == "IMAGE"])
    what = rng.choice(
        ("missing", "garbage", "empty", "folder", "nan", "tiled", "sequence", "colorspace", "tiny")
    )
    if what in ("missing", "garbage", "empty", "folder", "tiled", "sequence"):
        if image.packed_file is not None:
            image.unpack(method="REMOVE")
        image.source = {"tiled": "TILED", "sequence": "SEQUENCE"}.get(what, "FILE")
        name = {"missing": "nothere.png", "tiled": "tile.<UDIM>.png", "sequence": "seq.0001.png"}.get(what)
        image.filepath = str(tmp / (name or f"{what}.png"))
    elif what == "nan":
        px = np.full(len(image.pixels), rng.choice((math.nan, math.inf, -1.0, 1e30)), np.float32)
        image.pixels.foreach_set(px)
    elif what == "colorspace":
        image.colorspace_settings.name = rng.choice(("Non-Color", "Linear Rec.709", "sRGB", "Filmic Log"))
    else:
        image.scale(1, 1)
    return f"image {image.name}: {what}"


def _meshes(bpy: Any) -> list[Any]:
    return [o for o in bpy.context.scene.objects if o.type == "MESH" and o.data is not None]


def m_mesh(bpy: Any, rng: random.Random, tmp: Path) -> str:
    import numpy as np

    ob = _pick(rng, _meshes(bpy))
    me = ob.data
    what = rng.choice(("nan", "huge", "collapse", "no faces", "no uvs", "bad material index", "no slots"))
    co = np.zeros(len(me.vertices) * 3, np.float32)
    me.vertices.foreach_get("co", co)
    if what in ("nan", "huge"):
        k = rng.randrange(len(co)) if len(co) else 0
        if len(co):
            co[k] = math.nan if what == "nan" else rng.choice((1e30, -3.4e38, 1e12))
    elif what == "collapse":
        co[:] = 0.25
    if what in ("nan", "huge", "collapse"):
        me.vertices.foreach_set("co", co)
    elif what == "no faces":
        me.clear_geometry()
    elif what == "no uvs":
        while me.uv_layers:
            me.uv_layers.remove(me.uv_layers[0])
    elif what == "bad material index":
        idx = np.full(len(me.polygons), rng.choice((7, 31, 32766)), np.int32)
        me.polygons.foreach_set("material_index", idx)
    else:
        me.materials.clear()
    me.update()
    return f"mesh {ob.name}: {what}"


def m_transform(bpy: Any, rng: random.Random, tmp: Path) -> str:
    ob = _pick(rng, bpy.context.scene.objects)
    what = rng.choice(("location", "scale", "rotation_euler", "zero scale", "negative scale"))
    if what == "zero scale":
        ob.scale[rng.randrange(3)] = 0.0
    elif what == "negative scale":
        ob.scale = (-1.0, 1.0, 1.0)
    else:
        getattr(ob, what)[rng.randrange(3)] = _extreme(rng)
    return f"object {ob.name}: {what}"


def m_modifier(bpy: Any, rng: random.Random, tmp: Path) -> str:
    ob = _pick(rng, _meshes(bpy))
    kind = rng.choice(("DISPLACE", "SOLIDIFY", "ARRAY", "SUBSURF", "WELD", "DECIMATE"))
    mod = ob.modifiers.new(kind.title(), kind)
    if kind == "DISPLACE":
        mod.strength = _extreme(rng)
    elif kind == "SOLIDIFY":
        mod.thickness = _extreme(rng)
    elif kind == "ARRAY":
        mod.count = rng.choice((0, 1, 3))
        mod.relative_offset_displace = (_extreme(rng), 0.0, 0.0)
    elif kind == "SUBSURF":
        mod.levels = rng.choice((0, 2))
    elif kind == "WELD":
        mod.merge_threshold = 1e6
    else:
        mod.ratio = 0.0
    return f"object {ob.name}: {kind} modifier"


def m_light(bpy: Any, rng: random.Random, tmp: Path) -> str:
    light = _pick(rng, bpy.data.lights)
    attr = rng.choice(
        ("energy", "color", "shadow_soft_size", "size", "size_y", "spot_size", "spot_blend", "angle")
    )
    if not hasattr(light, attr):
        attr = "energy"
    v = _extreme(rng)
    if attr == "color":
        light.color = (v, 0.5, 0.5)
    else:
        setattr(light, attr, v)
    return f"light {light.name}.{attr} = {v}"


def m_camera(bpy: Any, rng: random.Random, tmp: Path) -> str:
    scene = bpy.context.scene
    what = rng.choice(("none", "lens", "ortho", "clip", "dof", "shift", "panorama", "sensor"))
    cam = scene.camera.data if scene.camera is not None else None
    if what == "none" or cam is None:
        scene.camera = None
        return "no camera"
    if what == "lens":
        cam.lens = rng.choice((1.0, 1e6, 5000.0))
    elif what == "ortho":
        cam.type = "ORTHO"
        cam.ortho_scale = rng.choice((0.001, 1e6))
    elif what == "clip":
        cam.clip_start, cam.clip_end = 100.0, 0.5
    elif what == "dof":
        cam.dof.use_dof = True
        cam.dof.aperture_fstop = 0.1
        cam.dof.focus_distance = rng.choice((0.0, 1e6))
    elif what == "shift":
        cam.shift_x = 10.0
    elif what == "panorama":
        cam.type = "PANO"
    else:
        cam.sensor_width = 1.0
    return f"camera: {what}"


def m_world(bpy: Any, rng: random.Random, tmp: Path) -> str:
    scene = bpy.context.scene
    what = rng.choice(("none", "no nodes", "strength"))
    if what == "none":
        scene.world = None
    elif what == "no nodes":
        world = bpy.data.worlds.new("Bare")
        world.color = (_extreme(rng), 0.1, 0.1)
        scene.world = world
    else:
        bg = next(n for n in scene.world.node_tree.nodes if n.bl_idname == "ShaderNodeBackground")
        bg.inputs["Strength"].default_value = _extreme(rng)
    return f"world: {what}"


def m_material(bpy: Any, rng: random.Random, tmp: Path) -> str:
    ob = _pick(rng, _meshes(bpy))
    what = rng.choice(("empty slot", "no output", "two outputs", "eevee output", "no nodes"))
    if what == "empty slot":
        if not ob.material_slots:
            ob.data.materials.append(None)
        ob.material_slots[0].material = None
        return f"object {ob.name}: empty material slot"
    mat = _pick(rng, [s.material for s in ob.material_slots if s.material is not None])
    nt = mat.node_tree
    outs = [n for n in nt.nodes if n.bl_idname == "ShaderNodeOutputMaterial"]
    if what == "no output":
        for n in outs:
            nt.nodes.remove(n)
    elif what == "two outputs":
        extra = nt.nodes.new("ShaderNodeOutputMaterial")
        nt.links.new(nt.nodes.new("ShaderNodeEmission").outputs[0], extra.inputs["Surface"])
        extra.is_active_output = True
    elif what == "eevee output":
        for n in outs:
            n.target = "EEVEE"
    else:
        nt.nodes.clear()
    return f"material {mat.name}: {what}"


def m_render(bpy: Any, rng: random.Random, tmp: Path) -> str:
    r = bpy.context.scene.render
    what = rng.choice(("percentage", "border", "filter", "aspect"))
    if what == "percentage":
        r.resolution_percentage = 1
    elif what == "border":
        r.use_border, r.use_crop_to_border = True, rng.random() < 0.5
        r.border_min_x = r.border_max_x = 0.5
    elif what == "filter":
        bpy.context.scene.covray.filter_width = rng.choice((0.01, 10.0))
    else:
        r.pixel_aspect_x = 200.0
    return f"render settings: {what}"


def m_delete(bpy: Any, rng: random.Random, tmp: Path) -> str:
    ob = _pick(rng, bpy.context.scene.objects)
    name = ob.name
    bpy.data.objects.remove(ob)
    return f"deleted object {name}"


def m_odd_objects(bpy: Any, rng: random.Random, tmp: Path) -> str:
    scene = bpy.context.scene
    kind = rng.choice(("curves", "pointcloud", "empty collection instance", "empty text", "metaball"))
    if kind == "curves":
        ob = bpy.data.objects.new("Hair", bpy.data.hair_curves.new("Hair"))
    elif kind == "pointcloud":
        ob = bpy.data.objects.new("Points", bpy.data.pointclouds.new("Points"))
    elif kind == "empty collection instance":
        ob = bpy.data.objects.new("Instancer", None)
        ob.instance_type = "COLLECTION"
        ob.instance_collection = bpy.data.collections.new("Nothing")
    elif kind == "empty text":
        ob = bpy.data.objects.new("Blank", bpy.data.curves.new("Blank", "FONT"))
        ob.data.body = ""
    else:
        ob = bpy.data.objects.new("Meta", bpy.data.metaballs.new("Meta"))
        ob.data.elements.new().radius = _extreme(rng)
    scene.collection.objects.link(ob)
    return f"added {kind}"


MUTATIONS = (
    m_socket_value,
    m_socket_value,
    m_remove_node,
    m_remove_link,
    m_random_link,
    m_cycle,
    m_unknown_node,
    m_group,
    m_image,
    m_image,
    m_mesh,
    m_mesh,
    m_transform,
    m_modifier,
    m_light,
    m_camera,
    m_world,
    m_material,
    m_render,
    m_delete,
    m_odd_objects,
)


def run_case(bpy: Any, bside: Any, engine: Any, seed: int, tmp: Path) -> dict[str, Any]:
    """Builds, damages and renders case ``seed``; returns what happened."""
    import numpy as np
    import OpenImageIO as oiio

    rng = random.Random(seed)
    case_dir = tmp / f"case{seed}"
    case_dir.mkdir(parents=True, exist_ok=True)
    _base_scene(bpy, bside, case_dir)
    applied = []
    for _ in range(rng.randint(1, 4)):
        mutate = rng.choice(MUTATIONS)
        try:
            applied.append(mutate(bpy, rng, case_dir))
        except (LookupError, TypeError, ValueError, AttributeError, RuntimeError, StopIteration) as e:
            applied.append(f"{mutate.__name__} not applicable ({type(e).__name__})")
    scene = bpy.context.scene
    scene.covray.integrator = rng.choice(INTEGRATORS)
    path = case_dir / "out.exr"
    bside.output(scene, path, multilayer=False)
    engine.last_reports.clear()
    engine.last_stats.clear()
    errors, _ = bside.render(scene)
    finite = None
    if path.exists():
        img = oiio.ImageInput.open(str(path))
        if img is not None:
            finite = bool(np.isfinite(img.read_image("float")).all())
            img.close()
    reports = list(engine.last_reports)
    failures = judge(reports, errors, bool(engine.last_stats), path.exists(), finite)
    return {"seed": seed, "mutations": applied, "failures": failures, "errors": errors}


def judge(
    reports: list[tuple[str, str]],
    operator_errors: list[str],
    engine_ran: bool,
    wrote: bool,
    finite: bool | None,
) -> list[str]:
    """Why a case fails (empty: it passes). ``reports`` are the engine's (kind, text) messages,
    ``operator_errors`` what the render operator raised, ``engine_ran`` whether covray's engine
    started (Blender refuses some settings itself, "Image too small"), ``wrote`` whether an image
    was written and ``finite`` whether it reads back finite (None: unreadable)."""
    if operator_errors and not engine_ran:
        return []
    failures = [
        f"{kind}: {text}"
        for kind, text in reports
        if "internal error" in text or "InternalError" in text or "panicked" in text
    ]
    error_reports = [text for kind, text in reports if kind == "ERROR"]
    for text in error_reports:
        if not text.startswith("covray: ") or "\n" in text.strip():
            failures.append(f"not a one-line covray error: {text!r}")
    if wrote and finite is None:
        failures.append("the image does not read back")
    elif wrote and not finite:
        failures.append("NaN/Inf pixels in the image")
    elif not wrote and not error_reports:
        failures.append(f"no image and no covray error (operator: {operator_errors})")
    return failures


def worker(seeds: list[int], results: Path) -> None:
    sys.path.insert(0, str(ROOT))
    sys.path.insert(0, str(ROOT / "tests" / "blender"))
    import bpy
    import bside
    from blender_addon import engine

    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            result = run_case(bpy, bside, engine, seed, Path(tmp))
            with results.open("a") as f:
                f.write(json.dumps(result) + "\n")
    bpy.ops.wm.read_factory_settings(use_empty=True)


# -- the driver ---------------------------------------------------------------------------


def _batch(python: str, seeds: list[int], work: Path) -> tuple[dict[int, dict[str, Any]], str]:
    results = work / f"batch{seeds[0]}.jsonl"
    results.unlink(missing_ok=True)
    cmd = [
        python,
        str(Path(__file__).resolve()),
        "--worker",
        ",".join(map(str, seeds)),
        "--results",
        str(results),
    ]
    try:
        proc = subprocess.run(
            cmd, capture_output=True, text=True, timeout=CASE_TIMEOUT * len(seeds), check=False, cwd=ROOT
        )
        tail = f"exit {proc.returncode}: {proc.stderr[-1500:]}"
        if proc.returncode != 0 and proc.returncode < 0:
            tail = f"signal {-proc.returncode}: {proc.stderr[-1500:]}"
    except subprocess.TimeoutExpired:
        tail = f"timed out after {CASE_TIMEOUT * len(seeds):.0f} s"
    done = {}
    if results.exists():
        for line in results.read_text().splitlines():
            r = json.loads(line)
            done[r["seed"]] = r
    return done, tail


def run(python: str, seeds: list[int], out: Path | None = None) -> list[dict[str, Any]]:
    """Runs ``seeds``; returns the failing cases (seed, mutations, failures)."""
    failing = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for start in range(0, len(seeds), BATCH):
            chunk = seeds[start : start + BATCH]
            done, _ = _batch(python, chunk, work)
            for seed in chunk:
                if seed not in done:  # the process died: rerun the case alone to pin it
                    alone, alone_tail = _batch(python, [seed], work)
                    done[seed] = alone.get(seed) or {"seed": seed, "mutations": [], "failures": [alone_tail]}
                if done[seed]["failures"]:
                    failing.append(done[seed])
            print(f"{min(start + BATCH, len(seeds))}/{len(seeds)} cases, {len(failing)} failing", flush=True)
    if out is not None and failing:
        out.mkdir(parents=True, exist_ok=True)
        (out / "failures.json").write_text(json.dumps(failing, indent=1))
    return failing


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=1000)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument(
        "--python", default=os.environ.get("BLENDER_PYTHON", str(ROOT / ".venv-blender/bin/python"))
    )
    ap.add_argument("--out", type=Path, help="write the failing cases here as failures.json")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("--results", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker([int(s) for s in args.worker.split(",")], args.results)
        return
    failing = run(args.python, list(range(args.first_seed, args.first_seed + args.cases)), args.out)
    for case in failing:
        print(f"seed {case['seed']}: {case['mutations']}\n  " + "\n  ".join(case["failures"]))
    print(f"{args.cases} cases, {len(failing)} failed")
    sys.exit(1 if failing else 0)


if __name__ == "__main__":
    main()
