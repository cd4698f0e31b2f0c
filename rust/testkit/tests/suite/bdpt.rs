//! `bdpt`: the MIS weights of every strategy that can produce a path sum to one; light
//! tracing alone agrees with `pt`; the full integrator converges to `pt`'s image and to the
//! Mitsuba references (block z-tests, tests/scenes).

use covray_core::film::Film;
use covray_core::integrator::Counters;
use covray_core::integrator::bdpt::{self, lens::CameraModel};
use covray_core::render::{NoProgress, RenderOptions, render};
use covray_core::sampler::Sampler;
use covray_core::scene::Scene;
use covray_math::Vec2;
use covray_scene::*;
use covray_testkit::batches::{light_tracing_batches, pt_reference, rgb_of, t_quantile_two_sided};
use covray_testkit::scenes::*;
use covray_testkit::zstat::RgbImage;
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A box with diffuse walls, a smooth-shaded (low-poly) glossy sphere, a glass sphere, and
/// every kind of light: area (emissive quad), point, spot, and a constant environment
/// through the open sides.
fn mixed_scene(res: u32) -> SceneDesc {
    let mut d = camera_scene([0.0, -3.6, 1.0], [0.0, 0.0, 0.9], 45.0, res);
    let q = |n: &str, p: [[f32; 3]; 4]| quad(n, p);
    d.meshes.push(q("floor", [[-1.5, -4.0, 0.0], [1.5, -4.0, 0.0], [1.5, 1.5, 0.0], [-1.5, 1.5, 0.0]]));
    d.meshes.push(q("back", [[-1.5, 1.5, 0.0], [1.5, 1.5, 0.0], [1.5, 1.5, 2.5], [-1.5, 1.5, 2.5]]));
    d.meshes.push(q("left", [[-1.5, -4.0, 0.0], [-1.5, 1.5, 0.0], [-1.5, 1.5, 2.5], [-1.5, -4.0, 2.5]]));
    d.meshes.push(q("lamp", [[-0.3, 0.2, 2.45], [0.3, 0.2, 2.45], [0.3, 0.8, 2.45], [-0.3, 0.8, 2.45]]));
    d.meshes.push(uv_sphere("ball", [0.5, 0.3, 0.45], 0.45, 8, 12, true));
    d.meshes.push(uv_sphere("glass", [-0.55, -0.2, 0.4], 0.4, 16, 24, true));
    d.materials.push(diffuse("white", 0.7));
    let mut red = diffuse("red", 0.5);
    red.bsdf = BsdfDesc::Diffuse { reflectance: ColorInput::Rgb([0.6, 0.2, 0.15]) };
    d.materials.push(red);
    let mut lamp = diffuse("lamp", 0.0);
    lamp.emission = Some(ColorInput::Rgb([6.0, 5.5, 5.0]));
    lamp.emission_two_sided = false;
    d.materials.push(lamp);
    let mut metal = diffuse("metal", 0.0);
    metal.bsdf = BsdfDesc::Conductor {
        roughness: FloatInput::Value(0.35),
        anisotropy: 0.0,
        fresnel: ConductorFresnel::Schlick(ColorInput::Rgb([0.9, 0.7, 0.4])),
        multiscatter: false,
    };
    d.materials.push(metal);
    let mut glass = diffuse("glass", 0.0);
    glass.bsdf = BsdfDesc::Dielectric {
        roughness: FloatInput::Value(0.0),
        ior: 1.5,
        transmittance: ColorInput::Grey(1.0),
    };
    d.materials.push(glass);
    for (m, mat) in [
        ("floor", "white"),
        ("back", "white"),
        ("left", "red"),
        ("lamp", "lamp"),
        ("ball", "metal"),
        ("glass", "glass"),
    ] {
        d.instances.push(instance(m, mat, identity16()));
    }
    d.lights.push(LightDesc::Point {
        position: [0.8, -1.0, 2.0],
        intensity: [1.5, 1.5, 1.5],
        radius: 0.0,
        soft_falloff: false,
    });
    d.lights.push(LightDesc::Spot {
        position: [1.3, -2.0, 2.2],
        direction: [-0.5, 0.8, -0.6],
        intensity: [4.0, 3.0, 2.0],
        cone_angle_deg: 25.0,
        cone_delta_deg: 8.0,
        radius: 0.0,
        soft_falloff: false,
    });
    d.world = WorldDesc::Constant { radiance: [0.15, 0.2, 0.3] };
    d.integrator.max_depth = 6;
    d.sampler.kind = SamplerKind::Independent;
    d
}

/// For random camera samples: every strategy's weight equals the weight of the same path
/// rebuilt from its vertices, and the weights of all strategies that can produce a path sum
/// to one.
#[test]
fn mis_weights_of_all_strategies_sum_to_one() {
    let d = mixed_scene(32);
    let scene = Scene::build(&d).unwrap();
    let cam = CameraModel::new(&scene.camera, &scene.film, scene.filter.radius());
    let mut c = Counters::default();
    let (mut light, mut camera, mut mis) = (Vec::new(), Vec::new(), Vec::new());
    let (mut checked, mut by_len) = (0usize, [0usize; 8]);
    for i in 0..3000u32 {
        let mut sampler = Sampler::new(SamplerKind::Independent, 11, i % 32, i / 32, i);
        let p = Vec2::new(sampler.get_1d() * 32.0, sampler.get_1d() * 32.0);
        let ray = scene.camera.generate_ray(p, Vec2::splat(0.5));
        bdpt::camera_subpath(&scene, &cam, ray, &mut camera, &mut sampler, &mut c, None);
        bdpt::light_subpath(&scene, &mut light, &mut sampler, &mut c);
        for t in 1..=camera.len() {
            for s in 0..=light.len() {
                if s + t < 3 || (s == 1 && t == 1) || s + t - 1 > 6 {
                    continue;
                }
                let Some(con) =
                    bdpt::connect(&scene, &cam, &light, &camera, s, t, &mut sampler, &mut c, &mut mis)
                else {
                    continue;
                };
                let path = bdpt::full_path(&light, &camera, s, t, con.sampled.as_ref());
                let again = bdpt::resplit_weight(&scene, &cam, &path, s);
                assert!(
                    (con.w - again).abs() <= 2e-3 * con.w.max(1e-2),
                    "s={s} t={t}: recorded weight {} vs rebuilt {again}",
                    con.w
                );
                let n = path.len();
                let mut sum = 0.0f64;
                for sp in 0..n {
                    if bdpt::strategy_possible(&scene, &path, sp) {
                        sum += bdpt::resplit_weight(&scene, &cam, &path, sp) as f64;
                    }
                }
                assert!((sum - 1.0).abs() < 2e-3, "s={s} t={t} n={n}: weights sum to {sum}");
                checked += 1;
                by_len[n.min(7)] += 1;
            }
        }
    }
    assert!(checked > 2000, "{checked}");
    assert!(by_len[3] > 100 && by_len[5] > 100, "{by_len:?}");
}

/// Beauty (RGB) of `seeds` independent renders.
fn batches(scene: &Scene, spp: u32, seeds: u64) -> Vec<Vec<f32>> {
    (0..seeds)
        .map(|k| {
            let opts = RenderOptions { spp: Some(spp), threads: 0, seed: Some(100 + k) };
            let (film, stats) = render(scene, &opts, &NoProgress).unwrap();
            assert_eq!(stats.counters.rejected, 0);
            rgb_of(&film.develop()[0].data, 4)
        })
        .collect()
}

/// Block test of independent renders (`batches`) against a reference with known variance of
/// its pixel means. The variance of each block mean of the test comes from the spread of the
/// batches' block means (so correlations between pixels, which light-tracing splats create,
/// are accounted for), with K − 1 degrees of freedom: the threshold is Student's t at the
/// Šidák-corrected level.
fn assert_batches_close(name: &str, batches: &[Vec<f32>], reference: &(RgbImage, RgbImage), block: usize) {
    let (w, h) = (reference.0.width, reference.0.height);
    let k = batches.len();
    let imgs: Vec<RgbImage> =
        batches.iter().map(|b| RgbImage { width: w, height: h, data: b.clone() }).collect();
    let (nbx, nby) = (w / block, h / block);
    let tests = nbx * nby * 3;
    let threshold = t_quantile_two_sided(covray_testkit::special::sidak(1e-3, tests), (k - 1) as f64);
    let (mut worst, mut worst_at) = (0.0f64, (0, 0, 0));
    let (mut sum_t, mut sum_r) = (0.0f64, 0.0f64);
    for by in 0..nby {
        for bx in 0..nbx {
            let ms: Vec<[f64; 3]> = imgs.iter().map(|i| i.block_mean(bx, by, block)).collect();
            let r = reference.0.block_mean(bx, by, block);
            let vr = reference.1.block_mean(bx, by, block);
            for c in 0..3 {
                let m = ms.iter().map(|v| v[c]).sum::<f64>() / k as f64;
                let var = ms.iter().map(|v| (v[c] - m).powi(2)).sum::<f64>() / ((k - 1) * k) as f64;
                let z = (m - r[c]) / (var + vr[c] / (block * block) as f64 + 1e-12).sqrt();
                sum_t += m;
                sum_r += r[c];
                if z.abs() > worst {
                    worst = z.abs();
                    worst_at = (bx, by, c);
                }
            }
        }
    }
    let ratio = sum_t / sum_r;
    // The whole image's mean, the most sensitive single test of a bias.
    let means: Vec<f64> = imgs.iter().map(|i| i.mean()).collect();
    let m = means.iter().sum::<f64>() / k as f64;
    let var = means.iter().map(|v| (v - m).powi(2)).sum::<f64>() / ((k - 1) * k) as f64;
    let n_px = (w * h * 3) as f64;
    let vr = reference.1.data.iter().map(|&v| v as f64).sum::<f64>() / (n_px * n_px);
    let t_all = (m - reference.0.mean()) / (var + vr).sqrt();
    println!(
        "{name}: worst |t| {worst:.2} at {worst_at:?}, threshold {threshold:.2}, mean ratio {ratio:.4}, image t {t_all:.2}"
    );
    let t_image = t_quantile_two_sided(1e-3, (k - 1) as f64);
    assert!(t_all.abs() <= t_image, "{name}: image mean differs by t = {t_all:.2} (threshold {t_image:.2})");
    assert!(
        worst <= threshold,
        "{name}: block {worst_at:?} differs by |t| = {worst:.2} (threshold {threshold:.2})"
    );
    assert!((ratio - 1.0).abs() < 0.02, "{name}: mean ratio {ratio}");
}

/// `bdpt` and `pt` agree on the mixed scene. `pt` cannot find caustics of delta lights
/// (nothing samples a point light through glass), so the scene is rendered twice: with the
/// point and spot lights and without the glass sphere, and with the glass but only the area
/// light and the environment.
#[test]
fn bdpt_converges_to_pt_on_the_mixed_scene() {
    for with_delta_lights in [true, false] {
        let mut d = mixed_scene(24);
        if with_delta_lights {
            d.instances.retain(|i| i.mesh != "glass");
        } else {
            d.lights.clear();
        }
        let reference = pt_reference(&d, 2048);
        d.integrator.kind = IntegratorKind::Bdpt;
        let scene = Scene::build(&d).unwrap();
        assert_eq!(scene.plan.kind, IntegratorKind::Bdpt);
        let test = batches(&scene, 16, 16);
        assert_batches_close(
            if with_delta_lights { "mixed, delta lights" } else { "mixed, glass" },
            &test,
            &reference,
            4,
        );
    }
}

/// `bdpt` against the Mitsuba references of the shared scenes (Cornell box; glass).
#[test]
fn bdpt_matches_mitsuba_references() {
    for name in ["cornell", "glass"] {
        let mut desc = covray_scene::load_json(&repo().join(format!("tests/scenes/{name}.json"))).unwrap();
        desc.sampler.kind = SamplerKind::Independent;
        desc.integrator.kind = IntegratorKind::Bdpt;
        let scene = Scene::build(&desc).unwrap();
        let test = batches(&scene, 8, 12);
        let refs = repo().join("tests/scenes/refs");
        let img = |p: PathBuf| {
            let (w, h, data) =
                covray_core::output::read_exr_rgb(&p, "beauty").unwrap_or_else(|e| panic!("{e}"));
            RgbImage { width: w as usize, height: h as usize, data }
        };
        let reference =
            (img(refs.join(format!("{name}_mean.exr"))), img(refs.join(format!("{name}_var.exr"))));
        assert_batches_close(name, &test, &reference, 4);
    }
}

/// Light tracing alone (every t = 1 strategy, unweighted) renders what `pt` renders on a
/// diffuse scene lit by a point light, a spot light and an area light out of view, with a
/// Gaussian pixel filter: camera importance, the splat's filter weight, and the importance
/// transport of the BSDF all enter.
#[test]
fn light_tracing_alone_matches_pt() {
    let mut d = camera_scene([0.0, -3.0, 1.0], [0.0, 0.0, 0.6], 50.0, 24);
    d.film.filter = FilterDesc::Gaussian { radius: 1.5, sigma: 0.5 };
    d.meshes.push(quad("floor", [[-3.0, -3.0, 0.0], [3.0, -3.0, 0.0], [3.0, 3.0, 0.0], [-3.0, 3.0, 0.0]]));
    d.meshes.push(quad("back", [[-3.0, 1.2, 0.0], [3.0, 1.2, 0.0], [3.0, 1.2, 3.0], [-3.0, 1.2, 3.0]]));
    d.meshes.push(uv_sphere("ball", [0.2, 0.0, 0.5], 0.5, 10, 16, true));
    d.meshes.push(quad("lamp", [[-0.5, -2.5, 3.5], [-0.5, -1.5, 3.5], [0.5, -1.5, 3.5], [0.5, -2.5, 3.5]]));
    d.materials.push(diffuse("grey", 0.6));
    let mut lamp = diffuse("lamp", 0.0);
    lamp.emission = Some(ColorInput::Rgb([3.0, 3.0, 3.0]));
    d.materials.push(lamp);
    for (m, mat) in [("floor", "grey"), ("back", "grey"), ("ball", "grey"), ("lamp", "lamp")] {
        d.instances.push(instance(m, mat, identity16()));
    }
    d.lights.push(LightDesc::Point {
        position: [1.0, -1.0, 2.0],
        intensity: [2.0, 1.8, 1.6],
        radius: 0.0,
        soft_falloff: false,
    });
    d.lights.push(LightDesc::Spot {
        position: [-1.5, -1.5, 1.5],
        direction: [0.6, 0.6, -0.4],
        intensity: [3.0, 3.0, 3.0],
        cone_angle_deg: 30.0,
        cone_delta_deg: 10.0,
        radius: 0.0,
        soft_falloff: false,
    });
    d.integrator.max_depth = 4;
    d.sampler.kind = SamplerKind::Independent;
    let reference = pt_reference(&d, 1024);
    let scene = Scene::build(&d).unwrap();
    let out = light_tracing_batches(&scene, 16, 16);
    assert_batches_close("light tracing", &out, &reference, 4);
    let mean = out.iter().map(|b| b.iter().map(|&v| v as f64).sum::<f64>()).sum::<f64>()
        / (out.len() * out[0].len()) as f64;
    // The image is not trivially dark.
    assert!(mean > 0.02, "{mean}");
}

/// Splats cross tiles: the image still does not depend on the thread count, and films of
/// disjoint sample ranges merge into the single render.
#[test]
fn bdpt_images_do_not_depend_on_threads_and_merge_exactly() {
    let mut d = mixed_scene(20);
    d.integrator.kind = IntegratorKind::Bdpt;
    let scene = Scene::build(&d).unwrap();
    let img = |threads| {
        let (film, _) =
            render(&scene, &RenderOptions { spp: Some(12), threads, seed: Some(4) }, &NoProgress).unwrap();
        film
    };
    let (a, b) = (img(1), img(2));
    assert_eq!(a.develop()[0].data, b.develop()[0].data);
    let opts = RenderOptions { spp: Some(12), threads: 2, seed: Some(4) };
    let mut f1 = Film::new(20, 20);
    covray_core::render::render_into(&scene, &mut f1, 0, 8, &opts, &NoProgress).unwrap();
    let mut f2 = Film::new(20, 20);
    covray_core::render::render_into(&scene, &mut f2, 8, 4, &opts, &NoProgress).unwrap();
    f1.merge(&f2);
    let (x, y) = (f1.develop()[0].data.clone(), a.develop()[0].data.clone());
    for (p, q) in x.iter().zip(&y) {
        assert!((p - q).abs() <= 1e-5 * q.abs().max(1.0), "{p} vs {q}");
    }
    assert!(a.splats.as_ref().unwrap().light_paths == 20 * 20 * 12);
}
