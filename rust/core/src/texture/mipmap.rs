//! Mip pyramids of linear images and the trilinear lookup.
//!
//! Each level is the exact area (box) average of the one below. Even sizes halve, so a texel is
//! the plain mean of a 2×2 block; an odd size n goes to ⌈n/2⌉ texels, each the area average of
//! the interval of n/⌈n/2⌉ ∈ (1, 2) texels it covers, with fractional weights at its ends
//! (per-level ceil, not pbrt's resampling to a power of two, which rings and changes level 0).
//! The weights of every input texel sum to n_out/n_in, so each level keeps the mean of level 0
//! exactly (up to f32 rounding). The coverage never leaves the image, so the pyramid is the same
//! for every wrap mode; wrap modes apply at lookup, per level.

use super::Image;
use super::footprint::UvCovariance;
use super::stats::{self, Kind};
use covray_math::Vec2;
use covray_scene::WrapMode;
use std::sync::Arc;

/// A mip pyramid: level 0 is the image itself, the last level is 1×1.
#[derive(Clone, Debug)]
pub struct MipMap {
    levels: Vec<Arc<Image>>,
}

impl MipMap {
    /// Builds every level down to 1×1 from linear texels.
    pub fn new(base: Arc<Image>) -> MipMap {
        let mut levels = vec![base];
        loop {
            let last = &levels[levels.len() - 1];
            if last.width <= 1 && last.height <= 1 {
                break;
            }
            let next = downsample(last);
            levels.push(Arc::new(next));
        }
        MipMap { levels }
    }

    /// Number of levels (1 + ⌈log2 max(width, height)⌉).
    #[inline]
    pub fn levels(&self) -> usize {
        self.levels.len()
    }

    /// Level `i` (0 is the finest).
    #[inline]
    pub fn level(&self, i: usize) -> &Image {
        &self.levels[i]
    }

    /// The level 0 image.
    #[inline]
    pub fn base(&self) -> &Arc<Image> {
        &self.levels[0]
    }

    /// Trilinear level of detail: log2 of the footprint width in level-0 texels, the width being
    /// 2σ along the major axis of the footprint Gaussian (for the orthogonal derivatives of a
    /// covariance footprint, pbrt's longer derivative vector), clamped to [0, levels − 1].
    /// Non-finite footprints give 0.
    #[inline]
    pub fn trilinear_lod_cov(&self, cov: &UvCovariance) -> f32 {
        let base = &self.levels[0];
        // In f64 so that a huge finite footprint stays finite in texels²; NaN fails every
        // comparison.
        let t = cov.scaled(Vec2::new(base.width as f32, base.height as f32));
        let width = 2.0 * t.max_eigenvalue().sqrt();
        if !(width > 1.0) || !width.is_finite() {
            return 0.0;
        }
        (width.log2() as f32).min((self.levels.len() - 1) as f32)
    }

    /// [`MipMap::trilinear_lod_cov`] of the footprint of derivatives `dst0`, `dst1`.
    #[inline]
    pub fn trilinear_lod(&self, dst0: Vec2, dst1: Vec2) -> f32 {
        self.trilinear_lod_cov(&UvCovariance::from_derivatives(dst0, dst1))
    }

    /// Trilinear lookup: bilinear at the two levels around [`MipMap::trilinear_lod_cov`],
    /// blended linearly. A footprint under one texel (or a non-finite one) is one bilinear
    /// lookup at level 0, exactly `Image::bilinear`.
    #[inline]
    pub fn trilinear_cov(&self, st: Vec2, cov: &UvCovariance, wrap: [WrapMode; 2]) -> [f32; 4] {
        let lod = self.trilinear_lod_cov(cov);
        let l0 = lod.floor();
        let t = lod - l0;
        let l0 = l0 as usize;
        let a = self.levels[l0].bilinear(st, wrap);
        if t == 0.0 || l0 + 1 >= self.levels.len() {
            stats::count(Kind::Bilinear);
            return a;
        }
        stats::count(Kind::Trilinear);
        let b = self.levels[l0 + 1].bilinear(st, wrap);
        std::array::from_fn(|c| a[c] + t * (b[c] - a[c]))
    }

    /// [`MipMap::trilinear_cov`] of the footprint of derivatives `dst0`, `dst1`.
    #[inline]
    pub fn trilinear(&self, st: Vec2, dst0: Vec2, dst1: Vec2, wrap: [WrapMode; 2]) -> [f32; 4] {
        self.trilinear_cov(st, &UvCovariance::from_derivatives(dst0, dst1), wrap)
    }
}

impl MipMap {
    /// [`MipMap::trilinear_cov`] for the first `C` channels of images with any channel count.
    #[inline]
    pub fn trilinear_n<const C: usize>(&self, st: Vec2, cov: &UvCovariance, wrap: [WrapMode; 2]) -> [f32; C] {
        let lod = self.trilinear_lod_cov(cov);
        let l0 = lod.floor();
        let t = lod - l0;
        let l0 = l0 as usize;
        let a = self.levels[l0].bilinear_n::<C>(st, wrap);
        if t == 0.0 || l0 + 1 >= self.levels.len() {
            stats::count(Kind::Bilinear);
            return a;
        }
        stats::count(Kind::Trilinear);
        let b = self.levels[l0 + 1].bilinear_n::<C>(st, wrap);
        std::array::from_fn(|c| a[c] + t * (b[c] - a[c]))
    }
}

/// One input span of an output texel: the first input index and up to three weights.
#[derive(Clone, Copy)]
struct Taps {
    first: usize,
    n: usize,
    w: [f32; 3],
}

/// Area weights from `n_in` texels to `n_out` (n_out = ⌈n_in/2⌉, so each output spans at most
/// two input texels' width and touches at most three). Exact integer overlaps in units of
/// 1/n_out input texels: output j covers [j n_in, (j+1) n_in], input i covers [i n_out, (i+1) n_out].
fn box_taps(n_in: usize, n_out: usize) -> Vec<Taps> {
    (0..n_out)
        .map(|j| {
            let (lo, hi) = (j * n_in, (j + 1) * n_in);
            let first = lo / n_out;
            let mut t = Taps { first, n: 0, w: [0.0; 3] };
            let mut i = first;
            while i * n_out < hi {
                let overlap = hi.min((i + 1) * n_out) - lo.max(i * n_out);
                t.w[t.n] = overlap as f32 / n_in as f32;
                t.n += 1;
                i += 1;
            }
            t
        })
        .collect()
}

/// The next coarser level: ⌈w/2⌉ × ⌈h/2⌉, area-averaged separably (x, then y).
pub fn downsample(img: &Image) -> Image {
    let (w, h, c) = (img.width as usize, img.height as usize, img.channels as usize);
    let (w2, h2) = (w.div_ceil(2), h.div_ceil(2));
    let tx = box_taps(w, w2);
    let ty = box_taps(h, h2);
    // Pass 1: rows of w2 texels.
    let mut tmp = vec![0.0f32; w2 * h * c];
    for y in 0..h {
        let src = &img.data[y * w * c..(y + 1) * w * c];
        let dst = &mut tmp[y * w2 * c..(y + 1) * w2 * c];
        for (j, t) in tx.iter().enumerate() {
            for k in 0..t.n {
                let s = &src[(t.first + k) * c..(t.first + k + 1) * c];
                for ch in 0..c {
                    dst[j * c + ch] += t.w[k] * s[ch];
                }
            }
        }
    }
    // Pass 2: columns.
    let mut data = vec![0.0f32; w2 * h2 * c];
    for (j, t) in ty.iter().enumerate() {
        let dst = &mut data[j * w2 * c..(j + 1) * w2 * c];
        for k in 0..t.n {
            let src = &tmp[(t.first + k) * w2 * c..(t.first + k + 1) * w2 * c];
            for (d, s) in dst.iter_mut().zip(src) {
                *d += t.w[k] * s;
            }
        }
    }
    Image { width: w2 as u32, height: h2 as u32, channels: img.channels, data }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn taps_are_exact_area_weights() {
        let t = box_taps(4, 2);
        assert_eq!((t[1].first, t[1].n, t[1].w), (2, 2, [0.5, 0.5, 0.0]));
        let t = box_taps(3, 2);
        assert_eq!((t[0].first, t[0].n), (0, 2));
        assert!((t[0].w[0] - 2.0 / 3.0).abs() < 1e-7 && (t[0].w[1] - 1.0 / 3.0).abs() < 1e-7);
        assert_eq!((t[1].first, t[1].n), (1, 2));
        let t = box_taps(1, 1);
        assert_eq!((t[0].first, t[0].n, t[0].w[0]), (0, 1, 1.0));
        for n in 1..40 {
            let t = box_taps(n, n.div_ceil(2));
            let mut per_input = vec![0.0f64; n];
            for tap in &t {
                let s: f32 = tap.w[..tap.n].iter().sum();
                assert!((s - 1.0).abs() < 1e-6, "{n}: {s}");
                for k in 0..tap.n {
                    per_input[tap.first + k] += tap.w[k] as f64;
                }
            }
            let want = n.div_ceil(2) as f64 / n as f64;
            assert!(per_input.iter().all(|&v| (v - want).abs() < 1e-6), "{n}: {per_input:?}");
        }
    }

    #[test]
    fn two_by_two_box() {
        let img = Image::from_linear(2, 2, 1, vec![1.0, 2.0, 3.0, 6.0]).0;
        let m = MipMap::new(Arc::new(img));
        assert_eq!(m.levels(), 2);
        assert_eq!(m.level(1).data, vec![3.0]);
    }
}
