//! The record of a ray-surface intersection, in world space.

use covray_math::{Vec2, Vec3A};

/// What the renderer knows about the point a ray hit.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    /// Hit point.
    pub p: Vec3A,
    /// Conservative absolute error bound of `p`, per axis.
    pub p_err: Vec3A,
    /// Ray parameter of the hit.
    pub t: f32,
    /// Unit geometric normal, from the triangle's winding (front face side).
    pub ng: Vec3A,
    /// Unit shading normal (interpolated, or `ng`), on the same side as `ng`.
    pub ns: Vec3A,
    /// Optional shading tangent (unit, world space) from mesh tangents; zero when absent.
    pub tangent: Vec3A,
    /// Texture coordinates (v = 0 at the image bottom).
    pub uv: Vec2,
    /// ∂p/∂u and ∂p/∂v of the triangle's uv parameterization (zero without uvs).
    pub dpdu: Vec3A,
    /// See `dpdu`.
    pub dpdv: Vec3A,
    /// ∂n/∂u and ∂n/∂v of the unit interpolated shading normal in the same parameterization
    /// as `dpdu`, `dpdv` (zero on flat-shaded triangles): the covariance tracer's shape operator
    /// W = dn/dp and Igehy's specular differential transfer come from them.
    pub dndu: Vec3A,
    /// See `dndu`.
    pub dndv: Vec3A,
    /// Index of the material in the scene's material table.
    pub material: u32,
    /// Index of the area light in the scene's light table, or `u32::MAX`.
    pub light: u32,
    /// The mesh attributes the scene's pattern graphs read, interpolated at the hit (zero
    /// where the mesh lacks one).
    pub attrs: [[f32; 3]; crate::shape::mesh::MAX_ATTRIBUTES],
}

impl SurfaceHit {
    /// Turns the hit to the other side: both normals and the normal derivatives together, so
    /// the shape operator keeps its meaning relative to the normal.
    #[inline]
    pub fn flip(&mut self) {
        self.ng = -self.ng;
        self.ns = -self.ns;
        self.dndu = -self.dndu;
        self.dndv = -self.dndv;
    }

    /// True when the hit triangle emits light.
    #[inline(always)]
    pub fn is_emitter(&self) -> bool {
        self.light != u32::MAX
    }
}
