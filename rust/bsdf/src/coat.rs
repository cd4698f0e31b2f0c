//! The clear coat over [`crate::Principled`]: a dielectric GGX reflection layer of its own
//! width and index, and the attenuation of everything under it, as Blender Cycles 4 layers its
//! Principled BSDF's Coat (`svm_node_closure_bsdf`, "Second layer: Coat").
//!
//! With coat weight w, width α_c, index η_c and tint τ_c:
//!
//! ```text
//! f = w f_c(wo, wi) + A(μ) f_base(wo, wi),
//! A(μ) = (1 − w E_c(μ)) · lerp(1, τ_c^(1/cos θt(μ)), w),   cos θt = √(1 − (1 − μ²)/η_c²)
//! ```
//!
//! f_c is a GGX reflection lobe with the exact dielectric Fresnel of η_c and the
//! multiple-scattering factor of [`crate::multiscatter`] (Cycles compensates its coat
//! always); E_c its directional albedo (the tabulated single-scattering albedo times that
//! factor), so the layer reflects w E_c and passes the rest down, energy-conserving for a white
//! base. The tint is Beer's law along the refracted view direction through a coat of unit
//! optical depth at normal incidence. μ is the eye-side cosine, as for the albedo-scaled base
//! (importance transport evaluates A at `wi`). A coat below [`crate::microfacet::SMOOTH_ALPHA`]
//! (Blender's default Coat Roughness 0.03 is α = 0.0009) is a mirror delta.

use crate::fresnel::fr_dielectric;
use crate::lobe::MicrofacetLobe;
use crate::multiscatter::{MultiScatter, dielectric_average};
use crate::{Transport, microfacet::half_vector, multiscatter::eye_cos};
use covray_math::{Rgb, Vec2, Vec3A};

/// Plain-number parameters of a coat (Blender's defaults except the weight).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoatParams {
    /// Coat weight in [0, 1] (0: no coat).
    pub weight: f32,
    /// GGX width α = roughness².
    pub alpha: f32,
    /// Index of refraction.
    pub eta: f32,
    /// Colour at normal incidence of light through the coat and back.
    pub tint: Rgb,
}

impl Default for CoatParams {
    fn default() -> Self {
        Self { weight: 0.0, alpha: 0.03 * 0.03, eta: 1.5, tint: Rgb::ONE }
    }
}

/// A coat layer (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coat {
    w: f32,
    lobe: MicrofacetLobe,
    eta: f32,
    tint: Rgb,
    ms: MultiScatter,
}

impl Coat {
    /// The coat, or None when its weight is zero. The weight is clamped to [0, 1], the index
    /// to ≥ 1 (NaN: 1.5), the tint to [0, 1].
    pub fn new(p: CoatParams) -> Option<Self> {
        let w = if p.weight > 0.0 { p.weight.min(1.0) } else { return None };
        let eta = if p.eta.is_finite() && p.eta > 0.0 { p.eta.max(1.0) } else { 1.5 };
        let alpha = if p.alpha > 0.0 { p.alpha.min(1.0) } else { 0.0 };
        let lobe = MicrofacetLobe::ggx(alpha, alpha);
        let ms = MultiScatter::new(&lobe, Rgb::splat(dielectric_average(eta)));
        Some(Self { w, lobe, eta, tint: p.tint.max(Rgb::ZERO).min(Rgb::ONE), ms })
    }

    /// True when the coat is a mirror delta.
    #[inline(always)]
    pub fn smooth(&self) -> bool {
        self.lobe.effectively_smooth()
    }

    /// The coat's directional albedo w E_c(μ).
    #[inline]
    pub fn albedo(&self, mu: f32) -> f32 {
        (self.w * self.ms.dielectric_albedo(self.lobe.alpha_x(), mu, self.eta)).clamp(0.0, 1.0)
    }

    /// A(μ): what reaches the base and comes back, at eye-side cosine `mu`.
    #[inline]
    pub fn attenuation(&self, mu: f32) -> Rgb {
        let pass = 1.0 - self.albedo(mu);
        if self.tint == Rgb::ONE {
            return Rgb::splat(pass);
        }
        let cos_t = (1.0 - (1.0 - mu * mu) / (self.eta * self.eta)).max(1e-5).sqrt();
        let k = 1.0 / cos_t;
        let tinted = Rgb::new(self.tint.x.powf(k), self.tint.y.powf(k), self.tint.z.powf(k));
        Rgb::ONE.lerp(tinted, self.w) * pass
    }

    /// A at the eye side of a pair.
    #[inline]
    pub fn attenuation_of(&self, wo: Vec3A, wi: Vec3A, mode: Transport) -> Rgb {
        self.attenuation(eye_cos(wo, wi, mode))
    }

    /// The mirror reflectance w F(cos θo) of a smooth coat.
    #[inline]
    pub fn mirror_reflectance(&self, cos_o: f32) -> f32 {
        self.w * fr_dielectric(cos_o, self.eta)
    }

    /// A lobe-selection estimate of the coat's albedo from |cos θo| = `c`.
    #[inline]
    pub fn estimate(&self, c: f32) -> f32 {
        self.w * fr_dielectric(c, self.eta)
    }

    /// w f_c for a same-side pair of a rough coat (zero for a smooth one).
    #[inline]
    pub fn eval(&self, wo: Vec3A, wi: Vec3A, mode: Transport) -> f32 {
        if self.smooth() {
            return 0.0;
        }
        let Some(wm) = half_vector(wo, wi) else { return 0.0 };
        let f = fr_dielectric(wo.dot(wm).abs(), self.eta) * self.lobe.reflection_dg(wo, wi, wm, mode);
        self.w * f * self.ms.factor(eye_cos(wo, wi, mode)).x
    }

    /// The density of [`Coat::sample_normal`]'s reflection at `wi` (rough coats).
    #[inline]
    pub fn pdf(&self, wo: Vec3A, wi: Vec3A) -> f32 {
        if self.smooth() {
            return 0.0;
        }
        half_vector(wo, wi).map_or(0.0, |wm| self.lobe.reflection_pdf(wo, wm))
    }

    /// A microfacet normal for reflecting `wo` off a rough coat.
    #[inline]
    pub fn sample_normal(&self, wo: Vec3A, u: Vec2) -> Vec3A {
        self.lobe.sample_normal(wo, u)
    }
}
