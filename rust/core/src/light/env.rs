//! Lat-long environment maps, importance sampled by luminance × sin θ
//! (pbrt-v4 §12.5.2 uses the same piecewise-constant 2D scheme over the image).
//!
//! Orientation: the top image row is +Z (zenith); u = 0.5 looks along +X and u grows towards
//! −Y (u = 0.5 − φ/2π with φ = atan2(y, x)), the layout of Blender's Environment Texture.
//! `rotation_deg` turns the map about +Z.

use crate::texture::Image;
use covray_math::distrib::Distribution2D;
use covray_math::spectrum::luminance;
use covray_math::{PI, Rgb, Vec2, Vec3A};
use covray_scene::WrapMode;
use std::sync::Arc;

/// An importance-sampled lat-long environment.
#[derive(Clone, Debug)]
pub struct EnvMap {
    image: Arc<Image>,
    strength: f32,
    cos_rot: f32,
    sin_rot: f32,
    dist: Distribution2D,
    mean_luminance: f32,
}

impl EnvMap {
    /// Builds the sampling distribution of `image` (linear RGB).
    pub fn new(image: Arc<Image>, strength: f32, rotation_deg: f32) -> EnvMap {
        let (w, h) = (image.width as usize, image.height as usize);
        let lum = image.luminance_texels();
        // Max over the 3x3 neighbourhood: the bilinear lookup can be non-zero where a texel is
        // black, and the density must cover it.
        let mut weights = vec![0.0f32; w * h];
        let mut sum = 0.0f64;
        for y in 0..h {
            let sin_theta = (PI * (y as f32 + 0.5) / h as f32).sin();
            for x in 0..w {
                let mut m = 0.0f32;
                for dy in [-1i64, 0, 1] {
                    let yy = (y as i64 + dy).clamp(0, h as i64 - 1) as usize;
                    for dx in [-1i64, 0, 1] {
                        let xx = (x as i64 + dx).rem_euclid(w as i64) as usize;
                        m = m.max(lum[yy * w + xx]);
                    }
                }
                weights[y * w + x] = m * sin_theta;
                sum += (lum[y * w + x] * sin_theta) as f64;
            }
        }
        let (s, c) = rotation_deg.to_radians().sin_cos();
        let mean_luminance = strength * (sum / (w * h) as f64 * PI as f64 / 2.0) as f32;
        EnvMap {
            dist: Distribution2D::new(&weights, w, h),
            image,
            strength,
            cos_rot: c,
            sin_rot: s,
            mean_luminance,
        }
    }

    /// Mean luminance over the sphere (for light selection).
    pub fn mean_luminance(&self) -> f32 {
        self.mean_luminance
    }

    #[inline]
    fn to_local(&self, d: Vec3A) -> Vec3A {
        Vec3A::new(self.cos_rot * d.x + self.sin_rot * d.y, -self.sin_rot * d.x + self.cos_rot * d.y, d.z)
    }

    #[inline]
    fn to_world(&self, d: Vec3A) -> Vec3A {
        Vec3A::new(self.cos_rot * d.x - self.sin_rot * d.y, self.sin_rot * d.x + self.cos_rot * d.y, d.z)
    }

    /// (s, t) image-space coordinates of a local direction: s = u, t = 0 at the top row.
    #[inline]
    fn dir_to_st(d: Vec3A) -> Vec2 {
        let phi = d.y.atan2(d.x);
        let s = (0.5 - phi / (2.0 * PI)).rem_euclid(1.0);
        let t = d.x.hypot(d.y).atan2(d.z) / PI;
        Vec2::new(s, t)
    }

    /// Radiance arriving from world direction `d` (unit).
    #[inline]
    pub fn eval(&self, d: Vec3A) -> Rgb {
        let st = Self::dir_to_st(self.to_local(d));
        // Longitude wraps around; latitude stops at the poles.
        let v = self.image.bilinear(Vec2::new(st.x, 1.0 - st.y), [WrapMode::Repeat, WrapMode::Clamp]);
        Rgb::new(v[0], v[1], v[2]) * self.strength
    }

    /// Samples a direction; returns (direction, radiance, solid-angle pdf).
    #[inline]
    pub fn sample(&self, u: Vec2) -> Option<(Vec3A, Rgb, f32)> {
        let (st, pdf_st) = self.dist.sample(u);
        let theta = PI * st.y;
        let phi = 2.0 * PI * (0.5 - st.x);
        let sin_theta = theta.sin();
        if !(sin_theta > 0.0 && pdf_st > 0.0) {
            return None;
        }
        let local = Vec3A::new(sin_theta * phi.cos(), sin_theta * phi.sin(), theta.cos());
        let d = self.to_world(local);
        let pdf = pdf_st / (2.0 * PI * PI * sin_theta);
        Some((d, self.eval(d), pdf))
    }

    /// Solid-angle density of `sample` producing world direction `d`.
    #[inline]
    pub fn pdf(&self, d: Vec3A) -> f32 {
        let local = self.to_local(d);
        // hypot(x, y), not sqrt(1 − z²): the latter loses all precision near the poles.
        let sin_theta = local.x.hypot(local.y);
        if !(sin_theta > 0.0) {
            return 0.0;
        }
        self.dist.pdf(Self::dir_to_st(local)) / (2.0 * PI * PI * sin_theta)
    }

    /// Luminance of the radiance from `d` (for tests and statistics).
    pub fn luminance(&self, d: Vec3A) -> f32 {
        luminance(self.eval(d))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use covray_math::rng::Pcg32;

    fn env() -> EnvMap {
        // 16x8 map with a bright blob and a dim floor.
        let (w, h) = (16u32, 8u32);
        let mut data = vec![0.1f32; (w * h * 3) as usize];
        for c in 0..3 {
            data[((2 * w + 5) * 3 + c) as usize] = 50.0;
        }
        let (img, _) = Image::from_linear(w, h, 3, data);
        EnvMap::new(Arc::new(img), 2.0, 30.0)
    }

    #[test]
    fn sample_pdf_matches_pdf_and_estimates_the_integral() {
        let e = env();
        let mut r = Pcg32::new(3, 4);
        let n = 200_000;
        let mut est = 0.0f64;
        for _ in 0..n {
            let (d, li, pdf) = e.sample(Vec2::new(r.next_f32(), r.next_f32())).unwrap();
            let p2 = e.pdf(d);
            assert!((pdf - p2).abs() <= 2e-3 * pdf.max(1e-3), "{pdf} {p2}");
            est += (luminance(li) / pdf) as f64;
        }
        est /= n as f64;
        // Reference: uniform-sphere quadrature of the same radiance.
        let m = 400;
        let mut quad = 0.0f64;
        for i in 0..m {
            for j in 0..2 * m {
                let z = 1.0 - 2.0 * (i as f32 + 0.5) / m as f32;
                let phi = 2.0 * PI * (j as f32 + 0.5) / (2 * m) as f32;
                let s = (1.0 - z * z).sqrt();
                quad += e.luminance(Vec3A::new(s * phi.cos(), s * phi.sin(), z)) as f64;
            }
        }
        quad *= 4.0 * PI as f64 / (2 * m * m) as f64;
        assert!((est - quad).abs() < 0.01 * quad, "importance {est} vs quadrature {quad}");
    }

    #[test]
    fn top_row_is_the_zenith_and_centre_faces_plus_x() {
        let (w, h) = (8u32, 4u32);
        let mut data = vec![0.0f32; (w * h) as usize];
        data[0..w as usize].fill(1.0); // top row
        data[(2 * w + 4) as usize] = 7.0; // centre column, just below the horizon
        let (img, _) = Image::from_linear(w, h, 1, data);
        let e = EnvMap::new(Arc::new(img), 1.0, 0.0);
        assert!(e.eval(Vec3A::Z).x > 0.9);
        assert!(e.eval(-Vec3A::Z).x < 1e-6);
        let d = Vec3A::new(1.0, 0.0, -0.3).normalize();
        assert!(e.eval(d).x > 1.0, "{}", e.eval(d).x);
    }
}
