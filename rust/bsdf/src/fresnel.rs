//! Fresnel reflectance.
//!
//! - Dielectric: the exact unpolarized Fresnel equations (Born & Wolf, *Principles of Optics*,
//!   §1.5.2; pbrt-v4 §9.3.5 Eq. 9.4–9.5), R = (r∥² + r⊥²) / 2.
//! - Conductor: the exact unpolarized reflectance for a complex index η + ik, in the real
//!   arithmetic form of K. D. Möller, *Optics* (1988) (also pbrt-v3 `FrConductor` and
//!   Mitsuba 3 `fresnel_conductor`); it equals pbrt-v4 `FrComplex` (Eq. 9.7–9.8 with complex
//!   cos θt), which the unit tests check against a complex-arithmetic implementation.
//! - Schlick 1994, "An Inexpensive BRDF Model for Physically-based Rendering", Eq. 15, with an
//!   RGB F0.

use covray_math::Rgb;

/// Unpolarized Fresnel reflectance of a dielectric interface with relative index
/// `eta` = η_inside / η_outside, for `cos_i` = cos θ between the incident direction and the
/// normal that points to the outside. `cos_i < 0` means the light arrives from the inside:
/// the interface is then seen with index 1/η. Returns 1 under total internal reflection.
#[inline]
pub fn fr_dielectric(cos_i: f32, eta: f32) -> f32 {
    let mut c = cos_i.clamp(-1.0, 1.0);
    let mut eta = eta;
    if c < 0.0 {
        eta = 1.0 / eta;
        c = -c;
    }
    // η cos θt = g = √(η² − 1 + cos²θi) (Walter et al. 2007 Eq. 22): no cancellation near
    // η = 1 or grazing, and g² < 0 is total internal reflection.
    let g2 = eta * eta - 1.0 + c * c;
    if g2 <= 0.0 {
        return 1.0;
    }
    let g = g2.sqrt();
    let e2c = eta * eta * c;
    let r_par = (e2c - g) / (e2c + g);
    let r_perp = (c - g) / (c + g);
    0.5 * (r_par * r_par + r_perp * r_perp)
}

/// Normal-incidence reflectance ((η − 1)/(η + 1))² of a dielectric.
#[inline]
pub fn f0_from_eta(eta: f32) -> f32 {
    let r = (eta - 1.0) / (eta + 1.0);
    r * r
}

/// The index whose normal-incidence reflectance is `f0` (inverse of [`f0_from_eta`], η ≥ 1).
#[inline]
pub fn eta_from_f0(f0: f32) -> f32 {
    let s = f0.clamp(0.0, 0.9999).sqrt();
    (1.0 + s) / (1.0 - s)
}

/// Schlick's approximation F0 + (1 − F0)(1 − cos θ)⁵, per channel (`cos` is taken as |cos|).
#[inline]
pub fn fr_schlick(f0: Rgb, cos: f32) -> Rgb {
    let m = (1.0 - cos.abs()).clamp(0.0, 1.0);
    let m2 = m * m;
    f0 + (Rgb::ONE - f0) * (m2 * m2 * m)
}

/// Exact unpolarized reflectance of a conductor with complex relative index `eta + i k`
/// for |cos θi| = `cos_i` (one channel).
#[inline]
pub fn fr_conductor(cos_i: f32, eta: f32, k: f32) -> f32 {
    let c = cos_i.abs().min(1.0);
    let c2 = c * c;
    let s2 = 1.0 - c2;
    let s4 = s2 * s2;
    // a² − b² = η² − k² − sin²θ, a² + b² = |(η + ik)² − sin²θ| (Möller, Optics, §4).
    let t0 = eta * eta - k * k - s2;
    let a2pb2 = (t0 * t0 + 4.0 * eta * eta * k * k).max(0.0).sqrt();
    let a = (0.5 * (a2pb2 + t0)).max(0.0).sqrt();
    let t1 = a2pb2 + c2;
    let t2 = 2.0 * c * a;
    let rs = (t1 - t2) / (t1 + t2);
    let t3 = a2pb2 * c2 + s4;
    let t4 = t2 * s2;
    let rp = rs * (t3 - t4) / (t3 + t4);
    let r = 0.5 * (rs + rp);
    if r.is_finite() { r.clamp(0.0, 1.0) } else { 1.0 }
}

/// [`fr_conductor`] for three channels.
#[inline]
pub fn fr_conductor_rgb(cos_i: f32, eta: Rgb, k: Rgb) -> Rgb {
    Rgb::new(
        fr_conductor(cos_i, eta.x, k.x),
        fr_conductor(cos_i, eta.y, k.y),
        fr_conductor(cos_i, eta.z, k.z),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Minimal complex numbers for an independent, literal implementation of the Fresnel
    /// equations with complex cos θt (pbrt-v4 Eq. 9.7–9.8).
    #[derive(Clone, Copy)]
    struct C(f64, f64);
    impl C {
        fn add(self, o: C) -> C {
            C(self.0 + o.0, self.1 + o.1)
        }
        fn sub(self, o: C) -> C {
            C(self.0 - o.0, self.1 - o.1)
        }
        fn mul(self, o: C) -> C {
            C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
        }
        fn div(self, o: C) -> C {
            let d = o.0 * o.0 + o.1 * o.1;
            C((self.0 * o.0 + self.1 * o.1) / d, (self.1 * o.0 - self.0 * o.1) / d)
        }
        fn norm2(self) -> f64 {
            self.0 * self.0 + self.1 * self.1
        }
        fn sqrt(self) -> C {
            let r = self.norm2().sqrt();
            let re = (0.5 * (r + self.0)).max(0.0).sqrt();
            let im = (0.5 * (r - self.0)).max(0.0).sqrt().copysign(self.1);
            C(re, im)
        }
    }

    fn fr_complex_reference(cos_i: f64, eta: f64, k: f64) -> f64 {
        let n = C(eta, k);
        let ci = C(cos_i, 0.0);
        let s2i = C(1.0 - cos_i * cos_i, 0.0);
        let s2t = s2i.div(n.mul(n));
        let ct = C(1.0, 0.0).sub(s2t).sqrt();
        let r_par = n.mul(ci).sub(ct).div(n.mul(ci).add(ct));
        let r_perp = ci.sub(n.mul(ct)).div(ci.add(n.mul(ct)));
        0.5 * (r_par.norm2() + r_perp.norm2())
    }

    #[test]
    fn dielectric_normal_incidence_and_tir() {
        for eta in [1.2f32, 1.5, 2.4, 0.7] {
            let want = f0_from_eta(eta);
            assert!((fr_dielectric(1.0, eta) - want).abs() < 1e-6);
            // Seen from inside the normal-incidence reflectance is the same.
            assert!((fr_dielectric(-1.0, eta) - want).abs() < 1e-6);
            assert!((fr_dielectric(0.0, eta) - 1.0).abs() < 1e-6, "grazing reflects fully");
        }
        assert!((fr_dielectric(1.0, 1.5) - 0.04).abs() < 1e-6);
        // Inside glass beyond the critical angle asin(1/1.5) = 41.8°: total internal reflection.
        let c45 = 45f32.to_radians().cos();
        assert_eq!(fr_dielectric(-c45, 1.5), 1.0);
        assert!(fr_dielectric(-0.95, 1.5) < 0.1);
        assert!(fr_dielectric(0.3, 1.0) < 1e-7);
    }

    #[test]
    fn dielectric_is_the_same_from_both_sides_of_a_refraction() {
        // Stokes relations: the reflectance at θi outside equals that at θt inside.
        for i in 1..50 {
            let ci = i as f32 / 50.0;
            let st = (1.0 - ci * ci).sqrt() / 1.5;
            let ct = (1.0 - st * st).sqrt();
            let (a, b) = (fr_dielectric(ci, 1.5), fr_dielectric(-ct, 1.5));
            assert!((a - b).abs() < 1e-4, "{ci}: {a} {b}");
        }
    }

    #[test]
    fn conductor_with_k0_is_the_dielectric() {
        for eta in [1.3f32, 1.5, 2.0, 3.5] {
            for i in 0..=40 {
                let c = i as f32 / 40.0;
                let a = fr_conductor(c, eta, 0.0);
                let b = fr_dielectric(c, eta);
                assert!((a - b).abs() < 2e-5, "η {eta} cos {c}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn conductor_matches_complex_arithmetic() {
        // Gold-ish, copper-ish, aluminium-ish and an extreme absorber.
        for (eta, k) in [(0.143f32, 3.98f32), (0.27, 2.78), (1.66, 8.06), (1.2, 0.3), (0.05, 20.0)] {
            for i in 0..=50 {
                let c = (i as f32 / 50.0).max(1e-3);
                let a = fr_conductor(c, eta, k) as f64;
                let b = fr_complex_reference(c as f64, eta as f64, k as f64);
                assert!((a - b).abs() < 1e-4, "η {eta} k {k} cos {c}: {a} vs {b}");
            }
        }
        assert!(fr_conductor(0.0, 0.2, 3.0) > 0.999);
    }

    #[test]
    fn schlick_limits() {
        let f0 = Rgb::new(0.04, 0.5, 1.0);
        assert!((fr_schlick(f0, 1.0) - f0).abs().max_element() < 1e-7);
        assert!((fr_schlick(f0, 0.0) - Rgb::ONE).abs().max_element() < 1e-7);
        assert!((eta_from_f0(f0_from_eta(1.5)) - 1.5).abs() < 1e-4);
    }
}
