//! From a surface footprint to texture space (THEORY.md §6.2–§6.4).
//!
//! The footprint is the primal 2×2 spatial covariance S_F in the tangent basis (t₁, t₂). A
//! texture filter needs it in uv: with the tangent-basis Jacobian A = [∂p/∂u ∂p/∂v] (2×2), the
//! uv covariance is S_uv = A⁻¹ S_F A⁻ᵀ (pbrt-v4's least-squares inverse when A is singular:
//! rows of A⁺, non-finite results mapped to 0, entries clamped; `ComputeDifferentials`).

use super::ops::SurfaceFrame;
use covray_math::DVec3;
use covray_math::sym::Sym2;

/// Largest magnitude any uv-space entry may take (pbrt-v4 clamps differentials to ±1e8).
pub const UV_MAX: f64 = 1e8;

/// The uv-space covariance of footprint `fp` (in `f`'s tangent basis) on a surface whose
/// parameterization has derivatives `dpdu`, `dpdv` (world space). Degenerate mappings give a
/// zero covariance (a point lookup), never NaN.
pub fn uv_covariance(fp: &Sym2, f: &SurfaceFrame, dpdu: DVec3, dpdv: DVec3) -> Sym2 {
    let g = uv_jacobian(f, dpdu, dpdv);
    let o = fp.congruence(&g);
    let c = |v: f64| if v.is_finite() { v.clamp(-UV_MAX, UV_MAX) } else { 0.0 };
    Sym2 { a: c(o.a), b: c(o.b), c: c(o.c) }
}

/// A tangent-plane offset (in `f`'s basis) as a uv offset, by the same least-squares map.
pub fn uv_offset(dp: [f64; 2], f: &SurfaceFrame, dpdu: DVec3, dpdv: DVec3) -> [f64; 2] {
    let g = uv_jacobian(f, dpdu, dpdv);
    let c = |v: f64| if v.is_finite() { v.clamp(-UV_MAX, UV_MAX) } else { 0.0 };
    [c(g[0][0] * dp[0] + g[0][1] * dp[1]), c(g[1][0] * dp[0] + g[1][1] * dp[1])]
}

/// G = (AᵀA)⁻¹Aᵀ with A = Tᵀ[∂p/∂u ∂p/∂v]: tangent-plane offsets → uv offsets (pbrt-v4's
/// least squares; a singular A gives G = 0, a point lookup).
pub fn uv_jacobian(f: &SurfaceFrame, dpdu: DVec3, dpdv: DVec3) -> [[f64; 2]; 2] {
    // A maps uv offsets to tangent-plane offsets.
    let a = [[f.t1.dot(dpdu), f.t1.dot(dpdv)], [f.t2.dot(dpdu), f.t2.dot(dpdv)]];
    // Least-squares inverse (AᵀA)⁻¹Aᵀ, which is A⁻¹ when A is invertible.
    let ata = [
        [a[0][0] * a[0][0] + a[1][0] * a[1][0], a[0][0] * a[0][1] + a[1][0] * a[1][1]],
        [a[0][0] * a[0][1] + a[1][0] * a[1][1], a[0][1] * a[0][1] + a[1][1] * a[1][1]],
    ];
    let det = ata[0][0] * ata[1][1] - ata[0][1] * ata[1][0];
    let inv_det = if det.is_finite() && det.abs() > 1e-300 { 1.0 / det } else { 0.0 };
    let inv_ata = [[ata[1][1] * inv_det, -ata[0][1] * inv_det], [-ata[1][0] * inv_det, ata[0][0] * inv_det]];
    // G = (AᵀA)⁻¹ Aᵀ (2×2).
    let mut g = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            g[i][j] = inv_ata[i][0] * a[j][0] + inv_ata[i][1] * a[j][1];
        }
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> SurfaceFrame {
        SurfaceFrame { t1: DVec3::X, t2: DVec3::Y, n: DVec3::Z }
    }

    #[test]
    fn scaled_and_rotated_parameterizations() {
        // u runs along x at 2 units per uv unit, v along y at 0.5: a footprint of variance 4 in
        // x and 0.25 in y is unit variance in uv.
        let fp = Sym2 { a: 4.0, b: 0.0, c: 0.25 };
        let uv = uv_covariance(&fp, &frame(), DVec3::new(2.0, 0.0, 0.0), DVec3::new(0.0, 0.5, 0.0));
        assert!((uv.a - 1.0).abs() < 1e-12 && uv.b.abs() < 1e-12 && (uv.c - 1.0).abs() < 1e-12);
        // Swapped axes swap the variances.
        let uv = uv_covariance(&fp, &frame(), DVec3::new(0.0, 1.0, 0.0), DVec3::new(1.0, 0.0, 0.0));
        assert!((uv.a - 0.25).abs() < 1e-12 && (uv.c - 4.0).abs() < 1e-12);
        // A sheared parameterization preserves the quadratic form: pᵀ S_F⁻¹ p = uvᵀ S_uv⁻¹ uv.
        let (dpdu, dpdv) = (DVec3::new(1.0, 0.3, 0.0), DVec3::new(-0.2, 0.8, 0.0));
        let fp = Sym2 { a: 0.7, b: 0.2, c: 0.4 };
        let uv = uv_covariance(&fp, &frame(), dpdu, dpdv);
        let q = |s: &Sym2, x: f64, y: f64| {
            let d = s.det();
            (s.c * x * x - 2.0 * s.b * x * y + s.a * y * y) / d
        };
        for (du, dv) in [(0.3, 0.1), (-1.0, 0.5), (0.0, 1.0)] {
            let p = dpdu * du + dpdv * dv;
            assert!((q(&fp, p.x, p.y) - q(&uv, du, dv)).abs() < 1e-9);
        }
    }

    #[test]
    fn degenerate_parameterization_gives_a_point_lookup() {
        let fp = Sym2 { a: 1.0, b: 0.0, c: 1.0 };
        let uv = uv_covariance(&fp, &frame(), DVec3::ZERO, DVec3::ZERO);
        assert_eq!((uv.a, uv.b, uv.c), (0.0, 0.0, 0.0));
        let uv = uv_covariance(&fp, &frame(), DVec3::new(f64::NAN, 0.0, 0.0), DVec3::Y);
        assert!(uv.a.is_finite() && uv.b.is_finite() && uv.c.is_finite());
    }
}
