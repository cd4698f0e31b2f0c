//! Metals: a perfect mirror when the roughness is effectively zero, else GGX microfacet
//! reflection f = F(wo·h) D(h) G2(wo, wi) / (4 |cos θo| |cos θi|) (Cook & Torrance 1982;
//! Walter et al. 2007 Eq. 20) sampled with visible normals (Heitz 2018) and the reflection
//! Jacobian 1/(4|wo·h|) (Walter et al. 2007 Eq. 14). Reflects on the side of `wo`.
//!
//! A lobe widened by normal-map filtering is a GGX–Beckmann blend of the widened widths
//! ([`crate::lobe`], [`Conductor::with_beckmann_share`]) and can be scaled by the constant widening
//! compensation of [`crate::microfacet`] ([`Conductor::with_widening_compensation`]); the
//! scale multiplies `f` only, so `pdf` and sampling are unchanged and f stays reciprocal.
//!
//! [`Conductor::with_multiscatter`] adds the energy of multiple scattering between facets
//! ([`crate::multiscatter`]): a factor on `f` that depends on the eye-side direction (so the
//! lobe is no longer reciprocal; light paths get its adjoint). It replaces the widening
//! compensation, which then has nothing left to restore.

use crate::fresnel::{fr_conductor_rgb, fr_schlick};
use crate::lobe::MicrofacetLobe;
use crate::microfacet::{TrowbridgeReitz, WideningCompensation, half_vector};
use crate::multiscatter::{MultiScatter, eye_cos, schlick_average};
use crate::{BsdfSample, BxdfModel, LobeFlags, Transport};
use covray_math::float::{COS_GRAZING, PDF_MIN};
use covray_math::frame::reflect;
use covray_math::{Rgb, Vec2, Vec3A};

/// The Fresnel term of a conductor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ConductorFresnel {
    /// Schlick's approximation with normal-incidence reflectance F0 (1 = ideal mirror).
    Schlick(Rgb),
    /// Exact conductor Fresnel for the complex index η + ik per channel.
    Complex {
        /// Real part of the index.
        eta: Rgb,
        /// Imaginary part (extinction).
        k: Rgb,
    },
    /// The same reflectance at every angle (Blender's Glossy BSDF: its colour).
    Constant(Rgb),
}

impl ConductorFresnel {
    /// Reflectance at |cos θ| = `cos` between the direction and the (micro)normal.
    #[inline]
    pub fn eval(&self, cos: f32) -> Rgb {
        match *self {
            ConductorFresnel::Schlick(f0) => fr_schlick(f0, cos),
            ConductorFresnel::Complex { eta, k } => fr_conductor_rgb(cos, eta, k),
            ConductorFresnel::Constant(f) => f,
        }
    }

    /// The hemispherical average 2∫ F μ dμ = ∫ F d(μ²): closed forms for Schlick and constant,
    /// a 64-point midpoint rule in μ² for the complex index, whose F is smooth there.
    pub fn hemispherical_average(&self) -> Rgb {
        match *self {
            ConductorFresnel::Schlick(f0) => schlick_average(f0),
            ConductorFresnel::Constant(f) => f,
            ConductorFresnel::Complex { eta, k } => {
                const M: usize = 64;
                let sum = (0..M).fold(Rgb::ZERO, |acc, j| {
                    acc + fr_conductor_rgb(((j as f32 + 0.5) / M as f32).sqrt(), eta, k)
                });
                sum / M as f32
            }
        }
    }
}

/// A smooth or rough (GGX) metal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Conductor {
    distrib: MicrofacetLobe,
    fresnel: ConductorFresnel,
    /// Widening compensation (1 unless requested).
    energy: WideningCompensation,
    /// Multiple-scattering compensation (none unless requested).
    ms: MultiScatter,
}

impl Conductor {
    /// A conductor with GGX widths `alpha_x`, `alpha_y` (α = roughness²). A Schlick F0 is
    /// clamped to [0, 1].
    #[inline]
    pub fn new(alpha_x: f32, alpha_y: f32, fresnel: ConductorFresnel) -> Self {
        let fresnel = match fresnel {
            ConductorFresnel::Schlick(f0) => ConductorFresnel::Schlick(f0.max(Rgb::ZERO).min(Rgb::ONE)),
            ConductorFresnel::Constant(f) => ConductorFresnel::Constant(f.max(Rgb::ZERO).min(Rgb::ONE)),
            c => c,
        };
        Self {
            distrib: MicrofacetLobe::ggx(alpha_x, alpha_y),
            fresnel,
            energy: WideningCompensation::NONE,
            ms: MultiScatter::NONE,
        }
    }

    /// The same lobe with multiple-scattering compensation ([`crate::multiscatter`]) for a
    /// Fresnel term whose hemispherical average is `fss` (from
    /// [`ConductorFresnel::hemispherical_average`]; callers with a constant Fresnel compute it
    /// once). Call after [`Conductor::with_beckmann_share`]; it drops any widening
    /// compensation.
    #[inline]
    pub fn with_multiscatter(self, fss: Rgb) -> Self {
        Self { ms: MultiScatter::new(&self.distrib, fss), energy: WideningCompensation::NONE, ..self }
    }

    /// The same widths as a GGX–Beckmann blend of Beckmann share `b` (normal-map filtering;
    /// [`crate::lobe`]). Call before [`Conductor::with_widening_compensation`], which
    /// depends on the shape.
    #[inline]
    pub fn with_beckmann_share(self, b: f32) -> Self {
        Self { distrib: self.distrib.with_beckmann_share(b), ..self }
    }

    /// The same lobe, scaled so that it keeps the normal-incidence albedo of the narrower
    /// lobe of widths (`narrow_x`, `narrow_y`) it was widened from (normal-map filtering;
    /// [`crate::microfacet`] module docs). Equal widths leave the model unchanged.
    #[inline]
    pub fn with_widening_compensation(self, narrow_x: f32, narrow_y: f32) -> Self {
        if !self.ms.is_none() {
            return self; // multiple scattering restores the energy already
        }
        let narrow = TrowbridgeReitz::new(narrow_x, narrow_y);
        Self { energy: WideningCompensation::new(&narrow, &self.distrib), ..self }
    }

    /// The widening compensation (none unless requested).
    #[inline(always)]
    pub fn energy_compensation(&self) -> WideningCompensation {
        self.energy
    }

    /// The microfacet lobe.
    #[inline(always)]
    pub fn distribution(&self) -> &MicrofacetLobe {
        &self.distrib
    }

    /// The Fresnel term.
    #[inline(always)]
    pub fn fresnel(&self) -> &ConductorFresnel {
        &self.fresnel
    }

    /// f of the rough lobe for a same-side pair with half vector `wm`.
    #[inline]
    fn rough_value(&self, wo: Vec3A, wi: Vec3A, wm: Vec3A, mode: Transport) -> Rgb {
        let f = self.fresnel.eval(wo.dot(wm).abs())
            * (self.energy.factor(wo.z, wi.z) * self.distrib.reflection_dg(wo, wi, wm, mode));
        if self.ms.is_none() { f } else { f * self.ms.factor(eye_cos(wo, wi, mode)) }
    }
}

impl BxdfModel for Conductor {
    #[inline]
    fn flags(&self) -> LobeFlags {
        if self.distrib.effectively_smooth() {
            LobeFlags::SPECULAR_REFLECTION
        } else {
            LobeFlags::GLOSSY_REFLECTION
        }
    }

    #[inline]
    fn eval(&self, wo: Vec3A, wi: Vec3A, mode: Transport) -> Rgb {
        if self.distrib.effectively_smooth()
            || wo.z.abs() < COS_GRAZING
            || wi.z.abs() < COS_GRAZING
            || wo.z * wi.z < 0.0
        {
            return Rgb::ZERO;
        }
        let Some(wm) = half_vector(wo, wi) else { return Rgb::ZERO };
        self.rough_value(wo, wi, wm, mode)
    }

    #[inline]
    fn sample(&self, wo: Vec3A, _uc: f32, u: Vec2, mode: Transport) -> Option<BsdfSample> {
        let cos_o = wo.z.abs();
        if cos_o < COS_GRAZING {
            return None;
        }
        if self.distrib.effectively_smooth() {
            let wi = Vec3A::new(-wo.x, -wo.y, wo.z);
            return Some(BsdfSample {
                f: self.fresnel.eval(cos_o) / cos_o,
                wi,
                pdf: 1.0,
                flags: LobeFlags::SPECULAR_REFLECTION,
                eta: 1.0,
            });
        }
        let wm = self.distrib.sample_normal(wo, u);
        let wi = reflect(wo, wm);
        if wo.z * wi.z <= 0.0 || wi.z.abs() < COS_GRAZING {
            return None;
        }
        let pdf = self.distrib.reflection_pdf(wo, wm);
        if !(pdf > PDF_MIN) {
            return None;
        }
        let f = self.rough_value(wo, wi, wm, mode);
        Some(BsdfSample { f, wi, pdf, flags: LobeFlags::GLOSSY_REFLECTION, eta: 1.0 })
    }

    #[inline]
    fn pdf(&self, wo: Vec3A, wi: Vec3A, _mode: Transport) -> f32 {
        if self.distrib.effectively_smooth()
            || wo.z.abs() < COS_GRAZING
            || wi.z.abs() < COS_GRAZING
            || wo.z * wi.z < 0.0
        {
            return 0.0;
        }
        let Some(wm) = half_vector(wo, wi) else { return 0.0 };
        self.distrib.reflection_pdf(wo, wm)
    }
}
