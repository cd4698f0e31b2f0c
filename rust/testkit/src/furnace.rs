//! White-furnace energy estimates: the directional albedo ∫ f(wo, wi) |cos θi| dωi of a BSDF,
//! split into reflection (wi on the side of wo) and transmission.
//!
//! - [`albedo_sampled`] averages the sample weights f |cos θi| / pdf (delta lobes included),
//!   i.e. it integrates what the sampler covers.
//! - [`albedo_uniform`] integrates `eval` with stratified uniform-sphere directions, for a
//!   cross-check independent of `sample` and `pdf` (non-delta lobes only).
//!
//! Standard errors are the i.i.d. formula; with stratification they are conservative.

use covray_bsdf::{BxdfModel, Transport};
use covray_math::rng::Pcg32;
use covray_math::sampling::square_to_uniform_sphere;
use covray_math::{Rgb, Vec2, Vec3A};

/// A directional-albedo estimate.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Albedo {
    /// Mean reflected energy.
    pub reflect: Rgb,
    /// Mean transmitted energy.
    pub transmit: Rgb,
    /// Standard error of `reflect + transmit`.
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

/// Running sums for one estimate.
#[derive(Default)]
struct Acc {
    r: [f64; 3],
    t: [f64; 3],
    sq: [f64; 3],
}

impl Acc {
    fn add(&mut self, v: Rgb, transmit: bool) {
        let s = if transmit { &mut self.t } else { &mut self.r };
        for c in 0..3 {
            s[c] += v[c] as f64;
            self.sq[c] += (v[c] as f64) * (v[c] as f64);
        }
    }

    fn finish(&self, n: usize) -> Albedo {
        let nf = n as f64;
        let mean = |s: &[f64; 3]| Rgb::new((s[0] / nf) as f32, (s[1] / nf) as f32, (s[2] / nf) as f32);
        let mut se = Rgb::ZERO;
        for c in 0..3 {
            let m = (self.r[c] + self.t[c]) / nf;
            se[c] = ((self.sq[c] / nf - m * m).max(0.0) / (nf - 1.0).max(1.0)).sqrt() as f32;
        }
        Albedo { reflect: mean(&self.r), transmit: mean(&self.t), std_err: se, count: n }
    }
}

/// Stratified points of the unit square: `side × side` jittered cells.
fn jittered(side: usize, rng: &mut Pcg32) -> impl Iterator<Item = Vec2> + '_ {
    (0..side * side).map(move |k| {
        let (i, j) = ((k % side) as f32, (k / side) as f32);
        Vec2::new((i + rng.next_f32()) / side as f32, (j + rng.next_f32()) / side as f32)
    })
}

/// Mean of `sample(wo)`'s weight over `side²` stratified samples.
pub fn albedo_sampled(m: &impl BxdfModel, wo: Vec3A, mode: Transport, side: usize, seed: u64) -> Albedo {
    let mut acc = Acc::default();
    let mut rng = Pcg32::new(seed, 1);
    let mut rng_c = Pcg32::new(seed, 2);
    for u in jittered(side, &mut rng) {
        if let Some(s) = m.sample(wo, rng_c.next_f32(), u, mode) {
            acc.add(s.weight(), s.wi.z * wo.z < 0.0);
        } else {
            acc.add(Rgb::ZERO, false);
        }
    }
    acc.finish(side * side)
}

/// ∫ eval(wo, wi) |cos θi| dωi by stratified uniform-sphere integration over `side²` points.
pub fn albedo_uniform(m: &impl BxdfModel, wo: Vec3A, mode: Transport, side: usize, seed: u64) -> Albedo {
    let mut acc = Acc::default();
    let mut rng = Pcg32::new(seed, 3);
    for u in jittered(side, &mut rng) {
        let wi = square_to_uniform_sphere(u);
        let v = m.eval(wo, wi, mode) * (wi.z.abs() * 4.0 * std::f32::consts::PI);
        acc.add(v, wi.z * wo.z < 0.0);
    }
    acc.finish(side * side)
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
