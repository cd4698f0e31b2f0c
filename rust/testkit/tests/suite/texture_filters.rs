//! Prefiltered texture lookups: the mip pyramid, trilinear and EWA filtering against brute
//! force, wrap modes, and bad footprints.
//!
//! # The EWA accuracy metric and its tolerance
//!
//! A footprint stands for the Gaussian N(st, Σ), Σ = ¼(d₀d₀ᵀ + d₁d₁ᵀ) in uv. The reference is
//! E[f(x)], x ~ N(st, Σ), with f the bilinear reconstruction of level 0 (`Image::bilinear`), by
//! dense quadrature. On a white-noise texture the error of a linear filter is its per-texel
//! weights' L2 distance to the ideal ones, times the noise σ; dividing the RMS error over many
//! points by the RMS spread of the reference around the texture mean gives
//! ε = ‖k_filter − k_ideal‖ / ‖k_ideal‖, a number that does not depend on the footprint's size.
//!
//! What the filter approximates, and the tolerance that follows (`tolerance` below):
//! - on level 0, the ideal kernel up to replacing level 0's bilinear tent by a Gaussian of the
//!   same variance, truncation at 3σ (1.1% of the mass, L2 share e^{−4.5} ≈ 0.011) and a
//!   256-entry weight table (±0.9% per weight). The tent term, measured on this texture, is at
//!   most 0.06 for σ_major ≥ 0.5 texel: a floor of 0.08;
//! - on a coarser level l, every texel is the mean of a 2^l × 2^l block, so any filter of level
//!   l has block-constant weights; the best such fit to a Gaussian of σ_l level-l texels
//!   misses it by ε ≈ 1/(√12 σ_l) (a staircase of a 2D Gaussian). The lerp between levels l
//!   and l + 1 weights the two staircases by (1 − t) and t; they lie on different block grids,
//!   so they add in quadrature, and so does the level-0 floor;
//! - ×1.4 on that estimate: the staircase figure is asymptotic (it is ~10% high at σ_l = 1)
//!   and ε from 64 points spreads by ~9% (1σ).
//!
//! The suite also runs every configuration with the bugs a filter can have — the footprint
//! scaled 2×, its rotation mirrored (the v flip lost), its axes swapped — and requires each to
//! break the tolerance: on this metric they score 0.44–1.7 against a tolerance of at most 0.42
//! in the mip regime and 0.11 on level 0. Injected into the filter code, the lost v flip, the
//! 2× scale, swapped axes, a level off by one and a missing or pbrt-style (+¼ texel²)
//! reconstruction term each fail this suite; a missing lerp fails the continuity test.

use covray_core::scene::Scene;
use covray_core::texture::bench::{
    Query, noise_mipmap, queries, raster_queries, run_bilinear, run_ewa, run_trilinear,
};
use covray_core::texture::{
    EWA_BILINEAR_SIGMA, EWA_MAX_ANISOTROPY, EWA_MINOR_TEXELS, Image, ImageTexture, MipMap, TexCtx, Texture,
    UvCovariance, downsample,
};
use covray_math::Vec2;
use covray_math::rng::Pcg32;
use covray_scene::{
    ColorInput, ColorSpace, ImageSource, TexFilter, TextureDesc, WrapMode, from_json_str, identity16,
    to_json_string,
};
use covray_testkit::scenes::{camera_scene, diffuse, instance, quad};
use std::sync::Arc;

const POINTS: usize = 64;

fn noise(w: u32, h: u32, channels: u32, seed: u64) -> Image {
    let mut rng = Pcg32::new(seed, 11);
    let data = (0..w * h * channels).map(|_| rng.next_f32()).collect();
    Image::from_linear(w, h, channels, data).0
}

fn mean(img: &Image, ch: usize) -> f64 {
    let c = img.channels as usize;
    img.data.iter().skip(ch).step_by(c).map(|&v| v as f64).sum::<f64>() / (img.width * img.height) as f64
}

/// E[f(x)], x ~ N(st, cov) in uv, f = `img.bilinear` (channel 0), by the midpoint rule on a grid
/// aligned with the cells between texel centres (k × k points per cell), where f is exactly
/// bilinear. The midpoint rule then errs only through the Gaussian's curvature and the product
/// ∇f·∇g, a relative error ≈ 1/(12 σ k²) on noise: k = ⌈4/σ_min⌉ keeps it under 2%. Works on
/// uv and Σ⁻¹ directly (no eigenvectors, no v flip of its own) so as to share nothing with the
/// filter.
fn reference(img: &Image, st: Vec2, cov: UvCovariance, wrap: [WrapMode; 2]) -> f64 {
    let (w, h) = (img.width as f64, img.height as f64);
    let det = cov.uu * cov.vv - cov.uv * cov.uv;
    let (ia, ib, ic) = (cov.vv / det, -cov.uv / det, cov.uu / det);
    // Smallest σ in texels, from the texel-space covariance's eigenvalues.
    let (ta, tb, tc) = (cov.uu * w * w, cov.uv * w * h, cov.vv * h * h);
    let tmax = 0.5 * (ta + tc) + (0.25 * (ta - tc) * (ta - tc) + tb * tb).sqrt();
    let smin_texels = ((ta * tc - tb * tb) / tmax).max(0.0).sqrt();
    let k = ((4.0 / smin_texels).ceil() as i64).clamp(1, 16);
    // Texel-space (x right, y down, centres at i + 0.5) box of ±4σ.
    let (cx, cy) = (st.x as f64 * w, (1.0 - st.y as f64) * h);
    let (ex, ey) = (4.0 * cov.uu.sqrt() * w, 4.0 * cov.vv.sqrt() * h);
    let (i0, i1) = ((cx - ex - 0.5).floor() as i64, (cx + ex - 0.5).ceil() as i64);
    let (j0, j1) = ((cy - ey - 0.5).floor() as i64, (cy + ey - 0.5).ceil() as i64);
    let (mut sum, mut wsum) = (0.0f64, 0.0f64);
    for j in j0..=j1 {
        for m in 0..k {
            let y = j as f64 + 0.5 + (m as f64 + 0.5) / k as f64;
            let dv = -(y - cy) / h;
            for i in i0..=i1 {
                for n in 0..k {
                    let x = i as f64 + 0.5 + (n as f64 + 0.5) / k as f64;
                    let du = (x - cx) / w;
                    let r2 = ia * du * du + 2.0 * ib * du * dv + ic * dv * dv;
                    if r2 < 16.0 {
                        let g = (-0.5 * r2).exp();
                        let q = Vec2::new((x / w) as f32, (1.0 - y / h) as f32);
                        sum += g * img.bilinear(q, wrap)[0] as f64;
                        wsum += g;
                    }
                }
            }
        }
    }
    sum / wsum
}

/// The uv covariance of a Gaussian with σs given in level-0 texels along a direction `deg`
/// degrees from +u towards +v (uv space, v up).
fn cov_texels(img: &Image, s_major: f64, s_minor: f64, deg: f64) -> UvCovariance {
    let (c, s) = (deg.to_radians().cos(), deg.to_radians().sin());
    let (w, h) = (img.width as f64, img.height as f64);
    let (a, b) = (s_major * s_major, s_minor * s_minor);
    // Texel units along the texel axes, then to uv (the v axis keeps its direction in uv).
    UvCovariance {
        uu: (a * c * c + b * s * s) / (w * w),
        uv: (a - b) * c * s / (w * h),
        vv: (a * s * s + b * c * c) / (h * h),
    }
}

/// ε (module docs) of the EWA lookups at `pts` for footprint `cov`, against the reference for
/// `ref_cov`; the references are cached by the caller.
fn epsilon(mip: &MipMap, pts: &[Vec2], refs: &[f64], mu: f64, cov: UvCovariance, wrap: [WrapMode; 2]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for (&p, &r) in pts.iter().zip(refs) {
        let e = mip.ewa_cov(p, &cov, wrap)[0] as f64;
        num += (e - r) * (e - r);
        den += (r - mu) * (r - mu);
    }
    (num / den).sqrt()
}

/// The tolerance of the module docs for footprint `cov` on `mip`. The levels are the ones the
/// filter is specified to use (lod = log2(σ_minor / EWA_MINOR_TEXELS) after the eccentricity
/// clamp), worked out here rather than asked of the filter, so that a wrong level cannot
/// loosen its own tolerance.
fn tolerance(mip: &MipMap, cov: UvCovariance) -> f64 {
    let base = mip.level(0);
    // Minor σ in level-0 texels.
    let (hi, lo, _) = UvCovariance {
        uu: cov.uu * (base.width as f64).powi(2),
        uv: cov.uv * base.width as f64 * base.height as f64,
        vv: cov.vv * (base.height as f64).powi(2),
    }
    .eigen();
    let smin = lo.max(hi / (EWA_MAX_ANISOTROPY * EWA_MAX_ANISOTROPY)).sqrt();
    let lod = (smin / EWA_MINOR_TEXELS).log2().clamp(0.0, (mip.levels() - 1) as f64);
    let l = lod.floor() as usize;
    let t = lod - l as f64;
    let stair = |level: usize| {
        if level == 0 || level >= mip.levels() {
            return 0.0;
        }
        let img = mip.level(level);
        let scale =
            ((img.width as f64 / base.width as f64) * (img.height as f64 / base.height as f64)).sqrt();
        1.0 / (12f64.sqrt() * smin * scale)
    };
    let (f, c) = ((1.0 - t) * stair(l), if t > 0.0 { t * stair(l + 1) } else { 0.0 });
    1.4 * (0.08f64 * 0.08 + f * f + c * c).sqrt()
}

fn points(n: usize, seed: u64, lo: f32, hi: f32) -> Vec<Vec2> {
    let mut rng = Pcg32::new(seed, 5);
    (0..n).map(|_| Vec2::new(lo + (hi - lo) * rng.next_f32(), lo + (hi - lo) * rng.next_f32())).collect()
}

/// Runs every (σ_major, anisotropy, angle) configuration on one texture and wrap mode; checks
/// the filter passes and the injected bugs fail.
fn ewa_suite(img: &Image, wrap: [WrapMode; 2], configs: &[(f64, f64, f64)], pts: &[Vec2], label: &str) {
    let mip = MipMap::new(Arc::new(img.clone()));
    let mu = mean(img, 0);
    let mut report = String::new();
    let mut failures = Vec::new();
    for &(smaj, aniso, deg) in configs {
        let cov = cov_texels(img, smaj, smaj / aniso, deg);
        let refs: Vec<f64> = pts.iter().map(|&p| reference(img, p, cov, wrap)).collect();
        let tol = tolerance(&mip, cov);
        let eps = epsilon(&mip, pts, &refs, mu, cov, wrap);
        let mut line = format!("{label} σ={smaj:6.2} {aniso}:1 @{deg}°: ε={eps:.3} tol={tol:.3}");
        if !(eps <= tol) {
            failures.push(format!("{line}  FILTER OUT OF TOLERANCE"));
        }
        let mut bugs = vec![("2x", cov_texels(img, 2.0 * smaj, 2.0 * smaj / aniso, deg))];
        if aniso > 1.0 {
            bugs.push(("mirrored", cov_texels(img, smaj, smaj / aniso, -deg)));
            bugs.push(("swapped", cov_texels(img, smaj, smaj / aniso, deg + 90.0)));
        }
        for (name, bad) in bugs {
            let e = epsilon(&mip, pts, &refs, mu, bad, wrap);
            line += &format!(" {name}={e:.2}");
            if !(e > tol) {
                failures.push(format!("{line}  BUG `{name}` NOT CAUGHT"));
            }
        }
        report += &line;
        report.push('\n');
    }
    println!("{report}");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// σ_major from 1/2 texel to 64 texels in half-octave steps.
fn sigmas() -> Vec<f64> {
    (0..=12).map(|k| 0.5 * 2f64.powf(k as f64 / 2.0)).collect()
}

#[test]
fn ewa_matches_gaussian_isotropic() {
    let img = noise(512, 512, 1, 1);
    let configs: Vec<_> = sigmas().into_iter().map(|s| (s, 1.0, 0.0)).collect();
    ewa_suite(&img, [WrapMode::Repeat; 2], &configs, &points(POINTS, 2, 0.0, 1.0), "iso");
}

#[test]
fn ewa_matches_gaussian_anisotropic() {
    let img = noise(512, 512, 1, 3);
    // 8:1 at 30° (minor 1/16 to 8 texels) and 4:1 at −60°.
    let mut configs: Vec<_> = sigmas().into_iter().skip(1).map(|s| (s, 8.0, 30.0)).collect();
    configs.extend(sigmas().into_iter().step_by(2).map(|s| (s, 4.0, -60.0)));
    ewa_suite(&img, [WrapMode::Repeat; 2], &configs, &points(POINTS, 4, 0.0, 1.0), "aniso");
}

#[test]
fn ewa_matches_gaussian_on_odd_sizes_and_at_borders() {
    // Non-power-of-two levels (ceil halving, fractional box weights) and a non-square texel.
    let img = noise(384, 160, 1, 5);
    let configs = [(0.7, 1.0, 0.0), (3.0, 1.0, 0.0), (6.0, 4.0, 20.0), (12.0, 1.0, 0.0), (20.0, 8.0, 75.0)];
    ewa_suite(&img, [WrapMode::Repeat; 2], &configs, &points(POINTS, 6, 0.0, 1.0), "384x160");
    // Lookups within a few σ of the borders, where the ellipse wraps or mirrors.
    let img = noise(256, 256, 1, 7);
    let near: Vec<Vec2> =
        points(POINTS, 8, -0.03, 0.03).into_iter().map(|p| p.rem_euclid(Vec2::ONE)).collect();
    let configs = [(0.7, 1.0, 0.0), (2.0, 8.0, 30.0), (4.0, 1.0, 0.0), (10.0, 4.0, 45.0)];
    ewa_suite(&img, [WrapMode::Repeat; 2], &configs, &near, "repeat border");
    ewa_suite(&img, [WrapMode::Mirror; 2], &configs, &near, "mirror border");
    // Clamp only where level 0 is used: a coarser level clamps to its own border texels, the
    // means of edge blocks, while the exact filter of the clamped level 0 smears its single
    // edge texels (ε ≈ 0.5–0.7 at σ = 4–10 texels here). That part of the border is smoother
    // than exact, as with pbrt's per-level clamping.
    let level0 = [(0.7, 1.0, 0.0), (2.0, 8.0, 30.0), (1.0, 2.0, 60.0)];
    ewa_suite(&img, [WrapMode::Clamp, WrapMode::Repeat], &level0, &near, "clamp/repeat border");
    ewa_suite(&img, [WrapMode::Clamp; 2], &level0, &near, "clamp border");
}

// ---- Pyramid ----

fn sizes(mip: &MipMap) -> Vec<(u32, u32)> {
    (0..mip.levels()).map(|l| (mip.level(l).width, mip.level(l).height)).collect()
}

#[test]
fn pyramid_level_sizes() {
    let m = |w, h| MipMap::new(Arc::new(noise(w, h, 1, 9)));
    assert_eq!(sizes(&m(256, 256)).len(), 9);
    assert_eq!(sizes(&m(256, 256))[8], (1, 1));
    assert_eq!(sizes(&m(37, 23)), vec![(37, 23), (19, 12), (10, 6), (5, 3), (3, 2), (2, 1), (1, 1)]);
    assert_eq!(sizes(&m(1, 5)), vec![(1, 5), (1, 3), (1, 2), (1, 1)]);
    assert_eq!(sizes(&m(1, 1)), vec![(1, 1)]);
    assert_eq!(sizes(&m(512, 4)).len(), 10);
}

#[test]
fn pyramid_keeps_the_mean_at_every_level() {
    for (w, h, c) in [(256, 256, 1), (37, 23, 3), (1, 5, 4), (129, 2, 1)] {
        let img = noise(w, h, c, 10);
        let mip = MipMap::new(Arc::new(img.clone()));
        for ch in 0..c as usize {
            let m0 = mean(&img, ch);
            for l in 1..mip.levels() {
                let ml = mean(mip.level(l), ch);
                assert!((ml - m0).abs() < 2e-6, "{w}x{h} ch {ch} level {l}: {ml} vs {m0}");
            }
        }
    }
}

#[test]
fn pyramid_even_levels_are_exact_two_by_two_means() {
    let img = noise(8, 4, 3, 12);
    let d = downsample(&img);
    assert_eq!((d.width, d.height), (4, 2));
    for y in 0..2 {
        for x in 0..4 {
            let want: Vec<f32> = (0..3)
                .map(|c| {
                    0.25 * [(0, 0), (1, 0), (0, 1), (1, 1)]
                        .iter()
                        .map(|&(i, j)| img.texel(2 * x + i, 2 * y + j)[c])
                        .sum::<f32>()
                })
                .collect();
            let got = d.texel(x, y);
            for c in 0..3 {
                assert!((got[c] - want[c]).abs() < 1e-6, "({x},{y}) ch {c}: {} vs {}", got[c], want[c]);
            }
        }
    }
    // Odd: 3 → 2 texels, each the area mean of 1.5 input texels.
    let d = downsample(&Image::from_linear(3, 1, 1, vec![3.0, 6.0, 9.0]).0);
    assert!((d.data[0] - 4.0).abs() < 1e-6 && (d.data[1] - 8.0).abs() < 1e-6, "{:?}", d.data);
}

/// On a coarse level, a lookup at a texture edge blends that level's border texels as the wrap
/// mode says (the pyramid is wrap-independent; wrap applies per level at lookup).
#[test]
fn wrap_modes_at_the_borders_of_coarse_levels() {
    let img = noise(64, 64, 1, 13);
    let mip = MipMap::new(Arc::new(img));
    let l = 3usize;
    let lv = mip.level(l);
    let n = lv.width;
    // A footprint of exactly 2^l texels: trilinear lod = l, one bilinear lookup on level l.
    let d = Vec2::new((1u32 << l) as f32 / 64.0, 0.0);
    assert_eq!(mip.trilinear_lod(d, Vec2::ZERO), l as f32);
    // u = 0 is halfway between the last and the first column; v at row 2's centre.
    let v = 1.0 - 2.5 / n as f32;
    let st = Vec2::new(0.0, v);
    let (first, last) = (lv.texel(0, 2)[0], lv.texel(n - 1, 2)[0]);
    let at = |wrap| mip.trilinear(st, d, Vec2::ZERO, [wrap, WrapMode::Clamp])[0];
    assert!((at(WrapMode::Repeat) - 0.5 * (first + last)).abs() < 1e-6);
    assert!((at(WrapMode::Clamp) - first).abs() < 1e-6);
    assert!((at(WrapMode::Mirror) - first).abs() < 1e-6);
}

/// EWA with Repeat is invariant under rolling the texture by half its size (a multiple of
/// every block size), which sends border lookups through the wrapped path and interior ones
/// through the direct path; Mirror is invariant under flipping the texture in u.
#[test]
fn ewa_wrap_symmetries() {
    let (w, h) = (128u32, 64u32);
    let img = noise(w, h, 3, 14);
    let roll = |img: &Image, dx: u32| {
        let mut data = Vec::with_capacity(img.data.len());
        for y in 0..h {
            for x in 0..w {
                data.extend_from_slice(&img.texel((x + dx) % w, y)[..3]);
            }
        }
        Image::from_linear(w, h, 3, data).0
    };
    let flip = |img: &Image| {
        let mut data = Vec::with_capacity(img.data.len());
        for y in 0..h {
            for x in 0..w {
                data.extend_from_slice(&img.texel(w - 1 - x, y)[..3]);
            }
        }
        Image::from_linear(w, h, 3, data).0
    };
    let a = MipMap::new(Arc::new(img.clone()));
    let rolled = MipMap::new(Arc::new(roll(&img, w / 2)));
    let flipped = MipMap::new(Arc::new(flip(&img)));
    for (i, p) in points(40, 15, 0.0, 1.0).into_iter().enumerate() {
        let s = 0.5 * 2f32.powi(i as i32 % 8) / w as f32;
        let phi = i as f32 * 0.7;
        let d0 = Vec2::new(phi.cos(), phi.sin()) * s * 2.0;
        let d1 = Vec2::new(-phi.sin(), phi.cos()) * s * 0.5;
        let x = a.ewa(p, d0, d1, [WrapMode::Repeat; 2]);
        let y = rolled.ewa(Vec2::new((p.x + 0.5).fract(), p.y), d0, d1, [WrapMode::Repeat; 2]);
        let mirror = |v: Vec2| Vec2::new(-v.x, v.y);
        let m0 = a.ewa(p, d0, d1, [WrapMode::Mirror; 2]);
        let m1 = flipped.ewa(Vec2::new(1.0 - p.x, p.y), mirror(d0), mirror(d1), [WrapMode::Mirror; 2]);
        for c in 0..3 {
            assert!((x[c] - y[c]).abs() < 2e-4, "repeat {i} {p:?}: {x:?} vs {y:?}");
            assert!((m0[c] - m1[c]).abs() < 2e-4, "mirror {i} {p:?}: {m0:?} vs {m1:?}");
        }
    }
}

// ---- Trilinear ----

#[test]
fn trilinear_level_is_log2_of_the_footprint_in_texels() {
    let mip = MipMap::new(Arc::new(noise(256, 128, 1, 16)));
    let (w, h) = (256.0f32, 128.0f32);
    for texels in [0.25f32, 1.0, 1.5, 2.0, 3.0, 8.0, 100.0, 256.0] {
        let want = texels.log2().clamp(0.0, 8.0);
        for phi in [0.0f32, 0.4, 1.3, 2.9] {
            // `texels` long in texel space at angle phi, the other axis shorter.
            let t = Vec2::new(phi.cos(), phi.sin()) * texels;
            let d0 = Vec2::new(t.x / w, t.y / h);
            let d1 = Vec2::new(-t.y / w, t.x / h) * 0.3;
            let lod = mip.trilinear_lod(d0, d1);
            assert!((lod - want).abs() < 1e-5, "{texels} texels at {phi}: lod {lod} vs {want}");
            assert_eq!(mip.trilinear_lod(d1, d0), lod);
        }
    }
    assert_eq!(mip.trilinear_lod(Vec2::new(1e6, 0.0), Vec2::ZERO), 8.0);
    // Between levels: the lerp of the two bilinear lookups.
    let st = Vec2::new(0.3, 0.7);
    let d = Vec2::new(2f32.powf(2.25) / w, 0.0);
    let got = mip.trilinear(st, d, Vec2::ZERO, [WrapMode::Repeat; 2])[0];
    let (a, b) = (
        mip.level(2).bilinear(st, [WrapMode::Repeat; 2])[0],
        mip.level(3).bilinear(st, [WrapMode::Repeat; 2])[0],
    );
    assert!((got - (0.75 * a + 0.25 * b)).abs() < 1e-6, "{got} vs {a} {b}");
}

#[test]
fn constant_textures_stay_constant_at_every_level() {
    let v = [0.2f32, 0.55, 0.9];
    let img = Image::from_linear(37, 23, 3, v.iter().copied().cycle().take(37 * 23 * 3).collect()).0;
    let mip = MipMap::new(Arc::new(img));
    for p in points(20, 17, -1.0, 2.0) {
        for k in -3..10 {
            let s = 2f32.powf(k as f32 * 0.7) / 37.0;
            for wrap in [WrapMode::Repeat, WrapMode::Clamp, WrapMode::Mirror] {
                let d0 = Vec2::new(s, 0.3 * s);
                let d1 = Vec2::new(-0.1 * s, 0.5 * s);
                for got in [mip.trilinear(p, d0, d1, [wrap; 2]), mip.ewa(p, d0, d1, [wrap; 2])] {
                    for c in 0..3 {
                        assert!((got[c] - v[c]).abs() < 1e-5, "{p:?} s {s}: {got:?}");
                    }
                    assert!((got[3] - 1.0).abs() < 1e-6);
                }
            }
        }
    }
}

#[test]
fn checker_mean_is_kept_at_coarse_levels() {
    // A one-texel checker of 0 and 1: every level from 1 up is exactly 0.5.
    let (w, h) = (64u32, 32u32);
    let data = (0..w * h).map(|i| ((i % w + i / w) % 2) as f32).collect();
    let mip = MipMap::new(Arc::new(Image::from_linear(w, h, 1, data).0));
    for l in 1..mip.levels() {
        assert!(mip.level(l).data.iter().all(|&v| (v - 0.5).abs() < 1e-6), "level {l}");
    }
    for p in points(50, 18, 0.0, 1.0) {
        for texels in [2.0f32, 3.0, 10.0, 64.0] {
            let d = Vec2::new(texels / w as f32, 0.0);
            let t = mip.trilinear(p, d, Vec2::ZERO, [WrapMode::Repeat; 2])[0];
            assert!((t - 0.5).abs() < 1e-6, "trilinear {texels}: {t}");
        }
        // EWA from its first coarse level on (σ_minor ≥ 2 texels).
        let d = Vec2::new(4.0 / w as f32, 0.0);
        let e = mip.ewa(p, d, Vec2::new(0.0, 4.0 / h as f32), [WrapMode::Repeat; 2])[0];
        assert!((e - 0.5).abs() < 1e-5, "ewa: {e}");
    }
    // Between level 0 and 1 the spatial mean is still 0.5.
    let d = Vec2::new(1.5 / w as f32, 0.0);
    let n = 64;
    let mut sum = 0.0;
    for j in 0..n {
        for i in 0..n {
            let st = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
            sum += mip.trilinear(st, d, Vec2::ZERO, [WrapMode::Repeat; 2])[0] as f64;
        }
    }
    assert!((sum / (n * n) as f64 - 0.5).abs() < 1e-6, "{}", sum / (n * n) as f64);
}

// ---- EWA levels and clamps ----

#[test]
fn ewa_level_follows_the_minor_axis() {
    let mip = MipMap::new(Arc::new(noise(256, 256, 1, 19)));
    let res = 256.0f32;
    for (major, minor, want) in [
        (4.0f32, 4.0f32, 2.0f32), // σ 2 texels → lod log2(2 / 1) = 1
        (16.0, 4.0, 1.0),
        (16.0, 8.0, 2.0),
        (64.0, 2.0, 2.0), // 32:1 widened to 8:1: minor σ 32/8 = 4 → lod 2
        (2.0, 2.0, 0.0),
        (1e6, 1e6, 8.0),
    ] {
        let lod = mip.ewa_lod(Vec2::new(major / res, 0.0), Vec2::new(0.0, minor / res));
        let want = if want == 2.0 && major == 4.0 { 1.0 } else { want };
        assert!((lod - want).abs() < 1e-5, "|d| {major} x {minor}: lod {lod} vs {want}");
    }
    assert_eq!(EWA_MINOR_TEXELS, 1.0);
    // Under EWA_BILINEAR_SIGMA: bilinear, exactly.
    let st = Vec2::new(0.31, 0.77);
    let d = Vec2::new(2.0 * 0.9 * EWA_BILINEAR_SIGMA as f32 / res, 0.0);
    assert_eq!(
        mip.ewa(st, d, d.perp(), [WrapMode::Repeat; 2]),
        mip.level(0).bilinear(st, [WrapMode::Repeat; 2])
    );
}

#[test]
fn ewa_clamps_eccentricity_to_eight() {
    let img = noise(256, 256, 1, 20);
    let mip = MipMap::new(Arc::new(img));
    let e = Vec2::new(0.6f32, 0.8);
    let d0 = e * (40.0 / 256.0);
    for p in points(10, 21, 0.0, 1.0) {
        let thin = mip.ewa(p, d0, Vec2::ZERO, [WrapMode::Repeat; 2])[0];
        let eight = mip.ewa(p, d0, e.perp() * (5.0 / 256.0), [WrapMode::Repeat; 2])[0];
        assert!((thin - eight).abs() < 1e-5, "{thin} vs {eight}");
    }
    assert_eq!(EWA_MAX_ANISOTROPY, 8.0);
}

#[test]
fn channels_are_filtered_independently() {
    let (w, h) = (96u32, 80u32);
    let rgba = noise(w, h, 4, 22);
    let single: Vec<MipMap> = (0..4)
        .map(|c| {
            let data = rgba.data.iter().skip(c).step_by(4).copied().collect();
            MipMap::new(Arc::new(Image::from_linear(w, h, 1, data).0))
        })
        .collect();
    let rgb_data: Vec<f32> = rgba.data.chunks(4).flat_map(|t| [t[0], t[1], t[2]]).collect();
    let rgb = MipMap::new(Arc::new(Image::from_linear(w, h, 3, rgb_data).0));
    let all = MipMap::new(Arc::new(rgba));
    for (i, p) in points(30, 23, 0.0, 1.0).into_iter().enumerate() {
        let s = 2f32.powi(i as i32 % 7) / w as f32;
        let (d0, d1) = (Vec2::new(s, 0.2 * s), Vec2::new(0.1 * s, 0.4 * s));
        let wrap = [WrapMode::Repeat, WrapMode::Mirror];
        let v = all.ewa(p, d0, d1, wrap);
        let v3 = rgb.ewa(p, d0, d1, wrap);
        assert_eq!(v3[3], 1.0);
        for c in 0..4 {
            let one = single[c].ewa(p, d0, d1, wrap);
            assert!((v[c] - one[0]).abs() < 1e-5 && one[3] == 1.0, "{c}: {v:?} vs {one:?}");
            if c < 3 {
                assert!((v3[c] - one[0]).abs() < 1e-5);
            }
        }
    }
}

/// Crossing an integer level of detail changes the result continuously (the lerp): a footprint
/// 0.1% larger moves the lookup by a tiny part of the filtered signal's spread, not by the
/// ~0.3 that separates two levels' estimates.
#[test]
fn lookups_are_continuous_across_levels() {
    let img = noise(256, 256, 1, 29);
    let mu = mean(&img, 0);
    let mip = MipMap::new(Arc::new(img));
    let pts = points(POINTS, 30, 0.0, 1.0);
    for k in 1..6 {
        for aniso in [1.0f32, 4.0] {
            // σ_minor = 2^k texels exactly: lod k for EWA; |d_major| = 2^k texels for trilinear.
            let at = |scale: f32, f: &dyn Fn(Vec2, Vec2, Vec2) -> f32| {
                let s = 2f32.powi(k) * scale / 256.0;
                let (d0, d1) = (Vec2::new(0.6, 0.8) * s * 2.0 * aniso, Vec2::new(-0.8, 0.6) * s * 2.0);
                pts.iter().map(|&p| f(p, d0, d1)).collect::<Vec<f32>>()
            };
            let ewa = |p, d0, d1| mip.ewa(p, d0, d1, [WrapMode::Repeat; 2])[0];
            let tri = |p, d0: Vec2, d1: Vec2| {
                mip.trilinear(p, d0 / 2.0 / aniso, d1 / 2.0, [WrapMode::Repeat; 2])[0]
            };
            for (name, f) in [("ewa", &ewa as &dyn Fn(Vec2, Vec2, Vec2) -> f32), ("trilinear", &tri)] {
                let (lo, hi) = (at(0.999, f), at(1.001, f));
                let jump: f64 = lo.iter().zip(&hi).map(|(a, b)| ((a - b) as f64).powi(2)).sum();
                let spread: f64 = lo.iter().map(|&a| (a as f64 - mu).powi(2)).sum();
                let r = (jump / spread).sqrt();
                assert!(r < 0.03, "{name} at level {k}, {aniso}:1: jump {r:.3} of the spread");
            }
        }
    }
}

/// Crossing the bilinear cut-over changes the result continuously too: a footprint that grows
/// through a texel blends from the point (bilinear) lookup into EWA, with no step at any size,
/// for magnified textures seen at every distance.
#[test]
fn lookups_are_continuous_across_the_bilinear_cut_over() {
    let img = noise(64, 64, 1, 31);
    let mu = mean(&img, 0);
    let mip = MipMap::new(Arc::new(img));
    let pts = points(POINTS, 32, 0.0, 1.0);
    let wrap = [WrapMode::Repeat; 2];
    let at = |sigma: f64, aniso: f32| -> Vec<f32> {
        let s = (2.0 * sigma / 64.0) as f32;
        let (d0, d1) = (Vec2::new(0.6, 0.8) * s, Vec2::new(-0.8, 0.6) * s / aniso);
        pts.iter().map(|&p| mip.ewa(p, d0, d1, wrap)[0]).collect()
    };
    let spread: f64 = at(0.0, 1.0).iter().map(|&a| (a as f64 - mu).powi(2)).sum();
    let mut worst = (0.0f64, 0.0f64);
    // Major σ in texels, through the cut-over and a little past it, in 0.2% steps.
    let mut sigma = 0.5 * EWA_BILINEAR_SIGMA;
    while sigma < 4.0 * EWA_BILINEAR_SIGMA {
        for aniso in [1.0f32, 3.0] {
            let (lo, hi) = (at(sigma, aniso), at(sigma * 1.002, aniso));
            let jump: f64 = lo.iter().zip(&hi).map(|(a, b)| ((a - b) as f64).powi(2)).sum();
            let r = (jump / spread).sqrt();
            if r > worst.0 {
                worst = (r, sigma);
            }
        }
        sigma *= 1.002;
    }
    assert!(worst.0 < 0.01, "jump {:.3} of the spread at σ = {:.3} texel", worst.0, worst.1);
}

// ---- Bad inputs ----

#[test]
fn zero_and_non_finite_footprints_are_point_lookups() {
    let mip = MipMap::new(Arc::new(noise(64, 48, 3, 24)));
    let wrap = [WrapMode::Repeat; 2];
    let bad = [0.0f32, f32::NAN, f32::INFINITY, f32::NEG_INFINITY];
    for p in points(10, 25, 0.0, 1.0) {
        let point = mip.level(0).bilinear(p, wrap);
        for &x in &bad {
            for (d0, d1) in [
                (Vec2::new(x, 0.0), Vec2::ZERO),
                (Vec2::new(0.1, x), Vec2::new(0.01, 0.0)),
                (Vec2::splat(0.05), Vec2::new(x, x)),
            ] {
                if x == 0.0 && d0 != Vec2::ZERO {
                    continue;
                }
                assert_eq!(mip.ewa(p, d0, d1, wrap), point, "{d0:?} {d1:?}");
                assert_eq!(mip.trilinear(p, d0, d1, wrap), point, "{d0:?} {d1:?}");
            }
        }
    }
    for cov in [
        UvCovariance { uu: f64::NAN, uv: 0.0, vv: 1.0 },
        UvCovariance { uu: 1.0, uv: f64::INFINITY, vv: 1.0 },
        UvCovariance::default(),
    ] {
        let ctx = TexCtx::with_covariance(Vec2::splat(0.3), cov);
        assert_eq!(ctx.cov, UvCovariance::ZERO, "{cov:?}");
    }
}

#[test]
fn huge_footprints_give_the_texture_mean() {
    for (w, h) in [(64u32, 64u32), (37, 23)] {
        let img = noise(w, h, 3, 26);
        let mu: Vec<f64> = (0..3).map(|c| mean(&img, c)).collect();
        let mip = MipMap::new(Arc::new(img));
        for p in points(8, 27, -3.0, 3.0) {
            // σ_minor at least 2^(levels − 1) level-0 texels (≥ the texture's size): the top level.
            for s in [10.0f32, 1e6, 1e30, f32::MAX] {
                let mut shapes = vec![(Vec2::new(s, 0.0), Vec2::new(0.0, s))];
                if s > 10.0 {
                    shapes.push((Vec2::new(s, s) * 0.5, Vec2::new(-s, s) / 16.0));
                    shapes.push((Vec2::new(0.0, s), Vec2::ZERO));
                }
                for (d0, d1) in shapes {
                    for wrap in [WrapMode::Repeat, WrapMode::Clamp, WrapMode::Mirror] {
                        for v in [mip.ewa(p, d0, d1, [wrap; 2]), mip.trilinear(p, d0, d1, [wrap; 2])] {
                            for c in 0..3 {
                                assert!(
                                    v[c].is_finite() && (v[c] as f64 - mu[c]).abs() < 1e-5,
                                    "{s}: {v:?} vs {mu:?}"
                                );
                            }
                        }
                    }
                }
            }
        }
    }
}

// ---- Plumbing ----

#[test]
fn texture_eval_applies_the_uv_transform_to_the_footprint() {
    let img = Arc::new(noise(64, 64, 3, 28));
    let (scale, offset) = (Vec2::new(2.0, 3.0), Vec2::new(0.25, -0.5));
    let tex = |f| Texture::Image(ImageTexture::new(img.clone(), f, WrapMode::Repeat, scale, offset));
    let (ewa, tri, bil, near) =
        (tex(TexFilter::Ewa), tex(TexFilter::Trilinear), tex(TexFilter::Bilinear), tex(TexFilter::Nearest));
    let Texture::Image(it) = &ewa else { unreachable!() };
    let mip = it.mip.clone().expect("EWA textures get a pyramid");
    assert_eq!(mip.levels(), 7);
    let Texture::Image(b) = &bil else { unreachable!() };
    assert!(b.mip.is_none(), "bilinear textures need no pyramid");
    let (d0, d1) = (Vec2::new(0.03, 0.01), Vec2::new(-0.01, 0.02));
    let ctx = TexCtx::with_derivatives(Vec2::new(0.4, 0.6), d0, d1);
    let st = ctx.uv * scale + offset;
    let wrap = [WrapMode::Repeat; 2];
    // The footprint goes through the placement as the derivatives would (up to rounding).
    let close = |a: [f32; 4], b: [f32; 4]| a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-5);
    assert!(close(ewa.eval(&ctx), mip.ewa(st, d0 * scale, d1 * scale, wrap)));
    assert!(close(tri.eval(&ctx), mip.trilinear(st, d0 * scale, d1 * scale, wrap)));
    // Nearest and bilinear ignore the footprint.
    assert_eq!(bil.eval(&ctx), img.bilinear(st, wrap));
    assert_eq!(near.eval(&ctx), img.nearest(st, wrap));
    assert_eq!(ewa.eval(&TexCtx::point(ctx.uv)), img.bilinear(st, wrap));
}

#[test]
fn filters_have_serde_names_and_scenes_build_pyramids_for_used_textures() {
    let mut d = camera_scene([0.0, -1.0, 3.0], [0.0, 0.0, 0.0], 30.0, 8);
    let image = |name: &str, filter| TextureDesc::Image {
        name: name.into(),
        source: ImageSource::Inline { width: 5, height: 3, channels: 1, data: vec![0.5; 15] },
        color_space: ColorSpace::Srgb,
        filter,
        wrap: WrapMode::Repeat,
        wrap_v: None,
        uv_rotation_deg: 0.0,
        uv_scale: [1.0; 2],
        uv_offset: [0.0; 2],
    };
    d.textures.push(image("unused", TexFilter::Ewa));
    d.textures.push(image("albedo", TexFilter::Trilinear));
    d.meshes.push(quad("q", [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]]));
    let mut m = diffuse("m", 0.5);
    m.bsdf = covray_scene::BsdfDesc::Diffuse {
        reflectance: ColorInput::Texture { texture: "albedo".into(), scale: [1.0; 3], bias: [0.0; 3] },
    };
    d.materials.push(m);
    d.instances.push(instance("q", "m", identity16()));
    let json = to_json_string(&d);
    assert!(json.contains("\"trilinear\"") && json.contains("\"ewa\""));
    let back = from_json_str(&json).unwrap();
    assert_eq!(back.textures, d.textures);
    let scene = Scene::build(&back).unwrap();
    assert_eq!(scene.textures.len(), 1, "only used textures are loaded");
    let Texture::Image(t) = &scene.textures[0] else { panic!("image texture") };
    let mip = t.mip.as_ref().expect("pyramid built at scene build");
    assert_eq!(sizes(mip), vec![(5, 3), (3, 2), (2, 1), (1, 1)]);
    // Decoded (sRGB → linear) before any level is built.
    let lin = mip.level(3).data[0];
    assert!((lin - covray_math::spectrum::srgb_to_linear(0.5)).abs() < 1e-6, "{lin}");
}

// ---- Timing ----

/// `cargo test --release -p covray-testkit --test suite texture_filters::lookup_timings -- --ignored --nocapture`
///
/// Two access patterns: a scanline sweep of a cache-resident 256² RGB texture (the arithmetic
/// cost) and random points on a 2048² one (every row of a footprint a cache miss).
#[test]
#[ignore]
fn lookup_timings() {
    let wrap = [WrapMode::Repeat; 2];
    let n = 100_000;
    let time = |name: &str, q: &[Query], f: &dyn Fn(&[Query]) -> f32| {
        std::hint::black_box(f(&q[..n / 10]));
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let t = std::time::Instant::now();
            std::hint::black_box(f(std::hint::black_box(q)));
            best = best.min(t.elapsed().as_nanos() as f64 / q.len() as f64);
        }
        println!("{name:48} {best:8.1} ns/lookup");
    };
    for (size, random) in [(256u32, false), (2048, true)] {
        let mip = noise_mipmap(size, 3, 1);
        for (sigma, aniso) in
            [(0.1f32, 1.0f32), (0.5, 1.0), (1.0, 1.0), (2.0, 1.0), (8.0, 1.0), (8.0, 4.0), (16.0, 8.0)]
        {
            let q = if random {
                queries(n, size, sigma, aniso, 2)
            } else {
                raster_queries(n, size, sigma, aniso)
            };
            let tag = format!("{size}² {} σ={sigma} {aniso}:1", if random { "random" } else { "sweep" });
            time(&format!("bilinear    {tag}"), &q, &|q| run_bilinear(&mip, q, wrap));
            time(&format!("trilinear   {tag}"), &q, &|q| run_trilinear(&mip, q, wrap));
            time(&format!("ewa         {tag}"), &q, &|q| run_ewa(&mip, q, wrap));
        }
    }
}
