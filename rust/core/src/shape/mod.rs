//! Triangle meshes and the watertight ray-triangle test.

pub mod mesh;
pub mod tangents;
pub mod tri_pack;
pub mod triangle;

pub use mesh::TriangleMesh;
pub use tri_pack::{TriPack4, intersect_triangles4, occludes4};
pub use triangle::{RayShear, TriHit, TriSoa, intersect_triangle, intersect_triangle_soa};
