//! Elliptical weighted average (EWA) lookups on a mip pyramid.
//!
//! Heckbert 1986, "Fundamentals of Texture Mapping and Image Warping" (§3.5.8 and §5: an
//! elliptical Gaussian evaluated over the texels inside its ellipse, the weight read from a
//! table indexed by r², the sum normalized), in the mip-mapped form of pbrt-v3
//! `MIPMap::Lookup`/`MIPMap::EWA` (level from the minor axis, an eccentricity clamp, a lerp
//! between the two levels around the level of detail). What differs from pbrt and why:
//!
//! - **The Gaussian is the one [`TexCtx`](super::TexCtx) documents**, Σ = ¼(d₀d₀ᵀ + d₁d₁ᵀ),
//!   truncated at r = [`EWA_RADIUS`] = 3σ (1.1% of its mass outside), with no offset. pbrt cuts
//!   at 2σ and subtracts e⁻², whose effective σ is 0.74 of the nominal one.
//! - **The level puts the minor σ at 1–2 texels** (0.5–1 on the coarser level of the lerp):
//!   lod = log2(σ_minor / [`EWA_MINOR_TEXELS`]) in level-0 texels. pbrt's level puts it at
//!   0.5–1 texel, where a coarse level's box texels dominate the kernel.
//! - **Reconstruction term by level**: on level l (each texel the box mean of s×s level-0
//!   texels, s = 2^l) the kernel is Σ_l + (1 + 1/s²)/12 per axis, in level-l texels². That is
//!   the variance of the block means of the ideal per-texel weights (the Gaussian convolved with
//!   level 0's bilinear tent, variance 1/6, then with the s×s box, (s² − 1)/12), so the level's
//!   weights are the best block-constant fit to the Gaussian-filtered bilinear texture. On
//!   level 0 it is +1/6, the tent; pbrt's "+1" in A and C is +1/4 on every level.
//!
//! What it approximates: E[f(x)], x ~ N(st, Σ), f the bilinear reconstruction of level 0.
//! Exact up to truncation on level 0; on a coarser level the filter can only weight whole
//! blocks, so its per-texel weights are a staircase fit to the ideal ones, with relative L2
//! error ≈ 1/(√12 σ_l) for σ_l in level-l texels (the error on white noise, relative to the
//! filtered signal's spread).
//!
//! Wrap modes apply per level. Repeat and Mirror (even sizes) commute with the box pyramid;
//! Clamp does not: a coarse level clamps to its border texels, the means of edge blocks, so a
//! footprint reaching past a clamped edge sees a smoother border than the clamped level 0
//! would give (as with pbrt's per-level clamping).
//!
//! Cost: about π R² (σ_l² + 1/6) texels per level, two levels per lookup (≈ 12 taps at
//! σ = 0.5 texel, 90 at σ = 1.5, ×anisotropy). [`EWA_MINOR_TEXELS`] and [`EWA_RADIUS`] trade
//! that against the errors above.

use super::MipMap;
use super::footprint::UvCovariance;
use super::image::fetch_index;
use super::stats::{self, Kind};
use covray_math::Vec2;
use covray_scene::WrapMode;
use std::sync::LazyLock;

/// Minor-axis σ, in texels of the finer of the two levels, at an integer level of detail.
pub const EWA_MINOR_TEXELS: f64 = 1.0;
/// Truncation radius of the Gaussian, in σ.
pub const EWA_RADIUS: f32 = 3.0;
/// Largest major/minor σ ratio; a thinner ellipse is widened along its minor axis.
pub const EWA_MAX_ANISOTROPY: f64 = 8.0;
/// Major-axis σ, in level-0 texels, under which a lookup is plain bilinear: on white noise
/// bilinear and the level-0 EWA are equally far from the Gaussian-filtered texture there.
/// From there to twice that σ the lookup blends linearly (in σ) from bilinear into EWA, so a
/// footprint growing through a texel changes the result continuously: a hard switch stepped
/// by a tenth of the texture's contrast, a seam on magnified textures.
pub const EWA_BILINEAR_SIGMA: f64 = 0.15;

/// Bins of the weight table over r² ∈ [0, R²].
const LUT_BINS: usize = 256;
/// Entries: one per bin edge, so that rounding r² to the nearest edge stays in the table.
const LUT_SIZE: usize = LUT_BINS + 1;

/// e^{−r²/2} at r² = k R² / LUT_BINS.
static GAUSS_LUT: LazyLock<[f32; LUT_SIZE]> = LazyLock::new(|| {
    let r2 = (EWA_RADIUS * EWA_RADIUS) as f64;
    std::array::from_fn(|k| (-0.5 * r2 * k as f64 / LUT_BINS as f64).exp() as f32)
});

/// The table index nearest to `x` ∈ (−0.5, 2²²), by the float-add trick: adding 2²³ leaves
/// round(x) in the low mantissa bits. Cheaper than a saturating `as` cast, and safe.
#[inline(always)]
fn lut_index(x: f32) -> usize {
    (((x + 8_388_608.0).to_bits() & 0x7f_ffff) as usize).min(LUT_SIZE - 1)
}

/// The footprint after the clamps: Σ in level-0 texels², the level of detail, and the weight of
/// EWA against the bilinear lookup (1 past the cut-over band).
struct Setup {
    a: f64,
    b: f64,
    c: f64,
    lod: f64,
    blend: f32,
}

impl MipMap {
    /// Σ in level-0 texels (y down), clamped; `None` when the lookup is bilinear.
    fn ewa_setup(&self, cov: &UvCovariance) -> Option<Setup> {
        let base = self.level(0);
        let (bw, bh) = (base.width as f64, base.height as f64);
        // Texel y runs down while v runs up: the off-diagonal changes sign.
        let mut a = cov.uu * bw * bw;
        let mut b = -cov.uv * bw * bh;
        let mut c = cov.vv * bh * bh;
        if !(a.is_finite() && b.is_finite() && c.is_finite()) {
            return None;
        }
        let r = (0.25 * (a - c) * (a - c) + b * b).sqrt();
        let hi = 0.5 * (a + c) + r;
        if !(hi >= EWA_BILINEAR_SIGMA * EWA_BILINEAR_SIGMA) || !hi.is_finite() {
            return None;
        }
        // λ₋ from the determinant: no cancellation for thin ellipses.
        let mut lo = ((a * c - b * b) / hi).clamp(0.0, hi);
        let max2 = EWA_MAX_ANISOTROPY * EWA_MAX_ANISOTROPY;
        if hi > max2 * lo {
            // Σ += (λ' − λ₋) e₋e₋ᵀ with λ' = λ₊ / max², e₋ ⟂ the major axis at φ = ½ atan2(2b, a − c).
            let lo2 = hi / max2;
            let phi = 0.5 * (2.0 * b).atan2(a - c);
            let (ex, ey) = (-phi.sin(), phi.cos());
            let d = lo2 - lo;
            a += d * ex * ex;
            b += d * ex * ey;
            c += d * ey * ey;
            lo = lo2;
        }
        let top = (self.levels() - 1) as f64;
        let lod = (0.5 * lo.log2() - EWA_MINOR_TEXELS.log2()).clamp(0.0, top);
        let blend = ((hi.sqrt() - EWA_BILINEAR_SIGMA) / EWA_BILINEAR_SIGMA).min(1.0) as f32;
        Some(Setup { a, b, c, lod, blend })
    }

    /// The EWA level of detail for a footprint (fractional; 0 also when the lookup is bilinear).
    pub fn ewa_lod(&self, dst0: Vec2, dst1: Vec2) -> f32 {
        self.ewa_setup(&UvCovariance::from_derivatives(dst0, dst1)).map_or(0.0, |s| s.lod as f32)
    }

    /// EWA lookup of the Gaussian with covariance ¼(dst0 dst0ᵀ + dst1 dst1ᵀ) around `st` (uv
    /// units; see the module docs). Under [`EWA_BILINEAR_SIGMA`], or for non-finite input, it is
    /// exactly `Image::bilinear` on level 0; at the top level it is the 1×1 mean.
    pub fn ewa(&self, st: Vec2, dst0: Vec2, dst1: Vec2, wrap: [WrapMode; 2]) -> [f32; 4] {
        self.ewa_cov(st, &UvCovariance::from_derivatives(dst0, dst1), wrap)
    }

    /// EWA lookup of the Gaussian with uv covariance `cov` around `st` (uv units).
    pub fn ewa_cov(&self, st: Vec2, cov: &UvCovariance, wrap: [WrapMode; 2]) -> [f32; 4] {
        let Some(s) = self.ewa_setup(cov).filter(|_| st.is_finite()) else {
            stats::count(Kind::Bilinear);
            return self.level(0).bilinear(st, wrap);
        };
        let n = self.levels();
        let l0 = s.lod.floor() as usize;
        if l0 + 1 >= n {
            stats::count(Kind::Nearest);
            return self.level(n - 1).texel(0, 0);
        }
        let t = (s.lod - l0 as f64) as f32;
        let (va, taps_a) = self.ewa_level(l0, st, &s, wrap);
        if t == 0.0 {
            stats::count(Kind::Ewa(taps_a));
            if s.blend < 1.0 {
                let b = self.level(0).bilinear(st, wrap);
                return std::array::from_fn(|k| b[k] + s.blend * (va[k] - b[k]));
            }
            return va;
        }
        let (vb, taps_b) = self.ewa_level(l0 + 1, st, &s, wrap);
        stats::count(Kind::Ewa(taps_a + taps_b));
        std::array::from_fn(|k| va[k] + t * (vb[k] - va[k]))
    }

    /// [`MipMap::ewa`] for the first `C` channels of images with any channel count (the
    /// slope-moment pyramids of normal maps have five): the same footprint, clamps, levels and
    /// weights, so every channel is filtered exactly as a colour channel would be.
    pub fn ewa_n<const C: usize>(&self, st: Vec2, cov: &UvCovariance, wrap: [WrapMode; 2]) -> [f32; C] {
        let Some(s) = self.ewa_setup(cov).filter(|_| st.is_finite()) else {
            stats::count(Kind::Bilinear);
            return self.level(0).bilinear_n::<C>(st, wrap);
        };
        let n = self.levels();
        let l0 = s.lod.floor() as usize;
        if l0 + 1 >= n {
            stats::count(Kind::Nearest);
            return self.level(n - 1).texel_n::<C>(0, 0);
        }
        let t = (s.lod - l0 as f64) as f32;
        let (va, taps_a) = self.ewa_level_n::<C>(l0, st, &s, wrap);
        if t == 0.0 {
            stats::count(Kind::Ewa(taps_a));
            if s.blend < 1.0 {
                let b = self.level(0).bilinear_n::<C>(st, wrap);
                return std::array::from_fn(|k| b[k] + s.blend * (va[k] - b[k]));
            }
            return va;
        }
        let (vb, taps_b) = self.ewa_level_n::<C>(l0 + 1, st, &s, wrap);
        stats::count(Kind::Ewa(taps_a + taps_b));
        std::array::from_fn(|k| va[k] + t * (vb[k] - va[k]))
    }

    fn ewa_level_n<const C: usize>(
        &self,
        l: usize,
        st: Vec2,
        s: &Setup,
        wrap: [WrapMode; 2],
    ) -> ([f32; C], u32) {
        let img = self.level(l);
        let (px, py, q, ey) = self.level_kernel(l, st, s);
        let (sum, wsum, taps) = gauss_sum_strided::<C>(img, px, py, q, ey, wrap, &GAUSS_LUT);
        if !(wsum > 0.0) {
            return (img.bilinear_n::<C>(st, wrap), taps);
        }
        (sum.map(|v| v / wsum), taps)
    }

    /// Level `l`'s kernel: the texel-space centre, the inverse covariance (with the level's
    /// reconstruction term) and the half height of the ellipse's bounding box.
    fn level_kernel(&self, l: usize, st: Vec2, s: &Setup) -> (f64, f64, [f64; 3], f64) {
        let base = self.level(0);
        let img = self.level(l);
        let (w, h) = (img.width as f64, img.height as f64);
        let sx = w / base.width as f64;
        let sy = h / base.height as f64;
        let (mut a, mut b, mut c) = (s.a * sx * sx, s.b * sx * sy, s.c * sy * sy);
        // σ at most the level's size per axis (a congruence, so Σ stays positive): beyond that
        // the sum is already the axis mean, and a 1-texel-high level of a wide image must not
        // scan thousands of rows.
        let kx = (w / a.sqrt()).min(1.0);
        let ky = (h / c.sqrt()).min(1.0);
        a *= kx * kx;
        b *= kx * ky;
        c *= ky * ky;
        a += (1.0 + sx * sx) / 12.0;
        c += (1.0 + sy * sy) / 12.0;
        let det = a * c - b * b;
        let q = [c / det, -b / det, a / det];
        // Texel (i, j) has its centre at (i, j) in these coordinates.
        let px = st.x as f64 * w - 0.5;
        let py = (1.0 - st.y as f64) * h - 0.5;
        let ey = EWA_RADIUS as f64 * c.sqrt();
        (px, py, q, ey)
    }

    /// The truncated Gaussian of the footprint, with level `l`'s reconstruction term, summed
    /// over level `l`'s texels; also the number of texels weighted.
    fn ewa_level(&self, l: usize, st: Vec2, s: &Setup, wrap: [WrapMode; 2]) -> ([f32; 4], u32) {
        let img = self.level(l);
        let (px, py, q, ey) = self.level_kernel(l, st, s);
        let lut = &*GAUSS_LUT;
        // 1 and 3 channels put the weight sum in alpha, which the division makes 1.
        let (sum, wsum, taps) = match img.channels {
            1 => {
                let (v, ws, n) = gauss_sum::<1>(img, px, py, q, ey, wrap, lut);
                ([v[0], v[0], v[0], ws], ws, n)
            }
            3 => {
                let (v, ws, n) = gauss_sum::<3>(img, px, py, q, ey, wrap, lut);
                ([v[0], v[1], v[2], ws], ws, n)
            }
            _ => gauss_sum::<4>(img, px, py, q, ey, wrap, lut),
        };
        if !(wsum > 0.0) {
            return (img.bilinear(st, wrap), taps);
        }
        (sum.map(|v| v / wsum), taps)
    }
}

/// ⌈x⌉ and ⌊x⌋ without a libm call (x86-64's baseline has no rounding instruction); |x| is far
/// below 2⁶³ here.
#[inline(always)]
fn floor_i64(x: f64) -> i64 {
    let i = x as i64;
    if (i as f64) > x { i - 1 } else { i }
}

#[inline(always)]
fn ceil_i64(x: f64) -> i64 {
    let i = x as i64;
    if (i as f64) < x { i + 1 } else { i }
}

/// Σ e^{−r²/2} texel and Σ e^{−r²/2} over the texels with r² = dᵀ Q d < R², row by row over
/// the exact span of the ellipse (one square root per row), r² by forward differences.
#[inline(always)]
fn gauss_sum<const C: usize>(
    img: &super::Image,
    px: f64,
    py: f64,
    q: [f64; 3],
    ey: f64,
    wrap: [WrapMode; 2],
    lut: &[f32; LUT_SIZE],
) -> ([f32; C], f32, u32) {
    let [qa, qb, qc] = q;
    let inv_qa = 1.0 / qa;
    let r2max = (EWA_RADIUS * EWA_RADIUS) as f64;
    let to_bin = LUT_BINS as f32 / r2max as f32;
    let (w, h) = (img.width, img.height);
    let stride = w as usize * C;
    let mut taps = 0u32;
    let mut sum = [0.0f32; C];
    let mut wsum = 0.0f32;
    for y in ceil_i64(py - ey)..floor_i64(py + ey) + 1 {
        let dy = y as f64 - py;
        let disc = (qb * dy) * (qb * dy) - qa * (qc * dy * dy - r2max);
        if !(disc > 0.0) {
            continue;
        }
        let cx = px - qb * dy * inv_qa;
        let half = disc.sqrt() * inv_qa;
        let (xa, xb) = (ceil_i64(cx - half), floor_i64(cx + half));
        if xa > xb {
            continue;
        }
        taps += (xb - xa + 1) as u32;
        let yi = if (0..h as i64).contains(&y) {
            Some(y as usize)
        } else {
            fetch_index(y, h, wrap[1]).map(|i| i as usize)
        };
        // A black row (`black` wrapping) adds its weights and no value.
        let row = yi.map(|yi| &img.data[yi * stride..(yi + 1) * stride]);
        let dx = xa as f64 - px;
        let mut r2 = (qa * dx * dx + 2.0 * qb * dx * dy + qc * dy * dy) as f32;
        let mut dr2 = (qa * (2.0 * dx + 1.0) + 2.0 * qb * dy) as f32;
        let ddr2 = (2.0 * qa) as f32;
        let mut tap = |t: Option<&[f32]>, r2: f32| {
            let wt = lut[lut_index(r2 * to_bin)];
            if let Some(t) = t {
                for k in 0..C {
                    sum[k] += wt * t[k];
                }
            }
            wsum += wt;
        };
        match row {
            Some(row) if xa >= 0 && xb < w as i64 => {
                for t in row[xa as usize * C..(xb as usize + 1) * C].chunks_exact(C) {
                    tap(Some(t), r2);
                    r2 += dr2;
                    dr2 += ddr2;
                }
            }
            _ => {
                for x in xa..xb + 1 {
                    let t = match (row, fetch_index(x, w, wrap[0])) {
                        (Some(row), Some(xi)) => Some(&row[xi as usize * C..xi as usize * C + C]),
                        _ => None,
                    };
                    tap(t, r2);
                    r2 += dr2;
                    dr2 += ddr2;
                }
            }
        }
    }
    (sum, wsum, taps)
}

/// [`gauss_sum`] over the first `C` channels of an image whose texels may have more.
#[inline(always)]
fn gauss_sum_strided<const C: usize>(
    img: &super::Image,
    px: f64,
    py: f64,
    q: [f64; 3],
    ey: f64,
    wrap: [WrapMode; 2],
    lut: &[f32; LUT_SIZE],
) -> ([f32; C], f32, u32) {
    let [qa, qb, qc] = q;
    let inv_qa = 1.0 / qa;
    let r2max = (EWA_RADIUS * EWA_RADIUS) as f64;
    let to_bin = LUT_BINS as f32 / r2max as f32;
    let (w, h) = (img.width, img.height);
    let ch = img.channels as usize;
    let mut taps = 0u32;
    let stride = w as usize * ch;
    let mut sum = [0.0f32; C];
    let mut wsum = 0.0f32;
    for y in ceil_i64(py - ey)..floor_i64(py + ey) + 1 {
        let dy = y as f64 - py;
        let disc = (qb * dy) * (qb * dy) - qa * (qc * dy * dy - r2max);
        if !(disc > 0.0) {
            continue;
        }
        let cx = px - qb * dy * inv_qa;
        let half = disc.sqrt() * inv_qa;
        let (xa, xb) = (ceil_i64(cx - half), floor_i64(cx + half));
        if xa > xb {
            continue;
        }
        taps += (xb - xa + 1) as u32;
        let yi = if (0..h as i64).contains(&y) {
            Some(y as usize)
        } else {
            fetch_index(y, h, wrap[1]).map(|i| i as usize)
        };
        let row = yi.map(|yi| &img.data[yi * stride..(yi + 1) * stride]);
        let dx = xa as f64 - px;
        let mut r2 = (qa * dx * dx + 2.0 * qb * dx * dy + qc * dy * dy) as f32;
        let mut dr2 = (qa * (2.0 * dx + 1.0) + 2.0 * qb * dy) as f32;
        let ddr2 = (2.0 * qa) as f32;
        for x in xa..xb + 1 {
            let xi = if (0..w as i64).contains(&x) {
                Some(x as usize)
            } else {
                fetch_index(x, w, wrap[0]).map(|i| i as usize)
            };
            let wt = lut[lut_index(r2 * to_bin)];
            if let (Some(row), Some(xi)) = (row, xi) {
                let t = &row[xi * ch..xi * ch + C];
                for k in 0..C {
                    sum[k] += wt * t[k];
                }
            }
            wsum += wt;
            r2 += dr2;
            dr2 += ddr2;
        }
    }
    (sum, wsum, taps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lut_index_rounds_and_clamps() {
        assert_eq!(lut_index(0.0), 0);
        assert_eq!(lut_index(-1e-6), 0);
        assert_eq!(lut_index(0.49), 0);
        assert_eq!(lut_index(0.51), 1);
        assert_eq!(lut_index(255.6), 256);
        assert_eq!(lut_index(300.0), LUT_SIZE - 1);
        let lut = &*GAUSS_LUT;
        assert_eq!(lut[0], 1.0);
        assert!((lut[LUT_BINS] - (-4.5f32).exp()).abs() < 1e-7);
    }

    #[test]
    fn ewa_n_matches_ewa_channel_for_channel() {
        use super::super::Image;
        use std::sync::Arc;
        let mut rng = covray_math::rng::Pcg32::new(3, 4);
        let data: Vec<f32> = (0..37 * 23 * 4).map(|_| rng.next_f32()).collect();
        let m = MipMap::new(Arc::new(Image::from_linear(37, 23, 4, data).0));
        for k in 0..50 {
            let st = Vec2::new(rng.next_f32() * 2.0 - 0.5, rng.next_f32());
            let d0 = Vec2::new(rng.next_f32() - 0.5, rng.next_f32() - 0.5) * (0.002 * k as f32);
            let d1 = Vec2::new(-d0.y, d0.x) * rng.next_f32();
            let wrap = [WrapMode::Repeat, WrapMode::Mirror];
            let a = m.ewa(st, d0, d1, wrap);
            let cov = crate::texture::UvCovariance::from_derivatives(d0, d1);
            let b = m.ewa_n::<4>(st, &cov, wrap);
            let c = m.ewa_n::<2>(st, &cov, wrap);
            for i in 0..4 {
                assert!((a[i] - b[i]).abs() < 1e-5, "{k}: {a:?} {b:?}");
            }
            assert!((a[1] - c[1]).abs() < 1e-5);
        }
    }

    #[test]
    fn lookups_are_counted_by_kind_with_their_taps() {
        use super::super::Image;
        use super::super::stats::take_counts;
        use std::sync::Arc;
        let m = MipMap::new(Arc::new(Image::from_linear(64, 64, 1, vec![0.5; 64 * 64]).0));
        let wrap = [WrapMode::Repeat; 2];
        let st = Vec2::new(0.5, 0.5);
        let _ = take_counts();
        // Under EWA_BILINEAR_SIGMA: bilinear, no taps.
        m.ewa(st, Vec2::new(0.001, 0.0), Vec2::new(0.0, 0.001), wrap);
        let c = take_counts();
        assert_eq!((c.bilinear, c.ewa, c.ewa_taps), (1, 0, 0));
        // σ = 0.5 texel on level 0 (lod 0, one level): the kernel's variance is σ² + 1/6, and
        // the taps are the texels inside r = EWA_RADIUS of it, π R² (σ² + 1/6) ≈ 11.8.
        let d = 2.0 * 0.5 / 64.0;
        m.ewa(st, Vec2::new(d, 0.0), Vec2::new(0.0, d), wrap);
        let c = take_counts();
        let want = std::f64::consts::PI * 9.0 * (0.25 + 1.0 / 6.0);
        assert_eq!(c.ewa, 1);
        assert!((c.ewa_taps as f64 - want).abs() < 0.35 * want, "{} taps, ~{want:.1}", c.ewa_taps);
        // A footprint wider than the image reads the 1×1 top level: one texel.
        m.ewa(st, Vec2::new(100.0, 0.0), Vec2::new(0.0, 100.0), wrap);
        assert_eq!(take_counts().nearest, 1);
    }

    #[test]
    fn integer_rounding_matches_libm() {
        for x in [-3.5, -3.0, -0.2, 0.0, 0.2, 2.0, 2.5, 1e9 + 0.5] {
            assert_eq!(floor_i64(x), x.floor() as i64, "{x}");
            assert_eq!(ceil_i64(x), x.ceil() as i64, "{x}");
        }
    }
}
