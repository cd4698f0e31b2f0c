//! Rays, robust ray spawning and surface interaction records.

mod interaction;
mod ray;

pub use interaction::SurfaceHit;
pub use ray::{Ray, offset_ray_origin, spawn_ray, spawn_ray_to};
