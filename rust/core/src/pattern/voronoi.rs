//! The Voronoi Texture as Cycles defines it (`svm_node_tex_voronoi` and the fractal
//! `fractal_voronoi_x_fx` / `fractal_voronoi_distance_to_edge`; Blender manual, "Voronoi
//! Texture Node"; the smooth F1 and distance-to-edge constructions after Quilez): one jittered
//! point per unit cell (the hash of the cell, scaled by the randomness: Jenkins' lookup3 of the
//! cell's float coordinates, as Blender 4 has it, or in 2D to 4D the PCG hashes of Jarzynski
//! and Olano, "Hash Functions for GPU Rendering", JCGT 2020, of its integer coordinates, as
//! Blender 5 has it, [`Voronoi::lattice`]), features F1,
//! F2, smooth F1, distance to edge and n-sphere radius in 1 to 4 dimensions, four distance
//! metrics, octaves summed with roughness and lacunarity.
//!
//! Over a footprint each octave fades towards its mean as its cells shrink under the
//! footprint, by the attenuation a noise octave of the same frequency has
//! ([`NoiseFootprint::weight`]), and the variance it averaged away is returned with the mean.
//! The feature's mean and variance over all points of space (random points in cell space) are
//! measured once per node when it is compiled ([`Voronoi::stats`]); the colour's are those of
//! the cell hash, ½ and 1/12 per channel; the position fades into the shading point's own.

use super::noise::{NoiseFootprint, hash1, hash2, hash3, hash4};

/// The Voronoi feature.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Feature {
    /// Distance to the nearest point.
    F1,
    /// Distance to the second nearest point.
    F2,
    /// A smooth minimum of the distances.
    SmoothF1,
    /// Distance to the nearest cell edge.
    DistanceToEdge,
    /// Half the distance from the nearest point to its nearest neighbour.
    NSphereRadius,
}

/// The distance metric.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Metric {
    /// √Σ d².
    Euclidean,
    /// Σ |d|.
    Manhattan,
    /// max |d|.
    Chebychev,
    /// (Σ |d|^e)^(1/e).
    Minkowski,
}

/// The node's choices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Voronoi {
    /// 1 to 4 (1: W alone; 4: the vector and W).
    pub dims: u8,
    /// Feature.
    pub feature: Feature,
    /// Metric.
    pub metric: Metric,
    /// Divide the distance by its largest value (and the colour by the amplitudes' sum).
    pub normalize: bool,
    /// Hash 2D to 4D cells by their integer coordinates with PCG (Blender 5), else by their
    /// float coordinates with lookup3 (Blender 4); the smooth F1 starts from its first cell
    /// with the former, from a distance of 8 with the latter. 1D hashes floats either way.
    pub lattice: bool,
}

/// The node's float inputs after the coordinate and W.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VoronoiInputs {
    /// Coordinate scale.
    pub scale: f32,
    /// Octaves beyond the first (fractional: one more is blended in).
    pub detail: f32,
    /// Amplitude ratio between octaves.
    pub roughness: f32,
    /// Frequency ratio between octaves.
    pub lacunarity: f32,
    /// Smooth F1's smoothness.
    pub smoothness: f32,
    /// Minkowski exponent.
    pub exponent: f32,
    /// Jitter of the points in their cells.
    pub randomness: f32,
}

impl VoronoiInputs {
    /// Clamped as Cycles clamps them (the smoothness halved).
    fn clamped(self) -> VoronoiInputs {
        VoronoiInputs {
            detail: self.detail.clamp(0.0, 15.0),
            roughness: self.roughness.clamp(0.0, 1.0),
            randomness: self.randomness.clamp(0.0, 1.0),
            smoothness: (self.smoothness / 2.0).clamp(0.0, 0.5),
            ..self
        }
    }
}

/// The node's outputs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VoronoiOut {
    /// Distance.
    pub distance: f32,
    /// Colour.
    pub color: [f32; 3],
    /// Position (x, y, z) and W.
    pub position: [f32; 4],
    /// n-sphere radius.
    pub radius: f32,
}

/// The feature's mean and variance over space, per octave in cell units: (distance, radius).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FeatureStats {
    /// Mean of the octave's distance (or radius).
    pub mean: f32,
    /// Its variance.
    pub var: f32,
}

type P4 = [f32; 4];

/// Octaves attenuated less than this are evaluated at the point.
const STENCIL_UNTIL: f32 = 0.98;
/// Octaves attenuated to this or more take the stencil's average alone; below, it fades into
/// the octave's mean.
const STENCIL_FULL: f32 = 0.5;

#[inline]
fn unit(h: u32) -> f32 {
    h as f32 / u32::MAX as f32
}

/// PCG over 2 to 4 signed integers (Jarzynski and Olano 2020, signed as Blender has it), each
/// result in [0, 2³¹), as floats in [0, 1].
fn pcg(n: usize, k: [i32; 4]) -> P4 {
    const M: i32 = 1_664_525;
    let mut v = k.map(|x| x.wrapping_mul(M).wrapping_add(1_013_904_223));
    let round = |v: &mut [i32; 4]| match n {
        2 => {
            v[0] = v[0].wrapping_add(v[1].wrapping_mul(M));
            v[1] = v[1].wrapping_add(v[0].wrapping_mul(M));
        }
        3 => {
            v[0] = v[0].wrapping_add(v[1].wrapping_mul(v[2]));
            v[1] = v[1].wrapping_add(v[2].wrapping_mul(v[0]));
            v[2] = v[2].wrapping_add(v[0].wrapping_mul(v[1]));
        }
        _ => {
            v[0] = v[0].wrapping_add(v[1].wrapping_mul(v[3]));
            v[1] = v[1].wrapping_add(v[2].wrapping_mul(v[0]));
            v[2] = v[2].wrapping_add(v[0].wrapping_mul(v[1]));
            v[3] = v[3].wrapping_add(v[1].wrapping_mul(v[2]));
        }
    };
    round(&mut v);
    for x in v.iter_mut() {
        *x ^= *x >> 16;
    }
    round(&mut v);
    let mut out = [0.0f32; 4];
    for k in 0..n {
        out[k] = (v[k] & 0x7FFF_FFFF) as f32 * (1.0 / 0x7FFF_FFFF as f32);
    }
    out
}

#[inline]
fn h1(k: f32) -> f32 {
    unit(hash1(k.to_bits()))
}
#[inline]
fn h2(a: f32, b: f32) -> f32 {
    unit(hash2(a.to_bits(), b.to_bits()))
}
#[inline]
fn h3(a: f32, b: f32, c: f32) -> f32 {
    unit(hash3(a.to_bits(), b.to_bits(), c.to_bits()))
}
#[inline]
fn h4(k: P4) -> f32 {
    let b = k.map(f32::to_bits);
    unit(hash4(b[0], b[1], b[2], b[3]))
}

fn mix(a: f32, b: f32, t: f32) -> f32 {
    a + t * (b - a)
}

fn smoothstep(x: f32) -> f32 {
    if x < 0.0 {
        0.0
    } else if x >= 1.0 {
        1.0
    } else {
        (3.0 - 2.0 * x) * x * x
    }
}

impl Voronoi {
    fn n(&self) -> usize {
        self.dims.clamp(1, 4) as usize
    }

    /// The point's jitter in cell `c` (an integer-valued float: the lattice hash of 1D, PCG of
    /// the integer cell beyond).
    fn jitter(&self, c: P4) -> P4 {
        match (self.n(), self.lattice) {
            (1, _) => [h1(c[0]), 0.0, 0.0, 0.0],
            (n, true) => pcg(n, c.map(|x| x as i32)),
            (2, false) => [h2(c[0], c[1]), h3(c[0], c[1], 1.0), 0.0, 0.0],
            (3, false) => {
                [h3(c[0], c[1], c[2]), h4([c[0], c[1], c[2], 1.0]), h4([c[0], c[1], c[2], 2.0]), 0.0]
            }
            _ => [
                h4(c),
                h4([c[3], c[0], c[1], c[2]]),
                h4([c[2], c[3], c[0], c[1]]),
                h4([c[1], c[2], c[3], c[0]]),
            ],
        }
    }

    /// The colour of cell `c` (a 2D cell hashes as (x, y, 0); 4D keeps three of four).
    fn cell_color(&self, c: P4) -> [f32; 3] {
        let h = match (self.n(), self.lattice) {
            (1, _) => return [h1(c[0]), h2(c[0], 1.0), h2(c[0], 2.0)],
            (2, true) => pcg(3, [c[0] as i32, c[1] as i32, 0, 0]),
            (n, true) => pcg(n, c.map(|x| x as i32)),
            (2, false) => return [h2(c[0], c[1]), h3(c[0], c[1], 1.0), h3(c[0], c[1], 2.0)],
            (3, false) => {
                return [h3(c[0], c[1], c[2]), h4([c[0], c[1], c[2], 1.0]), h4([c[0], c[1], c[2], 2.0])];
            }
            _ => return [h4(c), h4([c[2], c[0], c[3], c[1]]), h4([c[3], c[2], c[1], c[0]])],
        };
        [h[0], h[1], h[2]]
    }

    fn distance(&self, a: P4, b: P4, exponent: f32) -> f32 {
        let n = self.n();
        if n == 1 {
            return (b[0] - a[0]).abs();
        }
        let d = |k: usize| (a[k] - b[k]).abs();
        match self.metric {
            Metric::Euclidean => (0..n).map(|k| d(k) * d(k)).sum::<f32>().sqrt(),
            Metric::Manhattan => (0..n).map(d).sum(),
            Metric::Chebychev => (0..n).map(d).fold(0.0, f32::max),
            Metric::Minkowski => (0..n).map(|k| d(k).powf(exponent)).sum::<f32>().powf(1.0 / exponent),
        }
    }

    /// The cell offsets in −r..=r per dimension, the first dimension fastest (Cycles' loops).
    fn offsets(&self, r: i32) -> impl Iterator<Item = P4> {
        let n = self.n();
        let side = 2 * r + 1;
        (0..side.pow(n as u32)).map(move |idx| {
            let mut o = [0.0f32; 4];
            let mut rest = idx;
            for v in o.iter_mut().take(n) {
                *v = (rest % side - r) as f32;
                rest /= side;
            }
            o
        })
    }

    fn split(&self, p: P4) -> (P4, P4) {
        let n = self.n();
        let mut cell = [0.0f32; 4];
        let mut local = [0.0f32; 4];
        for k in 0..n {
            cell[k] = p[k].floor();
            local[k] = p[k] - cell[k];
        }
        (cell, local)
    }

    fn add(a: P4, b: P4) -> P4 {
        std::array::from_fn(|k| a[k] + b[k])
    }

    /// One octave of F1, F2 or smooth F1 at `p` (cell units): distance, colour, position.
    fn octave(&self, p: P4, inp: &VoronoiInputs) -> (f32, [f32; 3], P4) {
        let (cell, local) = self.split(p);
        let point = |o: P4| -> P4 {
            let j = self.jitter(Self::add(cell, o));
            std::array::from_fn(|k| o[k] + j[k] * inp.randomness)
        };
        match self.feature {
            Feature::SmoothF1 => {
                let s = inp.smoothness;
                // 2D to 4D start from the first cell outright (h = 1), 1D from a distance of 8.
                let lattice = self.lattice && self.n() > 1;
                let (mut d, mut color, mut pos) =
                    (if lattice { 0.0 } else { 8.0f32 }, [0.0f32; 3], [0.0f32; 4]);
                for (k, o) in self.offsets(2).enumerate() {
                    let q = point(o);
                    let dist = self.distance(q, local, inp.exponent);
                    let h = if lattice && k == 0 { 1.0 } else { smoothstep(0.5 + 0.5 * (d - dist) / s) };
                    let mut corr = s * h * (1.0 - h);
                    d = mix(d, dist, h) - corr;
                    corr /= 1.0 + 3.0 * s;
                    let c = self.cell_color(Self::add(cell, o));
                    color = std::array::from_fn(|k| mix(color[k], c[k], h) - corr);
                    pos = std::array::from_fn(|k| mix(pos[k], q[k], h) - corr);
                }
                (d, color, Self::add(cell, pos))
            }
            _ => {
                let (mut d1, mut d2) = (8.0f32, 8.0f32);
                let (mut o1, mut o2, mut q1, mut q2) = ([0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4]);
                for o in self.offsets(1) {
                    let q = point(o);
                    let dist = self.distance(q, local, inp.exponent);
                    if dist < d1 {
                        (d2, o2, q2) = (d1, o1, q1);
                        (d1, o1, q1) = (dist, o, q);
                    } else if dist < d2 {
                        (d2, o2, q2) = (dist, o, q);
                    }
                }
                let (d, o, q) = if self.feature == Feature::F2 { (d2, o2, q2) } else { (d1, o1, q1) };
                (d, self.cell_color(Self::add(cell, o)), Self::add(cell, q))
            }
        }
    }

    /// One octave's distance to the nearest edge at `p` (cell units).
    fn edge(&self, p: P4, randomness: f32) -> f32 {
        let (cell, local) = self.split(p);
        if self.n() == 1 {
            let c = cell[0];
            let mid = h1(c) * randomness;
            let left = -1.0 + h1(c - 1.0) * randomness;
            let right = 1.0 + h1(c + 1.0) * randomness;
            return ((mid + left) / 2.0 - local[0]).abs().min(((mid + right) / 2.0 - local[0]).abs());
        }
        let to_point = |o: P4| -> P4 {
            let j = self.jitter(Self::add(cell, o));
            std::array::from_fn(|k| o[k] + j[k] * randomness - local[k])
        };
        let dot = |a: P4, b: P4| a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
        let (mut best, mut closest) = (8.0f32, [0.0f32; 4]);
        for o in self.offsets(1) {
            let v = to_point(o);
            let d = dot(v, v);
            if d < best {
                best = d;
                closest = v;
            }
        }
        let mut min = 8.0f32;
        for o in self.offsets(1) {
            let v = to_point(o);
            let perp: P4 = std::array::from_fn(|k| v[k] - closest[k]);
            let l2 = dot(perp, perp);
            if l2 > 0.0001 {
                let l = l2.sqrt();
                let half: P4 = std::array::from_fn(|k| (closest[k] + v[k]) / 2.0);
                min = min.min(dot(half, perp.map(|x| x / l)));
            }
        }
        min
    }

    /// The n-sphere radius at `p` (cell units).
    fn radius(&self, p: P4, randomness: f32) -> f32 {
        let (cell, local) = self.split(p);
        let point = |o: P4| -> P4 {
            let j = self.jitter(Self::add(cell, o));
            std::array::from_fn(|k| o[k] + j[k] * randomness)
        };
        let euclid = |a: P4, b: P4| (0..4).map(|k| (a[k] - b[k]) * (a[k] - b[k])).sum::<f32>().sqrt();
        let (mut best, mut closest, mut closest_o) = (8.0f32, [0.0f32; 4], [0.0f32; 4]);
        for o in self.offsets(1) {
            let q = point(o);
            let d = euclid(q, local);
            if d < best {
                (best, closest, closest_o) = (d, q, o);
            }
        }
        let (mut best, mut other) = (8.0f32, [0.0f32; 4]);
        for o in self.offsets(1) {
            if o == [0.0; 4] {
                continue;
            }
            let q = point(Self::add(o, closest_o));
            let d = euclid(closest, q);
            if d < best {
                (best, other) = (d, q);
            }
        }
        euclid(other, closest) / 2.0
    }

    /// The coordinate in cell units: (x, y, z, w) as the dimensions read them (1D reads W).
    fn cell_coord(&self, v: [f32; 3], w: f32, scale: f32) -> P4 {
        match self.n() {
            1 => [w * scale, 0.0, 0.0, 0.0],
            2 => [v[0] * scale, v[1] * scale, 0.0, 0.0],
            3 => [v[0] * scale, v[1] * scale, v[2] * scale, 0.0],
            _ => [v[0] * scale, v[1] * scale, v[2] * scale, w * scale],
        }
    }

    /// A cell-unit position as the node's (x, y, z, w) output.
    fn out_position(&self, q: P4) -> P4 {
        match self.n() {
            1 => [0.0, 0.0, 0.0, q[0]],
            _ => q,
        }
    }

    /// The largest distance, for normalization.
    fn max_distance(&self, inp: &VoronoiInputs) -> f32 {
        let r = 0.5 + 0.5 * inp.randomness;
        let f2 = if self.feature == Feature::F2 { 2.0 } else { 1.0 };
        if self.n() == 1 {
            return r * f2;
        }
        self.distance([0.0; 4], [r; 4], inp.exponent) * f2
    }

    /// The node at a point (`v` the vector, `w` the W input).
    pub fn eval(&self, v: [f32; 3], w: f32, inp: &VoronoiInputs) -> VoronoiOut {
        self.filtered(v, w, inp, &NoiseFootprint::POINT, FeatureStats::default()).0
    }

    /// The node over the footprint `fp` (in the coordinate's units, scaled by the node's
    /// scale: cell units), each octave faded to `stats` (its mean and variance, [`Self::stats`])
    /// by its attenuation; returns the outputs, the variance of the distance (or radius) and
    /// that of each colour channel.
    pub fn filtered(
        &self,
        v: [f32; 3],
        w: f32,
        inp: &VoronoiInputs,
        fp: &NoiseFootprint,
        stats: FeatureStats,
    ) -> (VoronoiOut, f32, f32) {
        let inp = inp.clamped();
        let p = self.cell_coord(v, w, inp.scale);
        let weight = |freq: f32| if fp.tr > 0.0 || fp.extra > 0.0 { fp.weight(freq) } else { 1.0 };
        let gone = |freq: f32| if fp.tr > 0.0 || fp.extra > 0.0 { 1.0 - fp.kept_variance(freq) } else { 0.0 };
        if self.feature == Feature::NSphereRadius {
            let wt = weight(1.0);
            let r = if wt > 1e-3 { self.radius(p, inp.randomness) } else { stats.mean };
            let radius = wt * r + (1.0 - wt) * stats.mean;
            return (VoronoiOut { radius, ..VoronoiOut::default() }, gone(1.0) * stats.var, 0.0);
        }
        let zero_input = inp.detail == 0.0 || inp.roughness == 0.0 || inp.lacunarity == 0.0;
        let octaves = inp.detail.ceil() as usize;
        let rmd = inp.detail - inp.detail.floor();
        let scaled = |q: P4, s: f32| q.map(|x| x * s);
        let mut var = 0.0f32;
        if self.feature == Feature::DistanceToEdge {
            let unit_max = 0.5 + 0.5 * inp.randomness;
            let (mut amp, mut max_amp, mut scale, mut dist) = (1.0f32, unit_max, 1.0f32, 8.0f32);
            for i in 0..=octaves {
                let wt = weight(scale);
                let e = if wt > 1e-3 { self.edge(scaled(p, scale), inp.randomness) } else { stats.mean };
                let oct = wt * e + (1.0 - wt) * stats.mean;
                var += amp * amp * gone(scale) * stats.var / (scale * scale);
                if zero_input {
                    dist = oct;
                    break;
                } else if i as f32 <= inp.detail {
                    max_amp = mix(max_amp, unit_max / scale, amp);
                    dist = mix(dist, dist.min(oct / scale), amp);
                    scale *= inp.lacunarity;
                    amp *= inp.roughness;
                } else if rmd != 0.0 {
                    let lerp_amp = mix(max_amp, unit_max / scale, amp);
                    max_amp = mix(max_amp, lerp_amp, rmd);
                    let lerp = mix(dist, dist.min(oct / scale), amp);
                    dist = mix(dist, dist.min(lerp), rmd);
                }
            }
            if self.normalize {
                dist /= max_amp;
                var /= max_amp * max_amp;
            }
            return (VoronoiOut { distance: dist, ..VoronoiOut::default() }, var, 0.0);
        }
        let (mut amp, mut max_amp, mut scale) = (1.0f32, 0.0f32, 1.0f32);
        let mut out = VoronoiOut::default();
        // The cell hash's variance, 1/12 per channel, of what each octave averaged away.
        let mut cvar = 0.0f32;
        for i in 0..=octaves {
            let wt = weight(scale);
            let q = scaled(p, scale);
            let (d, c, pos) = if wt > 1e-3 { self.octave(q, &inp) } else { (stats.mean, [0.5; 3], q) };
            // An octave the footprint partly resolves: its average over the footprint by the
            // unscented stencil, faded into the mean where the stencil's few taps would alias.
            let (d, c) = if wt > 1e-3 && wt < STENCIL_UNTIL && fp.rank > 0 {
                let (sd, sc) = self.stencil(q, fp, scale, &inp);
                let a = (wt / STENCIL_FULL).min(1.0);
                (a * sd + (1.0 - a) * stats.mean, sc.map(|x| a * x + (1.0 - a) * 0.5))
            } else {
                // The octave faded to its mean: the distance to its average, the colour to the
                // cell hash's ½.
                (wt * d + (1.0 - wt) * stats.mean, c.map(|x| wt * x + (1.0 - wt) * 0.5))
            };
            // The nearest point's position fades to the point itself.
            let pos: P4 = std::array::from_fn(|k| (wt * pos[k] + (1.0 - wt) * q[k]) / scale);
            let pos = self.out_position(pos);
            if zero_input {
                max_amp = 1.0;
                out = VoronoiOut { distance: d, color: c, position: pos, radius: 0.0 };
                var = gone(scale) * stats.var;
                cvar = gone(scale) / 12.0;
                break;
            } else if i as f32 <= inp.detail {
                max_amp += amp;
                out.distance += d * amp;
                out.color = std::array::from_fn(|k| out.color[k] + c[k] * amp);
                out.position = std::array::from_fn(|k| mix(out.position[k], pos[k], amp));
                var += amp * amp * gone(scale) * stats.var;
                cvar += amp * amp * gone(scale) / 12.0;
                scale *= inp.lacunarity;
                amp *= inp.roughness;
            } else if rmd != 0.0 {
                max_amp = mix(max_amp, max_amp + amp, rmd);
                out.distance = mix(out.distance, out.distance + d * amp, rmd);
                out.color = std::array::from_fn(|k| mix(out.color[k], out.color[k] + c[k] * amp, rmd));
                out.position =
                    std::array::from_fn(|k| mix(out.position[k], mix(out.position[k], pos[k], amp), rmd));
                var += (rmd * amp) * (rmd * amp) * gone(scale) * stats.var;
                cvar += (rmd * amp) * (rmd * amp) * gone(scale) / 12.0;
            }
        }
        if self.normalize {
            let k = max_amp * self.max_distance(&inp);
            out.distance /= k;
            var /= k * k;
            out.color = out.color.map(|x| x / max_amp);
            cvar /= max_amp * max_amp;
        }
        out.position = out.position.map(|x| if inp.scale != 0.0 { x / inp.scale } else { 0.0 });
        (out, var, cvar)
    }

    /// One octave's distance and colour averaged over the footprint `fp` (cell units at the
    /// first octave; this octave is `scale` times finer) by the unscented stencil: the centre
    /// and ± the sigma spread along each of the footprint's square-root axes.
    fn stencil(&self, q: P4, fp: &NoiseFootprint, scale: f32, inp: &VoronoiInputs) -> (f32, [f32; 3]) {
        let rank = fp.rank as usize;
        let (spread, w_tap) = super::unscented::sigma_weights(rank);
        let w_centre = 1.0 - 2.0 * rank as f32 * w_tap;
        let (d0, c0, _) = self.octave(q, inp);
        let (mut d, mut c) = (w_centre * d0, c0.map(|x| w_centre * x));
        for axis in &fp.axes[..rank] {
            // 1D reads W: the footprint's fourth axis is its first coordinate.
            let a: P4 = if self.n() == 1 { [axis[3], 0.0, 0.0, 0.0] } else { *axis };
            for sign in [-1.0f32, 1.0] {
                let at: P4 = std::array::from_fn(|k| q[k] + sign * spread * scale * a[k]);
                let (dk, ck, _) = self.octave(at, inp);
                d += w_tap * dk;
                c = std::array::from_fn(|k| c[k] + w_tap * ck[k]);
            }
        }
        (d, c)
    }

    /// The mean and variance of one octave's distance (or radius) over space, in cell units:
    /// an average over 4096 points of a Weyl sequence spread over 64 cells per axis.
    pub fn stats(&self, inp: &VoronoiInputs) -> FeatureStats {
        let inp = VoronoiInputs { detail: 0.0, ..inp.clamped() };
        // The fractional parts of k α for the generalized golden ratios (Roberts' R_d).
        let alphas: [f32; 4] = match self.n() {
            1 => [0.618_034, 0.0, 0.0, 0.0],
            2 => [0.754_877_7, 0.569_840_3, 0.0, 0.0],
            3 => [0.819_172_5, 0.671_043_5, 0.549_700_5, 0.0],
            _ => [0.856_675_5, 0.733_892_7, 0.628_712_1, 0.538_604_2],
        };
        let n = 4096;
        let (mut e, mut e2) = (0.0f64, 0.0f64);
        for k in 0..n {
            let p: P4 = std::array::from_fn(|d| {
                if d < self.n() { 64.0 * ((0.5 + k as f64 * alphas[d] as f64).fract() as f32) } else { 0.0 }
            });
            let x = match self.feature {
                Feature::NSphereRadius => self.radius(p, inp.randomness),
                Feature::DistanceToEdge => self.edge(p, inp.randomness),
                _ => self.octave(p, &inp).0,
            } as f64;
            e += x;
            e2 += x * x;
        }
        let mean = e / n as f64;
        FeatureStats { mean: mean as f32, var: (e2 / n as f64 - mean * mean).max(0.0) as f32 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs() -> VoronoiInputs {
        VoronoiInputs {
            scale: 1.0,
            detail: 0.0,
            roughness: 0.5,
            lacunarity: 2.0,
            smoothness: 1.0,
            exponent: 0.5,
            randomness: 1.0,
        }
    }

    #[test]
    fn f1_is_at_most_f2_and_edges_are_inside_the_cell() {
        let f1 = Voronoi {
            dims: 3,
            feature: Feature::F1,
            metric: Metric::Euclidean,
            normalize: false,
            lattice: true,
        };
        let f2 = Voronoi { feature: Feature::F2, ..f1 };
        let edge = Voronoi { feature: Feature::DistanceToEdge, ..f1 };
        for k in 0..200 {
            let v = [0.37 * k as f32, 0.11 * k as f32 - 3.0, 1.3 - 0.07 * k as f32];
            let (a, b) = (f1.eval(v, 0.0, &inputs()), f2.eval(v, 0.0, &inputs()));
            assert!(a.distance <= b.distance && a.distance >= 0.0, "{a:?} {b:?}");
            let e = edge.eval(v, 0.0, &inputs()).distance;
            assert!((0.0..=a.distance.max(1.0)).contains(&e), "{e}");
        }
        // With no randomness every point sits at its cell's corner: F1 at a cell centre is √3/2.
        let inp = VoronoiInputs { randomness: 0.0, ..inputs() };
        let d = f1.eval([0.5, 0.5, 0.5], 0.0, &inp).distance;
        assert!((d - 0.75f32.sqrt()).abs() < 1e-6, "{d}");
    }

    #[test]
    fn a_wide_footprint_fades_to_the_measured_mean() {
        let v = Voronoi {
            dims: 2,
            feature: Feature::F1,
            metric: Metric::Euclidean,
            normalize: false,
            lattice: false,
        };
        let inp = inputs();
        let stats = v.stats(&inp);
        // F1 of a jittered grid in 2D averages about 0.4 of a cell.
        assert!((0.3..0.5).contains(&stats.mean), "{stats:?}");
        let fp = NoiseFootprint::from_sym3(&[400.0, 0.0, 0.0, 400.0, 0.0, 0.0], 1.0);
        let (out, var, cvar) = v.filtered([3.3, 1.7, 0.0], 0.0, &inp, &fp, stats);
        assert!((cvar - 1.0 / 12.0).abs() < 5e-3, "{cvar}");
        assert!((out.distance - stats.mean).abs() < 2e-3 && (var - stats.var).abs() < 0.05 * stats.var);
        assert!(out.color.iter().all(|c| (c - 0.5).abs() < 1e-2), "{out:?}");
    }
}
