//! Sampling GGX reflections without wasting samples below the horizon.
//!
//! Visible-normal sampling (Heitz 2018) draws microfacet normals in proportion to what `wo`
//! sees, but a share of them reflect `wo` below the macro surface: those samples carry no
//! light. At normal view the share is α²/(1 + α²), and it grows towards grazing views (on a
//! floor seen at 10–20° elevation, a sizeable fraction of an α = 0.25 lobe's samples). They
//! are pure variance: the integrand is zero there.
//!
//! Dupuy & Benyoub 2023 ("Sampling Visible GGX Normals with Spherical Caps", HPG, §3) draw
//! the same visible normals as h = normalize(v + o), with v the view in the stretched
//! (α = 1) configuration and o uniform on the part of the unit sphere with z ≥ −v_z. Eto &
//! Tokuyoshi 2023 ("Bounded VNDF Sampling for Smith-GGX Reflections", SIGGRAPH Asia Technical
//! Communications, Eqs. 5–8) raise the cap's lower bound to z ≥ −k v_z with
//!
//! ```text
//! k = (1 − a²) s² / (s² + a² wo_z²),   s = 1 + |(wo_x, wo_y)|,   a = min(1, αx, αy),
//! ```
//!
//! where every cut-off normal reflects `wo` below the horizon, so the estimator is unchanged
//! in expectation and the pdf of every reflection it can produce rises to
//!
//! ```text
//! p(wi) = D(h) / (2 (k wo_z + t)),   t = |(αx wo_x, αy wo_y, wo_z)|
//! ```
//!
//! (visible-normal reflection has D / (2 (wo_z + t)): the same with k = 1). At normal view
//! the bound removes exactly the wasted share; at grazing views it removes part of it.
//!
//! Only lobes that reflect may use it: a dielectric's visible normal also serves refraction,
//! for which the cut-off normals are valid, so glass keeps [`TrowbridgeReitz::sample_visible`].

use crate::microfacet::TrowbridgeReitz;
use covray_math::{PI, Vec2, Vec3A};

impl TrowbridgeReitz {
    /// The cap's bound factor k for `w` (z ≥ 0): 1 − k of the stretched view's height is cut.
    #[inline]
    fn cap_bound(&self, w: Vec3A) -> f32 {
        let a = self.alpha_x().min(self.alpha_y()).min(1.0);
        let s = 1.0 + (w.x * w.x + w.y * w.y).sqrt();
        let (a2, s2) = (a * a, s * s);
        (1.0 - a2) * s2 / (s2 + a2 * w.z * w.z)
    }

    /// A microfacet normal (z ≥ 0) to reflect `wo` about, from the bounded spherical cap
    /// (module docs); `wo` is mirrored into the upper hemisphere first, as for
    /// [`TrowbridgeReitz::sample_visible`]. The density of the reflected direction is
    /// [`TrowbridgeReitz::bounded_reflection_pdf`].
    #[inline]
    pub fn sample_reflection_normal(&self, wo: Vec3A, u: Vec2) -> Vec3A {
        let w = if wo.z < 0.0 { -wo } else { wo };
        let (ax, ay) = (self.alpha_x(), self.alpha_y());
        let v = Vec3A::new(ax * w.x, ay * w.y, w.z).normalize();
        let b = self.cap_bound(w) * v.z;
        // z uniform in [−b, 1], φ uniform: o uniform over the cap.
        let z = (1.0 - u.x) * (1.0 + b) - b;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let (sin_phi, cos_phi) = (2.0 * PI * u.y).sin_cos();
        let h = v + Vec3A::new(r * cos_phi, r * sin_phi, z);
        Vec3A::new(ax * h.x, ay * h.y, h.z.max(0.0)).normalize()
    }

    /// Density of `wi = reflect(wo, wm)` under [`TrowbridgeReitz::sample_reflection_normal`]
    /// (zero for a normal `wo` cannot see). Valid for the reflections above the horizon, the
    /// only ones callers keep: every normal the bound cuts off reflects below it.
    #[inline]
    pub fn bounded_reflection_pdf(&self, wo: Vec3A, wm: Vec3A) -> f32 {
        let w = if wo.z < 0.0 { -wo } else { wo };
        if !(w.dot(wm) > 0.0) || w.z == 0.0 {
            return 0.0;
        }
        let (ax, ay) = (self.alpha_x(), self.alpha_y());
        let t = Vec3A::new(ax * w.x, ay * w.y, w.z).length();
        self.d(wm) / (2.0 * (self.cap_bound(w) * w.z + t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use covray_math::frame::reflect;

    fn dir(theta: f32, phi: f32) -> Vec3A {
        Vec3A::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos())
    }

    /// Every normal the bound cuts off reflects `wo` below the horizon: the sampler loses
    /// nothing that carries light. Checked over views from normal to 89.4° and widths from
    /// 0.01 to 1, isotropic and anisotropic, on a dense grid of the cut-off cap.
    #[test]
    fn the_cut_off_normals_all_reflect_below_the_horizon() {
        let widths =
            [(0.01, 0.01), (0.1, 0.1), (0.25, 0.25), (0.6, 0.6), (1.0, 1.0), (0.05, 0.5), (0.8, 0.2)];
        let mut cut = 0usize;
        for &(ax, ay) in &widths {
            let d = TrowbridgeReitz::new(ax, ay);
            for ti in 0..24 {
                let theta = 1.56 * ti as f32 / 23.0;
                for pi in 0..8 {
                    let w = dir(theta, 0.4 + pi as f32 * 0.78);
                    let v = Vec3A::new(ax * w.x, ay * w.y, w.z).normalize();
                    let b = d.cap_bound(w) * v.z;
                    for zi in 0..32 {
                        // z in the cut-off band [−v_z, −b].
                        let z = -v.z + (v.z - b) * (zi as f32 + 0.5) / 32.0;
                        let r = (1.0 - z * z).sqrt();
                        for k in 0..32 {
                            let phi = 2.0 * PI * (k as f32 + 0.5) / 32.0;
                            let h = v + Vec3A::new(r * phi.cos(), r * phi.sin(), z);
                            let m = Vec3A::new(ax * h.x, ay * h.y, h.z.max(0.0)).normalize();
                            let wi = reflect(w, m);
                            assert!(wi.z <= 1e-4, "α ({ax}, {ay}) wo {w} z {z}: reflects to {wi}");
                            cut += 1;
                        }
                    }
                }
            }
        }
        assert!(cut > 100_000);
    }

    /// The pdf integrates to the share of reflections above the horizon, which at normal
    /// view is all of them (the bound is exact there), and the sampler's normals face the
    /// viewer from either side.
    #[test]
    fn the_bounded_pdf_integrates_to_the_kept_share() {
        let n = 2048;
        for &(ax, ay, theta) in
            &[(0.25f32, 0.25f32, 0.0f32), (0.25, 0.25, 1.3), (0.6, 0.2, 0.8), (0.12, 0.12, 1.45)]
        {
            let d = TrowbridgeReitz::new(ax, ay);
            let wo = dir(theta, 0.3);
            let (mut kept, mut integral) = (0usize, 0.0f64);
            for i in 0..n {
                for j in 0..n / 4 {
                    let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / (n / 4) as f32);
                    let m = d.sample_reflection_normal(wo, u);
                    assert!(m.z >= 0.0 && wo.dot(m) >= -1e-5);
                    assert!(d.sample_reflection_normal(-wo, u) == m);
                    if reflect(wo, m).z > 0.0 {
                        kept += 1;
                    }
                }
            }
            // ∫ p(wi) dωi over the upper hemisphere by a (θ, φ) midpoint rule.
            let (nt, np) = (4000, 1024);
            for a in 0..nt {
                let t = 0.5 * PI * (a as f32 + 0.5) / nt as f32;
                for b in 0..np {
                    let wi = dir(t, 2.0 * PI * (b as f32 + 0.5) / np as f32);
                    let m = (wo + wi).normalize();
                    integral += (d.bounded_reflection_pdf(wo, m) * t.sin()) as f64;
                }
            }
            integral *= (0.5 * PI / nt as f32 * 2.0 * PI / np as f32) as f64;
            let share = kept as f64 / (n * n / 4) as f64;
            assert!((integral - share).abs() < 4e-3, "α ({ax}, {ay}) θ {theta}: ∫p {integral} kept {share}");
            if theta == 0.0 {
                assert!(share > 0.999, "normal view keeps every sample: {share}");
            }
        }
    }
}
