//! Filtered normal maps: LEAN slope-moment pyramids (Olano & Baker 2010, "LEAN Mapping"),
//! and Toksvig's mean-normal shortening (Toksvig 2005) as the cheap fallback (THEORY.md §8.2).
//!
//! A tangent-space normal n = (n_x, n_y, n_z) is carried as its **slope** p = (n_x, n_y)/n_z,
//! so n ∝ (p, 1). Per texel the five moments
//!
//! ```text
//! m = (p_x, p_y, p_x², p_y², p_x p_y)
//! ```
//!
//! are stored; they are linear, so the box mip pyramid and every filter of this module (nearest,
//! bilinear, trilinear, EWA over a footprint) average them exactly as they average colour, with
//! the same footprint ([`TexCtx`]) and the same weights ([`MipMap::ewa_n`]). A lookup returns the
//! footprint's mean slope μ = E[p] and slope covariance Σ = E[ppᵀ] − μμᵀ (clamped to be
//! positive semi-definite), i.e. the statistics of the map's normals under the lookup's Gaussian.
//! A `strength` k scales slopes, so it scales μ by k and Σ by k² at lookup, with no rebuild.
//!
//! The Toksvig pyramid stores unit normals (3 floats per texel instead of 5); its lookup gives
//! the averaged, shortened normal N̄ and the isotropic slope variance σ² = (1 − |N̄|)/|N̄|.
//!
//! Texels are data: decoded raw (2c − 1 per channel), normalized; a normal with n_z below
//! [`NZ_MIN`] is clamped to it (so |p| ≤ √(1 − NZ_MIN²)/NZ_MIN ≈ 20), and a zero or non-finite
//! texel reads as the unperturbed normal (0, 0, 1) and is counted.

use super::footprint::TexCtx;
use super::{Image, MipMap};
use covray_math::{Vec2, Vec3A};
use covray_scene::{NormalFiltering, TexFilter, WrapMode};
use std::sync::Arc;

/// The smallest tangent-space n_z kept (≈ 87° of tilt).
pub const NZ_MIN: f32 = 0.05;

/// Footprint statistics of a normal map's slopes (tangent space, before `strength`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SlopeStats {
    /// E[p]: the mean slope; the mean normal is normalize(μ_x, μ_y, 1).
    pub mean: Vec2,
    /// Var(p_x), Cov(p_x, p_y), Var(p_y).
    pub cov: [f32; 3],
}

impl SlopeStats {
    /// The statistics of k·p.
    #[inline]
    pub fn scaled(self, k: f32) -> SlopeStats {
        let k2 = k * k;
        SlopeStats { mean: self.mean * k, cov: self.cov.map(|c| c * k2) }
    }

    /// The mean normal in tangent space.
    #[inline]
    pub fn mean_normal(&self) -> Vec3A {
        Vec3A::new(self.mean.x, self.mean.y, 1.0).normalize()
    }

    /// From the five moments (E[p_x], E[p_y], E[p_x²], E[p_y²], E[p_x p_y]): the covariance,
    /// with negative variances (round-off) clamped to 0 and |Cov| to √(Var_x Var_y).
    #[inline]
    pub fn from_moments(m: [f32; 5]) -> SlopeStats {
        let mean = Vec2::new(m[0], m[1]);
        let vx = (m[2] - m[0] * m[0]).max(0.0);
        let vy = (m[3] - m[1] * m[1]).max(0.0);
        let lim = (vx * vy).sqrt();
        let cxy = (m[4] - m[0] * m[1]).clamp(-lim, lim);
        SlopeStats { mean, cov: [vx, cxy, vy] }
    }
}

/// Decodes one raw texel to a tangent-space slope; `None` for a zero or non-finite normal.
#[inline]
pub fn texel_slope(rgb: [f32; 3], flip_y: bool) -> Option<Vec2> {
    let y = 2.0 * rgb[1] - 1.0;
    let n = Vec3A::new(2.0 * rgb[0] - 1.0, if flip_y { -y } else { y }, 2.0 * rgb[2] - 1.0);
    let len = n.length();
    if !(len > 1e-6) || !len.is_finite() {
        return None;
    }
    let n = n / len;
    let xy = Vec2::new(n.x, n.y);
    if n.z >= NZ_MIN {
        return Some(xy / n.z);
    }
    // Tilted past the limit: the normal at n_z = NZ_MIN in the same azimuth.
    let pmax = (1.0 - NZ_MIN * NZ_MIN).sqrt() / NZ_MIN;
    let l = xy.length();
    if !(l > 1e-6) {
        return None;
    }
    Some(xy * (pmax / l))
}

/// The five moments of one slope.
#[inline]
pub fn slope_moments(p: Vec2) -> [f32; 5] {
    [p.x, p.y, p.x * p.x, p.y * p.y, p.x * p.y]
}

/// A normal map ready for filtered lookups: its moment (or unit-normal) pyramid and placement.
#[derive(Clone, Debug)]
pub struct NormalMap {
    /// How texels become statistics.
    pub mode: NormalFiltering,
    /// Lookup filter (the texture's): `Nearest`/`Bilinear` ignore the footprint.
    pub filter: TexFilter,
    /// Wrap mode.
    pub wrap: WrapMode,
    /// uv scale.
    pub scale: Vec2,
    /// uv offset.
    pub offset: Vec2,
    /// Level 0 holds 5 moments (LEAN) or 3 normal components (Toksvig) per texel.
    pub pyramid: Arc<MipMap>,
}

impl NormalMap {
    /// Builds the pyramid from a raw image (3 or 4 channels; other counts give a flat map).
    /// Returns the map and the number of texels that read as unperturbed (zero, non-finite or
    /// fewer than 3 channels).
    pub fn new(
        image: &Image,
        flip_y: bool,
        mode: NormalFiltering,
        filter: TexFilter,
        wrap: WrapMode,
        scale: Vec2,
        offset: Vec2,
    ) -> (NormalMap, usize) {
        let (w, h) = (image.width.max(1), image.height.max(1));
        let n = (image.width * image.height) as usize;
        let mut bad = 0;
        let slopes: Vec<Vec2> = if image.channels >= 3 && n > 0 {
            (0..n)
                .map(|i| {
                    let c = image.channels as usize;
                    let t = &image.data[i * c..i * c + 3];
                    texel_slope([t[0], t[1], t[2]], flip_y).unwrap_or_else(|| {
                        bad += 1;
                        Vec2::ZERO
                    })
                })
                .collect()
        } else {
            bad = n.max(1);
            vec![Vec2::ZERO; (w * h) as usize]
        };
        (NormalMap::from_slopes(w, h, &slopes, mode, filter, wrap, scale, offset), bad)
    }

    /// Builds the pyramid from per-texel tangent-space slopes (row-major, row 0 at the top;
    /// `w × h` of them), e.g. a height map's gradients (`scene::displace`).
    pub fn from_slopes(
        w: u32,
        h: u32,
        slopes: &[Vec2],
        mode: NormalFiltering,
        filter: TexFilter,
        wrap: WrapMode,
        scale: Vec2,
        offset: Vec2,
    ) -> NormalMap {
        let (channels, data): (u32, Vec<f32>) = match mode {
            NormalFiltering::Lean => (5, slopes.iter().flat_map(|&p| slope_moments(p)).collect()),
            NormalFiltering::Toksvig => (
                3,
                slopes
                    .iter()
                    .flat_map(|&p| {
                        let n = Vec3A::new(p.x, p.y, 1.0).normalize();
                        [n.x, n.y, n.z]
                    })
                    .collect(),
            ),
        };
        let base = Image { width: w, height: h, channels, data };
        NormalMap { mode, filter, wrap, scale, offset, pyramid: Arc::new(MipMap::new(Arc::new(base))) }
    }

    /// Bytes held by the pyramid's texels.
    pub fn bytes(&self) -> usize {
        (0..self.pyramid.levels()).map(|l| self.pyramid.level(l).data.len() * 4).sum()
    }

    /// The filter's channel values at `ctx` (uv transform applied).
    #[inline]
    fn lookup<const C: usize>(&self, ctx: &TexCtx) -> [f32; C] {
        let st = ctx.uv * self.scale + self.offset;
        let wrap = [self.wrap; 2];
        let m = &self.pyramid;
        match self.filter {
            TexFilter::Nearest => {
                super::stats::count(super::stats::Kind::Nearest);
                m.level(0).nearest_n::<C>(st, wrap)
            }
            TexFilter::Bilinear => {
                super::stats::count(super::stats::Kind::Bilinear);
                m.level(0).bilinear_n::<C>(st, wrap)
            }
            TexFilter::Trilinear => m.trilinear_n::<C>(st, &ctx.cov.scaled(self.scale), wrap),
            TexFilter::Ewa => m.ewa_n::<C>(st, &ctx.cov.scaled(self.scale), wrap),
        }
    }

    /// Slope statistics over the footprint of `ctx` (tangent space, before `strength`).
    #[inline]
    pub fn stats(&self, ctx: &TexCtx) -> SlopeStats {
        match self.mode {
            NormalFiltering::Lean => SlopeStats::from_moments(self.lookup::<5>(ctx)),
            NormalFiltering::Toksvig => {
                let n = self.lookup::<3>(ctx);
                toksvig(Vec3A::from(n))
            }
        }
    }
}

/// Toksvig 2005: an averaged normal of length |N̄| < 1 stands for an isotropic spread of slope
/// variance σ² = (1 − |N̄|)/|N̄| around its direction.
#[inline]
pub fn toksvig(avg: Vec3A) -> SlopeStats {
    let len = avg.length();
    if !(len > 1e-6) || !len.is_finite() || !(avg.z > 0.0) {
        return SlopeStats::default();
    }
    let nz = (avg.z / len).max(NZ_MIN);
    let mean = Vec2::new(avg.x / len, avg.y / len) / nz;
    let var = ((1.0 - len) / len).max(0.0);
    SlopeStats { mean, cov: [var, 0.0, var] }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texel_decoding_and_clamps() {
        // (0.5, 0.5, 1) is the flat normal.
        assert_eq!(texel_slope([0.5, 0.5, 1.0], false), Some(Vec2::ZERO));
        // Tilted 45° towards +x.
        let p = texel_slope([0.5 + 0.5 * 0.70710677, 0.5, 0.5 + 0.5 * 0.70710677], false).unwrap();
        assert!((p - Vec2::new(1.0, 0.0)).length() < 1e-5, "{p}");
        // DirectX: green flips.
        let p = texel_slope([0.5, 0.75, 0.9], true).unwrap();
        assert!(p.y < 0.0 && p.x == 0.0);
        // Below the horizon: clamped; zero and NaN: rejected.
        let p = texel_slope([1.0, 0.5, 0.0], false).unwrap();
        assert!((p.length() - (1.0 - NZ_MIN * NZ_MIN).sqrt() / NZ_MIN).abs() < 1e-3, "{p}");
        assert_eq!(texel_slope([0.5, 0.5, 0.5], false), None);
        assert_eq!(texel_slope([f32::NAN, 0.5, 1.0], false), None);
    }

    #[test]
    fn moments_of_two_slopes() {
        let (a, b) = (Vec2::new(0.2, -0.1), Vec2::new(-0.4, 0.3));
        let m: [f32; 5] = std::array::from_fn(|k| 0.5 * (slope_moments(a)[k] + slope_moments(b)[k]));
        let s = SlopeStats::from_moments(m);
        assert!((s.mean - Vec2::new(-0.1, 0.1)).length() < 1e-6);
        assert!((s.cov[0] - 0.09).abs() < 1e-6 && (s.cov[2] - 0.04).abs() < 1e-6);
        assert!((s.cov[1] + 0.06).abs() < 1e-6, "{:?}", s.cov);
        let k = s.scaled(2.0);
        assert!((k.cov[0] - 0.36).abs() < 1e-6 && (k.mean.x + 0.2).abs() < 1e-6);
    }

    #[test]
    fn toksvig_of_unit_and_shortened_normals() {
        assert_eq!(toksvig(Vec3A::Z), SlopeStats::default());
        let s = toksvig(Vec3A::new(0.0, 0.0, 0.8));
        assert!((s.cov[0] - 0.25).abs() < 1e-6 && s.cov[1] == 0.0);
    }
}
