//! Filtered normal maps: LEAN moment filtering against brute force, the energy of a
//! normal-mapped rough conductor against a supersampled reference at every footprint size, the
//! tangent frame's orientation, and bad normal-map input.
//!
//! # The normal map
//!
//! A periodic smooth height field on 64×64 texels (random sinusoids, 1–6 periods per tile, rms
//! slope ≈ 0.35), stored as exact float normals (2c − 1 = n). Smooth, so that the per-level
//! staircase error of a mip filter (`texture_filters.rs`) stays small and what is measured is
//! the moment algebra; white noise would measure the EWA filter again.
//!
//! # Moment filtering against brute force
//!
//! The reference is E[m(x)], x ~ N(st, Σ_uv), m the bilinear reconstruction of level 0's five
//! moments, by a Gaussian-weighted grid of ≥ 16 points per σ² cell (the midpoint rule errs by
//! far less than the filter here), then μ = E[p], Σ = E[ppᵀ] − μμᵀ. The errors are measured in
//! units of the map's global slope spread s (√ of the trace of the global covariance):
//! |Δμ|/s and ‖ΔΣ‖_F/s², over 72 queries (σ from 0.1 to 16 texels, isotropic and 3:1, 6:1
//! anisotropic). Measured maxima 0.058 and 0.038, at σ = 2.5–6 texels: the EWA filter's own
//! block-staircase error on coarse levels (`texture_filters.rs`), not the moment algebra, which
//! is exact (the top level equals the global statistics to 1e-5). Tolerances 0.08 and 0.06; the
//! same lookups with the footprint's σ doubled break them on 37 of the 48 queries of at least a
//! texel (≥ 32 required).
//!
//! # Energy against supersampling
//!
//! For a rough conductor (roughness 0.3, F0 0.9) the renderer's reflected energy is
//! E[f |wi·ns| / pdf] (the path throughput update). The filtered BSDF (mean normal + widened
//! lobe from one EWA lookup) is compared with the mean of 256 BSDFs at point lookups, at points
//! drawn (stratified) from the footprint's own Gaussian: the supersampled pixel. Footprints from
//! 0.1 to 14 texels (σ), three incidence angles (0°, 35°, 60°), rms slope 0.32. Measured:
//! - albedo within 1.8% of the reference at every footprint (0.5% up to a texel; 5% required
//!   at every footprint, 3% up to a texel). The widened lobe carries covray-bsdf's widening
//!   compensation (`microfacet` module docs): without it a wide GGX lobe (α' up to 0.37) loses
//!   up to 14% to its heavy tails and masking, which the mixture of narrow lobes does not;
//!   that uncompensated lobe is a control that must fail (> 10%). Relative to flat lobes of
//!   the same widths (both compensated) the error is ≤ 6.4% (8% allowed): the reference's tilted
//!   normals at 60° lose light below the horizon that flat lobes keep;
//! - the reflectance of a smooth environment lobe e^{20(wi·d − 1)} around the geometric mirror
//!   direction d, which sees the lobe's spread and tilt: within 30% (40% allowed; 34% when the
//!   widened lobe was plain GGX). This is the lobe *shape*, and here it is not a Gaussian's: a
//!   footprint of a few texels on this map of eight smooth sinusoids holds a nearly linear
//!   piece of each, whose slopes spread evenly rather than normally, and no single widened
//!   lobe fits that (the filtered lobe is too peaked at normal incidence). For random bumps,
//!   whose slopes are Gaussian, `normal_map_highlight.rs` finds the filtered highlight within
//!   6%. Controls that must fail: the unwidened lobe (mean normal only; off by 290%)
//!   and THEORY §4.2's peak-curvature GGX↔slope map K = 4 (off by 50%).

use covray_bsdf::{Bsdf, Bxdf, Conductor, ConductorFresnel, Transport};
use covray_core::geometry::SurfaceHit;
use covray_core::material::{FloatSrc, Material, MaterialKind};
use covray_core::scene::Scene;
use covray_core::texture::{Image, NormalMap, SlopeStats, TexCtx, Texture, UvCovariance, slope_moments};
use covray_math::rng::Pcg32;
use covray_math::{Rgb, Vec2, Vec3A};
use covray_scene::{
    BsdfDesc, ColorInput, ColorSpace, ImageSource, NormalFiltering, NormalMapDesc, TexFilter, TextureDesc,
    WrapMode,
};
use covray_testkit::scenes::{camera_scene, diffuse, instance, quad};
use covray_testkit::shading::{gaussian_points, hit_at, normal_mapped_conductor};
use std::f64::consts::TAU;

const RES: u32 = 64;

/// A smooth periodic height field's normals, as raw texels (n + 1)/2, row 0 at the top.
fn bumpy_normals(seed: u64) -> Vec<f32> {
    let mut rng = Pcg32::new(seed, 5);
    let waves: Vec<(f64, f64, f64, f64)> = (0..8)
        .map(|_| {
            let fx = (rng.next_f32() * 7.0).floor() as f64 - 3.0;
            let fy = (rng.next_f32() * 7.0).floor() as f64 - 3.0;
            let (fx, fy) = if fx == 0.0 && fy == 0.0 { (1.0, 2.0) } else { (fx, fy) };
            (fx, fy, rng.next_f32() as f64 * TAU, 0.006 + 0.006 * rng.next_f32() as f64)
        })
        .collect();
    let mut out = Vec::with_capacity((RES * RES * 3) as usize);
    for row in 0..RES {
        for col in 0..RES {
            // Texel centre in uv (v up).
            let u = (col as f64 + 0.5) / RES as f64;
            let v = 1.0 - (row as f64 + 0.5) / RES as f64;
            let (mut hx, mut hy) = (0.0, 0.0);
            for &(fx, fy, ph, a) in &waves {
                let c = (TAU * (fx * u + fy * v) + ph).cos() * a * TAU;
                hx += c * fx;
                hy += c * fy;
            }
            let n = Vec3A::new(-hx as f32, -hy as f32, 1.0).normalize();
            out.extend([0.5 * (n.x + 1.0), 0.5 * (n.y + 1.0), 0.5 * (n.z + 1.0)]);
        }
    }
    out
}

fn normal_map(filter: TexFilter, mode: NormalFiltering) -> NormalMap {
    let img = Image::from_linear(RES, RES, 3, bumpy_normals(7)).0;
    NormalMap::new(&img, false, mode, filter, WrapMode::Repeat, Vec2::ONE, Vec2::ZERO).0
}

/// Global slope statistics of level 0 (the mean of the moments over all texels).
fn global_stats(map: &NormalMap) -> SlopeStats {
    let l0 = map.pyramid.level(0);
    let mut m = [0.0f64; 5];
    for t in l0.data.chunks_exact(5) {
        for k in 0..5 {
            m[k] += t[k] as f64;
        }
    }
    let n = (l0.width * l0.height) as f64;
    SlopeStats::from_moments(m.map(|v| (v / n) as f32))
}

/// E[m(x)], x ~ N(st, cov), m = level 0's bilinear moments, by a weighted grid (module docs).
fn brute_force(map: &NormalMap, st: Vec2, cov: UvCovariance) -> SlopeStats {
    let l0 = map.pyramid.level(0);
    let (w, h) = (l0.width as f64, l0.height as f64);
    // Work in texel units (x along u, y along v, both up: the v flip is irrelevant here
    // because the lookup below takes uv).
    let (a, b, c) = (cov.uu * w * w, cov.uv * w * h, cov.vv * h * h);
    let det = a * c - b * b;
    let (ia, ib, ic) = (c / det, -b / det, a / det);
    let (hi, lo, _) = UvCovariance { uu: a, uv: b, vv: c }.eigen();
    let step = (lo.sqrt() / 4.0).min(0.25).max(hi.sqrt() / 400.0);
    let (ex, ey) = (4.0 * a.sqrt(), 4.0 * c.sqrt());
    let (nx, ny) = ((ex / step).ceil() as i64, (ey / step).ceil() as i64);
    let mut m = [0.0f64; 5];
    let mut wsum = 0.0;
    for j in -ny..=ny {
        for i in -nx..=nx {
            let (dx, dy) = (i as f64 * step, j as f64 * step);
            let r2 = ia * dx * dx + 2.0 * ib * dx * dy + ic * dy * dy;
            if r2 > 16.0 {
                continue;
            }
            let wt = (-0.5 * r2).exp();
            let p = Vec2::new(st.x + (dx / w) as f32, st.y + (dy / h) as f32);
            let v = l0.bilinear_n::<5>(p, [WrapMode::Repeat; 2]);
            for k in 0..5 {
                m[k] += wt * v[k] as f64;
            }
            wsum += wt;
        }
    }
    SlopeStats::from_moments(m.map(|v| (v / wsum) as f32))
}

fn cov_dist(a: &SlopeStats, b: &SlopeStats) -> f32 {
    let d = [a.cov[0] - b.cov[0], a.cov[1] - b.cov[1], a.cov[2] - b.cov[2]];
    (d[0] * d[0] + 2.0 * d[1] * d[1] + d[2] * d[2]).sqrt()
}

/// The footprints of both suites: σ_major in texels, anisotropy, rotation.
fn footprints() -> Vec<UvCovariance> {
    let texel = 1.0 / RES as f64;
    let mut out = Vec::new();
    for &sigma in &[0.1, 0.5, 1.0, 2.5, 6.0, 16.0] {
        for &(aniso, rot) in &[(1.0, 0.0), (6.0, 0.5), (3.0, 2.0)] {
            let (s1, s2) = (sigma * texel, sigma * texel / aniso);
            let (c, s) = (f64::cos(rot), f64::sin(rot));
            out.push(UvCovariance {
                uu: s1 * s1 * c * c + s2 * s2 * s * s,
                uv: (s1 * s1 - s2 * s2) * c * s,
                vv: s1 * s1 * s * s + s2 * s2 * c * c,
            });
        }
    }
    out
}

/// Tolerances of the brute-force comparison (module docs).
const TOL_MU: f32 = 0.08;
const TOL_COV: f32 = 0.06;

#[test]
fn lean_moments_match_brute_force_over_the_footprint() {
    let map = normal_map(TexFilter::Ewa, NormalFiltering::Lean);
    let g = global_stats(&map);
    let s = (g.cov[0] + g.cov[2]).sqrt();
    assert!(s > 0.25 && s < 0.6, "rms slope {s}");
    let mut rng = Pcg32::new(1, 2);
    let (mut worst_mu, mut worst_cov, mut scaled_fail) = (0.0f32, 0.0f32, 0usize);
    let fps = footprints();
    let mut queries = 0;
    for cov in &fps {
        for _ in 0..4 {
            let st = Vec2::new(rng.next_f32(), rng.next_f32());
            let got = map.stats(&TexCtx::with_covariance(st, *cov));
            let want = brute_force(&map, st, *cov);
            let e_mu = (got.mean - want.mean).length() / s;
            let e_cov = cov_dist(&got, &want) / (s * s);
            worst_mu = worst_mu.max(e_mu);
            worst_cov = worst_cov.max(e_cov);

            // Control: the same lookup with the footprint's σ doubled.
            let big = UvCovariance { uu: 4.0 * cov.uu, uv: 4.0 * cov.uv, vv: 4.0 * cov.vv };
            let wrong = map.stats(&TexCtx::with_covariance(st, big));
            let sigma_texels = (cov.uu.max(cov.vv)).sqrt() * RES as f64;
            if sigma_texels >= 1.0
                && ((wrong.mean - want.mean).length() / s > TOL_MU
                    || cov_dist(&wrong, &want) / (s * s) > TOL_COV)
            {
                scaled_fail += 1;
            }
            queries += 1;
        }
    }
    println!(
        "LEAN vs brute force: {queries} queries, max |Δμ|/s = {worst_mu:.4}, max ‖ΔΣ‖/s² = {worst_cov:.4}"
    );
    assert!(worst_mu < TOL_MU, "mean slope error {worst_mu}");
    assert!(worst_cov < TOL_COV, "slope covariance error {worst_cov}");
    // Every footprint of at least a texel must notice a 2× error (48 of the 72 queries).
    println!("2x-footprint control failed {scaled_fail} of 48 queries");
    assert!(scaled_fail >= 32, "the 2x control passes too often: {scaled_fail}");
}

#[test]
fn the_top_of_the_pyramid_is_the_global_slope_distribution() {
    let map = normal_map(TexFilter::Ewa, NormalFiltering::Lean);
    let g = global_stats(&map);
    let huge = UvCovariance { uu: 400.0, uv: 0.0, vv: 400.0 };
    let got = map.stats(&TexCtx::with_covariance(Vec2::new(0.3, 0.8), huge));
    assert!((got.mean - g.mean).length() < 1e-5, "{got:?} {g:?}");
    assert!(cov_dist(&got, &g) < 1e-4 * (g.cov[0] + g.cov[2]), "{got:?} {g:?}");
    // Trilinear at the same footprint reads the same top level.
    let tri = normal_map(TexFilter::Trilinear, NormalFiltering::Lean);
    let t = tri.stats(&TexCtx::with_covariance(Vec2::new(0.3, 0.8), huge));
    assert!(cov_dist(&t, &g) < 1e-4 * (g.cov[0] + g.cov[2]));
    // A point lookup at a texel centre is that texel: zero covariance (up to f32 round-off).
    let p = map.stats(&TexCtx::point(Vec2::new(10.5 / 64.0, 1.0 - 20.5 / 64.0)));
    assert!(p.cov[0] < 1e-6 && p.cov[2] < 1e-6, "{p:?}");
    let want = map.pyramid.level(0).texel_n::<5>(10, 20);
    assert!((p.mean - Vec2::new(want[0], want[1])).length() < 1e-6);
    let m = slope_moments(p.mean);
    assert!((m[2] - want[2]).abs() < 1e-5);
}

fn conductor(roughness: f32) -> Material {
    normal_mapped_conductor(roughness, 0.9)
}

/// (furnace albedo, environment-lobe reflectance) of a world-space BSDF seen from `wo`, by
/// 48×48 stratified samples of its sampler.
fn energy(bsdf: &Bsdf, wo: Vec3A, seed: u64) -> (f64, f64) {
    let d = Vec3A::new(-wo.x, -wo.y, wo.z);
    let n = 48;
    let mut rng = Pcg32::new(seed, 9);
    let (mut a, mut e) = (0.0f64, 0.0f64);
    for k in 0..n * n {
        let u = Vec2::new(
            ((k % n) as f32 + rng.next_f32()) / n as f32,
            ((k / n) as f32 + rng.next_f32()) / n as f32,
        );
        if let Some(s) = bsdf.sample(wo, rng.next_f32(), u, Transport::Radiance) {
            let w = s.weight().y as f64;
            a += w;
            e += w * (20.0 * (s.wi.dot(d) as f64 - 1.0)).exp();
        }
    }
    (a / (n * n) as f64, e / (n * n) as f64)
}

#[test]
fn normal_mapped_conductor_keeps_its_energy_at_every_footprint() {
    let textures = vec![Texture::NormalMap(normal_map(TexFilter::Ewa, NormalFiltering::Lean))];
    let mat = conductor(0.3);
    let base_alpha = 0.09f32;
    let mut rng = Pcg32::new(3, 4);
    let wos: Vec<Vec3A> = [0.0f32, 35.0, 60.0]
        .iter()
        .map(|t| {
            let (s, c) = t.to_radians().sin_cos();
            Vec3A::new(s * 0.866, s * 0.5, c)
        })
        .collect();
    let (mut worst_a, mut worst_raw, mut worst_e, mut worst_small) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let (mut worst_flat, mut worst_k4) = (0.0f64, 0.0f64);
    let flat = |ax: f32, ay: f32| {
        Bsdf::new(
            covray_math::frame::Frame::from_z(Vec3A::Z),
            Vec3A::Z,
            Conductor::new(ax, ay, fresnel()).with_widening_compensation(base_alpha, base_alpha).into(),
        )
    };
    let mut worst_uncomp = 0.0f64;
    for (fi, cov) in footprints().iter().enumerate().step_by(2) {
        let uv = Vec2::new(rng.next_f32(), rng.next_f32());
        let ctx = TexCtx::with_covariance(uv, *cov);
        let (filtered, _) = mat.bsdf(&hit_at(uv), &textures, &ctx);
        let pts = gaussian_points(uv, *cov, 16, &mut rng);
        let refs: Vec<Bsdf> =
            pts.iter().map(|&p| mat.bsdf(&hit_at(p), &textures, &TexCtx::point(p)).0).collect();
        // Controls: the mean normal with the base lobe, and the K = 4 slope map.
        let unwidened = Bsdf { bxdf: Conductor::new(base_alpha, base_alpha, fresnel()).into(), ..filtered };
        let (ax, ay) = filtered.bxdf.microfacet_alphas();
        let k4 = |a: f32| (base_alpha * base_alpha + 2.0 * (a * a - base_alpha * base_alpha)).sqrt();
        let k4 = Bsdf { bxdf: Conductor::new(k4(ax), k4(ay), fresnel()).into(), ..filtered };
        // Control: the widened lobe without its widening compensation.
        let uncomp = Bsdf { bxdf: Conductor::new(ax, ay, fresnel()).into(), ..filtered };
        for (wi, &wo) in wos.iter().enumerate() {
            let seed = (fi * 10 + wi) as u64;
            let (fa, fe) = energy(&filtered, wo, seed);
            let (mut ra, mut re) = (0.0, 0.0);
            for (k, b) in refs.iter().enumerate() {
                let (a, e) = energy_small(b, wo, seed * 1000 + k as u64);
                ra += a / refs.len() as f64;
                re += e / refs.len() as f64;
            }
            // GGX's single-scattering loss of the widened and of the base lobe, seen flat.
            let loss_wide = energy(&flat(ax, ay), wo, seed + 77).0;
            let loss_base = energy(&flat(base_alpha, base_alpha), wo, seed + 78).0;
            let (ua, ue) = energy(&unwidened, wo, seed);
            let (_, ke) = energy(&k4, wo, seed);
            let rel = |x: f64, r: f64| (x - r).abs() / r;
            worst_uncomp = worst_uncomp.max(rel(energy(&uncomp, wo, seed).0, ra));
            worst_raw = worst_raw.max(rel(fa, ra));
            if cov.uu.max(cov.vv).sqrt() * (RES as f64) <= 1.0 {
                worst_small = worst_small.max(rel(fa, ra));
            }
            worst_a = worst_a.max(rel(fa / loss_wide, ra / loss_base));
            worst_e = worst_e.max(rel(fe, re));
            worst_flat = worst_flat.max(rel(ue, re).max(rel(ua, ra)));
            worst_k4 = worst_k4.max(rel(ke, re));
            let sigma = cov.uu.max(cov.vv).sqrt() * RES as f64;
            println!(
                "σ {sigma:5.2} texels, θo {:4.1}°: albedo {fa:.4} vs {ra:.4} (flat lobes {loss_wide:.4} vs \
                 {loss_base:.4}), env lobe {fe:.4} vs {re:.4} (unwidened {ue:.4}, K=4 {ke:.4}); α' = ({ax:.3}, {ay:.3})",
                wo.z.acos().to_degrees()
            );
        }
    }
    println!(
        "worst relative error: albedo {worst_raw:.4} raw ({worst_small:.4} for σ <= 1 texel), {worst_a:.4} relative to flat lobes of the same widths; \
         env lobe {worst_e:.4}; controls: unwidened {worst_flat:.3}, K=4 {worst_k4:.3}, uncompensated albedo {worst_uncomp:.4}"
    );
    assert!(worst_small < 0.03, "albedo off by {worst_small} at footprints of at most a texel");
    assert!(worst_raw < 0.05, "albedo off by {worst_raw} at some footprint");
    assert!(worst_a < 0.08, "albedo relative to flat lobes off by {worst_a}");
    assert!(worst_uncomp > 0.1, "the uncompensated control should fail: {worst_uncomp}");
    assert!(worst_e < 0.4, "environment-lobe reflectance off by {worst_e}");
    assert!(worst_flat > 0.5, "the unwidened control should fail: {worst_flat}");
    assert!(worst_k4 > 0.3, "the K = 4 control should fail: {worst_k4}");
}

fn fresnel() -> ConductorFresnel {
    ConductorFresnel::Schlick(Rgb::splat(0.9))
}

/// [`energy`] with 16×16 samples (one of many reference BSDFs).
fn energy_small(bsdf: &Bsdf, wo: Vec3A, seed: u64) -> (f64, f64) {
    let d = Vec3A::new(-wo.x, -wo.y, wo.z);
    let n = 16;
    let mut rng = Pcg32::new(seed, 9);
    let (mut a, mut e) = (0.0f64, 0.0f64);
    for k in 0..n * n {
        let u = Vec2::new(
            ((k % n) as f32 + rng.next_f32()) / n as f32,
            ((k / n) as f32 + rng.next_f32()) / n as f32,
        );
        if let Some(s) = bsdf.sample(wo, rng.next_f32(), u, Transport::Radiance) {
            let w = s.weight().y as f64;
            a += w;
            e += w * (20.0 * (s.wi.dot(d) as f64 - 1.0)).exp();
        }
    }
    (a / (n * n) as f64, e / (n * n) as f64)
}

#[test]
fn principled_and_dielectric_lobes_widen_too() {
    let textures = vec![Texture::NormalMap(normal_map(TexFilter::Ewa, NormalFiltering::Lean))];
    let cov = UvCovariance { uu: 1e-3, uv: 0.0, vv: 1e-3 };
    let ctx = TexCtx::with_covariance(Vec2::splat(0.4), cov);
    let mut m = conductor(0.3);
    m.kind = MaterialKind::Principled {
        base_color: covray_core::material::ColorSrc::Const(Rgb::splat(0.5)),
        metallic: FloatSrc::Const(0.0),
        roughness: FloatSrc::Const(0.3),
        ior: 1.5,
        specular: 0.5,
        specular_tint: 0.0,
        transmission: FloatSrc::Const(0.0),
        multiscatter: false,
        layering: covray_bsdf::Layering::Fresnel,
        coat: None,
    };
    let (b, _) = m.bsdf(&hit_at(ctx.uv), &textures, &ctx);
    let (ax, ay) = b.bxdf.microfacet_alphas();
    assert!(ax > 0.2 && (ax - ay).abs() < 1e-6, "{ax} {ay}");
    m.kind = MaterialKind::Dielectric {
        roughness: FloatSrc::Const(0.0),
        ior: 1.5,
        transmittance: covray_core::material::ColorSrc::Const(Rgb::ONE),
    };
    let (b, _) = m.bsdf(&hit_at(ctx.uv), &textures, &ctx);
    let (ax, ay) = b.bxdf.microfacet_alphas();
    assert!(
        ax > 0.2 && ay > 0.1 && matches!(b.bxdf, Bxdf::Dielectric(_)),
        "a smooth glass becomes rough: {ax} {ay}"
    );
    // Without a footprint the widening is only the bilinear within-texel spread: small.
    let (b, _) = m.bsdf(&hit_at(ctx.uv), &textures, &TexCtx::point(ctx.uv));
    assert!(b.bxdf.microfacet_alphas().0 < 0.1, "{:?}", b.bxdf.microfacet_alphas());
}

#[test]
fn toksvig_widens_isotropically_and_agrees_with_lean_on_average() {
    let lean = normal_map(TexFilter::Ewa, NormalFiltering::Lean);
    let tok = normal_map(TexFilter::Ewa, NormalFiltering::Toksvig);
    let huge = UvCovariance { uu: 400.0, uv: 0.0, vv: 400.0 };
    let ctx = TexCtx::with_covariance(Vec2::splat(0.5), huge);
    let (l, t) = (lean.stats(&ctx), tok.stats(&ctx));
    assert_eq!(t.cov[1], 0.0);
    assert_eq!(t.cov[0], t.cov[2]);
    // Toksvig's σ² = (1 − |N̄|)/|N̄| approximates the mean per-axis slope variance for small
    // slopes: within 35% here (rms slope 0.35; the normals' angular spread is not their slopes').
    let lean_var = 0.5 * (l.cov[0] + l.cov[2]);
    assert!((t.cov[0] / lean_var - 1.0).abs() < 0.35, "toksvig {} lean {lean_var}", t.cov[0]);
    assert!(tok.bytes() * 5 < lean.bytes() * 3 + 64);
}

// ---------------------------------------------------------------------------------------------
// Scenes: tangent frames and bad input.

fn constant_map(name: &str, rgb: [f32; 3]) -> TextureDesc {
    TextureDesc::Image {
        name: name.into(),
        source: ImageSource::Inline { width: 2, height: 2, channels: 3, data: rgb.repeat(4) },
        color_space: ColorSpace::Srgb,
        filter: TexFilter::Bilinear,
        wrap: WrapMode::Repeat,
        wrap_v: None,
        uv_rotation_deg: 0.0,
        uv_scale: [1.0; 2],
        uv_offset: [0.0; 2],
    }
}

/// A unit quad at z = 0 with the given corner uvs, normal-mapped by `texture`; returns the
/// scene and the shading frame's normal at the quad's centre, seen from above.
fn shade_quad(
    uvs: [[f32; 2]; 4],
    texture: TextureDesc,
    flip_y: bool,
    tangents: Option<Vec<f32>>,
) -> (Scene, Vec3A, SurfaceHit) {
    let mut desc = camera_scene([0.0, 0.0, 3.0], [0.0, 0.0, 0.0], 30.0, 8);
    desc.camera.placement = covray_scene::Placement::LookAt {
        origin: [0.5, 0.5, 3.0],
        target: [0.5, 0.5, 0.0],
        up: [0.0, 1.0, 0.0],
    };
    let mut q = quad("q", [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]);
    q.uvs = Some(uvs.iter().flatten().copied().collect());
    q.normals = Some([0.0, 0.0, 1.0].repeat(4));
    q.tangents = tangents;
    desc.meshes.push(q);
    let mut m = diffuse("m", 0.5);
    m.normal_map = Some(NormalMapDesc {
        texture: texture.name().into(),
        strength: 1.0,
        flip_y,
        filtering: NormalFiltering::Lean,
    });
    desc.textures.push(texture);
    desc.materials.push(m);
    desc.instances.push(instance("q", "m", covray_scene::identity16()));
    desc.world = covray_scene::WorldDesc::Constant { radiance: [1.0; 3] };
    let scene = Scene::build(&desc).unwrap();
    let ray = covray_core::geometry::Ray::new(Vec3A::new(0.45, 0.55, 2.0), Vec3A::new(0.001, -0.002, -1.0));
    let hit = scene.intersect(&ray).unwrap_or_else(|| {
        panic!("the quad is not hit: {} tris, bounds {:?}", scene.world_mesh.tris.len(), scene.accel.bounds())
    });
    let mat = &scene.materials[hit.material as usize];
    let (b, _) = mat.bsdf(&hit, &scene.textures, &TexCtx::point(hit.uv));
    (scene, b.frame.n, hit)
}

#[test]
fn tangent_space_x_tilts_towards_dpdu_and_y_towards_dpdv() {
    let tilt_x = constant_map("tx", [0.8, 0.5, 0.9]);
    let tilt_y = constant_map("ty", [0.5, 0.8, 0.9]);
    // Three uv layouts: u along +x; u along +y (rotated); u along +x with v mirrored (v along −y).
    let layouts: [([[f32; 2]; 4], Vec3A, Vec3A); 3] = [
        ([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]], Vec3A::X, Vec3A::Y),
        ([[0.0, 1.0], [0.0, 0.0], [1.0, 0.0], [1.0, 1.0]], Vec3A::Y, -Vec3A::X),
        ([[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]], Vec3A::X, -Vec3A::Y),
    ];
    for (uvs, dpdu, dpdv) in layouts {
        let (_, n, hit) = shade_quad(uvs, tilt_x.clone(), false, None);
        assert!(
            (hit.dpdu.normalize() - dpdu).length() < 1e-5 && (hit.dpdv.normalize() - dpdv).length() < 1e-5
        );
        // (0.8 − 0.5)·2 = 0.6 along T, 0.8 along N: tan = 0.75.
        assert!((n.dot(dpdu) / n.z - 0.75).abs() < 1e-3, "+X tilts to +dp/du: {n} (dpdu {dpdu})");
        assert!(n.dot(dpdv).abs() < 1e-4, "{n}");
        let (_, n, _) = shade_quad(uvs, tilt_y.clone(), false, None);
        assert!((n.dot(dpdv) / n.z - 0.75).abs() < 1e-3, "+Y (green) tilts to +dp/dv: {n} (dpdv {dpdv})");
        let (_, n, _) = shade_quad(uvs, tilt_y.clone(), true, None);
        assert!((n.dot(dpdv) / n.z + 0.75).abs() < 1e-3, "flip_y: green tilts to −dp/dv: {n}");
    }
    // Authored tangents win over computed ones: a tangent along +y turns the tilt with it.
    let (_, n, _) = shade_quad(
        [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
        tilt_x,
        false,
        Some([0.0, 1.0, 0.0, 1.0].repeat(4)),
    );
    assert!((n.y / n.z - 0.75).abs() < 1e-3, "{n}");
}

#[test]
fn bad_normal_maps_warn_name_the_texture_and_fall_back_visibly() {
    let dir = std::env::temp_dir().join(format!("covray-nmap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let empty = dir.join("empty.png");
    std::fs::write(&empty, b"").unwrap();
    let file = |name: &str, path: &std::path::Path| TextureDesc::Image {
        name: name.into(),
        source: ImageSource::Path(path.to_string_lossy().into_owned()),
        color_space: ColorSpace::Raw,
        filter: TexFilter::Ewa,
        wrap: WrapMode::Repeat,
        wrap_v: None,
        uv_rotation_deg: 0.0,
        uv_scale: [1.0; 2],
        uv_offset: [0.0; 2],
    };
    let uvs = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    for (tex, what) in
        [(file("gone_n", &dir.join("missing.png")), "gone_n"), (file("empty_n", &empty), "empty_n")]
    {
        let (scene, n, _) = shade_quad(uvs, tex, false, None);
        let w = scene.warnings.join("\n");
        assert!(w.contains(&format!("normal map `{what}`")) && w.contains("material `m`"), "{w}");
        // The faceted fallback tilts the normal visibly (35°) instead of silently staying flat.
        assert!(n.z < 0.9, "fallback should be visible: {n}");
    }
    // NaN texels read as unperturbed, with a warning; the rest of the map still works.
    let mut data = [0.8f32, 0.5, 0.9].repeat(4);
    data[0] = f32::NAN;
    let nan = TextureDesc::Image {
        name: "nan_n".into(),
        source: ImageSource::Inline { width: 2, height: 2, channels: 3, data },
        color_space: ColorSpace::Raw,
        filter: TexFilter::Nearest,
        wrap: WrapMode::Repeat,
        wrap_v: None,
        uv_rotation_deg: 0.0,
        uv_scale: [1.0; 2],
        uv_offset: [0.0; 2],
    };
    let (scene, _, _) = shade_quad(uvs, nan, false, None);
    let w = scene.warnings.join("\n");
    assert!(w.contains("nan_n") && w.contains("NaN"), "{w}");
    let Texture::NormalMap(m) = &scene.textures[0] else { panic!("normal map") };
    // Texel (0, 0) is the top-left: uv (0.25, 0.75).
    assert_eq!(m.stats(&TexCtx::point(Vec2::new(0.25, 0.75))).mean, Vec2::ZERO);
    assert!((m.stats(&TexCtx::point(Vec2::new(0.75, 0.25))).mean.x - 0.75).abs() < 1e-5);
    // A one-channel map: warned, fallback.
    let grey = TextureDesc::Image {
        name: "grey_n".into(),
        source: ImageSource::Inline { width: 1, height: 1, channels: 1, data: vec![0.5] },
        color_space: ColorSpace::Raw,
        filter: TexFilter::Bilinear,
        wrap: WrapMode::Repeat,
        wrap_v: None,
        uv_rotation_deg: 0.0,
        uv_scale: [1.0; 2],
        uv_offset: [0.0; 2],
    };
    let (scene, _, _) = shade_quad(uvs, grey, false, None);
    assert!(
        scene.warnings.iter().any(|w| w.contains("grey_n") && w.contains("channel")),
        "{:?}",
        scene.warnings
    );
    // A zero-size inline map is a validation error naming it (not a panic).
    let zero = TextureDesc::Image {
        name: "zero_n".into(),
        source: ImageSource::Inline { width: 0, height: 0, channels: 3, data: vec![] },
        color_space: ColorSpace::Raw,
        filter: TexFilter::Bilinear,
        wrap: WrapMode::Repeat,
        wrap_v: None,
        uv_rotation_deg: 0.0,
        uv_scale: [1.0; 2],
        uv_offset: [0.0; 2],
    };
    let mut desc = camera_scene([0.0, 0.0, 3.0], [0.0, 0.0, 0.0], 30.0, 8);
    let mut m = diffuse("m", 0.5);
    m.normal_map = Some(NormalMapDesc {
        texture: "zero_n".into(),
        strength: 1.0,
        flip_y: false,
        filtering: NormalFiltering::Lean,
    });
    desc.textures.push(zero);
    desc.materials.push(m);
    let err = Scene::build(&desc).err().expect("zero-size map is an error").to_string();
    assert!(err.contains("zero_n") && err.contains("zero size"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
    let _ = BsdfDesc::Diffuse { reflectance: ColorInput::Grey(0.5) };
}

/// Release-mode timings (`cargo test --release -p covray-testkit --test suite
/// normal_map_filtering::normal_map_timings -- --ignored --nocapture`): ns per slope-statistics lookup and per `Material::bsdf` with and
/// without a normal map, on a 1024² map at random points.
#[test]
#[ignore]
fn normal_map_timings() {
    let size = 1024u32;
    let mut rng = Pcg32::new(11, 12);
    let data: Vec<f32> = (0..size * size)
        .flat_map(|_| {
            let n = Vec3A::new(rng.next_f32() - 0.5, rng.next_f32() - 0.5, 2.0).normalize();
            [0.5 * (n.x + 1.0), 0.5 * (n.y + 1.0), 0.5 * (n.z + 1.0)]
        })
        .collect();
    let img = Image::from_linear(size, size, 3, data).0;
    let n = 200_000;
    for sigma in [0.1f64, 1.0, 4.0] {
        let pts: Vec<TexCtx> = (0..n)
            .map(|_| {
                let s = sigma / size as f64;
                let cov = UvCovariance { uu: s * s, uv: 0.0, vv: 0.25 * s * s };
                TexCtx::with_covariance(Vec2::new(rng.next_f32(), rng.next_f32()), cov)
            })
            .collect();
        for (filter, mode) in [
            (TexFilter::Bilinear, NormalFiltering::Lean),
            (TexFilter::Trilinear, NormalFiltering::Lean),
            (TexFilter::Ewa, NormalFiltering::Lean),
            (TexFilter::Ewa, NormalFiltering::Toksvig),
        ] {
            let map = NormalMap::new(&img, false, mode, filter, WrapMode::Repeat, Vec2::ONE, Vec2::ZERO).0;
            let textures = vec![Texture::NormalMap(map)];
            let Texture::NormalMap(map) = &textures[0] else { unreachable!() };
            let mut best = f64::INFINITY;
            for _ in 0..3 {
                let t = std::time::Instant::now();
                let s: f32 = pts.iter().map(|c| map.stats(c).cov[0]).sum();
                std::hint::black_box(s);
                best = best.min(t.elapsed().as_nanos() as f64 / n as f64);
            }
            let mat = conductor(0.3);
            let mut plain = conductor(0.3);
            plain.normal_map = None;
            let time_bsdf = |m: &Material| {
                let mut best = f64::INFINITY;
                for _ in 0..3 {
                    let t = std::time::Instant::now();
                    let s: f32 = pts.iter().map(|c| m.bsdf(&hit_at(c.uv), &textures, c).0.frame.n.x).sum();
                    std::hint::black_box(s);
                    best = best.min(t.elapsed().as_nanos() as f64 / n as f64);
                }
                best
            };
            println!(
                "σ = {sigma:4.1} texels, {filter:?}/{mode:?}: lookup {best:6.1} ns, bsdf {:6.1} ns (without map {:5.1} ns)",
                time_bsdf(&mat),
                time_bsdf(&plain)
            );
        }
    }
}
