"""The Blender side of the viewport tests: the camera read from a view's matrices against the
exported camera object, real depsgraph updates classified, and a viewport's session driven as
view_update/view_draw drive it (the gpu drawing itself cannot run headless). Run inside
headless Blender by ``_bootstrap.py`` as ``bside_viewport:<function>``."""

import math
import time
from pathlib import Path
from typing import Any

import bpy
import numpy as np
from blender_addon import viewport
from blender_addon.export.camera import export_camera
from blender_addon.export.context import ExportContext
from bside import demo_scene


def _plane(desc: dict[str, Any], w: int, h: int) -> list[float]:
    """tan_half (x, y) and the image-plane shift (x, y) of a covray camera, as the core's
    Camera::new computes them (camera.rs)."""
    if desc.get("projection") == "orthographic":
        t = 0.5 * desc["ortho_size"]
    else:
        t = math.tan(math.radians(desc["fov_deg"]) / 2)
    axis = desc.get("fov_axis", "x")
    along_x = axis == "x" or (axis == "larger" and w >= h) or (axis == "smaller" and w < h)
    tan_half = (t, t * h / w) if along_x else (t * w / h, t)
    sx, sy = desc.get("shift", [0.0, 0.0])
    return [tan_half[0], tan_half[1], sx * 2 * t, sy * 2 * t]


def camera_mapping(out: Path) -> dict[str, Any]:
    """Camera objects of several lenses, fits and shifts: the camera read from their view and
    projection matrices (what a viewport in camera view has) against the exported one."""
    scene = demo_scene(res=(64, 40))
    cam = scene.camera
    depsgraph = bpy.context.evaluated_depsgraph_get()
    cases = []
    for lens, fit, shift, (w, h) in [
        (50.0, "AUTO", (0.0, 0.0), (64, 40)),
        (35.0, "AUTO", (0.1, -0.05), (64, 40)),
        (80.0, "VERTICAL", (-0.2, 0.15), (40, 64)),
        (24.0, "HORIZONTAL", (0.05, 0.3), (50, 50)),
    ]:
        cd = cam.data
        cd.lens_unit = "MILLIMETERS"
        cd.lens, cd.sensor_fit, cd.shift_x, cd.shift_y = lens, fit, shift[0], shift[1]
        depsgraph.update()
        ob = cam.evaluated_get(depsgraph)
        proj = ob.calc_matrix_camera(depsgraph, x=w, y=h, scale_x=1.0, scale_y=1.0)
        view = ob.matrix_world.inverted()
        got = viewport.camera_from_view(view, proj, cd.clip_start, cd.clip_end)
        want = export_camera(scene, ob, w, h, ExportContext())
        cases.append(
            {
                "got": _plane(got, w, h),
                "want": _plane(want, w, h),
                "got_matrix": got["placement"]["matrix"],
                "want_matrix": want["placement"]["matrix"],
            }
        )
    # An orthographic camera: its scale spans the larger side.
    cd = cam.data
    cd.type, cd.ortho_scale, cd.sensor_fit, cd.shift_x, cd.shift_y = "ORTHO", 7.0, "AUTO", 0.1, 0.0
    depsgraph.update()
    ob = cam.evaluated_get(depsgraph)
    proj = ob.calc_matrix_camera(depsgraph, x=64, y=40, scale_x=1.0, scale_y=1.0)
    cd.clip_start, cd.clip_end = 0.5, 40.0
    ortho = viewport.camera_from_view(
        ob.matrix_world.inverted(), proj, cd.clip_start, cd.clip_end, free_ortho=False
    )
    free = viewport.camera_from_view(ob.matrix_world.inverted(), proj, 0.01, 100.0)
    return {"cases": cases, "ortho": ortho, "free_ortho": free}


def classify_updates(out: Path) -> dict[str, Any]:
    """Edits made as a user makes them, the depsgraph's own updates after each, classified."""
    demo_scene()
    seen: list[str] = []
    visible = [viewport.visible_objects(bpy.context.evaluated_depsgraph_get())]

    def handler(scene: Any, depsgraph: Any) -> None:
        now = viewport.visible_objects(depsgraph)
        seen.append(viewport.classify(depsgraph.updates, visible[0], now))
        visible[0] = now

    bpy.app.handlers.depsgraph_update_post.append(handler)
    results = {}
    try:
        edits = {
            "move a mesh": lambda: setattr(bpy.data.objects["Ball"], "location", (0.3, 0.0, 0.8)),
            "move the camera": lambda: setattr(bpy.data.objects["Camera"], "location", (0.5, -5.5, 2.5)),
            "change a lens": lambda: setattr(bpy.data.cameras[0], "lens", 70.0),
            "light power": lambda: setattr(bpy.data.lights[0], "energy", 120.0),
            "hide a mesh": lambda: bpy.data.objects["Ball"].hide_set(True),
            "show it again": lambda: bpy.data.objects["Ball"].hide_set(False),
            "select a mesh": lambda: bpy.data.objects["Floor"].select_set(True),
            "material colour": lambda: _set_base_color(bpy.data.objects["Ball"]),
        }
        for name, edit in edits.items():
            seen.clear()
            edit()
            bpy.context.view_layer.update()
            results[name] = list(seen)
    finally:
        bpy.app.handlers.depsgraph_update_post.remove(handler)
    return results


def _set_base_color(ob: Any) -> None:
    mat = ob.active_material
    nodes = mat.node_tree.nodes
    bsdf = next(n for n in nodes if n.bl_idname == "ShaderNodeBsdfPrincipled")
    bsdf.inputs["Base Color"].default_value = (0.9, 0.1, 0.1, 1.0)
    mat.node_tree.update_tag()


def session(out: Path) -> dict[str, Any]:
    """A viewport's session driven as the engine drives it: rebuild (view_update), a new view
    (view_draw after navigation), the display buffer; against one-shot renders of the same
    exports, and the latency of each kind of edit."""
    from blender_addon.export import export_scene

    import covray

    scene = demo_scene(res=(64, 40))
    scene.covray.viewport_samples = 8
    depsgraph = bpy.context.evaluated_depsgraph_get()
    ob = scene.camera.evaluated_get(depsgraph)
    size = (64, 40)
    proj = ob.calc_matrix_camera(depsgraph, x=size[0], y=size[1], scale_x=1.0, scale_y=1.0)
    cam1 = viewport.camera_from_view(ob.matrix_world.inverted(), proj, 0.1, 100.0)
    vp = viewport.Viewport()
    try:
        t0 = time.perf_counter()
        vp.rebuild(covray, depsgraph, scene.covray, cam1, size)
        assert not vp.errors, vp.errors
        first = vp.session.wait_image(min_samples=1, full=False)
        first_latency = time.perf_counter() - t0
        im1 = vp.session.wait_image(min_samples=8)
        buf = vp.pixels()
        # A navigation: the view turns a little.
        rot = np.array(
            [
                [math.cos(0.2), -math.sin(0.2), 0, 0],
                [math.sin(0.2), math.cos(0.2), 0, 0],
                [0, 0, 1, 0],
                [0, 0, 0, 1],
            ]
        )
        view2 = np.array(ob.matrix_world.inverted()) @ rot
        cam2 = viewport.camera_from_view(view2, proj, 0.1, 100.0)
        before = im1.version
        vp.show(cam2, size)
        preview = vp.session.wait_image(after=before, min_samples=1, full=False)
        im2 = vp.session.wait_image(after=before, min_samples=8)
        seed = int(scene.covray.seed)
        refs = []
        for cam in (cam1, cam2):
            ex = export_scene(depsgraph, scene.covray, view=(cam, size[0], size[1]))
            refs.append(covray.render(covray.Scene.from_dict(ex.desc), spp=8, seed=seed).layers["beauty"])
        # A rebuild (a material or transform edit re-exports).
        before = im2.version
        t1 = time.perf_counter()
        vp.rebuild(covray, depsgraph, scene.covray, cam2, size)
        rebuilt = vp.session.wait_image(after=before, min_samples=1, full=False)
        rebuild_latency = time.perf_counter() - t1
        np.save(out / "vp_im1.npy", im1.pixels)
        np.save(out / "vp_im2.npy", im2.pixels)
        np.save(out / "vp_ref1.npy", refs[0])
        np.save(out / "vp_ref2.npy", refs[1])
        np.save(out / "vp_buf.npy", buf)
        return {
            "status_preview": viewport.status_line(first, 8, 0.0),
            "status_done": viewport.status_line(im1, 8, vp.rebuild_seconds),
            "status_none": viewport.status_line(None, 8, 0.0),
            "first_preview": bool(first.preview),
            "first_shape": list(first.pixels.shape),
            "first_latency": first_latency,
            "view_preview": bool(preview.preview),
            "view_latency": preview.latency,
            "view_generation": im2.generation,
            "rebuild_latency": rebuild_latency,
            "rebuilt_generation": rebuilt.generation,
        }
    finally:
        vp.close()
