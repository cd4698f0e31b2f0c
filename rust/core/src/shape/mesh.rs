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
    /// Per-vertex attributes by the scene's attribute slot ([`MAX_ATTRIBUTES`] at most; an
    /// empty list: the mesh lacks that attribute, which then reads 0, as in Cycles).
    pub attrs: Vec<Vec<[f32; 3]>>,
}

/// Most mesh attributes the pattern graphs of one scene read.
pub const MAX_ATTRIBUTES: usize = 2;

/// Reconstructs a [`SurfaceHit`] on triangle `tri` at barycentrics (b1, b2). Material and light
/// are left for the caller to fill in.
#[inline(always)]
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
    // The uv parameterization as a 2×2 map from barycentric steps (b1, b2) to uv steps; any
    // per-vertex quantity q then has ∂q/∂u, ∂q/∂v = (Δq₁ d2.y − Δq₂ d1.y, Δq₂ d1.x − Δq₁ d2.x)/det.
    let (uv, param) = match &m.uv {
        Some(uv) => {
            let (t0, t1, t2) = (uv[i0], uv[i1], uv[i2]);
            let uvh = b0 * t0 + b1 * t1 + b2 * t2;
            let d1 = t1 - t0;
            let d2 = t2 - t0;
            let det = d1.x * d2.y - d1.y * d2.x;
            // A degenerate uv triangle (e.g. a mesh without uvs merged with one that has
            // them) falls back to the barycentric parameterization, as pbrt-v4 picks an
            // arbitrary one: geometry (curvature, tangents) still needs ∂p and ∂n.
            (uvh, if det.abs() > 1e-20 { (d1, d2, 1.0 / det) } else { (Vec2::X, Vec2::Y, 1.0) })
        }
        None => (Vec2::new(b1, b2), (Vec2::X, Vec2::Y, 1.0)),
    };
    let derivs = |q1: Vec3A, q2: Vec3A| -> (Vec3A, Vec3A) {
        let (d1, d2, inv) = param;
        ((q1 * d2.y - q2 * d1.y) * inv, (q2 * d1.x - q1 * d2.x) * inv)
    };
    let (dpdu, dpdv) = derivs(e1, e2);
    let mut ns = ng;
    let (mut dndu, mut dndv) = (Vec3A::ZERO, Vec3A::ZERO);
    if let Some(n) = &m.n {
        let s = b0 * n[i0] + b1 * n[i1] + b2 * n[i2];
        let len2 = s.length_squared();
        if len2 > 1e-20 && len2.is_finite() {
            let len = len2.sqrt();
            ns = s / len;
            // d(s/|s|) = (I − n̂n̂ᵀ) ds / |s|.
            let (dsdu, dsdv) = derivs(n[i1] - n[i0], n[i2] - n[i0]);
            dndu = (dsdu - ns * ns.dot(dsdu)) / len;
            dndv = (dsdv - ns * ns.dot(dsdv)) / len;
            // Keep the shading normal on the geometric side (front face = winding).
            if ns.dot(ng) < 0.0 {
                ns = -ns;
                dndu = -dndu;
                dndv = -dndv;
            }
            if !(dndu.is_finite() && dndv.is_finite()) {
                (dndu, dndv) = (Vec3A::ZERO, Vec3A::ZERO);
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
    let mut attrs = [[0.0f32; 3]; MAX_ATTRIBUTES];
    for (out, a) in attrs.iter_mut().zip(&m.attrs) {
        if !a.is_empty() {
            let (a0, a1, a2) = (a[i0], a[i1], a[i2]);
            *out = std::array::from_fn(|k| b0 * a0[k] + b1 * a1[k] + b2 * a2[k]);
        }
    }
    SurfaceHit {
        p,
        p_err,
        t,
        ng,
        ns,
        tangent,
        uv,
        dpdu,
        dpdv,
        dndu,
        dndv,
        material: 0,
        light: u32::MAX,
        attrs,
    }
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
    h.ng = Vec3A::from(normal_matrix.transform_vector3(h.ng.into())).normalize_or_zero();
    // The normal derivatives go through the unnormalized normal transform N' = M⁻ᵀ n, whose
    // unit version has derivative (I − n̂'n̂'ᵀ) M⁻ᵀ dn / |M⁻ᵀ n|.
    let ns_raw: Vec3A = normal_matrix.transform_vector3(h.ns.into()).into();
    let len = ns_raw.length();
    h.ns = if len > 0.0 { ns_raw / len } else { Vec3A::ZERO };
    if h.dndu != Vec3A::ZERO || h.dndv != Vec3A::ZERO {
        let dn = |d: Vec3A| -> Vec3A {
            let w: Vec3A = normal_matrix.transform_vector3(d.into()).into();
            let w = (w - h.ns * h.ns.dot(w)) / len;
            if w.is_finite() { w } else { Vec3A::ZERO }
        };
        h.dndu = dn(h.dndu);
        h.dndv = dn(h.dndv);
    }
    let tv = |v: Vec3A| -> Vec3A { m.transform_vector3(v.into()).into() };
    h.dpdu = tv(h.dpdu);
    h.dpdv = tv(h.dpdv);
    if h.tangent != Vec3A::ZERO {
        h.tangent = tv(h.tangent).normalize_or_zero();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attributes_interpolate_barycentrically_and_absent_ones_read_zero() {
        let m = TriangleMesh {
            p: vec![Vec3A::ZERO, Vec3A::X, Vec3A::Y],
            tris: vec![[0, 1, 2]],
            tri_slot: vec![0],
            attrs: vec![vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], Vec::new()],
            ..TriangleMesh::default()
        };
        let h = surface_hit(&m, 0, 0.25, 0.5, 1.0);
        assert_eq!(h.attrs[0], [0.25, 0.25, 0.5]);
        assert_eq!(h.attrs[1], [0.0; 3]);
    }
}
