//! Blender's Perlin noise and fBm, bit-compatible in structure with Cycles' Noise Texture so
//! that a material renders the same pattern in both, and its prefiltered form.
//!
//! The algorithm, as documented for Cycles (`intern/cycles/kernel/svm/noise.h`,
//! `fractal_noise.h`, `noisetex.h`; Blender manual, "Noise Texture Node"):
//! - the lattice hash is Bob Jenkins' lookup3 (public domain): initial value 0xdeadbeef +
//!   (n << 2) + 13 for n keys, the `mix` and `final` rounds;
//! - Perlin gradient noise with the quintic fade t³(t(6t − 15) + 10) and the gradient sets
//!   of Ken Perlin's improved noise (1D: ±(1 + h&7) x; 2D: h&7; 3D: h&15; 4D: h&31), scaled
//!   by 0.25, 0.6616, 0.9820 and 0.8344 for 1D–4D, the input wrapped every 100000 units;
//! - fBm: octaves 0..=floor(detail) at frequency lacunarityⁱ and amplitude roughnessⁱ, a
//!   fractional detail blending in one more octave, and "normalize" mapping the sum to
//!   0.5 · sum / Σamp + 0.5;
//! - distortion offsets the point by `distortion` times noise sampled at fixed offsets, and the
//!   colour's second and third channels are fBm at the next two offsets (100 + 100 · hash).
//!
//! Prefiltering (docs/pattern_graph.md): an octave whose lattice is fine against the
//! footprint (in lattice units: the noise-space covariance times lacunarity²ⁱ) is attenuated
//! by w ([`NoiseFootprint::weight`]), the regression of the Gaussian-filtered octave on the
//! octave itself, measured by Monte Carlo, and the variance inside the footprint,
//! (1 − w₂) aᵢ² Var(noise) with w₂ the share of the variance the average keeps
//! ([`NoiseFootprint::kept_variance`]), is returned with the mean, so that a Color Ramp or a Bump further
//! down sees the detail the footprint averaged away.

/// lookup3's rotate.
#[inline(always)]
fn rot(x: u32, k: u32) -> u32 {
    x.rotate_left(k)
}

#[inline(always)]
fn final_mix(mut a: u32, mut b: u32, mut c: u32) -> u32 {
    c ^= b;
    c = c.wrapping_sub(rot(b, 14));
    a ^= c;
    a = a.wrapping_sub(rot(c, 11));
    b ^= a;
    b = b.wrapping_sub(rot(a, 25));
    c ^= b;
    c = c.wrapping_sub(rot(b, 16));
    a ^= c;
    a = a.wrapping_sub(rot(c, 4));
    b ^= a;
    b = b.wrapping_sub(rot(a, 14));
    c ^= b;
    c.wrapping_sub(rot(b, 24))
}

const fn seed(n: u32) -> u32 {
    0xdead_beefu32.wrapping_add(n << 2).wrapping_add(13)
}

/// lookup3 hash of one key.
#[inline]
pub fn hash1(kx: u32) -> u32 {
    let s = seed(1);
    final_mix(s.wrapping_add(kx), s, s)
}

/// lookup3 hash of two keys.
#[inline]
pub fn hash2(kx: u32, ky: u32) -> u32 {
    let s = seed(2);
    final_mix(s.wrapping_add(kx), s.wrapping_add(ky), s)
}

/// lookup3 hash of three keys.
#[inline]
pub fn hash3(kx: u32, ky: u32, kz: u32) -> u32 {
    let s = seed(3);
    final_mix(s.wrapping_add(kx), s.wrapping_add(ky), s.wrapping_add(kz))
}

/// lookup3 hash of four keys (one `mix` round, then `final`).
#[inline]
pub fn hash4(kx: u32, ky: u32, kz: u32, kw: u32) -> u32 {
    let s = seed(4);
    let (mut a, mut b, mut c) = (s.wrapping_add(kx), s.wrapping_add(ky), s.wrapping_add(kz));
    a = a.wrapping_sub(c);
    a ^= rot(c, 4);
    c = c.wrapping_add(b);
    b = b.wrapping_sub(a);
    b ^= rot(a, 6);
    a = a.wrapping_add(c);
    c = c.wrapping_sub(b);
    c ^= rot(b, 8);
    b = b.wrapping_add(a);
    a = a.wrapping_sub(c);
    a ^= rot(c, 16);
    c = c.wrapping_add(b);
    b = b.wrapping_sub(a);
    b ^= rot(a, 19);
    a = a.wrapping_add(c);
    c = c.wrapping_sub(b);
    c ^= rot(b, 4);
    b = b.wrapping_add(a);
    final_mix(a.wrapping_add(kw), b, c)
}

/// A hash of two floats (their bit patterns) mapped to [0, 1].
#[inline]
pub fn hash_float2(x: f32, y: f32) -> f32 {
    hash2(x.to_bits(), y.to_bits()) as f32 * (1.0 / u32::MAX as f32)
}

#[inline(always)]
fn fade(t: f32) -> f32 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

#[inline(always)]
fn lerp(a: f32, b: f32, t: f32) -> f32 {
    (1.0 - t) * a + t * b
}

#[inline(always)]
fn neg_if(v: f32, c: u32) -> f32 {
    if c != 0 { -v } else { v }
}

/// Integer lattice cell and fractional part.
#[inline(always)]
fn cell(x: f32) -> (i32, f32) {
    let f = x.floor();
    (f as i32, x - f)
}

fn grad1(h: u32, x: f32) -> f32 {
    let h = h & 15;
    neg_if(1.0 + (h & 7) as f32, h & 8) * x
}

fn grad2(h: u32, x: f32, y: f32) -> f32 {
    let h = h & 7;
    let (u, v) = if h < 4 { (x, y) } else { (y, x) };
    neg_if(u, h & 1) + neg_if(2.0 * v, h & 2)
}

fn grad3(h: u32, x: f32, y: f32, z: f32) -> f32 {
    let h = h & 15;
    let u = if h < 8 { x } else { y };
    let v = if h < 4 {
        y
    } else if h == 12 || h == 14 {
        x
    } else {
        z
    };
    neg_if(u, h & 1) + neg_if(v, h & 2)
}

fn grad4(h: u32, x: f32, y: f32, z: f32, w: f32) -> f32 {
    let h = h & 31;
    let u = if h < 24 { x } else { y };
    let v = if h < 16 { y } else { z };
    let s = if h < 8 { z } else { w };
    neg_if(u, h & 1) + neg_if(v, h & 2) + neg_if(s, h & 4)
}

fn perlin1(x: f32) -> f32 {
    let (ix, fx) = cell(x);
    let u = fade(fx);
    let h = |k: i32| hash1(ix.wrapping_add(k) as u32);
    lerp(grad1(h(0), fx), grad1(h(1), fx - 1.0), u)
}

fn perlin2(x: f32, y: f32) -> f32 {
    let ((ix, fx), (iy, fy)) = (cell(x), cell(y));
    let (u, v) = (fade(fx), fade(fy));
    let g = |dx: i32, dy: i32| {
        let h = hash2(ix.wrapping_add(dx) as u32, iy.wrapping_add(dy) as u32);
        grad2(h, fx - dx as f32, fy - dy as f32)
    };
    lerp(lerp(g(0, 0), g(1, 0), u), lerp(g(0, 1), g(1, 1), u), v)
}

fn perlin3(x: f32, y: f32, z: f32) -> f32 {
    let ((ix, fx), (iy, fy), (iz, fz)) = (cell(x), cell(y), cell(z));
    let (u, v, w) = (fade(fx), fade(fy), fade(fz));
    let g = |dx: i32, dy: i32, dz: i32| {
        let h = hash3(ix.wrapping_add(dx) as u32, iy.wrapping_add(dy) as u32, iz.wrapping_add(dz) as u32);
        grad3(h, fx - dx as f32, fy - dy as f32, fz - dz as f32)
    };
    let z0 = lerp(lerp(g(0, 0, 0), g(1, 0, 0), u), lerp(g(0, 1, 0), g(1, 1, 0), u), v);
    let z1 = lerp(lerp(g(0, 0, 1), g(1, 0, 1), u), lerp(g(0, 1, 1), g(1, 1, 1), u), v);
    lerp(z0, z1, w)
}

fn perlin4(x: f32, y: f32, z: f32, w: f32) -> f32 {
    let ((ix, fx), (iy, fy), (iz, fz), (iw, fw)) = (cell(x), cell(y), cell(z), cell(w));
    let (u, v, t, s) = (fade(fx), fade(fy), fade(fz), fade(fw));
    let g = |dx: i32, dy: i32, dz: i32, dw: i32| {
        let h = hash4(
            ix.wrapping_add(dx) as u32,
            iy.wrapping_add(dy) as u32,
            iz.wrapping_add(dz) as u32,
            iw.wrapping_add(dw) as u32,
        );
        grad4(h, fx - dx as f32, fy - dy as f32, fz - dz as f32, fw - dw as f32)
    };
    let cube = |dw: i32| {
        let z0 = lerp(lerp(g(0, 0, 0, dw), g(1, 0, 0, dw), u), lerp(g(0, 1, 0, dw), g(1, 1, 0, dw), u), v);
        let z1 = lerp(lerp(g(0, 0, 1, dw), g(1, 0, 1, dw), u), lerp(g(0, 1, 1, dw), g(1, 1, 1, dw), u), v);
        lerp(z0, z1, t)
    };
    lerp(cube(0), cube(1), s)
}

/// The input wrap that keeps lattice coordinates exact in f32 (every 100000 units; past 1e6
/// the wrapped point is offset by half a cell so that it does not sit on the lattice).
#[inline(always)]
fn wrap(p: f32) -> f32 {
    let correction = if p.abs() >= 1.0e6 { 0.5 } else { 0.0 };
    let m = p % 100000.0;
    (if m.is_finite() { m } else { 0.0 }) + correction
}

#[inline(always)]
fn finite_or_zero(v: f32) -> f32 {
    if v.is_finite() { v } else { 0.0 }
}

/// Signed noise in about [−1, 1] of 1 to 4 dimensions (`p[..dims]`).
#[inline]
pub fn snoise(dims: usize, p: [f32; 4]) -> f32 {
    match dims {
        1 => 0.25 * finite_or_zero(perlin1(wrap(p[0]))),
        2 => 0.6616 * finite_or_zero(perlin2(wrap(p[0]), wrap(p[1]))),
        3 => 0.9820 * finite_or_zero(perlin3(wrap(p[0]), wrap(p[1]), wrap(p[2]))),
        _ => 0.8344 * finite_or_zero(perlin4(wrap(p[0]), wrap(p[1]), wrap(p[2]), wrap(p[3]))),
    }
}

/// The fixed offset number `seed` of the distortion and colour channels, per component.
pub fn offset(dims: usize, seed: f32) -> [f32; 4] {
    let mut o = [0.0; 4];
    if dims == 1 {
        o[0] = 100.0 + 100.0 * (hash1(seed.to_bits()) as f32 * (1.0 / u32::MAX as f32));
        return o;
    }
    for (k, x) in o.iter_mut().enumerate().take(dims) {
        *x = 100.0 + 100.0 * hash_float2(seed, k as f32);
    }
    o
}

/// Var(snoise) over space for 1D to 4D noise: the variance an octave of amplitude 1 holds
/// (measured by the `noise_variance` test).
pub const SNOISE_VARIANCE: [f32; 4] = [0.094, 0.102, 0.070, 0.060];

/// Var(∂snoise/∂x) over space for 1D to 4D noise, per lattice unit²: the slope variance an
/// octave of amplitude 1 and frequency 1 holds along any direction (measured by the
/// `noise_slope_variance` test).
pub const SNOISE_SLOPE_VARIANCE: [f32; 4] = [1.24, 0.856, 0.466, 0.358];

/// A in an octave's attenuation under a Gaussian blur of σ lattice cells along one axis,
/// w₁(σ) = (1 + A σ²)^(−1/2): the regression of the blurred octave on the octave itself,
/// measured by Monte Carlo (the `octave_attenuation` test: within 0.025 for σ up to 2). It
/// falls off as 1/σ, not as a Gaussian: a blur along one axis leaves the variation across it.
pub const OCTAVE_BLUR_A: f32 = 7.9;

/// A footprint in noise space (lattice cells²) as the invariants of its covariance Σ that an
/// octave's attenuation needs: the attenuation is the product of w₁ over Σ's principal axes,
/// Π (1 + A λᵢ)^(−1/2) = det(I + A Σ)^(−1/2), and det(I + t Σ) = 1 + t tr Σ + t² e₂ + t³ det Σ
/// (e₂ the sum of the principal 2×2 minors): no eigen-decomposition per lookup.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoiseFootprint {
    /// tr Σ.
    pub tr: f32,
    /// Sum of the principal 2×2 minors.
    pub e2: f32,
    /// det Σ.
    pub det: f32,
    /// The variance of one more, independent axis (W of 4D noise).
    pub extra: f32,
    /// Square-root factor columns of the covariance (L Lᵀ = Σ, W as the 4th component), the
    /// first `rank` of them non-zero: the unscented stencil's axes.
    pub axes: [[f32; 4]; 4],
    /// Non-zero columns of `axes`.
    pub rank: u8,
}

impl NoiseFootprint {
    /// No footprint: a point evaluation.
    pub const POINT: NoiseFootprint =
        NoiseFootprint { tr: 0.0, e2: 0.0, det: 0.0, extra: 0.0, axes: [[0.0; 4]; 4], rank: 0 };

    /// From a symmetric 3×3 covariance (xx, xy, xz, yy, yz, zz) scaled by `scale²`.
    pub fn from_sym3(c: &[f32; 6], scale: f32) -> NoiseFootprint {
        let [a, b, cc, d, e, f] = c.map(|x| x as f64);
        let k = (scale as f64) * (scale as f64);
        let tr = a + d + f;
        let e2 = a * d - b * b + a * f - cc * cc + d * f - e * e;
        let det = a * (d * f - e * e) - b * (b * f - e * cc) + cc * (b * e - d * cc);
        let s = scale as f64;
        let mut out = NoiseFootprint {
            tr: (k * tr).max(0.0) as f32,
            e2: (k * k * e2).max(0.0) as f32,
            det: (k * k * k * det).max(0.0) as f32,
            ..NoiseFootprint::POINT
        };
        // Cholesky with pivots clamped at zero (a surface's footprint has rank 2).
        let (cols, rank) = super::unscented::sqrt_axes64(c);
        for (axis, col) in out.axes.iter_mut().zip(&cols[..rank]) {
            *axis = [(s * col[0]) as f32, (s * col[1]) as f32, (s * col[2]) as f32, 0.0];
        }
        out.rank = rank as u8;
        out
    }

    /// One axis of variance `var` (lattice cells²) added to the footprint (noise's W, the 4th
    /// dimension, as an independent axis).
    pub fn with_axis(self, var: f32) -> NoiseFootprint {
        // det(I + t (Σ ⊕ v)) = det(I + t Σ)(1 + t v): kept as a product in `weight`.
        let mut out = NoiseFootprint { extra: var.max(0.0), ..self };
        if var > 0.0 && (out.rank as usize) < 4 {
            out.axes[out.rank as usize] = [0.0, 0.0, 0.0, var.sqrt()];
            out.rank += 1;
        }
        out
    }

    /// The attenuation of an octave of frequency `freq` (lattice cells per unit).
    #[inline]
    pub fn weight(&self, freq: f32) -> f32 {
        self.weight_at(OCTAVE_BLUR_A * freq * freq)
    }

    /// The share of an octave's variance that its footprint average keeps: Var(G ∗ n) / Var(n)
    /// = ∫ S |Ĝ|² / ∫ S, and |Ĝ_Σ|² = Ĝ_2Σ, so it is the attenuation under twice the
    /// covariance. The variance inside the footprint is the rest, (1 − this) Var(n).
    #[inline]
    pub fn kept_variance(&self, freq: f32) -> f32 {
        self.weight_at(2.0 * OCTAVE_BLUR_A * freq * freq)
    }

    #[inline]
    fn weight_at(&self, t: f32) -> f32 {
        if !(self.tr > 0.0 || self.extra > 0.0) {
            return 1.0;
        }
        let d = (1.0 + t * (self.tr + t * (self.e2 + t * self.det))) * (1.0 + t * self.extra);
        1.0 / d.max(1.0).sqrt()
    }
}

/// Octaves attenuated below this weight are skipped (their variance is still counted).
const SKIP_WEIGHT: f32 = 1e-3;

/// Octave weights between which the unscented stencil fades in (below: the regression alone).
const STENCIL_FROM: f32 = 0.15;
/// Octave weight from which the stencil alone is used.
const STENCIL_FULL: f32 = 0.3;
/// Octave weight above which the point value is the average (within 2%).
const STENCIL_UNTIL: f32 = 0.98;

/// The unscented transform's average of one octave (at `q`, lattice units, value `point`) over
/// the footprint: 2n taps at ±√3 along the columns of its square-root factor, weight 1/6 each,
/// and the centre (3 − n)/3 (Julier & Uhlmann's κ = 3 − n, which matches a Gaussian's fourth
/// moments along each axis).
#[inline]
fn stencil(dims: usize, q: [f32; 4], point: f32, fp: &NoiseFootprint, freq: f32) -> f32 {
    let n = fp.rank as usize;
    let k = 3f32.sqrt() * freq;
    let mut sum = (3.0 - n as f32).max(0.0) / 3.0 * point;
    for axis in &fp.axes[..n] {
        for sign in [-1.0f32, 1.0] {
            let t = std::array::from_fn(|c| q[c] + sign * k * axis[c]);
            sum += snoise(dims, t) / 6.0;
        }
    }
    if n > 3 { sum * 3.0 / n as f32 } else { sum }
}

/// The Noise Texture's fBm parameters, as the node's inputs give them (before clamping).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fbm {
    /// Dimensions, 1 to 4.
    pub dims: usize,
    /// Octaves beyond the first (fractional: one more is blended in).
    pub detail: f32,
    /// Amplitude ratio between octaves.
    pub roughness: f32,
    /// Frequency ratio between octaves.
    pub lacunarity: f32,
    /// Map to [0, 1] by the total amplitude.
    pub normalize: bool,
}

/// [`Fbm::schedule`]'s octaves and amplitudes.
struct Schedule {
    n: usize,
    total: usize,
    scale_n: f32,
    scale_x: f32,
    c0: f32,
}

/// A filtered scalar: the footprint's mean and the variance below the footprint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Moments {
    /// Mean over the footprint.
    pub mean: f32,
    /// Variance over the footprint of what the mean averaged away.
    pub var: f32,
}

impl Fbm {
    /// Clamped as Cycles clamps (detail to [0, 15], roughness to >= 0).
    pub fn clamped(self) -> Fbm {
        Fbm { detail: self.detail.clamp(0.0, 15.0), roughness: self.roughness.max(0.0), ..self }
    }

    /// The octave schedule: octaves n = ⌊detail⌋ + 1 at amplitude `scale_n` · roughnessⁱ, one
    /// more at `scale_x` · roughnessⁿ when the detail is fractional (`total` counts it), and
    /// the constant `c0` the value starts from (module docs).
    fn schedule(&self) -> Schedule {
        let f = self.clamped();
        let whole = f.detail.floor();
        let rmd = f.detail - whole;
        let n = whole as usize + 1;
        // value = c0 + Σ aᵢ tᵢ for octave values tᵢ (module docs).
        let mut maxamp = 0.0f32;
        let mut amp = 1.0f32;
        for _ in 0..n {
            maxamp += amp;
            amp *= f.roughness;
        }
        let extra = amp; // the fractional octave's amplitude
        let (scale_n, scale_x, c0) = if f.normalize {
            let a = 0.5 / maxamp;
            let b = if rmd != 0.0 { 0.5 / (maxamp + extra) } else { a };
            // mix(0.5 s/m + 0.5, 0.5 s2/(m + x) + 0.5, rmd): the n octaves weigh (1 − rmd) a + rmd b
            ((1.0 - rmd) * a + rmd * b, rmd * b, 0.5)
        } else {
            (1.0, rmd, 0.0)
        };
        Schedule { n, total: if rmd != 0.0 { n + 1 } else { n }, scale_n, scale_x, c0 }
    }

    /// The slope of the detail the footprint `fp` averages away, against its variance: the
    /// ratio ρ = β / Var, with Var the variance [`Fbm::eval`] returns and β the per-axis slope
    /// variance of the same octaves (Σ aᵢ² fᵢ² Var(∂snoise) (1 − w₂ᵢ)) times tr Σ, the
    /// footprint's trace in noise space: a number without units that a Bump turns into the
    /// surface's slope variance (docs/pattern_graph.md, "Bump"). The gradient's kept share is
    /// taken to be the value's, w₂ᵢ. 0 without a spatial footprint.
    pub fn slope_ratio(&self, fp: &NoiseFootprint) -> f32 {
        if !(fp.tr > 0.0) {
            return 0.0;
        }
        let f = self.clamped();
        let sc = self.schedule();
        let d = f.dims.clamp(1, 4) - 1;
        let (mut var, mut slope) = (0.0f32, 0.0f32);
        let (mut amp, mut freq) = (1.0f32, 1.0f32);
        for i in 0..sc.total {
            let a = if i < sc.n { sc.scale_n * amp } else { sc.scale_x * amp };
            let gone = 1.0 - fp.kept_variance(freq);
            var += a * a * gone * SNOISE_VARIANCE[d];
            slope += a * a * freq * freq * gone * SNOISE_SLOPE_VARIANCE[d];
            amp *= f.roughness;
            freq *= f.lacunarity;
        }
        let rho = slope * fp.tr / var;
        if rho.is_finite() && var > 0.0 { rho } else { 0.0 }
    }

    /// fBm at `p` over the footprint `fp` (noise-space units; [`NoiseFootprint::POINT`] is a
    /// point evaluation, Cycles' exactly).
    pub fn eval(&self, p: [f32; 4], fp: &NoiseFootprint) -> Moments {
        let f = self.clamped();
        let Schedule { n, total, scale_n, scale_x, c0 } = self.schedule();
        let mut mean = c0;
        let mut var = 0.0f32;
        let mut amp = 1.0f32;
        let mut freq = 1.0f32;
        for i in 0..total {
            let a = if i < n { scale_n * amp } else { scale_x * amp };
            let w = fp.weight(freq);
            if w > SKIP_WEIGHT {
                let q = [p[0] * freq, p[1] * freq, p[2] * freq, p[3] * freq];
                let point = snoise(f.dims, q);
                // Octaves the footprint partly resolves: the unscented average over the
                // footprint, faded into the regression w · n(p) where the footprint spans more
                // than a few cells and the stencil would alias (module docs).
                let blend = ((w - STENCIL_FROM) / (STENCIL_FULL - STENCIL_FROM)).clamp(0.0, 1.0);
                let v = if blend > 0.0 && w < STENCIL_UNTIL && fp.rank > 0 {
                    let s = stencil(f.dims, q, point, fp, freq);
                    blend * s + (1.0 - blend) * w * point
                } else {
                    w * point
                };
                mean += a * v;
            }
            let kept = if w < 1.0 { fp.kept_variance(freq) } else { 1.0 };
            var += a * a * (1.0 - kept) * SNOISE_VARIANCE[f.dims.clamp(1, 4) - 1];
            amp *= f.roughness;
            freq *= f.lacunarity;
        }
        Moments { mean, var }
    }
}

/// The Noise Texture node at `p` (already multiplied by its scale; `p[3]` is w, and 1D noise
/// reads `p[3]` only, as Blender's 1D noise reads W), over the footprint `fp` (noise space):
/// the fac output and the colour's three channels (fac is the first).
pub fn noise_texture(fbm: &Fbm, p: [f32; 4], distortion: f32, fp: &NoiseFootprint) -> [Moments; 3] {
    let dims = fbm.dims;
    let mut q = if dims == 1 { [p[3], 0.0, 0.0, 0.0] } else { p };
    if dims == 2 {
        q[2] = 0.0;
        q[3] = 0.0;
    } else if dims == 3 {
        q[3] = 0.0;
    }
    if distortion != 0.0 {
        let w = fp.weight(1.0);
        let base = q;
        for k in 0..dims {
            let o = offset(dims, k as f32);
            let at = [base[0] + o[0], base[1] + o[1], base[2] + o[2], base[3] + o[3]];
            q[k] += snoise(dims, at) * distortion * w;
        }
    }
    let at = |seed: f32| {
        let o = offset(dims, seed);
        fbm.eval([q[0] + o[0], q[1] + o[1], q[2] + o[2], q[3] + o[3]], fp)
    };
    // The colour's channels use the offsets after the distortion's: dims and dims + 1.
    [fbm.eval(q, fp), at(dims as f32), at(dims as f32 + 1.0)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use covray_math::rng::Pcg32;

    fn points(n: usize, seed: u64) -> Vec<[f32; 4]> {
        let mut rng = Pcg32::new(seed, 7);
        (0..n).map(|_| std::array::from_fn(|_| 200.0 * rng.next_f32() - 100.0)).collect()
    }

    fn gauss(rng: &mut Pcg32) -> f32 {
        let (u1, u2) = (rng.next_f32().max(1e-7), rng.next_f32());
        (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
    }

    #[test]
    fn noise_variance() {
        for dims in 1..=4 {
            let pts = points(100_000, 1);
            let (mut s, mut s2) = (0.0f64, 0.0f64);
            for p in &pts {
                let v = snoise(dims, *p) as f64;
                s += v;
                s2 += v * v;
            }
            let n = pts.len() as f64;
            let (mean, var) = (s / n, s2 / n - (s / n).powi(2));
            assert!(mean.abs() < 0.01, "{dims}D mean {mean}");
            let want = SNOISE_VARIANCE[dims - 1] as f64;
            assert!((var - want).abs() < 0.05 * want, "{dims}D variance {var} vs {want}");
        }
    }

    #[test]
    fn noise_slope_variance() {
        // Var(∂snoise/∂x) by central differences; the gradient is isotropic enough that one
        // axis stands for every direction in the tangent plane.
        let h = 1e-3f32;
        for dims in 1..=4 {
            let pts = points(100_000, 3);
            let mut s2 = 0.0f64;
            for p in &pts {
                let (mut a, mut b) = (*p, *p);
                a[0] += h;
                b[0] -= h;
                let d = ((snoise(dims, a) - snoise(dims, b)) / (2.0 * h)) as f64;
                s2 += d * d;
            }
            let var = s2 / pts.len() as f64;
            let want = SNOISE_SLOPE_VARIANCE[dims - 1] as f64;
            assert!((var - want).abs() < 0.05 * want, "{dims}D slope variance {var} vs {want}");
        }
    }

    /// The regression coefficient of the Monte Carlo average of an octave over a Gaussian
    /// footprint of per-axis standard deviations `s` (axis-aligned) on the octave.
    fn measured_weight(s: [f32; 3], rng: &mut Pcg32) -> f32 {
        let (mut sxy, mut sxx) = (0.0f64, 0.0f64);
        for p in points(1500, 2) {
            let x = snoise(3, p) as f64;
            let k = 192;
            let mut acc = 0.0f64;
            for _ in 0..k {
                let g: [f32; 3] = std::array::from_fn(|_| gauss(rng));
                acc += snoise(3, [p[0] + s[0] * g[0], p[1] + s[1] * g[1], p[2] + s[2] * g[2], 0.0]) as f64;
            }
            sxy += x * acc / k as f64;
            sxx += x * x;
        }
        (sxy / sxx) as f32
    }

    fn fitted(s: [f32; 3]) -> f32 {
        NoiseFootprint::from_sym3(&[s[0] * s[0], 0.0, 0.0, s[1] * s[1], 0.0, s[2] * s[2]], 1.0).weight(1.0)
    }

    #[test]
    fn octave_attenuation() {
        // One axis (the fit's data), then flat ellipses as a surface's footprint is: the
        // product over the axes holds within 0.03.
        let mut rng = Pcg32::new(3, 9);
        for sigma in [0.1f32, 0.3, 0.6, 1.0, 2.0] {
            let (w, fit) = (measured_weight([sigma, 0.0, 0.0], &mut rng), fitted([sigma, 0.0, 0.0]));
            assert!((w - fit).abs() < 0.025, "σ {sigma}: measured {w}, fit {fit}");
        }
        for s in [[0.3f32, 0.15, 0.0], [0.5, 0.05, 0.0], [0.4, 0.4, 0.0], [1.0, 0.7, 0.0]] {
            let (w, fit) = (measured_weight(s, &mut rng), fitted(s));
            assert!((w - fit).abs() < 0.03, "{s:?}: measured {w}, fit {fit}");
        }
    }

    #[test]
    fn filtered_fbm_matches_a_supersampled_footprint() {
        // Mean and variance of 4-octave fBm over a flat Gaussian footprint (a surface's), brute
        // force, against the filtered evaluation: the mean within 0.03 (of a [0, 1] signal;
        // measured 0.001, 0.012, 0.021, 0.0 at σ = 0.02, 0.15, 0.4, 1.5),
        // the variance the filter reports within 25% of the brute-force spread.
        let fbm = Fbm { dims: 3, detail: 3.0, roughness: 0.5, lacunarity: 2.0, normalize: true };
        let mut rng = Pcg32::new(5, 1);
        for sigma in [0.02f32, 0.15, 0.4, 1.5] {
            let fp = NoiseFootprint::from_sym3(&[sigma * sigma, 0.0, 0.0, sigma * sigma, 0.0, 0.0], 1.0);
            let mut err = 0.0f64;
            let (mut got_var, mut want_var) = (0.0f64, 0.0f64);
            let pts = points(300, 4);
            for p in &pts {
                let k = 512;
                let (mut s, mut s2) = (0.0f64, 0.0f64);
                for _ in 0..k {
                    let (g0, g1) = (gauss(&mut rng), gauss(&mut rng));
                    let q = [p[0] + sigma * g0, p[1] + sigma * g1, p[2], 0.0];
                    let v = fbm.eval(q, &NoiseFootprint::POINT).mean as f64;
                    s += v;
                    s2 += v * v;
                }
                let (mean, var) = (s / k as f64, s2 / k as f64 - (s / k as f64).powi(2));
                let f = fbm.eval(*p, &fp);
                err += (f.mean as f64 - mean).powi(2);
                got_var += f.var as f64;
                want_var += var;
            }
            let rms = (err / pts.len() as f64).sqrt();
            let ratio = got_var / want_var.max(1e-12);
            println!("σ {sigma}: rms {rms:.4}, variance ratio {ratio:.3}");
            assert!(rms < 0.03, "σ {sigma}: rms error of the filtered mean {rms}");
            if want_var / pts.len() as f64 > 1e-4 {
                assert!((0.75..1.33).contains(&ratio), "σ {sigma}: variance ratio {ratio}");
            }
        }
    }

    #[test]
    fn a_point_evaluation_is_unfiltered() {
        let fbm = Fbm { dims: 3, detail: 2.5, roughness: 0.6, lacunarity: 2.1, normalize: false };
        let p = [1.3, -2.7, 0.4, 0.0];
        let m = fbm.eval(p, &NoiseFootprint::POINT);
        assert_eq!(m.var, 0.0);
        // Octaves 0..=2 and half of octave 3, by hand.
        let oct = |i: i32| snoise(3, p.map(|x| x * 2.1f32.powi(i)));
        let sum: f32 = (0..3).map(|i| 0.6f32.powi(i) * oct(i)).sum();
        let want = sum + 0.5 * 0.6f32.powi(3) * oct(3);
        assert!((m.mean - want).abs() < 1e-6, "{} vs {want}", m.mean);
    }
}
