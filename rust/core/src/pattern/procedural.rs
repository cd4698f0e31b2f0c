//! Gradient and Wave textures as Cycles defines them (`svm_gradient`, `svm_wave`; Blender
//! manual, "Gradient Texture Node", "Wave Texture Node"), filtered over the footprint.
//!
//! Gradient: the linear and diagonal types are clamps of a linear function of the coordinate,
//! in closed form; quadratic and easing, one-dimensional quadrature split at their kinks; the
//! radial and spherical types, the unscented transform over the coordinate.
//!
//! Wave: the phase n (a linear function of the coordinate for bands, a distance for rings,
//! through the unscented transform) is carried as a Gaussian, the distortion's fBm adding its
//! filtered mean and its variance below the footprint; the profile is then averaged over that
//! Gaussian analytically: sin with its e^(−σ²/2) damping, the saw as the Math node's fraction
//! and the triangle as its ping-pong (both averaged over whole periods once the footprint
//! spans many, [`super::math::filtered`]). Fine bands fade to their mean, ½, as a texture
//! should, instead of aliasing.

use super::math::{self, MathOp};
use super::noise::{Fbm, Moments, NoiseFootprint};
use super::unscented::unscented;
use super::{Reg, gauss};

/// Blender's Gradient Texture types (the order of `covray_scene::graph::GRADIENT_TYPES`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Gradient {
    /// x.
    Linear,
    /// max(x, 0)².
    Quadratic,
    /// Smoothstep of x.
    Easing,
    /// (x + y) / 2.
    Diagonal,
    /// 1 − |p|.
    Spherical,
    /// (1 − |p|)².
    QuadraticSphere,
    /// The angle around z.
    Radial,
}

impl Gradient {
    /// The type at position `i` of the names table.
    pub fn from_index(i: usize) -> Gradient {
        use Gradient::*;
        [Linear, Quadratic, Easing, Diagonal, Spherical, QuadraticSphere, Radial]
            .get(i)
            .copied()
            .unwrap_or(Linear)
    }

    /// The texture at `p` (clamped to [0, 1], as the node's output).
    pub fn eval(self, p: [f32; 3]) -> f32 {
        let [x, y, z] = p;
        let f = match self {
            Gradient::Linear => x,
            Gradient::Quadratic => {
                let r = x.max(0.0);
                r * r
            }
            Gradient::Easing => {
                let r = x.clamp(0.0, 1.0);
                let t = r * r;
                3.0 * t - 2.0 * t * r
            }
            Gradient::Diagonal => (x + y) * 0.5,
            Gradient::Radial => y.atan2(x) / std::f32::consts::TAU + 0.5,
            Gradient::Spherical | Gradient::QuadraticSphere => {
                // Cycles biases the radius so that a unit vector gives exactly zero.
                let r = (0.999_999 - (x * x + y * y + z * z).sqrt()).max(0.0);
                if self == Gradient::Spherical { r } else { r * r }
            }
        };
        f.clamp(0.0, 1.0)
    }

    /// The texture over the Gaussian of the coordinate register `p`.
    pub fn filtered(self, p: &Reg) -> Moments {
        match self {
            Gradient::Linear => math::clamp(p.component(0), 0.0, 1.0),
            Gradient::Diagonal => math::clamp(p.dot([0.5, 0.5, 0.0]), 0.0, 1.0),
            Gradient::Quadratic | Gradient::Easing => {
                let x = p.component(0);
                if x.var <= 0.0 {
                    return Moments { mean: self.eval(p.m), var: 0.0 };
                }
                let f = |v: f32| self.eval([v, 0.0, 0.0]);
                // Both kink at 0 and reach 1 at x = 1.
                math::moments(gauss::expect(f, x.mean, x.var.sqrt(), &[0.0, 1.0]))
            }
            _ => unscented([p.m], [&p.c], |q| [self.eval(q[0])])[0],
        }
    }
}

/// Wave Texture settings (the node's choices).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Wave {
    /// True for rings, false for bands.
    pub rings: bool,
    /// Bands: x, y, z, diagonal; rings: x, y, z, spherical (0 to 3).
    pub direction: u8,
    /// 0 sine, 1 saw, 2 triangle.
    pub profile: u8,
}

/// The Wave inputs after the coordinate: scale, distortion, detail, detail scale, detail
/// roughness and phase.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WaveInputs {
    /// Coordinate scale.
    pub scale: f32,
    /// Distortion amount.
    pub distortion: f32,
    /// fBm detail of the distortion.
    pub detail: f32,
    /// fBm scale of the distortion.
    pub detail_scale: f32,
    /// fBm roughness of the distortion.
    pub detail_roughness: f32,
    /// Phase offset.
    pub phase: f32,
}

impl Wave {
    /// The distortion's fBm: 3D, lacunarity 2, normalized (Cycles' `noise_fbm` call).
    fn fbm(inp: &WaveInputs) -> Fbm {
        Fbm { dims: 3, detail: inp.detail, roughness: inp.detail_roughness, lacunarity: 2.0, normalize: true }
    }

    /// The phase before the profile at the scaled, biased point `p`, without distortion.
    fn phase(self, p: [f32; 3]) -> f32 {
        if !self.rings {
            return match self.direction {
                0 => p[0] * 20.0,
                1 => p[1] * 20.0,
                2 => p[2] * 20.0,
                _ => (p[0] + p[1] + p[2]) * 10.0,
            };
        }
        let mut r = p;
        if self.direction < 3 {
            r[self.direction as usize] = 0.0;
        }
        (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt() * 20.0
    }

    /// The profile at phase `n`.
    fn profile_at(self, n: f32) -> f32 {
        match self.profile {
            0 => 0.5 + 0.5 * (n - std::f32::consts::FRAC_PI_2).sin(),
            1 => {
                let x = n / std::f32::consts::TAU;
                x - x.floor()
            }
            _ => {
                let x = n / std::f32::consts::TAU;
                (x - (x + 0.5).floor()).abs() * 2.0
            }
        }
    }

    /// The texture at the coordinate `v`.
    pub fn eval(self, v: [f32; 3], inp: &WaveInputs) -> f32 {
        let p = v.map(|x| (x * inp.scale + 0.000_001) * 0.999_999);
        let mut n = self.phase(p) + inp.phase;
        if inp.distortion != 0.0 {
            let q = p.map(|x| x * inp.detail_scale);
            let f = Self::fbm(inp).eval([q[0], q[1], q[2], 0.0], &NoiseFootprint::POINT).mean;
            n += inp.distortion * (f * 2.0 - 1.0);
        }
        self.profile_at(n)
    }

    /// The texture over the Gaussian of the coordinate register `v`.
    pub fn filtered(self, v: &Reg, inp: &WaveInputs) -> Moments {
        let k = inp.scale * 0.999_999;
        let p = v.affine([[k, 0.0, 0.0], [0.0, k, 0.0], [0.0, 0.0, k]], [0.000_001 * 0.999_999; 3]);
        let mut n = if self.rings {
            unscented([p.m], [&p.c], |q| [self.phase(q[0])])[0]
        } else {
            let w = match self.direction {
                0 => [20.0, 0.0, 0.0],
                1 => [0.0, 20.0, 0.0],
                2 => [0.0, 0.0, 20.0],
                _ => [10.0; 3],
            };
            p.dot(w)
        };
        n.mean += inp.phase;
        if inp.distortion != 0.0 {
            let ds = inp.detail_scale;
            let q = p.m.map(|x| x * ds);
            let fp = NoiseFootprint::from_sym3(&p.c, ds);
            let f = Self::fbm(inp).eval([q[0], q[1], q[2], 0.0], &fp);
            let d = inp.distortion;
            n.mean += d * (2.0 * f.mean - 1.0);
            n.var += 4.0 * d * d * f.var;
        }
        if n.var <= 0.0 {
            return Moments { mean: self.profile_at(n.mean), var: 0.0 };
        }
        let tau = std::f32::consts::TAU;
        let none = Moments { mean: 0.0, var: 0.0 };
        match self.profile {
            0 => {
                let s = Moments { mean: n.mean - std::f32::consts::FRAC_PI_2, var: n.var };
                let v = math::filtered(MathOp::Sine, s, none, none);
                Moments { mean: 0.5 + 0.5 * v.mean, var: 0.25 * v.var }
            }
            1 => math::filtered(
                MathOp::Fraction,
                Moments { mean: n.mean / tau, var: n.var / (tau * tau) },
                none,
                none,
            ),
            _ => {
                let x = Moments { mean: n.mean / tau, var: n.var / (tau * tau) };
                let half = Moments { mean: 0.5, var: 0.0 };
                let v = math::filtered(MathOp::PingPong, x, half, none);
                Moments { mean: 2.0 * v.mean, var: 4.0 * v.var }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute_force(wave: Wave, v: &Reg, inp: &WaveInputs) -> f64 {
        // A grid average over the footprint's one axis (x): an independent quadrature.
        let n = 20001;
        let s = v.c[0].sqrt() as f64;
        let (mut w, mut e) = (0.0f64, 0.0f64);
        for k in 0..n {
            let z = -7.0 + 14.0 * k as f64 / (n - 1) as f64;
            let g = (-0.5 * z * z).exp();
            let p = [(v.m[0] as f64 + s * z) as f32, v.m[1], v.m[2]];
            w += g;
            e += g * wave.eval(p, inp) as f64;
        }
        e / w
    }

    #[test]
    fn filtered_bands_match_the_footprint_average_and_fade_to_the_mean() {
        let inp = WaveInputs {
            scale: 1.0,
            distortion: 0.0,
            detail: 2.0,
            detail_scale: 1.0,
            detail_roughness: 0.5,
            phase: 0.3,
        };
        for profile in 0..3 {
            let wave = Wave { rings: false, direction: 0, profile };
            for sigma in [0.01f32, 0.05, 0.2] {
                let v = Reg { m: [0.37, 0.1, 0.0], c: [sigma * sigma, 0.0, 0.0, 0.0, 0.0, 0.0], rho: 0.0 };
                let got = wave.filtered(&v, &inp).mean as f64;
                let want = brute_force(wave, &v, &inp);
                assert!((got - want).abs() < 2e-3, "profile {profile} sigma {sigma}: {got} vs {want}");
            }
            // Hundreds of bands under the footprint: the mean of the profile, ½.
            let v = Reg { m: [0.37, 0.1, 0.0], c: [25.0, 0.0, 0.0, 0.0, 0.0, 0.0], rho: 0.0 };
            let got = wave.filtered(&v, &inp).mean;
            assert!((got - 0.5).abs() < 2e-3, "profile {profile}: {got}");
        }
    }

    #[test]
    fn gradients_are_clamped_and_spheres_vanish_on_the_unit_sphere() {
        assert_eq!(Gradient::Linear.eval([1.7, 0.0, 0.0]), 1.0);
        assert_eq!(Gradient::Spherical.eval([0.0, 1.0, 0.0]), 0.0);
        assert!((Gradient::Radial.eval([0.0, 1.0, 0.0]) - 0.75).abs() < 1e-6);
        // A linear gradient over a footprint straddling 0: E[clamp(X, 0, 1)].
        let p = Reg { m: [0.0, 0.0, 0.0], c: [0.01, 0.0, 0.0, 0.0, 0.0, 0.0], rho: 0.0 };
        let m = Gradient::Linear.filtered(&p).mean;
        assert!((m - 0.1 * 0.398_942_3).abs() < 1e-4, "{m}");
    }
}
