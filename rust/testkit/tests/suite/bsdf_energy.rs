//! White-furnace energy, agreement with independently integrated single-scattering albedos,
//! and reciprocity.
//!
//! The references integrate the microfacet albedo over microfacet normals,
//! E(wo) = ∫ D(h) cos θh · (wo·h)/(cos θo cos θh) · [F G2(wo, wr) + (1−F) G2(wo, wt)] dω_h,
//! in the slope-space angle ψ (tan θh = α tan ψ, where D cos θh dω_h = sin ψ cos ψ dψ dφ / π),
//! with their own trigonometric GGX, Smith Λ, Walter Eq. 22 Fresnel and Snell refraction, so
//! they share no code with the models: a wrong Jacobian, G or D in `eval` shows up as a
//! mismatch with the sampled albedo (whose `f` and `pdf` the χ² suite ties to `eval`/`pdf`).

use covray_bsdf::{
    BxdfModel, Conductor, ConductorFresnel, Dielectric, Diffuse, Principled, PrincipledParams, Transport,
};
use covray_math::rng::Pcg32;
use covray_math::sampling::square_to_uniform_sphere;
use covray_math::{Rgb, Vec2, Vec3A};
use covray_testkit::furnace::{albedo_sampled, albedo_uniform, ggx_reference_albedo};

/// wo at cos θ = `c` (negative: inside), azimuth 1.1 rad.
fn wo(c: f32) -> Vec3A {
    let s = (1.0 - c * c).max(0.0).sqrt();
    Vec3A::new(s * 1.1f32.cos(), s * 1.1f32.sin(), c)
}

/// [`ggx_reference_albedo`] with the refracted light counted (dielectrics).
fn reference_albedo(alpha: f64, c: f64, eta: Option<f64>) -> f64 {
    ggx_reference_albedo(alpha, c, eta, true)
}

const SIDE: usize = 256; // 65 536 stratified samples per estimate

/// |estimate − reference| < 4 σ + `abs_tol`, where σ must itself be small: a heavy-tailed
/// estimator (e.g. an `eval` with a spurious singularity) has a huge σ and must not pass on it.
fn assert_close(est: f32, se: f32, reference: f64, abs_tol: f64, ctx: &str) {
    assert!(se < 0.01, "{ctx}: standard error {se} is too large to test anything");
    let tol = 4.0 * se as f64 + abs_tol;
    assert!((est as f64 - reference).abs() < tol, "{ctx}: {est} ± {se}, reference {reference}");
}

#[test]
fn lambertian_white_furnace() {
    let d = Diffuse::new(Rgb::ONE);
    for c in [1.0, 0.5, 0.05, -0.7] {
        let s = albedo_sampled(&d, wo(c), Transport::Radiance, SIDE, 1);
        assert!((s.total() - Rgb::ONE).abs().max_element() < 1e-5, "{:?}", s);
        let u = albedo_uniform(&d, wo(c), Transport::Radiance, SIDE, 2);
        assert_close(u.total().x, u.std_err.x, 1.0, 0.0, &format!("Lambert uniform cos {c}"));
    }
    // Reflectance above 1 is clamped, so the furnace never gains energy.
    let s = albedo_sampled(&Diffuse::new(Rgb::splat(3.0)), wo(0.5), Transport::Radiance, 16, 1);
    assert!((s.total() - Rgb::ONE).abs().max_element() < 1e-5);
}

#[test]
fn conductor_energy_matches_single_scattering() {
    let alphas = [0.01, 0.1, 0.3, 0.5, 0.8, 1.0];
    for c in [1.0f32, 0.5, 0.1] {
        let mut prev = (f32::INFINITY, f64::INFINITY);
        for a in alphas {
            let m = Conductor::new(a, a, ConductorFresnel::Schlick(Rgb::ONE));
            let s = albedo_sampled(&m, wo(c), Transport::Radiance, SIDE, 3);
            let (e, se) = (s.total().x, s.std_err.x);
            let r = reference_albedo(a as f64, c as f64, None);
            assert!(e <= 1.0 + 4.0 * se, "α {a} cos {c}: {e} > 1");
            assert_close(e, se, r, 1e-3, &format!("conductor α {a} cos {c} sampled"));
            // Away from grazing the single-scattering albedo falls with roughness; at cos θo = 0.1
            // it is not monotone (α = 0.1 loses more than α = 0.3 to the horizon), and the
            // reference agrees.
            if c >= 0.5 {
                assert!(r < prev.1 && e < prev.0, "energy must decrease with roughness: α {a} cos {c}");
            }
            if a >= 0.3 {
                let u = albedo_uniform(&m, wo(c), Transport::Radiance, SIDE, 4);
                assert_close(u.total().x, u.std_err.x, r, 1e-3, &format!("conductor α {a} cos {c} uniform"));
            }
            if a == 0.01 {
                assert!(e >= 0.99, "α = 0.01 loses almost nothing: {e}");
            }
            prev = (e, r);
        }
    }
    // An anisotropic coloured conductor stays below its Fresnel bound.
    let gold =
        ConductorFresnel::Complex { eta: Rgb::new(0.143, 0.374, 1.442), k: Rgb::new(3.983, 2.385, 1.603) };
    let m = Conductor::new(0.6, 0.1, gold);
    let s = albedo_sampled(&m, wo(0.4), Transport::Radiance, SIDE, 5);
    let u = albedo_uniform(&m, wo(0.4), Transport::Radiance, SIDE, 6);
    assert!(s.total().max_element() <= 1.0);
    for k in 0..3 {
        assert_close(s.total()[k], s.std_err[k] + u.std_err[k], u.total()[k] as f64, 0.0, "anisotropic gold");
    }
}

#[test]
fn dielectric_energy_and_eta_squared() {
    let eta = 1.5f32;
    for a in [0.0f32, 0.1, 0.3, 0.8] {
        for c in [0.8f32, 0.3, -0.8, -0.3] {
            let m = Dielectric::new(a, a, eta, Rgb::ONE);
            let imp = albedo_sampled(&m, wo(c), Transport::Importance, SIDE, 7);
            let rad = albedo_sampled(&m, wo(c), Transport::Radiance, SIDE, 7);
            let (e, se) = (imp.total().x, imp.std_err.x);
            let ctx = format!("α {a} cos {c}");
            assert!(e <= 1.0 + 4.0 * se, "{ctx}: importance albedo {e} > 1");
            if a == 0.0 {
                assert!((e - 1.0).abs() < 1e-5, "{ctx}: smooth glass loses nothing: {e}");
            } else {
                let n = if c > 0.0 { eta } else { 1.0 / eta } as f64;
                let r = reference_albedo(a as f64, c.abs() as f64, Some(n));
                assert_close(e, se, r, 1.5e-3, &format!("{ctx} sampled"));
                // The sampled albedo only sees f/pdf; integrating `eval` alone catches an error
                // shared by both (e.g. in the refraction Jacobian).
                if a >= 0.3 {
                    let u = albedo_uniform(&m, wo(c), Transport::Importance, 512, 8);
                    assert_close(u.total().x, u.std_err.x, r, 2e-3, &format!("{ctx} uniform"));
                }
            }
            // Same samples: radiance transmission is importance transmission / η'².
            let etap = if c > 0.0 { eta } else { 1.0 / eta };
            assert!((rad.reflect - imp.reflect).abs().max_element() < 1e-6, "{ctx}");
            let want = imp.transmit / (etap * etap);
            assert!((rad.transmit - want).abs().max_element() < 1e-4 * want.max_element() + 1e-7, "{ctx}");
            assert!(imp.transmit.x > 0.05 || c == -0.3, "{ctx}: transmission expected");
        }
    }
}

fn principled_grid() -> Vec<(PrincipledParams, String)> {
    let mut v = Vec::new();
    for metallic in [0.0, 0.5, 1.0] {
        for transmission in [0.0, 0.5, 1.0] {
            for alpha in [0.0, 0.05, 0.3, 1.0] {
                for (specular, tint) in [(0.5, 0.0), (1.0, 1.0), (0.0, 0.0)] {
                    let p = PrincipledParams {
                        base_color: Rgb::ONE,
                        metallic,
                        alpha,
                        transmission,
                        specular,
                        specular_tint: tint,
                        eta: 1.5,
                        ..Default::default()
                    };
                    v.push((
                        p,
                        format!("m {metallic} t {transmission} α {alpha} spec {specular} tint {tint}"),
                    ));
                }
            }
        }
    }
    v
}

#[test]
fn principled_is_energy_conserving() {
    let mut worst = 0.0f32;
    for (p, name) in principled_grid() {
        let m = Principled::new(p);
        let cosines: &[f32] = if p.transmission > 0.0 { &[1.0, 0.5, 0.1, -0.6] } else { &[1.0, 0.5, 0.1] };
        for &c in cosines {
            let s = albedo_sampled(&m, wo(c), Transport::Importance, 128, 8);
            let e = s.total().max_element();
            worst = worst.max(e);
            assert!(e <= 1.0 + 4.0 * s.std_err.max_element(), "{name} cos {c}: albedo {e}");
            // (Uniform sampling of a narrow glass lobe is too noisy to compare: α = 1 only there.)
            if p.alpha == 1.0 || p.alpha >= 0.3 && p.transmission == 0.0 {
                let u = albedo_uniform(&m, wo(c), Transport::Importance, 512, 9);
                for k in 0..3 {
                    let se = s.std_err[k] + u.std_err[k];
                    assert_close(s.total()[k], se, u.total()[k] as f64, 2e-3, &format!("{name} cos {c}"));
                }
            }
        }
    }
    eprintln!("principled: largest white-furnace albedo {worst}");
    assert!(worst > 0.9, "white principled should reflect most light: {worst}");
}

#[test]
fn principled_limits_are_the_plain_models() {
    let base = Rgb::new(0.9, 0.5, 0.2);
    let p = |metallic, transmission, specular| {
        Principled::new(PrincipledParams {
            base_color: base,
            metallic,
            alpha: 0.2,
            transmission,
            specular,
            ..Default::default()
        })
    };
    let metal = Conductor::new(0.2, 0.2, ConductorFresnel::Schlick(base));
    let glass = Dielectric::new(0.2, 0.2, 1.5, base);
    let diffuse = Diffuse::new(base);
    let pairs: [(&dyn BxdfModel, &dyn BxdfModel); 3] =
        [(&p(1.0, 0.0, 0.5), &metal), (&p(0.0, 1.0, 0.5), &glass), (&p(0.0, 0.0, 0.0), &diffuse)];
    let mut rng = Pcg32::new(5, 5);
    for (a, b) in pairs {
        for _ in 0..2000 {
            let wo = square_to_uniform_sphere(Vec2::new(rng.next_f32(), rng.next_f32()));
            let wi = square_to_uniform_sphere(Vec2::new(rng.next_f32(), rng.next_f32()));
            for mode in [Transport::Radiance, Transport::Importance] {
                let (fa, fb) = (a.eval(wo, wi, mode), b.eval(wo, wi, mode));
                assert!((fa - fb).abs().max_element() <= 1e-5 * fb.max_element().max(1.0), "{fa} vs {fb}");
                let (pa, pb) = (a.pdf(wo, wi, mode), b.pdf(wo, wi, mode));
                assert!((pa - pb).abs() <= 1e-5 * pb.max(1.0), "{pa} vs {pb}");
            }
        }
    }
}

/// f(wo, wi) = f(wi, wo) for reflection pairs; for refraction in radiance mode the generalized
/// reciprocity f(wo, wi)/η_o² = f(wi, wo)/η_i² (Veach 1997 Eq. 5.14, η_o, η_i the indices on
/// the sides of wo, wi), and the importance BSDF is the adjoint f_imp(wo, wi) = f_rad(wi, wo).
/// The blends of normal-map filtering are not reciprocal (their map part stands for a
/// normal-mapped surface, which is not; covray-bsdf `lobe` docs): for them only the adjoint
/// is checked, and the radiance pair must differ somewhere, so that the exemption is needed.
#[test]
fn reciprocity() {
    let gold =
        ConductorFresnel::Complex { eta: Rgb::new(0.143, 0.374, 1.442), k: Rgb::new(3.983, 2.385, 1.603) };
    let principled = |m, t| {
        Principled::new(PrincipledParams {
            base_color: Rgb::new(0.7, 0.4, 0.2),
            metallic: m,
            alpha: 0.15,
            transmission: t,
            specular_tint: 0.3,
            ..Default::default()
        })
    };
    let models: Vec<(&str, Box<dyn BxdfModel>, f32)> = vec![
        ("diffuse", Box::new(Diffuse::new(Rgb::splat(0.6))), 1.0),
        ("conductor", Box::new(Conductor::new(0.1, 0.4, gold)), 1.0),
        ("dielectric", Box::new(Dielectric::new(0.3, 0.3, 1.5, Rgb::ONE)), 1.5),
        ("dielectric-aniso", Box::new(Dielectric::new(0.1, 0.6, 1.33, Rgb::ONE)), 1.33),
        ("principled-opaque", Box::new(principled(0.3, 0.0)), 1.5),
        ("principled-glass", Box::new(principled(0.2, 0.6)), 1.5),
        ("conductor-blend", Box::new(Conductor::new(0.35, 0.2, gold).with_beckmann_share(0.6)), 1.0),
        ("principled-glass-blend", Box::new(principled(0.2, 0.6).with_beckmann_share(0.8)), 1.5),
    ];
    let mut rng = Pcg32::new(77, 1);
    for (name, m, eta) in &models {
        let (mut n_refl, mut n_trans, mut non_reciprocal) = (0, 0, false);
        for _ in 0..20_000 {
            let a = square_to_uniform_sphere(Vec2::new(rng.next_f32(), rng.next_f32()));
            let b = square_to_uniform_sphere(Vec2::new(rng.next_f32(), rng.next_f32()));
            let fab = m.eval(a, b, Transport::Radiance);
            let fba = m.eval(b, a, Transport::Radiance);
            let scale = fab.max_element().max(fba.max_element());
            if scale == 0.0 {
                continue;
            }
            let idx = |w: Vec3A| if w.z > 0.0 { 1.0 } else { *eta };
            // Refraction near the critical angle is ill-conditioned in f32 (cos θt comes from
            // η² − 1 + cos²θ with cancellation): pairs whose microfacet is nearly tangent to
            // either direction get a looser bound.
            let mut tol = 1e-3;
            let (sa, sb) = if a.z * b.z > 0.0 {
                n_refl += 1;
                (1.0, 1.0)
            } else {
                n_trans += 1;
                let h = (a * idx(a) + b * idx(b)).normalize();
                let cos_h = h.dot(a).abs().min(h.dot(b).abs());
                if cos_h < 0.01 {
                    continue; // conditioning ~ 1/cos θt: f32 cannot resolve these
                } else if cos_h < 0.1 {
                    tol = 2e-2;
                }
                (idx(a) * idx(a), idx(b) * idx(b))
            };
            let (l, r) = (fab / sa, fba / sb);
            // (An absolute 10⁻⁷ covers pairs on the edge of a microfacet's sign conditions.)
            let err = (l - r).abs().max_element();
            let within = err <= tol * l.max_element().max(r.max_element()) + 1e-7;
            if name.ends_with("-blend") {
                non_reciprocal |= !within;
            } else {
                assert!(within, "{name} {a} {b}: {l} vs {r}");
            }
            let imp = m.eval(a, b, Transport::Importance);
            assert!(
                (imp - fba).abs().max_element() <= tol * scale + 1e-7,
                "{name}: importance is not the adjoint"
            );
        }
        assert!(n_refl > 1000 && (n_trans > 1000) == (*eta != 1.0 && !name.contains("opaque")), "{name}");
        assert_eq!(non_reciprocal, name.ends_with("-blend"), "{name}: radiance pairs (non-)reciprocal");
    }
}

/// Widening compensation (covray-bsdf `microfacet` docs): a white conductor widened from
/// α = 0.09 to (0.37, 0.28) gets back the narrow lobe's albedo at normal incidence, no
/// compensated model (conductor, principled) exceeds albedo 1 at any incidence, grazing
/// included, and glass (not compensated: the F = 1 table would create energy) is unchanged.
#[test]
fn widening_compensation_restores_albedo_without_creating_energy() {
    let white = ConductorFresnel::Schlick(Rgb::ONE);
    let narrow = Conductor::new(0.09, 0.09, white);
    let wide = Conductor::new(0.37, 0.28, white);
    let comp = wide.with_widening_compensation(0.09, 0.09);
    let e_n = albedo_sampled(&narrow, wo(1.0), Transport::Radiance, 128, 3).total().y;
    let e_w = albedo_sampled(&wide, wo(1.0), Transport::Radiance, 128, 3).total().y;
    let e_c = albedo_sampled(&comp, wo(1.0), Transport::Radiance, 128, 3).total().y;
    assert!(e_w < e_n - 0.1, "the wide lobe loses energy: {e_w} vs {e_n}");
    assert!((e_c - e_n).abs() < 5e-3, "compensated {e_c} vs narrow {e_n}");
    let glass = Dielectric::new(0.37, 0.28, 1.5, Rgb::ONE).with_widening_compensation(0.0, 0.0);
    let pr = Principled::new(PrincipledParams { base_color: Rgb::ONE, alpha: 0.4, ..Default::default() })
        .with_widening_compensation(0.09);
    let metal = Principled::new(PrincipledParams {
        base_color: Rgb::ONE,
        metallic: 1.0,
        alpha: 0.4,
        ..Default::default()
    })
    .with_widening_compensation(0.09);
    assert_eq!(glass, Dielectric::new(0.37, 0.28, 1.5, Rgb::ONE));
    assert!(pr.energy_compensation().constant() > 1.05);
    let mut worst = 0.0f32;
    for c in [1.0f32, 0.7, 0.4, 0.15, 0.05, 0.02, -0.3, -0.8] {
        let mut check = |name: &str, s: covray_testkit::furnace::Albedo| {
            let e = s.total().max_element();
            worst = worst.max(e);
            assert!(e <= 1.0 + 4.0 * s.std_err.max_element() + 1e-3, "{name} cos {c}: albedo {e}");
        };
        check("glass", albedo_sampled(&glass, wo(c), Transport::Importance, 128, 5));
        if c > 0.0 {
            check("conductor", albedo_sampled(&comp, wo(c), Transport::Radiance, 128, 4));
            check("principled", albedo_sampled(&pr, wo(c), Transport::Radiance, 128, 6));
            check("principled metal", albedo_sampled(&metal, wo(c), Transport::Radiance, 128, 7));
        }
    }
    eprintln!(
        "widening compensation: narrow {e_n:.4}, wide {e_w:.4}, compensated {e_c:.4}; largest albedo {worst:.4}"
    );
}

/// A blend of GGX and the map's facet aggregate (covray-bsdf `lobe`): its sampled and
/// uniformly estimated albedos agree, for radiance and for the adjoint (the blended density
/// matches what is sampled), the unmasked aggregate keeps more light than GGX of the same
/// widths, and compensated blends restore the narrow lobe's
/// normal-incidence albedo without exceeding 1 anywhere.
#[test]
fn blended_lobes_conserve_energy_and_are_compensated() {
    let white = ConductorFresnel::Schlick(Rgb::ONE);
    let narrow =
        albedo_sampled(&Conductor::new(0.04, 0.04, white), wo(1.0), Transport::Radiance, 128, 3).total().y;
    let mut prev = 0.0f32;
    for b in [0.0f32, 0.5, 1.0] {
        let m = Conductor::new(0.37, 0.3, white).with_beckmann_share(b);
        for c in [1.0f32, 0.6, 0.2] {
            // Radiance, and the adjoint of light paths (which is not bounded by 1).
            for (mode, seed) in [(Transport::Radiance, 11), (Transport::Importance, 15)] {
                let s = albedo_sampled(&m, wo(c), mode, SIDE, seed);
                let u = albedo_uniform(&m, wo(c), mode, SIDE, seed + 1);
                let what = format!("blend {b} cos {c}, {mode:?}");
                assert_close(s.total().y, s.std_err.y + u.std_err.y, u.total().y as f64, 1e-3, &what);
                if mode == Transport::Radiance {
                    assert!(s.total().y <= 1.0 + 4.0 * s.std_err.y, "{what}: {}", s.total().y);
                    if c == 1.0 {
                        assert!(s.total().y > prev, "b {b}: a larger map share keeps more light");
                        prev = s.total().y;
                    }
                }
            }
        }
        let comp = m.with_widening_compensation(0.04, 0.04);
        let e = albedo_sampled(&comp, wo(1.0), Transport::Radiance, 128, 13).total().y;
        assert!((e - narrow).abs() < 6e-3, "b {b}: compensated {e} vs narrow {narrow}");
        for c in [0.7f32, 0.3, 0.1, 0.03] {
            let s = albedo_sampled(&comp, wo(c), Transport::Radiance, 128, 14);
            assert!(s.total().y <= 1.0 + 4.0 * s.std_err.y + 1e-3, "b {b} cos {c}: {}", s.total().y);
        }
    }
}
