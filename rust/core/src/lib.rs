//! covray-core: everything that renders.
//!
//! The data path is one-way: a validated [`covray_scene::SceneDesc`] is built once into a
//! [`scene::Scene`] (BVH, textures, lights), an integrator renders it into a [`film::Film`],
//! and [`output`] writes the developed layers.
//!
//! ```no_run
//! let desc = covray_scene::load_json(std::path::Path::new("scene.json")).unwrap();
//! let scene = covray_core::scene::Scene::build(&desc).unwrap();
//! let (film, stats) = covray_core::render::render(&scene, &Default::default(), &covray_core::render::NoProgress).unwrap();
//! covray_core::output::write_exr("out.exr".as_ref(), film.width, film.height, &film.develop()).unwrap();
//! println!("{:.2} Msamples/s", stats.samples_per_second() / 1e6);
//! ```

pub mod accel;
pub mod camera;
pub mod covariance;
pub mod debug_view;
pub mod film;
pub mod film_io;
pub mod geometry;
pub mod integrator;
pub mod light;
pub mod material;
pub mod output;
pub mod pattern;
pub mod render;
pub mod sampler;
pub mod scene;
pub mod shape;
pub mod texture;
