//! Colour converters: Gamma, Bright/Contrast, Hue/Saturation/Value and the HSV and HSL modes
//! of Separate and Combine Color, as Cycles defines them (`svm_math_gamma_color`,
//! `svm_brightness_contrast`, `svm_node_hsv`, `rgb_to_hsl`/`hsl_to_rgb` of Cycles' colour
//! utilities; Blender manual, "Gamma Node", "Bright/Contrast Node", "Hue/Saturation/Value
//! Node", "Separate Color Node"), and their expectations over a Gaussian input: per channel in
//! closed form or by quadrature where the channels stay apart (gamma, bright/contrast), by the
//! unscented transform where the channels mix (a hue shift, a colour-space change).

use super::color::{hsv_to_rgb, rgb_to_hsv};
use super::gauss::expect;
use super::math::{at_least, moments};
use super::noise::Moments;
use super::unscented::unscented;
use super::{Reg, Sym3};

/// Gamma of one channel: x^γ for x > 0, x otherwise (γ = 0 gives 1).
#[inline]
pub fn gamma(x: f32, g: f32) -> f32 {
    if g == 0.0 {
        1.0
    } else if x > 0.0 {
        x.powf(g)
    } else {
        x
    }
}

/// [`gamma`] of X ~ N(mean, var), by quadrature split at the kink at 0.
pub fn gamma_filtered(x: Moments, g: f32) -> Moments {
    if g == 0.0 || x.var <= 0.0 {
        return Moments { mean: gamma(x.mean, g), var: 0.0 };
    }
    let r = moments(expect(|v| gamma(v, g), x.mean, x.var.sqrt(), &[0.0]));
    if r.mean.is_finite() && r.var.is_finite() { r } else { Moments { mean: gamma(x.mean, g), var: 0.0 } }
}

/// Bright/Contrast of a colour register: max(a x + b, 0) per channel, a = 1 + contrast,
/// b = bright − contrast / 2; in closed form over each channel's Gaussian.
pub fn bright_contrast(x: &Reg, bright: f32, contrast: f32) -> Reg {
    let (a, b) = (1.0 + contrast, bright - 0.5 * contrast);
    Reg::from_components(std::array::from_fn(|k| {
        let c = x.component(k);
        at_least(Moments { mean: a * c.mean + b, var: a * a * c.var }, 0.0)
    }))
}

/// Hue/Saturation/Value at a point: the hue turned by `hue` − ½, the saturation scaled and
/// clamped to [0, 1], the value scaled, mixed with the input by `fac`, negatives clamped.
pub fn hue_saturation(c: [f32; 3], hue: f32, sat: f32, val: f32, fac: f32) -> [f32; 3] {
    let mut hsv = rgb_to_hsv(c);
    let h = hsv[0] + hue + 0.5;
    hsv[0] = h - h.floor();
    hsv[1] = (hsv[1] * sat).clamp(0.0, 1.0);
    hsv[2] *= val;
    let rgb = hsv_to_rgb(hsv);
    std::array::from_fn(|k| (fac * rgb[k] + (1.0 - fac) * c[k]).max(0.0))
}

/// Blender's RGB to HSL (hue in [0, 1); lightness at most 1).
pub fn rgb_to_hsl(c: [f32; 3]) -> [f32; 3] {
    let [r, g, b] = c;
    let (cmax, cmin) = (r.max(g).max(b), r.min(g).min(b));
    let l = ((cmax + cmin) / 2.0).min(1.0);
    if cmax == cmin {
        return [0.0, 0.0, l];
    }
    let d = cmax - cmin;
    let s = if l > 0.5 { d / (2.0 - cmax - cmin) } else { d / (cmax + cmin) };
    let h = if cmax == r {
        (g - b) / d + if g < b { 6.0 } else { 0.0 }
    } else if cmax == g {
        (b - r) / d + 2.0
    } else {
        (r - g) / d + 4.0
    };
    [h / 6.0, s, l]
}

/// Blender's HSL to RGB.
pub fn hsl_to_rgb(hsl: [f32; 3]) -> [f32; 3] {
    let [h, s, l] = hsl;
    let n = [
        ((h * 6.0 - 3.0).abs() - 1.0).clamp(0.0, 1.0),
        (2.0 - (h * 6.0 - 2.0).abs()).clamp(0.0, 1.0),
        (2.0 - (h * 6.0 - 4.0).abs()).clamp(0.0, 1.0),
    ];
    let chroma = (1.0 - (2.0 * l - 1.0).abs()) * s;
    n.map(|x| (x - 0.5) * chroma + l)
}

/// A colour-model change of a 3-wide register.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ColorModel {
    /// RGB to HSV (Separate Color, HSV).
    ToHsv,
    /// RGB to HSL.
    ToHsl,
    /// HSV to RGB (Combine Color, HSV).
    FromHsv,
    /// HSL to RGB.
    FromHsl,
}

impl ColorModel {
    /// The conversion at a point.
    pub fn apply(self, c: [f32; 3]) -> [f32; 3] {
        match self {
            ColorModel::ToHsv => rgb_to_hsv(c),
            ColorModel::ToHsl => rgb_to_hsl(c),
            ColorModel::FromHsv => hsv_to_rgb(c),
            ColorModel::FromHsl => hsl_to_rgb(c),
        }
    }
}

/// A function of one colour register over its Gaussian (the unscented transform), as three
/// independent channels.
pub fn over_color(x: &Reg, f: impl Fn([f32; 3]) -> [f32; 3]) -> Reg {
    let c: &Sym3 = &x.c;
    Reg::from_components(unscented([x.m], [c], |p| f(p[0])))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hsl_and_hsv_round_trip() {
        for c in [[0.8, 0.2, 0.1], [0.1, 0.9, 0.4], [0.3, 0.3, 0.7], [0.5, 0.5, 0.5], [0.9, 0.7, 0.95]] {
            let back = hsl_to_rgb(rgb_to_hsl(c));
            assert!(c.iter().zip(back).all(|(a, b)| (a - b).abs() < 1e-5), "{c:?} {back:?}");
        }
        // Pure red: hue 0, saturation 1, lightness ½.
        assert_eq!(rgb_to_hsl([1.0, 0.0, 0.0]), [0.0, 1.0, 0.5]);
        // A hue turn of ½ (the node's neutral setting) leaves the colour as it is.
        let c = [0.6, 0.3, 0.2];
        let same = hue_saturation(c, 0.5, 1.0, 1.0, 1.0);
        assert!(c.iter().zip(same).all(|(a, b)| (a - b).abs() < 1e-6), "{same:?}");
    }

    #[test]
    fn filtered_gamma_and_contrast_match_brute_force() {
        let x = Moments { mean: 0.3, var: 0.04 };
        let n = 20001;
        let (mut w, mut e) = (0.0f64, 0.0f64);
        for k in 0..n {
            let z = -8.0 + 16.0 * k as f64 / (n - 1) as f64;
            let p = (-0.5 * z * z).exp();
            w += p;
            e += p * gamma((0.3 + 0.2 * z) as f32, 2.2) as f64;
        }
        let got = gamma_filtered(x, 2.2);
        assert!((got.mean as f64 - e / w).abs() < 1e-4, "{got:?} {}", e / w);
        // Bright/contrast with a channel far below zero: all of it clamped.
        let r = Reg::from_components([Moments { mean: -5.0, var: 0.01 }, x, x]);
        let out = bright_contrast(&r, 0.1, 0.5);
        assert!(out.m[0].abs() < 1e-6 && out.c[0] < 1e-9, "{out:?}");
        // E[max(Y, 0)] = m Φ(m/s) + s φ(m/s) for Y ~ N(m, s²), here m = s = 0.3.
        let want = 0.3 * 0.841_344_7 + 0.3 * 0.241_970_7;
        assert!((out.m[1] - want).abs() < 1e-4, "{out:?} {want}");
    }
}
