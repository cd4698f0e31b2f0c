//! Glass-like interfaces between the exterior (index 1) and the interior (index η).
//!
//! - Smooth (α effectively zero, or η = 1): two delta lobes, mirror reflection chosen with
//!   probability R = F(cos θo) and refraction (Snell) with probability T = 1 − R
//!   (pbrt-v4 §9.5.1).
//! - Rough: Walter et al. 2007, "Microfacet Models for Refraction through Rough Surfaces":
//!   reflection Eq. 20; transmission Eq. 21 with the generalized half vector
//!   h ∝ η_i wi + η_o wo (Eq. 16), and the refraction Jacobian
//!   dω_h/dω_i = η_i² |wi·h| / (η_i wi·h + η_o wo·h)² (Eq. 17). Microfacets are sampled from
//!   the visible normals of `wo` (Heitz 2018) and reflection vs refraction is chosen with the
//!   microfacet Fresnel F(wo·h). Microfacets that face away from either direction are
//!   excluded (Walter et al. 2007 §5.1: the sign conditions χ⁺ in Eq. 19–21).
//! - η² rule (Veach 1997, §5.2, Eq. 5.14): refracted radiance is scaled by (η_o/η_i)², so
//!   `Transport::Radiance` divides transmission by η'² with η' = η(wi side)/η(wo side);
//!   `Transport::Importance` (the adjoint) does not scale.
//! - `transmittance` multiplies the transmitted part only.
//! - Widening compensation ([`Dielectric::with_widening_compensation`]) is **not applied**
//!   yet: the conductor's F = 1 table of [`crate::microfacet`] overestimates the loss of a
//!   rough interface (reflection + transmission): scaled by it, glass widened from smooth to
//!   α = (0.37, 0.28) reaches an albedo of 1.16 at normal incidence. It needs E(μ; α, η) tables
//!   of the interface itself (Kulla & Conty 2017 tabulate them per η); until then the widened
//!   glass keeps GGX's single-scattering loss.

use crate::fresnel::fr_dielectric;
use crate::microfacet::{Smith, TrowbridgeReitz, WideningCompensation, half_vector};
use crate::{BsdfSample, BxdfModel, LobeFlags, Transport};
use covray_math::float::{COS_GRAZING, PDF_MIN};
use covray_math::frame::{reflect, refract};
use covray_math::{Rgb, Vec2, Vec3A};

/// A smooth or rough (GGX) dielectric interface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dielectric {
    distrib: TrowbridgeReitz,
    eta: f32,
    transmittance: Rgb,
    /// Widening compensation of the rough lobes (1 unless requested).
    energy: WideningCompensation,
}

/// η' = η(wi side)/η(wo side) for a transmission pair (wo.z and wi.z of opposite sign).
#[inline(always)]
fn eta_crossed(wo: Vec3A, eta: f32) -> f32 {
    if wo.z > 0.0 { eta } else { 1.0 / eta }
}

impl Dielectric {
    /// A dielectric with GGX widths `alpha_x`, `alpha_y`, interior index `eta` (exterior 1) and
    /// a transmission tint (clamped to [0, 1]). A non-positive or NaN `eta` is treated as 1.
    #[inline]
    pub fn new(alpha_x: f32, alpha_y: f32, eta: f32, transmittance: Rgb) -> Self {
        let eta = if eta > 0.0 && eta.is_finite() { eta } else { 1.0 };
        Self {
            distrib: TrowbridgeReitz::new(alpha_x, alpha_y),
            eta,
            transmittance: transmittance.max(Rgb::ZERO).min(Rgb::ONE),
            energy: WideningCompensation::NONE,
        }
    }

    /// The interface with the widening compensation for a lobe widened from (`narrow_x`,
    /// `narrow_y`): currently the unchanged interface (module docs: the F = 1 conductor table
    /// would create energy).
    #[inline]
    pub fn with_widening_compensation(self, narrow_x: f32, narrow_y: f32) -> Self {
        // Not applied (module docs); the widths are taken so that callers need not change.
        let _ = (narrow_x, narrow_y);
        self
    }

    /// The widening compensation (none unless requested).
    #[inline(always)]
    pub fn energy_compensation(&self) -> WideningCompensation {
        self.energy
    }

    /// Interior index of refraction.
    #[inline(always)]
    pub fn eta(&self) -> f32 {
        self.eta
    }

    /// The microfacet distribution.
    #[inline(always)]
    pub fn distribution(&self) -> &TrowbridgeReitz {
        &self.distrib
    }

    /// True when the interface is treated as perfectly smooth (delta lobes only).
    #[inline(always)]
    pub fn is_smooth(&self) -> bool {
        self.eta == 1.0 || self.distrib.effectively_smooth()
    }

    /// The generalized half vector of a (wo, wi) pair, facing +z, with its η' (1 for
    /// reflection); `None` for degenerate pairs or microfacets that face away from wo or wi.
    #[inline]
    fn half(&self, wo: Vec3A, wi: Vec3A) -> Option<(Vec3A, f32)> {
        if wo.z.abs() < COS_GRAZING || wi.z.abs() < COS_GRAZING {
            return None;
        }
        if wo.z * wi.z > 0.0 {
            return half_vector(wo, wi).map(|h| (h, 1.0));
        }
        let etap = eta_crossed(wo, self.eta);
        let h = wi * etap + wo;
        let len2 = h.length_squared();
        if !(len2 > 1e-20) {
            return None;
        }
        let h = h / len2.sqrt();
        let h = if h.z < 0.0 { -h } else { h };
        // χ⁺: the microfacet must face wo and wi on their own sides of the macrosurface.
        if h.dot(wi) * wi.z < 0.0 || h.dot(wo) * wo.z < 0.0 {
            return None;
        }
        Some((h, etap))
    }

    /// Squared denominator (wi·h + wo·h/η')² of Walter Eq. 17/21 (divided by η_i²).
    #[inline(always)]
    fn denom(wo: Vec3A, wi: Vec3A, h: Vec3A, etap: f32) -> f32 {
        let d = wi.dot(h) + wo.dot(h) / etap;
        d * d
    }

    /// Rough transmission value for a pair whose half vector is `h` (Walter Eq. 21).
    #[inline]
    fn eval_transmission(&self, wo: Vec3A, wi: Vec3A, h: Vec3A, etap: f32, t: f32, mode: Transport) -> Rgb {
        let denom = Self::denom(wo, wi, h, etap);
        let dot = (wi.dot(h) * wo.dot(h)).abs();
        let mut f = self.energy.factor(wo.z, wi.z) * self.distrib.d(h) * self.distrib.g(wo, wi) * t * dot
            / (denom * (wi.z * wo.z).abs());
        if mode == Transport::Radiance {
            f /= etap * etap;
        }
        self.transmittance * f
    }

    #[inline]
    fn sample_smooth(&self, wo: Vec3A, uc: f32, mode: Transport) -> Option<BsdfSample> {
        let cos_o = wo.z.abs();
        let r = fr_dielectric(wo.z, self.eta);
        let t = 1.0 - r;
        if uc < r {
            let wi = Vec3A::new(-wo.x, -wo.y, wo.z);
            return Some(BsdfSample {
                f: Rgb::splat(r / cos_o),
                wi,
                pdf: r,
                flags: LobeFlags::SPECULAR_REFLECTION,
                eta: 1.0,
            });
        }
        let (wi, etap) = refract(wo, Vec3A::Z, self.eta)?;
        let cos_i = wi.z.abs();
        if cos_i < COS_GRAZING || !(t > 0.0) {
            return None;
        }
        let mut f = t / cos_i;
        if mode == Transport::Radiance {
            f /= etap * etap;
        }
        Some(BsdfSample {
            f: self.transmittance * f,
            wi,
            pdf: t,
            flags: LobeFlags::SPECULAR_TRANSMISSION,
            eta: etap,
        })
    }
}

impl BxdfModel for Dielectric {
    #[inline]
    fn flags(&self) -> LobeFlags {
        let t = if self.transmittance == Rgb::ZERO { LobeFlags::NONE } else { LobeFlags::TRANSMISSION };
        if self.is_smooth() { LobeFlags::SPECULAR_REFLECTION | t } else { LobeFlags::GLOSSY_REFLECTION | t }
    }

    #[inline]
    fn eval(&self, wo: Vec3A, wi: Vec3A, mode: Transport) -> Rgb {
        if self.is_smooth() {
            return Rgb::ZERO;
        }
        let Some((h, etap)) = self.half(wo, wi) else { return Rgb::ZERO };
        let f = fr_dielectric(wo.dot(h), self.eta);
        if wo.z * wi.z > 0.0 {
            Rgb::splat(self.energy.factor(wo.z, wi.z) * f * self.distrib.reflection_dg(wo, wi, h))
        } else {
            self.eval_transmission(wo, wi, h, etap, 1.0 - f, mode)
        }
    }

    #[inline]
    fn sample(&self, wo: Vec3A, uc: f32, u: Vec2, mode: Transport) -> Option<BsdfSample> {
        if wo.z.abs() < COS_GRAZING {
            return None;
        }
        if self.is_smooth() {
            return self.sample_smooth(wo, uc, mode);
        }
        let h = self.distrib.sample_visible(wo, u);
        let r = fr_dielectric(wo.dot(h), self.eta);
        let t = 1.0 - r;
        let pdf_h = self.distrib.visible_pdf(wo, h);
        if uc < r {
            let wi = reflect(wo, h);
            if wo.z * wi.z <= 0.0 || wi.z.abs() < COS_GRAZING {
                return None;
            }
            let pdf = pdf_h / (4.0 * wo.dot(h).abs()) * r;
            if !(pdf > PDF_MIN) {
                return None;
            }
            let f = Rgb::splat(self.energy.factor(wo.z, wi.z) * r * self.distrib.reflection_dg(wo, wi, h));
            return Some(BsdfSample { f, wi, pdf, flags: LobeFlags::GLOSSY_REFLECTION, eta: 1.0 });
        }
        let (wi, etap) = refract(wo, h, self.eta)?;
        if wo.z * wi.z >= 0.0 || wi.z.abs() < COS_GRAZING {
            return None;
        }
        let denom = Self::denom(wo, wi, h, etap);
        let pdf = pdf_h * wi.dot(h).abs() / denom * t;
        if !(pdf > PDF_MIN) {
            return None;
        }
        let f = self.eval_transmission(wo, wi, h, etap, t, mode);
        Some(BsdfSample { f, wi, pdf, flags: LobeFlags::GLOSSY_TRANSMISSION, eta: etap })
    }

    #[inline]
    fn pdf(&self, wo: Vec3A, wi: Vec3A, _mode: Transport) -> f32 {
        if self.is_smooth() {
            return 0.0;
        }
        let Some((h, etap)) = self.half(wo, wi) else { return 0.0 };
        let r = fr_dielectric(wo.dot(h), self.eta);
        let pdf_h = self.distrib.visible_pdf(wo, h);
        if wo.z * wi.z > 0.0 {
            pdf_h / (4.0 * wo.dot(h).abs()) * r
        } else {
            pdf_h * wi.dot(h).abs() / Self::denom(wo, wi, h, etap) * (1.0 - r)
        }
    }
}
