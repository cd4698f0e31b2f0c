//! The scene description records. Conventions, stated once:
//! - World space is right-handed, **Z up** (Blender's convention; the USD reader converts
//!   Y-up stages), in scene units.
//! - A 4×4 matrix is 16 numbers in **row-major** order for column vectors: the translation is
//!   at indices 3, 7 and 11 (Blender's `matrix_world`, read row by row).
//! - A camera looks down its local −Z with +Y up (USD / OpenGL).
//! - Texture coordinates have v = 0 at the **bottom** row of an image (Blender, USD).
//! - `roughness` is the artist's parameter; the GGX width is α = roughness² (Blender,
//!   UsdPreviewSurface).
//! - Colours are linear Rec.709 RGB.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A complete scene.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SceneDesc {
    /// The camera.
    pub camera: CameraDesc,
    /// Output resolution and pixel filter.
    #[serde(default)]
    pub film: FilmDesc,
    /// Which light-transport algorithm and its settings.
    #[serde(default)]
    pub integrator: IntegratorDesc,
    /// Sample count, sequence and seed.
    #[serde(default)]
    pub sampler: SamplerDesc,
    /// Named textures that materials and lights refer to.
    #[serde(default)]
    pub textures: Vec<TextureDesc>,
    /// Named materials.
    #[serde(default)]
    pub materials: Vec<MaterialDesc>,
    /// Named triangle meshes, in object space.
    #[serde(default)]
    pub meshes: Vec<MeshDesc>,
    /// Placements of meshes in the world; a mesh placed several times is stored once.
    #[serde(default)]
    pub instances: Vec<InstanceDesc>,
    /// Light sources that are not emissive geometry.
    #[serde(default)]
    pub lights: Vec<LightDesc>,
    /// What rays that leave the scene see.
    #[serde(default)]
    pub world: WorldDesc,
}

/// How a camera's field of view is measured.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FovAxis {
    /// Along the image width.
    X,
    /// Along the image height.
    Y,
    /// Along the longer image side (Blender's sensor fit "Auto").
    #[default]
    Larger,
    /// Along the shorter image side.
    Smaller,
}

/// Where the camera is.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Placement {
    /// Eye point, target point and up vector.
    LookAt {
        /// Eye position.
        origin: [f32; 3],
        /// Point looked at.
        target: [f32; 3],
        /// Up direction (need not be orthogonal to the view direction).
        up: [f32; 3],
    },
    /// A world-from-camera matrix (row-major, column vectors).
    Matrix([f32; 16]),
}

impl Default for Placement {
    fn default() -> Self {
        Placement::LookAt { origin: [0.0, -5.0, 1.0], target: [0.0, 0.0, 1.0], up: [0.0, 0.0, 1.0] }
    }
}

/// How a camera maps the image to rays.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Projection {
    /// Rays from one point (or a thin lens) through the image: `fov_deg` sets the view.
    #[default]
    Perspective,
    /// Parallel rays along the view axis from the image rectangle itself: `ortho_size` sets
    /// the view, a pixel covers a fixed area of scene (its footprint is spatial, not
    /// angular). No thin lens; `bdpt` refuses it (light tracing needs a camera that rays from
    /// the scene can reach, and parallel rays are a delta direction: docs/usd.md).
    Orthographic,
}

/// A perspective (pinhole or thin lens) or orthographic camera.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    /// Placement in the world.
    #[serde(default)]
    pub placement: Placement,
    /// Perspective or orthographic.
    #[serde(default, skip_serializing_if = "is_default")]
    pub projection: Projection,
    /// Full field of view in degrees, along `fov_axis` (perspective).
    #[serde(default = "default_fov")]
    pub fov_deg: f32,
    /// Full extent of the view along `fov_axis`, in scene units (orthographic).
    #[serde(default = "one")]
    pub ortho_size: f32,
    /// Which image side the field of view (or `ortho_size`) spans.
    #[serde(default)]
    pub fov_axis: FovAxis,
    /// Film shift as a fraction of the `fov_axis` extent (Blender's shift_x, shift_y).
    #[serde(default)]
    pub shift: [f32; 2],
    /// Thin-lens aperture radius in scene units; 0 is a pinhole.
    #[serde(default)]
    pub lens_radius: f32,
    /// Distance to the plane in focus, in scene units (used when `lens_radius > 0`).
    #[serde(default = "one")]
    pub focus_distance: f32,
    /// Near clip distance along the ray.
    #[serde(default)]
    pub near_clip: f32,
    /// Far clip distance along the ray (absent = unbounded).
    #[serde(default)]
    pub far_clip: Option<f32>,
}

impl Default for CameraDesc {
    fn default() -> Self {
        CameraDesc {
            placement: Placement::default(),
            projection: Projection::Perspective,
            fov_deg: default_fov(),
            ortho_size: 1.0,
            fov_axis: FovAxis::default(),
            shift: [0.0; 2],
            lens_radius: 0.0,
            focus_distance: 1.0,
            near_clip: 0.0,
            far_clip: None,
        }
    }
}

/// The reconstruction filter of a pixel.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum FilterDesc {
    /// A box of half-width `radius` pixels (0.5 is one pixel wide).
    Box {
        /// Half-width in pixels.
        #[serde(default = "half")]
        radius: f32,
    },
    /// A truncated Gaussian of standard deviation `sigma` pixels, cut at `radius`.
    Gaussian {
        /// Truncation radius in pixels.
        #[serde(default = "one_and_half")]
        radius: f32,
        /// Standard deviation in pixels.
        #[serde(default = "half")]
        sigma: f32,
    },
}

impl Default for FilterDesc {
    fn default() -> Self {
        FilterDesc::Box { radius: 0.5 }
    }
}

/// Resolution and pixel filter.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FilmDesc {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Pixel filter.
    #[serde(default)]
    pub filter: FilterDesc,
    /// Optional render region `[x0, y0, x1, y1)` in pixels, row 0 at the top.
    #[serde(default)]
    pub crop: Option<[u32; 4]>,
}

impl Default for FilmDesc {
    fn default() -> Self {
        FilmDesc { width: 256, height: 256, filter: FilterDesc::default(), crop: None }
    }
}

/// The light-transport algorithm.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorKind {
    /// Unidirectional path tracing with next-event estimation and MIS; textures are filtered
    /// with ray differentials (Igehy 1999 through specular chains, pbrt-v4's camera-based
    /// approximation after rough bounces): the paper's baseline.
    #[default]
    Pt,
    /// Covariance path tracing: `pt` with the pixel filter's covariance carried along the path
    /// and every lookup prefiltered over the predicted footprint (Belcour et al. 2017, §4).
    Cpt,
    /// Bidirectional path tracing (Veach 1997 ch. 10): light and camera subpaths joined by
    /// every connection strategy, light tracing to the camera included, weighted by the power
    /// heuristic. Point texture lookups.
    Bdpt,
    /// Covariance bidirectional path tracing (Belcour et al. 2017, §5–6): `bdpt` with
    /// covariance carried along both subpaths and the two ends of every connection
    /// prefiltered over the merged eye/light footprint (the paper's Eq. 14).
    Cbdpt,
    /// Chosen from what the scene contains (DESIGN.md §6); the choice and its reason are in
    /// the render statistics.
    Auto,
}

impl IntegratorKind {
    /// The name used in scene files and on command lines.
    pub fn name(self) -> &'static str {
        match self {
            IntegratorKind::Pt => "pt",
            IntegratorKind::Cpt => "cpt",
            IntegratorKind::Bdpt => "bdpt",
            IntegratorKind::Cbdpt => "cbdpt",
            IntegratorKind::Auto => "auto",
        }
    }
}

/// Integrator settings.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct IntegratorDesc {
    /// Algorithm.
    #[serde(default, rename = "type")]
    pub kind: IntegratorKind,
    /// Longest path in segments (1 = direct visibility of emitters only).
    #[serde(default = "default_max_depth")]
    pub max_depth: u32,
    /// Depth from which Russian roulette may end paths.
    #[serde(default = "default_rr_depth")]
    pub rr_depth: u32,
    /// Clamp on a sample's luminance (0 = off, the default: clamping biases).
    #[serde(default)]
    pub clamp: f32,
    /// Prefilter texture lookups over the footprint (ray differentials for `pt`, the
    /// covariance footprint for `cpt`). Off: point lookups; `cpt` still traces covariance and
    /// writes the footprint passes (its cost alone is then measurable).
    #[serde(default = "default_true")]
    pub filter_textures: bool,
    /// Which footprint `cbdpt` filters the two ends of a connection with (the variants of the
    /// paper's Fig. 9; anything but the default is for comparisons).
    #[serde(default)]
    pub connection_footprint: ConnectionFootprint,
}

/// The footprint at the two vertices a bidirectional connection joins (Belcour et al. 2017,
/// Fig. 9 and §5.4).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ConnectionFootprint {
    /// The restricted sum of the eye and the light covariance (Eq. 14): the eye footprint
    /// intersected with the light footprint conditioned on the next light vertex.
    #[default]
    Merged,
    /// The eye footprint alone at both ends (the paper's "simple extension").
    Eye,
    /// No re-filtering: each end keeps the footprint of its own subpath (the naive
    /// connection that over-blurs light vertices).
    OneSided,
}

fn default_true() -> bool {
    true
}

impl Default for IntegratorDesc {
    fn default() -> Self {
        IntegratorDesc {
            kind: IntegratorKind::Pt,
            max_depth: default_max_depth(),
            rr_depth: default_rr_depth(),
            clamp: 0.0,
            filter_textures: true,
            connection_footprint: ConnectionFootprint::Merged,
        }
    }
}

/// The sample sequence.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SamplerKind {
    /// Owen-scrambled Sobol (low discrepancy).
    #[default]
    Sobol,
    /// Independent uniform random numbers.
    Independent,
}

/// Sampling settings.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SamplerDesc {
    /// Sequence.
    #[serde(default, rename = "type")]
    pub kind: SamplerKind,
    /// Samples per pixel.
    #[serde(default = "default_spp")]
    pub spp: u32,
    /// Seed; equal seeds give equal images whatever the thread count.
    #[serde(default)]
    pub seed: u64,
}

impl Default for SamplerDesc {
    fn default() -> Self {
        SamplerDesc { kind: SamplerKind::Sobol, spp: default_spp(), seed: 0 }
    }
}

/// How an image is decoded before any filtering.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ColorSpace {
    /// sRGB-encoded colour: decoded with the sRGB EOTF (8-bit files are usually this).
    #[default]
    Srgb,
    /// Already linear colour.
    Linear,
    /// Non-colour data (normal, roughness, height maps): used as stored.
    Raw,
}

/// Texture lookup filter.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum TexFilter {
    /// The texel under the lookup.
    Nearest,
    /// Bilinear interpolation of the four nearest texels.
    #[default]
    Bilinear,
    /// Bilinear at the two mip levels around the footprint's width, blended (`"trilinear"`).
    Trilinear,
    /// Elliptical Gaussian over the footprint on a mip level (Heckbert 1986; `"ewa"`).
    Ewa,
}

/// What happens outside [0,1]².
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum WrapMode {
    /// Tile.
    #[default]
    Repeat,
    /// Extend the border texel.
    Clamp,
    /// Tile with every other copy mirrored.
    Mirror,
    /// Zero outside (every stored channel; an image without alpha keeps alpha 1). Filters
    /// that straddle the border average the image with the zeros (UsdUVTexture `black`).
    /// Displacement, which reads raw texels, clamps instead.
    Black,
}

/// Where an image's texels come from.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ImageSource {
    /// A file, relative to the scene file's folder unless absolute.
    Path(String),
    /// Texels in memory: row-major, row 0 at the top, `channels` floats per texel.
    Inline {
        /// Width in texels.
        width: u32,
        /// Height in texels.
        height: u32,
        /// Channels per texel (1, 3 or 4).
        channels: u32,
        /// The texel values, already in [0,1] encoded units for `srgb`, or linear.
        data: Vec<f32>,
    },
}

/// A named texture.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum TextureDesc {
    /// An image.
    Image {
        /// Name materials refer to.
        name: String,
        /// Texel source.
        source: ImageSource,
        /// Decoding.
        #[serde(default)]
        color_space: ColorSpace,
        /// Lookup filter.
        #[serde(default)]
        filter: TexFilter,
        /// Wrap mode along u (and along v unless `wrap_v` is given).
        #[serde(default)]
        wrap: WrapMode,
        /// Wrap mode along v (absent = `wrap`). Normal and height maps use `wrap` on both axes.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        wrap_v: Option<WrapMode>,
        /// uv scale applied before lookup.
        #[serde(default = "unit2")]
        uv_scale: [f32; 2],
        /// Counter-clockwise rotation of the scaled uv about the origin, in degrees (applied
        /// after `uv_scale`, before `uv_offset`: UsdTransform2d's order). The lookup footprint
        /// goes through the same linear map. Colour and scalar inputs only (normal and height
        /// maps must have 0).
        #[serde(default, skip_serializing_if = "is_zero")]
        uv_rotation_deg: f32,
        /// uv offset applied after scaling (and rotating).
        #[serde(default)]
        uv_offset: [f32; 2],
    },
    /// A UDIM set: image tiles side by side in uv. Tile 1001 + ⌊u⌋ + 10 ⌊v⌋ covers
    /// [⌊u⌋, ⌊u⌋ + 1) × [⌊v⌋, ⌊v⌋ + 1) with its own resolution and pyramid; a lookup reads
    /// the tile under its (transformed) uv, clamped at the tile's border, and `missing` where
    /// there is no tile (u outside [0, 10), v < 0, or a tile number absent from `tiles`).
    /// Colour and scalar inputs only.
    Udim {
        /// Name materials refer to.
        name: String,
        /// The tiles present.
        tiles: Vec<UdimTile>,
        /// Decoding (every tile).
        #[serde(default)]
        color_space: ColorSpace,
        /// Lookup filter (every tile).
        #[serde(default)]
        filter: TexFilter,
        /// RGBA value where there is no tile.
        #[serde(default)]
        missing: [f32; 4],
        /// uv scale applied before lookup.
        #[serde(default = "unit2")]
        uv_scale: [f32; 2],
        /// Rotation in degrees, as for `image`.
        #[serde(default, skip_serializing_if = "is_zero")]
        uv_rotation_deg: f32,
        /// uv offset applied after scaling and rotating.
        #[serde(default)]
        uv_offset: [f32; 2],
    },
    /// A procedural checkerboard of `checks` × `checks` squares per uv unit.
    Checker {
        /// Name materials refer to.
        name: String,
        /// Colour of the square containing uv (0,0).
        color0: [f32; 3],
        /// The other colour.
        color1: [f32; 3],
        /// Squares per uv unit along u and v.
        checks: [f32; 2],
    },
}

/// One tile of a [`TextureDesc::Udim`] set.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct UdimTile {
    /// Tile number, 1001 + column + 10 · row (column in 0..10).
    pub tile: u32,
    /// Texel source.
    pub source: ImageSource,
}

impl UdimTile {
    /// The tile's (column, row) in uv units: 1001 → (0, 0), 1012 → (1, 1).
    pub fn cell(&self) -> Option<(u32, u32)> {
        let k = self.tile.checked_sub(1001)?;
        Some((k % 10, k / 10))
    }
}

impl TextureDesc {
    /// The texture's name.
    pub fn name(&self) -> &str {
        match self {
            TextureDesc::Image { name, .. }
            | TextureDesc::Udim { name, .. }
            | TextureDesc::Checker { name, .. } => name,
        }
    }
}

/// A colour-valued material input: a constant or a texture.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum ColorInput {
    /// Grey constant.
    Grey(f32),
    /// RGB constant.
    Rgb([f32; 3]),
    /// A texture, optionally scaled and offset: scale · texel + bias per channel
    /// (UsdUVTexture's scale and bias).
    Texture {
        /// Texture name.
        texture: String,
        /// Multiplier.
        #[serde(default = "unit3")]
        scale: [f32; 3],
        /// Added after the multiplier (not on emission, which takes `scale` only).
        #[serde(default, skip_serializing_if = "is_zero3")]
        bias: [f32; 3],
    },
    /// An output of the material's pattern graph (`crate::graph`).
    Node(crate::graph::LinkDesc),
}

/// A scalar material input: a constant or one channel of a texture.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum FloatInput {
    /// Constant.
    Value(f32),
    /// A texture channel, optionally scaled and offset: scale · texel + bias.
    Texture {
        /// Texture name.
        texture: String,
        /// Channel index (0 = R).
        #[serde(default)]
        channel: u32,
        /// Multiplier.
        #[serde(default = "one")]
        scale: f32,
        /// Added after the multiplier.
        #[serde(default, skip_serializing_if = "is_zero")]
        bias: f32,
    },
    /// An output of the material's pattern graph (`crate::graph`).
    Node(crate::graph::LinkDesc),
}

/// Conductor Fresnel parameters.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ConductorFresnel {
    /// Schlick's approximation with normal-incidence reflectance `f0` (1 = perfect mirror).
    Schlick(ColorInput),
    /// Complex index of refraction η + ik per channel (exact conductor Fresnel).
    Complex {
        /// Real part.
        eta: [f32; 3],
        /// Imaginary part (absorption).
        k: [f32; 3],
    },
    /// The same reflectance at every angle (Blender's Glossy BSDF: its colour).
    Constant(ColorInput),
}

impl ConductorFresnel {
    /// The colour input (Schlick's F0 or the constant), if the Fresnel has one.
    pub fn color(&self) -> Option<&ColorInput> {
        match self {
            ConductorFresnel::Schlick(c) | ConductorFresnel::Constant(c) => Some(c),
            ConductorFresnel::Complex { .. } => None,
        }
    }
}

/// How the diffuse base of a `principled` material sits under its specular layer.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Layering {
    /// Weighted by the Fresnel transmittance in and out (reciprocal; the default).
    #[default]
    Fresnel,
    /// Weighted by one minus the specular layer's albedo from the viewer (Blender Cycles'
    /// Principled BSDF, OpenPBR): energy-conserving for a white base.
    Albedo,
}

fn is_fresnel_layering(l: &Layering) -> bool {
    *l == Layering::Fresnel
}

/// The scattering model of a material.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum BsdfDesc {
    /// Lambertian reflection.
    Diffuse {
        /// Albedo.
        reflectance: ColorInput,
    },
    /// A metal: GGX microfacets, smooth when roughness is 0.
    Conductor {
        /// Artist roughness (α = roughness²).
        #[serde(default)]
        roughness: FloatInput,
        /// Anisotropy in [0, 1): α_u = α / (1 − 0.9 a)^½, α_v = α (1 − 0.9 a)^½.
        #[serde(default)]
        anisotropy: f32,
        /// Fresnel model.
        fresnel: ConductorFresnel,
        /// Add the energy of multiple scattering between microfacets (Blender's "Multiscatter
        /// GGX"; covray_bsdf::multiscatter).
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        multiscatter: bool,
    },
    /// Glass-like reflection and refraction, smooth when roughness is 0.
    Dielectric {
        /// Artist roughness (α = roughness²).
        #[serde(default)]
        roughness: FloatInput,
        /// Interior index of refraction (exterior is 1).
        #[serde(default = "default_ior")]
        ior: f32,
        /// Multiplier on transmitted light.
        #[serde(default = "white")]
        transmittance: ColorInput,
    },
    /// The layered model that Blender's Principled BSDF and UsdPreviewSurface map onto: a
    /// diffuse base under a dielectric GGX specular layer, blended with a metal by `metallic`
    /// and with a rough glass by `transmission`.
    Principled {
        /// Base colour (diffuse albedo; metal F0).
        base_color: ColorInput,
        /// Metal weight in [0, 1].
        #[serde(default)]
        metallic: FloatInput,
        /// Artist roughness (α = roughness²).
        #[serde(default = "half_input")]
        roughness: FloatInput,
        /// Index of refraction of the specular layer.
        #[serde(default = "default_ior")]
        ior: f32,
        /// Scale of the dielectric F0 (Blender's Specular IOR Level; 0.5 keeps the IOR's F0).
        #[serde(default = "half")]
        specular: f32,
        /// Tints dielectric specular towards the base colour (0 = white).
        #[serde(default)]
        specular_tint: f32,
        /// Glass weight in [0, 1].
        #[serde(default)]
        transmission: FloatInput,
        /// Add the energy of multiple scattering to the metal and specular lobes.
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        multiscatter: bool,
        /// How the diffuse base sits under the specular layer.
        #[serde(default, skip_serializing_if = "is_fresnel_layering")]
        layering: Layering,
        /// A clear coat over the whole model (absent: none).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        coat: Option<Box<CoatDesc>>,
    },
}

/// A dielectric clear coat over a `principled` material (Blender's Principled Coat): a GGX
/// reflection layer that reflects `weight` times its albedo and tints what passes through
/// (covray_bsdf::coat).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CoatDesc {
    /// Weight in [0, 1].
    pub weight: FloatInput,
    /// Artist roughness (α = roughness²); Blender's default 0.03.
    #[serde(default = "coat_roughness")]
    pub roughness: FloatInput,
    /// Index of refraction (≥ 1).
    #[serde(default = "default_ior")]
    pub ior: f32,
    /// Colour of light that passes through the coat and back at normal incidence.
    #[serde(default = "white")]
    pub tint: ColorInput,
}

fn coat_roughness() -> FloatInput {
    FloatInput::Value(0.03)
}

/// A named material.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MaterialDesc {
    /// Name instances refer to.
    pub name: String,
    /// Scattering.
    pub bsdf: BsdfDesc,
    /// Emitted radiance (linear RGB, multiplied by `emission_strength`); absent = not emissive.
    #[serde(default)]
    pub emission: Option<ColorInput>,
    /// Emission multiplier.
    #[serde(default = "one")]
    pub emission_strength: f32,
    /// Emit from both faces (Blender's behaviour) rather than only the front face.
    #[serde(default)]
    pub emission_two_sided: bool,
    /// Shade back faces like front faces (no effect on transmissive lobes).
    #[serde(default = "yes")]
    pub two_sided: bool,
    /// A tangent-space normal map (absent = the interpolated normal is used as is).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal_map: Option<NormalMapDesc>,
    /// A height map that displaces the geometry at scene build (absent = no displacement).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub displacement: Option<DisplacementDesc>,
    /// Coverage α in [0, 1] (absent = opaque). With `opacity_threshold` 0 a hit is a
    /// stochastic pass-through: the surface scatters with probability α and lets the path
    /// continue unchanged otherwise (the path's expectation is α · surface + (1 − α) ·
    /// behind). With a threshold > 0 it is a cutout: α < threshold passes, else opaque.
    /// Camera and scattered paths see through; shadow rays are still blocked (docs/usd.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub opacity: Option<FloatInput>,
    /// Cutout threshold (UsdPreviewSurface opacityThreshold); 0 = fractional opacity.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub opacity_threshold: f32,
    /// The pattern graph the inputs may link to (`crate::graph`; empty = none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub nodes: Vec<crate::graph::NodeDesc>,
    /// The shading normal from the pattern graph: a link to a vector output (a `bump` node's
    /// `normal`); absent = the interpolated normal. Exclusive with `normal_map`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal: Option<crate::graph::LinkDesc>,
    /// Blender Cycles' bump map correction under a `normal` or `normal_map`: light beyond the
    /// smooth surface's terminator is dropped and a diffuse lobe fades towards it (Conty
    /// Estevez et al. 2019; docs/conventions.md, "Normal maps"). Off by default; the Blender
    /// export sets it from the material's setting (on in Blender).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub bump_correction: bool,
}

impl MaterialDesc {
    /// A grey diffuse material named `name` with every other field at its default.
    pub fn diffuse(name: &str, grey: f32) -> MaterialDesc {
        MaterialDesc {
            name: name.into(),
            bsdf: BsdfDesc::Diffuse { reflectance: ColorInput::Grey(grey) },
            emission: None,
            emission_strength: 1.0,
            emission_two_sided: false,
            two_sided: true,
            normal_map: None,
            displacement: None,
            opacity: None,
            opacity_threshold: 0.0,
            nodes: Vec::new(),
            normal: None,
            bump_correction: false,
        }
    }

    /// Every normal map the material reads, as (texture, flip_y, filtering): its `normal_map`
    /// and its graph's `normal_map` nodes.
    pub fn normal_maps(&self) -> Vec<(&str, bool, NormalFiltering)> {
        let mut out: Vec<(&str, bool, NormalFiltering)> =
            self.normal_map.iter().map(|nm| (nm.texture.as_str(), nm.flip_y, nm.filtering)).collect();
        for n in self.nodes.iter().filter(|n| n.kind == "normal_map") {
            let flip = n.params.get("flip_y").and_then(|v| v.as_bool()).unwrap_or(false);
            let filtering = match n.params.get("filtering").and_then(|v| v.as_str()) {
                Some("toksvig") => NormalFiltering::Toksvig,
                _ => NormalFiltering::Lean,
            };
            out.push((n.text("texture"), flip, filtering));
        }
        out
    }
}

/// A tangent-space normal map (docs/conventions.md, "Normal maps").
///
/// Texels are data: they are read raw whatever the texture's `color_space`, and a texel
/// (r, g, b) is the tangent-space normal (2r − 1, 2g − 1, 2b − 1) in the frame (T, B, N) of
/// the surface: T the mesh tangent (MikkTSpace when the mesh has none), B = w · N × T with w
/// the bitangent sign, N the interpolated normal. Green is +B (OpenGL / Blender / USD);
/// `flip_y` reads DirectX maps (green is −B). The texture's `filter` chooses the lookup:
/// `nearest` and `bilinear` read the map at a point, `trilinear` and `ewa` filter its slope
/// moments over the lookup footprint (LEAN) and widen the glossy lobes accordingly.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NormalMapDesc {
    /// Image texture name.
    pub texture: String,
    /// Multiplier on the tangent-space slopes (n_x/n_z, n_y/n_z): 0 is flat, 1 the map as
    /// authored, above 1 exaggerated.
    #[serde(default = "one")]
    pub strength: f32,
    /// The map's green channel points along −B (DirectX convention).
    #[serde(default)]
    pub flip_y: bool,
    /// How a footprint over the map becomes a lobe.
    #[serde(default)]
    pub filtering: NormalFiltering,
}

/// How a normal map is prefiltered (THEORY.md §8.2).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "snake_case")]
pub enum NormalFiltering {
    /// LEAN (Olano & Baker 2010): the five slope moments are mipped, so a footprint gives a
    /// mean normal and an anisotropic slope covariance (five floats per texel).
    #[default]
    Lean,
    /// Toksvig 2005: the unnormalized normals are mipped, and the shortening of their mean
    /// gives an isotropic slope variance (three floats per texel; the cheap fallback).
    Toksvig,
}

/// Displacement by a scalar height map along the interpolated normal, applied at scene build
/// (docs/conventions.md, "Displacement"). The surface moves by (h − `midlevel`) · `scale`
/// scene units (object space), h the texel value (channel 0, read raw), as Blender's
/// Displacement node does.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DisplacementDesc {
    /// Image texture name (the height map).
    pub texture: String,
    /// The height value that does not move the surface.
    #[serde(default = "half")]
    pub midlevel: f32,
    /// Scene units per unit of height.
    #[serde(default = "one")]
    pub scale: f32,
    /// Cap on the triangles of one displaced mesh after dicing (absent = 2²⁰ = 1048576).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_triangles: Option<u64>,
}

/// The triangle budget of a displaced mesh when [`DisplacementDesc::max_triangles`] is absent.
pub const DEFAULT_DISPLACEMENT_TRIANGLES: u64 = 1 << 20;

/// A triangle mesh in object space.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MeshDesc {
    /// Name instances refer to.
    pub name: String,
    /// Vertex positions, xyz per vertex.
    pub positions: Vec<f32>,
    /// Triangle corner indices, three per triangle.
    pub indices: Vec<u32>,
    /// Optional per-vertex shading normals, xyz per vertex.
    #[serde(default)]
    pub normals: Option<Vec<f32>>,
    /// Optional per-vertex texture coordinates, uv per vertex.
    #[serde(default)]
    pub uvs: Option<Vec<f32>>,
    /// Optional per-vertex tangents, xyzw per vertex (w = bitangent sign, MikkTSpace).
    #[serde(default)]
    pub tangents: Option<Vec<f32>>,
    /// Optional per-triangle index into the instance's material list.
    #[serde(default)]
    pub face_materials: Option<Vec<u32>>,
    /// Named per-vertex attributes, three values per vertex (a colour, a vector, or a float
    /// repeated), read by the pattern graph's `attribute` node; the name "" is the mesh's
    /// default colour (Blender's active render colour attribute, USD's displayColor).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub attributes: BTreeMap<String, Vec<f32>>,
}

impl MeshDesc {
    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len() / 3
    }
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
}

/// One placement of a mesh.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InstanceDesc {
    /// Optional name for messages (an object or prim path).
    #[serde(default)]
    pub name: Option<String>,
    /// Mesh name.
    pub mesh: String,
    /// Material names, indexed by the mesh's `face_materials` (one entry when absent).
    pub materials: Vec<String>,
    /// World-from-object matrix (row-major, column vectors).
    #[serde(default = "identity16")]
    pub world_from_object: [f32; 16],
}

/// A light that is not emissive geometry. Radiometric quantities are linear RGB, in W-like
/// units consistent with the scene's radiance scale.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum LightDesc {
    /// An isotropic point source of radiant intensity `intensity` (W/sr). With `radius` > 0 it
    /// is a sphere of uniform radiance `intensity / (π radius²)` (the same intensity seen from
    /// afar, the same power); rays do not hit it (it lights the scene, as a point light does).
    Point {
        /// Position (the sphere's centre).
        position: [f32; 3],
        /// Radiant intensity.
        intensity: [f32; 3],
        /// Radius of the emitting sphere; 0 is a delta point light.
        #[serde(default)]
        radius: f32,
        /// Blender's Soft Falloff: with `radius` > 0 the light is a disk of that radius facing
        /// each lit point (radiance `intensity / (π radius²)`), so a facing surface at distance
        /// d receives intensity / (d² + radius²) instead of the sphere's intensity / d².
        /// Bidirectional integrators render it as the sphere (a light path needs an emitter
        /// that does not depend on where the light lands; reported).
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        soft_falloff: bool,
    },
    /// A point source restricted to a cone, with a smooth falloff (pbrt-v4 `SpotLight`).
    Spot {
        /// Position.
        position: [f32; 3],
        /// Axis of the cone.
        direction: [f32; 3],
        /// Radiant intensity on the axis.
        intensity: [f32; 3],
        /// Full cone angle in degrees.
        cone_angle_deg: f32,
        /// Width of the falloff at the cone edge, in degrees.
        #[serde(default)]
        cone_delta_deg: f32,
        /// Radius of the emitting sphere (radiance `intensity / (π radius²)` on the axis, the
        /// cone applied to each ray's direction); 0 is a delta spot light.
        #[serde(default)]
        radius: f32,
        /// Blender's Soft Falloff, as for a point light.
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        soft_falloff: bool,
    },
    /// A light at infinity (sun), delta when `angle_deg` is 0; otherwise a disk of uniform
    /// radiance `irradiance / (π sin²(angle/2))` subtending the cone of full angle `angle_deg`
    /// around `-direction`, seen by rays that escape the scene in it.
    Distant {
        /// Direction the light travels (from the light into the scene).
        direction: [f32; 3],
        /// Irradiance on a surface facing the light (W/m²), whatever the angle.
        irradiance: [f32; 3],
        /// Full angular diameter in degrees, in [0, 180); 0 is a delta light.
        #[serde(default)]
        angle_deg: f32,
    },
}

/// The environment: what a ray that leaves the scene sees.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum WorldDesc {
    /// Black.
    #[default]
    None,
    /// Uniform radiance from every direction.
    Constant {
        /// Radiance.
        radiance: [f32; 3],
    },
    /// A lat-long (equirectangular) image, importance sampled. Oriented as Blender's
    /// Environment Texture: the top row is +Z, the image centre looks along +X, and u grows
    /// clockwise seen from above (towards −Y).
    Environment {
        /// Texture name (an image texture, linear).
        texture: String,
        /// Radiance multiplier.
        #[serde(default = "one")]
        strength: f32,
        /// Rotation about +Z in degrees.
        #[serde(default)]
        rotation_deg: f32,
    },
}

fn one() -> f32 {
    1.0
}
fn default_fov() -> f32 {
    40.0
}
fn is_zero(v: &f32) -> bool {
    *v == 0.0
}
fn is_zero3(v: &[f32; 3]) -> bool {
    *v == [0.0; 3]
}
fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}
fn half() -> f32 {
    0.5
}
fn one_and_half() -> f32 {
    1.5
}
fn yes() -> bool {
    true
}
fn unit2() -> [f32; 2] {
    [1.0; 2]
}
fn unit3() -> [f32; 3] {
    [1.0; 3]
}
fn white() -> ColorInput {
    ColorInput::Grey(1.0)
}
fn half_input() -> FloatInput {
    FloatInput::Value(0.5)
}
fn default_ior() -> f32 {
    1.5
}
fn default_max_depth() -> u32 {
    8
}
fn default_rr_depth() -> u32 {
    5
}
fn default_spp() -> u32 {
    16
}
/// The identity matrix in the row-major layout.
pub fn identity16() -> [f32; 16] {
    [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]
}

impl Default for FloatInput {
    fn default() -> Self {
        FloatInput::Value(0.0)
    }
}
