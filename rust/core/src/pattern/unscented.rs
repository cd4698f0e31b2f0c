//! The unscented transform (Julier and Uhlmann, "A New Extension of the Kalman Filter to
//! Nonlinear Systems", 1997): the mean and variance of a nonlinear function of Gaussian
//! inputs from its values at a few sigma points, ±√(n + κ) along each column of the inputs'
//! square-root factor and the centre. The pattern nodes whose output depends on several
//! components at once (a length, a colour-space conversion, a hue shift) use it where there is
//! no closed form and no one-dimensional quadrature ([`super::gauss::expect`]).
//!
//! With n non-zero axes, κ = 3 − n for n <= 3 (the choice that matches the Gaussian's fourth
//! moment along each axis: a one-axis input is then the 3-point Gauss–Hermite rule), and κ = 0
//! beyond, where a negative centre weight could make the variance negative.

use super::Sym3;
use super::noise::Moments;

/// Most sigma axes: three per input, four inputs.
const MAX_AXES: usize = 12;

/// Square-root factor columns of a covariance (Cholesky with pivots clamped at zero, so a
/// footprint of rank 2 has two), in f64: the non-zero columns and how many.
pub fn sqrt_axes64(c: &Sym3) -> ([[f64; 3]; 3], usize) {
    let [a, b, cc, d, e, f] = c.map(|x| x as f64);
    let tr = a + d + f;
    let mut out = [[0.0f64; 3]; 3];
    if !(tr > 0.0) || !tr.is_finite() {
        return (out, 0);
    }
    let eps = 1e-12 * tr;
    let l00 = a.max(0.0).sqrt();
    let (l10, l20) = if l00 * l00 > eps { (b / l00, cc / l00) } else { (0.0, 0.0) };
    let l11 = (d - l10 * l10).max(0.0).sqrt();
    let l21 = if l11 * l11 > eps { (e - l20 * l10) / l11 } else { 0.0 };
    let l22 = (f - l20 * l20 - l21 * l21).max(0.0).sqrt();
    let mut n = 0;
    for col in [[l00, l10, l20], [0.0, l11, l21], [0.0, 0.0, l22]] {
        let n2 = col[0] * col[0] + col[1] * col[1] + col[2] * col[2];
        if n2 > eps && n2.is_finite() {
            out[n] = col;
            n += 1;
        }
    }
    (out, n)
}

/// [`sqrt_axes64`] in f32.
pub fn sqrt_axes(c: &Sym3) -> ([[f32; 3]; 3], usize) {
    let (cols, n) = sqrt_axes64(c);
    (cols.map(|col| col.map(|x| x as f32)), n)
}

/// The sigma points' spread along each axis and the weight of each of the 2n taps for `n`
/// axes (κ = 3 − n up to three axes, 0 beyond); the centre takes the rest, 1 − 2n · weight.
pub fn sigma_weights(n: usize) -> (f32, f32) {
    if n <= 3 { (3f32.sqrt(), 1.0 / 6.0) } else { ((n as f32).sqrt(), 0.5 / n as f32) }
}

/// E and Var of each of `f`'s K outputs over N independent 3-component Gaussian inputs (means
/// `m`, covariances `c`). Constant inputs (zero covariance) add no sigma points; with none
/// varying it is `f` at the means. A non-finite value at a sigma point falls back to the
/// centre's value with no variance.
pub fn unscented<const N: usize, const K: usize>(
    m: [[f32; 3]; N],
    c: [&Sym3; N],
    f: impl Fn(&[[f32; 3]; N]) -> [f32; K],
) -> [Moments; K] {
    let centre = f(&m);
    let point = || centre.map(|x| Moments { mean: x, var: 0.0 });
    let mut axes = [(0usize, [0.0f32; 3]); MAX_AXES];
    let mut n = 0;
    for (i, ci) in c.iter().enumerate() {
        let (cols, k) = sqrt_axes(ci);
        for col in &cols[..k] {
            if n < MAX_AXES {
                axes[n] = (i, *col);
                n += 1;
            }
        }
    }
    if n == 0 {
        return point();
    }
    let (spread, w_tap) = sigma_weights(n);
    let w_centre = 1.0 - 2.0 * n as f32 * w_tap;
    let mut e1 = centre.map(|x| w_centre as f64 * x as f64);
    let mut e2 = centre.map(|x| w_centre as f64 * (x as f64) * (x as f64));
    for &(i, dir) in &axes[..n] {
        for sign in [-1.0f32, 1.0] {
            let mut at = m;
            for k in 0..3 {
                at[i][k] += sign * spread * dir[k];
            }
            let v = f(&at);
            if !v.iter().all(|x| x.is_finite()) {
                return point();
            }
            for k in 0..K {
                e1[k] += w_tap as f64 * v[k] as f64;
                e2[k] += w_tap as f64 * (v[k] as f64) * (v[k] as f64);
            }
        }
    }
    std::array::from_fn(|k| Moments { mean: e1[k] as f32, var: (e2[k] - e1[k] * e1[k]).max(0.0) as f32 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_functions_are_exact_and_quadratics_match_their_moments() {
        // x + 2y over independent N(1, 0.04) and N(-1, 0.09) along one input: exact.
        let c = [0.04, 0.0, 0.0, 0.09, 0.0, 0.0];
        let [r] = unscented([[1.0, -1.0, 0.0]], [&c], |p| [p[0][0] + 2.0 * p[0][1]]);
        assert!((r.mean + 1.0).abs() < 1e-6 && (r.var - (0.04 + 4.0 * 0.09)).abs() < 1e-6, "{r:?}");
        // x² of N(0.5, 0.25): E = 0.5, Var = 2 s⁴ + 4 m² s² = 0.375 (exact for a quadratic).
        let c = [0.25, 0.0, 0.0, 0.0, 0.0, 0.0];
        let [r] = unscented([[0.5, 0.0, 0.0]], [&c], |p| [p[0][0] * p[0][0]]);
        assert!((r.mean - 0.5).abs() < 1e-6 && (r.var - 0.375).abs() < 1e-5, "{r:?}");
        // A correlated, rank-1 footprint: x − y of a covariance along (1, 1) has no variance.
        let c = [0.1, 0.1, 0.0, 0.1, 0.0, 0.0];
        assert_eq!(sqrt_axes(&c).1, 1);
        let [r] = unscented([[0.3, 0.2, 0.0]], [&c], |p| [p[0][0] - p[0][1]]);
        assert!((r.mean - 0.1).abs() < 1e-6 && r.var < 1e-9, "{r:?}");
    }

    #[test]
    fn several_inputs_and_points_outside_the_domain() {
        // a · b over two independent inputs: E = a·b at the means, Var = Σ ... (first order
        // plus the product of variances, which the transform recovers for bilinear terms).
        let (ca, cb) = ([0.01, 0.0, 0.0, 0.0, 0.0, 0.0], [0.04, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let [r] = unscented([[2.0, 0.0, 0.0], [3.0, 0.0, 0.0]], [&ca, &cb], |p| [p[0][0] * p[1][0]]);
        let var = 9.0 * 0.01 + 4.0 * 0.04;
        assert!((r.mean - 6.0).abs() < 1e-5 && (r.var - var).abs() < 0.01 * var, "{r:?}");
        // A NaN at a sigma point: the centre's value, no variance.
        let [r] = unscented([[0.01, 0.0, 0.0]], [&ca], |p| [p[0][0].sqrt()]);
        assert!(r.mean == 0.1 && r.var == 0.0, "{r:?}");
    }
}
