//! χ² tests of every model's `sample` against its `pdf`, consistency of the `f` and `pdf`
//! returned by `sample` with `eval` and `pdf`, and the weights of delta samples.
//!
//! All χ² tests of this file form one family: each is run at the Šidák-corrected level
//! `sidak(0.01, n)` with n the total number of χ² tests here.

use covray_bsdf::fresnel::{eta_from_f0, f0_from_eta, fr_conductor_rgb, fr_dielectric, fr_schlick};
use covray_bsdf::{
    Bsdf, Bxdf, BxdfModel, Conductor, ConductorFresnel, Dielectric, Diffuse, LobeFlags, Principled,
    PrincipledParams, Transport, TrowbridgeReitz,
};
use covray_math::frame::Frame;
use covray_math::rng::Pcg32;
use covray_math::spectrum::luminance;
use covray_math::{Rgb, Vec2, Vec3A};
use covray_testkit::chi2::Chi2Test;
use covray_testkit::special::sidak;

/// wo at cos θ = `c` (negative: from inside), azimuth 0.4 rad.
fn wo(c: f32) -> Vec3A {
    let s = (1.0 - c * c).max(0.0).sqrt();
    Vec3A::new(s * 0.4f32.cos(), s * 0.4f32.sin(), c)
}

struct Case {
    name: String,
    bxdf: Bxdf,
    wo: Vec3A,
    mode: Transport,
}

fn case(name: impl Into<String>, bxdf: impl Into<Bxdf>, c: f32, mode: Transport) -> Case {
    Case { name: name.into(), bxdf: bxdf.into(), wo: wo(c), mode }
}

fn gold() -> ConductorFresnel {
    ConductorFresnel::Complex { eta: Rgb::new(0.143, 0.374, 1.442), k: Rgb::new(3.983, 2.385, 1.603) }
}

fn principled(metallic: f32, transmission: f32, alpha: f32) -> Principled {
    Principled::new(PrincipledParams {
        base_color: Rgb::new(0.8, 0.5, 0.3),
        metallic,
        alpha,
        transmission,
        specular_tint: 0.5,
        ..Default::default()
    })
}

fn cases_diffuse_conductor() -> Vec<Case> {
    use Transport::Radiance as R;
    let mut v = vec![
        case("diffuse-c0.8", Diffuse::new(Rgb::splat(0.5)), 0.8, R),
        case("diffuse-inside-c0.1", Diffuse::new(Rgb::splat(0.5)), -0.1, R),
    ];
    for a in [0.05, 0.3, 0.8] {
        for c in [1.0, 0.5, 0.1] {
            let f = ConductorFresnel::Schlick(Rgb::new(0.9, 0.6, 0.3));
            v.push(case(format!("conductor-a{a}-c{c}"), Conductor::new(a, a, f), c, R));
        }
    }
    v.push(case("conductor-aniso-0.05x0.4-c0.6", Conductor::new(0.05, 0.4, gold()), 0.6, R));
    v.push(case("conductor-aniso-0.6x0.15-c0.2", Conductor::new(0.6, 0.15, gold()), 0.2, R));
    v.push(case("conductor-below-c-0.5", Conductor::new(0.3, 0.3, gold()), -0.5, R));
    // GGX–Beckmann blends (normal-map filtering): the split sample number, the NDF-sampled
    // Beckmann part and the blended density.
    let blend = |ax, ay, b| Conductor::new(ax, ay, gold()).with_beckmann_share(b);
    v.push(case("conductor-blend0.5-a0.37-c0.9", blend(0.37, 0.37, 0.5), 0.9, R));
    v.push(case("conductor-blend0.9-a0.37-c0.2", blend(0.37, 0.37, 0.9), 0.2, R));
    v.push(case("conductor-beckmann-0.4x0.15-c0.6", blend(0.4, 0.15, 1.0), 0.6, R));
    v.push(case("conductor-blend0.7-below-c-0.5", blend(0.3, 0.3, 0.7), -0.5, R));
    v
}

fn cases_dielectric() -> Vec<Case> {
    use Transport::{Importance as I, Radiance as R};
    let mut v = Vec::new();
    for a in [0.05, 0.3, 0.8] {
        for c in [0.7, 0.1, -0.7, -0.1] {
            v.push(case(format!("dielectric-a{a}-c{c}"), Dielectric::new(a, a, 1.5, Rgb::ONE), c, R));
        }
    }
    v.push(case("dielectric-aniso-0.1x0.5-c0.5", Dielectric::new(0.1, 0.5, 1.33, Rgb::ONE), 0.5, R));
    v.push(case("dielectric-aniso-0.5x0.1-c-0.9", Dielectric::new(0.5, 0.1, 1.33, Rgb::ONE), -0.9, R));
    v.push(case("dielectric-eta0.7-c0.6", Dielectric::new(0.3, 0.3, 0.7, Rgb::ONE), 0.6, R));
    v.push(case("dielectric-importance-c-0.6", Dielectric::new(0.3, 0.3, 2.0, Rgb::splat(0.5)), -0.6, I));
    v
}

fn cases_principled() -> Vec<Case> {
    use Transport::{Importance as I, Radiance as R};
    let mut v = Vec::new();
    for m in [0.0, 0.5, 1.0] {
        for t in [0.0, 1.0] {
            v.push(case(format!("principled-m{m}-t{t}-a0.3"), principled(m, t, 0.3), 0.6, R));
        }
    }
    v.push(case("principled-m0.5-t0.5-a0.05", principled(0.5, 0.5, 0.05), 0.8, R));
    v.push(case("principled-m0.2-t0.5-a0.8-c0.1", principled(0.2, 0.5, 0.8), 0.1, R));
    v.push(case("principled-m0-t1-a0.3-inside", principled(0.0, 1.0, 0.3), -0.5, I));
    v.push(case("principled-m0-t0.5-a0.3-inside", principled(0.0, 0.5, 0.3), -0.8, R));
    // Blended metal and specular lobes next to plain-GGX glass.
    v.push(case(
        "principled-m0.5-t0.5-a0.35-blend0.7",
        principled(0.5, 0.5, 0.35).with_beckmann_share(0.7),
        0.6,
        R,
    ));
    v.push(case(
        "principled-m0-t0-a0.4-beckmann",
        principled(0.0, 0.0, 0.4).with_beckmann_share(1.0),
        0.3,
        R,
    ));
    // Smooth: only the diffuse base is non-delta; its χ² also checks the delta probability.
    v.push(case("principled-smooth-m0-t0", principled(0.0, 0.0, 0.0), 0.5, R));
    v.push(case("principled-smooth-m0.3-t0.5", principled(0.3, 0.5, 0.0), 0.3, R));
    // A clear coat: rough over rough, rough over a smooth base, a mirror coat over rough.
    let coated = |m, t, a, coat_alpha| {
        Principled::new(PrincipledParams {
            base_color: Rgb::new(0.8, 0.5, 0.3),
            metallic: m,
            alpha: a,
            transmission: t,
            multiscatter: true,
            layering: covray_bsdf::Layering::Albedo,
            coat: covray_bsdf::CoatParams {
                weight: 0.8,
                alpha: coat_alpha,
                eta: 1.6,
                tint: Rgb::new(0.9, 0.7, 0.5),
            },
            ..Default::default()
        })
    };
    v.push(case("principled-coat0.05-m0.3-a0.5", coated(0.3, 0.0, 0.5, 0.05), 0.7, R));
    v.push(case("principled-coat0.2-smooth-base", coated(0.0, 0.0, 0.0, 0.2), 0.4, R));
    v.push(case("principled-mirror-coat-a0.4-t0.5", coated(0.0, 0.5, 0.4, 0.0009), 0.5, R));
    v.push(case("principled-coat0.1-importance", coated(0.5, 0.0, 0.3, 0.1), 0.3, I));
    v
}

/// Number of χ² tests in this file (the Šidák family).
fn family_size() -> usize {
    cases_diffuse_conductor().len() + cases_dielectric().len() + cases_principled().len() + 3 + 2
}

fn chi2(name: &str) -> Chi2Test {
    let mut t = Chi2Test::new(name);
    t.significance = sidak(0.01, family_size());
    t.dump_dir = Some(std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("chi2"));
    t
}

fn rel_close(a: f32, b: f32, tol: f32) -> bool {
    (a - b).abs() <= tol * a.abs().max(b.abs()) + 1e-30
}

/// Runs the χ² test of one case and checks sample/eval/pdf consistency on the way.
fn run_case(c: &Case) {
    let mut worst = (0.0f32, String::new());
    let mut non_delta = 0usize;
    let report = chi2(&c.name).run(
        |uc, u| {
            let s = c.bxdf.sample(c.wo, uc, u, c.mode)?;
            assert!(s.pdf > 0.0 && s.f.is_finite() && s.f.min_element() >= 0.0, "{}: {s:?}", c.name);
            if s.flags.is_specular() {
                assert!(c.bxdf.flags().is_specular(), "{}: delta sample from a non-delta model", c.name);
                return None;
            }
            non_delta += 1;
            let f = c.bxdf.eval(c.wo, s.wi, c.mode);
            let pdf = c.bxdf.pdf(c.wo, s.wi, c.mode);
            let err_f = (s.f - f).abs().max_element() / f.max_element().max(1e-20);
            let err_p = (s.pdf - pdf).abs() / pdf.max(1e-20);
            if err_f.max(err_p) > worst.0 {
                worst = (err_f.max(err_p), format!("wi {} f {} vs {f}, pdf {} vs {pdf}", s.wi, s.f, s.pdf));
            }
            Some(s.wi)
        },
        |w| c.bxdf.pdf(c.wo, w, c.mode) as f64,
    );
    eprintln!("{} ({} pdf evals)", report.message, report.pdf_evals);
    assert!(report.passed, "{}", report.message);
    assert!(non_delta > 1000, "{}: too few non-delta samples", c.name);
    assert!(worst.0 < 2e-3, "{}: sample() disagrees with eval()/pdf(): {}", c.name, worst.1);
}

#[test]
fn chi2_diffuse_and_conductor() {
    cases_diffuse_conductor().iter().for_each(run_case);
}

#[test]
fn chi2_dielectric() {
    cases_dielectric().iter().for_each(run_case);
}

#[test]
fn chi2_principled() {
    cases_principled().iter().for_each(run_case);
}

/// The visible-normal sampler against its density, directly in the space of normals.
#[test]
fn chi2_visible_normals() {
    for (d, c) in [
        (TrowbridgeReitz::isotropic(0.1), 0.9),
        (TrowbridgeReitz::isotropic(0.7), 0.15),
        (TrowbridgeReitz::new(0.2, 0.9), -0.5),
    ] {
        let w = wo(c);
        let r = chi2(&format!("vndf-{:?}-c{c}", (d.alpha_x(), d.alpha_y())))
            .run(|_, u| Some(d.sample_visible(w, u)), |h| d.visible_pdf(w, h) as f64);
        assert!(r.passed, "{}", r.message);
    }
}

/// The world-space wrapper with a shading normal tilted 25° from ng: its guard must act on
/// `sample` and `pdf` alike.
#[test]
fn chi2_world_space_with_tilted_shading_normal() {
    let (s, c) = 25f32.to_radians().sin_cos();
    let frame = Frame::from_z(Vec3A::new(s, 0.0, c));
    let models: [(&str, Bxdf); 2] = [
        ("world-diffuse", Diffuse::new(Rgb::ONE).into()),
        ("world-dielectric-a0.4", Dielectric::new(0.4, 0.4, 1.5, Rgb::ONE).into()),
    ];
    for (name, m) in models {
        let b = Bsdf::new(frame, Vec3A::Z, m);
        let wo = Vec3A::new(-0.6, 0.2, 0.3).normalize();
        let r = chi2(name).run(
            |uc, u| b.sample(wo, uc, u, Transport::Radiance).map(|s| s.wi),
            |w| b.pdf(wo, w, Transport::Radiance) as f64,
        );
        assert!(r.passed, "{}", r.message);
        assert!(r.observed_total < 990_000, "{name}: the guard should discard some samples");
    }
}

/// Smooth conductor: the single delta sample has weight F(cos θo).
#[test]
fn delta_conductor_weight_is_fresnel() {
    let f0 = Rgb::new(0.9, 0.6, 0.3);
    for c in [1.0, 0.6, 0.1] {
        for (fresnel, want) in [
            (ConductorFresnel::Schlick(f0), fr_schlick(f0, c)),
            (gold(), fr_conductor_rgb(c, Rgb::new(0.143, 0.374, 1.442), Rgb::new(3.983, 2.385, 1.603))),
        ] {
            let m = Conductor::new(0.0, 0.0, fresnel);
            let w = wo(c);
            let s = m.sample(w, 0.3, Vec2::new(0.2, 0.7), Transport::Radiance).unwrap();
            assert_eq!(s.flags, LobeFlags::SPECULAR_REFLECTION);
            assert!((s.wi - Vec3A::new(-w.x, -w.y, w.z)).length() < 1e-6);
            assert!((s.weight() - want).abs().max_element() < 1e-6, "{} vs {want}", s.weight());
            assert_eq!(m.eval(w, s.wi, Transport::Radiance), Rgb::ZERO);
            assert_eq!(m.pdf(w, s.wi, Transport::Radiance), 0.0);
        }
    }
}

/// Smooth dielectric: reflection chosen with probability R (binomial check), weight 1 for
/// both lobes in importance mode (f|cos| = R resp. T), the η² rule in radiance mode,
/// and Snell's law.
#[test]
fn delta_dielectric_weights_follow_fresnel_and_eta2() {
    let eta = 1.5;
    let m = Dielectric::new(0.0, 0.0, eta, Rgb::ONE);
    for c in [0.9f32, 0.3, -0.9, -0.8, -0.5] {
        let w = wo(c);
        let r = fr_dielectric(c, eta);
        let etap = if c > 0.0 { eta } else { 1.0 / eta };
        let mut rng = Pcg32::new(11, c.to_bits() as u64);
        let (n, mut reflected) = (20_000, 0);
        for _ in 0..n {
            let uc = rng.next_f32();
            for mode in [Transport::Radiance, Transport::Importance] {
                let s = m.sample(w, uc, Vec2::ZERO, mode).unwrap();
                let fcos = s.f.x * s.wi.z.abs();
                if s.flags == LobeFlags::SPECULAR_REFLECTION {
                    assert!(rel_close(fcos, r, 1e-5) && rel_close(s.pdf, r, 1e-6) && s.eta == 1.0);
                    assert!((s.wi - Vec3A::new(-w.x, -w.y, w.z)).length() < 1e-6);
                } else {
                    assert_eq!(s.flags, LobeFlags::SPECULAR_TRANSMISSION);
                    let want = if mode == Transport::Radiance { (1.0 - r) / (etap * etap) } else { 1.0 - r };
                    assert!(rel_close(fcos, want, 1e-5), "c {c}: f|cos| {fcos} vs {want}");
                    assert!(rel_close(s.pdf, 1.0 - r, 1e-5) && s.eta == etap);
                    // Snell: sin θo = η' sin θi, on the other side.
                    let (so, si) = ((1.0 - c * c).sqrt(), (1.0 - s.wi.z * s.wi.z).sqrt());
                    assert!((so - etap * si).abs() < 1e-5 && s.wi.z * c < 0.0);
                }
            }
            reflected += (uc < r) as usize;
        }
        let sigma = (n as f32 * r * (1.0 - r)).sqrt().max(1.0);
        assert!((reflected as f32 - n as f32 * r).abs() < 5.0 * sigma);
        assert_eq!(r == 1.0, c == -0.5, "TIR only beyond the critical angle");
    }
}

/// Smooth principled: the merged mirror sample carries m·Schlick(c) + (1−m)(1−t)·τ·F_s +
/// (1−m)t·F, and its probability is that of the metal, specular and glass-reflection choices.
#[test]
fn delta_principled_mirror_weight() {
    let base = Rgb::new(0.8, 0.5, 0.3);
    for (m, t) in [(0.0, 0.0), (1.0, 0.0), (0.3, 0.5), (0.0, 1.0)] {
        let p = principled(m, t, 0.0);
        assert!(p.flags().is_specular() && (t == 1.0 || m == 1.0 || p.flags().is_diffuse()));
        for c in [0.9f32, 0.4] {
            let w = wo(c);
            let s = p.sample(w, 0.0, Vec2::new(0.5, 0.5), Transport::Radiance).unwrap();
            assert_eq!(s.flags, LobeFlags::SPECULAR_REFLECTION);
            let tint = Rgb::ONE.lerp(base, 0.5);
            let fs = fr_dielectric(c, eta_from_f0(f0_from_eta(1.5)));
            let want = m * fr_schlick(base, c)
                + tint * ((1.0 - m) * (1.0 - t) * fs)
                + Rgb::splat((1.0 - m) * t * fr_dielectric(c, 1.5));
            let fcos = s.f * c;
            assert!((fcos - want).abs().max_element() < 1e-5, "m {m} t {t}: {fcos} vs {want}");
            // Its probability: all mirror lobes' albedo estimates over the total.
            let e_metal = m * luminance(fr_schlick(base, c)).max(0.02);
            let fg = fr_dielectric(c, 1.5);
            let e_glass = (1.0 - m) * t * (fg + (1.0 - fg) * luminance(base));
            let e_spec = (1.0 - m) * (1.0 - t) * luminance(tint) * fs;
            let e_diff = (1.0 - m) * (1.0 - t) * luminance(base) * (1.0 - fs);
            let want_p = (e_metal + e_spec + e_glass * fg) / (e_metal + e_spec + e_glass + e_diff);
            assert!(rel_close(s.pdf, want_p, 1e-5), "{} vs {want_p}", s.pdf);
        }
    }
}
