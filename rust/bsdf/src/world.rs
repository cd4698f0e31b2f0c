//! The world-space BSDF: a [`Bxdf`] in a shading frame, plus the two corrections that need the
//! geometric normal, applied here and nowhere else.
//!
//! - Light-leak guard (pbrt-v3 §9.1 `BSDF::f`; Veach 1997 §5.3.2): whether a pair of
//!   directions is a reflection or a transmission is decided by the **geometric** normal; a
//!   pair that the shading frame classifies differently evaluates to zero, has zero pdf and is
//!   never returned by `sample`.
//! - Shading-normal adjoint (Veach 1997 §5.3, Eq. 5.19): with `Transport::Importance` the BSDF
//!   is multiplied by |wo·ns| |wi·ng| / (|wo·ng| |wi·ns|), so that f·|wi·ns| is the adjoint of
//!   the radiance BSDF with shading normals (tested in this module).
//!
//! And one optional correction that needs the smooth normal under a bump or normal map
//! ([`Bsdf::with_bump_correction`]), Blender Cycles' "bump map correction" (material setting
//! `use_bump_map_correction`, on by default; after Conty Estevez, Lecocq and Stein, "A
//! Microfacet-Based Shadowing Function to Solve the Bump Terminator Problem", Ray Tracing Gems
//! 2019): a direction on the other side of the smooth normal from the bumped one is dropped, and
//! a diffuse lobe is multiplied by the GGX masking G₁(α², |ns·wi|) of a microsurface whose α² =
//! tan²θ_d / 8 (θ_d the bumped normal's tilt from the smooth one, α² clamped to 1), which fades
//! the light towards the smooth surface's terminator instead of cutting it off.

use crate::{BsdfSample, Bxdf, BxdfModel, LobeFlags, Transport};
use covray_math::frame::Frame;
use covray_math::{Rgb, Vec2, Vec3A};

/// A BSDF at a surface point, in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bsdf {
    /// The shading frame (its `n` is the shading normal).
    pub frame: Frame,
    /// The unit geometric normal.
    pub ng: Vec3A,
    /// The local scattering model.
    pub bxdf: Bxdf,
    /// The smooth shading normal under a bump or normal map, for the bump correction (zero:
    /// none; module docs).
    pub smooth: Vec3A,
}

/// A world-space sample: the local sample (with the corrections applied to its `f`) and the
/// direction in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldSample {
    /// The sample in the shading frame; `local.wi.z` is wi·ns, so `local.weight()` holds.
    pub local: BsdfSample,
    /// The sampled direction in world space.
    pub wi: Vec3A,
}

impl WorldSample {
    /// The throughput update f |wi·ns| / pdf.
    #[inline]
    pub fn weight(&self) -> Rgb {
        self.local.weight()
    }
}

impl Bsdf {
    /// A BSDF with shading frame `frame` at a surface with unit geometric normal `ng`.
    #[inline]
    pub fn new(frame: Frame, ng: Vec3A, bxdf: Bxdf) -> Self {
        Self { frame, ng, bxdf, smooth: Vec3A::ZERO }
    }

    /// The same BSDF with the bump correction (module docs) against the unit smooth normal
    /// `smooth` (the shading normal before the bump or normal map tilted it).
    #[inline]
    pub fn with_bump_correction(self, smooth: Vec3A) -> Self {
        Self { smooth, ..self }
    }

    /// The bump correction's factor for a pair: it judges the direction towards the light,
    /// `wi` for radiance and `wo` for importance, so that the importance BSDF stays the
    /// adjoint of the radiance one.
    #[inline(always)]
    fn bump(&self, mode: Transport, wo: Vec3A, wi: Vec3A) -> f32 {
        match mode {
            Transport::Radiance => self.bump_factor(wi),
            Transport::Importance => self.bump_factor(wo),
        }
    }

    /// The bump correction's factor for the light direction `wi` (1 without a smooth normal).
    #[inline]
    fn bump_factor(&self, wi: Vec3A) -> f32 {
        if self.smooth == Vec3A::ZERO {
            return 1.0;
        }
        let n = self.frame.n;
        let (cos_si, cos_sn, cos_ni) = (self.smooth.dot(wi), self.smooth.dot(n), n.dot(wi));
        if cos_si * cos_sn * cos_ni < 0.0 {
            return 0.0;
        }
        if !matches!(self.bxdf, Bxdf::Diffuse(_)) {
            return 1.0;
        }
        let (cos_i, cos_d) = (cos_si.abs(), cos_sn.abs());
        if cos_d >= 1.0 || cos_i >= 1.0 {
            return 1.0;
        }
        if cos_i < 1e-6 {
            return 0.0;
        }
        let alpha2 = (0.125 * (1.0 / (cos_d * cos_d) - 1.0)).clamp(0.0, 1.0);
        let tan2 = (1.0 - cos_i * cos_i) / (cos_i * cos_i);
        2.0 / (1.0 + (1.0 + alpha2 * tan2).sqrt())
    }

    /// The model's lobes.
    #[inline]
    pub fn flags(&self) -> LobeFlags {
        self.bxdf.flags()
    }

    /// True when the shading classification of a local pair agrees with the geometric one.
    #[inline(always)]
    fn consistent(go: f32, gi: f32, wo: Vec3A, wi: Vec3A) -> bool {
        go != 0.0 && gi != 0.0 && ((go * gi > 0.0) == (wo.z * wi.z > 0.0))
    }

    /// The adjoint correction factor for importance transport (1 for radiance).
    #[inline(always)]
    fn adjoint(mode: Transport, go: f32, gi: f32, wo: Vec3A, wi: Vec3A) -> f32 {
        match mode {
            Transport::Radiance => 1.0,
            Transport::Importance => {
                let den = go.abs() * wi.z.abs();
                if den > 0.0 { wo.z.abs() * gi.abs() / den } else { 0.0 }
            }
        }
    }

    /// f(wo, wi) for world-space unit directions, with both corrections.
    #[inline]
    pub fn eval(&self, wo: Vec3A, wi: Vec3A, mode: Transport) -> Rgb {
        let (go, gi) = (wo.dot(self.ng), wi.dot(self.ng));
        let (lo, li) = (self.frame.to_local(wo), self.frame.to_local(wi));
        if !Self::consistent(go, gi, lo, li) {
            return Rgb::ZERO;
        }
        self.bxdf.eval(lo, li, mode) * (Self::adjoint(mode, go, gi, lo, li) * self.bump(mode, wo, wi))
    }

    /// Samples wi for a world-space `wo`; samples that would leak through the geometric
    /// surface are discarded.
    #[inline]
    pub fn sample(&self, wo: Vec3A, uc: f32, u: Vec2, mode: Transport) -> Option<WorldSample> {
        let go = wo.dot(self.ng);
        if go == 0.0 {
            return None;
        }
        let lo = self.frame.to_local(wo);
        let mut s = self.bxdf.sample(lo, uc, u, mode)?;
        let wi = self.frame.from_local(s.wi);
        let gi = wi.dot(self.ng);
        if !Self::consistent(go, gi, lo, s.wi) {
            return None;
        }
        let bump = self.bump(mode, wo, wi);
        if bump == 0.0 {
            return None;
        }
        s.f *= Self::adjoint(mode, go, gi, lo, s.wi) * bump;
        Some(WorldSample { local: s, wi })
    }

    /// The density with which [`Bsdf::sample`] returns world-space `wi` (zero where the guard
    /// or the bump correction discards).
    #[inline]
    pub fn pdf(&self, wo: Vec3A, wi: Vec3A, mode: Transport) -> f32 {
        let (go, gi) = (wo.dot(self.ng), wi.dot(self.ng));
        let (lo, li) = (self.frame.to_local(wo), self.frame.to_local(wi));
        if !Self::consistent(go, gi, lo, li) || self.bump(mode, wo, wi) == 0.0 {
            return 0.0;
        }
        self.bxdf.pdf(lo, li, mode)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Conductor, ConductorFresnel, Dielectric, Diffuse};
    use covray_math::rng::Pcg32;

    /// ng = +z, shading normal tilted 30° towards +x.
    fn tilted(bxdf: Bxdf) -> Bsdf {
        let (s, c) = 30f32.to_radians().sin_cos();
        Bsdf::new(Frame::from_z(Vec3A::new(s, 0.0, c)), Vec3A::Z, bxdf)
    }

    fn dir(x: f32, y: f32, z: f32) -> Vec3A {
        Vec3A::new(x, y, z).normalize()
    }

    #[test]
    fn light_leaks_are_discarded() {
        let b = tilted(Diffuse::new(Rgb::ONE).into());
        let wo = dir(0.2, 0.1, 1.0);
        // Above the shading horizon but below the geometric one.
        let wi = dir(1.0, 0.0, -0.2);
        assert!(b.frame.to_local(wi).z > 0.0 && wi.z < 0.0);
        assert_eq!(b.eval(wo, wi, Transport::Radiance), Rgb::ZERO);
        assert_eq!(b.pdf(wo, wi, Transport::Radiance), 0.0);
        let ok = dir(1.0, 0.0, 0.2);
        assert!(b.eval(wo, ok, Transport::Radiance).x > 0.0 && b.pdf(wo, ok, Transport::Radiance) > 0.0);
        // Samples never cross the geometric surface, and some are discarded.
        let mut rng = Pcg32::new(1, 2);
        let (mut kept, n) = (0, 4000);
        for _ in 0..n {
            let u = Vec2::new(rng.next_f32(), rng.next_f32());
            if let Some(s) = b.sample(wo, rng.next_f32(), u, Transport::Radiance) {
                assert!(s.wi.z > 0.0, "leaked sample {}", s.wi);
                kept += 1;
            }
        }
        assert!(kept < n && kept > n / 2, "{kept}");
        // A dielectric's transmission is classified by ng too.
        let g = tilted(Dielectric::new(0.3, 0.3, 1.5, Rgb::ONE).into());
        let below_shading_above_geo = dir(-1.0, 0.0, 0.3);
        assert!(g.frame.to_local(below_shading_above_geo).z < 0.0);
        assert_eq!(g.eval(wo, below_shading_above_geo, Transport::Radiance), Rgb::ZERO);
        assert_eq!(g.pdf(wo, below_shading_above_geo, Transport::Radiance), 0.0);
    }

    /// Veach 1997 §5.3: with shading normals the effective BSDF is f·|wi·ns|/|wi·ng|; the
    /// importance BSDF must be its adjoint: F_imp(wo, wi) = F_rad(wi, wo).
    #[test]
    fn importance_is_the_adjoint_with_shading_normals() {
        let models: [Bxdf; 3] = [
            Diffuse::new(Rgb::splat(0.7)).into(),
            Conductor::new(0.3, 0.5, ConductorFresnel::Schlick(Rgb::splat(0.8))).into(),
            Dielectric::new(0.4, 0.4, 1.5, Rgb::ONE).into(),
        ];
        let mut rng = Pcg32::new(9, 1);
        let mut checked = 0;
        for m in models {
            let b = tilted(m);
            let ns = b.frame.n;
            for _ in 0..2000 {
                let a = covray_math::sampling::square_to_uniform_sphere(Vec2::new(
                    rng.next_f32(),
                    rng.next_f32(),
                ));
                let c = covray_math::sampling::square_to_uniform_sphere(Vec2::new(
                    rng.next_f32(),
                    rng.next_f32(),
                ));
                let eff = |wo: Vec3A, wi: Vec3A, mode| {
                    b.eval(wo, wi, mode) * (wi.dot(ns).abs() / wi.dot(b.ng).abs())
                };
                let imp = eff(a, c, Transport::Importance);
                let rad = eff(c, a, Transport::Radiance);
                let scale = imp.max_element().max(rad.max_element());
                if scale > 0.0 {
                    checked += 1;
                    assert!((imp - rad).abs().max_element() <= 1e-3 * scale, "{m:?} {a} {c}: {imp} vs {rad}");
                }
                assert_eq!(
                    b.eval(a, c, Transport::Radiance),
                    b.bxdf.eval(b.frame.to_local(a), b.frame.to_local(c), Transport::Radiance)
                        * if Bsdf::consistent(a.z, c.z, b.frame.to_local(a), b.frame.to_local(c)) {
                            1.0
                        } else {
                            0.0
                        }
                );
            }
        }
        assert!(checked > 1500, "{checked}");
    }

    #[test]
    fn importance_samples_carry_the_correction() {
        let b = tilted(Diffuse::new(Rgb::ONE).into());
        let wo = dir(-0.3, 0.2, 1.0);
        let mut rng = Pcg32::new(3, 3);
        for _ in 0..500 {
            let u = Vec2::new(rng.next_f32(), rng.next_f32());
            if let Some(s) = b.sample(wo, 0.5, u, Transport::Importance) {
                let f = b.eval(wo, s.wi, Transport::Importance);
                assert!((s.local.f - f).abs().max_element() < 1e-4 * f.max_element(), "{} {f}", s.local.f);
                assert!((s.local.pdf - b.pdf(wo, s.wi, Transport::Importance)).abs() < 1e-4 * s.local.pdf);
            }
        }
    }

    /// The bump correction: no change where the bumped normal is the smooth one; light beyond
    /// the smooth terminator dropped; a diffuse lobe faded by G₁ of the tilt's α² = tan²θ/8
    /// (for a 30° tilt α² = 1/24, and at 80° from the smooth normal G₁ is 0.79); sampling and
    /// evaluation agree, and importance stays the adjoint of radiance.
    #[test]
    fn the_bump_correction_fades_diffuse_light_at_the_smooth_terminator() {
        let ng = Vec3A::Z;
        let plain = tilted(Diffuse::new(Rgb::ONE).into());
        let b = plain.with_bump_correction(ng);
        let wo = dir(0.1, 0.2, 1.0);
        let grazing = dir(80f32.to_radians().tan(), 0.0, 1.0); // 80° from ng, above both normals
        let want = {
            let alpha2 = 0.125 * (1.0 / 30f32.to_radians().cos().powi(2) - 1.0);
            let c = 80f32.to_radians().cos();
            2.0 / (1.0 + (1.0 + alpha2 * (1.0 - c * c) / (c * c)).sqrt())
        };
        let k = b.eval(wo, grazing, Transport::Radiance).x / plain.eval(wo, grazing, Transport::Radiance).x;
        assert!((k - want).abs() < 1e-4 && (0.7..0.95).contains(&k), "{k} vs {want}");
        assert_eq!(
            plain.with_bump_correction(plain.frame.n).eval(wo, grazing, Transport::Radiance),
            plain.eval(wo, grazing, Transport::Radiance)
        );
        // Beyond the smooth terminator (below ng) but above the tilted normal: no light.
        let behind = dir(1.0, 0.0, -0.1);
        assert_eq!(b.eval(wo, behind, Transport::Radiance), Rgb::ZERO);
        assert_eq!(b.pdf(wo, behind, Transport::Radiance), 0.0);
        let mut rng = Pcg32::new(4, 4);
        for _ in 0..500 {
            let u = Vec2::new(rng.next_f32(), rng.next_f32());
            if let Some(s) = b.sample(wo, 0.5, u, Transport::Radiance) {
                let f = b.eval(wo, s.wi, Transport::Radiance);
                assert!((s.local.f - f).abs().max_element() <= 1e-5, "{} {f}", s.local.f);
            }
            let (a, c) = (
                covray_math::sampling::square_to_uniform_sphere(Vec2::new(rng.next_f32(), rng.next_f32())),
                covray_math::sampling::square_to_uniform_sphere(Vec2::new(rng.next_f32(), rng.next_f32())),
            );
            let ns = b.frame.n;
            let eff =
                |wo: Vec3A, wi: Vec3A, mode| b.eval(wo, wi, mode) * (wi.dot(ns).abs() / wi.dot(ng).abs());
            let (imp, rad) = (eff(a, c, Transport::Importance), eff(c, a, Transport::Radiance));
            assert!(
                (imp - rad).abs().max_element() <= 1e-3 * imp.max_element().max(rad.max_element()).max(1e-6)
            );
        }
    }
}
