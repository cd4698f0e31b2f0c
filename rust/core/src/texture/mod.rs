//! Textures evaluated at a surface point.
//!
//! A lookup takes a [`TexCtx`] carrying the uv footprint; where that footprint comes from (ray
//! differentials or covariance) is the integrator's business, not the texture's.
//! [`TexFilter::Trilinear`] and [`TexFilter::Ewa`] read it through a [`MipMap`] built with the
//! texture; `Nearest` and `Bilinear` ignore it.
//!
//! An image is placed in uv by the affine map st = offset + R(θ) (scale ∘ uv) ([`UvTransform`],
//! UsdTransform2d's order: scale, rotate, translate); the footprint's derivative vectors go
//! through its linear part, so the filter's uv covariance becomes M Σ Mᵀ with M = R S. A UDIM
//! set ([`UdimTexture`]) picks the tile under st and looks it up with tile-local coordinates.

pub mod bench;
pub mod cache;
mod checker;
mod ewa;
mod footprint;
mod image;
mod mipmap;
mod normal_map;
pub mod stats;

pub use ewa::{EWA_BILINEAR_SIGMA, EWA_MAX_ANISOTROPY, EWA_MINOR_TEXELS, EWA_RADIUS};
pub use footprint::{TexCtx, UvCovariance};
pub use image::{Image, ImageError, MAX_TEXEL};
pub use mipmap::{MipMap, downsample};
pub use normal_map::{NZ_MIN, NormalMap, SlopeStats, slope_moments, texel_slope, toksvig};

use covray_math::{Rgb, Vec2};
use covray_scene::{TexFilter, WrapMode};
use stats::Kind;
use std::sync::Arc;

/// Texel index `i` wrapped into `0..n` by `wrap` (for readers of raw texels).
#[inline]
pub fn wrap_texel(i: i64, n: u32, wrap: WrapMode) -> u32 {
    image::wrap_index(i, n, wrap)
}

/// The affine uv map of a texture: st = offset + R(θ) (scale ∘ uv).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    /// Per-axis scale, applied first.
    pub scale: Vec2,
    /// (cos θ, sin θ) of the counter-clockwise rotation about the origin, applied second.
    pub rotation: Vec2,
    /// Translation, applied last.
    pub offset: Vec2,
}

impl UvTransform {
    /// The identity.
    pub const IDENTITY: UvTransform = UvTransform { scale: Vec2::ONE, rotation: Vec2::X, offset: Vec2::ZERO };

    /// Scale, then rotate by `rotation_deg` (counter-clockwise), then translate.
    pub fn new(scale: Vec2, rotation_deg: f32, offset: Vec2) -> UvTransform {
        let (s, c) = rotation_deg.to_radians().sin_cos();
        UvTransform { scale, rotation: Vec2::new(c, s), offset }
    }

    /// The linear part M = R S applied to a uv vector (a footprint derivative).
    #[inline(always)]
    pub fn linear(&self, d: Vec2) -> Vec2 {
        let s = d * self.scale;
        let (c, sn) = (self.rotation.x, self.rotation.y);
        Vec2::new(c * s.x - sn * s.y, sn * s.x + c * s.y)
    }

    /// The footprint `cov` through the linear part: M Σ Mᵀ.
    #[inline(always)]
    pub fn map_covariance(&self, cov: &UvCovariance) -> UvCovariance {
        let (c, sn) = (self.rotation.x as f64, self.rotation.y as f64);
        let (sx, sy) = (self.scale.x as f64, self.scale.y as f64);
        cov.mapped([c * sx, -sn * sy], [sn * sx, c * sy])
    }

    /// The transformed coordinate st of `uv`.
    #[inline(always)]
    pub fn apply(&self, uv: Vec2) -> Vec2 {
        self.linear(uv) + self.offset
    }

    /// Texels of a `w` × `h` image per unit of mesh uv along u and along v: the lengths of
    /// ∂texel/∂u and ∂texel/∂v through this map.
    pub fn texels_per_uv(&self, w: f32, h: f32) -> [f32; 2] {
        let (cu, cv) = (self.linear(Vec2::X), self.linear(Vec2::Y));
        [(cu.x * w).hypot(cu.y * h), (cv.x * w).hypot(cv.y * h)]
    }
}

/// An image placed in uv space.
#[derive(Clone, Debug)]
pub struct ImageTexture {
    /// Linear texels.
    pub image: Arc<Image>,
    /// Lookup filter.
    pub filter: TexFilter,
    /// Wrap modes along u and v.
    pub wrap: [WrapMode; 2],
    /// Placement in uv.
    pub uv: UvTransform,
    /// The pyramid, built for the filters that read one (trilinear, EWA).
    pub mip: Option<Arc<MipMap>>,
}

impl ImageTexture {
    /// Places `image` in uv space (scale, then offset; `wrap` on both axes), building its
    /// pyramid if `filter` needs one.
    pub fn new(image: Arc<Image>, filter: TexFilter, wrap: WrapMode, scale: Vec2, offset: Vec2) -> Self {
        let mip = matches!(filter, TexFilter::Trilinear | TexFilter::Ewa)
            .then(|| Arc::new(MipMap::new(image.clone())));
        ImageTexture { image, filter, wrap: [wrap; 2], uv: UvTransform::new(scale, 0.0, offset), mip }
    }

    /// The same texture with wrap mode `wrap_v` along v (`None` keeps the current one).
    pub fn with_wrap_v(mut self, wrap_v: Option<WrapMode>) -> Self {
        if let Some(w) = wrap_v {
            self.wrap[1] = w;
        }
        self
    }

    /// The same texture with its uv placement replaced by `uv`.
    pub fn with_uv(mut self, uv: UvTransform) -> Self {
        self.uv = uv;
        self
    }

    /// The filtered value at image coordinate `st` over the footprint `cov`, both already in
    /// image coordinates.
    #[inline]
    pub fn lookup(&self, st: Vec2, cov: &UvCovariance) -> [f32; 4] {
        match (self.filter, &self.mip) {
            (TexFilter::Nearest, _) => {
                stats::count(Kind::Nearest);
                self.image.nearest(st, self.wrap)
            }
            (TexFilter::Trilinear, Some(m)) => m.trilinear_cov(st, cov, self.wrap),
            (TexFilter::Ewa, Some(m)) => m.ewa_cov(st, cov, self.wrap),
            _ => {
                stats::count(Kind::Bilinear);
                self.image.bilinear(st, self.wrap)
            }
        }
    }

    /// RGBA at `ctx`: the uv placement applied to the point and to the footprint.
    #[inline]
    pub fn eval(&self, ctx: &TexCtx) -> [f32; 4] {
        self.lookup(self.uv.apply(ctx.uv), &self.uv.map_covariance(&ctx.cov))
    }

    /// Texels per mesh uv unit along u and v.
    pub fn texels_per_uv(&self) -> [f32; 2] {
        self.uv.texels_per_uv(self.image.width as f32, self.image.height as f32)
    }
}

/// Columns of a UDIM grid (tile 1001 + column + 10 · row).
pub const UDIM_COLUMNS: u32 = 10;

/// A UDIM set: one [`ImageTexture`] per tile (identity placement, clamped at its border), a
/// dense grid from (column, row) to tile, and the shared uv placement.
#[derive(Clone, Debug)]
pub struct UdimTexture {
    /// The tiles, each with its own resolution and pyramid.
    pub tiles: Vec<ImageTexture>,
    /// `UDIM_COLUMNS` × rows cells: index into `tiles`, or `u32::MAX` where no tile is.
    cells: Vec<u32>,
    rows: u32,
    /// Placement of the whole set in uv.
    pub uv: UvTransform,
    /// Value where there is no tile.
    pub missing: [f32; 4],
}

impl UdimTexture {
    /// A set from (tile number, image) pairs; numbers outside 1001..=1999 are ignored
    /// (validation rejects them). `filter` applies to every tile.
    pub fn new(
        tiles: Vec<(u32, Arc<Image>)>,
        filter: TexFilter,
        uv: UvTransform,
        missing: [f32; 4],
    ) -> UdimTexture {
        let cell =
            |t: u32| t.checked_sub(1001).filter(|k| *k < 999).map(|k| (k % UDIM_COLUMNS, k / UDIM_COLUMNS));
        let rows = tiles.iter().filter_map(|(t, _)| cell(*t)).map(|(_, r)| r + 1).max().unwrap_or(0);
        let mut cells = vec![u32::MAX; (UDIM_COLUMNS * rows) as usize];
        let mut out = Vec::new();
        for (t, img) in tiles {
            if let Some((c, r)) = cell(t) {
                cells[(r * UDIM_COLUMNS + c) as usize] = out.len() as u32;
                out.push(ImageTexture::new(img, filter, WrapMode::Clamp, Vec2::ONE, Vec2::ZERO));
            }
        }
        UdimTexture { tiles: out, cells, rows, uv, missing }
    }

    /// The tile under image coordinate `st` and the tile's (column, row), if there is one.
    #[inline]
    pub fn tile_at(&self, st: Vec2) -> Option<(&ImageTexture, Vec2)> {
        let (fu, fv) = (st.x.floor(), st.y.floor());
        if !(fu >= 0.0 && fu < UDIM_COLUMNS as f32 && fv >= 0.0 && fv < self.rows as f32) {
            return None;
        }
        let i = self.cells[(fv as u32 * UDIM_COLUMNS + fu as u32) as usize];
        self.tiles.get(i as usize).map(|t| (t, Vec2::new(fu, fv)))
    }

    /// RGBA at `ctx`: the tile under the transformed uv, read with tile-local coordinates and
    /// the transformed footprint (so each tile filters at its own resolution).
    #[inline]
    pub fn eval(&self, ctx: &TexCtx) -> [f32; 4] {
        let st = self.uv.apply(ctx.uv);
        match self.tile_at(st) {
            Some((t, corner)) => t.lookup(st - corner, &self.uv.map_covariance(&ctx.cov)),
            None => self.missing,
        }
    }

    /// Texels per mesh uv unit of the tile under `uv` (zero where there is none).
    pub fn texels_per_uv_at(&self, uv: Vec2) -> [f32; 2] {
        match self.tile_at(self.uv.apply(uv)) {
            Some((t, _)) => self.uv.texels_per_uv(t.image.width as f32, t.image.height as f32),
            None => [0.0; 2],
        }
    }

    /// The densest tile's texels per mesh uv unit along u and v.
    pub fn texels_per_uv(&self) -> [f32; 2] {
        self.tiles.iter().fold([0.0f32; 2], |m, t| {
            let d = self.uv.texels_per_uv(t.image.width as f32, t.image.height as f32);
            [m[0].max(d[0]), m[1].max(d[1])]
        })
    }
}

/// A texture.
#[derive(Clone, Debug)]
pub enum Texture {
    /// An image.
    Image(ImageTexture),
    /// A UDIM set of images.
    Udim(UdimTexture),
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
            Texture::Image(t) => t.eval(ctx),
            Texture::Udim(t) => t.eval(ctx),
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

    /// `ctx` as a material's lookup of this texture reads it (`Plan::lookup`, DESIGN.md §6):
    /// a footprint whose 2σ major axis is under a texel becomes a point lookup, unless the
    /// texture has edges at every scale (the checker).
    #[inline]
    pub fn lookup_ctx(&self, ctx: &TexCtx) -> TexCtx {
        if ctx.cov != UvCovariance::ZERO && self.smooth_below_texel() {
            let [du, dv] = self.texels_per_uv().map(|d| d as f64);
            let (a, b, c) = (ctx.cov.uu * du * du, ctx.cov.uv * du * dv, ctx.cov.vv * dv * dv);
            let major = 0.5 * (a + c) + (0.25 * (a - c) * (a - c) + b * b).sqrt();
            if !(4.0 * major >= 1.0) {
                return TexCtx::point(ctx.uv);
            }
        }
        *ctx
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
            Texture::Udim(t) => t.tiles.iter().any(|t| t.mip.is_some()),
            Texture::Checker { .. } => true,
            Texture::NormalMap(m) => matches!(m.filter, TexFilter::Trilinear | TexFilter::Ewa),
        }
    }

    /// True when a footprint narrower than a texel changes a lookup little: images (bilinear
    /// reconstruction is continuous, so a point lookup is what such a footprint would read).
    /// False for the checker, whose edges are steps: under any footprint they alias unless
    /// filtered (DESIGN.md §6's point fallback does not apply to them).
    pub fn smooth_below_texel(&self) -> bool {
        !matches!(self, Texture::Checker { .. })
    }

    /// Texels (or checker squares) per uv unit along u and v, for reporting footprints in
    /// texels (the `footprint_texels` pass); a UDIM set reports its densest tile (see
    /// [`Texture::texels_per_uv_at`] for the tile under a point).
    pub fn texels_per_uv(&self) -> [f32; 2] {
        match self {
            Texture::Image(t) => t.texels_per_uv(),
            Texture::Udim(t) => t.texels_per_uv(),
            Texture::Checker { checks, .. } => [checks.x.abs(), checks.y.abs()],
            Texture::NormalMap(m) => {
                let b = m.pyramid.level(0);
                [b.width as f32 * m.scale.x.abs(), b.height as f32 * m.scale.y.abs()]
            }
        }
    }
}

impl Texture {
    /// [`Texture::texels_per_uv`] at mesh coordinate `uv`: for a UDIM set, the tile there.
    pub fn texels_per_uv_at(&self, uv: Vec2) -> [f32; 2] {
        match self {
            Texture::Udim(t) => t.texels_per_uv_at(uv),
            _ => self.texels_per_uv(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(w: u32, h: u32, v: f32) -> Arc<Image> {
        Arc::new(Image::from_linear(w, h, 1, vec![v; (w * h) as usize]).0)
    }

    /// 4×4, value = 4 row + column (row 0 at the top).
    fn ramp() -> Arc<Image> {
        Arc::new(Image::from_linear(4, 4, 1, (0..16).map(|i| i as f32).collect()).0)
    }

    #[test]
    fn rotation_is_applied_after_scale_and_before_translation() {
        let t = UvTransform::new(Vec2::new(2.0, 1.0), 90.0, Vec2::new(0.5, 0.0));
        // uv (1, 0): scaled (2, 0), rotated 90° ccw (0, 2), translated (0.5, 2).
        assert!((t.apply(Vec2::X) - Vec2::new(0.5, 2.0)).length() < 1e-6);
        assert!((t.linear(Vec2::Y) - Vec2::new(-1.0, 0.0)).length() < 1e-6);
        // A 256 × 64 image: u runs along the image's v (2 · 64 texels), v along −u (256).
        let d = t.texels_per_uv(256.0, 64.0);
        assert!((d[0] - 128.0).abs() < 1e-3 && (d[1] - 256.0).abs() < 1e-3, "{d:?}");
    }

    #[test]
    fn rotated_lookup_reads_the_rotated_texel_and_rotates_the_footprint() {
        let tex = ImageTexture::new(ramp(), TexFilter::Ewa, WrapMode::Repeat, Vec2::ONE, Vec2::ZERO)
            .with_uv(UvTransform::new(Vec2::ONE, 90.0, Vec2::new(1.0, 0.0)));
        // uv (0.125, 0.375) → R90 (−0.375, 0.125) + (1, 0) = (0.625, 0.125): column 2, row 3.
        let v = tex.eval(&TexCtx::point(Vec2::new(0.125, 0.375)));
        assert_eq!(v[0], 14.0);
        // A footprint long along u is long along the image's v after the rotation: the EWA
        // average over a 1 × 4 texel column (u derivative) reads the column's mean 4·1.5 + 2.
        let d = tex.eval(&TexCtx::with_derivatives(
            Vec2::new(0.125, 0.375),
            Vec2::new(2.0, 0.0),
            Vec2::new(0.0, 0.01),
        ));
        let plain = ImageTexture::new(ramp(), TexFilter::Ewa, WrapMode::Repeat, Vec2::ONE, Vec2::ZERO);
        let want = plain.eval(&TexCtx::with_derivatives(
            Vec2::new(0.625, 0.125),
            Vec2::new(0.0, 2.0),
            Vec2::new(-0.01, 0.0),
        ));
        assert!((d[0] - want[0]).abs() < 1e-5, "{d:?} {want:?}");
        assert!((d[0] - 8.0).abs() < 0.2, "{d:?}");
    }

    #[test]
    fn per_axis_wrap() {
        let tex = ImageTexture::new(ramp(), TexFilter::Nearest, WrapMode::Repeat, Vec2::ONE, Vec2::ZERO)
            .with_wrap_v(Some(WrapMode::Black));
        // u repeats: u = 1.125 reads column 0; v outside is black.
        assert_eq!(tex.eval(&TexCtx::point(Vec2::new(1.125, 0.875)))[0], 0.0 + 0.0);
        assert_eq!(tex.eval(&TexCtx::point(Vec2::new(1.375, 0.875)))[0], 1.0);
        assert_eq!(tex.eval(&TexCtx::point(Vec2::new(0.375, 1.125))), [0.0, 0.0, 0.0, 1.0]);
        let m = ImageTexture::new(ramp(), TexFilter::Nearest, WrapMode::Mirror, Vec2::ONE, Vec2::ZERO)
            .with_wrap_v(Some(WrapMode::Clamp));
        // u mirrored: u = 1.125 reads column 3; v clamped: v = −2 reads the bottom row (12..15).
        assert_eq!(m.eval(&TexCtx::point(Vec2::new(1.125, -2.0)))[0], 15.0);
    }

    #[test]
    fn ewa_with_black_wrap_fades_to_zero_across_the_border() {
        let tex =
            ImageTexture::new(flat(16, 16, 1.0), TexFilter::Ewa, WrapMode::Black, Vec2::ONE, Vec2::ZERO);
        let at = |u: f32| {
            tex.eval(&TexCtx::with_derivatives(Vec2::new(u, 0.5), Vec2::new(0.25, 0.0), Vec2::new(0.0, 0.25)))
                [0]
        };
        assert!((at(0.5) - 1.0).abs() < 1e-4, "{}", at(0.5));
        // Centred on the border, half the (symmetric) kernel lies outside.
        assert!((at(1.0) - 0.5).abs() < 0.02, "{}", at(1.0));
        assert!(at(1.6) < 1e-3, "{}", at(1.6));
        let rep =
            ImageTexture::new(flat(16, 16, 1.0), TexFilter::Ewa, WrapMode::Repeat, Vec2::ONE, Vec2::ZERO);
        let r = rep.eval(&TexCtx::with_derivatives(
            Vec2::new(1.0, 0.5),
            Vec2::new(0.25, 0.0),
            Vec2::new(0.0, 0.25),
        ));
        assert!((r[0] - 1.0).abs() < 1e-4);
    }

    #[test]
    fn udim_reads_the_tile_under_uv_with_its_own_resolution() {
        let set = UdimTexture::new(
            vec![(1001, flat(8, 8, 1.0)), (1002, flat(32, 32, 2.0)), (1012, ramp())],
            TexFilter::Ewa,
            UvTransform::IDENTITY,
            [0.25, 0.0, 0.0, 1.0],
        );
        let tex = Texture::Udim(set);
        let p = |u: f32, v: f32| tex.eval(&TexCtx::point(Vec2::new(u, v)))[0];
        assert_eq!(p(0.5, 0.5), 1.0);
        assert_eq!(p(1.5, 0.5), 2.0);
        // Tile 1012 is (column 1, row 1): local (0.125, 0.875) is its top-left texel, 0.
        assert_eq!(p(1.125, 1.875), 0.0);
        assert_eq!(p(1.875, 1.125), 15.0);
        // Tile 1011 and negative or out-of-grid uv: the missing value.
        assert_eq!(p(0.5, 1.5), 0.25);
        assert_eq!(p(-0.5, 0.5), 0.25);
        assert_eq!(p(10.5, 0.5), 0.25);
        assert_eq!(p(0.5, 7.5), 0.25);
        // Each tile's texel density; the texture reports its densest.
        assert_eq!(tex.texels_per_uv_at(Vec2::new(0.5, 0.5)), [8.0, 8.0]);
        assert_eq!(tex.texels_per_uv_at(Vec2::new(1.5, 0.5)), [32.0, 32.0]);
        assert_eq!(tex.texels_per_uv_at(Vec2::new(0.5, 1.5)), [0.0, 0.0]);
        assert_eq!(tex.texels_per_uv(), [32.0, 32.0]);
        assert!(tex.uses_footprint());
    }

    #[test]
    fn udim_filters_each_tile_at_its_own_level_and_clamps_at_tile_borders() {
        // A checker tile next to a flat one: a wide footprint near the shared border averages
        // the checker only (clamped), never the neighbour or the tile's opposite side.
        let checker: Vec<f32> = (0..64 * 64).map(|i| ((i % 64 + i / 64) % 2) as f32).collect();
        let set = UdimTexture::new(
            vec![(1001, Arc::new(Image::from_linear(64, 64, 1, checker).0)), (1002, flat(4, 4, 7.0))],
            TexFilter::Ewa,
            UvTransform::new(Vec2::splat(2.0), 0.0, Vec2::ZERO),
            [0.0; 4],
        );
        // uv (0.45, 0.25) → st (0.9, 0.5), tile 1001; footprint 0.1 uv = 0.2 st ≈ 13 texels.
        let ctx = TexCtx::with_derivatives(Vec2::new(0.45, 0.25), Vec2::new(0.1, 0.0), Vec2::new(0.0, 0.1));
        let v = set.eval(&ctx)[0];
        assert!((v - 0.5).abs() < 0.02, "{v}");
        let ctx = TexCtx::with_derivatives(Vec2::new(0.55, 0.25), Vec2::new(0.1, 0.0), Vec2::new(0.0, 0.1));
        assert!((set.eval(&ctx)[0] - 7.0).abs() < 1e-4);
        // Texel density through the ×2 placement: 128 per mesh uv in tile 1001, 8 in 1002.
        assert_eq!(set.texels_per_uv_at(Vec2::new(0.25, 0.25)), [128.0, 128.0]);
        assert_eq!(set.texels_per_uv_at(Vec2::new(0.75, 0.25)), [8.0, 8.0]);
    }
}
