"""The ``scene.covray`` settings, as Cycles keeps ``scene.cycles``."""

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty

INTEGRATORS = (
    ("auto", "Auto", "Pick the cheapest integrator the scene needs"),
    ("pt", "Path Tracing", "Unidirectional path tracing; textures filtered with ray differentials"),
    ("cpt", "Covariance Path Tracing", "Path tracing with footprint-filtered textures"),
    ("bdpt", "Bidirectional", "Bidirectional path tracing (unfiltered)"),
    ("cbdpt", "Covariance Bidirectional", "Bidirectional path tracing with filtered textures"),
)

PIXEL_FILTERS = (
    ("BOX", "Box", "Every sample in the pixel weighs the same"),
    ("GAUSSIAN", "Gaussian", "A truncated Gaussian (sigma = width / 6)"),
)


class CovraySceneSettings(bpy.types.PropertyGroup):
    """Render settings of the covray engine."""

    integrator: EnumProperty(
        name="Integrator",
        items=INTEGRATORS,
        default="auto",
        description="Light transport algorithm, passed to the core as the scene's integrator type",
    )
    samples: IntProperty(name="Samples", default=64, min=1, soft_max=4096, description="Samples per pixel")
    viewport_samples: IntProperty(
        name="Viewport Samples",
        default=32,
        min=1,
        soft_max=4096,
        description="Samples per pixel of the Rendered viewport, after which it stops refining",
    )
    viewport_divider: IntProperty(
        name="Navigation Resolution",
        default=4,
        min=1,
        max=16,
        description="The first image after an edit is rendered at 1/N of the viewport's resolution",
    )
    max_bounces: IntProperty(
        name="Max Bounces",
        default=12,
        min=0,
        soft_max=64,
        description="Bounces after the first hit, counted as Cycles does (0 = direct light only)",
    )
    clamp: FloatProperty(
        name="Clamp",
        default=0.0,
        min=0.0,
        description="Clamp on a sample's luminance (0 = off; clamping removes fireflies and biases)",
    )
    seed: IntProperty(name="Seed", default=0, min=0, description="Seed of the sample sequence")
    use_animated_seed: BoolProperty(
        name="Animated Seed", default=False, description="Add the frame number to the seed"
    )
    threads: IntProperty(
        name="Threads",
        default=0,
        min=0,
        max=1024,
        description="Render threads (0 = Blender's Performance setting: all cores unless fixed)",
    )
    filter_textures: BoolProperty(
        name="Filter Textures",
        default=True,
        description="Filter image textures over the pixel's footprint (EWA); off samples them "
        "as the Image Texture node's interpolation says",
    )
    pixel_filter: EnumProperty(name="Pixel Filter", items=PIXEL_FILTERS, default="GAUSSIAN")
    filter_width: FloatProperty(
        name="Width", default=1.5, min=0.01, max=10.0, subtype="PIXEL", description="Pixel filter width"
    )
    use_pass_denoising: BoolProperty(
        name="Denoising Data",
        default=False,
        description="Denoising Albedo and Denoising Normal passes, for the Denoise node",
    )
    use_pass_footprint0: BoolProperty(
        name="footprint0", default=False, description="Spatial footprint at the first hit"
    )
    use_pass_footprint1: BoolProperty(
        name="footprint1", default=False, description="Spatial footprint at the first indirect vertex"
    )
    use_pass_footprint_texels: BoolProperty(
        name="footprint_texels", default=False, description="Footprint in texels (log2) and anisotropy"
    )
    use_pass_filtered_depth: BoolProperty(
        name="filtered_depth", default=False, description="Vertices per path where filtering applied"
    )


def register() -> None:
    bpy.utils.register_class(CovraySceneSettings)
    bpy.types.Scene.covray = PointerProperty(type=CovraySceneSettings, name="covray")


def unregister() -> None:
    del bpy.types.Scene.covray
    bpy.utils.unregister_class(CovraySceneSettings)
