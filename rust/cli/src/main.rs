//! covray-cli: render a scene description (JSON) to a multi-layer EXR.
//!
//! ```text
//! covray-cli render SCENE.json -o OUT.exr [--spp N] [--threads N] [--seed N] [--png PREVIEW.png]
//! ```
//! Exit codes: 0 success, 1 error (bad arguments, invalid scene, unwritable output),
//! 2 rendered but with warnings about missing or broken assets.

mod args;
mod progress;

use args::{Command, RenderArgs};
use covray_core::output::{write_exr, write_png_preview};
use covray_core::render::{RenderOptions, render};
use covray_core::scene::Scene;
use std::process::ExitCode;

fn main() -> ExitCode {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    match args::parse(&argv) {
        Ok(Command::Help) => {
            print!("{}", args::USAGE);
            ExitCode::SUCCESS
        }
        Ok(Command::Render(a)) => match run(&a) {
            Ok(code) => code,
            Err(e) => {
                eprintln!("covray: error: {e}");
                ExitCode::from(1)
            }
        },
        Err(e) => {
            eprintln!("covray: {e}\n\n{}", args::USAGE);
            ExitCode::from(1)
        }
    }
}

fn run(a: &RenderArgs) -> Result<ExitCode, String> {
    let mut desc = covray_scene::load_json(&a.scene).map_err(|e| e.to_string())?;
    if let Some(k) = a.integrator {
        desc.integrator.kind = k;
    }
    if a.no_filter {
        desc.integrator.filter_textures = false;
    }
    let scene = Scene::build(&desc).map_err(|e| format!("{}: {e}", a.scene.display()))?;
    for w in &scene.warnings {
        eprintln!("covray: warning: {w}");
    }
    let s = &scene.stats;
    if !a.quiet {
        eprintln!(
            "covray: scene built in {:.3}s: {} triangles ({} placed), {} shared instances, {} lights, {} textures",
            s.build_seconds,
            s.unique_triangles,
            s.placed_triangles,
            s.shared_instances,
            scene.lights.len(),
            s.textures_loaded
        );
        eprintln!("covray: integrator: {}", scene.plan.reason);
    }
    let opts = RenderOptions { spp: a.spp, threads: a.threads, seed: a.seed };
    let bar = progress::Bar::new(a.quiet);
    let (film, stats) = render(&scene, &opts, &bar).map_err(|e| e.to_string())?;
    bar.finish();
    let layers = film.develop();
    for out in std::iter::once(&a.output).chain(a.png.as_ref()).chain(a.footprints.as_ref()) {
        if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        }
    }
    write_exr(&a.output, film.width, film.height, &layers).map_err(|e| e.to_string())?;
    if let Some(png) = &a.png {
        write_png_preview(png, film.width, film.height, &layers[0], 1.0).map_err(|e| e.to_string())?;
    }
    if let Some(path) = &a.footprints {
        let mut beauty = layers[0].clone();
        let spp = a.spp.unwrap_or(scene.sampler.spp);
        covray_core::debug_view::draw_footprints(&scene, &mut beauty.data, beauty.channels.len(), spp, 6, 4);
        write_png_preview(path, film.width, film.height, &beauty, 1.0).map_err(|e| e.to_string())?;
    }
    let c = &stats.counters;
    if !a.quiet {
        eprintln!(
            "covray: {} samples in {:.3}s on {} threads: {:.3} Msamples/s; rays: {} camera, {} extension, {} shadow; {} rejected sample(s)",
            stats.samples,
            stats.seconds,
            stats.threads,
            stats.samples_per_second() / 1e6,
            c.camera_rays,
            c.extension_rays,
            c.shadow_rays,
            c.rejected
        );
        if c.psd_repairs + c.clamped > 0 {
            eprintln!("covray: covariance safeguards: {} PSD repairs, {} clamped", c.psd_repairs, c.clamped);
        }
        if c.lookups.total() > 0 {
            let per = |n: u64| n as f64 / stats.samples.max(1) as f64;
            let l = &c.lookups;
            eprintln!(
                "covray: texture lookups per sample: {:.2} EWA ({:.1} taps each), {:.2} trilinear, {:.2} bilinear, {:.2} nearest",
                per(l.ewa),
                l.ewa_taps as f64 / l.ewa.max(1) as f64,
                per(l.trilinear),
                per(l.bilinear),
                per(l.nearest)
            );
        }
        if c.refiltered > 0 {
            eprintln!("covray: {} connection ends re-filtered with the merged footprint", c.refiltered);
        }
        eprintln!("covray: wrote {}", a.output.display());
    }
    Ok(if scene.warnings.is_empty() { ExitCode::SUCCESS } else { ExitCode::from(2) })
}
