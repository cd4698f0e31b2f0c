"""Panels in the Render and View Layer properties, laid out like Blender's own."""

from typing import Any, ClassVar

import bpy

ENGINE = "COVRAY"


class _CovrayPanel:
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    COMPAT_ENGINES: ClassVar[set[str]] = {ENGINE}

    @classmethod
    def poll(cls, context: Any) -> bool:
        return context.engine in cls.COMPAT_ENGINES


class COVRAY_RENDER_PT_sampling(_CovrayPanel, bpy.types.Panel):
    bl_label = "Sampling"
    bl_context = "render"

    def draw(self, context: Any) -> None:
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        s = context.scene.covray
        col = layout.column(align=True)
        col.prop(s, "samples")
        col.prop(s, "viewport_samples")
        col.prop(s, "viewport_divider")
        col = layout.column(align=True)
        col.prop(s, "seed")
        col.prop(s, "use_animated_seed")


class COVRAY_RENDER_PT_integrator(_CovrayPanel, bpy.types.Panel):
    bl_label = "Light Paths"
    bl_context = "render"

    def draw(self, context: Any) -> None:
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        s = context.scene.covray
        layout.prop(s, "integrator")
        col = layout.column(align=True)
        col.prop(s, "max_bounces")
        col.prop(s, "clamp")


class COVRAY_RENDER_PT_filtering(_CovrayPanel, bpy.types.Panel):
    bl_label = "Filtering"
    bl_context = "render"

    def draw(self, context: Any) -> None:
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        s = context.scene.covray
        layout.prop(s, "filter_textures")
        col = layout.column(align=True)
        col.prop(s, "pixel_filter")
        col.prop(s, "filter_width")


class COVRAY_RENDER_PT_performance(_CovrayPanel, bpy.types.Panel):
    bl_label = "Performance"
    bl_context = "render"
    bl_options: ClassVar[set[str]] = {"DEFAULT_CLOSED"}

    def draw(self, context: Any) -> None:
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(context.scene.covray, "threads")


class COVRAY_VIEW_LAYER_PT_passes(_CovrayPanel, bpy.types.Panel):
    bl_label = "Passes"
    bl_context = "view_layer"

    def draw(self, context: Any) -> None:
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        view_layer = context.view_layer
        s = context.scene.covray
        col = layout.column(heading="Data", align=True)
        col.prop(view_layer, "use_pass_combined")
        col.prop(view_layer, "use_pass_z")
        col.prop(view_layer, "use_pass_normal")
        col.prop(s, "use_pass_denoising")
        col = layout.column(heading="Footprint", align=True)
        col.prop(s, "use_pass_footprint0")
        col.prop(s, "use_pass_footprint1")
        col.prop(s, "use_pass_footprint_texels")
        col.prop(s, "use_pass_filtered_depth")


CLASSES = (
    COVRAY_RENDER_PT_sampling,
    COVRAY_RENDER_PT_integrator,
    COVRAY_RENDER_PT_filtering,
    COVRAY_RENDER_PT_performance,
    COVRAY_VIEW_LAYER_PT_passes,
)


def register() -> None:
    for cls in CLASSES:
        bpy.utils.register_class(cls)


def unregister() -> None:
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
