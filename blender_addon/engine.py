"""The covray ``RenderEngine``: export, render in batches, stream passes to Blender."""

import threading
import time
import traceback
from typing import Any

import bpy
import numpy as np

from . import passes
from .export import ExportError, export_scene
from .export.color import ColorConverter
from .progressive import Accumulator, Progress, render_progressive


def _format_seconds(s: float | None) -> str:
    if s is None:
        return "--:--"
    s = round(s)
    return f"{s // 60:02d}:{s % 60:02d}" if s < 3600 else f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


# The messages of the last render, in order: (kind, text). Kept for tools and tests; the user
# sees them through RenderEngine.report.
last_reports: list[tuple[str, str]] = []
# The status lines of the last render (what update_stats showed).
last_stats: list[str] = []
_stop = threading.Event()


def request_stop() -> None:
    """Stops the running render as Esc does (for scripts and other threads; safe without the
    GIL held by the render, which only sleeps and polls)."""
    _stop.set()


class CovrayRenderEngine(bpy.types.RenderEngine):
    """Final-frame rendering with covray (F12 and command-line renders)."""

    bl_idname = "COVRAY"
    bl_label = "covray"
    bl_use_preview = False
    bl_use_postprocess = True
    bl_use_shading_nodes_custom = False  # materials are edited in the Cycles/EEVEE node editor
    bl_use_eevee_viewport = True  # Material Preview uses EEVEE; Rendered is covray's (viewport.py)

    # -- the Rendered viewport ---------------------------------------------------------
    def _viewport(self) -> Any:
        vp = getattr(self, "_vp", None)
        if vp is None:
            from .viewport import Viewport

            vp = self._vp = Viewport()
        return vp

    def view_update(self, context: Any, depsgraph: Any) -> None:
        try:
            import covray

            from . import viewport

            vp = self._viewport()
            if vp.session is not None:
                visible = viewport.visible_objects(depsgraph)
                if viewport.classify(depsgraph.updates, vp.visible, visible) == viewport.NOTHING:
                    vp.visible = visible
                    return
            size = (context.region.width, context.region.height)
            camera = viewport.view_camera(context, depsgraph)
            vp.rebuild(covray, depsgraph, depsgraph.scene.covray, camera, size)
            for e in vp.errors:
                self.report({"ERROR"}, f"covray: {e}")
            vp.errors.clear()
        except Exception as e:  # a bug must reach the user, not take the viewport down
            traceback.print_exc()
            self.report({"ERROR"}, f"covray: internal error in the viewport: {type(e).__name__}: {e}")

    def view_draw(self, context: Any, depsgraph: Any) -> None:
        try:
            from . import viewport

            vp = self._viewport()
            if vp.session is None:
                self.view_update(context, depsgraph)
                if vp.session is None:
                    return
            import covray

            size = (context.region.width, context.region.height)
            camera = viewport.view_camera(context, depsgraph)
            if not vp.show(camera, size):
                vp.rebuild(covray, depsgraph, depsgraph.scene.covray, camera, size)
            pixels = vp.pixels()
            if pixels is not None:
                viewport.draw_pixels(self, depsgraph.scene, pixels, size[0], size[1])
            if vp.session is not None:
                target = int(depsgraph.scene.covray.viewport_samples)
                self.update_stats("", viewport.status_line(vp.session.image, target, vp.rebuild_seconds))
            if vp.session is not None and vp.session.error is not None:
                self.report({"ERROR"}, f"covray: the viewport render stopped: {vp.session.error}")
                vp.close()  # no more redraws of a render that ended
            elif vp.session is not None and not vp.session.idle:
                self.tag_redraw()  # keep drawing while the session refines
        except Exception as e:
            traceback.print_exc()
            self.report({"ERROR"}, f"covray: internal error in the viewport: {type(e).__name__}: {e}")

    def __del__(self) -> None:
        vp = getattr(self, "_vp", None)
        if vp is not None:
            vp.close()

    # -- passes ----------------------------------------------------------------------
    def update_render_passes(self, scene: Any = None, renderlayer: Any = None) -> None:
        if scene is None or renderlayer is None:
            return
        for p in passes.enabled_passes(scene.covray, renderlayer):
            self.register_pass(scene, renderlayer, p.name, p.channels, p.chan_id, p.kind)

    # -- rendering -------------------------------------------------------------------
    def _report(self, kind: str, message: str) -> None:
        last_reports.append((kind, message))
        self.report({kind}, message)

    def _stats(self, text: str) -> None:
        last_stats.append(text)
        self.update_stats("", text)

    def render(self, depsgraph: Any) -> None:
        last_reports.clear()
        last_stats.clear()
        _stop.clear()
        try:
            self._render(depsgraph)
        except Exception as e:  # a bug in the exporter must still reach the user, not a console
            traceback.print_exc()
            self._report("ERROR", f"covray: internal error: {type(e).__name__}: {e}")

    def _render(self, depsgraph: Any) -> None:
        scene = depsgraph.scene
        settings = scene.covray
        try:
            import covray
        except ImportError as e:
            self._report("ERROR", f"covray: the covray package is not installed ({e})")
            return
        self._stats("covray | Exporting scene")
        t0 = time.perf_counter()
        try:
            exported = export_scene(depsgraph, settings)
        except ExportError as e:
            self._report("ERROR", f"covray: {e}")
            return
        if scene.render.film_transparent:
            exported.report.warn(
                "Film > Transparent", "the world stays in Combined's colour (alpha is the hit fraction)"
            )
        for line in exported.report.summary():
            self._report("WARNING", f"covray: {line}")
        self._stats("covray | Building scene")
        try:
            built = covray.Scene.from_dict(exported.desc)
        except (covray.SceneError, covray.FileError, covray.RenderError, covray.InternalError) as e:
            pointers = [p for p, _ in getattr(e, "errors", [])]
            if "/integrator/type" in pointers:
                self._report(
                    "ERROR",
                    f"covray: the '{settings.integrator}' integrator is not available in covray "
                    f"{covray.__version__}: {e}",
                )
            else:
                self._report("ERROR", f"covray: {type(e).__name__}: {e}")
            return
        for w in built.warnings:
            self._report("WARNING", f"covray: {w}")
        export_seconds = time.perf_counter() - t0
        self._render_frame(covray, built, exported, depsgraph, export_seconds)

    def _threads(self, scene: Any) -> int:
        if scene.covray.threads > 0:
            return int(scene.covray.threads)
        if scene.render.threads_mode == "FIXED":
            return int(scene.render.threads)
        return 0

    def _render_frame(self, covray: Any, built: Any, exported: Any, depsgraph: Any, t_export: float) -> None:
        scene = depsgraph.scene
        settings = scene.covray
        view_layer = depsgraph.view_layer
        crop = exported.crop
        x0, y0, x1, y1 = crop if crop is not None else (0, 0, exported.width, exported.height)
        width, height = x1 - x0, y1 - y0
        specs = passes.enabled_passes(settings, view_layer)
        writer = _PassWriter(specs, (x0, y0, x1, y1), scene, ColorConverter())
        result = self.begin_result(0, 0, width, height, layer=view_layer.name)
        total = int(settings.samples)

        def on_progress(p: Progress) -> None:
            self.update_progress(p.fraction)
            self._stats(
                f"covray | Sample {p.samples_done}/{p.samples_total} | "
                f"Time {_format_seconds(p.elapsed)} | Remaining {_format_seconds(p.remaining)}",
            )

        def on_batch(acc: Accumulator, p: Progress) -> None:
            writer.write(result, acc)
            self.update_result(result)

        outcome = None
        try:
            outcome = render_progressive(
                covray,
                built,
                total,
                seed=int(exported.desc["sampler"]["seed"]),
                threads=self._threads(scene),
                should_stop=lambda: _stop.is_set() or self.test_break(),
                on_progress=on_progress,
                on_batch=on_batch,
            )
        except (covray.RenderError, covray.InternalError) as e:
            self._report("ERROR", f"covray: {type(e).__name__}: {e}")
        finally:
            self.end_result(result)
        if outcome is None:
            return
        for missing in writer.missing:
            self._report("WARNING", f"covray: the {settings.integrator} integrator gives no {missing} pass")
        state = "cancelled" if outcome.cancelled else "done"
        rejected = outcome.stats.get("rejected", 0)
        self._stats(
            f"covray | {state}: {outcome.accumulator.samples}/{total} samples in "
            f"{_format_seconds(outcome.seconds)} (export {t_export:.2f} s, {outcome.batches} batches"
            + (f", {rejected} samples rejected" if rejected else "")
            + ")",
        )


class _PassWriter:
    """Copies the accumulated core layers into a Blender render result."""

    def __init__(
        self, specs: list[passes.PassSpec], box: tuple[int, int, int, int], scene: Any, color: ColorConverter
    ) -> None:
        self.specs = specs
        self.box = box
        self.transparent = bool(scene.render.film_transparent)
        self.color = color
        self.missing: list[str] = []

    def _layer(self, acc: Accumulator, spec: passes.PassSpec) -> np.ndarray | None:
        x0, y0, x1, y1 = self.box
        a = acc.mean(spec.layer)
        if a is None:
            return None
        a = a[y0:y1, x0:x1]
        if spec is passes.COMBINED:
            a = self.color.to_working(a.copy())
            if not self.transparent:
                a[..., 3] = 1.0
        elif spec is passes.DEPTH:
            alpha = acc.mean("beauty")[y0:y1, x0:x1, 3:4]
            a = np.where(alpha > 0, a / np.maximum(alpha, 1e-12), passes.DEPTH_NO_HIT)
        elif spec.layer == "albedo":
            a = self.color.to_working(a.copy())
        return a

    def write(self, result: Any, acc: Accumulator) -> None:
        layer = result.layers[0]
        for spec in self.specs:
            p = layer.passes.find_by_name(spec.name, "")
            if p is None:
                continue
            a = self._layer(acc, spec)
            if a is None:
                if spec.name not in self.missing:
                    self.missing.append(spec.name)
                continue
            if a.shape[2] != spec.channels:
                a = a[..., : spec.channels]
            # covray rows run top-down, Blender's bottom-up.
            p.rect = np.ascontiguousarray(a[::-1]).reshape(-1, spec.channels)


def _compatible_panels() -> list[Any]:
    """Blender's own panels that work for covray (Output, Format, Color Management, the
    material, world and light panels of EEVEE, ...)."""
    wanted_eevee = {
        "EEVEE_MATERIAL_PT_context_material",
        "EEVEE_MATERIAL_PT_surface",
        "EEVEE_MATERIAL_PT_settings",
        "EEVEE_WORLD_PT_surface",
        "DATA_PT_EEVEE_light",
        "DATA_PT_light",
    }
    out = []
    for name in dir(bpy.types):
        panel = getattr(bpy.types, name, None)
        engines = getattr(panel, "COMPAT_ENGINES", None)
        if not isinstance(engines, set):
            continue
        if "BLENDER_RENDER" in engines or name in wanted_eevee:
            out.append(panel)
    return out


def register() -> None:
    bpy.utils.register_class(CovrayRenderEngine)
    for panel in _compatible_panels():
        panel.COMPAT_ENGINES.add(CovrayRenderEngine.bl_idname)


def unregister() -> None:
    for panel in _compatible_panels():
        panel.COMPAT_ENGINES.discard(CovrayRenderEngine.bl_idname)
    bpy.utils.unregister_class(CovrayRenderEngine)
