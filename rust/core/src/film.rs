//! The film: per-pixel f64 accumulation of beauty and the AOVs, developed into float images.
//!
//! A pixel stores sums, not means (Σ w L, Σ w L², Σ w, …), so films rendered from disjoint
//! sample ranges merge exactly ([`Film::merge`]), whatever machine rendered them.

use covray_math::{Rgb, Vec3A};

/// What one camera sample contributes to its pixel.
#[derive(Clone, Copy, Debug, Default)]
pub struct SampleValue {
    /// Radiance (beauty).
    pub l: Rgb,
    /// Albedo of the first non-specular surface (denoiser albedo).
    pub albedo: Rgb,
    /// World shading normal at the first hit (zero on a miss).
    pub normal: Vec3A,
    /// Distance along the view axis to the first hit (0 on a miss).
    pub depth: f32,
    /// 1 where the camera ray hit geometry.
    pub alpha: f32,
}

/// Accumulated sums for one pixel.
#[derive(Clone, Copy, Debug, Default)]
pub struct PixelSums {
    /// Σ w.
    pub w: f64,
    /// Number of samples.
    pub n: u32,
    /// Σ w L.
    pub l: [f64; 3],
    /// Σ w L².
    pub l2: [f64; 3],
    /// Σ w albedo.
    pub albedo: [f64; 3],
    /// Σ w normal.
    pub normal: [f64; 3],
    /// Σ w depth.
    pub depth: f64,
    /// Σ w alpha.
    pub alpha: f64,
}

impl PixelSums {
    /// Adds one sample with filter weight `w`.
    #[inline]
    pub fn add(&mut self, s: &SampleValue, w: f32) {
        let w = w as f64;
        self.w += w;
        self.n += 1;
        for c in 0..3 {
            let l = s.l[c] as f64;
            self.l[c] += w * l;
            self.l2[c] += w * l * l;
            self.albedo[c] += w * s.albedo[c] as f64;
            self.normal[c] += w * s.normal[c] as f64;
        }
        self.depth += w * s.depth as f64;
        self.alpha += w * s.alpha as f64;
    }

    /// Adds the sums of another accumulation of the same pixel.
    pub fn merge_from(&mut self, o: &PixelSums) {
        self.w += o.w;
        self.n += o.n;
        for c in 0..3 {
            self.l[c] += o.l[c];
            self.l2[c] += o.l2[c];
            self.albedo[c] += o.albedo[c];
            self.normal[c] += o.normal[c];
        }
        self.depth += o.depth;
        self.alpha += o.alpha;
    }
}

/// The film of one render: the full image, of which the crop window is rendered.
#[derive(Clone, Debug)]
pub struct Film {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Row-major pixel sums, row 0 at the top.
    pub pixels: Vec<PixelSums>,
}

/// A developed image: named layers of float channels, row-major, row 0 at the top.
#[derive(Clone, Debug)]
pub struct Layer {
    /// Layer name (`beauty`, `albedo`, …; DESIGN.md §4).
    pub name: &'static str,
    /// Channel names (`R G B A`, `X Y Z`, …).
    pub channels: &'static [&'static str],
    /// Interleaved values, `channels.len()` per pixel.
    pub data: Vec<f32>,
}

impl Film {
    /// An empty film.
    pub fn new(width: u32, height: u32) -> Film {
        Film { width, height, pixels: vec![PixelSums::default(); (width * height) as usize] }
    }

    /// Adds the sums of another film of the same size (e.g. another sample range).
    pub fn merge(&mut self, other: &Film) {
        assert_eq!((self.width, self.height), (other.width, other.height), "film sizes differ");
        for (a, b) in self.pixels.iter_mut().zip(&other.pixels) {
            a.merge_from(b);
        }
    }

    /// Beauty (RGBA), albedo, normal, depth and per-sample variance of beauty.
    pub fn develop(&self) -> Vec<Layer> {
        let n = self.pixels.len();
        let mut beauty = Vec::with_capacity(n * 4);
        let mut albedo = Vec::with_capacity(n * 3);
        let mut normal = Vec::with_capacity(n * 3);
        let mut depth = Vec::with_capacity(n);
        let mut variance = Vec::with_capacity(n * 3);
        for p in &self.pixels {
            let inv = if p.w > 0.0 { 1.0 / p.w } else { 0.0 };
            for c in 0..3 {
                let mean = p.l[c] * inv;
                beauty.push(mean as f32);
                albedo.push((p.albedo[c] * inv) as f32);
                normal.push((p.normal[c] * inv) as f32);
                // Unbiased sample variance of L (weighted; exact for unit weights).
                let var = if p.n > 1 {
                    ((p.l2[c] * inv - mean * mean) * p.n as f64 / (p.n - 1) as f64).max(0.0)
                } else {
                    0.0
                };
                variance.push(var as f32);
            }
            beauty.push((p.alpha * inv) as f32);
            depth.push((p.depth * inv) as f32);
        }
        vec![
            Layer { name: "beauty", channels: &["R", "G", "B", "A"], data: beauty },
            Layer { name: "albedo", channels: &["R", "G", "B"], data: albedo },
            Layer { name: "normal", channels: &["X", "Y", "Z"], data: normal },
            Layer { name: "depth", channels: &["Z"], data: depth },
            Layer { name: "variance", channels: &["R", "G", "B"], data: variance },
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn develop_gives_means_and_sample_variance_and_merge_is_exact() {
        let mut a = Film::new(2, 1);
        let mut b = Film::new(2, 1);
        let vals = [1.0f32, 2.0, 3.0, 6.0];
        for (k, v) in vals.iter().enumerate() {
            let s = SampleValue { l: Rgb::splat(*v), alpha: 1.0, ..Default::default() };
            if k < 2 { a.pixels[0].add(&s, 1.0) } else { b.pixels[0].add(&s, 1.0) }
        }
        a.merge(&b);
        let layers = a.develop();
        let beauty = &layers[0].data;
        assert_eq!(beauty[0], 3.0);
        assert_eq!(beauty[3], 1.0);
        // Sample variance of {1,2,3,6} is 14/3.
        assert!((layers[4].data[0] - 14.0 / 3.0).abs() < 1e-5);
        // The empty pixel develops to zero, not NaN.
        assert_eq!(beauty[4], 0.0);
    }
}
