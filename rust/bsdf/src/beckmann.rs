//! The anisotropic Beckmann microfacet distribution, for the lobes that normal-map filtering
//! widens (see [`crate::lobe`]).
//!
//! - D: Beckmann & Spizzichino 1963, in slope space a Gaussian: with slopes x̃ = −m_x/m_z,
//!   ỹ = −m_y/m_z, P₂₂(x̃, ỹ) = exp(−x̃²/αx² − ỹ²/αy²) / (π αx αy) and D(m) = P₂₂ / cos⁴θ_m
//!   (Walter et al. 2007 Eq. 25; Heitz 2014 Eq. 80). Per axis the slope variance is α²/2.
//! - The facet aggregate of a normal map ([`Beckmann::map_aggregate`]): no masking term, since
//!   a normal map has no relief (the Smith-masked Beckmann BRDF this module had before doubled
//!   the filtered highlight's skirt at 60–75° of incidence).
//! - Sampling: the NDF itself, m ~ D(m) cos θ_m, by the Gaussian slopes
//!   (x̃, ỹ) = (αx r cos φ, αy r sin φ), r = √(−ln(1 − u₁)), φ = 2π u₂ (Walter et al. 2007
//!   Eq. 28–29, anisotropic). Visible-normal sampling would waste fewer samples at grazing
//!   incidence, but the aggregate weighs facets by area, not visibility, and the NDF sampler
//!   samples it exactly.

use crate::Transport;
use covray_math::float::ALPHA_SPECULAR;
use covray_math::{PI, Vec2, Vec3A};

/// Anisotropic Beckmann with widths αx (along the first tangent) and αy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Beckmann {
    ax: f32,
    ay: f32,
}

impl Beckmann {
    /// A distribution with widths clamped to at least [`ALPHA_SPECULAR`] (NaN counts as 0).
    #[inline]
    pub fn new(alpha_x: f32, alpha_y: f32) -> Self {
        Self { ax: alpha_x.max(ALPHA_SPECULAR), ay: alpha_y.max(ALPHA_SPECULAR) }
    }

    /// The normal distribution D(m) for a unit `wm` (zero below the horizon).
    #[inline]
    pub fn d(&self, wm: Vec3A) -> f32 {
        if !(wm.z > 0.0) {
            return 0.0;
        }
        let z2 = wm.z * wm.z;
        let e = (wm.x * wm.x / (self.ax * self.ax) + wm.y * wm.y / (self.ay * self.ay)) / z2;
        (-e).exp() / (PI * self.ax * self.ay * z2 * z2)
    }

    /// A normal drawn with density D(m) cos θ_m (module docs); z > 0.
    #[inline]
    pub fn sample(&self, u: Vec2) -> Vec3A {
        let r = (-(1.0 - u.x).max(f32::MIN_POSITIVE).ln()).sqrt();
        let (sin_phi, cos_phi) = (2.0 * PI * u.y).sin_cos();
        Vec3A::new(-self.ax * r * cos_phi, -self.ay * r * sin_phi, 1.0).normalize()
    }

    /// Density of `wi = reflect(wo, wm)` when `wm` is drawn by [`Beckmann::sample`]:
    /// D(wm) cos θ_m / (4 |wo·wm|) (Walter et al. 2007 Eq. 14), for normals facing `wo`
    /// mirrored into the upper hemisphere (others reflect into the surface: 0).
    #[inline]
    pub fn reflection_pdf(&self, wo: Vec3A, wm: Vec3A) -> f32 {
        let dot = wo.dot(wm) * wo.z.signum();
        if !(dot > 0.0) {
            return 0.0;
        }
        self.d(wm) * wm.z / (4.0 * dot)
    }

    /// The aggregate of a normal map's narrow lobes whose facet normals have this NDF (F = 1,
    /// [`crate::lobe`] module docs): every facet mirrors `wo` and is weighted by the area it
    /// covers on the surface, not by a projected area with Smith masking (a normal map has no
    /// relief to mask), so f cos θi = D(wm) cos θm / (4 |wo·wm|) for radiance, zero for facets
    /// that face away from `wo`. The radiance form divides by |cos θi| and its adjoint, for
    /// importance, by |cos θo| (the aggregate is not reciprocal, like the normal-mapped surface
    /// it stands for). Sampled exactly by [`Beckmann::sample`]: f |cos θi| / pdf = 1.
    #[inline]
    pub fn map_aggregate(&self, wo: Vec3A, wi: Vec3A, wm: Vec3A, mode: Transport) -> f32 {
        let cos = match mode {
            Transport::Radiance => wi.z.abs(),
            Transport::Importance => wo.z.abs(),
        };
        if cos > 0.0 { self.reflection_pdf(wo, wm) / cos } else { 0.0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ f(m) dm over the upper hemisphere by a (θ, φ) midpoint rule, θ graded towards 0.
    fn hemisphere(n: usize, f: impl Fn(Vec3A) -> f64) -> f64 {
        let mut sum = 0.0;
        for i in 0..n {
            let t = (i as f64 + 0.5) / n as f64;
            let theta = t * t * std::f64::consts::FRAC_PI_2;
            let dtheta = 2.0 * t * std::f64::consts::FRAC_PI_2 / n as f64;
            for j in 0..2 * n {
                let phi = (j as f64 + 0.5) / (2 * n) as f64 * std::f64::consts::TAU;
                let m = Vec3A::new(
                    (theta.sin() * phi.cos()) as f32,
                    (theta.sin() * phi.sin()) as f32,
                    theta.cos() as f32,
                );
                sum += f(m) * theta.sin() * dtheta * std::f64::consts::TAU / (2 * n) as f64;
            }
        }
        sum
    }

    #[test]
    fn projected_area_is_one() {
        for (ax, ay) in [(0.1, 0.1), (0.37, 0.37), (0.2, 0.6), (0.9, 0.9)] {
            let d = Beckmann::new(ax, ay);
            let area = hemisphere(600, |m| d.d(m) as f64 * m.z as f64);
            assert!((area - 1.0).abs() < 2e-3, "({ax}, {ay}): ∫ D cos = {area}");
        }
    }

    #[test]
    fn sampled_normals_follow_d_cos() {
        // The fraction of sampled normals within θ < θ₀ equals ∫_{θ<θ₀} D cos (isotropic:
        // 1 − exp(−tan²θ₀/α²)).
        let d = Beckmann::new(0.3, 0.3);
        let n = 200_000;
        let mut inside = 0usize;
        let t0 = 0.25f32;
        let mut rng = covray_math::rng::Pcg32::new(7, 1);
        for _ in 0..n {
            let m = d.sample(Vec2::new(rng.next_f32(), rng.next_f32()));
            assert!(m.z > 0.0 && (m.length() - 1.0).abs() < 1e-5);
            inside += (m.z.acos() < t0) as usize;
        }
        let want = 1.0 - (-(t0.tan() / 0.3).powi(2)).exp();
        let got = inside as f32 / n as f32;
        assert!((got - want).abs() < 0.005, "{got} vs {want}");
    }
}
