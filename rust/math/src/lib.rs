//! covray-math: value types and pure functions that every other covray crate shares.
//!
//! Geometry and shading are `f32` (glam's `Vec3A` for SIMD-friendly 3-vectors); sums,
//! CDF construction and covariance algebra are `f64`. Every tolerance used by the
//! renderer lives in [`float`], so there is one place to read them.

pub mod distrib;
pub mod float;
pub mod frame;
pub mod rng;
pub mod sampling;
pub mod spectrum;
pub mod sym;

pub use glam::{DVec3, Mat3, Mat3A, Mat4, UVec2, Vec2, Vec3, Vec3A, Vec3Swizzles, Vec4};
pub use spectrum::Rgb;

/// π as `f32`.
pub const PI: f32 = std::f32::consts::PI;
/// 1/π as `f32`.
pub const INV_PI: f32 = std::f32::consts::FRAC_1_PI;
/// 1/(2π) as `f32`.
pub const INV_2PI: f32 = 0.5 * std::f32::consts::FRAC_1_PI;
/// 1/(4π) as `f32`.
pub const INV_4PI: f32 = 0.25 * std::f32::consts::FRAC_1_PI;

/// `x*x`, spelled once.
#[inline(always)]
pub fn sqr(x: f32) -> f32 {
    x * x
}

/// `sqrt(max(x, 0))`: square root that never returns NaN for tiny negative round-off.
#[inline(always)]
pub fn safe_sqrt(x: f32) -> f32 {
    x.max(0.0).sqrt()
}

/// Linear interpolation `a + t (b - a)`.
#[inline(always)]
pub fn lerp(t: f32, a: f32, b: f32) -> f32 {
    a + t * (b - a)
}
