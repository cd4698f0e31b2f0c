"""covray in the 3D viewport's Rendered shading mode.

The engine's ``view_update`` exports the evaluated scene through the viewport's own view (no
camera object needed) and hands the built scene to a :class:`covray.interactive.Session`;
``view_draw`` turns the view (its view and window matrices, size, clip range) into a covray
camera and, when that changed, moves the session's camera over the same built scene
(``Scene.with_view``: no export, no rebuild), then draws the latest image. Depsgraph updates
other than the view re-export and rebuild the scene (the session restarts on it).

What is drawn: the session's ``beauty`` (covray's linear Rec.709) converted to Blender's
working space, through Blender's display transform (``bind_display_space_shader``). The
``gpu`` calls cannot run in headless Blender, so they are kept to :func:`draw_pixels`; the
camera mapping, the update classification and the pixel buffer are tested headless.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .export.camera import _unscaled
from .export.color import ColorConverter


def camera_from_view(
    view_matrix: Any,
    window_matrix: Any,
    clip_start: float,
    clip_end: float,
    where: str = "the viewport",
    free_ortho: bool = True,
) -> dict[str, Any]:
    """The covray camera of a view: ``view_matrix`` (world to view) and ``window_matrix`` (the
    OpenGL projection, which already holds the lens, sensor fit, shift and, in camera view,
    the camera zoom and offset). Perspective: tan(fov_x / 2) = 1 / P00 and the image-plane
    shift (P02 / P00, P12 / P11) in covray's units (a fraction of the x extent). Orthographic:
    the extent 2 / P00 and shift (-P03 / P00, -P13 / P11). A free orthographic view
    (`free_ortho`) clips to [-clip_end/2, clip_end/2] around the view point, so the camera moves
    back by half the clip range; an orthographic camera object (camera view) keeps its own
    [clip_start, clip_end]."""
    p = np.array(window_matrix, dtype=np.float64)
    world_from_view = np.linalg.inv(np.array(view_matrix, dtype=np.float64))
    if not np.all(np.isfinite(p)) or abs(p[0, 0]) < 1e-12 or abs(p[1, 1]) < 1e-12:
        raise ValueError(f"{where}: degenerate projection matrix")
    ortho = abs(p[3, 3] - 1.0) < 1e-9
    if ortho:
        back = 0.5 * float(clip_end) if free_ortho else 0.0
        world_from_view = world_from_view @ np.array(
            [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, back], [0, 0, 0, 1]], dtype=np.float64
        )
        return {
            "placement": {"matrix": _unscaled(world_from_view, where)},
            "projection": "orthographic",
            "ortho_size": float(2.0 / p[0, 0]),
            "fov_axis": "x",
            "shift": [float(-p[0, 3] / 2.0), float(-p[1, 3] * p[0, 0] / (2.0 * p[1, 1]))],
            "near_clip": 0.0 if free_ortho else float(clip_start),
            "far_clip": 2.0 * back if free_ortho else float(clip_end),
        }
    return {
        "placement": {"matrix": _unscaled(world_from_view, where)},
        "fov_deg": math.degrees(2.0 * math.atan(1.0 / p[0, 0])),
        "fov_axis": "x",
        "shift": [float(p[0, 2] / 2.0), float(p[1, 2] * p[0, 0] / (2.0 * p[1, 1]))],
        "near_clip": float(clip_start),
        "far_clip": float(clip_end),
    }


def view_camera(context: Any, depsgraph: Any) -> dict[str, Any]:
    """The covray camera of the viewport of `context` (its region and 3D view)."""
    rv3d, space = context.region_data, context.space_data
    clip_start, clip_end = float(space.clip_start), float(space.clip_end)
    cam_ob = depsgraph.scene.camera
    in_camera = rv3d.view_perspective == "CAMERA" and cam_ob is not None
    if in_camera:
        cd = cam_ob.evaluated_get(depsgraph).data
        clip_start, clip_end = float(cd.clip_start), float(cd.clip_end)
    return camera_from_view(
        rv3d.view_matrix, rv3d.window_matrix, clip_start, clip_end, free_ortho=not in_camera
    )


# What a depsgraph update needs: nothing (the view itself is read at draw time), or a new
# export and build.
NOTHING, REBUILD = "nothing", "rebuild"


def visible_objects(depsgraph: Any) -> frozenset[str]:
    """The names of the objects the depsgraph evaluates (hidden ones are not evaluated)."""
    return frozenset(ob.name for ob in depsgraph.objects)


def classify(updates: Any, visible_before: frozenset[str] | None, visible_now: frozenset[str]) -> str:
    """What the depsgraph ``updates`` ask of the viewport: geometry, transforms, materials,
    lights, the world and visibility all re-export (REBUILD); cameras (the view is read at draw
    time; the viewport renders no depth of field) and updates of only the scene or view layer
    data blocks without their content ask NOTHING. Hiding an object in the view layer and
    selecting one both arrive as a bare Scene update: the set of evaluated objects before and
    after tells them apart."""
    if visible_before is not None and visible_before != visible_now:
        return REBUILD
    for u in updates:
        idt = getattr(u.id, "bl_rna", None)
        name = idt.identifier if idt is not None else type(u.id).__name__
        if name in ("Scene", "ViewLayer") and not (u.is_updated_geometry or u.is_updated_transform):
            continue
        if name == "Camera" or (name == "Object" and getattr(u.id, "type", "") == "CAMERA"):
            continue  # the view (a camera's too, in camera view) is read at draw time
        return REBUILD
    return NOTHING


def status_line(image: Any, target: int, rebuild_seconds: float) -> str:
    """The viewport's status text (Blender shows it in the viewport's corner)."""
    if image is None:
        return "covray | Building scene"
    if image.preview:
        return f"covray | Preview ({1e3 * image.latency:.0f} ms after the edit)"
    state = "Done" if image.samples >= target else "Rendering"
    text = f"covray | {state} | Sample {image.samples}/{target}"
    if rebuild_seconds > 0:
        text += f" | last rebuild {rebuild_seconds:.2f} s"
    return text


def display_pixels(pixels: np.ndarray, color: ColorConverter) -> np.ndarray:
    """The buffer :func:`draw_pixels` uploads: RGBA float32, Blender's working space, bottom
    row first (OpenGL's order), non-finite values zeroed, alpha 1 (the viewport shows the
    world where nothing was hit, as Cycles' does without film transparency)."""
    a = np.nan_to_num(np.asarray(pixels, dtype=np.float32), nan=0.0, posinf=0.0, neginf=0.0)
    out = color.to_working(a[::-1].copy())
    out[..., 3] = 1.0
    return np.ascontiguousarray(out, dtype=np.float32)


def draw_pixels(engine: Any, scene: Any, pixels: np.ndarray, width: int, height: int) -> None:
    """Draws a (h, w, 4) display buffer stretched over the region (gpu; not headless)."""
    import gpu
    from gpu_extras.presets import draw_texture_2d

    h, w = pixels.shape[:2]
    buf = gpu.types.Buffer("FLOAT", w * h * 4, pixels.ravel())
    tex = gpu.types.GPUTexture((w, h), format="RGBA16F", data=buf)
    gpu.state.blend_set("ALPHA_PREMULT")
    engine.bind_display_space_shader(scene)
    draw_texture_2d(tex, (0, 0), width, height)
    engine.unbind_display_space_shader()
    gpu.state.blend_set("NONE")


@dataclass
class Viewport:
    """One viewport's state: its session, the view it renders, the last drawn buffer."""

    session: Any = None
    view_key: Any = None
    version: int = -1
    buffer: np.ndarray | None = None
    color: ColorConverter = field(default_factory=ColorConverter)
    errors: list[str] = field(default_factory=list)
    rebuild_seconds: float = 0.0
    visible: frozenset[str] | None = None
    settings_key: tuple[int, ...] = ()

    def close(self) -> None:
        if self.session is not None:
            self.session.close()
            self.session = None

    def rebuild(self, covray: Any, depsgraph: Any, settings: Any, camera: dict[str, Any], size: Any) -> None:
        """Exports and builds the scene through `camera`, and (re)starts the session on it."""
        from .export import ExportError, export_scene

        t0 = time.perf_counter()
        self.visible = visible_objects(depsgraph)
        try:
            exported = export_scene(depsgraph, settings, view=(camera, int(size[0]), int(size[1])))
            scene = covray.Scene.from_dict(exported.desc)
        except (ExportError, covray.SceneError, covray.FileError) as e:
            self.errors.append(str(e))
            return
        self.rebuild_seconds = time.perf_counter() - t0
        key = (int(settings.viewport_samples), int(settings.viewport_divider), int(settings.threads))
        if self.session is not None and key != self.settings_key:
            self.close()  # new viewport settings: a session made with them
        self.settings_key = key
        if self.session is None:
            from covray.interactive import Session

            self.session = Session(
                scene,
                samples=int(settings.viewport_samples),
                seed=int(exported.desc["sampler"]["seed"]),
                threads=int(settings.threads),
                divider=int(settings.viewport_divider),
            )
        else:
            self.session.set_scene(scene)
        self.view_key = _key(camera, size)

    def show(self, camera: dict[str, Any], size: Any) -> bool:
        """Moves the session's camera if the view changed (no rebuild). False when the built
        scene cannot take this view (an orthographic view of a bidirectional scene): the
        caller rebuilds through it."""
        import covray

        key = _key(camera, size)
        if self.session is not None and key != self.view_key:
            try:
                self.session.set_view(camera=camera, resolution=(int(size[0]), int(size[1])))
            except covray.SceneError:
                return False
            self.view_key = key
        return True

    def pixels(self) -> np.ndarray | None:
        """The display buffer of the latest image (converted once per new image)."""
        im = None if self.session is None else self.session.image
        if im is None:
            return None
        if im.version != self.version:
            self.buffer = display_pixels(im.pixels, self.color)
            self.version = im.version
        return self.buffer


def _key(camera: dict[str, Any], size: Any) -> tuple[Any, ...]:
    return (repr(camera), int(size[0]), int(size[1]))
