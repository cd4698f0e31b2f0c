//! CPT prefilters the emission that next-event estimation reads on a textured area light: the
//! sampled point on the light is a vertex of the path, and its footprint is the eye
//! covariance carried through the receiver's BSDF towards it (Belcour et al. 2017 §4).
//!
//! - The footprint a connection predicts (`Footprints::toward`) is the one the tracer reaches
//!   when the BSDF samples that same direction (one set of operators, two entry points).
//! - A diffuse floor lit by a finely textured panel: at one sample per pixel `pt` (whose ray
//!   differentials end at a rough bounce, so its light samples read single texels) carries
//!   the texture's variance into every pixel; `cpt` reads the panel over the diffuse lobe's
//!   footprint and removes it. Both are compared with a converged unfiltered `pt` reference,
//!   whose image mean `cpt` must keep (prefiltering moves no energy here).

use covray_bsdf::{Bsdf, BsdfSample, Bxdf, Conductor, ConductorFresnel, LobeFlags, WorldSample};
use covray_core::geometry::SurfaceHit;
use covray_core::integrator::footprint::{CovarianceTracer, Footprints, surface_frame};
use covray_core::material::Material;
use covray_core::scene::Scene;
use covray_math::frame::reflect;
use covray_math::{Rgb, Vec2};
use covray_scene::*;
use covray_testkit::images::beauty_red;
use covray_testkit::scenes::{camera_scene, diffuse, instance, quad, scale_translate};
use covray_testkit::trace::facing;

fn glossy(hit: &SurfaceHit, alpha: f32) -> Bsdf {
    let bxdf: Bxdf = Conductor::new(alpha, alpha, ConductorFresnel::Schlick(Rgb::ONE)).into();
    Bsdf::new(Material::shading_frame(hit), hit.ng, bxdf)
}

#[test]
fn a_connection_predicts_the_footprint_a_sampled_direction_reaches() {
    let mut d = camera_scene([0.0, -4.0, 2.0], [0.0, 0.0, 0.0], 30.0, 64);
    let big = 8.0;
    d.meshes.push(quad("floor", [[-big, -big, 0.0], [big, -big, 0.0], [big, big, 0.0], [-big, big, 0.0]]));
    d.meshes.push(quad("wall", [[-big, 3.0, -big], [-big, 3.0, big], [big, 3.0, big], [big, 3.0, -big]]));
    d.materials.push(diffuse("m", 0.5));
    for m in ["floor", "wall"] {
        d.instances.push(instance(m, "m", scale_translate(1.0, [0.0; 3])));
    }
    let scene = Scene::build(&d).expect("scene");
    for (px, alpha) in [(Vec2::new(35.3, 29.9), 0.05f32), (Vec2::new(20.0, 50.0), 0.3)] {
        let ray = scene.camera.generate_ray(px, Vec2::splat(0.5));
        let dir = ray.d.normalize();
        let hit = facing(scene.intersect(&ray).expect("floor"), dir);
        let mut t = CovarianceTracer::start(&scene.camera, px, dir, 1);
        t.at_hit(dir, &hit).expect("footprint");
        let bsdf = glossy(&hit, alpha);
        // A direction off the mirror one, as a light sample would choose.
        let wi = (reflect(-dir, hit.ns) + 0.1 * covray_math::Vec3A::X).normalize();
        let next =
            scene.intersect(&covray_core::geometry::spawn_ray(hit.p, hit.p_err, hit.ng, wi)).expect("wall");
        let next = facing(next, wi);
        let frame = surface_frame(&next);
        let predicted = t.toward(&bsdf, dir, wi, (next.p - hit.p).length() as f64, &frame).expect("toward");
        let ws = WorldSample {
            local: BsdfSample {
                f: Rgb::ONE,
                wi: bsdf.frame.to_local(wi),
                pdf: 1.0,
                flags: LobeFlags::GLOSSY_REFLECTION,
                eta: 1.0,
            },
            wi,
        };
        t.scatter(&hit, &bsdf, dir, &ws);
        let reached = t.at_hit(wi, &next).expect("footprint").fp;
        for (p, r) in [(predicted.a, reached.a), (predicted.b, reached.b), (predicted.c, reached.c)] {
            let scale = reached.a.abs().max(reached.c.abs());
            assert!(
                (p - r).abs() <= 1e-6 * scale,
                "α={alpha}: connection footprint {predicted:?} vs sampled {reached:?}"
            );
        }
        assert!(reached.a > 0.0 && reached.c > 0.0, "a glossy bounce leaves a finite footprint");
    }
}

const N: u32 = 32;

/// A diffuse floor seen from straight above, lit only by a 1 × 1 panel over the camera whose
/// emission is a 64 × 64 checker of 0 and 2 (EWA-filtered), or its mean 1 (`flat`).
fn panel_scene(kind: IntegratorKind, spp: u32, flat: bool) -> SceneDesc {
    let mut d = camera_scene([0.0, 0.0, 1.2], [0.0, 0.0, 0.0], 60.0, N);
    d.camera.placement = Placement::LookAt { origin: [0.0, 0.0, 1.2], target: [0.0; 3], up: [0.0, 1.0, 0.0] };
    d.film.filter = FilterDesc::Box { radius: 0.5 };
    d.integrator.kind = kind;
    d.integrator.max_depth = 2;
    d.sampler.spp = spp;
    let n = 64usize;
    let data: Vec<f32> = (0..n * n)
        .map(|i| {
            if flat {
                1.0
            } else if (i % n + i / n).is_multiple_of(2) {
                0.0
            } else {
                2.0
            }
        })
        .collect();
    d.textures.push(TextureDesc::Image {
        name: "tex".into(),
        source: ImageSource::Inline { width: n as u32, height: n as u32, channels: 1, data },
        color_space: ColorSpace::Linear,
        filter: TexFilter::Ewa,
        wrap: WrapMode::Repeat,
        wrap_v: None,
        uv_scale: [1.0; 2],
        uv_rotation_deg: 0.0,
        uv_offset: [0.0; 2],
    });
    let mut lamp = diffuse("lamp", 0.0);
    lamp.emission = Some(ColorInput::Texture { texture: "tex".into(), scale: [1.0; 3], bias: [0.0; 3] });
    lamp.emission_two_sided = true;
    d.materials.push(lamp);
    d.materials.push(diffuse("floor", 0.8));
    d.meshes.push(quad("panel", [[-0.5, -0.5, 1.5], [0.5, -0.5, 1.5], [0.5, 0.5, 1.5], [-0.5, 0.5, 1.5]]));
    d.meshes.push(quad("floor", [[-3.0, -3.0, 0.0], [3.0, -3.0, 0.0], [3.0, 3.0, 0.0], [-3.0, 3.0, 0.0]]));
    d.instances.push(instance("panel", "lamp", scale_translate(1.0, [0.0; 3])));
    d.instances.push(instance("floor", "floor", scale_translate(1.0, [0.0; 3])));
    d
}

#[test]
fn light_samples_of_a_textured_panel_are_prefiltered() {
    let mut reference = panel_scene(IntegratorKind::Pt, 1024, false);
    reference.integrator.filter_textures = false;
    let r = beauty_red(&reference, 99);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let mse = |v: &[f64]| v.iter().zip(&r).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() / v.len() as f64;
    // The flat panel has the checker's mean: its error is the sampling noise of light and
    // BSDF directions alone, which no texture filter can remove.
    let (mut e_pt, mut e_cpt, mut e_flat, mut m_cpt) = (0.0, 0.0, 0.0, 0.0);
    let seeds = 4;
    for seed in 0..seeds {
        e_pt += mse(&beauty_red(&panel_scene(IntegratorKind::Pt, 1, false), seed));
        e_flat += mse(&beauty_red(&panel_scene(IntegratorKind::Pt, 1, true), seed));
        let c = beauty_red(&panel_scene(IntegratorKind::Cpt, 1, false), seed);
        e_cpt += mse(&c);
        m_cpt += mean(&c);
    }
    let k = 1.0 / seeds as f64;
    let (e_pt, e_cpt, e_flat, m_cpt) = (e_pt * k, e_cpt * k, e_flat * k, m_cpt * k);
    let removed = (e_pt - e_cpt) / (e_pt - e_flat);
    println!(
        "1 spp MSE: pt {e_pt:.3e}, cpt {e_cpt:.3e}, flat panel {e_flat:.3e}: {:.0}% of the texture's error removed; \
         mean cpt {m_cpt:.4} vs reference {:.4}",
        100.0 * removed,
        mean(&r)
    );
    assert!(
        removed > 0.9,
        "cpt's light samples must not read single texels: MSE {e_cpt:.3e} vs pt {e_pt:.3e}, flat {e_flat:.3e}"
    );
    assert!((m_cpt / mean(&r) - 1.0).abs() < 0.02, "prefiltering keeps the mean: {m_cpt} vs {}", mean(&r));
}
