//! The render loop's contracts: determinism across thread counts, crop windows, cancellation,
//! the NaN/Inf guard, and degenerate geometry handled at build.

use covray_core::render::{CancelFlag, NoProgress, RenderOptions, render};
use covray_core::scene::Scene;
use covray_scene::*;
use covray_testkit::scenes::*;
use std::sync::atomic::Ordering;

fn small_scene() -> SceneDesc {
    let mut d = camera_scene([0.0, -3.0, 1.0], [0.0, 0.0, 0.5], 50.0, 40);
    d.film.height = 24;
    d.meshes.push(uv_sphere("ball", [0.0, 0.0, 0.5], 0.5, 16, 32, false));
    d.meshes.push(quad("floor", [[-5.0, -5.0, 0.0], [5.0, -5.0, 0.0], [5.0, 5.0, 0.0], [-5.0, 5.0, 0.0]]));
    d.materials.push(diffuse("grey", 0.6));
    d.instances.push(instance("ball", "grey", identity16()));
    d.instances.push(instance("floor", "grey", identity16()));
    d.world = WorldDesc::Constant { radiance: [0.5, 0.6, 0.8] };
    d.lights.push(LightDesc::Point {
        position: [1.0, -1.0, 2.0],
        intensity: [4.0; 3],
        radius: 0.0,
        soft_falloff: false,
    });
    d
}

fn beauty(desc: &SceneDesc, threads: usize, spp: u32) -> Vec<f32> {
    let scene = Scene::build(desc).unwrap();
    let (film, _) =
        render(&scene, &RenderOptions { spp: Some(spp), threads, seed: Some(3) }, &NoProgress).unwrap();
    film.develop()[0].data.clone()
}

#[test]
fn images_do_not_depend_on_thread_count() {
    for kind in [SamplerKind::Sobol, SamplerKind::Independent] {
        let mut d = small_scene();
        d.sampler.kind = kind;
        assert_eq!(beauty(&d, 1, 8), beauty(&d, 2, 8), "{kind:?}");
    }
}

#[test]
fn seeds_change_the_noise() {
    let d = small_scene();
    let scene = Scene::build(&d).unwrap();
    let a =
        render(&scene, &RenderOptions { spp: Some(4), threads: 1, seed: Some(1) }, &NoProgress).unwrap().0;
    let b =
        render(&scene, &RenderOptions { spp: Some(4), threads: 1, seed: Some(2) }, &NoProgress).unwrap().0;
    assert_ne!(a.develop()[0].data, b.develop()[0].data);
}

#[test]
fn crop_renders_only_the_window_and_matches_the_full_image_there() {
    let mut d = small_scene();
    let full = beauty(&d, 0, 4);
    d.film.crop = Some([8, 4, 30, 20]);
    let part = beauty(&d, 0, 4);
    for y in 0..24 {
        for x in 0..40 {
            let i = (y * 40 + x) * 4;
            let inside = (8..30).contains(&x) && (4..20).contains(&y);
            if inside {
                assert_eq!(part[i..i + 4], full[i..i + 4], "pixel {x},{y}");
            } else {
                assert_eq!(part[i..i + 4], [0.0; 4], "pixel {x},{y} outside the crop");
            }
        }
    }
}

#[test]
fn cancellation_stops_before_rendering() {
    let d = small_scene();
    let scene = Scene::build(&d).unwrap();
    let flag = CancelFlag::default();
    flag.0.store(true, Ordering::Relaxed);
    let t = std::time::Instant::now();
    let (_, stats) =
        render(&scene, &RenderOptions { spp: Some(100_000), threads: 2, seed: None }, &flag).unwrap();
    assert!(stats.cancelled);
    assert_eq!(stats.samples, 0);
    assert!(t.elapsed().as_secs_f64() < 1.0);
}

/// Cancels once polled `after` times.
struct CancelAfter {
    polls: std::sync::atomic::AtomicUsize,
    after: usize,
}

impl covray_core::render::Progress for CancelAfter {
    fn cancelled(&self) -> bool {
        self.polls.fetch_add(1, Ordering::Relaxed) >= self.after
    }
}

#[test]
fn cancellation_takes_effect_inside_a_tile() {
    // One 16x16 tile at 10^6 spp would take minutes; a cancel after a few pixels must return
    // at once (the flag is polled before every pixel, not only between tiles).
    let mut d = small_scene();
    d.film.width = 16;
    d.film.height = 16;
    let scene = Scene::build(&d).unwrap();
    let p = CancelAfter { polls: Default::default(), after: 4 };
    let t = std::time::Instant::now();
    let (_, stats) =
        render(&scene, &RenderOptions { spp: Some(1_000_000), threads: 1, seed: None }, &p).unwrap();
    assert!(stats.cancelled);
    assert_eq!(stats.samples, 0, "a cancelled tile contributes nothing");
    assert!(t.elapsed().as_secs_f64() < 30.0, "took {:?}", t.elapsed());
}

#[test]
fn infinite_radiance_never_reaches_the_film() {
    // An emitter bright enough to overflow f32 once multiplied along a path is refused by
    // validation (covray_scene::MAX_RADIANCE), naming the material; one at the bound renders,
    // and no layer of the film holds a non-finite value (the squares of the variance pass
    // included).
    let lamp = |d: &mut SceneDesc, e: f32, strength: f32| {
        let mut hot = diffuse("hot", 0.0);
        hot.emission = Some(ColorInput::Grey(e));
        hot.emission_strength = strength;
        d.materials.push(hot);
        d.meshes.push(quad("lamp", [[-0.5, -0.5, 2.0], [-0.5, 0.5, 2.0], [0.5, 0.5, 2.0], [0.5, -0.5, 2.0]]));
        d.instances.push(instance("lamp", "hot", identity16()));
    };
    let mut d = small_scene();
    lamp(&mut d, 3.0e38, 10.0);
    let err = Scene::build(&d).err().expect("an emission of 3e39 must be refused").to_string();
    assert!(err.contains("/materials/1/emission") && err.contains("`hot`"), "{err}");
    let mut d = small_scene();
    lamp(&mut d, MAX_RADIANCE, 1.0);
    let scene = Scene::build(&d).unwrap();
    let (film, _) =
        render(&scene, &RenderOptions { spp: Some(4), threads: 0, seed: None }, &NoProgress).unwrap();
    for layer in film.develop() {
        assert!(layer.data.iter().all(|v| v.is_finite()), "layer {} has non-finite values", layer.name);
    }
}

#[test]
fn degenerate_triangles_are_dropped_with_a_warning() {
    let mut d = small_scene();
    // The UV sphere's pole rows are degenerate already; count on top of them.
    let baseline = Scene::build(&d).unwrap().stats.dropped_triangles;
    assert!(baseline > 0);
    let mut m = quad("sliver", [[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [2.0, 0.0, 1.0]]);
    m.indices = vec![0, 1, 2, 1, 2, 3];
    d.meshes.push(m);
    d.instances.push(instance("sliver", "grey", identity16()));
    let scene = Scene::build(&d).unwrap();
    assert_eq!(scene.stats.dropped_triangles, baseline + 2);
    assert!(
        scene.warnings.iter().any(|w| w.contains("`sliver`") && w.contains("degenerate")),
        "{:?}",
        scene.warnings
    );
}

#[test]
fn nan_geometry_is_refused_with_the_mesh_named() {
    let mut d = small_scene();
    d.meshes[0].positions[7] = f32::NAN;
    let err = Scene::build(&d).err().expect("build must fail").to_string();
    assert!(err.contains("/meshes/0/positions/7") && err.contains("`ball`"), "{err}");
}

#[test]
fn missing_texture_file_warns_and_renders_magenta() {
    let mut d = small_scene();
    d.textures.push(TextureDesc::Image {
        name: "gone".into(),
        source: ImageSource::Path("/nonexistent/wood.png".into()),
        color_space: ColorSpace::Srgb,
        filter: TexFilter::Bilinear,
        wrap: WrapMode::Repeat,
        wrap_v: None,
        uv_rotation_deg: 0.0,
        uv_scale: [1.0; 2],
        uv_offset: [0.0; 2],
    });
    d.materials[0].bsdf = BsdfDesc::Diffuse {
        reflectance: ColorInput::Texture { texture: "gone".into(), scale: [1.0; 3], bias: [0.0; 3] },
    };
    let scene = Scene::build(&d).unwrap();
    assert!(
        scene.warnings.iter().any(|w| w.contains("`gone`") && w.contains("wood.png")),
        "{:?}",
        scene.warnings
    );
    let (film, _) =
        render(&scene, &RenderOptions { spp: Some(4), threads: 0, seed: None }, &NoProgress).unwrap();
    let b = &film.develop()[0].data;
    // The floor in the lower middle of the image reflects magenta: red and blue, no green.
    let i = (20 * 40 + 20) * 4;
    assert!(b[i] > 5.0 * b[i + 1] && b[i + 2] > 5.0 * b[i + 1], "{:?}", &b[i..i + 3]);
}

#[test]
fn clamp_is_off_by_default_and_bounds_sample_luminance_when_set() {
    let mut d = small_scene();
    assert_eq!(d.integrator.clamp, 0.0);
    let unclamped = beauty(&d, 0, 4);
    d.integrator.clamp = 0.05;
    let clamped = beauty(&d, 0, 4);
    let lum = |p: &[f32]| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
    assert!(clamped.chunks_exact(4).all(|p| lum(p) <= 0.05 * 1.001));
    assert!(unclamped.chunks_exact(4).any(|p| lum(p) > 0.1));
}
