//! Per-vertex tangents computed as MikkTSpace does (Mikkelsen 2008, "Simulation of Wrinkled
//! Surfaces Revisited"; the reference `mikktspace.c` that Blender, glTF tools and most bakers
//! use), so that normal maps baked against MikkTSpace shade here as their authors saw them.
//!
//! The steps are those of `mikktspace.c`, in its terms:
//! 1. **Per triangle**, the uv-gradient directions `vOs` (∂p/∂u) and the orientation flag: the
//!    triangle preserves orientation when its signed uv area is positive. `vOs` is normalized
//!    and multiplied by the sign of the uv area, i.e. it points along +∂p/∂u; a triangle with
//!    zero uv area contributes nothing.
//! 2. **Per corner**, `vOs` is projected onto the plane of the corner's vertex normal and
//!    normalized, and weighted by the corner's angle measured in that plane
//!    (`acos` of the cosine between the two projected edges).
//! 3. **Per group** (the corners of one vertex with the same orientation flag) the weighted
//!    tangents are summed and normalized; `w` = +1 for orientation-preserving groups, −1 else.
//!
//! How it differs from the reference, and why that does not change the tangents of meshes as
//! Blender, USD or glTF deliver them:
//! - The reference first welds corners with identical position, normal and uv; a covray mesh is
//!   already indexed that way (one vertex per distinct attribute tuple), so a group is "corners
//!   of a vertex with the same orientation". The reference additionally splits a vertex's fan
//!   into edge-connected pieces; for manifold fans that is the same set.
//! - A vertex whose corners have both orientations (a mirror seam with welded uvs) gets a copy,
//!   so each orientation keeps its own tangent and sign, as the reference's per-corner output
//!   would give.
//! - A mesh without normals uses area-weighted face normals per vertex (the reference would see
//!   unwelded per-face normals; shading then uses the geometric normal anyway).
//! - Degenerate-uv triangles join no group (the reference lets them join any group, which only
//!   matters for their own corners).
//!
//! At a hit the bitangent is B = w · N × T with w the sign of the hit triangle's uv orientation
//! (`bitangent_sign`), which is the w this module stores: `SurfaceHit` carries only the tangent's
//! direction.

use super::TriangleMesh;
use covray_math::{Vec2, Vec3A, Vec4};

/// What [`generate_tangents`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TangentReport {
    /// Vertices copied because their corners had both uv orientations.
    pub split_vertices: usize,
    /// Vertices without a usable tangent (every adjacent triangle has zero uv area or the
    /// tangent is parallel to the normal); they get a tangent of zero, and shading falls back
    /// to ∂p/∂u or an arbitrary frame.
    pub degenerate_vertices: usize,
}

/// Per-triangle uv gradient: `vOs` (unit, along +∂p/∂u, zero when undefined) and whether the
/// triangle preserves orientation.
fn face_tangent(p: [Vec3A; 3], uv: [Vec2; 3]) -> (Vec3A, bool) {
    let d1 = p[1] - p[0];
    let d2 = p[2] - p[0];
    let t21 = uv[1] - uv[0];
    let t31 = uv[2] - uv[0];
    let area = t21.x * t31.y - t21.y * t31.x;
    let preserving = area > 0.0;
    let os = d1 * t31.y - d2 * t21.y;
    let len = os.length();
    if area == 0.0 || !area.is_finite() || !(len > 0.0) || !len.is_finite() {
        return (Vec3A::ZERO, preserving);
    }
    let sign = if preserving { 1.0 } else { -1.0 };
    (os * (sign / len), preserving)
}

/// Area-weighted vertex normals from the faces (for meshes without normals).
fn face_normals(m: &TriangleMesh) -> Vec<Vec3A> {
    let mut n = vec![Vec3A::ZERO; m.p.len()];
    for t in &m.tris {
        let [a, b, c] = t.map(|i| m.p[i as usize]);
        let f = (b - a).cross(c - a);
        for &i in t {
            n[i as usize] += f;
        }
    }
    n.into_iter().map(|v| v.normalize_or_zero()).collect()
}

/// Fills `mesh.tangent` (xyz unit, w = bitangent sign) from positions, normals and uvs, copying
/// vertices whose corners disagree in orientation. A mesh without uvs is left unchanged (there
/// is no tangent space to compute) and `None` is returned.
pub fn generate_tangents(mesh: &mut TriangleMesh) -> Option<TangentReport> {
    let uv = mesh.uv.as_ref()?;
    let normals = match &mesh.n {
        Some(n) => n.clone(),
        None => face_normals(mesh),
    };
    let nv = mesh.p.len();
    // Accumulated tangents per vertex and orientation: [negative, positive].
    let mut acc = vec![[Vec3A::ZERO; 2]; nv];
    let mut seen = vec![[false; 2]; nv];
    let mut orient = Vec::with_capacity(mesh.tris.len());
    for t in &mesh.tris {
        let idx = t.map(|i| i as usize);
        let p = idx.map(|i| mesh.p[i]);
        let (os, preserving) = face_tangent(p, idx.map(|i| uv[i]));
        let side = preserving as usize;
        orient.push(side);
        for k in 0..3 {
            let v = idx[k];
            seen[v][side] = true;
            if os == Vec3A::ZERO {
                continue;
            }
            let n = normals[v];
            let proj = |d: Vec3A| (d - n * n.dot(d)).normalize_or_zero();
            let t_corner = proj(os);
            let e0 = proj(p[(k + 2) % 3] - p[k]);
            let e1 = proj(p[(k + 1) % 3] - p[k]);
            let angle = e0.dot(e1).clamp(-1.0, 1.0).acos();
            acc[v][side] += t_corner * angle;
        }
    }
    // A vertex used with both orientations keeps the preserving one and gets a copy for the other.
    let mut copy_of = vec![u32::MAX; nv];
    let mut report = TangentReport::default();
    for v in 0..nv {
        if seen[v][0] && seen[v][1] {
            copy_of[v] = (nv + report.split_vertices) as u32;
            report.split_vertices += 1;
        }
    }
    let mut tangents: Vec<Vec4> = (0..nv)
        .map(|v| {
            let side = if seen[v][1] { 1 } else { 0 };
            let w = if side == 1 { 1.0 } else { -1.0 };
            let t = acc[v][side].normalize_or_zero();
            Vec4::new(t.x, t.y, t.z, w)
        })
        .collect();
    if report.split_vertices > 0 {
        let copies: Vec<usize> = (0..nv).filter(|&v| copy_of[v] != u32::MAX).collect();
        for &v in &copies {
            mesh.p.push(mesh.p[v]);
            let t = acc[v][0].normalize_or_zero();
            tangents.push(Vec4::new(t.x, t.y, t.z, -1.0));
        }
        if let Some(n) = &mut mesh.n {
            for &v in &copies {
                n.push(n[v]);
            }
        }
        if let Some(uv) = &mut mesh.uv {
            for &v in &copies {
                uv.push(uv[v]);
            }
        }
        for (t, &side) in mesh.tris.iter_mut().zip(&orient) {
            if side == 0 {
                for i in t.iter_mut() {
                    let c = copy_of[*i as usize];
                    if c != u32::MAX {
                        *i = c;
                    }
                }
            }
        }
    }
    report.degenerate_vertices = tangents.iter().filter(|t| t.truncate() == covray_math::Vec3::ZERO).count();
    mesh.tangent = Some(tangents);
    Some(report)
}

/// The bitangent sign at a hit: +1 when the uv parameterization keeps the orientation of the
/// shading frame (B = N × T points along +∂p/∂v), −1 on mirrored uvs, +1 when undefined.
#[inline]
pub fn bitangent_sign(n: Vec3A, t: Vec3A, dpdv: Vec3A) -> f32 {
    if n.cross(t).dot(dpdv) < 0.0 { -1.0 } else { 1.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad(uv: [[f32; 2]; 4]) -> TriangleMesh {
        TriangleMesh {
            p: vec![Vec3A::ZERO, Vec3A::X, Vec3A::new(1.0, 1.0, 0.0), Vec3A::Y],
            n: Some(vec![Vec3A::Z; 4]),
            uv: Some(uv.iter().map(|&u| Vec2::from(u)).collect()),
            tangent: None,
            tris: vec![[0, 1, 2], [0, 2, 3]],
            tri_slot: vec![0, 0],
            attrs: Vec::new(),
        }
    }

    #[test]
    fn planar_quad_tangent_follows_u() {
        let mut m = quad([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        let r = generate_tangents(&mut m).unwrap();
        assert_eq!(r, TangentReport::default());
        for t in m.tangent.unwrap() {
            assert!((t - Vec4::new(1.0, 0.0, 0.0, 1.0)).abs().max_element() < 1e-6, "{t}");
        }
        // u running along +y (and v along −x, still orientation preserving): the tangent
        // follows u.
        let mut m = quad([[0.0, 1.0], [0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]);
        generate_tangents(&mut m).unwrap();
        for t in m.tangent.unwrap() {
            assert!((t - Vec4::new(0.0, 1.0, 0.0, 1.0)).abs().max_element() < 1e-6, "{t}");
        }
    }

    #[test]
    fn mirrored_uvs_flip_the_sign_and_split_shared_vertices() {
        // Left triangle uses u as is, right triangle mirrors u: the shared edge is a mirror seam.
        let mut m = TriangleMesh {
            p: vec![Vec3A::ZERO, Vec3A::X, Vec3A::Y, Vec3A::new(-1.0, 0.0, 0.0)],
            n: Some(vec![Vec3A::Z; 4]),
            uv: Some(vec![Vec2::ZERO, Vec2::X, Vec2::Y, Vec2::X]),
            tangent: None,
            tris: vec![[0, 1, 2], [0, 2, 3]],
            tri_slot: vec![0, 0],
            attrs: Vec::new(),
        };
        let r = generate_tangents(&mut m).unwrap();
        assert_eq!(r.split_vertices, 2, "vertices 0 and 2 lie on the seam");
        let t = m.tangent.as_ref().unwrap();
        assert_eq!(t.len(), 6);
        let tri1 = m.tris[1];
        for &i in &tri1 {
            let ti = t[i as usize];
            assert_eq!(ti.w, -1.0, "mirrored side");
            assert!((ti.truncate() - covray_math::Vec3::new(-1.0, 0.0, 0.0)).length() < 1e-6, "{ti}");
        }
        for &i in &m.tris[0] {
            assert_eq!(t[i as usize].w, 1.0);
        }
        // The sign at a hit agrees with w on both sides.
        assert_eq!(bitangent_sign(Vec3A::Z, Vec3A::X, Vec3A::Y), 1.0);
        assert_eq!(bitangent_sign(Vec3A::Z, -Vec3A::X, Vec3A::Y), -1.0);
    }

    #[test]
    fn corner_angles_weight_the_average() {
        // A vertex shared by a fan of two triangles with different u directions: the wide
        // corner's tangent dominates, as in the reference.
        let p = [Vec3A::ZERO, Vec3A::X, Vec3A::new(-1.0, 0.2, 0.0), Vec3A::new(0.0, -1.0, 0.0)];
        let mut m = TriangleMesh {
            p: p.to_vec(),
            n: Some(vec![Vec3A::Z; 4]),
            uv: Some(vec![Vec2::ZERO, Vec2::X, Vec2::new(0.0, 1.0), Vec2::new(0.0, -1.0)]),
            tangent: None,
            tris: vec![[0, 1, 2], [0, 3, 1]],
            tri_slot: vec![0, 0],
            attrs: Vec::new(),
        };
        generate_tangents(&mut m).unwrap();
        let t0 = m.tangent.as_ref().unwrap()[0].truncate();
        // Expected: Σ angle_k · vOs_k, computed here independently.
        let (a, b) = (face_tangent([p[0], p[1], p[2]], [Vec2::ZERO, Vec2::X, Vec2::Y]).0, {
            face_tangent([p[0], p[3], p[1]], [Vec2::ZERO, Vec2::new(0.0, -1.0), Vec2::X]).0
        });
        let ang = |u: Vec3A, v: Vec3A| u.normalize().dot(v.normalize()).acos();
        let want = (a * ang(p[1], p[2]) + b * ang(p[3], p[1])).normalize();
        assert!((Vec3A::from(t0) - want).length() < 1e-5, "{t0} {want}");
    }
}
