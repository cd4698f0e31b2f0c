//! Rendering a scene description to one channel for image comparisons, and the error
//! between two such images.

use covray_core::render::{NoProgress, RenderOptions, render};
use covray_core::scene::Scene;
use covray_scene::SceneDesc;

/// The red channel of the beauty layer of `d` rendered with `seed` (all threads), row-major.
pub fn beauty_red(d: &SceneDesc, seed: u64) -> Vec<f64> {
    let s = Scene::build(d).expect("scene");
    let opts = RenderOptions { spp: None, threads: 0, seed: Some(seed) };
    let (film, _) = render(&s, &opts, &NoProgress).expect("render");
    let l = film.develop().into_iter().find(|l| l.name == "beauty").expect("beauty");
    l.data.chunks_exact(l.channels.len()).map(|p| p[0] as f64).collect()
}

/// Root-mean-square difference of two images of the same size.
pub fn rmse(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>() / a.len() as f64).sqrt()
}
