//! Lambertian reflection f = R/π (Lambert 1760), sampled with the cosine-weighted hemisphere
//! (Malley's method; pbrt-v4 §A.5.3). Reflects on the side of `wo` (two-sided).

use crate::{BsdfSample, BxdfModel, LobeFlags, Transport};
use covray_math::float::COS_GRAZING;
use covray_math::sampling::{cosine_hemisphere_pdf, square_to_cosine_hemisphere};
use covray_math::{INV_PI, Rgb, Vec2, Vec3A};

/// Lambertian reflection with albedo `reflectance` (clamped to [0, 1] per channel).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diffuse {
    reflectance: Rgb,
}

impl Diffuse {
    /// A Lambertian surface; the albedo is clamped to [0, 1] (NaN becomes 0).
    #[inline]
    pub fn new(reflectance: Rgb) -> Self {
        Self { reflectance: reflectance.max(Rgb::ZERO).min(Rgb::ONE) }
    }

    /// The (clamped) albedo.
    #[inline(always)]
    pub fn reflectance(&self) -> Rgb {
        self.reflectance
    }
}

impl BxdfModel for Diffuse {
    #[inline]
    fn flags(&self) -> LobeFlags {
        if self.reflectance == Rgb::ZERO { LobeFlags::NONE } else { LobeFlags::DIFFUSE_REFLECTION }
    }

    #[inline]
    fn eval(&self, wo: Vec3A, wi: Vec3A, _mode: Transport) -> Rgb {
        if wo.z.abs() < COS_GRAZING || wi.z.abs() < COS_GRAZING || wo.z * wi.z < 0.0 {
            return Rgb::ZERO;
        }
        self.reflectance * INV_PI
    }

    #[inline]
    fn sample(&self, wo: Vec3A, _uc: f32, u: Vec2, _mode: Transport) -> Option<BsdfSample> {
        if wo.z.abs() < COS_GRAZING {
            return None;
        }
        let mut wi = square_to_cosine_hemisphere(u);
        if wi.z < COS_GRAZING {
            return None;
        }
        let pdf = cosine_hemisphere_pdf(wi.z);
        if wo.z < 0.0 {
            wi.z = -wi.z;
        }
        Some(BsdfSample {
            f: self.reflectance * INV_PI,
            wi,
            pdf,
            flags: LobeFlags::DIFFUSE_REFLECTION,
            eta: 1.0,
        })
    }

    #[inline]
    fn pdf(&self, wo: Vec3A, wi: Vec3A, _mode: Transport) -> f32 {
        if wo.z.abs() < COS_GRAZING || wi.z.abs() < COS_GRAZING || wo.z * wi.z < 0.0 {
            return 0.0;
        }
        cosine_hemisphere_pdf(wi.z.abs())
    }
}
