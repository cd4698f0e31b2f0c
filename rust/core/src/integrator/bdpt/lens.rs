//! The camera as an importance emitter, for light tracing and the camera-side densities of
//! bidirectional MIS (pbrt-v3 `PerspectiveCamera::We`, `Pdf_We`, `Sample_Wi`).
//!
//! The model is measured from the camera's own ray generation (so it can never disagree
//! with the rays camera subpaths start from): the raster → image-plane map from the rays
//! through two opposite raster corners, the near/far clip, the lens radius and the focus
//! distance from rays through the image centre. Importance W_e = 1 / (A · A_lens · cos⁴θ)
//! with A the area of the image on the plane at unit distance: it integrates to one over the
//! image (defined, and sampled, a filter radius beyond its border too), so a pixel's value is W·H times the filter-weighted splats per light subpath
//! (`Film::splat`, `SplatSums`).
//!
//! Only perspective cameras have a model: an orthographic camera's rays are parallel (a delta
//! direction per image point), so no light path can be connected to it, and scene validation
//! refuses `bdpt` with one (`/integrator/type`).

use crate::camera::Camera;
use crate::geometry::Ray;
use covray_math::sampling::square_to_disk_concentric;
use covray_math::{PI, Vec2, Vec3A};
use covray_scene::FilmDesc;

/// The camera's importance function and its sampling.
#[derive(Clone, Debug)]
pub struct CameraModel {
    /// Lens centre.
    pub pos: Vec3A,
    fwd: Vec3A,
    right: Vec3A,
    up: Vec3A,
    /// Image-plane coordinate (at unit distance) = a · raster + b, per axis.
    a: Vec2,
    b: Vec2,
    width: f32,
    height: f32,
    /// Raster margin around the image that camera samples reach (the pixel filter's radius).
    margin: f32,
    /// Area of the image on the plane at unit distance.
    area: f32,
    /// Lens radius (0: pinhole).
    pub lens_radius: f32,
    focus: f32,
    /// Distance along a camera ray where it starts.
    pub near: f32,
    far: f32,
}

/// A sampled connection to the lens from a scene point.
#[derive(Clone, Copy, Debug)]
pub struct LensSample {
    /// The point on the lens.
    pub p_lens: Vec3A,
    /// Unit direction from the lens point to the scene point.
    pub dir: Vec3A,
    /// Distance from the lens point to the scene point.
    pub dist: f32,
    /// Raster position the scene point appears at.
    pub raster: Vec2,
    /// W_e / pdf, with pdf the solid-angle density at the scene point.
    pub weight: f32,
    /// The solid-angle density at the scene point.
    pub pdf: f32,
}

impl CameraModel {
    /// Measures `camera` for a film of `film`'s size whose pixel filter reaches `margin`
    /// pixels beyond a pixel's centre ± ½ (border pixels gather camera samples from outside
    /// the image, so light tracing must splat from there too, or the border darkens).
    pub fn new(camera: &Camera, film: &FilmDesc, margin: f32) -> CameraModel {
        debug_assert!(!camera.is_orthographic(), "validation refuses bdpt with an orthographic camera");
        let (w, h) = (film.width as f32, film.height as f32);
        let (right, up) = camera.right_up();
        let fwd = camera.forward;
        let pos = camera.position;
        let centre = Vec2::splat(0.5);
        let plane = |d: Vec3A| Vec2::new(d.dot(right), d.dot(up)) / d.dot(fwd);
        let c0 = plane(camera.generate_ray(Vec2::ZERO, centre).d);
        let c1 = plane(camera.generate_ray(Vec2::new(w, h), centre).d);
        let a = Vec2::new((c1.x - c0.x) / w, (c1.y - c0.y) / h);
        let b = c0;
        let area = (a.x * w * a.y * h).abs();
        let mid = Vec2::new(0.5 * w, 0.5 * h);
        let rc = camera.generate_ray(mid, centre);
        let near = (rc.o - pos).dot(rc.d).max(0.0);
        let far = rc.t_max + near;
        let rl = camera.generate_ray(mid, Vec2::new(1.0, 0.5));
        let lens_p = rl.o - rl.d * near;
        let lens_radius = (lens_p - pos).length();
        let (lens_radius, focus) = if lens_radius > 1e-7 * (1.0 + pos.length()) {
            let xl = rl.d.dot(right) / rl.d.dot(fwd);
            let xc = rc.d.dot(right) / rc.d.dot(fwd);
            let r_signed = (lens_p - pos).dot(right);
            (lens_radius, r_signed / (xc - xl))
        } else {
            (0.0, 1.0)
        };
        let margin = (margin - 0.5).max(0.0);
        CameraModel {
            pos,
            fwd,
            right,
            up,
            a,
            b,
            width: w,
            height: h,
            margin,
            area,
            lens_radius,
            focus,
            near,
            far,
        }
    }

    #[inline]
    fn lens_area(&self) -> f32 {
        if self.lens_radius > 0.0 { PI * self.lens_radius * self.lens_radius } else { 1.0 }
    }

    /// The lens point of a camera ray (its origin moved back to the lens).
    #[inline]
    pub fn lens_point(&self, ray: &Ray) -> Vec3A {
        ray.o - ray.d * self.near
    }

    /// Where a ray leaving lens point `p_lens` in unit direction `dir` lands on the raster, if
    /// on the image or within the filter margin around it.
    pub fn raster(&self, p_lens: Vec3A, dir: Vec3A) -> Option<Vec2> {
        let cos = dir.dot(self.fwd);
        if !(cos > 0.0) {
            return None;
        }
        // The point on the focus plane the ray passes, seen from the lens centre.
        let q = if self.lens_radius > 0.0 { p_lens + dir * (self.focus / cos) - self.pos } else { dir };
        let qz = q.dot(self.fwd);
        if !(qz > 0.0) {
            return None;
        }
        let plane = Vec2::new(q.dot(self.right), q.dot(self.up)) / qz;
        let r = (plane - self.b) / self.a;
        let m = self.margin;
        (r.x >= -m && r.x < self.width + m && r.y >= -m && r.y < self.height + m && r.is_finite())
            .then_some(r)
    }

    /// Importance W_e of the ray from `p_lens` along unit `dir` (0 off the image).
    pub fn we(&self, p_lens: Vec3A, dir: Vec3A) -> f32 {
        if self.raster(p_lens, dir).is_none() {
            return 0.0;
        }
        let c = dir.dot(self.fwd);
        1.0 / (self.area * self.lens_area() * c * c * c * c)
    }

    /// Solid-angle density with which camera sampling produces unit `dir` from a lens point
    /// (raster uniform over the image; the lens point density 1/A_lens is separate).
    pub fn pdf_dir(&self, p_lens: Vec3A, dir: Vec3A) -> f32 {
        if self.raster(p_lens, dir).is_none() {
            return 0.0;
        }
        let c = dir.dot(self.fwd);
        1.0 / (self.area * c * c * c)
    }

    /// Samples a lens point to connect scene point `p` to (light tracing, t = 1).
    pub fn sample_wi(&self, p: Vec3A, u: Vec2) -> Option<LensSample> {
        let p_lens = if self.lens_radius > 0.0 {
            let d = self.lens_radius * square_to_disk_concentric(u);
            self.pos + self.right * d.x + self.up * d.y
        } else {
            self.pos
        };
        let v = p - p_lens;
        let dist = v.length();
        if !(dist > 0.0) {
            return None;
        }
        let dir = v / dist;
        if !(dist > self.near && dist < self.far) {
            return None;
        }
        let raster = self.raster(p_lens, dir)?;
        let cos = dir.dot(self.fwd);
        let pdf = dist * dist / (cos * self.lens_area());
        let we = self.we(p_lens, dir);
        Some(LensSample { p_lens, dir, dist, raster, weight: we / pdf, pdf })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use covray_scene::{CameraDesc, FovAxis, Placement};

    fn model(lens_radius: f32) -> (Camera, CameraModel) {
        let desc = CameraDesc {
            placement: Placement::LookAt {
                origin: [0.5, -4.0, 1.0],
                target: [0.0, 0.0, 0.3],
                up: [0.0, 0.0, 1.0],
            },
            fov_deg: 40.0,
            fov_axis: FovAxis::X,
            lens_radius,
            focus_distance: 3.5,
            shift: [0.1, -0.05],
            ..CameraDesc::default()
        };
        let film = FilmDesc { width: 48, height: 32, ..FilmDesc::default() };
        let c = Camera::new(&desc, &film);
        let m = CameraModel::new(&c, &film, 0.5);
        (c, m)
    }

    /// Camera rays land back on the raster point they were generated for, and the raster
    /// density of uniform image sampling is 1/(W H) per pixel area.
    #[test]
    fn rays_project_back_to_their_raster_point() {
        for r in [0.0, 0.1] {
            let (c, m) = model(r);
            for &(x, y, ux, uy) in &[(3.2, 5.7, 0.5, 0.5), (40.1, 30.5, 0.9, 0.2), (24.0, 1.0, 0.1, 0.8)] {
                let ray = c.generate_ray(Vec2::new(x, y), Vec2::new(ux, uy));
                let pr = m.raster(m.lens_point(&ray), ray.d).expect("on the image");
                assert!((pr - Vec2::new(x, y)).length() < 2e-3, "lens {r}: {pr} vs ({x}, {y})");
            }
            // ∫ pdf_dir dω over the image = 1: a Monte Carlo check over the sphere.
            let mut rng = covray_math::rng::Pcg32::new(2, 9);
            let n = 400_000;
            let mut s = 0.0f64;
            for _ in 0..n {
                let d = covray_math::sampling::square_to_uniform_sphere(Vec2::new(
                    rng.next_f32(),
                    rng.next_f32(),
                ));
                s += m.pdf_dir(m.pos, d) as f64 * 4.0 * std::f64::consts::PI;
            }
            assert!((s / n as f64 - 1.0).abs() < 0.03, "{}", s / n as f64);
        }
    }
}
