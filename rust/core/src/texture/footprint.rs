//! The uv footprint a lookup filters over.
//!
//! A footprint is the Gaussian of a uv covariance Σ_uv (1σ, uv units²), the form the
//! covariance tracer and the ray-differential tracker both produce and the form every filter
//! reads (EWA, the checker's box, the normal maps' moments), so it is carried as that.
//! Derivative vectors `duv/dx`, `duv/dy` (pbrt's meaning: the uv step of one pixel, or one
//! equivalent ray-differential step, along each screen axis) stand for
//!
//! ```text
//! Σ_uv = ¼ (duvdx duvdxᵀ + duvdy duvdyᵀ),
//! ```
//!
//! i.e. a standard deviation of half the derivative along each axis. That is pbrt-v3's nominal
//! EWA Gaussian (`MIPMap::EWA`, weight e^{−2r²} with r = 1 on the derivative ellipse), and it
//! makes σ = 0.5 px camera differentials equal to one-pixel differentials (THEORY §6.4 step 3).

use covray_math::Vec2;
use covray_math::sym::Sym2;

/// A symmetric 2×2 uv covariance (1σ, uv units²), in `f64` as the covariance tracer works.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UvCovariance {
    /// Var(u).
    pub uu: f64,
    /// Cov(u, v).
    pub uv: f64,
    /// Var(v).
    pub vv: f64,
}

impl UvCovariance {
    /// No footprint.
    pub const ZERO: UvCovariance = UvCovariance { uu: 0.0, uv: 0.0, vv: 0.0 };

    /// The same covariance as the tracers' symmetric 2×2 (a = Var(u), b = Cov, c = Var(v)).
    #[inline]
    pub fn to_sym2(&self) -> Sym2 {
        Sym2 { a: self.uu, b: self.uv, c: self.vv }
    }

    /// The covariance of a tracer's symmetric 2×2 in uv.
    #[inline]
    pub fn from_sym2(s: &Sym2) -> UvCovariance {
        UvCovariance { uu: s.a, uv: s.b, vv: s.c }
    }

    /// M Σ Mᵀ for the 2×2 matrix M with rows `r0`, `r1`: the covariance of a linearly mapped
    /// footprint.
    #[inline]
    pub fn mapped(&self, r0: [f64; 2], r1: [f64; 2]) -> UvCovariance {
        UvCovariance::from_sym2(&self.to_sym2().congruence(&[r0, r1]))
    }

    /// diag(s) Σ diag(s): the footprint in coordinates scaled by `s` per axis.
    #[inline]
    pub fn scaled(&self, s: Vec2) -> UvCovariance {
        let (x, y) = (s.x as f64, s.y as f64);
        UvCovariance { uu: self.uu * x * x, uv: self.uv * x * y, vv: self.vv * y * y }
    }

    /// The largest eigenvalue λ₊ (the major axis' variance), 0 for a zero footprint.
    #[inline]
    pub fn max_eigenvalue(&self) -> f64 {
        self.to_sym2().max_eigen()
    }

    /// The covariance `¼ (d0 d0ᵀ + d1 d1ᵀ)` that two derivative vectors stand for.
    pub fn from_derivatives(d0: Vec2, d1: Vec2) -> UvCovariance {
        let (x0, y0, x1, y1) = (d0.x as f64, d0.y as f64, d1.x as f64, d1.y as f64);
        UvCovariance {
            uu: 0.25 * (x0 * x0 + x1 * x1),
            uv: 0.25 * (x0 * y0 + x1 * y1),
            vv: 0.25 * (y0 * y0 + y1 * y1),
        }
    }

    /// True when every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.uu.is_finite() && self.uv.is_finite() && self.vv.is_finite()
    }

    /// Eigenvalues (λ₊ ≥ λ₋ ≥ 0) and the unit eigenvector of λ₊, by the robust closed form of
    /// THEORY §6.3: λ± = (a+c)/2 ± √(((a−c)/2)² + b²), φ = ½ atan2(2b, a−c). Negative round-off
    /// is clamped to 0. (cos φ, sin φ) come from the half-angle formulas on cos 2φ = (a−c)/2r
    /// and sin 2φ = b/r, each taken from the branch where it is well conditioned: no trigonometric
    /// call (they were most of a filtered lookup's set-up).
    pub fn eigen(&self) -> (f64, f64, [f64; 2]) {
        let (a, b, c) = (self.uu, self.uv, self.vv);
        let mean = 0.5 * (a + c);
        let r = (0.25 * (a - c) * (a - c) + b * b).sqrt();
        let hi = (mean + r).max(0.0);
        // λ₋ from the determinant avoids the cancellation of mean − r when the ellipse is thin.
        let lo = if hi > 0.0 { ((a * c - b * b) / hi).clamp(0.0, hi) } else { 0.0 };
        if !(r > 0.0) || !r.is_finite() {
            // Isotropic (any axis; φ = 0 as atan2(0, 0) gives), or non-finite input.
            let phi = 0.5 * (2.0 * b).atan2(a - c);
            return (hi, lo, [phi.cos(), phi.sin()]);
        }
        let (c2, s2) = ((0.5 * (a - c) / r).clamp(-1.0, 1.0), (b / r).clamp(-1.0, 1.0));
        let e = if c2 >= 0.0 {
            let cos = (0.5 * (1.0 + c2)).sqrt();
            [cos, 0.5 * s2 / cos]
        } else {
            // φ within π/4 of ±π/2: sin φ carries the sign of sin 2φ (cos φ ≥ 0); φ = π/2
            // when sin 2φ = 0, as atan2(0, −x) = π gives.
            let sin = (0.5 * (1.0 - c2)).sqrt().copysign(if s2 == 0.0 { 1.0 } else { s2 });
            [0.5 * s2 / sin, sin]
        };
        (hi, lo, e)
    }
}

/// Where a texture is evaluated, and over which uv footprint.
#[derive(Clone, Copy, Debug)]
pub struct TexCtx {
    /// Texture coordinates (v = 0 at the image bottom).
    pub uv: Vec2,
    /// The footprint's uv covariance (zero for a point lookup; always finite).
    pub cov: UvCovariance,
    /// The footprint on the tangent plane as a world-space covariance (xx, xy, xz, yy, yz,
    /// zz), for pattern nodes that read positions; zero unless the integrator computed it.
    pub p_cov: [f32; 6],
}

impl TexCtx {
    /// A lookup at `uv` with no footprint: every filter reduces to its point form.
    #[inline]
    pub fn point(uv: Vec2) -> TexCtx {
        TexCtx { uv, cov: UvCovariance::ZERO, p_cov: [0.0; 6] }
    }

    /// A lookup with a footprint given as uv derivatives (see the module docs for the Gaussian
    /// they stand for).
    #[inline]
    pub fn with_derivatives(uv: Vec2, duvdx: Vec2, duvdy: Vec2) -> TexCtx {
        TexCtx::with_covariance(uv, UvCovariance::from_derivatives(duvdx, duvdy))
    }

    /// A lookup whose filter is the Gaussian of uv covariance `cov`. A non-finite covariance
    /// gives a point lookup.
    #[inline]
    pub fn with_covariance(uv: Vec2, cov: UvCovariance) -> TexCtx {
        if !cov.is_finite() {
            return TexCtx::point(uv);
        }
        TexCtx { uv, cov, p_cov: [0.0; 6] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mapped_covariance_is_that_of_the_mapped_derivatives() {
        let (d0, d1) = (Vec2::new(0.03, -0.01), Vec2::new(0.004, 0.02));
        let m = [[0.7f32, -1.3], [2.1, 0.4]];
        let apply = |d: Vec2| Vec2::new(m[0][0] * d.x + m[0][1] * d.y, m[1][0] * d.x + m[1][1] * d.y);
        let want = UvCovariance::from_derivatives(apply(d0), apply(d1));
        let row = |r: [f32; 2]| [r[0] as f64, r[1] as f64];
        let got = UvCovariance::from_derivatives(d0, d1).mapped(row(m[0]), row(m[1]));
        for (x, y) in [(want.uu, got.uu), (want.uv, got.uv), (want.vv, got.vv)] {
            assert!((x - y).abs() < 1e-6 * want.uu.max(want.vv), "{want:?} {got:?}");
        }
        let s = UvCovariance::from_derivatives(d0, d1).scaled(Vec2::new(3.0, -0.5));
        let want = UvCovariance::from_derivatives(d0 * Vec2::new(3.0, -0.5), d1 * Vec2::new(3.0, -0.5));
        let tol = 1e-6 * want.uu.max(want.vv);
        assert!((s.uu - want.uu).abs() < tol && (s.uv - want.uv).abs() < tol && (s.vv - want.vv).abs() < tol);
        assert!((want.max_eigenvalue() - want.eigen().0).abs() < 1e-15);
    }

    #[test]
    fn eigen_of_a_thin_rotated_ellipse() {
        // σ² = 64 along 30°, 1 across.
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let cov = UvCovariance { uu: 64.0 * c * c + s * s, uv: 63.0 * c * s, vv: 64.0 * s * s + c * c };
        let (hi, lo, e) = cov.eigen();
        assert!((hi - 64.0).abs() < 1e-9 && (lo - 1.0).abs() < 1e-9, "{hi} {lo}");
        assert!((e[0] - c).abs() < 1e-9 && (e[1] - s).abs() < 1e-9, "{e:?}");
    }

    #[test]
    fn eigenvectors_match_the_angle_form_in_every_direction() {
        for k in 0..=720 {
            let phi = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * k as f64 / 720.0;
            for (l0, l1) in [(4.0, 1.0), (1.0, 1e-9), (1e-6, 0.0)] {
                let (c, s) = (phi.cos(), phi.sin());
                let cov = UvCovariance {
                    uu: l0 * c * c + l1 * s * s,
                    uv: (l0 - l1) * c * s,
                    vv: l0 * s * s + l1 * c * c,
                };
                let (_, _, e) = cov.eigen();
                let want = 0.5 * (2.0 * cov.uv).atan2(cov.uu - cov.vv);
                let (wc, ws) = (want.cos(), want.sin());
                assert!(
                    (e[0] - wc).abs() < 1e-7 && (e[1] - ws).abs() < 1e-7,
                    "φ={phi}: {e:?} vs ({wc}, {ws})"
                );
                assert!((e[0] * e[0] + e[1] * e[1] - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn non_finite_covariance_is_a_point() {
        let cov = UvCovariance { uu: f64::NAN, uv: 0.0, vv: 1.0 };
        let ctx = TexCtx::with_covariance(Vec2::splat(0.5), cov);
        assert_eq!(ctx.cov, UvCovariance::ZERO);
    }
}
