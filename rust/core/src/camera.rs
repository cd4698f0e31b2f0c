//! The camera (perspective, pinhole or thin lens, or orthographic) and its pixel
//! reconstruction filter.
//!
//! Camera space: the camera looks down −Z with +Y up and +X right (USD, OpenGL). Raster space:
//! (0, 0) is the top-left corner of the image, x grows right and y grows down, in pixels.
//!
//! A raster point maps linearly to an image-plane point q = ndc · half + shift. A perspective
//! camera's ray goes from the eye along (q, −1): a pixel step turns the ray (an angular
//! footprint). An orthographic camera's ray starts at (q, 0) and goes along −Z: a pixel step
//! moves the ray sideways by a fixed length (a spatial footprint), whatever the distance.

use covray_math::distrib::Distribution1D;
use covray_math::sampling::square_to_disk_concentric;
use covray_math::{DVec3, Mat4, Vec2, Vec3, Vec3A};
use covray_scene::{CameraDesc, FilmDesc, FilterDesc, FovAxis, Placement, Projection};

use crate::geometry::Ray;

/// A perspective or orthographic camera.
#[derive(Clone, Debug)]
pub struct Camera {
    world_from_camera: Mat4,
    /// Camera position in world space (an orthographic camera: the image centre).
    pub position: Vec3A,
    /// Unit view direction in world space.
    pub forward: Vec3A,
    /// Half extent of the image plane along x and y: tan of the half field of view
    /// (perspective, plane at unit distance) or half the view size in camera units
    /// (orthographic).
    tan_half: Vec2,
    orthographic: bool,
    shift: Vec2,
    width: f32,
    height: f32,
    lens_radius: f32,
    focus_distance: f32,
    near: f32,
    far: f32,
    /// Smallest per-pixel angle step over the image along x and y (radians), for the
    /// camera-based footprint after non-specular bounces (pbrt-v4 `Approximate_dp_dxy`).
    min_pixel_angle: [f64; 2],
}

/// Standard deviation, in pixels, of the Gaussian that covariance tracing assigns to a pixel
/// (THEORY.md §5.1: with EWA's 2σ convention this reproduces one-pixel ray differentials).
pub const PIXEL_SIGMA: f64 = 0.5;

/// Converts a row-major, column-vector matrix of the scene description to glam's layout.
pub fn mat4_from_row_major(m: &[f32; 16]) -> Mat4 {
    Mat4::from_cols_array(m).transpose()
}

impl Camera {
    /// Builds from a validated description.
    pub fn new(desc: &CameraDesc, film: &FilmDesc) -> Camera {
        let world_from_camera = match &desc.placement {
            Placement::LookAt { origin, target, up } => {
                let o = Vec3::from(*origin);
                let fwd = (Vec3::from(*target) - o).normalize();
                let right = fwd.cross(Vec3::from(*up)).normalize();
                let true_up = right.cross(fwd);
                Mat4::from_cols(right.extend(0.0), true_up.extend(0.0), (-fwd).extend(0.0), o.extend(1.0))
            }
            Placement::Matrix(m) => mat4_from_row_major(m),
        };
        let (w, h) = (film.width as f32, film.height as f32);
        let orthographic = desc.projection == Projection::Orthographic;
        let t = if orthographic { 0.5 * desc.ortho_size } else { (desc.fov_deg.to_radians() * 0.5).tan() };
        let along_x = match desc.fov_axis {
            FovAxis::X => true,
            FovAxis::Y => false,
            FovAxis::Larger => w >= h,
            FovAxis::Smaller => w < h,
        };
        let tan_half = if along_x { Vec2::new(t, t * h / w) } else { Vec2::new(t * w / h, t) };
        // A shift of 1 moves the image by the full extent of the fitted axis.
        let shift = Vec2::from(desc.shift) * 2.0 * t;
        let position = world_from_camera.transform_point3a(Vec3A::ZERO);
        let forward = world_from_camera.transform_vector3a(-Vec3A::Z).normalize();
        let mut cam = Camera {
            world_from_camera,
            position,
            forward,
            tan_half,
            orthographic,
            shift,
            width: w,
            height: h,
            lens_radius: desc.lens_radius,
            focus_distance: desc.focus_distance,
            near: desc.near_clip,
            far: desc.far_clip.unwrap_or(f32::INFINITY),
            min_pixel_angle: [0.0; 2],
        };
        // pbrt-v4 finds the smallest camera differentials on a grid over the image.
        let mut min = [f64::INFINITY; 2];
        for i in 0..=16 {
            for j in 0..=16 {
                let p = Vec2::new(w * i as f32 / 16.0, h * j as f32 / 16.0);
                let (_, jx, jy) = cam.pixel_direction_derivatives(p);
                min[0] = min[0].min(jx[0].hypot(jx[1]));
                min[1] = min[1].min(jy[0].hypot(jy[1]));
            }
        }
        cam.min_pixel_angle = min;
        cam
    }

    /// True for an orthographic camera.
    pub fn is_orthographic(&self) -> bool {
        self.orthographic
    }

    /// The raster position of world point `p` (the inverse of the pinhole, or orthographic,
    /// ray through it), or `None` behind the camera.
    pub fn raster_from_world(&self, p: Vec3A) -> Option<Vec2> {
        let c = self.world_from_camera.inverse().transform_point3a(p);
        if !(c.z < 0.0) {
            return None;
        }
        let xy = if self.orthographic { Vec2::new(c.x, c.y) } else { Vec2::new(c.x, c.y) / -c.z };
        let ndc = (xy - self.shift) / self.tan_half;
        Some(Vec2::new((ndc.x + 1.0) * 0.5 * self.width, (1.0 - ndc.y) * 0.5 * self.height))
    }

    /// The smallest per-pixel angle steps over the image (x, y), in radians (0 for an
    /// orthographic camera, whose rays are parallel: see [`Camera::pixel_spacing`]).
    pub fn min_pixel_angle(&self) -> [f64; 2] {
        self.min_pixel_angle
    }

    /// An orthographic camera's pixel size in world units along raster x and y (the same
    /// everywhere and at every distance); `None` for a perspective camera.
    pub fn pixel_spacing(&self) -> Option<[f64; 2]> {
        self.orthographic.then(|| {
            let dx = self.world_from_camera.transform_vector3a(Vec3A::new(
                2.0 * self.tan_half.x / self.width,
                0.0,
                0.0,
            ));
            let dy = self.world_from_camera.transform_vector3a(Vec3A::new(
                0.0,
                2.0 * self.tan_half.y / self.height,
                0.0,
            ));
            [dx.length() as f64, dy.length() as f64]
        })
    }

    /// World-space camera right and up axes (unit).
    pub fn right_up(&self) -> (Vec3A, Vec3A) {
        (
            self.world_from_camera.transform_vector3a(Vec3A::X).normalize(),
            self.world_from_camera.transform_vector3a(Vec3A::Y).normalize(),
        )
    }

    /// The ray frame around the pinhole ray through raster point `p`, and the gnomonic direction
    /// offsets (in that frame's e_x, e_y) of one pixel step along raster x and y: the camera's
    /// ray-differential directions. The camera direction is linear in the raster position, so
    /// these derivatives are exact; the offset of D + δ around D is δ⊥/|D|. An orthographic
    /// camera's rays are parallel: its offsets are zero, and its footprint is the spatial one
    /// of [`Camera::pixel_differentials`].
    pub fn pixel_direction_derivatives(&self, p: Vec2) -> ([DVec3; 3], [f64; 2], [f64; 2]) {
        let (frame, dx, dy) = self.pixel_differentials(p);
        (frame, [dx[2], dx[3]], [dy[2], dy[3]])
    }

    /// The ray frame around the central ray through raster point `p`, and the offsets
    /// (x, y, u, v) in that frame (positions along e_x, e_y; gnomonic directions) of the rays
    /// one pixel step away along raster x and y, at the ray's origin: the camera's complete
    /// ray differentials. Perspective: (0, 0, δ⊥/|D|), angular only. Orthographic: the pixel's
    /// world-space step (Δx, Δy, 0, 0), spatial only.
    pub fn pixel_differentials(&self, p: Vec2) -> ([DVec3; 3], [f64; 4], [f64; 4]) {
        use crate::covariance::ops::ray_frame;
        let world = |v: Vec3A| -> DVec3 {
            let w = self.world_from_camera.transform_vector3a(v);
            DVec3::new(w.x as f64, w.y as f64, w.z as f64)
        };
        let dx = world(Vec3A::new(2.0 * self.tan_half.x / self.width, 0.0, 0.0));
        let dy = world(Vec3A::new(0.0, -2.0 * self.tan_half.y / self.height, 0.0));
        if self.orthographic {
            let frame = ray_frame(world(-Vec3A::Z).normalize());
            let offset = |d: DVec3| [d.dot(frame[0]), d.dot(frame[1]), 0.0, 0.0];
            return (frame, offset(dx), offset(dy));
        }
        let big_d = world(self.camera_dir(self.image_point(p)));
        let len = big_d.length();
        let frame = ray_frame(big_d / len);
        let offset = |d: DVec3| [0.0, 0.0, d.dot(frame[0]) / len, d.dot(frame[1]) / len];
        (frame, offset(dx), offset(dy))
    }

    /// The image-plane point q = ndc · half + shift of raster point `p` (camera units).
    #[inline]
    fn image_point(&self, p: Vec2) -> Vec2 {
        let ndc = Vec2::new(2.0 * p.x / self.width - 1.0, 1.0 - 2.0 * p.y / self.height);
        ndc * self.tan_half + self.shift
    }

    /// The perspective camera-space direction (z = −1) through image-plane point `q`.
    #[inline]
    fn camera_dir(&self, q: Vec2) -> Vec3A {
        Vec3A::new(q.x, q.y, -1.0)
    }

    /// The primary ray through raster point `p_raster`, with lens sample `u_lens`. The direction
    /// is unit length; the ray starts at the near clip plane and ends at the far one.
    #[inline]
    pub fn generate_ray(&self, p_raster: Vec2, u_lens: Vec2) -> Ray {
        let q = self.image_point(p_raster);
        let (mut o, mut d) = if self.orthographic {
            (Vec3A::new(q.x, q.y, 0.0), -Vec3A::Z)
        } else {
            (Vec3A::ZERO, self.camera_dir(q))
        };
        if self.lens_radius > 0.0 && !self.orthographic {
            let lens = self.lens_radius * square_to_disk_concentric(u_lens);
            let p_focus = d * self.focus_distance;
            o = Vec3A::new(lens.x, lens.y, 0.0);
            d = p_focus - o;
        }
        let dn = d.normalize();
        let o_w = self.world_from_camera.transform_point3a(o);
        // `+ 0` turns −0 components into +0: an axis-aligned ray (every orthographic ray of
        // an unrotated camera) with a −0 component misses everything in the BVH traversal.
        let d_w = self.world_from_camera.transform_vector3a(dn).normalize() + Vec3A::ZERO;
        // Clip planes are along the ray, as Mitsuba and pbrt measure them.
        let mut ray = Ray::new(o_w + d_w * self.near, d_w);
        ray.t_max = self.far - self.near;
        ray
    }

    /// The primal covariance of the pixel filter's light field around the pinhole/central ray
    /// through raster point `p` (THEORY.md §5.1): positions from the lens, directions from the
    /// per-pixel direction derivatives J with a Gaussian pixel filter of σ = 0.5 px, shrunk by
    /// the number of strata min(spp, 64) as pbrt scales ray differentials; for a thin lens the
    /// aperture adds S_xx = r²/4, S_xu = −S_xx/z_f, S_uu += S_xx/z_f² with z_f the distance to the
    /// focus plane along the ray. An orthographic camera's pixel is a Gaussian over positions
    /// with no angular spread: the same formula on the spatial block, from its pixel steps.
    pub fn ray_covariance(&self, p: Vec2, spp: u32) -> crate::covariance::RayCov {
        use covray_math::sym::Sym4;
        let (frame, jx, jy) = self.pixel_differentials(p);
        let d0 = frame[2];
        let var = PIXEL_SIGMA * PIXEL_SIGMA / spp.clamp(1, 64) as f64;
        let mut s = Sym4::ZERO;
        // J Jᵀ σ² over all four coordinates (one of the blocks is zero).
        for i in 0..4 {
            for j in i..4 {
                let v = var * (jx[i] * jx[j] + jy[i] * jy[j]);
                if v != 0.0 {
                    s.set(i, j, v);
                }
            }
        }
        if self.lens_radius > 0.0 && !self.orthographic {
            let sxx = (self.lens_radius as f64).powi(2) / 4.0;
            let cos = d0.dot(DVec3::new(self.forward.x as f64, self.forward.y as f64, self.forward.z as f64));
            let zf = self.focus_distance as f64 / cos.max(1e-6);
            for i in 0..2 {
                s.set(i, i, sxx);
                s.set(i, i + 2, -sxx / zf);
                s.set(i + 2, i + 2, s.get(i + 2, i + 2) + sxx / (zf * zf));
            }
        }
        crate::covariance::RayCov { s, frame }
    }

    /// Distance along the view axis of world point `p` (the `depth` AOV).
    #[inline]
    pub fn view_depth(&self, p: Vec3A) -> f32 {
        (p - self.position).dot(self.forward)
    }
}

/// A separable pixel reconstruction filter, importance sampled: each camera sample lands at an
/// offset drawn from the filter and carries the weight f/pdf (pbrt-v4 §8.8).
#[derive(Clone, Debug)]
pub enum PixelFilter {
    /// Box of half-width `radius` pixels; weight 1.
    Box {
        /// Half-width.
        radius: f32,
    },
    /// Truncated Gaussian, shifted to reach zero at `radius` (pbrt-v4 `GaussianFilter`).
    Gaussian {
        /// Truncation radius in pixels.
        radius: f32,
        /// Standard deviation in pixels.
        sigma: f32,
        /// Tabulated 1D density over [−radius, radius].
        dist: Distribution1D,
    },
}

const FILTER_TABLE: usize = 64;

impl PixelFilter {
    /// Builds from the description.
    pub fn new(desc: &FilterDesc) -> Self {
        match *desc {
            FilterDesc::Box { radius } => PixelFilter::Box { radius },
            FilterDesc::Gaussian { radius, sigma } => {
                let table: Vec<f32> = (0..FILTER_TABLE)
                    .map(|i| {
                        let x = ((i as f32 + 0.5) / FILTER_TABLE as f32 * 2.0 - 1.0) * radius;
                        gaussian_1d(x, radius, sigma)
                    })
                    .collect();
                PixelFilter::Gaussian { radius, sigma, dist: Distribution1D::new(&table) }
            }
        }
    }

    /// Largest offset a sample may have, in pixels.
    pub fn radius(&self) -> f32 {
        match self {
            PixelFilter::Box { radius } | PixelFilter::Gaussian { radius, .. } => *radius,
        }
    }

    /// Samples an offset from the pixel centre and its weight.
    #[inline]
    pub fn sample(&self, u: Vec2) -> (Vec2, f32) {
        match self {
            PixelFilter::Box { radius } => ((2.0 * u - Vec2::ONE) * *radius, 1.0),
            PixelFilter::Gaussian { radius, sigma, dist } => {
                let (x, px, _) = dist.sample_continuous(u.x);
                let (y, py, _) = dist.sample_continuous(u.y);
                let off = (Vec2::new(x, y) * 2.0 - Vec2::ONE) * *radius;
                // pdf over offsets is p(x)/(2r); the normalized filter is f/(∫f)².
                let norm = (2.0 * *radius * dist.integral() as f32).powi(2);
                let f = gaussian_1d(off.x, *radius, *sigma) * gaussian_1d(off.y, *radius, *sigma) / norm;
                let pdf = px * py / (4.0 * radius * radius);
                (off, if pdf > 0.0 { f / pdf } else { 0.0 })
            }
        }
    }
}

fn gaussian_1d(x: f32, radius: f32, sigma: f32) -> f32 {
    let g = |x: f32| (-(x * x) / (2.0 * sigma * sigma)).exp();
    (g(x) - g(radius)).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam(fov_axis: FovAxis, w: u32, h: u32) -> Camera {
        let desc = CameraDesc {
            placement: Placement::LookAt {
                origin: [0.0, -5.0, 0.0],
                target: [0.0, 0.0, 0.0],
                up: [0.0, 0.0, 1.0],
            },
            fov_deg: 90.0,
            fov_axis,
            ..CameraDesc::default()
        };
        Camera::new(&desc, &FilmDesc { width: w, height: h, ..FilmDesc::default() })
    }

    #[test]
    fn centre_ray_looks_at_target_and_corners_span_the_fov() {
        let c = cam(FovAxis::X, 200, 100);
        let r = c.generate_ray(Vec2::new(100.0, 50.0), Vec2::ZERO);
        assert!((r.d - Vec3A::Y).length() < 1e-6, "{}", r.d);
        // Right edge of a 90° horizontal fov: 45° to +x (image right is world +x here).
        let r = c.generate_ray(Vec2::new(200.0, 50.0), Vec2::ZERO);
        assert!((r.d - Vec3A::new(1.0, 1.0, 0.0).normalize()).length() < 1e-5, "{}", r.d);
        // Top row looks up (+z), half the horizontal tangent for a 2:1 image.
        let r = c.generate_ray(Vec2::new(100.0, 0.0), Vec2::ZERO);
        assert!((r.d.z / r.d.y - 0.5).abs() < 1e-5, "{}", r.d);
    }

    #[test]
    fn larger_axis_fit_matches_explicit_axis() {
        let a = cam(FovAxis::Larger, 100, 200).generate_ray(Vec2::new(0.0, 0.0), Vec2::ZERO);
        let b = cam(FovAxis::Y, 100, 200).generate_ray(Vec2::new(0.0, 0.0), Vec2::ZERO);
        assert!((a.d - b.d).length() < 1e-6);
    }

    #[test]
    fn thin_lens_rays_meet_on_the_focus_plane() {
        let desc = CameraDesc { lens_radius: 0.2, focus_distance: 3.0, ..CameraDesc::default() };
        let film = FilmDesc { width: 64, height: 64, ..FilmDesc::default() };
        let c = Camera::new(&desc, &film);
        let p = Vec2::new(20.0, 40.0);
        let pin = c.generate_ray(p, Vec2::splat(0.5));
        let focus = |r: &Ray| r.at((3.0 - 0.0) / r.d.dot(c.forward));
        let target = focus(&pin);
        for u in [Vec2::new(0.1, 0.2), Vec2::new(0.9, 0.7), Vec2::new(0.5, 0.0)] {
            let r = c.generate_ray(p, u);
            assert!((focus(&r) - target).length() < 1e-4);
        }
    }

    fn ortho(size: f32, w: u32, h: u32) -> Camera {
        let desc = CameraDesc {
            placement: Placement::LookAt {
                origin: [0.0, -5.0, 0.0],
                target: [0.0, 0.0, 0.0],
                up: [0.0, 0.0, 1.0],
            },
            projection: Projection::Orthographic,
            ortho_size: size,
            fov_axis: FovAxis::X,
            ..CameraDesc::default()
        };
        Camera::new(&desc, &FilmDesc { width: w, height: h, ..FilmDesc::default() })
    }

    #[test]
    fn orthographic_rays_are_parallel_and_span_the_view_size() {
        let c = ortho(4.0, 200, 100);
        let centre = c.generate_ray(Vec2::new(100.0, 50.0), Vec2::ZERO);
        assert!(
            (centre.d - Vec3A::Y).length() < 1e-6 && (centre.o - Vec3A::new(0.0, -5.0, 0.0)).length() < 1e-6
        );
        // Right edge: 2 units to +x; top edge: half the height of a 4 × 2 view, +z.
        let r = c.generate_ray(Vec2::new(200.0, 50.0), Vec2::new(0.9, 0.1));
        assert!((r.d - Vec3A::Y).length() < 1e-6, "{}", r.d);
        assert!((r.o - Vec3A::new(2.0, -5.0, 0.0)).length() < 1e-5, "{}", r.o);
        let r = c.generate_ray(Vec2::new(100.0, 0.0), Vec2::ZERO);
        assert!((r.o - Vec3A::new(0.0, -5.0, 1.0)).length() < 1e-5, "{}", r.o);
        // The inverse maps a point at any depth back to its pixel.
        let p = Vec2::new(37.0, 81.5);
        let r = c.generate_ray(p, Vec2::ZERO);
        for t in [0.5, 3.0, 40.0] {
            let back = c.raster_from_world(r.at(t)).unwrap();
            assert!((back - p).length() < 1e-3, "{back} at t = {t}");
        }
        let sp = c.pixel_spacing().unwrap();
        assert!((sp[0] - 0.02).abs() < 1e-8 && (sp[1] - 0.02).abs() < 1e-8, "{sp:?}");
    }

    #[test]
    fn generated_directions_have_no_negative_zeros() {
        // An unrotated matrix placement: world_from_camera · (0, 0, −1) has −0 in x and y.
        let m = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 1.0];
        let desc = CameraDesc {
            placement: Placement::Matrix(m),
            projection: Projection::Orthographic,
            ..CameraDesc::default()
        };
        let c = Camera::new(&desc, &FilmDesc { width: 8, height: 8, ..FilmDesc::default() });
        let d = c.generate_ray(Vec2::new(3.0, 5.0), Vec2::ZERO).d;
        assert!(d.x.is_sign_positive() && d.y.is_sign_positive() && d.z == -1.0, "{d}");
    }

    #[test]
    fn orthographic_footprint_is_spatial() {
        let c = ortho(4.0, 200, 100);
        let (frame, dx, dy) = c.pixel_differentials(Vec2::new(30.0, 70.0));
        assert!((frame[2] - DVec3::Y).length() < 1e-9);
        assert!((dx[0].hypot(dx[1]) - 0.02).abs() < 1e-7 && dx[2] == 0.0 && dx[3] == 0.0, "{dx:?}");
        assert!((dy[0].hypot(dy[1]) - 0.02).abs() < 1e-7 && dy[2] == 0.0 && dy[3] == 0.0, "{dy:?}");
        let (_, jx, jy) = c.pixel_direction_derivatives(Vec2::new(30.0, 70.0));
        assert_eq!((jx, jy), ([0.0; 2], [0.0; 2]));
        // σ = ½ px over positions, nothing over directions; travel leaves it unchanged.
        let mut cov = c.ray_covariance(Vec2::new(30.0, 70.0), 1);
        let sigma2 = 0.25 * 0.02f64 * 0.02;
        let close = |a: f64| (a / sigma2 - 1.0).abs() < 1e-6;
        assert!(close(cov.s.get(0, 0)) && close(cov.s.get(1, 1)), "{:?}", cov.s);
        assert!(cov.s.get(0, 1).abs() < 1e-6 * sigma2);
        assert_eq!((cov.s.get(2, 2), cov.s.get(3, 3), cov.s.get(0, 2)), (0.0, 0.0, 0.0));
        cov.travel(25.0);
        assert!(close(cov.s.get(0, 0)));
        // A perspective camera's footprint is angular.
        let p = cam(FovAxis::X, 200, 100).ray_covariance(Vec2::new(30.0, 70.0), 1);
        assert_eq!(p.s.get(0, 0), 0.0);
        assert!(p.s.get(2, 2) > 0.0);
    }

    #[test]
    fn gaussian_filter_weights_average_to_one() {
        let f = PixelFilter::new(&FilterDesc::Gaussian { radius: 1.5, sigma: 0.5 });
        let n = 128;
        let mut sum = 0.0f64;
        for i in 0..n * n {
            let u = Vec2::new(((i % n) as f32 + 0.5) / n as f32, ((i / n) as f32 + 0.5) / n as f32);
            let (off, w) = f.sample(u);
            assert!(off.abs().max_element() <= 1.5);
            sum += w as f64;
        }
        assert!((sum / (n * n) as f64 - 1.0).abs() < 0.02, "{}", sum / (n * n) as f64);
    }
}
