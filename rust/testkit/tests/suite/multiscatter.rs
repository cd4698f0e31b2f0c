//! Multiple-scattering compensation and albedo-scaled layering (`covray_bsdf::multiscatter`),
//! against independent integrals: the white furnace (a compensated lobe with F = 1 keeps all
//! the light, from every direction), the multi-bounce Fresnel of a coloured lobe (E and E_avg
//! from the suite's own trigonometric quadrature, not the models' tables), the tabulated
//! specular albedo against that quadrature, and the adjoint the eye-side factor requires.

use covray_bsdf::multiscatter::dielectric_specular_albedo;
use covray_bsdf::{
    BxdfModel, Conductor, ConductorFresnel, Layering, Principled, PrincipledParams, Transport,
};
use covray_math::rng::Pcg32;
use covray_math::sampling::square_to_uniform_sphere;
use covray_math::{Rgb, Vec2, Vec3A};
use covray_testkit::furnace::{albedo_sampled, ggx_reference_albedo};

const SIDE: usize = 192;

fn wo(c: f32) -> Vec3A {
    let s = (1.0 - c * c).max(0.0).sqrt();
    Vec3A::new(s * 0.7f32.cos(), s * 0.7f32.sin(), c)
}

fn compensated(alpha: f32, f: ConductorFresnel) -> Conductor {
    let c = Conductor::new(alpha, alpha, f);
    c.with_multiscatter(c.fresnel().hemispherical_average())
}

#[test]
fn compensated_white_lobe_keeps_all_light() {
    for alpha in [0.05f32, 0.3, 0.64, 1.0] {
        for c in [1.0f32, 0.7, 0.3, 0.1] {
            let m = compensated(alpha, ConductorFresnel::Schlick(Rgb::ONE));
            let s = albedo_sampled(&m, wo(c), Transport::Radiance, SIDE, 11);
            let (e, se) = (s.total().x, s.std_err.x);
            assert!(se < 0.01, "α {alpha} cos {c}: σ {se}");
            assert!((e - 1.0).abs() < 4.0 * se + 0.012, "α {alpha} cos {c}: albedo {e} ± {se}, want 1");
            // Without the compensation the same lobe loses light (the test can fail).
            let plain = Conductor::new(alpha, alpha, ConductorFresnel::Schlick(Rgb::ONE));
            let p = albedo_sampled(&plain, wo(c), Transport::Radiance, SIDE, 12).total().x;
            if alpha >= 0.3 {
                assert!(p < 0.97, "α {alpha} cos {c}: the single-scattering lobe keeps {p}");
            }
        }
    }
}

/// E_avg = 2∫ E μ dμ by the midpoint rule over the independent reference.
fn reference_e_avg(alpha: f64) -> f64 {
    const M: usize = 24;
    (0..M)
        .map(|j| (j as f64 + 0.5) / M as f64)
        .map(|mu| 2.0 * ggx_reference_albedo(alpha, mu, None, false) * mu)
        .sum::<f64>()
        / M as f64
}

#[test]
fn coloured_lobe_gains_the_multi_bounce_fresnel() {
    // Constant F: albedo F (E + F_ms (1 − E)), F_ms = F E_avg / (1 − F (1 − E_avg)).
    let f = 0.6f64;
    for alpha in [0.3f32, 0.8] {
        let e_avg = reference_e_avg(alpha as f64);
        let fms = f * e_avg / (1.0 - f * (1.0 - e_avg));
        for c in [0.9f32, 0.4] {
            let e = ggx_reference_albedo(alpha as f64, c as f64, None, false);
            let want = f * (e + fms * (1.0 - e));
            let m = compensated(alpha, ConductorFresnel::Constant(Rgb::splat(f as f32)));
            let s = albedo_sampled(&m, wo(c), Transport::Radiance, SIDE, 13);
            let (got, se) = (s.total().x as f64, s.std_err.x as f64);
            assert!((got - want).abs() < 4.0 * se + 0.006, "α {alpha} cos {c}: {got} ± {se}, want {want}");
        }
    }
}

#[test]
fn tabulated_specular_albedo_matches_the_reference() {
    let mut worst = 0.0f64;
    for alpha in [0.0f32, 0.02, 0.1, 0.27, 0.5, 0.81] {
        for c in [1.0f32, 0.83, 0.5, 0.22, 0.06] {
            for eta in [1.33f32, 1.5, 1.9] {
                let got = dielectric_specular_albedo(alpha, c, eta) as f64;
                let want = if alpha == 0.0 {
                    covray_bsdf::fresnel::fr_dielectric(c, eta) as f64
                } else {
                    ggx_reference_albedo(alpha as f64, c as f64, Some(eta as f64), false)
                };
                worst = worst.max((got - want).abs());
                // Interpolation near grazing incidence, where R changes fastest with α and μ.
                let tol = if c < 0.1 { 0.005 } else { 0.002 };
                assert!((got - want).abs() < tol, "α {alpha} cos {c} η {eta}: table {got}, reference {want}");
            }
        }
    }
    println!("specular albedo table: largest error {worst:.5}");
}

fn principled(base: Rgb, alpha: f32, multiscatter: bool) -> Principled {
    Principled::new(PrincipledParams {
        base_color: base,
        alpha,
        multiscatter,
        layering: Layering::Albedo,
        ..Default::default()
    })
}

#[test]
fn albedo_layering_with_a_white_base_keeps_all_light() {
    for ms in [false, true] {
        for alpha in [0.0f32, 0.04, 0.25, 0.64, 1.0] {
            for c in [1.0f32, 0.6, 0.25, 0.08] {
                let m = principled(Rgb::ONE, alpha, ms);
                let s = albedo_sampled(&m, wo(c), Transport::Radiance, SIDE, 14);
                let (e, se) = (s.total().x, s.std_err.x);
                assert!((e - 1.0).abs() < 4.0 * se + 0.01, "ms {ms} α {alpha} cos {c}: {e} ± {se}");
            }
        }
    }
    // The Fresnel layering loses light under the same layer (what Albedo layering changes).
    let fresnel =
        Principled::new(PrincipledParams { base_color: Rgb::ONE, alpha: 0.25, ..Default::default() });
    let e = albedo_sampled(&fresnel, wo(1.0), Transport::Radiance, SIDE, 15).total().x;
    assert!(e < 0.95, "Fresnel layering keeps {e}");
}

#[test]
fn eye_side_factors_have_their_adjoint() {
    let models: Vec<(&str, Box<dyn BxdfModel>)> = vec![
        ("compensated metal", Box::new(compensated(0.5, ConductorFresnel::Schlick(Rgb::new(0.9, 0.6, 0.3))))),
        ("albedo-layered", Box::new(principled(Rgb::new(0.7, 0.4, 0.2), 0.4, true))),
        ("coated", Box::new(coated(Rgb::new(0.7, 0.4, 0.2), 0.1, Rgb::new(0.9, 0.6, 0.4)))),
        (
            "albedo-layered metal",
            Box::new(Principled::new(PrincipledParams {
                base_color: Rgb::new(0.7, 0.4, 0.2),
                metallic: 0.5,
                alpha: 0.6,
                multiscatter: true,
                layering: Layering::Albedo,
                ..Default::default()
            })),
        ),
    ];
    let mut rng = Pcg32::new(5, 3);
    for (name, m) in &models {
        let mut asymmetric = false;
        for _ in 0..2000 {
            let a = square_to_uniform_sphere(Vec2::new(rng.next_f32(), rng.next_f32()));
            let mut b = square_to_uniform_sphere(Vec2::new(rng.next_f32(), rng.next_f32()));
            if a.z * b.z < 0.0 {
                b.z = -b.z;
            }
            let fr = m.eval(a, b, Transport::Radiance);
            let fi = m.eval(b, a, Transport::Importance);
            assert!((fr - fi).abs().max_element() <= 1e-5 * (1.0 + fr.max_element()), "{name}: {fr} vs {fi}");
            let swapped = m.eval(b, a, Transport::Radiance);
            asymmetric |= (fr - swapped).abs().max_element() > 1e-3 * fr.max_element();
        }
        // The factor depends on the eye side, so swapping the directions alone changes f.
        assert!(asymmetric, "{name} came out reciprocal: the eye-side factor is missing");
    }
}

fn coated(base: Rgb, coat_alpha: f32, tint: Rgb) -> Principled {
    Principled::new(PrincipledParams {
        base_color: base,
        alpha: 0.3,
        multiscatter: true,
        layering: Layering::Albedo,
        coat: covray_bsdf::CoatParams { weight: 1.0, alpha: coat_alpha, eta: 1.5, tint },
        ..Default::default()
    })
}

#[test]
fn a_clear_coat_over_a_white_base_keeps_all_light() {
    for coat_alpha in [0.0009f32, 0.04, 0.3] {
        for c in [1.0f32, 0.6, 0.2] {
            let m = coated(Rgb::ONE, coat_alpha, Rgb::ONE);
            let s = albedo_sampled(&m, wo(c), Transport::Radiance, SIDE, 16);
            let (e, se) = (s.total().x, s.std_err.x);
            assert!((e - 1.0).abs() < 4.0 * se + 0.012, "coat α {coat_alpha} cos {c}: {e} ± {se}");
        }
    }
}

#[test]
fn coat_tint_is_beers_law_along_the_refracted_view() {
    // A white base under a coat tinted 0.5: at normal incidence the base returns (1 − E_c) 0.5,
    // at cos θo = 0.5 it returns (1 − E_c) 0.5^(1/cos θt), cos θt = √(1 − 0.75/1.5²).
    for c in [1.0f32, 0.5] {
        let m = coated(Rgb::ONE, 0.04, Rgb::splat(0.5));
        let white = coated(Rgb::ONE, 0.04, Rgb::ONE);
        let coat = covray_bsdf::coat::Coat::new(covray_bsdf::CoatParams {
            weight: 1.0,
            alpha: 0.04,
            eta: 1.5,
            tint: Rgb::ONE,
        });
        let e_c = coat.expect("a coat").albedo(c); // the white base under it returns all it gets
        let cos_t = (1.0 - (1.0 - c * c) / 2.25).sqrt();
        let want = e_c + (1.0 - e_c) * 0.5f32.powf(1.0 / cos_t);
        let s = albedo_sampled(&m, wo(c), Transport::Radiance, SIDE, 18);
        assert!((s.total().x - want).abs() < 4.0 * s.std_err.x + 0.01, "cos {c}: {} vs {want}", s.total().x);
        let w = albedo_sampled(&white, wo(c), Transport::Radiance, SIDE, 19).total().x;
        assert!(s.total().x < w - 0.2, "the tint darkens: {} vs {w}", s.total().x);
    }
}
