//! Helpers for tests that trace paths by hand through a built scene.

use covray_core::geometry::SurfaceHit;
use covray_math::{DVec3, Vec3A};

/// `v` in f64.
pub fn dv(v: Vec3A) -> DVec3 {
    DVec3::new(v.x as f64, v.y as f64, v.z as f64)
}

/// The hit as seen from the side that propagation direction `d` arrives on, as the
/// integrators shade two-sided surfaces (normals and their derivatives flipped together).
pub fn facing(mut hit: SurfaceHit, d: Vec3A) -> SurfaceHit {
    if d.dot(hit.ng) > 0.0 {
        hit.flip();
    }
    hit
}
