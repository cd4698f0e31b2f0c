//! RGB Curves as Cycles renders them: Blender bakes the node's curves (the combined curve
//! applied before each channel's) into a table of evenly spaced samples over the curves' x
//! range, and the kernel interpolates it linearly, extending the end samples as constants or,
//! with extrapolation on, as the lines through the last two samples (Cycles'
//! `svm_node_rgb_curves` and `rgb_ramp_lookup`). The export writes that table; covray looks it
//! up the same way.
//!
//! Over a footprint each channel's output, (1 − fac) x + fac · curve(x), is piecewise linear in
//! that channel's input, so its mean and variance over the channel's Gaussian are closed
//! forms summed over the pieces the Gaussian reaches (Heitz et al. 2013, as a Color Ramp).

use super::gauss::expect_linear_piece;
use super::noise::Moments;

/// A baked curve table.
#[derive(Clone, Debug, PartialEq)]
pub struct CurveTable {
    /// The x of the first sample.
    pub lo: f32,
    /// The x of the last sample (> `lo`).
    pub hi: f32,
    /// Extend the ends linearly (else as constants).
    pub extrapolate: bool,
    /// Samples per channel, at least two.
    pub samples: Vec<[f32; 3]>,
}

impl CurveTable {
    /// Channel `c` of the table at `x`.
    pub fn lookup(&self, c: usize, x: f32) -> f32 {
        let t = &self.samples;
        let n = t.len();
        let f = (x - self.lo) / (self.hi - self.lo);
        if self.extrapolate && !(0.0..=1.0).contains(&f) {
            let (t0, t1, d) =
                if f < 0.0 { (t[0][c], t[1][c], -f) } else { (t[n - 1][c], t[n - 2][c], f - 1.0) };
            return t0 + (t0 - t1) * d * (n - 1) as f32;
        }
        let f = f.clamp(0.0, 1.0) * (n - 1) as f32;
        let i = (f as usize).min(n - 1);
        let w = f - i as f32;
        if w > 0.0 && i + 1 < n { (1.0 - w) * t[i][c] + w * t[i + 1][c] } else { t[i][c] }
    }

    /// The node at a point: each channel through its curve, mixed with the input by `fac`.
    pub fn eval(&self, fac: f32, color: [f32; 3]) -> [f32; 3] {
        std::array::from_fn(|c| (1.0 - fac) * color[c] + fac * self.lookup(c, color[c]))
    }

    /// Channel `c` over X ~ N(mean, var): the closed form over the linear pieces of
    /// (1 − fac) x + fac · curve(x) within 8 standard deviations (the tails' linear or constant
    /// extensions included).
    pub fn filtered(&self, c: usize, fac: f32, x: Moments) -> Moments {
        if x.var <= 0.0 {
            return Moments { mean: (1.0 - fac) * x.mean + fac * self.lookup(c, x.mean), var: 0.0 };
        }
        let (m, s) = (x.mean as f64, (x.var as f64).sqrt());
        let t = &self.samples;
        let n = t.len();
        let (lo, hi) = (self.lo as f64, self.hi as f64);
        let dx = (hi - lo) / (n - 1) as f64;
        let (k, fac) = (1.0 - fac as f64, fac as f64);
        let (mut e, mut e2) = (0.0f64, 0.0f64);
        let mut add = |a: f64, b: f64, l: f64, r: f64| {
            // The piece a + b x of the curve, mixed: fac a + (k + fac b) x.
            let (p, q) = expect_linear_piece(fac * a, k + fac * b, l, r, m, s);
            e += p;
            e2 += q;
        };
        let slope = |i: usize| (t[i + 1][c] - t[i][c]) as f64 / dx;
        // Below the table: a constant, or the first segment's line.
        let b0 = if self.extrapolate { slope(0) } else { 0.0 };
        add(t[0][c] as f64 - b0 * lo, b0, f64::NEG_INFINITY, lo);
        let (from, to) = (m - 8.0 * s, m + 8.0 * s);
        let first = (((from - lo) / dx).floor().max(0.0) as usize).min(n - 1);
        let last = (((to - lo) / dx).ceil().max(0.0) as usize).min(n - 1);
        for i in first..last {
            let x0 = lo + i as f64 * dx;
            let b = slope(i);
            add(t[i][c] as f64 - b * x0, b, x0, x0 + dx);
        }
        let bn = if self.extrapolate { slope(n - 2) } else { 0.0 };
        add(t[n - 1][c] as f64 - bn * hi, bn, hi, f64::INFINITY);
        Moments { mean: e as f32, var: (e2 - e * e).max(0.0) as f32 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(extrapolate: bool) -> CurveTable {
        let samples = (0..257)
            .map(|i| {
                let x = i as f32 / 256.0;
                [x * x, x.sqrt(), 1.0 - x]
            })
            .collect();
        CurveTable { lo: 0.0, hi: 1.0, extrapolate, samples }
    }

    #[test]
    fn lookups_interpolate_and_extend() {
        let t = table(false);
        assert!((t.lookup(0, 0.5) - 0.25).abs() < 1e-5);
        assert_eq!(t.lookup(2, -3.0), 1.0);
        let t = table(true);
        // 1 − x extended as a line.
        assert!((t.lookup(2, -0.5) - 1.5).abs() < 1e-4 && (t.lookup(2, 2.0) + 1.0).abs() < 1e-4);
    }

    #[test]
    fn filtered_matches_brute_force() {
        for extrapolate in [false, true] {
            let t = table(extrapolate);
            for (m, s) in [(0.5f32, 0.1f32), (0.02, 0.3), (0.9, 0.4)] {
                for c in 0..3 {
                    let got = t.filtered(c, 0.7, Moments { mean: m, var: s * s });
                    let n = 40001;
                    let (mut w, mut e, mut e2) = (0.0f64, 0.0f64, 0.0f64);
                    for k in 0..n {
                        let z = -8.0 + 16.0 * k as f64 / (n - 1) as f64;
                        let g = (-0.5 * z * z).exp();
                        let v = t.eval(0.7, [(m as f64 + s as f64 * z) as f32; 3])[c] as f64;
                        w += g;
                        e += g * v;
                        e2 += g * v * v;
                    }
                    let (e, var) = (e / w, e2 / w - (e / w) * (e / w));
                    assert!((got.mean as f64 - e).abs() < 1e-4, "{extrapolate} {m} {s} {c}: {got:?} {e}");
                    assert!((got.var as f64 - var).abs() < 1e-4, "{extrapolate} {m} {s} {c}: {got:?} {var}");
                }
            }
        }
    }
}
