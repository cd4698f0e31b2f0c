//! Displacement at scene build (LEADR-style: Dupuy et al. 2013, "Linear Efficient Antialiased
//! Displacement and Reflectance Mapping"; THEORY.md §8.2–8.3).
//!
//! 1. **Dicing.** Every triangle of the mesh is split uniformly into n² triangles (vertices on
//!    shared edges are shared, so no cracks open between triangles). n is the dicing rate that
//!    makes a diced edge span about one height-map texel on the triangle that needs the most
//!    (n = ⌈max edge length in texels⌉), lowered until n² × triangles fits the triangle budget.
//! 2. **Displacement.** Each vertex moves by (h − midlevel) · scale along the interpolated
//!    normal (the mesh's normals, or area-weighted face normals), h the height map's channel 0
//!    bilinearly at the vertex's uv. Normals are then recomputed, area-weighted, from the
//!    displaced triangles. A vertex shared by triangles of different materials takes the
//!    displacement of the first triangle that creates it.
//! 3. **Sub-dicing detail.** When the budget leaves a diced cell wider than a texel, the slopes
//!    it cannot show are kept as a LEAN slope-moment pyramid of the height field (its gradients,
//!    in units of the surface's mean ∂p/∂u and ∂p/∂v) that the material looks up over the cell
//!    (a box of the cell's uv width, variance w²/12 per axis) convolved with the lookup footprint;
//!    only the covariance is used (the geometry carries the mean slope at the dicing scale), so a
//!    surface diced coarser than its map shades with the rougher lobe the missing detail stands for.
//!
//! Problems are warnings naming the material and mesh, never panics: an unreadable map leaves the
//! mesh undisplaced; non-finite heights count as the midlevel; triangles that fold over (their
//! displaced normal faces against the original one, a self-intersection risk) are counted.

use crate::shape::TriangleMesh;
use crate::texture::{Image, NormalMap};
use covray_math::{Vec2, Vec3A};
use covray_scene::{NormalFiltering, TexFilter, WrapMode};
use std::collections::HashMap;

/// A height map as the dicer reads it.
#[derive(Clone, Debug)]
pub struct HeightMap {
    /// Raw texels; channel 0 is the height (non-finite texels read as `midlevel`).
    pub image: Image,
    /// Wrap mode.
    pub wrap: WrapMode,
    /// uv scale.
    pub uv_scale: Vec2,
    /// uv offset.
    pub uv_offset: Vec2,
    /// Height that does not move the surface.
    pub midlevel: f32,
    /// Scene units per unit of height.
    pub scale: f32,
}

impl HeightMap {
    /// Displacement (scene units) at `uv`.
    pub fn offset(&self, uv: Vec2) -> f32 {
        let st = uv * self.uv_scale + self.uv_offset;
        let h = self.image.bilinear_n::<1>(st, [self.wrap; 2])[0];
        (h - self.midlevel) * self.scale
    }

    /// Size of one texel in uv (before the uv transform is undone).
    fn texels(&self) -> Vec2 {
        Vec2::new(self.image.width as f32, self.image.height as f32) * self.uv_scale.abs()
    }
}

/// What dicing did to one mesh.
#[derive(Clone, Debug, Default)]
pub struct DiceReport {
    /// The dicing rate n (each triangle became n² triangles).
    pub rate: u32,
    /// Triangles after dicing.
    pub triangles: usize,
    /// Width of a diced cell in height-map texels (> 1: sub-dicing detail went into the lobe).
    pub cell_texels: f32,
    /// Mean |∂p/∂u| and |∂p/∂v| of the undisplaced mesh (object units per uv unit).
    pub dpduv: Vec2,
    /// Triangles whose displaced normal faces against the undisplaced one.
    pub folded: usize,
}

fn vertex_normals(p: &[Vec3A], tris: &[[u32; 3]]) -> Vec<Vec3A> {
    let mut n = vec![Vec3A::ZERO; p.len()];
    for t in tris {
        let [a, b, c] = t.map(|i| p[i as usize]);
        let f = (b - a).cross(c - a);
        for &i in t {
            n[i as usize] += f;
        }
    }
    n.into_iter().map(|v| v.normalize_or_zero()).collect()
}

/// Dices and displaces `mesh`; `map_of_slot[s]` is the height map of material slot `s`.
pub fn displace(
    mesh: &TriangleMesh,
    map_of_slot: &[Option<&HeightMap>],
    max_triangles: u64,
) -> (TriangleMesh, DiceReport) {
    let uv = mesh.uv.clone().unwrap_or_else(|| vec![Vec2::ZERO; mesh.p.len()]);
    let normals = mesh.n.clone().unwrap_or_else(|| vertex_normals(&mesh.p, &mesh.tris));
    let map = |t: usize| map_of_slot.get(mesh.tri_slot[t] as usize).copied().flatten();
    // Dicing rate from the map resolution, capped by the budget.
    let mut need = 1.0f32;
    let (mut lu, mut lv, mut wsum) = (0.0f32, 0.0f32, 0.0f32);
    for (k, t) in mesh.tris.iter().enumerate() {
        let Some(h) = map(k) else { continue };
        let res = h.texels();
        let [a, b, c] = t.map(|i| uv[i as usize]);
        for (x, y) in [(a, b), (b, c), (c, a)] {
            need = need.max(((y - x) * res).length());
        }
        let [pa, pb, pc] = t.map(|i| mesh.p[i as usize]);
        let (e1, e2, d1, d2) = (pb - pa, pc - pa, b - a, c - a);
        let det = d1.x * d2.y - d1.y * d2.x;
        if det.abs() > 1e-20 {
            let area = 0.5 * e1.cross(e2).length();
            lu += area * ((e1 * d2.y - e2 * d1.y) / det).length();
            lv += area * ((e2 * d1.x - e1 * d2.x) / det).length();
            wsum += area;
        }
    }
    let tris = mesh.tris.len().max(1) as f64;
    let budget = ((max_triangles as f64 / tris).sqrt().floor() as u32).max(1);
    let rate = (need.ceil() as u32).clamp(1, budget.min(1024));
    let dpduv = if wsum > 0.0 { Vec2::new(lu / wsum, lv / wsum) } else { Vec2::ONE };
    let n = rate as usize;

    let mut out = TriangleMesh {
        p: mesh.p.clone(),
        n: None,
        uv: mesh.uv.as_ref().map(|_| uv.clone()),
        tangent: None,
        tris: Vec::new(),
        tri_slot: Vec::new(),
        attrs: mesh.attrs.clone(),
    };
    let mut nrm = normals.clone();
    let mut uvs = uv.clone();
    let mut displaced = vec![false; mesh.p.len()];
    let mut edge_vertex: HashMap<(u32, u32, u32), u32> = HashMap::new();
    let orig_p = mesh.p.clone();
    for (k, t) in mesh.tris.iter().enumerate() {
        let h = map(k);
        let mut grid = vec![0u32; (n + 1) * (n + 2) / 2];
        let at = |i: usize, j: usize| i * (2 * n + 3 - i) / 2 + j;
        for i in 0..=n {
            for j in 0..=n - i {
                // Barycentric weights of corners (0, 1, 2): (n − i − j, j, i) / n.
                let w = [(n - i - j) as f32, j as f32, i as f32].map(|x| x / n as f32);
                let corner = w.iter().position(|&x| x == 1.0);
                let idx = if let Some(c) = corner {
                    t[c]
                } else {
                    let on_edge = [(0usize, 1usize, 2usize), (1, 2, 0), (2, 0, 1)]
                        .iter()
                        .find(|&&(_, _, o)| w[o] == 0.0)
                        .copied();
                    let mut make = |out: &mut TriangleMesh| {
                        let p = w[0] * orig_p[t[0] as usize]
                            + w[1] * orig_p[t[1] as usize]
                            + w[2] * orig_p[t[2] as usize];
                        let nn = (w[0] * normals[t[0] as usize]
                            + w[1] * normals[t[1] as usize]
                            + w[2] * normals[t[2] as usize])
                            .normalize_or_zero();
                        let u =
                            w[0] * uv[t[0] as usize] + w[1] * uv[t[1] as usize] + w[2] * uv[t[2] as usize];
                        out.p.push(p);
                        for a in out.attrs.iter_mut().filter(|a| !a.is_empty()) {
                            let (a0, a1, a2) = (a[t[0] as usize], a[t[1] as usize], a[t[2] as usize]);
                            a.push(std::array::from_fn(|c| w[0] * a0[c] + w[1] * a1[c] + w[2] * a2[c]));
                        }
                        nrm.push(nn);
                        uvs.push(u);
                        displaced.push(false);
                        (out.p.len() - 1) as u32
                    };
                    match on_edge {
                        Some((a, b, _)) => {
                            let (va, vb) = (t[a], t[b]);
                            // Steps from the smaller endpoint, so both triangles agree.
                            let (lo, hi, steps) = if va < vb {
                                (va, vb, (w[b] * n as f32).round() as u32)
                            } else {
                                (vb, va, (w[a] * n as f32).round() as u32)
                            };
                            match edge_vertex.get(&(lo, hi, steps)) {
                                Some(&v) => v,
                                None => {
                                    let v = make(&mut out);
                                    edge_vertex.insert((lo, hi, steps), v);
                                    v
                                }
                            }
                        }
                        None => make(&mut out),
                    }
                };
                if !displaced[idx as usize] {
                    displaced[idx as usize] = true;
                    if let Some(h) = h {
                        let d = h.offset(uvs[idx as usize]);
                        if d.is_finite() {
                            out.p[idx as usize] += nrm[idx as usize] * d;
                        }
                    }
                }
                grid[at(i, j)] = idx;
            }
        }
        let slot = mesh.tri_slot[k];
        for i in 0..n {
            for j in 0..n - i {
                out.tris.push([grid[at(i, j)], grid[at(i, j + 1)], grid[at(i + 1, j)]]);
                out.tri_slot.push(slot);
                if j + 1 < n - i {
                    out.tris.push([grid[at(i, j + 1)], grid[at(i + 1, j + 1)], grid[at(i + 1, j)]]);
                    out.tri_slot.push(slot);
                }
            }
        }
    }
    if out.uv.is_some() {
        out.uv = Some(uvs);
    }
    let new_n = vertex_normals(&out.p, &out.tris);
    let folded = out
        .tris
        .iter()
        .filter(|t| {
            let [a, b, c] = t.map(|i| out.p[i as usize]);
            let f = (b - a).cross(c - a);
            let base: Vec3A = t.iter().map(|&i| nrm[i as usize]).sum();
            f.dot(base) < 0.0
        })
        .count();
    out.n = Some(new_n);
    let cell = need / rate as f32;
    let report = DiceReport { rate, triangles: out.tris.len(), cell_texels: cell, dpduv, folded };
    (out, report)
}

/// The LEAN pyramid of a height map's slopes in tangent-space units: p = −scale ∇h ⊘ (∂p/∂u,
/// ∂p/∂v) lengths, by central differences (the slope convention of `texture::normal_map`:
/// the normal ∝ (p, 1) = (−∂d/∂x, −∂d/∂y, 1) for a displacement d).
pub fn slope_pyramid(h: &HeightMap, dpduv: Vec2) -> NormalMap {
    let img = &h.image;
    let (w, ht) = (img.width as usize, img.height as usize);
    let c = img.channels as usize;
    let val = |x: i64, y: i64| {
        let xi = crate::texture::wrap_texel(x, img.width, h.wrap);
        let yi = crate::texture::wrap_texel(y, img.height, h.wrap);
        let v = img.data[(yi as usize * w + xi as usize) * c];
        if v.is_finite() { v } else { h.midlevel }
    };
    // Per uv unit: texel steps times the resolution (rows run down while v runs up).
    let (su, sv) = (w as f32 * h.uv_scale.x, ht as f32 * h.uv_scale.y);
    let mut slopes = Vec::with_capacity(w * ht);
    for y in 0..ht as i64 {
        for x in 0..w as i64 {
            let dhdu = 0.5 * (val(x + 1, y) - val(x - 1, y)) * su;
            let dhdv = -0.5 * (val(x, y + 1) - val(x, y - 1)) * sv;
            slopes
                .push(Vec2::new(-h.scale * dhdu / dpduv.x.max(1e-20), -h.scale * dhdv / dpduv.y.max(1e-20)));
        }
    }
    NormalMap::from_slopes(
        img.width,
        img.height,
        &slopes,
        NormalFiltering::Lean,
        TexFilter::Ewa,
        h.wrap,
        h.uv_scale,
        h.uv_offset,
    )
}
