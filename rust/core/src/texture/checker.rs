//! The procedural checkerboard, prefiltered in closed form.
//!
//! With q(x) = +1 on even cells and −1 on odd ones, the board is
//! f(u, v) = (c₀ + c₁)/2 + (c₀ − c₁)/2 · q(u) q(v). A box filter of half-width w averages q to
//! (Q(x + w) − Q(x − w)) / 2w, where Q, the integral of q, is the triangle wave of period 2. The
//! footprint Gaussian (texture/footprint.rs) is replaced by the box of equal variance per axis,
//! w = √3 σ, and the product of the two axis averages is taken (exact for an axis-aligned box;
//! the footprint's u–v correlation is dropped, as pbrt-v3's closed-form checkerboard does).

use super::footprint::TexCtx;
use covray_math::{Rgb, Vec2};

/// Half-widths below this (in checker cells) are point lookups.
const W_MIN: f64 = 1e-4;

/// ∫₀ˣ q: the triangle wave 0 → 1 → 0 over each period of 2.
#[inline]
fn tri(x: f64) -> f64 {
    // x mod 2 by floor (rem_euclid is a libm fmod call, a few percent of a checker render);
    // the clamp keeps the rounding of huge x inside [0, 2].
    let r = (x - 2.0 * (0.5 * x).floor()).clamp(0.0, 2.0);
    if r < 1.0 { r } else { 2.0 - r }
}

/// q(x) averaged over [x − w, x + w].
#[inline]
fn q_box(x: f64, w: f64) -> f64 {
    if w < W_MIN {
        if (x.floor() as i64) & 1 == 0 { 1.0 } else { -1.0 }
    } else {
        (tri(x + w) - tri(x - w)) / (2.0 * w)
    }
}

/// The board with cell colours `c0` (the cell at uv (0, 0)) and `c1`, `checks` cells per uv
/// unit, averaged over the footprint of `ctx`.
#[inline]
pub fn eval(c0: Rgb, c1: Rgb, checks: Vec2, ctx: &TexCtx) -> Rgb {
    let (u, v) = ((ctx.uv.x * checks.x) as f64, (ctx.uv.y * checks.y) as f64);
    let cov = ctx.cov;
    let (kx, ky) = (checks.x as f64, checks.y as f64);
    let wu = 3f64.sqrt() * (cov.uu.max(0.0) * kx * kx).sqrt();
    let wv = 3f64.sqrt() * (cov.vv.max(0.0) * ky * ky).sqrt();
    let q = (q_box(u, wu) * q_box(v, wv)) as f32;
    (c0 + c1) * 0.5 + (c0 - c1) * (0.5 * q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::UvCovariance;

    fn board(uv: Vec2, var: f64) -> f32 {
        let ctx = TexCtx::with_covariance(uv, UvCovariance { uu: var, uv: 0.0, vv: var });
        eval(Rgb::ONE, Rgb::ZERO, Vec2::splat(1.0), &ctx).x
    }

    #[test]
    fn point_lookups_are_the_board() {
        assert_eq!(board(Vec2::new(0.2, 0.3), 0.0), 1.0);
        assert_eq!(board(Vec2::new(1.2, 0.3), 0.0), 0.0);
        assert_eq!(board(Vec2::new(-0.2, 0.3), 0.0), 0.0);
        assert_eq!(board(Vec2::new(-0.2, -0.3), 0.0), 1.0);
    }

    #[test]
    fn box_average_matches_brute_force_and_wide_footprints_go_grey() {
        // Brute-force average of the board over the same separable box.
        for &(u, v, var) in &[(0.3f32, 0.7f32, 0.01f64), (0.95, 0.1, 0.05), (2.5, -1.25, 0.2)] {
            let w = 3f64.sqrt() * var.sqrt();
            let n = 400;
            let mut acc = 0.0;
            for i in 0..n {
                for j in 0..n {
                    let x = u as f64 + w * (2.0 * (i as f64 + 0.5) / n as f64 - 1.0);
                    let y = v as f64 + w * (2.0 * (j as f64 + 0.5) / n as f64 - 1.0);
                    let odd = (x.floor() as i64 + y.floor() as i64) & 1 == 1;
                    acc += if odd { 0.0 } else { 1.0 };
                }
            }
            let brute = acc / (n * n) as f64;
            let got = board(Vec2::new(u, v), var) as f64;
            assert!((got - brute).abs() < 5e-3, "({u},{v}) σ²={var}: {got} vs {brute}");
        }
        // A footprint of many cells averages to the mean colour.
        assert!((board(Vec2::new(0.37, 0.81), 100.0) - 0.5).abs() < 0.02);
    }
}
