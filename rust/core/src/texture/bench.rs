//! Inputs and loops for timing texture lookups without a benchmark framework: build a texture
//! and a batch of queries once, then time `run_*` over the batch (each returns a checksum so
//! the work cannot be optimized away). The release-mode timing is the `#[ignore]` test
//! `lookup_timings` in `rust/testkit/tests/suite/texture_filters.rs`.

use super::{Image, MipMap};
use covray_math::Vec2;
use covray_math::rng::Pcg32;
use covray_scene::WrapMode;
use std::sync::Arc;

/// One lookup: a uv point and its two uv derivatives.
#[derive(Clone, Copy, Debug)]
pub struct Query {
    /// Lookup point.
    pub st: Vec2,
    /// uv derivative along x.
    pub dst0: Vec2,
    /// uv derivative along y.
    pub dst1: Vec2,
}

/// A `size`×`size` pyramid of uniform noise in `channels` (1, 3 or 4) channels.
pub fn noise_mipmap(size: u32, channels: u32, seed: u64) -> MipMap {
    let mut rng = Pcg32::new(seed, 0x7e57);
    let data = (0..size * size * channels).map(|_| rng.next_f32()).collect();
    MipMap::new(Arc::new(Image::from_linear(size, size, channels, data).0))
}

/// `n` queries at random points and orientations whose Gaussian (σ = |d|/2) has major σ
/// `sigma_texels` and minor σ `sigma_texels / aniso`, in texels of a `size`-texel texture.
pub fn queries(n: usize, size: u32, sigma_texels: f32, aniso: f32, seed: u64) -> Vec<Query> {
    let mut rng = Pcg32::new(seed, 0x9e37);
    (0..n)
        .map(|_| {
            let st = Vec2::new(rng.next_f32(), rng.next_f32());
            let phi = std::f32::consts::PI * rng.next_f32();
            let e = Vec2::new(phi.cos(), phi.sin());
            let s = 2.0 * sigma_texels / size as f32;
            Query { st, dst0: e * s, dst1: e.perp() * (s / aniso) }
        })
        .collect()
}

/// `n` queries in scanline order over [0,1]² (as a camera sweeping a textured plane makes
/// them: neighbours share texels), each with the footprint shape of [`queries`] at an angle
/// that turns slowly along the sweep.
pub fn raster_queries(n: usize, size: u32, sigma_texels: f32, aniso: f32) -> Vec<Query> {
    let side = (n as f64).sqrt().ceil() as usize;
    let s = 2.0 * sigma_texels / size as f32;
    (0..n)
        .map(|i| {
            let st =
                Vec2::new(((i % side) as f32 + 0.5) / side as f32, ((i / side) as f32 + 0.5) / side as f32);
            let phi = std::f32::consts::PI * (st.x + st.y) * 0.5;
            let e = Vec2::new(phi.cos(), phi.sin());
            Query { st, dst0: e * s, dst1: e.perp() * (s / aniso) }
        })
        .collect()
}

/// Sum of the red channel of EWA lookups over `q`.
pub fn run_ewa(mip: &MipMap, q: &[Query], wrap: [WrapMode; 2]) -> f32 {
    q.iter().map(|q| mip.ewa(q.st, q.dst0, q.dst1, wrap)[0]).sum()
}

/// Sum of the red channel of trilinear lookups over `q`.
pub fn run_trilinear(mip: &MipMap, q: &[Query], wrap: [WrapMode; 2]) -> f32 {
    q.iter().map(|q| mip.trilinear(q.st, q.dst0, q.dst1, wrap)[0]).sum()
}

/// Sum of the red channel of level-0 bilinear lookups over `q` (the baseline).
pub fn run_bilinear(mip: &MipMap, q: &[Query], wrap: [WrapMode; 2]) -> f32 {
    q.iter().map(|q| mip.level(0).bilinear(q.st, wrap)[0]).sum()
}
