//! Special functions for p-values, implemented from their textbook definitions:
//! ln Γ by the Stirling series after upward recurrence (Abramowitz & Stegun 6.1.40, 6.1.15),
//! and the regularized incomplete gamma functions P(a, x), Q(a, x) by the power series
//! (A&S 6.5.29) for x < a + 1 and the Legendre continued fraction (A&S 6.5.31), evaluated with
//! the modified Lentz method (Lentz 1976; Thompson & Barnett 1986), otherwise.

/// ln Γ(x) for x > 0.
pub fn ln_gamma(x: f64) -> f64 {
    assert!(x > 0.0, "ln_gamma needs x > 0, got {x}");
    // Γ(x) = Γ(x + n) / (x (x+1) … (x+n−1)): shift until the asymptotic series is accurate.
    let mut x = x;
    let mut shift = 0.0;
    while x < 15.0 {
        shift -= x.ln();
        x += 1.0;
    }
    let inv = 1.0 / x;
    let inv2 = inv * inv;
    let series = inv
        * (1.0 / 12.0 - inv2 * (1.0 / 360.0 - inv2 * (1.0 / 1260.0 - inv2 * (1.0 / 1680.0 - inv2 / 1188.0))));
    (x - 0.5) * x.ln() - x + 0.5 * (2.0 * std::f64::consts::PI).ln() + series + shift
}

/// Regularized upper incomplete gamma Q(a, x) = Γ(a, x) / Γ(a), for a > 0, x ≥ 0.
pub fn gamma_q(a: f64, x: f64) -> f64 {
    assert!(a > 0.0 && x >= 0.0, "gamma_q({a}, {x})");
    if x == 0.0 {
        return 1.0;
    }
    let log_prefix = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        // P(a, x) = x^a e^−x / Γ(a+1) · Σ_n x^n / ((a+1)…(a+n)).
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..10_000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (1.0 - sum * log_prefix.exp()).clamp(0.0, 1.0)
    } else {
        // Q(a, x) = x^a e^−x / Γ(a) · 1/(x+1−a − 1(1−a)/(x+3−a − 2(2−a)/(x+5−a − …))).
        const TINY: f64 = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / TINY;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < TINY {
                d = TINY;
            }
            c = b + an / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (h * log_prefix.exp()).clamp(0.0, 1.0)
    }
}

/// Upper tail probability of the χ² distribution with `dof` degrees of freedom.
pub fn chi2_sf(statistic: f64, dof: f64) -> f64 {
    if statistic.is_nan() {
        return 0.0; // a broken statistic must never pass
    }
    if !(statistic > 0.0) {
        return 1.0;
    }
    gamma_q(0.5 * dof, 0.5 * statistic)
}

/// Per-test significance that keeps the family-wise error rate at `alpha` over `tests`
/// independent tests (Šidák 1967): 1 − (1 − α)^(1/n).
pub fn sidak(alpha: f64, tests: usize) -> f64 {
    1.0 - (1.0 - alpha).powf(1.0 / tests.max(1) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_gamma_matches_factorials() {
        let mut fact = 1.0f64;
        for n in 1..30 {
            assert!((ln_gamma(n as f64) - fact.ln()).abs() < 1e-10 * fact.ln().max(1.0), "{n}");
            fact *= n as f64;
        }
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-12);
    }

    #[test]
    fn chi2_tail_matches_tables() {
        // Q(1, x) = e^−x; χ² with 2 dof has survival e^(−x/2).
        for x in [0.1f64, 1.0, 3.0, 10.0, 40.0] {
            assert!((gamma_q(1.0, x) - (-x).exp()).abs() < 1e-12);
        }
        // Critical values at 5% (NIST/SEMATECH e-Handbook, Table 1.3.6.7.4).
        for (x, dof) in [(3.841, 1.0), (18.307, 10.0), (124.342, 100.0), (43.773, 30.0)] {
            let p = chi2_sf(x, dof);
            assert!((p - 0.05).abs() < 2e-4, "χ²({dof}) at {x}: {p}");
        }
        // Large dof: the median of χ²(k) is ≈ k (1 − 2/(9k))³.
        let k = 800.0f64;
        let median = k * (1.0 - 2.0 / (9.0 * k)).powi(3);
        assert!((chi2_sf(median, k) - 0.5).abs() < 1e-3);
        assert_eq!(chi2_sf(f64::NAN, 10.0), 0.0);
        assert!((sidak(0.01, 1) - 0.01).abs() < 1e-15 && sidak(0.01, 50) < 0.01 / 49.0);
    }
}
