//! Triangle mesh storage (structure of arrays) and hit reconstruction.
//!
//! Meshes are stored either in world space (every mesh placed once is flattened into one world
//! mesh at build) or in object space (meshes placed several times, shared by their instances).

use crate::geometry::SurfaceHit;
use covray_math::float::gamma;
use covray_math::{Mat4, Vec2, Vec3A, Vec4};

/// Triangle mesh data.
#[derive(Clone, Debug, Default)]
pub struct TriangleMesh {
    /// Vertex positions.
    pub p: Vec<Vec3A>,
    /// Optional per-vertex shading normals (unit).
    pub n: Option<Vec<Vec3A>>,
    /// Optional per-vertex texture coordinates.
    pub uv: Option<Vec<Vec2>>,
    /// Optional per-vertex tangents (xyz unit, w = bitangent sign).
    pub tangent: Option<Vec<Vec4>>,
    /// Corner indices of each triangle.
    pub tris: Vec<[u32; 3]>,
    /// Material slot of each triangle (an index into the instance's material table).
    pub tri_slot: Vec<u32>,
}

/// Reconstructs a [`SurfaceHit`] on triangle `tri` at barycentrics (b1, b2). Material and light
/// are left for the caller to fill in.
#[inline]
pub fn surface_hit(m: &TriangleMesh, tri: u32, b1: f32, b2: f32, t: f32) -> SurfaceHit {
    let [i0, i1, i2] = m.tris[tri as usize];
    let (i0, i1, i2) = (i0 as usize, i1 as usize, i2 as usize);
    let b0 = 1.0 - b1 - b2;
    let (p0, p1, p2) = (m.p[i0], m.p[i1], m.p[i2]);
    let p = b0 * p0 + b1 * p1 + b2 * p2;
    // pbrt-v4 §6.8.5: error of the barycentric interpolation.
    let p_err = gamma(7) * ((b0 * p0).abs() + (b1 * p1).abs() + (b2 * p2).abs());
    let e1 = p1 - p0;
    let e2 = p2 - p0;
    let cross = e1.cross(e2);
    let area2 = cross.length();
    let ng = cross / area2;
    let (uv, dpdu, dpdv) = match &m.uv {
        Some(uv) => {
            let (t0, t1, t2) = (uv[i0], uv[i1], uv[i2]);
            let uvh = b0 * t0 + b1 * t1 + b2 * t2;
            let d1 = t1 - t0;
            let d2 = t2 - t0;
            let det = d1.x * d2.y - d1.y * d2.x;
            if det.abs() > 1e-20 {
                let inv = 1.0 / det;
                (uvh, (e1 * d2.y - e2 * d1.y) * inv, (e2 * d1.x - e1 * d2.x) * inv)
            } else {
                (uvh, Vec3A::ZERO, Vec3A::ZERO)
            }
        }
        None => (Vec2::new(b1, b2), e1, e2),
    };
    let mut ns = ng;
    if let Some(n) = &m.n {
        let s = b0 * n[i0] + b1 * n[i1] + b2 * n[i2];
        let len2 = s.length_squared();
        if len2 > 1e-20 && len2.is_finite() {
            ns = s / len2.sqrt();
            // Keep the shading normal on the geometric side (front face = winding).
            if ns.dot(ng) < 0.0 {
                ns = -ns;
            }
        }
    }
    let tangent = match &m.tangent {
        Some(tg) => {
            let s = b0 * tg[i0] + b1 * tg[i1] + b2 * tg[i2];
            let v = Vec3A::new(s.x, s.y, s.z);
            if v.length_squared() > 1e-20 { v.normalize() } else { Vec3A::ZERO }
        }
        None => Vec3A::ZERO,
    };
    SurfaceHit { p, p_err, t, ng, ns, tangent, uv, dpdu, dpdv, material: 0, light: u32::MAX }
}

/// Moves an object-space hit into world space, growing its error bound by the transform's
/// rounding (pbrt-v4 §6.8.3, Eq. 6.30).
pub fn transform_hit(h: &mut SurfaceHit, world_from_object: &Mat4, normal_matrix: &Mat4) {
    let m = world_from_object;
    let p = Vec3A::from(m.transform_point3(h.p.into()));
    let abs_m = Mat4::from_cols(m.x_axis.abs(), m.y_axis.abs(), m.z_axis.abs(), m.w_axis.abs());
    let abs_p: Vec3A = abs_m.transform_point3(h.p.abs().into()).into();
    let abs_err: Vec3A = abs_m.transform_vector3(h.p_err.into()).into();
    h.p_err = gamma(3) * abs_p + (1.0 + gamma(3)) * abs_err;
    h.p = p;
    let nt = |v: Vec3A| -> Vec3A {
        let w: Vec3A = normal_matrix.transform_vector3(v.into()).into();
        w.normalize_or_zero()
    };
    h.ng = nt(h.ng);
    h.ns = nt(h.ns);
    let tv = |v: Vec3A| -> Vec3A { m.transform_vector3(v.into()).into() };
    h.dpdu = tv(h.dpdu);
    h.dpdv = tv(h.dpdv);
    if h.tangent != Vec3A::ZERO {
        h.tangent = tv(h.tangent).normalize_or_zero();
    }
}
