//! Triangle meshes and the watertight ray-triangle test.

pub mod mesh;
pub mod tangents;
pub mod triangle;

pub use mesh::TriangleMesh;
pub use triangle::{RayShear, TriHit, TriSoa, intersect_triangle, intersect_triangle_soa};
