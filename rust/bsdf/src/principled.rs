//! The layered model that Blender's Principled BSDF and UsdPreviewSurface map onto.
//!
//! With m = metallic, t = transmission, c = base colour, α = roughness², η = ior,
//! η_s = the specular-layer index whose F0 is `2·specular·F0(η)` (Blender 4 "Specular IOR
//! Level": F0 = ((η−1)/(η+1))² scaled by 2·specular, turned back into an index so the exact
//! Fresnel curve is kept), τ = lerp(1, c, specular_tint), F_s(x) = exact dielectric Fresnel
//! with η_s, and h the reflection half vector:
//!
//! ```text
//! f = m · D G Schlick(c, wo·h) / (4|cos θo||cos θi|)                        metal
//!   + (1−m) t · f_glass(wo, wi; α, η, transmittance = c)                   glass (Walter 2007)
//!   + (1−m)(1−t) · [ τ D G F_s(wo·h) / (4|cos θo||cos θi|)                  specular layer
//!                  + c/π · (1 − F_s(|cos θo|)) (1 − F_s(|cos θi|)) ]         diffuse base
//! ```
//!
//! With [`Layering::Fresnel`] (the default) the diffuse base is weighted by the Fresnel
//! transmittance of the macrosurface on the way in and on the way out, as written above (as
//! for a Lambertian under a smooth coat, without inter-reflection; cf. Shirley et al. 1997, "A
//! Practitioners' Assessment of Light Reflection Models", §3, and Ashikhmin & Shirley 2000
//! Eq. 5). This keeps the model **reciprocal** for every reflection pair, and
//! energy-conserving: the layer loses F_s on the way in and the hemispherical average F̄_s on
//! the way out, which covers the excess of the rough specular albedo over F_s(cos θo)
//! (checked by the furnace suite). It loses more than the specular layer reflects, though
//! (12% of a white base at normal incidence for η = 1.5).
//!
//! With [`Layering::Albedo`] (Blender Cycles' Principled BSDF, OpenPBR's albedo scaling) the
//! base is weighted by what the specular layer does not reflect from the eye-side direction:
//! c/π · (1 − max(τ) E_s(μ)), E_s the layer's directional albedo ([`crate::multiscatter`],
//! tabulated; with its multiple-scattering factor when that is on). A white base then gives
//! albedo 1 from every direction. The value depends on the eye-side cosine only, so the
//! model is not reciprocal; importance transport evaluates it at `wi` (the adjoint).
//!
//! `multiscatter` scales the metal and specular lobes by the multiple-scattering factor of
//! [`crate::multiscatter`] (Cycles' "Multiscatter GGX", the default of Blender's Principled
//! BSDF), with F_ss the hemispherical average of Schlick's curve (metal) and of the exact
//! dielectric Fresnel of η_s (specular). The glass lobes stay single-scattering.
//!
//! Reflection lobes are two-sided; from inside (wo.z < 0) the glass lobe refracts with 1/η.
//!
//! Sampling (one-sample MIS over lobes, Veach 1997 §9.2.4): lobe k is chosen with probability
//! p_k = e_k / Σ e, where the albedo estimates at c_o = |cos θo| are
//! e_metal = m·max(lum(Schlick(c, c_o)), 0.02), e_glass = (1−m)t·(F + (1−F)·lum(c)) with
//! F = F(cos θo; η), e_spec = (1−m)(1−t)·lum(τ)·F_s(c_o), e_diff = (1−m)(1−t)·lum(c)·(1 − F_s(c_o)).
//! A sampled rough direction returns the full f and the mixture pdf Σ p_k pdf_k. When α is
//! effectively smooth the metal, specular and glass lobes are deltas; the three mirror deltas
//! coincide and are returned as one mirror sample whose probability is the sum of theirs.
//!
//! A lobe widened by normal-map filtering ([`Principled::with_widening_compensation`])
//! scales its metal and specular lobes by the widening compensation of [`crate::microfacet`];
//! the diffuse base is not a microfacet lobe and keeps its value, and the glass lobes are not
//! compensated (see [`crate::dielectric`]). With `multiscatter` the widening compensation is
//! not applied: the multiple-scattering factor of the widened lobe restores its energy. The lobe probabilities are unchanged (they are
//! estimates), so is the pdf. Such a widened metal or specular lobe is also a GGX–Beckmann
//! blend ([`Principled::with_beckmann_share`], [`crate::lobe`]); the glass lobes, reflection
//! and refraction, keep plain GGX, whose sampler [`Dielectric`] owns.

use crate::coat::{Coat, CoatParams};
use crate::dielectric::Dielectric;
use crate::fresnel::{eta_from_f0, f0_from_eta, fr_dielectric, fr_schlick};
use crate::lobe::MicrofacetLobe;
use crate::microfacet::{TrowbridgeReitz, WideningCompensation, half_vector};
use crate::multiscatter::{MultiScatter, dielectric_average, eye_cos, schlick_average};
use crate::{BsdfSample, BxdfModel, LobeFlags, Transport};
use covray_math::float::{COS_GRAZING, PDF_MIN};
use covray_math::frame::reflect;
use covray_math::sampling::{cosine_hemisphere_pdf, square_to_cosine_hemisphere};
use covray_math::spectrum::luminance;
use covray_math::{INV_PI, Rgb, Vec2, Vec3A};

/// Plain-number parameters of [`Principled`] (defaults are Blender 4's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrincipledParams {
    /// Diffuse albedo, metal F0 and glass tint (clamped to [0, 1]).
    pub base_color: Rgb,
    /// Metal weight in [0, 1].
    pub metallic: f32,
    /// GGX width α = roughness².
    pub alpha: f32,
    /// Index of refraction of the dielectric parts.
    pub eta: f32,
    /// Blender's "Specular IOR Level": 0.5 keeps F0(η); F0 scales by 2·specular.
    pub specular: f32,
    /// Tints the dielectric specular towards the base colour (0 = white).
    pub specular_tint: f32,
    /// Glass weight in [0, 1].
    pub transmission: f32,
    /// Multiple-scattering compensation of the metal and specular lobes (module docs).
    pub multiscatter: bool,
    /// How the diffuse base sits under the specular layer.
    pub layering: Layering,
    /// A clear coat over everything ([`crate::coat`]; weight 0: none).
    pub coat: CoatParams,
}

/// How the diffuse base of [`Principled`] sits under its specular layer (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Layering {
    /// Fresnel transmittance in and out: reciprocal.
    #[default]
    Fresnel,
    /// Weighted by 1 − the specular layer's albedo from the eye side (Blender Cycles, OpenPBR).
    Albedo,
}

impl Default for PrincipledParams {
    fn default() -> Self {
        Self {
            base_color: Rgb::splat(0.8),
            metallic: 0.0,
            alpha: 0.25,
            eta: 1.5,
            specular: 0.5,
            specular_tint: 0.0,
            transmission: 0.0,
            multiscatter: false,
            layering: Layering::Fresnel,
            coat: CoatParams::default(),
        }
    }
}

/// The principled layered BSDF (formula and sampling in the module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Principled {
    base: Rgb,
    tint: Rgb,
    /// The metal and specular lobes' microfacet lobe; the glass keeps plain GGX of the
    /// same width (`glass`, and `distrib.ggx_part()` for its reflection).
    distrib: MicrofacetLobe,
    glass: Dielectric,
    eta_spec: f32,
    w_metal: f32,
    w_glass: f32,
    w_layer: f32,
    /// Widening compensation of the metal and specular lobes.
    energy: WideningCompensation,
    layering: Layering,
    /// max(τ): the specular layer's albedo scale for [`Layering::Albedo`].
    tint_max: f32,
    multiscatter: bool,
    /// Multiple-scattering compensation of the metal and specular lobes.
    ms_metal: MultiScatter,
    ms_spec: MultiScatter,
    coat: Option<Coat>,
}

/// Lobe-selection probabilities at one `wo`.
#[derive(Clone, Copy)]
struct Probs {
    coat: f32,
    metal: f32,
    spec: f32,
    glass: f32,
    diff: f32,
}

impl Principled {
    /// Builds the model; weights are clamped to [0, 1], colours to [0, 1].
    pub fn new(p: PrincipledParams) -> Self {
        let c01 = |x: f32| if x > 0.0 { x.min(1.0) } else { 0.0 };
        let base = p.base_color.max(Rgb::ZERO).min(Rgb::ONE);
        let eta = if p.eta > 0.0 && p.eta.is_finite() { p.eta } else { 1.5 };
        let m = c01(p.metallic);
        let t = c01(p.transmission);
        let f0 = (f0_from_eta(eta) * 2.0 * p.specular.max(0.0)).min(0.99);
        let tint = Rgb::ONE.lerp(base, c01(p.specular_tint));
        Self {
            base,
            tint,
            distrib: MicrofacetLobe::ggx(p.alpha, p.alpha),
            glass: Dielectric::new(p.alpha, p.alpha, eta, base),
            eta_spec: eta_from_f0(f0),
            w_metal: m,
            w_glass: (1.0 - m) * t,
            w_layer: (1.0 - m) * (1.0 - t),
            energy: WideningCompensation::NONE,
            layering: p.layering,
            tint_max: tint.max_element(),
            multiscatter: p.multiscatter,
            ms_metal: MultiScatter::NONE,
            ms_spec: MultiScatter::NONE,
            coat: Coat::new(p.coat),
        }
        .with_multiscatter()
    }

    /// The multiple-scattering factors for the current lobe, when requested.
    #[inline]
    fn with_multiscatter(self) -> Self {
        if !self.multiscatter {
            return self;
        }
        Self {
            ms_metal: MultiScatter::new(&self.distrib, schlick_average(self.base)),
            ms_spec: MultiScatter::new(&self.distrib, Rgb::splat(dielectric_average(self.eta_spec))),
            ..self
        }
    }

    /// The specular layer's directional albedo from eye-side cosine `mu`, scaled by max(τ)
    /// (module docs, [`Layering::Albedo`]).
    #[inline]
    fn layer_albedo(&self, mu: f32) -> f32 {
        let e = self.ms_spec.dielectric_albedo(self.distrib.alpha_x(), mu, self.eta_spec);
        (self.tint_max * e).clamp(0.0, 1.0)
    }

    /// The same widths, the metal and specular lobes as a GGX–Beckmann blend of Beckmann
    /// share `b` (normal-map filtering; [`crate::lobe`]); the glass lobes stay GGX. Call
    /// before [`Principled::with_widening_compensation`].
    #[inline]
    pub fn with_beckmann_share(self, b: f32) -> Self {
        Self { distrib: self.distrib.with_beckmann_share(b), ..self }.with_multiscatter()
    }

    /// The Beckmann share of the metal and specular lobes.
    #[inline(always)]
    pub fn beckmann_share(&self) -> f32 {
        self.distrib.beckmann_share()
    }

    /// The same model, its microfacet lobes scaled so that they keep the normal-incidence
    /// albedo of the narrower isotropic lobe of width `narrow_alpha` they were widened from
    /// ([`crate::microfacet`] module docs). An equal width changes nothing.
    #[inline]
    pub fn with_widening_compensation(self, narrow_alpha: f32) -> Self {
        if self.smooth() || self.multiscatter {
            return self;
        }
        let narrow = TrowbridgeReitz::isotropic(narrow_alpha);
        Self { energy: WideningCompensation::new(&narrow, &self.distrib), ..self }
    }

    /// The widening compensation (none unless requested).
    #[inline(always)]
    pub fn energy_compensation(&self) -> WideningCompensation {
        self.energy
    }

    /// The GGX widths of the specular, metal and glass lobes (they share one roughness).
    #[inline]
    pub fn microfacet_alphas(&self) -> (f32, f32) {
        (self.distrib.alpha_x(), self.distrib.alpha_y())
    }

    #[inline(always)]
    fn smooth(&self) -> bool {
        self.distrib.effectively_smooth()
    }

    #[inline]
    fn probs(&self, wo: Vec3A) -> Probs {
        let c = wo.z.abs();
        let fs = fr_dielectric(c, self.eta_spec);
        let fg = fr_dielectric(wo.z, self.glass.eta());
        let metal = self.w_metal * luminance(fr_schlick(self.base, c)).max(0.02);
        let glass = self.w_glass * (fg + (1.0 - fg) * luminance(self.base));
        let spec = self.w_layer * luminance(self.tint) * fs;
        let diff = self.w_layer * luminance(self.base) * (1.0 - fs);
        let coat = self.coat.map_or(0.0, |k| k.estimate(c));
        let under = 1.0 - coat;
        let sum = coat + under * (metal + spec + glass + diff);
        if !(sum > 0.0) {
            return Probs { coat: 0.0, metal: 0.0, spec: 0.0, glass: 0.0, diff: 0.0 };
        }
        let (kc, k) = (1.0 / sum, under / sum);
        Probs { coat: coat * kc, metal: metal * k, spec: spec * k, glass: glass * k, diff: diff * k }
    }

    /// The coat's attenuation of the base for a pair (1 without a coat).
    #[inline]
    fn under_coat(&self, wo: Vec3A, wi: Vec3A, mode: Transport) -> Rgb {
        self.coat.map_or(Rgb::ONE, |c| c.attenuation_of(wo, wi, mode))
    }

    /// True when the coat is a rough lobe (not absent, not a mirror).
    #[inline(always)]
    fn rough_coat(&self) -> bool {
        self.coat.is_some_and(|c| !c.smooth())
    }

    /// The diffuse base's value for a same-side pair.
    #[inline]
    fn diffuse(&self, wo: Vec3A, wi: Vec3A, mode: Transport) -> Rgb {
        let through = match self.layering {
            Layering::Fresnel => {
                let to = 1.0 - fr_dielectric(wo.z.abs(), self.eta_spec);
                let ti = 1.0 - fr_dielectric(wi.z.abs(), self.eta_spec);
                to * ti
            }
            Layering::Albedo => 1.0 - self.layer_albedo(eye_cos(wo, wi, mode)),
        };
        self.base * (self.w_layer * INV_PI * through)
    }

    /// Sum of the mirror-direction reflectances (smooth case), for |cos θo| = `c`.
    #[inline]
    fn mirror_reflectance(&self, wo: Vec3A) -> Rgb {
        let c = wo.z.abs();
        self.w_metal * fr_schlick(self.base, c)
            + self.tint * (self.w_layer * fr_dielectric(c, self.eta_spec))
            + Rgb::splat(self.w_glass * fr_dielectric(wo.z, self.glass.eta()))
    }

    /// The mirror delta of a sample number in a delta range: the smooth coat's and (for a
    /// smooth base) the base's mirror reflections coincide, one sample with their summed
    /// reflectance and probability.
    #[inline]
    fn sample_mirror(&self, wo: Vec3A, p: Probs) -> Option<BsdfSample> {
        let cos_o = wo.z.abs();
        let mut r = Rgb::ZERO;
        let mut pdf = 0.0;
        if let Some(c) = self.coat.filter(|c| c.smooth()) {
            r += Rgb::splat(c.mirror_reflectance(cos_o));
            pdf += p.coat;
        }
        if self.smooth() {
            let fg = fr_dielectric(wo.z, self.glass.eta());
            r += self.mirror_reflectance(wo) * self.coat.map_or(Rgb::ONE, |c| c.attenuation(cos_o));
            pdf += p.metal + p.spec + p.glass * fg;
        }
        Some(BsdfSample {
            f: r / cos_o,
            wi: Vec3A::new(-wo.x, -wo.y, wo.z),
            pdf,
            flags: LobeFlags::SPECULAR_REFLECTION,
            eta: 1.0,
        })
    }

    /// A smooth base's share of a sample number `uc` past the coat's range.
    #[inline]
    fn sample_smooth(&self, wo: Vec3A, uc: f32, u: Vec2, p: Probs, mode: Transport) -> Option<BsdfSample> {
        let fg = fr_dielectric(wo.z, self.glass.eta());
        if uc < p.metal + p.spec + p.glass * fg {
            return self.sample_mirror(wo, p);
        }
        if uc < p.metal + p.spec + p.glass {
            // The glass's refraction: its own sample with a number that forces transmission.
            let s = self.glass.sample(wo, 1.0, u, mode)?;
            let a = self.under_coat(wo, s.wi, mode);
            return Some(BsdfSample { f: s.f * a * self.w_glass, pdf: p.glass * s.pdf, ..s });
        }
        self.sample_diffuse(wo, u, p, mode)
    }

    #[inline]
    fn sample_diffuse(&self, wo: Vec3A, u: Vec2, p: Probs, mode: Transport) -> Option<BsdfSample> {
        let mut wi = square_to_cosine_hemisphere(u);
        if wi.z < COS_GRAZING {
            return None;
        }
        if wo.z < 0.0 {
            wi.z = -wi.z;
        }
        if self.smooth() && !self.rough_coat() {
            let pdf = p.diff * cosine_hemisphere_pdf(wi.z.abs());
            return Some(BsdfSample {
                f: self.diffuse(wo, wi, mode) * self.under_coat(wo, wi, mode),
                wi,
                pdf,
                flags: LobeFlags::DIFFUSE_REFLECTION,
                eta: 1.0,
            });
        }
        self.full_sample(wo, wi, p, LobeFlags::DIFFUSE_REFLECTION, 1.0, mode)
    }

    /// A rough-case sample at `wi`: the full f and mixture pdf.
    #[inline]
    fn full_sample(
        &self,
        wo: Vec3A,
        wi: Vec3A,
        p: Probs,
        flags: LobeFlags,
        eta: f32,
        mode: Transport,
    ) -> Option<BsdfSample> {
        let pdf = self.pdf_with(wo, wi, p, mode);
        if !(pdf > PDF_MIN) {
            return None;
        }
        Some(BsdfSample { f: self.eval(wo, wi, mode), wi, pdf, flags, eta })
    }

    #[inline]
    fn pdf_with(&self, wo: Vec3A, wi: Vec3A, p: Probs, mode: Transport) -> f32 {
        if wo.z.abs() < COS_GRAZING || wi.z.abs() < COS_GRAZING {
            return 0.0;
        }
        if wo.z * wi.z < 0.0 {
            return if p.glass > 0.0 { p.glass * self.glass.pdf(wo, wi, mode) } else { 0.0 };
        }
        let mut pd = p.diff * cosine_hemisphere_pdf(wi.z.abs());
        if let Some(c) = self.coat {
            pd += p.coat * c.pdf(wo, wi);
        }
        if self.smooth() {
            return pd;
        }
        let Some(wm) = half_vector(wo, wi) else { return pd };
        let pr = self.distrib.reflection_pdf(wo, wm);
        if !(p.glass > 0.0) {
            return pd + pr * (p.metal + p.spec);
        }
        // The glass samples plain GGX visible normals, unbounded (they also serve refraction).
        let pr_glass = self.distrib.ggx_part().reflection_pdf(wo, wm);
        pd + pr * (p.metal + p.spec) + pr_glass * p.glass * fr_dielectric(wo.dot(wm), self.glass.eta())
    }
}

impl BxdfModel for Principled {
    #[inline]
    fn flags(&self) -> LobeFlags {
        let mut f = LobeFlags::NONE;
        let micro = if self.smooth() { LobeFlags::SPECULAR } else { LobeFlags::GLOSSY };
        if self.w_metal > 0.0 || self.w_layer > 0.0 && self.eta_spec != 1.0 || self.w_glass > 0.0 {
            f |= micro | LobeFlags::REFLECTION;
        }
        if self.w_layer > 0.0 && self.base != Rgb::ZERO {
            f |= LobeFlags::DIFFUSE_REFLECTION;
        }
        if self.w_glass > 0.0 && self.base != Rgb::ZERO {
            f |= micro | LobeFlags::TRANSMISSION;
        }
        if let Some(c) = self.coat {
            f |= LobeFlags::REFLECTION | if c.smooth() { LobeFlags::SPECULAR } else { LobeFlags::GLOSSY };
        }
        f
    }

    #[inline]
    fn eval(&self, wo: Vec3A, wi: Vec3A, mode: Transport) -> Rgb {
        if wo.z.abs() < COS_GRAZING || wi.z.abs() < COS_GRAZING {
            return Rgb::ZERO;
        }
        if wo.z * wi.z < 0.0 {
            if !(self.w_glass > 0.0) {
                return Rgb::ZERO;
            }
            return self.glass.eval(wo, wi, mode) * self.under_coat(wo, wi, mode) * self.w_glass;
        }
        let coat = self.coat.map_or(0.0, |c| c.eval(wo, wi, mode));
        self.base_eval(wo, wi, mode) * self.under_coat(wo, wi, mode) + Rgb::splat(coat)
    }

    #[inline]
    fn sample(&self, wo: Vec3A, uc: f32, u: Vec2, mode: Transport) -> Option<BsdfSample> {
        if wo.z.abs() < COS_GRAZING {
            return None;
        }
        let p = self.probs(wo);
        if uc < p.coat {
            let c = self.coat?;
            if c.smooth() {
                return self.sample_mirror(wo, p);
            }
            let wi = reflect(wo, c.sample_normal(wo, u));
            if wo.z * wi.z <= 0.0 {
                return None;
            }
            return self.full_sample(wo, wi, p, LobeFlags::GLOSSY_REFLECTION, 1.0, mode);
        }
        let uc = uc - p.coat;
        if self.smooth() {
            return self.sample_smooth(wo, uc, u, p, mode);
        }
        let c_ms = p.metal + p.spec;
        if uc < c_ms {
            let wm = self.distrib.sample_normal(wo, u);
            let wi = reflect(wo, wm);
            if wo.z * wi.z <= 0.0 {
                return None;
            }
            return self.full_sample(wo, wi, p, LobeFlags::GLOSSY_REFLECTION, 1.0, mode);
        }
        if uc < c_ms + p.glass {
            let uc = ((uc - c_ms) / p.glass).min(1.0 - f32::EPSILON);
            let s = self.glass.sample(wo, uc, u, mode)?;
            return self.full_sample(wo, s.wi, p, s.flags, s.eta, mode);
        }
        self.sample_diffuse(wo, u, p, mode)
    }

    #[inline]
    fn pdf(&self, wo: Vec3A, wi: Vec3A, mode: Transport) -> f32 {
        if wo.z.abs() < COS_GRAZING {
            return 0.0;
        }
        self.pdf_with(wo, wi, self.probs(wo), mode)
    }
}

impl Principled {
    /// The base's (everything under the coat) non-delta value for a same-side pair.
    #[inline]
    fn base_eval(&self, wo: Vec3A, wi: Vec3A, mode: Transport) -> Rgb {
        let diff = self.diffuse(wo, wi, mode);
        if self.smooth() {
            return diff;
        }
        let Some(wm) = half_vector(wo, wi) else { return diff };
        let c = wo.dot(wm).abs();
        let mut metal = fr_schlick(self.base, c) * self.w_metal;
        let mut spec = self.tint * (self.w_layer * fr_dielectric(c, self.eta_spec));
        if self.multiscatter {
            let mu = eye_cos(wo, wi, mode);
            metal *= self.ms_metal.factor(mu);
            spec *= self.ms_spec.factor(mu);
        }
        let compensated = (metal + spec) * self.energy.factor(wo.z, wi.z);
        let glass = self.w_glass * fr_dielectric(wo.dot(wm), self.glass.eta());
        let dg = self.distrib.reflection_dg(wo, wi, wm, mode);
        let dg_glass = if self.distrib.beckmann_share() == 0.0 || !(glass > 0.0) {
            dg
        } else {
            self.distrib.ggx_part().reflection_dg(wo, wi, wm)
        };
        diff + compensated * dg + Rgb::splat(glass * dg_glass)
    }
}
