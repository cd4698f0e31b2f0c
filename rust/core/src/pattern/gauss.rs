//! Expectations of nonlinear functions of a Gaussian: how a pattern node applied to a
//! filtered value (mean m, variance s²) returns the footprint's average of its output rather
//! than its output at the average (Heitz, Nowrouzezahrai, Poulin, Neyret, "Filtering Color
//! Mapped Textures and Surfaces", I3D 2013: the value under the footprint is treated as
//! Gaussian and the map convolved with it).
//!
//! [`expect`] integrates f against N(m, s²): by 10-point Gauss–Hermite quadrature when f is
//! smooth over m ± 6s, and by 4-point Gauss–Legendre on pieces split at the caller's
//! breakpoints (where f jumps or kinks) and every 1.5 s otherwise. Piecewise-linear maps (a
//! Color Ramp in linear or constant mode) have the closed form [`expect_linear_piece`].

/// 1/√(2π).
const INV_SQRT_2PI: f64 = 0.398_942_280_401_432_7;

/// The standard normal density.
#[inline]
pub fn pdf(x: f64) -> f64 {
    INV_SQRT_2PI * (-0.5 * x * x).exp()
}

/// The standard normal distribution function Φ, from erf (Abramowitz & Stegun 7.1.26,
/// absolute error below 1.5e-7).
#[inline]
pub fn cdf(x: f64) -> f64 {
    let z = x.abs() * std::f64::consts::FRAC_1_SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * z);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736 + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let erf = 1.0 - poly * (-z * z).exp();
    if x >= 0.0 { 0.5 * (1.0 + erf) } else { 0.5 * (1.0 - erf) }
}

/// Gauss–Hermite nodes and weights for the weight e^{−x²/2} (10 points, the non-negative
/// half; weights normalized to sum to 1 over all 10).
const HERMITE: [(f64, f64); 5] = [
    (0.484_935_707_515_497_6, 3.446_423_349_320_19e-1),
    (1.465_989_094_391_158, 1.354_837_029_802_677e-1),
    (2.484_325_841_638_954, 1.911_158_050_077_027e-2),
    (3.581_823_483_551_927, 7.580_709_343_122_17e-4),
    (4.859_462_828_332_312, 4.310_652_630_718_311e-6),
];

/// 4-point Gauss–Legendre on [−1, 1].
const LEGENDRE: [(f64, f64); 2] =
    [(0.339_981_043_584_856_3, 0.652_145_154_862_546_1), (0.861_136_311_594_052_6, 0.347_854_845_137_453_8)];

/// Half-width of the integrated range, in standard deviations.
const RANGE: f32 = 6.0;

/// E[f(X)] and E[f(X)²] for X ~ N(`m`, `s`²). `breaks` lists where f jumps or kinks (any
/// order; those outside m ± 6s are ignored). `s` <= 0 gives (f(m), f(m)²).
pub fn expect(f: impl Fn(f32) -> f32, m: f32, s: f32, breaks: &[f32]) -> (f32, f32) {
    if !(s > 0.0) || !s.is_finite() {
        let v = f(m);
        return (v, v * v);
    }
    let (lo, hi) = (m - RANGE * s, m + RANGE * s);
    let mut inside: smallvec_lite::Breaks = smallvec_lite::Breaks::new();
    for &b in breaks {
        if b > lo && b < hi {
            inside.push(b);
        }
    }
    let (mut e1, mut e2) = (0.0f64, 0.0f64);
    if inside.is_empty() {
        for &(x, w) in &HERMITE {
            for x in [x, -x] {
                let v = f(m + s * x as f32) as f64;
                e1 += w * v;
                e2 += w * v * v;
            }
        }
        return (e1 as f32, e2 as f32);
    }
    inside.sort();
    let mut total = 0.0f64;
    let mut a = lo;
    for b in inside.iter().copied().chain([hi]) {
        let pieces = (((b - a) / (1.5 * s)).ceil() as usize).max(1);
        let step = (b - a) / pieces as f32;
        for k in 0..pieces {
            let (p0, p1) = (a + step * k as f32, a + step * (k + 1) as f32);
            let (c, h) = (0.5 * (p0 + p1) as f64, 0.5 * (p1 - p0) as f64);
            for &(x, w) in &LEGENDRE {
                for x in [c - h * x, c + h * x] {
                    let wt = w * h * pdf((x - m as f64) / s as f64);
                    let v = f(x as f32) as f64;
                    total += wt;
                    e1 += wt * v;
                    e2 += wt * v * v;
                }
            }
        }
        a = b;
    }
    if total > 0.0 { ((e1 / total) as f32, (e2 / total) as f32) } else { (f(m), f(m) * f(m)) }
}

/// ∫ₗʳ (a + b x) N(x; m, s²) dx and ∫ₗʳ (a + b x)² N(x; m, s²) dx (either bound may be
/// infinite): the closed form a linear piece of a ramp contributes to E[f] and E[f²].
pub fn expect_linear_piece(a: f64, b: f64, l: f64, r: f64, m: f64, s: f64) -> (f64, f64) {
    let (al, be) = ((l - m) / s, (r - m) / s);
    let (cl, cr) = (
        if al.is_finite() {
            cdf(al)
        } else if al > 0.0 {
            1.0
        } else {
            0.0
        },
        if be.is_finite() {
            cdf(be)
        } else if be > 0.0 {
            1.0
        } else {
            0.0
        },
    );
    let (pl, pr) = (if al.is_finite() { pdf(al) } else { 0.0 }, if be.is_finite() { pdf(be) } else { 0.0 });
    let (xl, xr) = (if al.is_finite() { al * pl } else { 0.0 }, if be.is_finite() { be * pr } else { 0.0 });
    // Moments of the standard normal Z on [α, β]: ∫1 = ΔΦ, ∫z = −Δφ, ∫z² = ΔΦ − Δ(zφ).
    let z0 = cr - cl;
    let z1 = pl - pr;
    let z2 = z0 - (xr - xl);
    // a + b x = (a + b m) + b s z.
    let (c0, c1) = (a + b * m, b * s);
    (c0 * z0 + c1 * z1, c0 * c0 * z0 + 2.0 * c0 * c1 * z1 + c1 * c1 * z2)
}

/// A fixed-capacity list of breakpoints (no allocation per lookup).
mod smallvec_lite {
    /// Most breakpoints kept; further ones are dropped (the pieces still cover the range).
    const CAP: usize = 40;

    pub struct Breaks {
        v: [f32; CAP],
        n: usize,
    }

    impl Breaks {
        pub fn new() -> Breaks {
            Breaks { v: [0.0; CAP], n: 0 }
        }
        pub fn push(&mut self, x: f32) {
            if self.n < CAP {
                self.v[self.n] = x;
                self.n += 1;
            }
        }
        pub fn is_empty(&self) -> bool {
            self.n == 0
        }
        pub fn sort(&mut self) {
            self.v[..self.n].sort_by(f32::total_cmp);
        }
        pub fn iter(&self) -> std::slice::Iter<'_, f32> {
            self.v[..self.n].iter()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cdf_matches_known_values() {
        for (x, want) in [(0.0, 0.5), (1.0, 0.841_344_746), (-1.96, 0.024_997_895), (3.0, 0.998_650_102)] {
            assert!((cdf(x) - want).abs() < 2e-7, "{x}: {} vs {want}", cdf(x));
        }
    }

    #[test]
    fn smooth_and_piecewise_expectations_match_closed_forms() {
        // E[X²] = m² + s², E[sin X] = sin m · e^{−s²/2}.
        let (e, _) = expect(|x| x * x, 0.7, 0.3, &[]);
        assert!((e - (0.49 + 0.09)).abs() < 1e-5, "{e}");
        let (e, e2) = expect(f32::sin, 0.4, 0.5, &[]);
        assert!((e - 0.4f32.sin() * (-0.125f32).exp()).abs() < 1e-4, "{e}");
        let want2 = 0.5 * (1.0 - (0.8f32).cos() * (-0.5f32).exp());
        assert!((e2 - want2).abs() < 1e-4, "{e2} {want2}");
        // A step at 0.2: E = Φ((m − 0.2)/s).
        let (e, e2) = expect(|x| if x > 0.2 { 1.0 } else { 0.0 }, 0.5, 0.25, &[0.2]);
        let want = cdf(1.2) as f32;
        assert!((e - want).abs() < 1e-4 && (e2 - want).abs() < 1e-4, "{e} {want}");
        // fract over many periods: mean ½, second moment ⅓.
        let breaks: Vec<f32> = (-20..=20).map(|k| k as f32).collect();
        let (e, e2) = expect(|x| x - x.floor(), 0.3, 2.0, &breaks);
        assert!((e - 0.5).abs() < 2e-3 && (e2 - 1.0 / 3.0).abs() < 2e-3, "{e} {e2}");
    }

    #[test]
    fn linear_pieces_sum_to_the_moments_of_a_clamped_ramp() {
        // clamp(x, 0, 1) as three pieces, against quadrature with the kinks as breakpoints.
        let (m, s) = (0.3, 0.4);
        let pieces = [
            expect_linear_piece(0.0, 0.0, f64::NEG_INFINITY, 0.0, m, s),
            expect_linear_piece(0.0, 1.0, 0.0, 1.0, m, s),
            expect_linear_piece(1.0, 0.0, 1.0, f64::INFINITY, m, s),
        ];
        let (e, e2) = pieces.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
        let (q, q2) = expect(|x| x.clamp(0.0, 1.0), m as f32, s as f32, &[0.0, 1.0]);
        assert!((e as f32 - q).abs() < 1e-5 && (e2 as f32 - q2).abs() < 1e-5, "{e} {q} {e2} {q2}");
    }
}
