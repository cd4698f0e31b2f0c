//! Pieces of the image tests that compare independent renders with a `pt` reference
//! (the bidirectional suites): RGB extraction, Student's t, the reference, and light tracing
//! alone rendered by hand.

use crate::zstat::RgbImage;
use covray_core::film::Film;
use covray_core::integrator::Counters;
use covray_core::integrator::bdpt::{self, lens::CameraModel};
use covray_core::render::{NoProgress, RenderOptions, render};
use covray_core::sampler::Sampler;
use covray_core::scene::Scene;
use covray_scene::{IntegratorKind, SamplerKind, SceneDesc};

/// The RGB channels of a developed layer with `nc` channels per pixel.
pub fn rgb_of(data: &[f32], nc: usize) -> Vec<f32> {
    data.chunks_exact(nc).flat_map(|p| p[..3].to_vec()).collect()
}

/// Two-sided tail P(|T| > x) of Student's t with `nu` degrees of freedom.
pub fn t_tail(x: f64, nu: f64) -> f64 {
    use crate::special::ln_gamma;
    let c = (ln_gamma(0.5 * (nu + 1.0)) - ln_gamma(0.5 * nu)).exp() / (nu * std::f64::consts::PI).sqrt();
    let mut f = |t: f64| c * (1.0 + t * t / nu).powf(-0.5 * (nu + 1.0));
    let far = x + 400.0;
    // Beyond `far` the tail is ~ far^(−ν), negligible for the ν used here.
    2.0 * crate::chi2::adaptive_simpson(&mut f, x, far, 1e-12, 6, 40)
}

/// The |t| exceeded with probability `p`.
pub fn t_quantile_two_sided(p: f64, nu: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 200.0f64);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if t_tail(mid, nu) > p { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}

/// A `pt` reference of `desc` at `spp` (seed 1): the image and the variance of its pixel means.
pub fn pt_reference(desc: &SceneDesc, spp: u32) -> (RgbImage, RgbImage) {
    let mut d = desc.clone();
    d.integrator.kind = IntegratorKind::Pt;
    let scene = Scene::build(&d).unwrap();
    let (film, _) =
        render(&scene, &RenderOptions { spp: Some(spp), threads: 0, seed: Some(1) }, &NoProgress).unwrap();
    let layers = film.develop();
    let (w, h) = (film.width as usize, film.height as usize);
    (
        RgbImage { width: w, height: h, data: rgb_of(&layers[0].data, 4) },
        RgbImage { width: w, height: h, data: layers[4].data.iter().map(|v| v / spp as f32).collect() },
    )
}

/// `seeds` independent images of light tracing alone (every t = 1 strategy, unweighted, splat
/// with the pixel filter), `spp` light paths per pixel each, seeds 500 + k.
pub fn light_tracing_batches(scene: &Scene, seeds: u64, spp: u32) -> Vec<Vec<f32>> {
    let cam = CameraModel::new(&scene.camera, &scene.film, scene.filter.radius());
    let (w, h) = (scene.film.width, scene.film.height);
    let mut out = Vec::new();
    for k in 0..seeds {
        let mut film = Film::new(w, h);
        film.enable_splats();
        let mut c = Counters::default();
        let (mut light, mut mis) = (Vec::new(), Vec::new());
        for py in 0..h {
            for px in 0..w {
                for i in 0..spp {
                    let mut sampler = Sampler::new(SamplerKind::Independent, 500 + k, px, py, i);
                    bdpt::light_subpath(scene, &mut light, &mut sampler, &mut c);
                    for s in 2..=light.len() {
                        if let Some(con) =
                            bdpt::connect(scene, &cam, &light, &[], s, 1, &mut sampler, &mut c, &mut mis)
                        {
                            film.splat(con.raster.unwrap(), con.l, &scene.filter, [0, 0, w, h]);
                        }
                    }
                }
            }
        }
        film.splats.as_mut().unwrap().light_paths = (w * h * spp) as u64;
        out.push(rgb_of(&film.develop()[0].data, 4));
    }
    out
}
