//! Colour Ramp and Mix: Blender's definitions (manual, "Color Ramp Node", "Mix Node"; the
//! blend modes of `ramp_blend`), and the ramp's expectation over a Gaussian-distributed factor
//! (Heitz et al. 2013).

use super::gauss::{expect, expect_linear_piece};
use super::noise::Moments;

/// How a ramp interpolates between stops.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RampMode {
    /// Linear between stops.
    Linear,
    /// Each stop's colour up to the next stop.
    Constant,
    /// Smoothstep between stops, 3t² − 2t³.
    Ease,
}

/// A colour ramp: stops `[position, r, g, b, a]` sorted by position (at least one).
#[derive(Clone, Debug, PartialEq)]
pub struct Ramp {
    /// Interpolation.
    pub mode: RampMode,
    /// Sorted stops.
    pub stops: Vec<[f32; 5]>,
}

impl Ramp {
    /// RGBA at factor `t` (clamped to the first and last stop outside them).
    pub fn eval(&self, t: f32) -> [f32; 4] {
        let s = &self.stops;
        let rgba = |k: usize| [s[k][1], s[k][2], s[k][3], s[k][4]];
        if t <= s[0][0] || s.len() == 1 {
            return rgba(0);
        }
        let last = s.len() - 1;
        if t >= s[last][0] {
            return rgba(last);
        }
        let i = s.partition_point(|x| x[0] <= t).saturating_sub(1).min(last - 1);
        if self.mode == RampMode::Constant {
            return rgba(i);
        }
        let span = s[i + 1][0] - s[i][0];
        let mut f = if span > 0.0 { (t - s[i][0]) / span } else { 0.0 };
        if self.mode == RampMode::Ease {
            f = f * f * (3.0 - 2.0 * f);
        }
        let (a, b) = (rgba(i), rgba(i + 1));
        std::array::from_fn(|c| (1.0 - f) * a[c] + f * b[c])
    }

    /// E[ramp(T)] and Var per channel for T ~ N(mean, var): closed form for linear and
    /// constant ramps (a sum over linear pieces), quadrature split at the stops for ease.
    pub fn filtered(&self, t: Moments) -> [Moments; 4] {
        if t.var <= 0.0 {
            let v = self.eval(t.mean);
            return v.map(|x| Moments { mean: x, var: 0.0 });
        }
        if self.mode == RampMode::Ease {
            let breaks: Vec<f32> = self.stops.iter().map(|s| s[0]).collect();
            let s = t.var.sqrt();
            return std::array::from_fn(|c| {
                let (e, e2) = expect(|x| self.eval(x)[c], t.mean, s, &breaks);
                Moments { mean: e, var: (e2 - e * e).max(0.0) }
            });
        }
        let (m, s) = (t.mean as f64, (t.var as f64).sqrt());
        let st = &self.stops;
        let mut acc = [(0.0f64, 0.0f64); 4];
        let mut add = |c: usize, a: f64, b: f64, l: f64, r: f64| {
            let (e, e2) = expect_linear_piece(a, b, l, r, m, s);
            acc[c].0 += e;
            acc[c].1 += e2;
        };
        for c in 0..4 {
            let k = c + 1;
            add(c, st[0][k] as f64, 0.0, f64::NEG_INFINITY, st[0][0] as f64);
            for i in 0..st.len() - 1 {
                let (l, r) = (st[i][0] as f64, st[i + 1][0] as f64);
                if r <= l {
                    continue;
                }
                let (y0, y1) = (st[i][k] as f64, st[i + 1][k] as f64);
                if self.mode == RampMode::Constant {
                    add(c, y0, 0.0, l, r);
                } else {
                    let b = (y1 - y0) / (r - l);
                    add(c, y0 - b * l, b, l, r);
                }
            }
            let last = st.len() - 1;
            add(c, st[last][k] as f64, 0.0, st[last][0] as f64, f64::INFINITY);
        }
        acc.map(|(e, e2)| Moments { mean: e as f32, var: (e2 - e * e).max(0.0) as f32 })
    }
}

named_enum! {
    /// A Mix node blend mode (the order of `covray_scene::graph::BLEND_MODES`).
    Blend in covray_scene::graph::BLEND_MODES {
        Mix, Darken, Multiply, Burn, Lighten, Screen, Dodge, Add, Overlay, SoftLight, LinearLight,
        Difference, Exclusion, Subtract, Divide, Hue, Saturation, Color, Value,
    }
}

impl Blend {
    /// True for the modes that are linear in the factor and in each colour (their output
    /// mean is the blend of the means exactly).
    pub fn is_linear(self) -> bool {
        matches!(self, Blend::Mix | Blend::Add | Blend::Subtract | Blend::LinearLight)
    }
}

pub(super) fn rgb_to_hsv(c: [f32; 3]) -> [f32; 3] {
    let max = c[0].max(c[1]).max(c[2]);
    let min = c[0].min(c[1]).min(c[2]);
    let d = max - min;
    let s = if max != 0.0 { d / max } else { 0.0 };
    if s == 0.0 || d == 0.0 {
        return [0.0, 0.0, max];
    }
    let (r, g, b) = ((max - c[0]) / d, (max - c[1]) / d, (max - c[2]) / d);
    let mut h = if c[0] == max {
        b - g
    } else if c[1] == max {
        2.0 + r - b
    } else {
        4.0 + g - r
    };
    h /= 6.0;
    if h < 0.0 {
        h += 1.0;
    }
    [h, s, max]
}

pub(super) fn hsv_to_rgb(hsv: [f32; 3]) -> [f32; 3] {
    let [h, s, v] = hsv;
    if s == 0.0 {
        return [v; 3];
    }
    let h = if h == 1.0 { 0.0 } else { h } * 6.0;
    let i = h.floor();
    let f = h - i;
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - s * f), v * (1.0 - s * (1.0 - f)));
    match i as i32 {
        0 => [v, t, p],
        1 => [q, v, p],
        2 => [p, v, t],
        3 => [p, q, v],
        4 => [t, p, v],
        _ => [v, p, q],
    }
}

fn lerp3(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    std::array::from_fn(|k| (1.0 - t) * a[k] + t * b[k])
}

/// Blends `b` over `a` with factor `t` (already clamped if the node clamps it).
pub fn blend(mode: Blend, t: f32, a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    use Blend::*;
    let tm = 1.0 - t;
    let per = |f: &dyn Fn(f32, f32) -> f32| -> [f32; 3] { std::array::from_fn(|k| f(a[k], b[k])) };
    match mode {
        Mix => lerp3(a, b, t),
        Add => per(&|x, y| x + t * y),
        Multiply => per(&|x, y| x * (tm + t * y)),
        Screen => per(&|x, y| 1.0 - (tm + t * (1.0 - y)) * (1.0 - x)),
        Overlay => per(&|x, y| {
            if x < 0.5 { x * (tm + 2.0 * t * y) } else { 1.0 - (tm + 2.0 * t * (1.0 - y)) * (1.0 - x) }
        }),
        Subtract => per(&|x, y| x - t * y),
        Divide => per(&|x, y| if y != 0.0 { tm * x + t * x / y } else { x }),
        Difference => per(&|x, y| tm * x + t * (x - y).abs()),
        Exclusion => per(&|x, y| (tm * x + t * (x + y - 2.0 * x * y)).max(0.0)),
        Darken => per(&|x, y| tm * x + t * x.min(y)),
        Lighten => per(&|x, y| tm * x + t * x.max(y)),
        Dodge => per(&|x, y| {
            if x == 0.0 {
                return x;
            }
            let d = 1.0 - t * y;
            if d <= 0.0 { 1.0 } else { (x / d).min(1.0) }
        }),
        Burn => per(&|x, y| {
            let d = tm + t * y;
            if d <= 0.0 { 0.0 } else { (1.0 - (1.0 - x) / d).clamp(0.0, 1.0) }
        }),
        SoftLight => per(&|x, y| {
            let scr = 1.0 - (1.0 - y) * (1.0 - x);
            tm * x + t * ((1.0 - x) * y * x + x * scr)
        }),
        LinearLight => per(&|x, y| x + t * (2.0 * y - 1.0)),
        Hue | Saturation | Value | Color => {
            let ha = rgb_to_hsv(a);
            let hb = rgb_to_hsv(b);
            let out = match mode {
                Hue if hb[1] != 0.0 => hsv_to_rgb([hb[0], ha[1], ha[2]]),
                Saturation if ha[1] != 0.0 => hsv_to_rgb([ha[0], (1.0 - t) * ha[1] + t * hb[1], ha[2]]),
                Value => hsv_to_rgb([ha[0], ha[1], (1.0 - t) * ha[2] + t * hb[2]]),
                Color if hb[1] != 0.0 => {
                    let mut c = hsv_to_rgb([hb[0], hb[1], ha[2]]);
                    c = lerp3(a, c, t);
                    return c;
                }
                _ => return a,
            };
            if matches!(mode, Saturation | Value) { out } else { lerp3(a, out, t) }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(mode: RampMode) -> Ramp {
        Ramp {
            mode,
            stops: vec![[0.3, 0.0, 0.0, 0.0, 1.0], [0.5, 1.0, 0.5, 0.0, 1.0], [0.8, 0.2, 0.2, 1.0, 0.5]],
        }
    }

    #[test]
    fn ramp_points() {
        let r = ramp(RampMode::Linear);
        assert_eq!(r.eval(0.1), [0.0, 0.0, 0.0, 1.0]);
        assert_eq!(r.eval(0.9), [0.2, 0.2, 1.0, 0.5]);
        let v = r.eval(0.4);
        assert!((v[0] - 0.5).abs() < 1e-6 && (v[1] - 0.25).abs() < 1e-6);
        assert_eq!(ramp(RampMode::Constant).eval(0.6), [1.0, 0.5, 0.0, 1.0]);
        let e = ramp(RampMode::Ease).eval(0.35)[0];
        assert!((e - 0.15625).abs() < 1e-6, "{e}"); // f = 0.25: 3/16 − 2/64
    }

    #[test]
    fn a_filtered_ramp_is_the_ramp_convolved_with_the_gaussian() {
        for mode in [RampMode::Linear, RampMode::Constant, RampMode::Ease] {
            let r = ramp(mode);
            for (m, v) in [(0.45, 0.01), (0.3, 0.04), (0.9, 0.0025), (0.5, 1e-6)] {
                let got = r.filtered(Moments { mean: m, var: v });
                // Brute force on a fine grid.
                let (n, s) = (40001, (v as f64).sqrt());
                let mut acc = [(0.0f64, 0.0f64); 4];
                let mut wsum = 0.0;
                for k in 0..n {
                    let z = -8.0 + 16.0 * k as f64 / (n - 1) as f64;
                    let w = (-0.5 * z * z).exp();
                    let c = r.eval((m as f64 + s * z) as f32);
                    for ch in 0..4 {
                        acc[ch].0 += w * c[ch] as f64;
                        acc[ch].1 += w * (c[ch] as f64).powi(2);
                    }
                    wsum += w;
                }
                for ch in 0..4 {
                    let e = acc[ch].0 / wsum;
                    let var = acc[ch].1 / wsum - e * e;
                    assert!(
                        (got[ch].mean as f64 - e).abs() < 2e-4 && (got[ch].var as f64 - var).abs() < 2e-4,
                        "{mode:?} m={m} v={v} ch={ch}: {:?} vs ({e}, {var})",
                        got[ch]
                    );
                }
            }
        }
    }

    #[test]
    fn blends_at_their_ends() {
        let (a, b) = ([0.2, 0.4, 0.6], [0.5, 0.5, 0.5]);
        for mode in covray_scene::graph::BLEND_MODES {
            let m = Blend::from_name(mode).unwrap();
            let zero = blend(m, 0.0, a, b);
            for k in 0..3 {
                assert!((zero[k] - a[k]).abs() < 1e-6, "{mode}: factor 0 keeps a: {zero:?}");
            }
        }
        assert_eq!(blend(Blend::Multiply, 1.0, a, b), [0.1, 0.2, 0.3]);
        let s = blend(Blend::Screen, 1.0, a, b);
        assert!((s[0] - 0.6).abs() < 1e-6);
    }
}
