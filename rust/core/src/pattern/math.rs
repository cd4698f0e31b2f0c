//! The Math node's operations, as Cycles evaluates them (Blender manual, "Math Node"; the
//! guarded forms of `intern/cycles/util/math.h`: a division by zero gives 0, a logarithm or
//! root of a non-positive number gives 0, ...), and their expectation over a footprint.

use super::gauss::{expect, expect_linear_piece};
use super::noise::Moments;

named_enum! {
    /// A Math operation (the order of `covray_scene::graph::MATH_OPS`).
    MathOp in covray_scene::graph::MATH_OPS {
        Add, Subtract, Multiply, Divide, MultiplyAdd, Power, Logarithm, Sqrt, InverseSqrt, Absolute,
        Exponent, Minimum, Maximum, LessThan, GreaterThan, Sign, Compare, SmoothMin, SmoothMax,
        Round, Floor, Ceil, Truncate, Fraction, Modulo, FlooredModulo, Wrap, Snap, PingPong, Sine,
        Cosine, Tangent, Arcsine, Arccosine, Arctangent, Arctan2, Sinh, Cosh, Tanh, Radians,
        Degrees,
    }
}

#[inline]
fn safe_div(a: f32, b: f32) -> f32 {
    if b != 0.0 { a / b } else { 0.0 }
}

fn smooth_min(a: f32, b: f32, c: f32) -> f32 {
    if c != 0.0 {
        let h = (c - (a - b).abs()).max(0.0) / c;
        a.min(b) - h * h * h * c * (1.0 / 6.0)
    } else {
        a.min(b)
    }
}

/// The operation at a point.
pub fn eval(op: MathOp, a: f32, b: f32, c: f32) -> f32 {
    use MathOp::*;
    match op {
        Add => a + b,
        Subtract => a - b,
        Multiply => a * b,
        Divide => safe_div(a, b),
        MultiplyAdd => a * b + c,
        Power => {
            if a < 0.0 && b != (b as i32) as f32 {
                0.0
            } else {
                a.powf(b)
            }
        }
        Logarithm => {
            if a <= 0.0 || b <= 0.0 {
                0.0
            } else {
                safe_div(a.ln(), b.ln())
            }
        }
        Sqrt => a.max(0.0).sqrt(),
        InverseSqrt => {
            if a > 0.0 {
                1.0 / a.sqrt()
            } else {
                0.0
            }
        }
        Absolute => a.abs(),
        Exponent => a.exp(),
        Minimum => a.min(b),
        Maximum => a.max(b),
        LessThan => (a < b) as u8 as f32,
        GreaterThan => (a > b) as u8 as f32,
        Sign => {
            if a > 0.0 {
                1.0
            } else if a < 0.0 {
                -1.0
            } else {
                0.0
            }
        }
        Compare => ((a - b).abs() <= c.max(1e-5)) as u8 as f32,
        SmoothMin => smooth_min(a, b, c),
        SmoothMax => -smooth_min(-a, -b, c),
        Round => (a + 0.5).floor(),
        Floor => a.floor(),
        Ceil => a.ceil(),
        Truncate => a.trunc(),
        Fraction => a - a.floor(),
        Modulo => {
            if b != 0.0 {
                a % b
            } else {
                0.0
            }
        }
        FlooredModulo => {
            if b != 0.0 {
                a - (a / b).floor() * b
            } else {
                0.0
            }
        }
        Wrap => {
            // wrap(value a, max b, min c)
            let range = b - c;
            if range != 0.0 { a - range * ((a - c) / range).floor() } else { c }
        }
        Snap => safe_div(a, b).floor() * b,
        PingPong => {
            if b != 0.0 {
                let x = (a - b) / (b * 2.0);
                ((x - x.floor()) * b * 2.0 - b).abs()
            } else {
                0.0
            }
        }
        Sine => a.sin(),
        Cosine => a.cos(),
        Tangent => a.tan(),
        Arcsine => a.clamp(-1.0, 1.0).asin(),
        Arccosine => a.clamp(-1.0, 1.0).acos(),
        Arctangent => a.atan(),
        Arctan2 => a.atan2(b),
        Sinh => a.sinh(),
        Cosh => a.cosh(),
        Tanh => a.tanh(),
        Radians => a * (std::f32::consts::PI / 180.0),
        Degrees => a * (180.0 / std::f32::consts::PI),
    }
}

/// Most discontinuities integrated piece by piece; a footprint spanning more periods than this
/// takes the period average (within 1e-9 of the Gaussian average once σ > 1.3 periods).
const MAX_PERIODS: f32 = 36.0;

/// The period and phase of the discontinuities of a periodic operation of `a`, if any.
fn period(op: MathOp, b: f32, c: f32) -> Option<(f32, f32)> {
    use MathOp::*;
    match op {
        Round => Some((1.0, 0.5)),
        Floor | Ceil | Truncate | Fraction => Some((1.0, 0.0)),
        Modulo | FlooredModulo | Snap if b != 0.0 => Some((b.abs(), 0.0)),
        PingPong if b != 0.0 => Some((b.abs(), 0.0)),
        Wrap if b != c => Some(((b - c).abs(), c)),
        _ => None,
    }
}

/// Mean and variance of a periodic operation over many periods: its linear trend plus the
/// average of its sawtooth part.
fn period_average(op: MathOp, m: f32, v: f32, b: f32, c: f32) -> Moments {
    use MathOp::*;
    let saw = |p: f32| Moments { mean: 0.5 * p, var: p * p / 12.0 };
    match op {
        Fraction => saw(1.0),
        Floor | Truncate => Moments { mean: m - 0.5, var: v + 1.0 / 12.0 },
        Ceil => Moments { mean: m + 0.5, var: v + 1.0 / 12.0 },
        Round => Moments { mean: m, var: v + 1.0 / 12.0 },
        FlooredModulo => Moments { mean: 0.5 * b, var: b * b / 12.0 },
        Modulo => Moments { mean: 0.5 * b.abs() * m.signum(), var: b * b / 12.0 },
        Snap => Moments { mean: m - 0.5 * b, var: v + b * b / 12.0 },
        PingPong => saw(b.abs()),
        Wrap => Moments { mean: 0.5 * (b + c), var: (b - c) * (b - c) / 12.0 },
        _ => Moments { mean: eval(op, m, b, c), var: 0.0 },
    }
}

/// Where an operation of `a` (the others fixed) jumps or kinks, besides periodic ones.
fn kinks(op: MathOp, b: f32) -> ([f32; 2], usize) {
    use MathOp::*;
    match op {
        Minimum | Maximum | LessThan | GreaterThan | Compare => ([b, 0.0], 1),
        Sign | Absolute | Sqrt | InverseSqrt | Logarithm | Power => ([0.0, 0.0], 1),
        Arcsine | Arccosine => ([-1.0, 1.0], 2),
        _ => ([0.0; 2], 0),
    }
}

/// The operation's output over a footprint: inputs as (mean, variance). Linear operations are
/// exact; a nonlinear one of a single varying input is integrated against its Gaussian
/// ([`expect`], breakpoints at its jumps); several varying inputs take the first-order
/// (delta-method) spread around the mean.
pub fn filtered(op: MathOp, a: Moments, b: Moments, c: Moments) -> Moments {
    use MathOp::*;
    if a.var <= 0.0 && b.var <= 0.0 && c.var <= 0.0 {
        return Moments { mean: eval(op, a.mean, b.mean, c.mean), var: 0.0 };
    }
    let lin = |mean: f32, var: f32| Moments { mean, var };
    match op {
        Add => return lin(a.mean + b.mean, a.var + b.var),
        Subtract => return lin(a.mean - b.mean, a.var + b.var),
        Multiply => {
            return lin(a.mean * b.mean, a.var * b.var + a.mean * a.mean * b.var + b.mean * b.mean * a.var);
        }
        MultiplyAdd => {
            let p = a.var * b.var + a.mean * a.mean * b.var + b.mean * b.mean * a.var;
            return lin(a.mean * b.mean + c.mean, p + c.var);
        }
        Radians | Degrees => {
            let k = eval(op, 1.0, 0.0, 0.0);
            return lin(k * a.mean, k * k * a.var);
        }
        Sine | Cosine if b.var <= 0.0 && c.var <= 0.0 => {
            // E[sin X] = sin m e^{−s²/2}, E[sin² X] = ½(1 − cos 2m e^{−2s²}); cosine alike.
            let (s2, m) = (a.var, a.mean);
            let damp = (-0.5 * s2).exp();
            let (mean, sq) = if op == Sine {
                (m.sin() * damp, 0.5 * (1.0 - (2.0 * m).cos() * (-2.0 * s2).exp()))
            } else {
                (m.cos() * damp, 0.5 * (1.0 + (2.0 * m).cos() * (-2.0 * s2).exp()))
            };
            return lin(mean, (sq - mean * mean).max(0.0));
        }
        _ => {}
    }
    let varying = [a.var > 0.0, b.var > 0.0, c.var > 0.0];
    if varying == [true, false, false] {
        let (m, s) = (a.mean, a.var.sqrt());
        let f = |x: f32| eval(op, x, b.mean, c.mean);
        if let Some((p, phase)) = period(op, b.mean, c.mean) {
            if 12.0 * s / p > MAX_PERIODS {
                return period_average(op, m, a.var, b.mean, c.mean);
            }
            // Every jump or kink (a triangle wave's peaks included) is on phase + k p.
            let first = ((m - 6.0 * s - phase) / p).floor();
            let n = ((12.0 * s / p).ceil() as usize + 2).min(40);
            let mut breaks = [0.0f32; 40];
            for (k, x) in breaks.iter_mut().enumerate().take(n) {
                *x = phase + (first + k as f32) * p;
            }
            return moments(expect(f, m, s, &breaks[..n]));
        }
        let (k, n) = kinks(op, b.mean);
        return moments(expect(f, m, s, &k[..n]));
    }
    // Several varying inputs: mean at the means, spread to first order.
    let at = [a.mean, b.mean, c.mean];
    let var = [a.var, b.var, c.var];
    let mean = eval(op, at[0], at[1], at[2]);
    let mut spread = 0.0f32;
    for i in 0..3 {
        if var[i] > 0.0 {
            let h = var[i].sqrt().max(1e-6);
            let (mut lo, mut hi) = (at, at);
            lo[i] -= h;
            hi[i] += h;
            let d = 0.5 * (eval(op, hi[0], hi[1], hi[2]) - eval(op, lo[0], lo[1], lo[2]));
            spread += d * d;
        }
    }
    Moments { mean, var: spread }
}

/// E and Var from the first two moments.
pub fn moments((e, e2): (f32, f32)) -> Moments {
    Moments { mean: e, var: (e2 - e * e).max(0.0) }
}

/// clamp(X, lo, hi) of X ~ N(mean, var): closed form from three linear pieces.
pub fn clamp(x: Moments, lo: f32, hi: f32) -> Moments {
    if x.var <= 0.0 {
        return Moments { mean: x.mean.clamp(lo, hi.max(lo)), var: 0.0 };
    }
    let (m, s) = (x.mean as f64, (x.var as f64).sqrt());
    let (l, h) = (lo as f64, (hi as f64).max(lo as f64));
    let parts = [
        expect_linear_piece(l, 0.0, f64::NEG_INFINITY, l, m, s),
        expect_linear_piece(0.0, 1.0, l, h, m, s),
        expect_linear_piece(h, 0.0, h, f64::INFINITY, m, s),
    ];
    let (e, e2) = parts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    Moments { mean: e as f32, var: (e2 - e * e).max(0.0) as f32 }
}

/// max(X, lo) of X ~ N(mean, var): closed form from two linear pieces.
pub fn at_least(x: Moments, lo: f32) -> Moments {
    if x.var <= 0.0 {
        return Moments { mean: x.mean.max(lo), var: 0.0 };
    }
    let (m, s, l) = (x.mean as f64, (x.var as f64).sqrt(), lo as f64);
    let below = expect_linear_piece(l, 0.0, f64::NEG_INFINITY, l, m, s);
    let above = expect_linear_piece(0.0, 1.0, l, f64::INFINITY, m, s);
    let (e, e2) = (below.0 + above.0, below.1 + above.1);
    Moments { mean: e as f32, var: (e2 - e * e).max(0.0) as f32 }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mc(op: MathOp, a: Moments, b: f32, c: f32) -> Moments {
        // Brute force over a fine grid of the Gaussian (an independent quadrature).
        let n = 20001;
        let (mut w, mut e, mut e2) = (0.0f64, 0.0f64, 0.0f64);
        let s = a.var.sqrt() as f64;
        for k in 0..n {
            let z = -8.0 + 16.0 * k as f64 / (n - 1) as f64;
            let p = (-0.5 * z * z).exp();
            let v = eval(op, (a.mean as f64 + s * z) as f32, b, c) as f64;
            w += p;
            e += p * v;
            e2 += p * v * v;
        }
        let (e, e2) = (e / w, e2 / w);
        Moments { mean: e as f32, var: (e2 - e * e) as f32 }
    }

    #[test]
    fn every_operation_by_name() {
        assert_eq!(MathOp::ALL.len(), covray_scene::graph::MATH_OPS.len());
        for (i, name) in covray_scene::graph::MATH_OPS.iter().enumerate() {
            assert_eq!(MathOp::from_name(name), Some(MathOp::ALL[i]), "{name}");
        }
        assert_eq!(MathOp::from_name("nope"), None);
    }

    #[test]
    fn guarded_forms() {
        use MathOp::*;
        assert_eq!(eval(Divide, 1.0, 0.0, 0.0), 0.0);
        assert_eq!(eval(Power, -2.0, 0.5, 0.0), 0.0);
        assert_eq!(eval(Power, -2.0, 3.0, 0.0), -8.0);
        assert_eq!(eval(Logarithm, -1.0, 2.0, 0.0), 0.0);
        assert_eq!(eval(Sqrt, -4.0, 0.0, 0.0), 0.0);
        assert_eq!(eval(Wrap, 1.25, 1.0, 0.0), 0.25);
        assert_eq!(eval(PingPong, 1.5, 1.0, 0.0), 0.5);
        assert_eq!(eval(Snap, 1.7, 0.5, 0.0), 1.5);
        assert_eq!(eval(FlooredModulo, -0.25, 1.0, 0.0), 0.75);
        assert_eq!(eval(Modulo, -0.25, 1.0, 0.0), -0.25);
        assert_eq!(eval(Compare, 0.5, 0.5 + 1e-6, 0.0), 1.0);
    }

    #[test]
    fn filtered_operations_match_brute_force_gaussian_averages() {
        use MathOp::*;
        let cases = [
            (Floor, 0.3, 0.04, 0.0),
            (Fraction, 2.2, 0.09, 0.0),
            (Round, -1.4, 0.25, 0.0),
            (GreaterThan, 0.4, 0.01, 0.5),
            (PingPong, 0.7, 0.2, 0.5),
            (Power, 0.6, 0.02, 2.2),
            (Sqrt, 0.05, 0.01, 0.0),
            (Maximum, 0.2, 0.05, 0.3),
            (Sine, 1.0, 0.5, 0.0),
            (Tanh, 0.3, 0.7, 0.0),
            (Wrap, 0.9, 0.1, 1.0),
            (Snap, 0.9, 0.1, 0.25),
        ];
        for (op, m, v, b) in cases {
            let a = Moments { mean: m, var: v };
            let z = Moments { mean: b, var: 0.0 };
            let got = filtered(op, a, z, Moments { mean: 0.0, var: 0.0 });
            let want = mc(op, a, b, 0.0);
            assert!(
                (got.mean - want.mean).abs() < 2e-3 && (got.var - want.var).abs() < 3e-3,
                "{op:?}: {got:?} vs {want:?}"
            );
        }
    }

    #[test]
    fn a_clamp_of_a_gaussian_keeps_the_mean_inside_the_range() {
        let m = clamp(Moments { mean: 1.0, var: 0.25 }, 0.0, 1.0);
        // Half the mass is clamped to 1, the other half lies below: the mean is below 1.
        assert!(m.mean < 0.85 && m.mean > 0.75, "{m:?}");
        // clamp(x, 0, 1) = min(max(x, 0), 1); brute force over the Gaussian.
        let (mut w, mut e, mut e2) = (0.0f64, 0.0f64, 0.0f64);
        for k in 0..20001 {
            let z = -8.0 + 16.0 * k as f64 / 20000.0;
            let p = (-0.5 * z * z).exp();
            let v = (1.0 + 0.5 * z).clamp(0.0, 1.0);
            (w, e, e2) = (w + p, e + p * v, e2 + p * v * v);
        }
        let (e, var) = (e / w, e2 / w - (e / w) * (e / w));
        assert!((m.mean as f64 - e).abs() < 1e-4 && (m.var as f64 - var).abs() < 1e-4, "{m:?} {e} {var}");
    }
}
