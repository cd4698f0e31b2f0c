//! covray `pt` against converged Mitsuba 3 references (an independent renderer), by block
//! z-tests against the combined noise of both images. The references and the script that
//! made them are in `tests/scenes/refs/` and `tests/peers/`.

use covray_core::output::read_exr_rgb;
use covray_core::render::{NoProgress, RenderOptions, render};
use covray_core::scene::Scene;
use covray_testkit::zstat::{RgbImage, compare_blocks};
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn image(path: &Path) -> RgbImage {
    let (w, h, data) = read_exr_rgb(path, "beauty").unwrap_or_else(|e| panic!("{e}"));
    RgbImage { width: w as usize, height: h as usize, data }
}

fn compare(name: &str, spp: u32) {
    let mut desc = covray_scene::load_json(&repo().join(format!("tests/scenes/{name}.json"))).unwrap();
    // Independent samples make the per-pixel variance an unbiased estimate of the mean's
    // variance (for Sobol it would overstate the noise and weaken the test).
    desc.sampler.kind = covray_scene::SamplerKind::Independent;
    let scene = Scene::build(&desc).unwrap();
    let opts = RenderOptions { spp: Some(spp), threads: 0, seed: Some(7) };
    let (film, stats) = render(&scene, &opts, &NoProgress).unwrap();
    assert_eq!(stats.counters.rejected, 0, "{name}: rejected samples in a clean scene");
    let layers = film.develop();
    let rgb = |l: &covray_core::film::Layer| -> Vec<f32> {
        let nc = l.channels.len();
        l.data.chunks_exact(nc).flat_map(|p| p[..3].to_vec()).collect()
    };
    let (w, h) = (film.width as usize, film.height as usize);
    let test = RgbImage { width: w, height: h, data: rgb(&layers[0]) };
    // Variance of the pixel mean = per-sample variance / spp.
    let test_var =
        RgbImage { width: w, height: h, data: layers[4].data.iter().map(|v| v / spp as f32).collect() };
    let refs = repo().join("tests/scenes/refs");
    let reference = image(&refs.join(format!("{name}_mean.exr")));
    let ref_var = image(&refs.join(format!("{name}_var.exr")));
    let cmp = compare_blocks(&test, &test_var, &reference, &ref_var, 4, 1e-3);
    println!("{name}: {cmp:?}");
    assert!(
        cmp.passed(),
        "{name}: block {:?} differs from Mitsuba by {:.2} sigma (threshold {:.2}); mean ratio {:.4}",
        cmp.worst,
        cmp.max_abs_z,
        cmp.threshold,
        cmp.mean_ratio
    );
    assert!((cmp.mean_ratio - 1.0).abs() < 0.01, "{name}: mean ratio {}", cmp.mean_ratio);
}

#[test]
fn cornell_box_matches_mitsuba() {
    compare("cornell", 1024);
}

#[test]
fn glass_scene_matches_mitsuba() {
    compare("glass", 1024);
}
