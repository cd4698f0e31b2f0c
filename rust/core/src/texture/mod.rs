//! Textures evaluated at a surface point.
//!
//! A lookup takes a [`TexCtx`] carrying the uv footprint; where that footprint comes from (ray
//! differentials or covariance) is the integrator's business, not the texture's.
//! [`TexFilter::Trilinear`] and [`TexFilter::Ewa`] read it through a [`MipMap`] built with the
//! texture; `Nearest` and `Bilinear` ignore it.

pub mod bench;
mod checker;
mod ewa;
mod footprint;
mod image;
mod mipmap;
mod normal_map;

pub use ewa::{EWA_BILINEAR_SIGMA, EWA_MAX_ANISOTROPY, EWA_MINOR_TEXELS, EWA_RADIUS};
pub use footprint::{TexCtx, UvCovariance};
pub use image::{Image, ImageError};
pub use mipmap::{MipMap, downsample};
pub use normal_map::{NZ_MIN, NormalMap, SlopeStats, slope_moments, texel_slope, toksvig};

use covray_math::{Rgb, Vec2};
use covray_scene::{TexFilter, WrapMode};
use std::sync::Arc;

/// Texel index `i` wrapped into `0..n` by `wrap` (for readers of raw texels).
#[inline]
pub fn wrap_texel(i: i64, n: u32, wrap: WrapMode) -> u32 {
    image::wrap_index(i, n, wrap)
}

/// An image placed in uv space.
#[derive(Clone, Debug)]
pub struct ImageTexture {
    /// Linear texels.
    pub image: Arc<Image>,
    /// Lookup filter.
    pub filter: TexFilter,
    /// Wrap mode.
    pub wrap: WrapMode,
    /// uv scale.
    pub scale: Vec2,
    /// uv offset.
    pub offset: Vec2,
    /// The pyramid, built for the filters that read one (trilinear, EWA).
    pub mip: Option<Arc<MipMap>>,
}

impl ImageTexture {
    /// Places `image` in uv space, building its pyramid if `filter` needs one.
    pub fn new(image: Arc<Image>, filter: TexFilter, wrap: WrapMode, scale: Vec2, offset: Vec2) -> Self {
        let mip = matches!(filter, TexFilter::Trilinear | TexFilter::Ewa)
            .then(|| Arc::new(MipMap::new(image.clone())));
        ImageTexture { image, filter, wrap, scale, offset, mip }
    }
}

/// A texture.
#[derive(Clone, Debug)]
pub enum Texture {
    /// An image.
    Image(ImageTexture),
    /// A procedural checkerboard.
    Checker {
        /// Colour of the square at uv (0, 0).
        c0: Rgb,
        /// The other colour.
        c1: Rgb,
        /// Squares per uv unit.
        checks: Vec2,
    },
    /// A normal map's slope pyramid (materials read it with [`NormalMap::stats`]; `eval`
    /// returns the filtered mean normal encoded as a colour, (n + 1)/2).
    NormalMap(NormalMap),
}

impl Texture {
    /// RGBA value at `ctx` (alpha 1 where the source has none).
    #[inline]
    pub fn eval(&self, ctx: &TexCtx) -> [f32; 4] {
        match self {
            Texture::Image(t) => {
                let st = ctx.uv * t.scale + t.offset;
                let wrap = [t.wrap; 2];
                match (t.filter, &t.mip) {
                    (TexFilter::Nearest, _) => t.image.nearest(st, wrap),
                    (TexFilter::Trilinear, Some(m)) => {
                        m.trilinear(st, ctx.duvdx * t.scale, ctx.duvdy * t.scale, wrap)
                    }
                    (TexFilter::Ewa, Some(m)) => m.ewa(st, ctx.duvdx * t.scale, ctx.duvdy * t.scale, wrap),
                    _ => t.image.bilinear(st, wrap),
                }
            }
            Texture::Checker { c0, c1, checks } => {
                let v = checker::eval(*c0, *c1, *checks, ctx);
                [v.x, v.y, v.z, 1.0]
            }
            Texture::NormalMap(m) => {
                let n = m.stats(ctx).mean_normal();
                [0.5 * (n.x + 1.0), 0.5 * (n.y + 1.0), 0.5 * (n.z + 1.0), 1.0]
            }
        }
    }

    /// RGB value at `ctx`.
    #[inline]
    pub fn eval_rgb(&self, ctx: &TexCtx) -> Rgb {
        let v = self.eval(ctx);
        Rgb::new(v[0], v[1], v[2])
    }
}

impl Texture {
    /// True when lookups read the footprint (trilinear, EWA, the filtered checker); nearest
    /// and bilinear lookups ignore it.
    pub fn uses_footprint(&self) -> bool {
        match self {
            Texture::Image(t) => t.mip.is_some(),
            Texture::Checker { .. } => true,
            Texture::NormalMap(m) => matches!(m.filter, TexFilter::Trilinear | TexFilter::Ewa),
        }
    }

    /// Texels (or checker squares) per uv unit along u and v, for reporting footprints in
    /// texels (the `footprint_texels` pass).
    pub fn texels_per_uv(&self) -> [f32; 2] {
        match self {
            Texture::Image(t) => {
                [t.image.width as f32 * t.scale.x.abs(), t.image.height as f32 * t.scale.y.abs()]
            }
            Texture::Checker { checks, .. } => [checks.x.abs(), checks.y.abs()],
            Texture::NormalMap(m) => {
                let b = m.pyramid.level(0);
                [b.width as f32 * m.scale.x.abs(), b.height as f32 * m.scale.y.abs()]
            }
        }
    }
}
