//! The anisotropic GGX / Trowbridge-Reitz microfacet distribution.
//!
//! - D: Trowbridge & Reitz 1975; Walter et al. 2007, "Microfacet Models for Refraction through
//!   Rough Surfaces", Eq. 33, in its anisotropic form (Heitz 2014, "Understanding the
//!   Masking-Shadowing Function in Microfacet-Based BRDFs", JCGT 3(2), Eq. 85), written without
//!   trigonometry: D(h) = 1 / (π αx αy (hx²/αx² + hy²/αy² + hz²)²) for unit h.
//! - Λ: Heitz 2014 Eq. 86 with α(φ)² tan²θ = (αx² wx² + αy² wy²) / wz².
//! - G: the **height-correlated** Smith masking-shadowing G2 = 1 / (1 + Λ(wo) + Λ(wi))
//!   (Heitz 2014 Eq. 99), used for reflection and refraction alike.
//! - Visible normals: D_w(h) = G1(w) max(0, w·h) D(h) / cos θ_w (Heitz 2014 Eq. 38), sampled
//!   with Heitz 2018, "Sampling the GGX Distribution of Visible Normals", JCGT 7(4), §2–3.

use covray_math::float::ALPHA_SPECULAR;
use covray_math::{PI, Vec2, Vec3A};

/// Below this α (both axes) a lobe is treated as a delta mirror / refractor by its callers.
pub const SMOOTH_ALPHA: f32 = 1e-3;

/// Anisotropic GGX with widths αx (along the first tangent) and αy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrowbridgeReitz {
    ax: f32,
    ay: f32,
}

impl TrowbridgeReitz {
    /// A distribution with widths clamped to at least [`ALPHA_SPECULAR`] (NaN counts as 0).
    #[inline]
    pub fn new(alpha_x: f32, alpha_y: f32) -> Self {
        Self { ax: alpha_x.max(ALPHA_SPECULAR), ay: alpha_y.max(ALPHA_SPECULAR) }
    }

    /// An isotropic distribution.
    #[inline]
    pub fn isotropic(alpha: f32) -> Self {
        Self::new(alpha, alpha)
    }

    /// αx.
    #[inline(always)]
    pub fn alpha_x(&self) -> f32 {
        self.ax
    }

    /// αy.
    #[inline(always)]
    pub fn alpha_y(&self) -> f32 {
        self.ay
    }

    /// True when both widths are below [`SMOOTH_ALPHA`]: callers switch to their delta lobe.
    #[inline(always)]
    pub fn effectively_smooth(&self) -> bool {
        self.ax.max(self.ay) < SMOOTH_ALPHA
    }

    /// The normal distribution D(h) for a unit `wm` (zero below the horizon).
    #[inline]
    pub fn d(&self, wm: Vec3A) -> f32 {
        if !(wm.z > 0.0) {
            return 0.0;
        }
        let x = wm.x / self.ax;
        let y = wm.y / self.ay;
        let t = x * x + y * y + wm.z * wm.z;
        1.0 / (PI * self.ax * self.ay * t * t)
    }

    /// Smith's Λ(w) (∞ at grazing).
    #[inline]
    pub fn lambda(&self, w: Vec3A) -> f32 {
        let z2 = w.z * w.z;
        if z2 == 0.0 {
            return f32::INFINITY;
        }
        let a2t2 = (self.ax * self.ax * w.x * w.x + self.ay * self.ay * w.y * w.y) / z2;
        // (√(1+x) − 1)/2 rewritten as x / (2(√(1+x) + 1)): no cancellation for small α.
        a2t2 / (2.0 * ((1.0 + a2t2).sqrt() + 1.0))
    }

    /// Smith masking G1(w) = 1 / (1 + Λ(w)).
    #[inline]
    pub fn g1(&self, w: Vec3A) -> f32 {
        1.0 / (1.0 + self.lambda(w))
    }

    /// Height-correlated masking-shadowing G2(wo, wi) = 1 / (1 + Λ(wo) + Λ(wi)).
    #[inline]
    pub fn g(&self, wo: Vec3A, wi: Vec3A) -> f32 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }

    /// Density of visible normals D_w(h) = G1(w) max(0, w·h) D(h) / |cos θ_w|, with `w`
    /// mirrored into the upper hemisphere first (the normals a ray from either side sees).
    #[inline]
    pub fn visible_pdf(&self, w: Vec3A, wm: Vec3A) -> f32 {
        let cz = w.z.abs();
        if cz == 0.0 {
            return 0.0;
        }
        let dot = w.dot(wm) * w.z.signum();
        if !(dot > 0.0) {
            return 0.0;
        }
        self.g1(w) * dot * self.d(wm) / cz
    }

    /// Samples a visible normal for `w` (mirrored into the upper hemisphere) following
    /// Heitz 2018: stretch to the α = 1 configuration (§3 step 1), sample the projected
    /// hemisphere as a disk with its lower half warped (step 2–3), unstretch (step 4).
    /// The result has z ≥ 0.
    #[inline]
    pub fn sample_visible(&self, w: Vec3A, u: Vec2) -> Vec3A {
        let w = if w.z < 0.0 { -w } else { w };
        let vh = Vec3A::new(self.ax * w.x, self.ay * w.y, w.z).normalize();
        let len2 = vh.x * vh.x + vh.y * vh.y;
        let t1 = if len2 > 1e-14 { Vec3A::new(-vh.y, vh.x, 0.0) / len2.sqrt() } else { Vec3A::X };
        let t2 = vh.cross(t1);
        let r = u.x.sqrt();
        let (sin_phi, cos_phi) = (2.0 * PI * u.y).sin_cos();
        let p1 = r * cos_phi;
        let s = 0.5 * (1.0 + vh.z);
        let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * sin_phi;
        let nh = p1 * t1 + p2 * t2 + (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt() * vh;
        Vec3A::new(self.ax * nh.x, self.ay * nh.y, nh.z.max(0.0)).normalize()
    }

    /// The microfacet reflection value without Fresnel, D(wm) G2(wo, wi) / (4 |cos θo| |cos θi|)
    /// (Walter et al. 2007 Eq. 20 with F = 1).
    #[inline]
    pub fn reflection_dg(&self, wo: Vec3A, wi: Vec3A, wm: Vec3A) -> f32 {
        self.d(wm) * self.g(wo, wi) / (4.0 * (wo.z * wi.z).abs())
    }

    /// Density of `wi = reflect(wo, wm)` when `wm` is a visible normal of `wo`: D_wo(wm) times
    /// the reflection Jacobian 1 / (4 |wo·wm|) (Walter et al. 2007 Eq. 14).
    #[inline]
    pub fn reflection_pdf(&self, wo: Vec3A, wm: Vec3A) -> f32 {
        self.visible_pdf(wo, wm) / (4.0 * wo.dot(wm).abs())
    }
}

/// The reflection half vector normalize(wo + wi), turned into the upper hemisphere; `None`
/// when wo and wi are opposite.
#[inline]
pub fn half_vector(wo: Vec3A, wi: Vec3A) -> Option<Vec3A> {
    let h = wo + wi;
    let len2 = h.length_squared();
    if !(len2 > 1e-20) {
        return None;
    }
    let h = h / len2.sqrt();
    Some(if h.z < 0.0 { -h } else { h })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Midpoint quadrature over the hemisphere in (θ, φ): Σ f(h) sinθ dθ dφ.
    fn integrate_hemisphere(n_theta: usize, n_phi: usize, f: impl Fn(Vec3A) -> f64) -> f64 {
        let dt = 0.5 * std::f64::consts::PI / n_theta as f64;
        let dp = 2.0 * std::f64::consts::PI / n_phi as f64;
        let mut sum = 0.0;
        for i in 0..n_theta {
            let t = (i as f64 + 0.5) * dt;
            let (st, ct) = t.sin_cos();
            for j in 0..n_phi {
                let p = (j as f64 + 0.5) * dp;
                let h = Vec3A::new((st * p.cos()) as f32, (st * p.sin()) as f32, ct as f32);
                sum += f(h) * st;
            }
        }
        sum * dt * dp
    }

    fn distributions() -> [TrowbridgeReitz; 5] {
        [
            TrowbridgeReitz::isotropic(0.1),
            TrowbridgeReitz::isotropic(0.3),
            TrowbridgeReitz::isotropic(0.8),
            TrowbridgeReitz::new(0.1, 0.5),
            TrowbridgeReitz::new(0.7, 0.2),
        ]
    }

    #[test]
    fn d_projected_area_is_one() {
        for d in distributions() {
            let i = integrate_hemisphere(3000, 256, |h| d.d(h) as f64 * h.z as f64);
            assert!((i - 1.0).abs() < 2e-3, "{d:?}: ∫ D cos = {i}");
        }
    }

    #[test]
    fn visible_normal_pdf_is_normalized() {
        for d in distributions() {
            for (cos, phi) in [(1.0f32, 0.0f32), (0.7, 0.4), (0.3, 2.0), (0.1, 4.0), (-0.5, 1.0)] {
                let s = (1.0 - cos * cos).sqrt();
                let w = Vec3A::new(s * phi.cos(), s * phi.sin(), cos);
                let i = integrate_hemisphere(3000, 256, |h| d.visible_pdf(w, h) as f64);
                assert!((i - 1.0).abs() < 3e-3, "{d:?} cos {cos}: ∫ D_wo = {i}");
            }
        }
    }

    #[test]
    fn lambda_limits() {
        let d = TrowbridgeReitz::isotropic(0.5);
        assert_eq!(d.lambda(Vec3A::Z), 0.0);
        assert_eq!(d.g1(Vec3A::X), 0.0);
        // Closed form Λ = (−1 + √(1 + α² tan²θ)) / 2 at θ = 60°.
        let (s, c) = 60f32.to_radians().sin_cos();
        let want = 0.5 * (-1.0 + (1.0 + 0.25 * (s / c).powi(2)).sqrt());
        assert!((d.lambda(Vec3A::new(s, 0.0, c)) - want).abs() < 1e-6);
        assert!(TrowbridgeReitz::isotropic(0.0).alpha_x() >= ALPHA_SPECULAR);
        assert!(TrowbridgeReitz::isotropic(5e-4).effectively_smooth());
        assert!(!TrowbridgeReitz::new(5e-4, 0.1).effectively_smooth());
    }

    #[test]
    fn sampled_visible_normals_face_the_viewer() {
        let d = TrowbridgeReitz::new(0.6, 0.2);
        let w = Vec3A::new(0.8, 0.3, 0.2).normalize();
        for i in 0..64 {
            for j in 0..64 {
                let u = Vec2::new((i as f32 + 0.5) / 64.0, (j as f32 + 0.5) / 64.0);
                let h = d.sample_visible(w, u);
                assert!((h.length() - 1.0).abs() < 1e-5 && h.z >= 0.0);
                assert!(w.dot(h) >= -1e-5, "{h}");
                assert!(d.sample_visible(-w, u) == h, "mirrored wo sees the same normals");
            }
        }
    }
}
