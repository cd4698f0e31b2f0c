//! Sample generators. Every random decision of an integrator draws the next dimension from a
//! [`Sampler`]; a sample's values depend only on (pixel, sample index, dimension, seed), so
//! images are identical for a seed whatever the thread count or tile order.
//!
//! [`Sampler::Sobol`] is a padded, Owen-scrambled Sobol sequence: each 1D or 2D request uses
//! the first one or two Sobol dimensions (a (0,2)-sequence in base 2), Owen-scrambled and with
//! the sample index shuffled by a hash of the dimension, which decorrelates dimensions (Burley,
//! "Practical Hash-based Owen Scrambling", JCGT 9(4), 2020, §4 and §5; the padding idea is
//! Kollig & Keller 2002).

use covray_math::Vec2;
use covray_math::rng::{Pcg32, hash_words, mix64, u32_to_unit_f32};

/// Direction numbers of Sobol dimension 1 (primitive polynomial x + 1, m_k from
/// m_k = 2 m_{k-1} ⊕ m_{k-1}), left-aligned in 32 bits.
const SOBOL_DIM1: [u32; 32] = {
    let mut v = [0u32; 32];
    let mut m: u64 = 1;
    let mut k = 0;
    while k < 32 {
        v[k] = (m as u32) << (31 - k);
        m = (m << 1) ^ m;
        k += 1;
    }
    v
};

/// `SOBOL_DIM1_BYTES[b][v]`: the XOR of the direction numbers selected by byte `b` of the index
/// having value `v`, **bit-reversed**, so a point costs four table reads instead of a loop over
/// 32 bits, and comes out in the reversed form the Owen scramble works in.
static SOBOL_DIM1_BYTES: [[u32; 256]; 4] = {
    let mut t = [[0u32; 256]; 4];
    let mut b = 0;
    while b < 4 {
        let mut v = 0;
        while v < 256 {
            let mut x = 0u32;
            let mut bit = 0;
            while bit < 8 {
                if v & (1 << bit) != 0 {
                    x ^= SOBOL_DIM1[b * 8 + bit].reverse_bits();
                }
                bit += 1;
            }
            t[b][v] = x;
            v += 1;
        }
        b += 1;
    }
    t
};

/// Sobol dimension 1 of `index`, bit-reversed.
#[inline(always)]
fn sobol_dim1_reversed(index: u32) -> u32 {
    let [b0, b1, b2, b3] = index.to_le_bytes();
    SOBOL_DIM1_BYTES[0][b0 as usize]
        ^ SOBOL_DIM1_BYTES[1][b1 as usize]
        ^ SOBOL_DIM1_BYTES[2][b2 as usize]
        ^ SOBOL_DIM1_BYTES[3][b3 as usize]
}

/// Laine-Karras style hash permutation with Burley's improved constants (JCGT 2020, §3).
#[inline(always)]
fn lk_permute(mut x: u32, seed: u32) -> u32 {
    x = x.wrapping_add(seed);
    x ^= x.wrapping_mul(0x6c50_b47c);
    x ^= x.wrapping_mul(0xb82f_1e52);
    x ^= x.wrapping_mul(0xc7af_e638);
    x ^= x.wrapping_mul(0x8d22_f6e6);
    x
}

/// [`owen_scramble`] of a sample index given bit-reversed: `owen_scramble(i, seed) ==
/// owen_scramble_index(i.reverse_bits(), seed)`.
#[inline(always)]
fn owen_scramble_index(index_reversed: u32, seed: u32) -> u32 {
    lk_permute(index_reversed, seed).reverse_bits()
}

/// Nested uniform (Owen) scramble of a 32-bit fixed-point value (the definition; the sampler
/// uses [`owen_scramble_index`] and [`owen_scramble_reversed`], which skip reversals).
#[cfg(test)]
#[inline(always)]
fn owen_scramble(x: u32, seed: u32) -> u32 {
    lk_permute(x.reverse_bits(), seed).reverse_bits()
}

/// Owen scramble of a value given bit-reversed (saves a reversal: Sobol dimension 0 of `i` is
/// `i.reverse_bits()`, so its reversed form is `i` itself).
#[inline(always)]
fn owen_scramble_reversed(x_reversed: u32, seed: u32) -> u32 {
    lk_permute(x_reversed, seed).reverse_bits()
}

/// The samplers covray offers.
#[derive(Clone, Debug)]
pub enum Sampler {
    /// Padded Owen-scrambled Sobol.
    Sobol {
        /// Hash of (seed, pixel).
        pixel_seed: u64,
        /// Sample index within the pixel, bit-reversed: the form the index scramble starts
        /// from, reversed once per sample instead of once per dimension.
        index_reversed: u32,
        /// Next dimension.
        dim: u32,
    },
    /// Independent uniform numbers, one PCG stream per (pixel, sample).
    Independent(Pcg32),
}

impl Sampler {
    /// The sampler for sample `index` of pixel (x, y).
    #[inline]
    pub fn new(kind: covray_scene::SamplerKind, seed: u64, px: u32, py: u32, index: u32) -> Self {
        let pixel_seed = hash_words(&[seed, px as u64, py as u64]);
        match kind {
            covray_scene::SamplerKind::Sobol => {
                Sampler::Sobol { pixel_seed, index_reversed: index.reverse_bits(), dim: 0 }
            }
            covray_scene::SamplerKind::Independent => {
                Sampler::Independent(Pcg32::new(mix64(pixel_seed ^ index as u64), pixel_seed))
            }
        }
    }

    #[inline(always)]
    fn dim_seeds(pixel_seed: u64, dim: u32) -> (u32, u32, u32) {
        let h = mix64(pixel_seed ^ (dim as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
        let h2 = mix64(h);
        (h as u32, (h >> 32) as u32, h2 as u32)
    }

    /// The next value in [0, 1).
    #[inline]
    pub fn get_1d(&mut self) -> f32 {
        match self {
            Sampler::Sobol { pixel_seed, index_reversed, dim } => {
                let (s_index, s0, _) = Self::dim_seeds(*pixel_seed, *dim);
                *dim += 1;
                let i = owen_scramble_index(*index_reversed, s_index);
                u32_to_unit_f32(owen_scramble_reversed(i, s0))
            }
            Sampler::Independent(r) => r.next_f32(),
        }
    }

    /// The next point in [0, 1)².
    #[inline]
    pub fn get_2d(&mut self) -> Vec2 {
        match self {
            Sampler::Sobol { pixel_seed, index_reversed, dim } => {
                let (s_index, s0, s1) = Self::dim_seeds(*pixel_seed, *dim);
                *dim += 1;
                let i = owen_scramble_index(*index_reversed, s_index);
                Vec2::new(
                    u32_to_unit_f32(owen_scramble_reversed(i, s0)),
                    u32_to_unit_f32(owen_scramble_reversed(sobol_dim1_reversed(i), s1)),
                )
            }
            Sampler::Independent(r) => Vec2::new(r.next_f32(), r.next_f32()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use covray_scene::SamplerKind;

    #[test]
    fn sobol_dim1_matches_known_direction_numbers() {
        assert_eq!(&SOBOL_DIM1[..4], &[0x8000_0000, 0xc000_0000, 0xa000_0000, 0xf000_0000]);
        assert_eq!(SOBOL_DIM1[4], 0x8800_0000);
        // The byte tables agree with the bit-by-bit definition.
        for index in [0u32, 1, 2, 3, 255, 256, 0xdead_beef, u32::MAX] {
            let slow = (0..32).filter(|k| index >> k & 1 == 1).fold(0, |x, k| x ^ SOBOL_DIM1[k]);
            assert_eq!(sobol_dim1_reversed(index), slow.reverse_bits(), "{index:#x}");
        }
    }

    /// The first 2^k points of each 2D dimension are stratified: one point per elementary
    /// interval of every shape (a (0, k, 2)-net), before and after scrambling.
    #[test]
    fn sobol_2d_is_a_net_in_every_dimension() {
        let k = 8u32;
        let n = 1u32 << k;
        for dim_skip in 0..5 {
            for shape in 0..=k {
                let (bx, by) = (1u32 << shape, 1u32 << (k - shape));
                let mut seen = vec![false; n as usize];
                for i in 0..n {
                    let mut s = Sampler::new(SamplerKind::Sobol, 3, 5, 7, i);
                    for _ in 0..dim_skip {
                        s.get_2d();
                    }
                    let p = s.get_2d();
                    let cell = (p.y * by as f32) as u32 * bx + (p.x * bx as f32) as u32;
                    assert!(!seen[cell as usize], "dim {dim_skip} shape {bx}x{by}: two points in a cell");
                    seen[cell as usize] = true;
                }
            }
        }
    }

    #[test]
    fn dimensions_and_pixels_are_decorrelated() {
        // Correlation between consecutive 1D dimensions over many samples is near zero.
        let n = 4096;
        let (mut sxy, mut sx, mut sy) = (0.0f64, 0.0f64, 0.0f64);
        for i in 0..n {
            let mut s = Sampler::new(SamplerKind::Sobol, 0, 1, 2, i);
            let a = s.get_1d() as f64;
            let b = s.get_1d() as f64;
            sxy += a * b;
            sx += a;
            sy += b;
        }
        let nf = n as f64;
        let cov = sxy / nf - (sx / nf) * (sy / nf);
        assert!(cov.abs() < 0.01, "cov {cov}");
        let a = Sampler::new(SamplerKind::Sobol, 0, 1, 2, 0).get_1d();
        let b = Sampler::new(SamplerKind::Sobol, 0, 2, 1, 0).get_1d();
        assert_ne!(a, b);
    }

    /// The values are those of the defining formulas: the index Owen-scrambled per dimension,
    /// then Sobol dimensions 0 and 1 of it, each Owen-scrambled with its own seed.
    #[test]
    fn values_follow_the_defining_formulas() {
        for (px, py) in [(0u32, 0u32), (17, 3), (255, 254)] {
            let pixel_seed = hash_words(&[42, px as u64, py as u64]);
            for index in [0u32, 1, 2, 7, 64, 1023, 65_537, u32::MAX] {
                let mut s = Sampler::new(SamplerKind::Sobol, 42, px, py, index);
                for dim in 0..40u32 {
                    let (s_index, s0, s1) = Sampler::dim_seeds(pixel_seed, dim);
                    let i = owen_scramble(index, s_index);
                    let x = u32_to_unit_f32(owen_scramble(i.reverse_bits(), s0));
                    if dim % 3 == 0 {
                        assert_eq!(s.get_1d(), x, "pixel ({px}, {py}) index {index} dim {dim}");
                    } else {
                        let y = u32_to_unit_f32(owen_scramble(sobol_dim1_reversed(i).reverse_bits(), s1));
                        assert_eq!(s.get_2d(), Vec2::new(x, y), "pixel ({px}, {py}) index {index} dim {dim}");
                    }
                }
            }
        }
    }

    #[test]
    fn same_inputs_same_values() {
        for kind in [SamplerKind::Sobol, SamplerKind::Independent] {
            let mut a = Sampler::new(kind, 9, 3, 4, 17);
            let mut b = Sampler::new(kind, 9, 3, 4, 17);
            for _ in 0..10 {
                assert_eq!(a.get_2d(), b.get_2d());
                assert_eq!(a.get_1d(), b.get_1d());
            }
        }
    }
}
