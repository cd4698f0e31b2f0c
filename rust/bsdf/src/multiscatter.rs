//! Multiple scattering between microfacets, and the specular albedo that albedo-scaled
//! layering needs.
//!
//! # Multiple-scattering compensation
//!
//! A single-scattering microfacet lobe with F = 1 reflects only E(μ; α) < 1 of the light that
//! arrives from cos θ = μ ([`crate::microfacet`] module docs): the rest is light that bounces
//! between facets more than once, which the model drops, so rough metals and glossy paints
//! come out dark (a GGX lobe of α = 0.64 keeps 56% at normal incidence). Following Turquin
//! 2019 ("Practical multiple scattering compensation for microfacet models", Ubisoft technical
//! report), the way Blender Cycles 4 implements its default "Multiscatter GGX"
//! (`microfacet_ggx_preserve_energy` in Cycles' `kernel/closure/bsdf_microfacet.h`), the
//! single-scattering lobe is scaled by
//!
//! ```text
//! k(μ) = 1 + F_ms (1 − E(μ)) / E(μ),   F_ms = F_ss E_avg / (1 − F_ss (1 − E_avg)),
//! ```
//!
//! with μ the cosine of the **eye-side** direction, E_avg = 2∫ E(μ) μ dμ, and F_ss = 2∫ F μ dμ
//! the hemispherical average of the lobe's Fresnel term. F_ms is the Fresnel of light that
//! scattered more than once (Kulla & Conty 2017, "Revisiting Physically Based Shading at
//! Imageworks", SIGGRAPH course notes, appendix), with one F_ss cancelled because the
//! single-scattering lobe already holds one Fresnel bounce. With F = 1 the scaled lobe's albedo
//! is E(μ) k(μ) = 1 from every direction (the white furnace, tested); with a coloured F it is
//! E_F(μ) + F_ms (1 − E(μ)) E_F(μ)/E(μ), saturating colours as multi-bounce Fresnel does.
//!
//! The factor keeps the lobe's shape, so sampling and `pdf` are unchanged. It depends on one
//! direction only, so the lobe is not reciprocal: radiance transport evaluates it at `wo`,
//! importance transport (light paths) at `wi`, the eye side in both cases, so light paths
//! carry the adjoint of what camera paths see (`Transport`).
//!
//! Anisotropic lobes use the isotropic tables at α = √(αx αy), as Cycles does; blended lobes
//! ([`crate::lobe`]) the blend of the two shapes' E and E_avg.
//!
//! # Specular albedo for layering
//!
//! Albedo-scaled layering (Blender's Principled BSDF, OpenPBR) weights the base under a
//! dielectric specular layer by 1 − E_s(μ), E_s the layer's directional albedo from the eye
//! side. E_s(μ) = E(μ; α) R(α, μ, η), where R is the mean of the exact dielectric Fresnel
//! F(wo·h) over the light the lobe reflects: F(μ) at α = 0, its angular mean at large α.
//! R / F(μ) is tabulated over (α, μ, z = F0^¼) in `specular_tables.rs` (the ratio is 1 at
//! α = 0, so the steep grazing rise of F is computed, not interpolated), from the quadrature
//! in `albedo_quadrature.rs` (a test reruns it). A compensated layer's albedo is E_s(μ) k(μ).

use crate::fresnel::{f0_from_eta, fr_dielectric};
use crate::lobe::MicrofacetLobe;
use crate::microfacet::{Shape, TAB_N, directional_albedo, grid_coord, grid_value};
use crate::specular_tables::SPEC_R;
use crate::{Transport, microfacet::COMPENSATION_ALPHA_MAX};
use covray_math::{Rgb, Vec3A};
use std::sync::OnceLock;

/// Grid points per axis of the specular ratio table R(α, μ, z).
pub(crate) const SPEC_N: usize = 17;

/// The cosine of the eye-side direction of a pair (`wo` for radiance, `wi` for importance).
#[inline(always)]
pub fn eye_cos(wo: Vec3A, wi: Vec3A, mode: Transport) -> f32 {
    match mode {
        Transport::Radiance => wo.z.abs(),
        Transport::Importance => wi.z.abs(),
    }
}

/// E_avg of `shape` at the α grid nodes, 2∫ E(μ) μ dμ by the midpoint rule over the stored E.
fn e_avg_table(shape: Shape) -> &'static [f32; TAB_N] {
    static TABLES: OnceLock<[[f32; TAB_N]; 2]> = OnceLock::new();
    let t = TABLES.get_or_init(|| {
        let mut t = [[0.0f32; TAB_N]; 2];
        for (s, row) in [Shape::Ggx, Shape::MapAggregate].into_iter().zip(t.iter_mut()) {
            for (k, e) in row.iter_mut().enumerate() {
                let alpha = grid_value(k, COMPENSATION_ALPHA_MAX);
                const M: usize = 512;
                let sum: f64 = (0..M)
                    .map(|j| {
                        let mu = (j as f32 + 0.5) / M as f32;
                        f64::from(directional_albedo(s, mu, alpha) * mu)
                    })
                    .sum();
                *e = (2.0 * sum / M as f64) as f32;
            }
        }
        t
    });
    &t[shape as usize]
}

/// E_avg(α) of `shape`: the cosine-weighted mean of E(μ; α) over the hemisphere.
#[inline]
pub fn e_avg(shape: Shape, alpha: f32) -> f32 {
    let (i, f) = grid_coord(alpha, COMPENSATION_ALPHA_MAX);
    let t = e_avg_table(shape);
    t[i] + (t[i + 1] - t[i]) * f
}

/// The hemispherical average 2∫ F μ dμ of Schlick's Fresnel with normal reflectance `f0`:
/// F0 + (1 − F0)/21.
#[inline]
pub fn schlick_average(f0: Rgb) -> Rgb {
    f0 + (Rgb::ONE - f0) * (1.0 / 21.0)
}

/// The hemispherical average 2∫ F μ dμ of the exact dielectric Fresnel of index `eta` ≥ 1,
/// from a table over z = F0^¼ (64-point midpoint rule per node; linear in between).
pub fn dielectric_average(eta: f32) -> f32 {
    const N: usize = 65;
    static TABLE: OnceLock<[f32; N]> = OnceLock::new();
    let t = TABLE.get_or_init(|| {
        let mut t = [0.0f32; N];
        for (k, v) in t.iter_mut().enumerate() {
            let f0 = (k as f64 / (N - 1) as f64).powi(4);
            let eta = eta_of_f0(f0);
            const M: usize = 1024;
            let sum: f64 = (0..M)
                .map(|j| {
                    let mu = (j as f64 + 0.5) / M as f64;
                    f64::from(fr_dielectric(mu as f32, eta)) * mu
                })
                .sum();
            *v = (2.0 * sum / M as f64) as f32;
        }
        t
    });
    let z = z_of_eta(eta) * (N - 1) as f32;
    let i = (z.floor() as usize).min(N - 2);
    t[i] + (t[i + 1] - t[i]) * (z - i as f32)
}

/// η ≥ 1 from F0 (f64; 1e6 stands for F0 → 1).
fn eta_of_f0(f0: f64) -> f32 {
    let s = f0.sqrt().min(1.0 - 1e-6);
    ((1.0 + s) / (1.0 - s)) as f32
}

/// z = F0(η)^¼ in [0, 1] (indices below 1 use 1/η: the same F0).
#[inline]
fn z_of_eta(eta: f32) -> f32 {
    let eta = if eta < 1.0 && eta > 0.0 { 1.0 / eta } else { eta };
    let f0 = if eta.is_finite() { f0_from_eta(eta.max(1.0)) } else { 1.0 };
    f0.sqrt().sqrt().clamp(0.0, 1.0)
}

#[cfg(test)]
/// The k-th node of the specular table's α and μ axes, (k/(N−1))² (dense at small α, grazing μ).
#[inline]
pub(crate) fn spec_grid(k: usize) -> f32 {
    let t = k as f32 / (SPEC_N - 1) as f32;
    t * t
}

/// Index and fraction on the specular table's quadratic axis for `x` in [0, 1].
#[inline]
fn spec_coord(x: f32) -> (usize, f32) {
    let x = if x > 0.0 { x.min(1.0) } else { 0.0 };
    let g = x.sqrt() * (SPEC_N - 1) as f32;
    let k = (g.floor() as usize).min(SPEC_N - 2);
    (k, g - k as f32)
}

/// Index and fraction on the specular table's uniform z axis.
#[inline]
fn z_coord(z: f32) -> (usize, f32) {
    let g = z.clamp(0.0, 1.0) * (SPEC_N - 1) as f32;
    let k = (g.floor() as usize).min(SPEC_N - 2);
    (k, g - k as f32)
}

/// The directional albedo E_s(μ) of a single-scattering GGX reflection lobe of width `alpha`
/// with the exact dielectric Fresnel of index `eta` (module docs), at |cos θ| = `mu`.
#[inline]
pub fn dielectric_specular_albedo(alpha: f32, mu: f32, eta: f32) -> f32 {
    let ((i, fi), (j, fj), (k, fk)) = (spec_coord(alpha), spec_coord(mu.abs()), z_coord(z_of_eta(eta)));
    let at = |a: usize, b: usize, c: usize| SPEC_R[(a * SPEC_N + b) * SPEC_N + c];
    let lerp = |x: f32, y: f32, t: f32| x + (y - x) * t;
    let plane = |c: usize| {
        let lo = lerp(at(i, j, c), at(i + 1, j, c), fi);
        let hi = lerp(at(i, j + 1, c), at(i + 1, j + 1, c), fi);
        lerp(lo, hi, fj)
    };
    let r = lerp(plane(k), plane(k + 1), fk) * fr_dielectric(mu.abs(), eta);
    r * directional_albedo(Shape::Ggx, mu, alpha)
}

/// The multiple-scattering compensation of one microfacet lobe (module docs): the factor
/// k(μ) = 1 + F_ms (1 − E(μ))/E(μ) on its single-scattering value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MultiScatter {
    /// F_ms per channel (zero: no compensation).
    fms: Rgb,
    /// The lobe's isotropic width √(αx αy).
    alpha: f32,
    /// The Beckmann share of a blended lobe.
    b: f32,
}

impl MultiScatter {
    /// No compensation (factor 1).
    pub const NONE: Self = Self { fms: Rgb::ZERO, alpha: 0.0, b: 0.0 };

    /// The compensation of `lobe` whose Fresnel term averages `fss` over the hemisphere
    /// (none for an effectively smooth lobe, which loses nothing).
    #[inline]
    pub fn new(lobe: &MicrofacetLobe, fss: Rgb) -> Self {
        if lobe.effectively_smooth() {
            return Self::NONE;
        }
        let alpha = (lobe.alpha_x() * lobe.alpha_y()).sqrt();
        let b = lobe.beckmann_share();
        let e_avg = (1.0 - b) * e_avg(Shape::Ggx, alpha) + b * e_avg(Shape::MapAggregate, alpha);
        let fss = fss.max(Rgb::ZERO).min(Rgb::ONE);
        let fms = fss * e_avg / (Rgb::ONE - fss * (1.0 - e_avg)).max(Rgb::splat(1e-6));
        Self { fms, alpha, b }
    }

    /// True when the factor is 1 everywhere.
    #[inline(always)]
    pub fn is_none(&self) -> bool {
        self.fms == Rgb::ZERO
    }

    /// E(μ) of the lobe with F = 1 (its blend of shapes).
    #[inline]
    fn e(&self, mu: f32) -> f32 {
        let g = directional_albedo(Shape::Ggx, mu, self.alpha);
        if self.b == 0.0 {
            return g;
        }
        (1.0 - self.b) * g + self.b * directional_albedo(Shape::MapAggregate, mu, self.alpha)
    }

    /// The directional albedo E_s(μ) k(μ) of a compensated dielectric GGX reflection layer of
    /// width `alpha` and index `eta` (this its compensation) at |cos θ| = `mu`.
    #[inline]
    pub fn dielectric_albedo(&self, alpha: f32, mu: f32, eta: f32) -> f32 {
        dielectric_specular_albedo(alpha, mu, eta) * self.factor(mu).x
    }

    /// The factor k(μ) at the eye-side cosine `mu`.
    #[inline]
    pub fn factor(&self, mu: f32) -> Rgb {
        if self.is_none() {
            return Rgb::ONE;
        }
        let e = self.e(mu).max(1e-3);
        Rgb::ONE + self.fms * ((1.0 - e) / e)
    }
}
