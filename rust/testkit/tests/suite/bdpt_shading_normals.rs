//! `bdpt` with a strong normal map agrees with `pt`: every cosine of a connection (next-event
//! estimation, light tracing, the shadow ray between two subpaths) is taken against the
//! normal the vertex's BSDF was built with, as `pt`'s next-event estimation and every BSDF
//! sample's weight take it, not against the mesh's interpolated normal.
//!
//! The scene: a diffuse floor and back wall, both normal-mapped by a procedural map of
//! sinusoidal bumps (tangent-space slopes up to 1, at strength 2.5: shading normals tilted by
//! up to 68° from the geometric one), lit by an oblique sun (a delta light: `pt` reaches it by
//! next-event estimation only) and an area light out of view; three segments at most.
//!
//! Measured (24×24, `pt` reference 2048 spp): `bdpt` 16 renders × 16 spp, image mean within
//! 0.3% of `pt` (t = −1.6), worst 4×4 block |t| 2.7 (threshold 6.6); light tracing alone,
//! 32 × 32 spp, within 0.5% (t = −0.9), worst block |t| 2.1 (threshold 5.3). With the mesh
//! normal in the connection cosines (the bias this suite guards against) `bdpt` was 1.25×
//! too bright (image t = 3.8, block |t| 11.6) and light tracing 5.3× (t = 4.9, block |t| 24).
//! Both tests together take ~3.5 s in release.

use covray_core::render::{NoProgress, RenderOptions, render};
use covray_core::scene::Scene;
use covray_scene::*;
use covray_testkit::batches::{light_tracing_batches, pt_reference, rgb_of, t_quantile_two_sided};
use covray_testkit::scenes::*;
use covray_testkit::zstat::RgbImage;
use std::f32::consts::TAU;

fn bumps(n: usize) -> TextureDesc {
    let mut data = Vec::with_capacity(n * n * 3);
    for j in 0..n {
        for i in 0..n {
            let (u, v) = ((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
            let du = (TAU * 3.0 * u).cos() * (TAU * 2.0 * v).sin();
            let dv = (TAU * 3.0 * u).sin() * (TAU * 2.0 * v).cos();
            let l = (du * du + dv * dv + 1.0).sqrt();
            data.extend([0.5 * (1.0 - du / l), 0.5 * (1.0 - dv / l), 0.5 * (1.0 + 1.0 / l)]);
        }
    }
    TextureDesc::Image {
        name: "bumps".into(),
        source: ImageSource::Inline { width: n as u32, height: n as u32, channels: 3, data },
        color_space: ColorSpace::Raw,
        filter: TexFilter::Bilinear,
        wrap: WrapMode::Repeat,
        wrap_v: None,
        uv_scale: [2.0, 2.0],
        uv_offset: [0.0; 2],
        uv_rotation_deg: 0.0,
    }
}

fn scene_desc(res: u32) -> SceneDesc {
    let mut d = camera_scene([0.0, -3.0, 1.4], [0.0, 0.0, 0.5], 50.0, res);
    d.textures.push(bumps(64));
    let mut floor = quad("floor", [[-2.0, -2.0, 0.0], [2.0, -2.0, 0.0], [2.0, 2.0, 0.0], [-2.0, 2.0, 0.0]]);
    floor.normals = Some([0.0, 0.0, 1.0].repeat(4));
    d.meshes.push(floor);
    let mut back = quad("back", [[-2.0, 1.0, 0.0], [2.0, 1.0, 0.0], [2.0, 1.0, 2.5], [-2.0, 1.0, 2.5]]);
    back.normals = Some([0.0, -1.0, 0.0].repeat(4));
    d.meshes.push(back);
    d.meshes.push(quad("lamp", [[-0.4, -2.4, 2.6], [-0.4, -1.6, 2.6], [0.4, -1.6, 2.6], [0.4, -2.4, 2.6]]));
    let mut bumpy = diffuse("bumpy", 0.7);
    bumpy.normal_map = Some(NormalMapDesc {
        texture: "bumps".into(),
        strength: 2.5,
        flip_y: false,
        filtering: NormalFiltering::Lean,
    });
    d.materials.push(bumpy);
    let mut lamp = diffuse("lamp", 0.0);
    lamp.emission = Some(ColorInput::Rgb([4.0, 4.0, 4.0]));
    lamp.two_sided = false;
    d.materials.push(lamp);
    for (m, mat) in [("floor", "bumpy"), ("back", "bumpy"), ("lamp", "lamp")] {
        d.instances.push(instance(m, mat, identity16()));
    }
    d.lights.push(LightDesc::Distant {
        direction: [0.5, 0.3, -0.45],
        irradiance: [2.0, 1.9, 1.7],
        angle_deg: 0.0,
    });
    d.integrator.max_depth = 3;
    d.integrator.filter_textures = false;
    d.sampler.kind = SamplerKind::Independent;
    d
}

/// Independent renders (`batches`) against `reference`: the whole image's mean (Student's t
/// from the batches' spread, level 1e-3) and every `block`² block mean (Šidák-corrected), and
/// the mean ratio within 2%.
fn assert_batches_close(name: &str, batches: &[Vec<f32>], reference: &(RgbImage, RgbImage), block: usize) {
    let (w, h) = (reference.0.width, reference.0.height);
    let k = batches.len();
    let imgs: Vec<RgbImage> =
        batches.iter().map(|b| RgbImage { width: w, height: h, data: b.clone() }).collect();
    let (nbx, nby) = (w / block, h / block);
    let threshold = t_quantile_two_sided(covray_testkit::special::sidak(1e-3, nbx * nby * 3), (k - 1) as f64);
    let (mut worst, mut worst_at) = (0.0f64, (0, 0, 0));
    for by in 0..nby {
        for bx in 0..nbx {
            let ms: Vec<[f64; 3]> = imgs.iter().map(|i| i.block_mean(bx, by, block)).collect();
            let r = reference.0.block_mean(bx, by, block);
            let vr = reference.1.block_mean(bx, by, block);
            for c in 0..3 {
                let m = ms.iter().map(|v| v[c]).sum::<f64>() / k as f64;
                let var = ms.iter().map(|v| (v[c] - m).powi(2)).sum::<f64>() / ((k - 1) * k) as f64;
                let z = (m - r[c]) / (var + vr[c] / (block * block) as f64 + 1e-12).sqrt();
                if z.abs() > worst {
                    worst = z.abs();
                    worst_at = (bx, by, c);
                }
            }
        }
    }
    let means: Vec<f64> = imgs.iter().map(|i| i.mean()).collect();
    let m = means.iter().sum::<f64>() / k as f64;
    let var = means.iter().map(|v| (v - m).powi(2)).sum::<f64>() / ((k - 1) * k) as f64;
    let n_px = (w * h * 3) as f64;
    let vr = reference.1.data.iter().map(|&v| v as f64).sum::<f64>() / (n_px * n_px);
    let t_all = (m - reference.0.mean()) / (var + vr).sqrt();
    let ratio = m / reference.0.mean();
    println!(
        "{name}: mean {m:.5} ± {:.5} vs pt {:.5} (ratio {ratio:.4}, t {t_all:.2}); worst block |t| {worst:.2} at {worst_at:?} (threshold {threshold:.2})",
        var.sqrt(),
        reference.0.mean()
    );
    let t_image = t_quantile_two_sided(1e-3, (k - 1) as f64);
    assert!(t_all.abs() <= t_image, "{name}: image mean differs by t = {t_all:.2} (threshold {t_image:.2})");
    assert!(
        worst <= threshold,
        "{name}: block {worst_at:?} differs by |t| = {worst:.2} (threshold {threshold:.2})"
    );
    assert!((ratio - 1.0).abs() < 0.02, "{name}: mean ratio {ratio}");
}

/// The full integrator: every strategy, MIS-weighted.
#[test]
fn bdpt_matches_pt_under_a_strong_normal_map() {
    let mut d = scene_desc(24);
    let reference = pt_reference(&d, 2048);
    assert!(reference.0.mean() > 0.05, "the scene is lit: {}", reference.0.mean());
    d.integrator.kind = IntegratorKind::Bdpt;
    let scene = Scene::build(&d).unwrap();
    let test: Vec<Vec<f32>> = (0..16u64)
        .map(|k| {
            let opts = RenderOptions { spp: Some(16), threads: 0, seed: Some(100 + k) };
            let (film, stats) = render(&scene, &opts, &NoProgress).unwrap();
            assert_eq!(stats.counters.rejected, 0);
            rgb_of(&film.develop()[0].data, 4)
        })
        .collect();
    assert_batches_close("bdpt, normal-mapped", &test, &reference, 4);
}

/// Light tracing alone (every t = 1 strategy, unweighted): the importance BSDF's adjoint
/// factor and the light vertex's cosine towards the lens meet here without MIS to hide them.
#[test]
fn light_tracing_alone_matches_pt_under_a_strong_normal_map() {
    let d = scene_desc(24);
    let reference = pt_reference(&d, 2048);
    let scene = Scene::build(&d).unwrap();
    let out = light_tracing_batches(&scene, 32, 32);
    assert_batches_close("light tracing, normal-mapped", &out, &reference, 4);
}
