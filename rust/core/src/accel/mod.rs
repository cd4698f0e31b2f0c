//! Ray queries over the scene's triangles: a two-level BVH built with obvhs.

mod bvh;

pub use bvh::{Accel, AccelInstance, Blas, PrimHit, WORLD_GEOM};
