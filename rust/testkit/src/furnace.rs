//! White-furnace energy estimates: the directional albedo ∫ f(wo, wi) |cos θi| dωi of a BSDF,
//! split into reflection (wi on the side of wo) and transmission.
//!
//! - [`albedo_sampled`] averages the sample weights f |cos θi| / pdf (delta lobes included),
//!   i.e. it integrates what the sampler covers.
//! - [`albedo_uniform`] integrates `eval` with stratified uniform-sphere directions, for a
//!   cross-check independent of `sample` and `pdf` (non-delta lobes only).
//!
//! Each estimate is the mean of [`REPLICATES`] independent stratified (jittered) passes, and
//! its standard error is the spread of the pass means (valid for stratified sampling, where the
//! i.i.d. formula would overstate the error by orders of magnitude and let bugs pass).

use covray_bsdf::{BxdfModel, Transport};
use covray_math::rng::Pcg32;
use covray_math::sampling::square_to_uniform_sphere;
use covray_math::{Rgb, Vec2, Vec3A};
use std::f64::consts::PI;

/// Independent stratified passes per estimate.
pub const REPLICATES: usize = 16;

/// A directional-albedo estimate.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Albedo {
    /// Mean reflected energy.
    pub reflect: Rgb,
    /// Mean transmitted energy.
    pub transmit: Rgb,
    /// Standard error of `reflect + transmit` (from the spread of the passes).
    pub std_err: Rgb,
    /// Number of estimator evaluations.
    pub count: usize,
}

impl Albedo {
    /// reflect + transmit.
    pub fn total(&self) -> Rgb {
        self.reflect + self.transmit
    }
}

/// Runs `REPLICATES` passes of `per_side²` jittered points through `estimate(u, rng)`, which
/// returns (value, is_transmission).
fn replicate(side: usize, seed: u64, mut estimate: impl FnMut(Vec2, &mut Pcg32) -> (Rgb, bool)) -> Albedo {
    let per_side = (side / REPLICATES.isqrt()).max(1);
    let n = per_side * per_side;
    let (mut r, mut t) = (Rgb::ZERO.as_dvec3(), Rgb::ZERO.as_dvec3());
    let mut means = Vec::with_capacity(REPLICATES);
    for rep in 0..REPLICATES {
        let mut rng = Pcg32::new(seed, 2 * rep as u64);
        let mut rng_e = Pcg32::new(seed, 2 * rep as u64 + 1);
        let (mut pr, mut pt) = (Rgb::ZERO.as_dvec3(), Rgb::ZERO.as_dvec3());
        for k in 0..n {
            let (i, j) = ((k % per_side) as f32, (k / per_side) as f32);
            let u = Vec2::new((i + rng.next_f32()) / per_side as f32, (j + rng.next_f32()) / per_side as f32);
            let (v, transmit) = estimate(u, &mut rng_e);
            if transmit {
                pt += v.as_dvec3();
            } else {
                pr += v.as_dvec3();
            }
        }
        r += pr / n as f64;
        t += pt / n as f64;
        means.push((pr + pt) / n as f64);
    }
    let k = REPLICATES as f64;
    let (r, t) = (r / k, t / k);
    let mean = r + t;
    let var =
        means.iter().map(|m| (*m - mean) * (*m - mean)).fold(Rgb::ZERO.as_dvec3(), |a, b| a + b) / (k - 1.0);
    Albedo {
        reflect: r.as_vec3(),
        transmit: t.as_vec3(),
        std_err: (var / k).map(f64::sqrt).as_vec3(),
        count: n * REPLICATES,
    }
}

/// Mean of `sample(wo)`'s weight over about `side²` stratified samples.
pub fn albedo_sampled(m: &impl BxdfModel, wo: Vec3A, mode: Transport, side: usize, seed: u64) -> Albedo {
    replicate(side, seed, |u, rng| match m.sample(wo, rng.next_f32(), u, mode) {
        Some(s) => (s.weight(), s.wi.z * wo.z < 0.0),
        None => (Rgb::ZERO, false),
    })
}

/// ∫ eval(wo, wi) |cos θi| dωi by stratified uniform-sphere integration over about `side²`
/// points.
pub fn albedo_uniform(m: &impl BxdfModel, wo: Vec3A, mode: Transport, side: usize, seed: u64) -> Albedo {
    replicate(side, seed ^ 0x9e37, |u, _| {
        let wi = square_to_uniform_sphere(u);
        (m.eval(wo, wi, mode) * (wi.z.abs() * 4.0 * std::f32::consts::PI), wi.z * wo.z < 0.0)
    })
}

/// Independent single-scattering albedo of an isotropic GGX interface for wo at cos θo = `c`
/// (> 0). `eta = None`: a conductor with F = 1; `Some(η)`: a dielectric seen with relative
/// index η (importance transport, no η² scaling), its refracted light counted when
/// `transmission`. It shares no code with the models (the test suites' independent reference).
pub fn ggx_reference_albedo(alpha: f64, c: f64, eta: Option<f64>, transmission: bool) -> f64 {
    let lambda = |z: f64| {
        let t2 = (1.0 - z * z).max(0.0) / (z * z);
        0.5 * (-1.0 + (1.0 + alpha * alpha * t2).sqrt())
    };
    let g2 = |a: f64, b: f64| 1.0 / (1.0 + lambda(a) + lambda(b));
    // Walter et al. 2007 Eq. 22.
    let fresnel = |ci: f64, n: f64| {
        let g2 = n * n - 1.0 + ci * ci;
        if g2 < 0.0 {
            return 1.0;
        }
        let g = g2.sqrt();
        let a = (g - ci) / (g + ci);
        let b = (ci * (g + ci) - 1.0) / (ci * (g - ci) + 1.0);
        0.5 * a * a * (1.0 + b * b)
    };
    let w = [(1.0 - c * c).sqrt(), 0.0, c];
    let (n_psi, n_phi) = (1200, 600);
    let (dpsi, dphi) = (0.5 * PI / n_psi as f64, 2.0 * PI / n_phi as f64);
    let mut sum = 0.0;
    for i in 0..n_psi {
        let psi = (i as f64 + 0.5) * dpsi;
        let th = (alpha * psi.tan()).atan();
        let measure = psi.sin() * psi.cos() / PI * dpsi * dphi;
        for j in 0..n_phi {
            let phi = (j as f64 + 0.5) * dphi;
            let h = [th.sin() * phi.cos(), th.sin() * phi.sin(), th.cos()];
            let wh = w[0] * h[0] + w[1] * h[1] + w[2] * h[2];
            if wh <= 0.0 {
                continue;
            }
            let wr_z = 2.0 * wh * h[2] - w[2];
            let (f, mut v) = match eta {
                None => (1.0, 0.0),
                Some(n) => {
                    let f = fresnel(wh, n);
                    let cos_t2 = 1.0 - (1.0 - wh * wh) / (n * n);
                    let mut v = 0.0;
                    if transmission && cos_t2 > 0.0 {
                        let wt_z = -w[2] / n + (wh / n - cos_t2.sqrt()) * h[2];
                        if wt_z < 0.0 {
                            v = (1.0 - f) * g2(c, -wt_z);
                        }
                    }
                    (f, v)
                }
            };
            if wr_z > 0.0 {
                v += f * g2(c, wr_z);
            }
            sum += measure * v * wh / (c * h[2]);
        }
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;
    use covray_bsdf::Diffuse;

    #[test]
    fn lambertian_albedo_is_its_reflectance() {
        let d = Diffuse::new(Rgb::new(0.2, 0.5, 1.0));
        let wo = Vec3A::new(0.3, 0.0, 0.95).normalize();
        let s = albedo_sampled(&d, wo, Transport::Radiance, 64, 1);
        assert!((s.total() - Rgb::new(0.2, 0.5, 1.0)).abs().max_element() < 1e-5);
        let u = albedo_uniform(&d, wo, Transport::Radiance, 256, 1);
        assert!((u.total() - Rgb::new(0.2, 0.5, 1.0)).abs().max_element() < 5.0 * u.std_err.max_element());
        assert_eq!(u.transmit, Rgb::ZERO);
    }
}
