//! Warps from the unit square to common domains, each with its density and, where tests need
//! it, its inverse. (Shirley & Chiu 1997 for the concentric disk; pbrt-v4 §A.5.)

use crate::{INV_2PI, INV_4PI, INV_PI, PI};
use glam::{Vec2, Vec3A};

/// Concentric map of the square to the unit disk (Shirley & Chiu 1997).
#[inline]
pub fn square_to_disk_concentric(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, (PI / 4.0) * (o.y / o.x))
    } else {
        (o.y, PI / 2.0 - (PI / 4.0) * (o.x / o.y))
    };
    r * Vec2::new(theta.cos(), theta.sin())
}

/// Cosine-weighted hemisphere around +z (Malley's method).
#[inline]
pub fn square_to_cosine_hemisphere(u: Vec2) -> Vec3A {
    let d = square_to_disk_concentric(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3A::new(d.x, d.y, z)
}

/// Density of [`square_to_cosine_hemisphere`] in solid angle.
#[inline(always)]
pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    cos_theta.max(0.0) * INV_PI
}

/// Uniform direction on the unit sphere.
#[inline]
pub fn square_to_uniform_sphere(u: Vec2) -> Vec3A {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3A::new(r * phi.cos(), r * phi.sin(), z)
}

/// Density of [`square_to_uniform_sphere`].
pub const UNIFORM_SPHERE_PDF: f32 = INV_4PI;

/// Uniform direction on the hemisphere z > 0.
#[inline]
pub fn square_to_uniform_hemisphere(u: Vec2) -> Vec3A {
    let z = u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3A::new(r * phi.cos(), r * phi.sin(), z)
}

/// Density of [`square_to_uniform_hemisphere`].
pub const UNIFORM_HEMISPHERE_PDF: f32 = INV_2PI;

/// Uniform direction in the cone of directions within `acos(cos_max)` of +z.
#[inline]
pub fn square_to_uniform_cone(u: Vec2, cos_max: f32) -> Vec3A {
    let z = 1.0 - u.x * (1.0 - cos_max);
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3A::new(r * phi.cos(), r * phi.sin(), z)
}

/// Density of [`square_to_uniform_cone`].
#[inline(always)]
pub fn uniform_cone_pdf(cos_max: f32) -> f32 {
    1.0 / (2.0 * PI * (1.0 - cos_max))
}

/// Uniform barycentrics (b0, b1) on a triangle; the third is 1 − b0 − b1.
/// Uses the square-root parameterization (pbrt-v4 `SampleUniformTriangle`, after Heitz 2019).
#[inline]
pub fn square_to_triangle(u: Vec2) -> Vec2 {
    let (b0, b1);
    if u.x < u.y {
        b0 = u.x / 2.0;
        b1 = u.y - b0;
    } else {
        b1 = u.y / 2.0;
        b0 = u.x - b1;
    }
    Vec2::new(b0, b1)
}

/// Power heuristic with β = 2 (Veach 1997, §9.2.4), written to stay finite when a pdf is ∞.
#[inline(always)]
pub fn power_heuristic(pdf_a: f32, pdf_b: f32) -> f32 {
    if pdf_a.is_infinite() {
        return 1.0;
    }
    let a = pdf_a * pdf_a;
    let b = pdf_b * pdf_b;
    if a + b > 0.0 { a / (a + b) } else { 0.0 }
}

/// Equal-area map from the unit square to spherical coordinates of a lat-long image:
/// `u` ↦ φ ∈ [0, 2π), `v` ↦ θ ∈ [0, π]. Returns (direction, sin θ) with +z as the pole.
#[inline]
pub fn latlong_to_dir(u: Vec2) -> (Vec3A, f32) {
    let phi = 2.0 * PI * u.x;
    let theta = PI * u.y;
    let (st, ct) = theta.sin_cos();
    (Vec3A::new(st * phi.cos(), st * phi.sin(), ct), st)
}

/// Inverse of [`latlong_to_dir`].
#[inline]
pub fn dir_to_latlong(d: Vec3A) -> Vec2 {
    let theta = d.z.clamp(-1.0, 1.0).acos();
    let mut phi = d.y.atan2(d.x);
    if phi < 0.0 {
        phi += 2.0 * PI;
    }
    Vec2::new(phi * INV_2PI, theta * INV_PI)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> impl Iterator<Item = Vec2> {
        (0..n * n)
            .map(move |i| Vec2::new(((i % n) as f32 + 0.5) / n as f32, ((i / n) as f32 + 0.5) / n as f32))
    }

    #[test]
    fn warps_land_in_their_domains() {
        for u in grid(64) {
            assert!(square_to_disk_concentric(u).length() <= 1.0 + 1e-6);
            let h = square_to_cosine_hemisphere(u);
            assert!(h.z >= 0.0 && (h.length() - 1.0).abs() < 1e-5);
            assert!((square_to_uniform_sphere(u).length() - 1.0).abs() < 1e-5);
            let c = square_to_uniform_cone(u, 0.9);
            assert!(c.z >= 0.9 - 1e-6);
            let b = square_to_triangle(u);
            assert!(b.x >= 0.0 && b.y >= 0.0 && b.x + b.y <= 1.0 + 1e-6);
        }
    }

    #[test]
    fn cosine_hemisphere_mean_matches_density() {
        // E[cos θ] under the cosine density is 2/3.
        let n = 256;
        let mean: f64 =
            grid(n).map(|u| square_to_cosine_hemisphere(u).z as f64).sum::<f64>() / (n * n) as f64;
        assert!((mean - 2.0 / 3.0).abs() < 1e-3, "{mean}");
    }

    #[test]
    fn triangle_warp_is_uniform() {
        // Mean barycentric of a uniform triangle sample is 1/3 each.
        let n = 256;
        let m = grid(n).map(square_to_triangle).fold(Vec2::ZERO, |a, b| a + b) / (n * n) as f32;
        assert!((m - Vec2::splat(1.0 / 3.0)).abs().max_element() < 1e-3, "{m}");
    }

    #[test]
    fn latlong_round_trip() {
        for u in grid(32) {
            let (d, _) = latlong_to_dir(u);
            let back = dir_to_latlong(d);
            assert!((back - u).abs().max_element() < 1e-4, "{u} {back}");
        }
    }

    #[test]
    fn power_heuristic_limits() {
        assert_eq!(power_heuristic(f32::INFINITY, 1.0), 1.0);
        assert_eq!(power_heuristic(0.0, 0.0), 0.0);
        assert!((power_heuristic(1.0, 1.0) - 0.5).abs() < 1e-7);
    }
}
