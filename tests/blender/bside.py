"""The Blender side of the tests: scene builders and one function per check, run inside
headless Blender by ``_bootstrap.py``. Each check function takes the output folder (and
keyword arguments) and returns a JSON-able dict for the pytest side to assert on.
"""

import math
import threading
import time
from pathlib import Path
from typing import Any

import blender_addon
import bpy
import numpy as np
from blender_addon import engine as covray_engine
from mathutils import Vector

# -- scene building ---------------------------------------------------------------------


def fresh_scene() -> None:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if not hasattr(bpy.types.Scene, "covray"):
        blender_addon.register()


def new_material(name: str) -> tuple[Any, Any, Any]:
    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:  # Blender < 5 needs use_nodes
        mat.use_nodes = True
    nt = mat.node_tree
    for n in list(nt.nodes):
        if n.bl_idname != "ShaderNodeOutputMaterial":
            nt.nodes.remove(n)
    out = next(n for n in nt.nodes if n.bl_idname == "ShaderNodeOutputMaterial")
    return mat, nt, out


def make_mesh(name: str, verts: Any, faces: Any, uvs: Any = None, mat: Any = None, link: bool = True) -> Any:
    """An object from vertices, faces and per-vertex uvs (Blender convention, v=0 at the bottom)."""
    me = bpy.data.meshes.new(name)
    me.from_pydata([tuple(v) for v in verts], [], [tuple(f) for f in faces])
    me.update()
    if uvs is not None:
        layer = me.uv_layers.new(name="UVMap")
        lv = np.array([lp.vertex_index for lp in me.loops])
        layer.uv.foreach_set("vector", np.asarray(uvs, dtype=np.float32)[lv].ravel())
    if mat is not None:
        me.materials.append(mat)
    ob = bpy.data.objects.new(name, me)
    if link:
        bpy.context.scene.collection.objects.link(ob)
    return ob


def quad(name: str, size: float = 2.0, mat: Any = None, z: float = 0.0) -> Any:
    h = size / 2
    verts = [(-h, -h, z), (h, -h, z), (h, h, z), (-h, h, z)]
    return make_mesh(name, verts, [(0, 1, 2, 3)], [(0, 0), (1, 0), (1, 1), (0, 1)], mat)


def image_from_rows(name: str, rows: Any, float_buffer: bool = False, colorspace: str | None = None) -> Any:
    """A generated image from an (H, W, 3|4) array whose row 0 is the TOP of the image."""
    rows = np.asarray(rows, dtype=np.float32)
    h, w = rows.shape[:2]
    rgba = np.ones((h, w, 4), np.float32)
    rgba[..., : rows.shape[2]] = rows
    img = bpy.data.images.new(name, w, h, alpha=True, float_buffer=float_buffer)
    if colorspace:
        img.colorspace_settings.name = colorspace
    img.pixels.foreach_set(rgba[::-1].ravel())  # Blender stores the bottom row first
    img.pack()
    return img


def camera(location: Any, target: Any, fov_deg: float, name: str = "Camera", fit: str = "HORIZONTAL") -> Any:
    cd = bpy.data.cameras.new(name)
    cd.sensor_fit = fit
    cd.lens_unit = "FOV"
    cd.angle = math.radians(fov_deg)
    cd.clip_start, cd.clip_end = 0.01, 100.0
    cam = bpy.data.objects.new(name, cd)
    bpy.context.scene.collection.objects.link(cam)
    o, t = Vector(location), Vector(target)
    cam.location = o
    cam.rotation_mode = "QUATERNION"
    cam.rotation_quaternion = (t - o).to_track_quat("-Z", "Y")
    bpy.context.scene.camera = cam
    return cam


def world_color(rgb: Any, strength: float = 1.0) -> Any:
    w = bpy.data.worlds.new("World")
    if w.node_tree is None:
        w.use_nodes = True
    bg = next(n for n in w.node_tree.nodes if n.bl_idname == "ShaderNodeBackground")
    bg.inputs["Color"].default_value = (*rgb, 1.0)
    bg.inputs["Strength"].default_value = strength
    bpy.context.scene.world = w
    return w


def area_light(
    location: Any, size: float, energy: float, size_y: float | None = None, rot: Any = (0, 0, 0)
) -> Any:
    L = bpy.data.lights.new("Area", "AREA")
    L.energy = energy
    L.size = size
    if size_y is not None:
        L.shape = "RECTANGLE"
        L.size_y = size_y
    ob = bpy.data.objects.new("Area", L)
    ob.location = location
    ob.rotation_euler = rot
    bpy.context.scene.collection.objects.link(ob)
    return ob


def output(scene: Any, path: Path, multilayer: bool) -> None:
    ims = scene.render.image_settings
    if hasattr(ims, "media_type"):
        ims.media_type = "MULTI_LAYER_IMAGE" if multilayer else "IMAGE"
    ims.file_format = "OPEN_EXR_MULTILAYER" if multilayer else "OPEN_EXR"
    ims.color_depth = "32"
    ims.exr_codec = "ZIP"
    if not multilayer:
        ims.color_mode = "RGBA"
    scene.render.filepath = str(path)
    scene.render.use_file_extension = False


def startup_file(res: tuple[int, int]) -> Any:
    """Blender's factory startup file (cube, light, camera) with covray registered, at ``res``."""
    bpy.ops.wm.read_factory_settings(use_empty=False)
    if not hasattr(bpy.types.Scene, "covray"):
        blender_addon.register()
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = res
    scene.render.resolution_percentage = 100
    return scene


def covray_setup(scene: Any, res: tuple[int, int], spp: int) -> None:
    scene.render.engine = "COVRAY"
    scene.render.resolution_x, scene.render.resolution_y = res
    scene.render.resolution_percentage = 100
    scene.covray.samples = spp


def render(scene: Any) -> tuple[list[str], float]:
    """Renders and writes the still; returns the error text (if the operator raised) and time."""
    t = time.perf_counter()
    try:
        bpy.ops.render.render(write_still=True)
        errors = []
    except RuntimeError as e:
        errors = [str(e)]
    return errors, time.perf_counter() - t


def render_seeds(scene: Any, out: Path, stem: str, spp: int) -> tuple[list[str], list[str]]:
    """Renders seeds 0 and 1 with the scene's engine at ``spp`` (Cycles' and covray's seed
    alike) to ``out/<stem>_<seed>.exr``; returns the paths and the errors (empty when fine)."""
    paths = []
    for seed in (0, 1):
        scene.cycles.samples, scene.cycles.seed = spp, seed
        scene.covray.seed = seed
        path = out / f"{stem}_{seed}.exr"
        output(scene, path, multilayer=False)
        errors, _ = render(scene)
        if errors:
            return paths, errors
        paths.append(str(path))
    return paths, []


def comparable(scene: Any, bounces: int, spp: int, filter_textures: bool = False) -> None:
    """Cycles unbiased (``_cycles_settings``) and covray alike: ``bounces``, ``spp``, a 1-pixel
    box filter, two threads, textures point-sampled unless ``filter_textures``."""
    _cycles_settings(scene, bounces)
    scene.cycles.samples = spp
    s = scene.covray
    s.samples, s.max_bounces, s.pixel_filter, s.filter_width = spp, bounces, "BOX", 1.0
    s.filter_textures, s.threads = filter_textures, 2


def render_both(scene: Any, out: Path, stem: str, spp: int) -> tuple[dict[str, list[str]], list[str]]:
    """Cycles then covray, two seeds each (``render_seeds``) to ``out/<stem>_<engine>_<seed>.exr``:
    the files by engine (``cycles``, ``covray``) and the errors (empty when fine)."""
    files: dict[str, list[str]] = {}
    for engine in ("CYCLES", "COVRAY"):
        scene.render.engine = engine
        files[engine.lower()], errors = render_seeds(scene, out, f"{stem}_{engine.lower()}", spp)
        if errors:
            return files, errors
    return files, []


def textured_plane_material(name: str = "Checker", checks: int = 8, interpolation: str = "Closest") -> Any:
    mat, nt, out = new_material(name)
    ij = np.indices((checks, checks)).sum(0) % 2
    rows = np.where(ij[..., None] == 1, [0.8, 0.7, 0.2], [0.1, 0.3, 0.6]).astype(np.float32)
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = image_from_rows(f"{name}.png", rows)
    tex.interpolation = interpolation
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    nt.links.new(tex.outputs["Color"], d.inputs["Color"])
    nt.links.new(d.outputs[0], out.inputs["Surface"])
    return mat


def metal_material(name: str = "Metal", color: Any = (0.9, 0.6, 0.3), roughness: float = 0.35) -> Any:
    mat, nt, out = new_material(name)
    p = nt.nodes.new("ShaderNodeBsdfPrincipled")
    p.distribution = "GGX"
    p.inputs["Base Color"].default_value = (*color, 1.0)
    p.inputs["Metallic"].default_value = 1.0
    p.inputs["Roughness"].default_value = roughness
    nt.links.new(p.outputs[0], out.inputs["Surface"])
    return mat


def uv_sphere(name: str, radius: float, location: Any, mat: Any) -> Any:
    bpy.ops.mesh.primitive_uv_sphere_add(radius=radius, location=location, segments=48, ring_count=24)
    ob = bpy.context.active_object
    ob.name = name
    bpy.ops.object.shade_smooth()
    ob.data.materials.append(mat)
    return ob


def demo_scene(res: tuple[int, int] = (48, 36), spp: int = 16, interpolation: str = "Closest") -> Any:
    """A textured diffuse floor, a rough metal sphere, an area light and a grey world."""
    scene = bpy.context.scene
    covray_setup(scene, res, spp)
    quad("Floor", 6.0, textured_plane_material(interpolation=interpolation))
    uv_sphere("Ball", 0.8, (0, 0, 0.8), metal_material())
    area_light((1.0, -1.0, 4.0), 1.5, 300.0)
    world_color((0.2, 0.25, 0.3))
    camera((0, -5.5, 2.5), (0, 0, 0.6), 45.0)
    return scene


# -- checks: engine ---------------------------------------------------------------------


def engine_registration(out: Path) -> dict[str, Any]:
    scene = bpy.context.scene
    engines = _engines()
    scene.render.engine = "COVRAY"
    res: dict[str, Any] = {
        "engines": engines,
        "selected": scene.render.engine,
        "label": covray_engine.CovrayRenderEngine.bl_label,
        "postprocess": covray_engine.CovrayRenderEngine.bl_use_postprocess,
        "custom_nodes": covray_engine.CovrayRenderEngine.bl_use_shading_nodes_custom,
        "settings": {
            k: getattr(scene.covray, k)
            for k in ("integrator", "samples", "max_bounces", "seed", "threads", "filter_textures")
        },
        "integrators": [e.identifier for e in scene.covray.bl_rna.properties["integrator"].enum_items],
        "panels": sorted(
            name
            for name in dir(bpy.types)
            if name.startswith("COVRAY_") and name.endswith(tuple("abcdefghijklmnopqrstuvwxyz"))
        ),
        "output_panel_compat": "COVRAY" in bpy.types.RENDER_PT_format.COMPAT_ENGINES,
        "material_panel_compat": "COVRAY" in bpy.types.EEVEE_MATERIAL_PT_surface.COMPAT_ENGINES,
    }
    blender_addon.unregister()
    res["after_unregister"] = {
        "has_settings": hasattr(bpy.types.Scene, "covray"),
        "engines": _engines(),
        "can_select": _can_select("COVRAY"),
        "output_panel_compat": "COVRAY" in bpy.types.RENDER_PT_format.COMPAT_ENGINES,
    }
    blender_addon.register()
    scene.render.engine = "COVRAY"
    res["reregistered"] = scene.render.engine == "COVRAY" and hasattr(scene, "covray")
    return res


def _engines() -> list[str]:
    return [
        c.bl_idname
        for c in bpy.types.RenderEngine.__subclasses__()
        if getattr(c, "is_registered", False) and hasattr(c, "bl_idname")
    ]


def _can_select(name: str) -> bool:
    scene = bpy.context.scene
    try:
        scene.render.engine = name
    except TypeError:
        return False
    return scene.render.engine == name


def render_passes(out: Path, integrator: str = "cpt") -> dict[str, Any]:
    # Linear interpolation exports an EWA texture: lookups read the footprint, so cpt runs.
    scene = demo_scene(spp=16, interpolation="Linear")
    scene.covray.integrator = integrator
    vl = scene.view_layers[0]
    vl.use_pass_z = True
    vl.use_pass_normal = True
    s = scene.covray
    s.use_pass_denoising = True
    for name in ("footprint0", "footprint1", "footprint_texels", "filtered_depth"):
        setattr(s, f"use_pass_{name}", True)
    path = out / "passes.exr"
    output(scene, path, multilayer=True)
    reports = _capture_reports()
    errors, seconds = render(scene)
    # The compositor's Render Layers node shows the registered passes.
    node_outputs = _render_layer_outputs(scene)
    return {
        "path": str(path),
        "errors": errors,
        "seconds": seconds,
        "reports": reports,
        "node_outputs": node_outputs,
    }


def _render_layer_outputs(scene: Any) -> list[str]:
    """The outputs of a Render Layers compositor node for this scene (Blender 5 node groups)."""
    try:
        tree = bpy.data.node_groups.new("Compositor", "CompositorNodeTree")
        node = tree.nodes.new("CompositorNodeRLayers")
        node.scene = scene
        return [o.name for o in node.outputs if o.enabled]
    except (RuntimeError, TypeError, AttributeError) as e:
        return [f"unavailable: {e}"]


def _capture_reports() -> list[tuple[str, str]]:
    """The engine's messages of the last render (the list fills during the render)."""
    return covray_engine.last_reports


def progress(out: Path) -> dict[str, Any]:
    scene = demo_scene(res=(64, 48), spp=96)
    fractions: list[float] = []
    batches: list[int] = []
    orig_progressive = covray_engine.render_progressive

    def progressive(*args: Any, **kw: Any) -> Any:
        on_progress, on_batch = kw["on_progress"], kw["on_batch"]

        def prog(p: Any) -> None:
            fractions.append(p.fraction)
            on_progress(p)

        def batch(acc: Any, p: Any) -> None:
            batches.append(acc.samples)
            on_batch(acc, p)

        kw.update(on_progress=prog, on_batch=batch, batch_seconds=0.25)
        return orig_progressive(*args, **kw)

    covray_engine.render_progressive = progressive
    output(scene, out / "progress.exr", multilayer=False)
    try:
        errors, seconds = render(scene)
    finally:
        covray_engine.render_progressive = orig_progressive
    stats = list(covray_engine.last_stats)
    return {"fractions": fractions, "batches": batches, "stats": stats, "errors": errors, "seconds": seconds}


def progressive_one_shot(out: Path) -> dict[str, Any]:
    """F12 in many short batches against one covray render of the same exported scene and seed:
    the batches are ranges of one frame's samples, so the two should agree to rounding."""
    from blender_addon.export import export_scene
    from blender_addon.export.color import ColorConverter

    import covray

    scene = demo_scene(res=(64, 48), spp=40, interpolation="Linear")  # EWA: footprints matter
    scene.covray.integrator = "cpt"
    scene.covray.seed = 5
    batches: list[int] = []
    orig_progressive = covray_engine.render_progressive

    def progressive(*args: Any, **kw: Any) -> Any:
        on_batch = kw["on_batch"]

        def batch(acc: Any, p: Any) -> None:
            batches.append(acc.samples)
            on_batch(acc, p)

        kw.update(on_batch=batch, batch_seconds=0.02)
        return orig_progressive(*args, **kw)

    covray_engine.render_progressive = progressive
    path = out / "progressive.exr"
    output(scene, path, multilayer=False)
    try:
        errors, _ = render(scene)
    finally:
        covray_engine.render_progressive = orig_progressive
    exported = export_scene(bpy.context.evaluated_depsgraph_get(), scene.covray)
    seed = int(exported.desc["sampler"]["seed"])
    one = covray.render(covray.Scene.from_dict(exported.desc), spp=40, seed=seed)
    beauty = ColorConverter().to_working(one.layers["beauty"].copy())
    np.save(out / "one_shot.npy", beauty)
    return {"errors": errors, "batches": batches, "f12": str(path), "one_shot": str(out / "one_shot.npy")}


def cancel(out: Path, after: float = 1.0) -> dict[str, Any]:
    scene = demo_scene(res=(64, 48), spp=200000)
    state: dict[str, float] = {}

    def stop() -> None:  # what Esc does, from another thread (test_break is False headless)
        state["cancelled_at"] = time.perf_counter()
        covray_engine.request_stop()

    timer = threading.Timer(after, stop)
    output(scene, out / "cancel.exr", multilayer=False)
    timer.start()
    errors, seconds = render(scene)
    returned = time.perf_counter()
    timer.cancel()
    res: dict[str, Any] = {
        "errors": errors,
        "render_seconds": seconds,
        "cancel_to_return": returned - state.get("cancelled_at", returned),
        "cancel_written": (out / "cancel.exr").exists(),
    }
    # Blender is still usable: edit the scene and render it again.
    bpy.ops.mesh.primitive_cube_add(size=0.5, location=(1.5, 0, 0.25))
    scene.covray.samples = 4
    output(scene, out / "after.exr", multilayer=False)
    errors2, seconds2 = render(scene)
    res.update(after_errors=errors2, after_seconds=seconds2, after_written=(out / "after.exr").exists())
    return res


def errors(out: Path) -> dict[str, Any]:
    res: dict[str, Any] = {}
    scene = demo_scene(spp=2)
    output(scene, out / "e.exr", multilayer=False)
    scene.covray.integrator = "cbdpt"
    res["integrator"] = render(scene)[0]
    scene.covray.integrator = "pt"
    # An unreadable texture.
    mat, nt, out_node = new_material("Broken")
    tex = nt.nodes.new("ShaderNodeTexImage")
    img = bpy.data.images.new("missing", 4, 4)
    img.source = "FILE"
    img.filepath = "/nonexistent/covray_missing.png"
    tex.image = img
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    nt.links.new(tex.outputs["Color"], d.inputs["Color"])
    nt.links.new(d.outputs[0], out_node.inputs["Surface"])
    broken = quad("BrokenQuad", 1.0, mat, z=0.01)
    res["texture"] = render(scene)[0]
    bpy.data.objects.remove(broken)
    return res


# -- checks: export ---------------------------------------------------------------------


def _export() -> Any:
    from blender_addon.export import export_scene

    depsgraph = bpy.context.evaluated_depsgraph_get()
    return export_scene(depsgraph, bpy.context.scene.covray)


def _cube_mesh(name: str, mat: Any = None) -> Any:
    verts = [(x, y, z) for z in (-0.5, 0.5) for y in (-0.5, 0.5) for x in (-0.5, 0.5)]
    faces = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    ob = make_mesh(name, verts, faces, mat=mat, link=False)
    return ob


def instancing(out: Path) -> dict[str, Any]:
    scene = bpy.context.scene
    covray_setup(scene, (16, 16), 1)
    camera((0, -10, 3), (0, 0, 0), 40.0)
    src_col = bpy.data.collections.new("Src")  # not linked to the scene: only instanced
    a = _cube_mesh("A")
    src_col.objects.link(a)
    for k in range(3):  # collection instances
        e = bpy.data.objects.new(f"Empty{k}", None)
        e.instance_type = "COLLECTION"
        e.instance_collection = src_col
        e.location = (2.0 * k, 0.0, 0.0)
        scene.collection.objects.link(e)
    b = bpy.data.objects.new("B", a.data)  # a linked duplicate
    b.location = (0.0, 3.0, 0.0)
    b.rotation_euler = (0.3, 0.2, 0.1)
    b.scale = (1.0, 2.0, 0.5)
    scene.collection.objects.link(b)
    # Geometry Nodes: 4 instances of A on the points of a line.
    holder = make_mesh("Scatter", [(0, 0, 0)], [], link=True)
    mod = holder.modifiers.new("GN", "NODES")
    tree = bpy.data.node_groups.new("Scatter", "GeometryNodeTree")
    tree.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    line = tree.nodes.new("GeometryNodeMeshLine")
    line.inputs["Count"].default_value = 4
    line.inputs["Offset"].default_value = (0.0, 0.0, 1.5)
    info = tree.nodes.new("GeometryNodeObjectInfo")
    info.inputs["Object"].default_value = a
    iop = tree.nodes.new("GeometryNodeInstanceOnPoints")
    gout = tree.nodes.new("NodeGroupOutput")
    tree.links.new(line.outputs["Mesh"], iop.inputs["Points"])
    tree.links.new(info.outputs["Geometry"], iop.inputs["Instance"])
    tree.links.new(iop.outputs["Instances"], gout.inputs[0])
    mod.node_group = tree
    holder.location = (-3.0, 0.0, 0.0)
    r = _export()
    desc = r.desc
    return {
        "instances": [
            {"name": i["name"], "mesh": i["mesh"], "m": i["world_from_object"]} for i in desc["instances"]
        ],
        "meshes": [m["name"] for m in desc["meshes"]],
        "b_matrix": [v for row in b.matrix_world for v in row],
        "report": r.report.summary(),
    }


def uv_orientation(out: Path) -> dict[str, Any]:
    """A 2x2 texture (red top-left, green top-right, blue bottom-left, white bottom-right) on a
    plane that fills a camera looking down at it (+Y up in the image)."""
    scene = bpy.context.scene
    covray_setup(scene, (32, 32), 4)
    scene.covray.max_bounces = 0
    mat, nt, out_node = new_material("Orient")
    tex = nt.nodes.new("ShaderNodeTexImage")
    rows = [[[1, 0, 0], [0, 1, 0]], [[0, 0, 1], [1, 1, 1]]]
    tex.image = image_from_rows("orient", rows, float_buffer=True)
    tex.interpolation = "Closest"
    em = nt.nodes.new("ShaderNodeEmission")
    nt.links.new(tex.outputs["Color"], em.inputs["Color"])
    nt.links.new(em.outputs[0], out_node.inputs["Surface"])
    plane = quad("Plane", 2.0, mat)
    d = 4.0
    cam = camera((0, 0, d), (0, 0, 0), math.degrees(2 * math.atan(1.0 / d)))
    cam.rotation_mode = "XYZ"
    cam.rotation_euler = (0, 0, 0)  # looks down -Z with +Y up
    exp = _export()
    mesh = exp.desc["meshes"][0]
    output(scene, out / "orient.exr", multilayer=False)
    errors, _ = render(scene)
    me = plane.data
    uv = np.empty(len(me.loops) * 2, np.float32)
    me.uv_layers.active.uv.foreach_get("vector", uv)
    return {
        "errors": errors,
        "path": str(out / "orient.exr"),
        "blender_uvs": sorted(map(tuple, uv.reshape(-1, 2).round(4).tolist())),
        "exported_uvs": sorted(map(tuple, np.asarray(mesh["uvs"]).reshape(-1, 2).round(4).tolist())),
        "texels_top_row": np.asarray(exp.desc["textures"][0]["source"]["inline"]["data"])[0].tolist(),
    }


def _normal_map_material(name: str) -> Any:
    mat, nt, out = new_material(name)
    p = nt.nodes.new("ShaderNodeBsdfPrincipled")
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = image_from_rows(f"{name}_n", np.full((4, 4, 3), (0.5, 0.5, 1.0)), colorspace="Non-Color")
    nm = nt.nodes.new("ShaderNodeNormalMap")
    nt.links.new(tex.outputs["Color"], nm.inputs["Color"])
    nt.links.new(nm.outputs["Normal"], p.inputs["Normal"])
    nt.links.new(p.outputs[0], out.inputs["Surface"])
    return mat


def tangent_frame(out: Path) -> dict[str, Any]:
    """Tangents of a normal-mapped plane with plain, mirrored (u -> 1-u) and rotated uvs."""
    scene = bpy.context.scene
    covray_setup(scene, (8, 8), 1)
    camera((0, -6, 3), (0, 0, 0), 40.0)
    mat = _normal_map_material("NM")
    h = 1.0
    verts = [(-h, -h, 0), (h, -h, 0), (h, h, 0), (-h, h, 0)]
    base = [(0, 0), (1, 0), (1, 1), (0, 1)]
    variants = {
        "plain": base,
        "mirrored": [(1 - u, v) for u, v in base],
        "rotated": [(v, 1 - u) for u, v in base],  # u grows along -y... see pytest side
    }
    for k, (name, uvs) in enumerate(variants.items()):
        ob = make_mesh(name, verts, [(0, 1, 2, 3)], uvs, mat)
        ob.location = (3.0 * k, 0, 0)
    plain_no_nm = make_mesh("no_normal_map", verts, [(0, 1, 2, 3)], base, metal_material())
    plain_no_nm.location = (0, 4, 0)
    exp = _export()
    meshes = {m["name"]: m for m in exp.desc["meshes"]}
    res: dict[str, Any] = {"report": exp.report.summary()}
    for inst in exp.desc["instances"]:
        m = meshes[inst["mesh"]]
        res[inst["name"]] = {
            "positions": np.asarray(m["positions"]).reshape(-1, 3).tolist(),
            "uvs": np.asarray(m["uvs"]).reshape(-1, 2).tolist(),
            "normals": None if m.get("normals") is None else np.asarray(m["normals"]).reshape(-1, 3).tolist(),
            "tangents": None
            if m.get("tangents") is None
            else np.asarray(m["tangents"]).reshape(-1, 4).tolist(),
        }
    return res


def color_spaces(out: Path) -> dict[str, Any]:
    scene = bpy.context.scene
    covray_setup(scene, (8, 8), 1)
    camera((0, -6, 3), (0, 0, 0), 40.0)
    grad = np.linspace(0.0, 1.0, 4)[:, None, None] * np.ones((4, 2, 3))  # rows grow downwards
    kinds = {
        "byte_srgb": {"float_buffer": False, "colorspace": None},
        "byte_noncolor": {"float_buffer": False, "colorspace": "Non-Color"},
        "byte_linear": {"float_buffer": False, "colorspace": "Linear Rec.709"},
        "float": {"float_buffer": True, "colorspace": None},
    }
    for k, (name, kw) in enumerate(kinds.items()):
        mat, nt, o = new_material(name)
        tex = nt.nodes.new("ShaderNodeTexImage")
        tex.image = image_from_rows(name, grad, **kw)
        d = nt.nodes.new("ShaderNodeBsdfDiffuse")
        nt.links.new(tex.outputs["Color"], d.inputs["Color"])
        nt.links.new(d.outputs[0], o.inputs["Surface"])
        quad(f"q_{name}", 1.0, mat).location = (1.5 * k, 0, 0)
    exp = _export()
    res = {}
    for t in exp.desc["textures"]:
        data = np.asarray(t["source"]["inline"]["data"])
        res[t["name"]] = {
            "color_space": t["color_space"],
            "filter": t["filter"],
            "first_column": data[:, 0, 0].tolist(),
            "channels": t["source"]["inline"]["channels"],
        }
    return res


def unsupported_report(out: Path) -> dict[str, Any]:
    scene = demo_scene(res=(24, 18), spp=4)
    mat, nt, o = new_material("Fancy")
    p = nt.nodes.new("ShaderNodeBsdfPrincipled")
    p.inputs["Base Color"].default_value = (0.2, 0.6, 0.3, 1.0)
    p.inputs["Sheen Weight"].default_value = 0.5
    p.inputs["Coat Weight"].default_value = 0.3
    magic = nt.nodes.new("ShaderNodeTexMagic")
    nt.links.new(magic.outputs["Color"], p.inputs["Base Color"])
    bump = nt.nodes.new("ShaderNodeBump")
    nt.links.new(magic.outputs["Fac"], bump.inputs["Height"])  # a height the graph cannot compute
    nt.links.new(bump.outputs["Normal"], p.inputs["Normal"])
    disp = nt.nodes.new("ShaderNodeDisplacement")
    nt.links.new(disp.outputs[0], o.inputs["Displacement"])
    nt.links.new(p.outputs[0], o.inputs["Surface"])
    toon_mat, tnt, to = new_material("Toony")
    toon = tnt.nodes.new("ShaderNodeBsdfToon")
    tnt.links.new(toon.outputs[0], to.inputs["Surface"])
    nm = _normal_map_material("Bumpy")
    quad("FancyQuad", 1.0, mat, z=0.02).location = (-1.5, 0, 0)
    quad("ToonQuad", 1.0, toon_mat, z=0.02).location = (1.5, 0, 0)
    quad("NormalMapQuad", 1.0, nm, z=0.02).location = (0, -1.5, 0)
    exp = _export()
    mats = {m["name"]: m for m in exp.desc["materials"]}
    output(scene, out / "unsupported.exr", multilayer=False)
    errors, _ = render(scene)
    return {
        "summary": exp.report.summary(),
        "fancy": mats["Fancy"],
        "toony": mats["Toony"],
        "engine_reports": list(covray_engine.last_reports),
        "errors": errors,
    }


def lights_and_camera(out: Path) -> dict[str, Any]:
    scene = bpy.context.scene
    covray_setup(scene, (40, 30), 1)
    cam = camera((0, -6, 3), (0, 0, 0), 50.0, fit="AUTO")
    cam.data.shift_x, cam.data.shift_y = 0.1, -0.05
    cam.data.dof.use_dof = True
    cam.data.dof.focus_distance = 5.0
    cam.data.dof.aperture_fstop = 2.0
    cam.data.lens_unit = "MILLIMETERS"
    cam.data.lens = 35.0
    area_light((0, 0, 3), 0.5, 100.0, size_y=0.25)
    pl = bpy.data.lights.new("P", "POINT")
    pl.energy, pl.shadow_soft_size, pl.color = 100.0, 0.0, (1.0, 0.5, 0.25)
    po = bpy.data.objects.new("P", pl)
    po.location = (1, 2, 3)
    scene.collection.objects.link(po)
    sun = bpy.data.lights.new("S", "SUN")
    sun.energy, sun.angle = 3.0, 0.0
    so = bpy.data.objects.new("S", sun)
    so.rotation_euler = (0.5, 0, 0)
    scene.collection.objects.link(so)
    sp = bpy.data.lights.new("Sp", "SPOT")
    sp.energy, sp.shadow_soft_size, sp.spot_size, sp.spot_blend = 50.0, 0.0, math.radians(60), 0.2
    spo = bpy.data.objects.new("Sp", sp)
    spo.location = (0, 0, 4)
    scene.collection.objects.link(spo)
    world_color((0.1, 0.2, 0.3), 2.0)
    scene.render.use_border = True
    scene.render.border_min_x, scene.render.border_max_x = 0.25, 0.75
    scene.render.border_min_y, scene.render.border_max_y = 0.0, 0.5
    scene.render.use_crop_to_border = True
    exp = _export()
    d = exp.desc
    area_mat = next(m for m in d["materials"] if m["name"].startswith("light:"))
    area_mesh = next(m for m in d["meshes"] if m["name"].startswith("light:"))
    output(scene, out / "crop.exr", multilayer=False)
    errors, _ = render(scene)
    return {
        "camera": d["camera"],
        "film": d["film"],
        "lights": d["lights"],
        "world": d["world"],
        "area_material": area_mat,
        "area_positions": np.asarray(area_mesh["positions"]).tolist(),
        "area_indices": np.asarray(area_mesh["indices"]).tolist(),
        "cam_matrix": [v for row in cam.matrix_world for v in row],
        "sun_matrix": [v for row in so.matrix_world for v in row],
        "errors": errors,
        "crop_path": str(out / "crop.exr"),
    }


# -- checks: against Cycles ---------------------------------------------------------------


def _diffuse(grey: float) -> Any:
    mat, nt, out = new_material("Grey")
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    d.inputs["Color"].default_value = (grey, grey, grey, 1.0)
    nt.links.new(d.outputs[0], out.inputs["Surface"])
    return mat


def _cycles_settings(scene: Any, bounces: int) -> None:
    """Cycles set up to be unbiased and comparable (Cycles' defaults blur
    glossy paths, clamp indirect light and use a wider filter)."""
    c = scene.cycles
    c.device = "CPU"
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.max_bounces = c.diffuse_bounces = c.glossy_bounces = c.transmission_bounces = bounces
    c.volume_bounces = 0
    c.caustics_reflective = c.caustics_refractive = True
    c.blur_glossy = 0.0
    c.sample_clamp_direct = c.sample_clamp_indirect = 0.0
    c.light_sampling_threshold = 0.0
    c.pixel_filter_type = "BOX"
    c.filter_width = 1.0
    c.use_animated_seed = False
    scene.render.threads_mode = "FIXED"
    scene.render.threads = 2


def cycles_compare(
    out: Path,
    spp: int = 256,
    res: tuple[int, int] = (48, 36),
    bounces: int = 4,
    light: float = 400.0,
    world: float = 1.0,
    textured: bool = True,
    sphere: bool = True,
    light_tilt_deg: float = 25.0,
    light_size: float = 0.5,
    ortho_scale: float = 0.0,
    uv_rotation_deg: float = 0.0,
) -> dict[str, Any]:
    """The same small scene rendered by Cycles and covray, two seeds each (for the noise);
    through an orthographic camera of that Orthographic Scale (shifted) when ``ortho_scale``;
    the floor's texture through a Mapping rotated by ``uv_rotation_deg`` about z."""
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = res
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    floor_mat = textured_plane_material(checks=8, interpolation="Closest") if textured else _diffuse(0.8)
    if uv_rotation_deg:
        nt = floor_mat.node_tree
        tex = next(n for n in nt.nodes if n.bl_idname == "ShaderNodeTexImage")
        mapping, coords = nt.nodes.new("ShaderNodeMapping"), nt.nodes.new("ShaderNodeTexCoord")
        mapping.inputs["Rotation"].default_value = (0.0, 0.0, math.radians(uv_rotation_deg))
        nt.links.new(coords.outputs["UV"], mapping.inputs["Vector"])
        nt.links.new(mapping.outputs["Vector"], tex.inputs["Vector"])
    floor = quad("Floor", 8.0, floor_mat)
    floor.data.uv_layers.active.uv.foreach_set(
        "vector", (np.array([(0, 0), (1, 0), (1, 1), (0, 1)], np.float32) * 2.0).ravel()
    )  # two texture repeats over the floor
    if sphere:
        uv_sphere("Ball", 0.9, (0.3, 0.4, 0.9), metal_material(roughness=0.35))
    area_light(
        (-1.0, -2.5, 4.5), light_size, light, rot=(math.radians(light_tilt_deg), 0, 0)
    )  # above the view
    world_color((0.25, 0.3, 0.4), world)
    cam = camera((0, -6.0, 2.2), (0, 0.5, 0.5), 40.0)
    if ortho_scale > 0.0:
        cam.data.type = "ORTHO"
        cam.data.ortho_scale = ortho_scale
        cam.data.shift_x, cam.data.shift_y = 0.1, -0.05
    _cycles_settings(scene, bounces)
    s = scene.covray
    s.samples, s.max_bounces, s.pixel_filter, s.filter_width = spp, bounces, "BOX", 1.0
    s.filter_textures = False  # Cycles samples textures bilinearly, unfiltered
    s.threads = 2
    files: dict[str, list[str]] = {"cycles": [], "covray": []}
    seconds: dict[str, float] = {}
    for engine in ("CYCLES", "COVRAY"):
        scene.render.engine = engine
        t = time.perf_counter()
        files[engine.lower()], errors = render_seeds(scene, out, engine.lower(), spp)
        if errors:
            return {"errors": errors}
        seconds[engine.lower()] = time.perf_counter() - t
    return {"errors": [], "files": files, "seconds": seconds, "reports": list(covray_engine.last_reports)}


# -- checks: normal maps, displacement, tangents ----------------------------------------


def _tilted_normal_image(name: str, tilt_deg: float, azimuth_deg: float) -> Any:
    """A Non-Color 4x4 normal map of one tangent-space normal tilted by `tilt_deg` toward the
    azimuth (0 = +u, 90 = +v), 8-bit like a file would be."""
    t, a = math.radians(tilt_deg), math.radians(azimuth_deg)
    n = np.array([math.sin(t) * math.cos(a), math.sin(t) * math.sin(a), math.cos(t)])
    texel = np.round((n + 1.0) * 0.5 * 255.0) / 255.0
    return image_from_rows(name, np.tile(texel, (4, 4, 1)), colorspace="Non-Color")


def _mapped_material(
    name: str, image: Any, strength: float = 1.0, metal: bool = True, roughness: float = 0.35
) -> Any:
    mat, nt, out = new_material(name)
    p = nt.nodes.new("ShaderNodeBsdfPrincipled")
    p.inputs["Base Color"].default_value = (0.9, 0.9, 0.9, 1.0)
    p.inputs["Metallic"].default_value = 1.0 if metal else 0.0
    p.inputs["Roughness"].default_value = roughness
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = image
    nm = nt.nodes.new("ShaderNodeNormalMap")
    nm.inputs["Strength"].default_value = strength
    nt.links.new(tex.outputs["Color"], nm.inputs["Color"])
    nt.links.new(nm.outputs["Normal"], p.inputs["Normal"])
    nt.links.new(p.outputs[0], out.inputs["Surface"])
    return mat


def _sun(rot_y_deg: float, strength: float = 1.0) -> Any:
    L = bpy.data.lights.new("Sun", "SUN")
    L.energy = strength
    L.angle = 0.0
    ob = bpy.data.objects.new("Sun", L)
    ob.rotation_euler = (0.0, math.radians(rot_y_deg), 0.0)
    bpy.context.scene.collection.objects.link(ob)
    return ob


def _top_down(height: float, half_width: float) -> Any:
    cam = camera((0, 0, height), (0, 0, 0), math.degrees(2 * math.atan(half_width / height)))
    cam.rotation_mode = "XYZ"
    cam.rotation_euler = (0, 0, 0)  # looks down -Z with +Y up
    return cam


def _covray_render(desc: dict[str, Any], spp: int, seed: int = 1) -> dict[str, Any]:
    import covray

    r = covray.render(covray.Scene.from_dict(desc), spp=spp, seed=seed)
    return {k: np.asarray(v) for k, v in r.layers.items()}


def surface_maps_export(out: Path) -> dict[str, Any]:
    """A normal-mapped Principled material (strength 0.7), one whose normal image is sRGB, a
    displaced one (method Displacement: image height, midlevel 0.3, scale 0.2) and a Bump."""
    scene = bpy.context.scene
    covray_setup(scene, (8, 8), 1)
    _top_down(4.0, 1.0)
    nm = _mapped_material("NM", _tilted_normal_image("nm_img", 20.0, 0.0), strength=0.7)
    srgb_img = _tilted_normal_image("srgb_img", 20.0, 0.0)
    srgb_img.colorspace_settings.name = "sRGB"
    srgb = _mapped_material("SRGB", srgb_img)
    disp, nt, o = new_material("Disp")
    disp.displacement_method = "DISPLACEMENT"
    d = nt.nodes.new("ShaderNodeDisplacement")
    d.inputs["Midlevel"].default_value = 0.3
    d.inputs["Scale"].default_value = 0.2
    h = nt.nodes.new("ShaderNodeTexImage")
    h.image = image_from_rows("height", np.full((4, 4, 3), 0.8), float_buffer=True, colorspace="Non-Color")
    nt.links.new(h.outputs["Color"], d.inputs["Height"])
    nt.links.new(d.outputs[0], o.inputs["Displacement"])
    diffuse = nt.nodes.new("ShaderNodeBsdfDiffuse")
    nt.links.new(diffuse.outputs[0], o.inputs["Surface"])
    bump_mat, bnt, bo = new_material("Bumpy")
    p = bnt.nodes.new("ShaderNodeBsdfPrincipled")
    bump = bnt.nodes.new("ShaderNodeBump")
    under = bnt.nodes.new("ShaderNodeNormalMap")
    t2 = bnt.nodes.new("ShaderNodeTexImage")
    t2.image = _tilted_normal_image("under_img", 10.0, 90.0)
    bnt.links.new(t2.outputs["Color"], under.inputs["Color"])
    bnt.links.new(under.outputs["Normal"], bump.inputs["Normal"])
    bnt.links.new(bump.outputs["Normal"], p.inputs["Normal"])
    bnt.links.new(p.outputs[0], bo.inputs["Surface"])
    for k, m in enumerate((nm, srgb, disp, bump_mat)):
        quad(f"Q_{m.name}", 1.0, m).location = (1.5 * k, 0, 0)
    plain = quad("Plain", 1.0, metal_material())
    plain.location = (0, 3, 0)
    exp = _export()
    meshes = {m["name"]: m for m in exp.desc["meshes"]}
    textures = {t["name"]: t for t in exp.desc["textures"]}
    mats = {}
    for m in exp.desc["materials"]:
        m = dict(m)
        for key in ("normal_map", "displacement"):
            if key in m:
                tex = textures[m[key]["texture"]]
                m[key] = {**m[key], "tex_filter": tex["filter"], "tex_color_space": tex["color_space"]}
                m[key]["first_texel"] = np.asarray(tex["source"]["inline"]["data"]).reshape(-1)[:3].tolist()
        mats[m["name"]] = m
    tangents = {i["name"]: meshes[i["mesh"]].get("tangents") is not None for i in exp.desc["instances"]}
    import covray

    covray.Scene.from_dict(exp.desc)  # the core accepts what was exported
    return {"materials": mats, "tangents": tangents, "report": exp.report.summary()}


def normal_map_render(out: Path) -> dict[str, Any]:
    """Mean radiance of a metal plane seen from straight above under a sun 30 degrees above the
    +X horizon, flat and with normal maps tilted 25 degrees toward +u (= +X) and -u."""
    scene = bpy.context.scene
    covray_setup(scene, (8, 8), 16)
    _top_down(2.0, 0.2)
    _sun(60.0)  # local -Z turned toward -X: light from +X, 30 degrees up
    world_color((1.0, 1.0, 1.0), 0.001)
    plane = quad("Plane", 20.0, _mapped_material("Flat", _tilted_normal_image("flat", 0.0, 0.0)))
    res: dict[str, Any] = {}
    for label, azimuth, tilt in (("flat", 0.0, 0.0), ("toward", 0.0, 25.0), ("away", 180.0, 25.0)):
        plane.data.materials[0] = _mapped_material(label, _tilted_normal_image(label, tilt, azimuth))
        exp = _export()
        mat = next(m for m in exp.desc["materials"] if m["name"] == label)
        res[label] = {
            "radiance": float(_covray_render(exp.desc, 16)["beauty"][..., :3].mean()),
            "has_normal_map": "normal_map" in mat,
            "has_tangents": exp.desc["meshes"][0].get("tangents") is not None,
        }
    # The same through the render engine (Blender's render pipeline, EXR read back).
    plane.data.materials[0] = _mapped_material("toward_engine", _tilted_normal_image("toward_e", 25.0, 0.0))
    output(scene, out / "toward.exr", multilayer=False)
    errors, _ = render(scene)
    res["engine"] = {"errors": errors, "path": str(out / "toward.exr")}
    return res


def displacement_depth(out: Path) -> dict[str, Any]:
    """A 2 m plane 2 m below a top-down camera, displaced by a constant height: the depth pass
    moves by (height - midlevel) * scale."""
    scene = bpy.context.scene
    covray_setup(scene, (8, 8), 1)
    _top_down(2.0, 0.3)
    world_color((1.0, 1.0, 1.0), 1.0)
    mat, nt, o = new_material("Disp")
    mat.displacement_method = "BOTH"
    d = nt.nodes.new("ShaderNodeDisplacement")
    d.inputs["Midlevel"].default_value = 0.3
    d.inputs["Scale"].default_value = 0.2
    h = nt.nodes.new("ShaderNodeTexImage")
    h.image = image_from_rows("height", np.full((4, 4, 3), 0.8), float_buffer=True, colorspace="Non-Color")
    nt.links.new(h.outputs["Color"], d.inputs["Height"])
    nt.links.new(d.outputs[0], o.inputs["Displacement"])
    diffuse = nt.nodes.new("ShaderNodeBsdfDiffuse")
    nt.links.new(diffuse.outputs[0], o.inputs["Surface"])
    quad("Plane", 2.0, mat)
    exp = _export()
    depth = _covray_render(exp.desc, 1)["depth"]
    mat.displacement_method = "BUMP"
    exp_bump = _export()
    depth_bump = _covray_render(exp_bump.desc, 1)["depth"]
    return {
        "displacement": next(m for m in exp.desc["materials"] if m["name"] == "Disp")["displacement"],
        "depth": float(np.median(depth)),
        "depth_bump": float(np.median(depth_bump)),
        "report": exp.report.summary(),
        "report_bump": exp_bump.report.summary(),
    }


def _mirrored_plane(name: str, mat: Any) -> Any:
    """Two quads side by side; the right one's u runs backwards (a mirrored uv island)."""
    verts = [(-1, -1, 0), (0, -1, 0), (0, 1, 0), (-1, 1, 0), (1, -1, 0), (1, 1, 0)]
    faces = [(0, 1, 2, 3), (1, 4, 5, 2)]
    me = bpy.data.meshes.new(name)
    me.from_pydata(verts, [], faces)
    me.update()
    layer = me.uv_layers.new(name="UVMap")
    corner_uv = {  # per face corner: the left quad u = 0..1, the right quad u = 1..0
        (0, 0): (0, 0), (0, 1): (1, 0), (0, 2): (1, 1), (0, 3): (0, 1),
        (1, 1): (1, 0), (1, 4): (0, 0), (1, 5): (0, 1), (1, 2): (1, 1),
    }  # fmt: skip
    uvs = []
    for poly in me.polygons:
        for li in poly.loop_indices:
            uvs.extend(corner_uv[(poly.index, me.loops[li].vertex_index)])
    layer.uv.foreach_set("vector", np.asarray(uvs, dtype=np.float32))
    me.materials.append(mat)
    ob = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(ob)
    return ob


def _sphere(name: str, mat: Any) -> Any:
    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16, radius=1.0, calc_uvs=True)
    ob = bpy.context.active_object
    ob.name = name
    me = ob.data
    me.polygons.foreach_set("use_smooth", np.ones(len(me.polygons), dtype=bool))
    me.update()
    me.materials.append(mat)
    return ob


def tangent_crosscheck(out: Path, shape: str, spp: int = 16, res: int = 48) -> dict[str, Any]:
    """The same normal-mapped mesh rendered with Blender's exported MikkTSpace tangents and with
    covray's build-time tangents (the `tangents` array removed), two seeds each, plus a control
    with the exported tangents turned 90 degrees about the normal."""
    scene = bpy.context.scene
    covray_setup(scene, (res, res), spp)
    mat = _mapped_material("NM", _tilted_normal_image("tilt", 30.0, 45.0), roughness=0.3)
    if shape == "sphere":
        _sphere("Sphere", mat)
        cam = camera((0.0, -4.0, 1.0), (0, 0, 0), 36.0)
    else:
        _mirrored_plane("Mirrored", mat)
        cam = _top_down(3.0, 1.1)
    del cam
    _sun(50.0, 2.0)
    world_color((0.2, 0.3, 0.5), 1.0)
    exp = _export()
    desc = exp.desc
    mesh = desc["meshes"][0]
    t = np.asarray(mesh["tangents"], dtype=np.float32).reshape(-1, 4)
    n = (
        np.asarray(mesh["normals"], dtype=np.float32).reshape(-1, 3)
        if mesh.get("normals") is not None
        else None
    )

    def with_tangents(tangents: Any) -> dict[str, Any]:
        m = {k: v for k, v in mesh.items() if k != "tangents"}
        if tangents is not None:
            m["tangents"] = tangents
        return {**desc, "meshes": [m]}

    if n is None:
        n = np.tile(np.float32([0, 0, 1]), (len(t), 1))
    turned = t.copy()
    turned[:, :3] = np.cross(n, t[:, :3])  # 90 degrees about the normal
    images = {}
    for label, tangents in (("blender", t), ("covray", None), ("turned", turned)):
        for seed in (1, 2):
            images[f"{label}{seed}"] = _covray_render(with_tangents(tangents), spp, seed)["beauty"][..., :3]
    np.savez(out / "crosscheck.npz", **images)
    mirrored_w = sorted(set(np.round(t[:, 3]).tolist()))
    return {"path": str(out / "crosscheck.npz"), "w_signs": mirrored_w, "vertices": len(t)}


# -- checks: lights with an extent and ray visibility --------------------------------------


def _light(
    kind: str, name: str, energy: float, location: Any = (0, 0, 0), rot: Any = (0, 0, 0), **props: Any
) -> Any:
    L = bpy.data.lights.new(name, kind)
    L.energy = energy
    for k, v in props.items():
        setattr(L, k, v)
    ob = bpy.data.objects.new(name, L)
    ob.location, ob.rotation_euler = location, rot
    bpy.context.scene.collection.objects.link(ob)
    return ob


def light_extents_export(out: Path) -> dict[str, Any]:
    """Sun Angle, point and spot Radius, Soft Falloff and camera visibility as exported."""
    scene = bpy.context.scene
    covray_setup(scene, (8, 8), 1)
    camera((0, -6, 3), (0, 0, 0), 50.0)
    _light("SUN", "Sun", 3.0, rot=(0.5, 0, 0), angle=math.radians(10.0))
    _light("POINT", "Bulb", 100.0, (1, 2, 3), shadow_soft_size=0.3, use_soft_falloff=False)
    _light("POINT", "Soft", 100.0, (1, 2, 3), shadow_soft_size=0.3, use_soft_falloff=True)
    spot = {"shadow_soft_size": 0.2, "spot_size": math.radians(60), "use_soft_falloff": False}
    _light("SPOT", "Spot", 50.0, (0, 0, 4), **spot)
    seen = _light("POINT", "Seen", 10.0, (0, 0, 1), shadow_soft_size=0.1, use_soft_falloff=False)
    seen.visible_camera = True
    area_light((0, 0, 3), 0.5, 100.0)
    exp = _export()
    return {"lights": exp.desc["lights"], "warnings": exp.report.summary(max_sources=10)}


def extended_lights_vs_cycles(out: Path, spp: int = 256, res: tuple[int, int] = (48, 36)) -> dict[str, Any]:
    """A grey floor with a floating box under a 15° sun (soft shadow), lit also by a point light
    (Radius 0.3, Soft Falloff on: Blender's default) and by a small sphere light in view that
    neither engine shows to the camera (Visibility > Camera off, Blender's default); Cycles and
    covray, two seeds each. ``covray_sphere`` renders the Soft Falloff light as a sphere."""
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = res
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    quad("Floor", 8.0, _diffuse(0.7))
    box = _cube_mesh("Box", _diffuse(0.5))
    box.scale = (0.8, 0.8, 0.8)
    box.location = (0.2, 0.6, 1.6)
    scene.collection.objects.link(box)
    sun = _light("SUN", "Sun", 6.0, rot=(math.radians(-50), 0, math.radians(15)), angle=math.radians(15.0))
    bulb = _light("POINT", "Bulb", 60.0, (-1.2, -0.8, 0.5), shadow_soft_size=0.3, use_soft_falloff=True)
    _light("POINT", "InView", 40.0, (0.9, -1.5, 0.6), shadow_soft_size=0.15, use_soft_falloff=False)
    world_color((0.05, 0.06, 0.08), 1.0)
    camera((0, -6.0, 2.2), (0, 0.5, 0.5), 40.0)
    _cycles_settings(scene, 3)
    s = scene.covray
    s.samples, s.max_bounces, s.pixel_filter, s.filter_width = spp, 3, "BOX", 1.0
    s.threads = 2
    files: dict[str, list[str]] = {"cycles": [], "covray": [], "covray_delta_sun": [], "covray_sphere": []}
    runs = (
        ("CYCLES", "cycles"),
        ("COVRAY", "covray"),
        ("COVRAY", "covray_delta_sun"),
        ("COVRAY", "covray_sphere"),
    )
    for engine, key in runs:
        scene.render.engine = engine
        if key == "covray_delta_sun":
            sun.data.angle = 0.0  # what covray rendered before suns had an angle
        if key == "covray_sphere":
            sun.data.angle = math.radians(15.0)
            bulb.data.use_soft_falloff = False  # what covray rendered before Soft Falloff
        files[key], errors = render_seeds(scene, out, f"lights_{key}", spp)
        if errors:
            return {"errors": errors}
    # Where the in-view light would be drawn: its projection on the film (pixel x right, y down).
    from bpy_extras.object_utils import world_to_camera_view

    p = world_to_camera_view(scene, scene.camera, Vector((0.9, -1.5, 0.6)))
    return {
        "errors": [],
        "files": files,
        "in_view_px": [p.x * res[0], (1.0 - p.y) * res[1]],
        "reports": list(covray_engine.last_reports),
    }


# -- checks: damaged data -----------------------------------------------------------------


def damaged_export(out: Path) -> dict[str, Any]:
    """A scene of the damage Blender files carry: an empty mesh, an object at a NaN location,
    zero-size lights, unlinked and half-linked sockets, a node group without an output, an image
    without pixels. The render must complete with warnings, not an internal error."""
    scene = demo_scene(spp=2, res=(16, 12))
    output(scene, out / "damaged.exr", multilayer=False)
    empty = bpy.data.meshes.new("EmptyMesh")
    scene.collection.objects.link(bpy.data.objects.new("Empty", empty))
    nan_ob = quad("NaNQuad", 1.0, None, z=0.2)
    nan_ob.location = (float("nan"), 0.0, 0.0)
    for kind in ("AREA", "POINT", "SPOT", "SUN"):
        ld = bpy.data.lights.new(f"Zero{kind}", kind)
        if kind == "AREA":
            ld.size = 0.0
            ld.size_y = 0.0
        elif kind != "SUN":
            ld.shadow_soft_size = 0.0
        ld.energy = 0.0 if kind == "POINT" else 10.0
        lo = bpy.data.objects.new(f"Zero{kind}", ld)
        lo.location = (0.0, 0.0, 2.0)
        scene.collection.objects.link(lo)
    mat, nt, out_node = new_material("Damaged")
    bsdf = nt.nodes.new("ShaderNodeBsdfPrincipled")
    nt.links.new(bsdf.outputs[0], out_node.inputs["Surface"])
    nt.nodes.new("ShaderNodeNormalMap")  # unlinked
    tex = nt.nodes.new("ShaderNodeTexImage")  # no image at all
    nt.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    blank = nt.nodes.new("ShaderNodeTexImage")
    blank.image = bpy.data.images.new("NoPixels", 1, 1)
    blank.image.source = "GENERATED"
    nt.links.new(blank.outputs["Color"], bsdf.inputs["Roughness"])
    group = bpy.data.node_groups.new("NoOutput", "ShaderNodeTree")
    group.nodes.new("NodeGroupInput")
    gnode = nt.nodes.new("ShaderNodeGroup")
    gnode.node_tree = group
    quad("DamagedQuad", 1.0, mat, z=0.05)
    errors, _ = render(scene)
    return {
        "errors": errors,
        "reports": list(covray_engine.last_reports),
        "finite": _finite(out / "damaged.exr"),
    }


def damaged_values(out: Path) -> dict[str, Any]:
    """Values Blender accepts and covray's bounds do not: non-finite and huge light powers, a
    huge light radius, NaN and huge vertices, an object scaled 1e30, a camera scaled to zero
    along one axis, a NaN world strength. Each is skipped or clamped with a warning naming it."""
    scene = demo_scene(spp=2, res=(16, 12))
    output(scene, out / "values.exr", multilayer=False)
    for name, kind, energy, color in (
        ("MinusInf", "POINT", -math.inf, (1, 1, 1)),
        ("Huge", "SPOT", 1e30, (3.4e38, 1, 1)),
        ("NaNSun", "SUN", 1.0, (math.nan, 1, 1)),
    ):
        ld = bpy.data.lights.new(name, kind)
        ld.energy, ld.color = energy, color
        if kind == "SPOT":
            ld.shadow_soft_size = 3.4e38
            ld.spot_blend = 0.0  # acos(cos(x)) rounded below x: a negative cone_delta_deg
        lo = bpy.data.objects.new(name, ld)
        lo.location = (0.0, 0.0, 3.0)
        scene.collection.objects.link(lo)
    nan_mesh = quad("NaNVertex", 1.0)
    nan_mesh.data.vertices[0].co = (math.nan, 0.0, 0.0)
    quad("HugeVertex", 1.0).data.vertices[1].co = (1e30, 0.0, 0.0)
    quad("Scaled", 1.0).scale = (1e30, 1.0, 1.0)
    quad("AtTheBound", 1.0).location = (1e12, 0.0, 0.0)  # above covray's f32 bound (fuzzer seed 12188)
    procedural, pnt, pout = new_material("ObjectNoise")
    coords, noise = pnt.nodes.new("ShaderNodeTexCoord"), pnt.nodes.new("ShaderNodeTexNoise")
    diffuse = pnt.nodes.new("ShaderNodeBsdfDiffuse")
    pnt.links.new(coords.outputs["Object"], noise.inputs["Vector"])
    pnt.links.new(noise.outputs["Color"], diffuse.inputs["Color"])
    pnt.links.new(diffuse.outputs[0], pout.inputs["Surface"])
    quad("HugeTextured", 1.0, procedural).scale = (3.4e38, 1.0, 1.0)  # decomposes to inf (seed 18095)
    flat = area_light((0.0, 0.0, 3.0), 1.0, 100.0)
    flat.name = "HugeAlongNormal"
    flat.scale = (1.0, 1.0, 1e30)  # the corners stay in place; the placement does not (seed 15409)
    scene.camera.scale = (1.0, 0.0, 1.0)
    bg = next(n for n in scene.world.node_tree.nodes if n.bl_idname == "ShaderNodeBackground")
    bg.inputs["Strength"].default_value = math.nan
    errors, _ = render(scene)
    return {
        "errors": errors,
        "reports": list(covray_engine.last_reports),
        "finite": _finite(out / "values.exr"),
    }


def bad_clipping(out: Path) -> dict[str, Any]:
    """A camera whose Clip Start lies beyond its Clip End: nothing can be seen."""
    scene = demo_scene(spp=1, res=(16, 12))
    output(scene, out / "clip.exr", multilayer=False)
    scene.camera.data.clip_start, scene.camera.data.clip_end = 50.0, 1.0
    errors, _ = render(scene)
    return {"errors": errors, "reports": list(covray_engine.last_reports)}


def _finite(path: Path) -> bool:
    import OpenImageIO as oiio

    if not path.exists():
        return False
    img = oiio.ImageInput.open(str(path))
    finite = bool(np.isfinite(img.read_image("float")).all())
    img.close()
    return finite


def damaged_shaders(out: Path) -> dict[str, Any]:
    """Socket values SceneDesc refuses (roughness 1e30, IOR -inf, a NaN colour, a negative
    emission strength) and a Mix Shader linked into itself, which Blender marks invalid only on
    the tree's next update."""
    scene = demo_scene(spp=2, res=(16, 12))
    output(scene, out / "shaders.exr", multilayer=False)
    mat, nt, out_node = new_material("OutOfRange")
    p = nt.nodes.new("ShaderNodeBsdfPrincipled")
    p.inputs["Roughness"].default_value = 1e30
    p.inputs["IOR"].default_value = -math.inf
    p.inputs["Base Color"].default_value = (math.nan, 0.5, 0.5, 1.0)
    p.inputs["Emission Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    p.inputs["Emission Strength"].default_value = -5.0
    nt.links.new(p.outputs[0], out_node.inputs["Surface"])
    quad("OutOfRange", 1.0, mat, z=0.05)
    loop, lt, lout = new_material("Loop")
    mix = lt.nodes.new("ShaderNodeMixShader")
    lt.links.new(lt.nodes.new("ShaderNodeBsdfDiffuse").outputs[0], mix.inputs[1])
    lt.links.new(mix.outputs[0], mix.inputs[2])
    lt.links.new(mix.outputs[0], lout.inputs["Surface"])
    quad("Loop", 1.0, loop, z=0.1)
    errors, _ = render(scene)
    return {
        "errors": errors,
        "reports": list(covray_engine.last_reports),
        "finite": _finite(out / "shaders.exr"),
    }


# -- checks: pattern nodes against Blender's own evaluation --------------------------------


def udim_vs_cycles(out: Path, spp: int = 64, res: tuple[int, int] = (32, 32)) -> dict[str, Any]:
    """A floor whose uvs span [0, 2]² under a UDIM image of four tiles on disk (1001, 1002,
    1011, 1012, each its own colour, 4 x 4 texels of a checker), seen from above under a white
    world; Cycles and covray, two seeds each. Also the exported texture's type and tiles."""
    scene = bpy.context.scene
    covray_setup(scene, res, spp)
    world_color((1.0, 1.0, 1.0), 1.0)
    colours = {1001: (0.8, 0.1, 0.1), 1002: (0.1, 0.7, 0.1), 1011: (0.1, 0.2, 0.9), 1012: (0.9, 0.8, 0.1)}
    for number, c in colours.items():
        ij = np.indices((4, 4)).sum(0) % 2
        rows = np.where(ij[..., None] == 1, c, [0.5 * x for x in c]).astype(np.float32)
        tile = image_from_rows(f"tile{number}", rows)
        tile.filepath_raw = str(out / f"udim.{number}.png")
        tile.file_format = "PNG"
        tile.save()
    img = bpy.data.images.load(str(out / "udim.1001.png"))
    img.source = "TILED"  # Blender finds the other tiles beside it
    mat, nt, o = new_material("Tiled")
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image, tex.interpolation = img, "Closest"
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    nt.links.new(tex.outputs["Color"], d.inputs["Color"])
    nt.links.new(d.outputs[0], o.inputs["Surface"])
    floor = quad("Floor", 4.0, mat)
    floor.data.uv_layers.active.uv.foreach_set("vector", [0, 0, 2, 0, 2, 2, 0, 2])
    _top_down(4.0, 2.0)
    comparable(scene, 2, spp)
    exp = _export()
    tiled = [
        {"type": t["type"], "tiles": [x["tile"] for x in t.get("tiles", [])]} for t in exp.desc["textures"]
    ]
    files, errors = render_both(scene, out, "udim", spp)
    if errors:
        return {"errors": errors}
    return {"errors": [], "files": files, "textures": tiled, "warnings": exp.report.summary(max_sources=10)}
