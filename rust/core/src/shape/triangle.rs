//! Watertight ray-triangle intersection (Woop, Benthin, Wald, "Watertight Ray/Triangle
//! Intersection", JCGT 2(1), 2013) with the conservative distance bound of pbrt-v4 §6.5.3 and
//! §6.8.4: rays through shared edges and vertices hit exactly one of the adjacent triangles, and
//! a hit is reported only when its t is provably positive.

use covray_math::float::gamma;
use covray_math::{Vec3A, Vec3Swizzles};

/// Per-ray constants of the test: the dominant axis permutation and the shear that maps the ray
/// direction to +z. Computed once per ray, reused for every triangle.
#[derive(Clone, Copy, Debug)]
pub struct RayShear {
    o: Vec3A,
    /// The dominant axis of the direction, which becomes z.
    kz: u8,
    sx: f32,
    sy: f32,
    sz: f32,
    /// Source axes of the permuted x, y, z (kz + 1, kz + 2, kz, cyclically).
    axes: [usize; 3],
    /// The permuted origin and the shear, splatted for [`intersect_triangle_soa`].
    ox: Vec3A,
    oy: Vec3A,
    oz: Vec3A,
    sxv: Vec3A,
    syv: Vec3A,
    szv: Vec3A,
}

impl RayShear {
    /// Prepares the test for ray `o + t d`.
    #[inline]
    pub fn new(o: Vec3A, d: Vec3A) -> Self {
        let a = d.abs();
        let kz = if a.x > a.y {
            if a.x > a.z { 0 } else { 2 }
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let dp = permute(d, kz);
        let sz = 1.0 / dp.z;
        let (sx, sy) = (-dp.x * sz, -dp.y * sz);
        let op = permute(o, kz);
        let axes = [(kz as usize + 1) % 3, (kz as usize + 2) % 3, kz as usize];
        RayShear {
            o,
            kz,
            sx,
            sy,
            sz,
            axes,
            ox: Vec3A::splat(op.x),
            oy: Vec3A::splat(op.y),
            oz: Vec3A::splat(op.z),
            sxv: Vec3A::splat(sx),
            syv: Vec3A::splat(sy),
            szv: Vec3A::splat(sz),
        }
    }

    /// Source axes of the permuted x, y, z.
    #[inline(always)]
    pub(crate) fn axes(&self) -> [usize; 3] {
        self.axes
    }

    /// The permuted origin and the shear (sx, sy, sz) of [`RayShear::transform`].
    #[inline(always)]
    pub(crate) fn origin_and_shear(&self) -> (Vec3A, Vec3A) {
        (Vec3A::new(self.ox.x, self.oy.x, self.oz.x), Vec3A::new(self.sx, self.sy, self.sz))
    }

    #[inline(always)]
    fn transform(&self, p: Vec3A) -> Vec3A {
        let q = permute(p - self.o, self.kz);
        Vec3A::new(q.x + self.sx * q.z, q.y + self.sy * q.z, q.z)
    }
}

/// A triangle's corners stored by axis (`x` holds the x of corners 0, 1, 2, and so on), the
/// layout [`intersect_triangle_soa`] reads: the three corners are transformed and the three
/// edge functions evaluated side by side in SIMD lanes.
#[derive(Clone, Copy, Debug)]
pub struct TriSoa {
    /// x of the three corners.
    pub x: Vec3A,
    /// y of the three corners.
    pub y: Vec3A,
    /// z of the three corners.
    pub z: Vec3A,
}

impl TriSoa {
    /// Transposes corners (p0, p1, p2).
    #[inline]
    pub fn new(p: &[Vec3A; 3]) -> Self {
        TriSoa {
            x: Vec3A::new(p[0].x, p[1].x, p[2].x),
            y: Vec3A::new(p[0].y, p[1].y, p[2].y),
            z: Vec3A::new(p[0].z, p[1].z, p[2].z),
        }
    }
}

/// Rotates the axes so that axis `kz` becomes z (kx = kz + 1, ky = kz + 2, cyclically), with
/// static swizzles: indexing a SIMD vector by a runtime axis costs a store and reloads.
#[inline(always)]
fn permute(v: Vec3A, kz: u8) -> Vec3A {
    match kz {
        0 => v.yzx(),
        1 => v.zxy(),
        _ => v,
    }
}

/// Distance and barycentrics of a hit: `p = b0 p0 + b1 p1 + b2 p2`.
#[derive(Clone, Copy, Debug)]
pub struct TriHit {
    /// Ray parameter.
    pub t: f32,
    /// Barycentric weight of p1.
    pub b1: f32,
    /// Barycentric weight of p2.
    pub b2: f32,
}

/// Intersects the prepared ray with triangle (p0, p1, p2) for `t` in (0, t_max).
#[inline]
pub fn intersect_triangle(r: &RayShear, p: &[Vec3A; 3], t_max: f32) -> Option<TriHit> {
    intersect_triangle_soa(r, &TriSoa::new(p), t_max)
}

/// [`intersect_triangle`] on a triangle stored by axis: every lane performs the same IEEE
/// operations in the same order as the scalar form ([`intersect_triangle_scalar`], kept as the
/// reference the tests compare against), so hits, distances and barycentrics are bit-identical.
#[inline]
pub fn intersect_triangle_soa(r: &RayShear, tri: &TriSoa, t_max: f32) -> Option<TriHit> {
    let c = [tri.x, tri.y, tri.z];
    let qz = c[r.axes[2]] - r.oz;
    // Lane k holds corner k in the sheared space.
    let px = (c[r.axes[0]] - r.ox) + r.sxv * qz;
    let py = (c[r.axes[1]] - r.oy) + r.syv * qz;
    // e0 = p1.x p2.y - p1.y p2.x, e1 = p2.x p0.y - p2.y p0.x, e2 = p0.x p1.y - p0.y p1.x.
    let mut e = px.yzx() * py.zxy() - py.yzx() * px.zxy();
    if e.cmpeq(Vec3A::ZERO).any() {
        // Exact zeros are recomputed in f64 so edge hits are decided consistently.
        let c = |ax: f32, ay: f32, bx: f32, by: f32| (ax as f64 * by as f64 - ay as f64 * bx as f64) as f32;
        e = Vec3A::new(c(px.y, py.y, px.z, py.z), c(px.z, py.z, px.x, py.x), c(px.x, py.x, px.y, py.y));
    }
    if e.cmplt(Vec3A::ZERO).any() && e.cmpgt(Vec3A::ZERO).any() {
        return None;
    }
    let det = e.x + e.y + e.z;
    if det == 0.0 {
        return None;
    }
    // Scaled distance, compared against the interval without dividing.
    let z = qz * r.szv;
    let t_scaled = e.x * z.x + e.y * z.y + e.z * z.z;
    if det < 0.0 && (t_scaled >= 0.0 || t_scaled < t_max * det) {
        return None;
    }
    if det > 0.0 && (t_scaled <= 0.0 || t_scaled > t_max * det) {
        return None;
    }
    let inv_det = 1.0 / det;
    let t = t_scaled * inv_det;
    // Conservative bound on the error of t; reject hits not provably in front (pbrt-v4 §6.8.4).
    let max_zt = z.abs().max_element();
    let max_xt = px.abs().max_element();
    let max_yt = py.abs().max_element();
    let delta_z = gamma(3) * max_zt;
    let delta_x = gamma(5) * (max_xt + max_zt);
    let delta_y = gamma(5) * (max_yt + max_zt);
    let delta_e = 2.0 * (gamma(2) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
    let max_e = e.abs().max_element();
    let delta_t = 3.0 * (gamma(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * inv_det.abs();
    // Written to reject a NaN t too (a zero or non-finite direction gives one).
    if !(t > delta_t) {
        return None;
    }
    Some(TriHit { t, b1: e.y * inv_det, b2: e.z * inv_det })
}

/// The scalar form of [`intersect_triangle`], one corner at a time (the reference).
pub fn intersect_triangle_scalar(r: &RayShear, p: &[Vec3A; 3], t_max: f32) -> Option<TriHit> {
    let p0 = r.transform(p[0]);
    let p1 = r.transform(p[1]);
    let p2 = r.transform(p[2]);
    // Edge functions; exact zeros are recomputed in f64 so edge hits are decided consistently.
    let mut e0 = p1.x * p2.y - p1.y * p2.x;
    let mut e1 = p2.x * p0.y - p2.y * p0.x;
    let mut e2 = p0.x * p1.y - p0.y * p1.x;
    if e0 == 0.0 || e1 == 0.0 || e2 == 0.0 {
        let c = |a: Vec3A, b: Vec3A| (a.x as f64 * b.y as f64 - a.y as f64 * b.x as f64) as f32;
        e0 = c(p1, p2);
        e1 = c(p2, p0);
        e2 = c(p0, p1);
    }
    if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0) {
        return None;
    }
    let det = e0 + e1 + e2;
    if det == 0.0 {
        return None;
    }
    // Scaled distance, compared against the interval without dividing.
    let (z0, z1, z2) = (p0.z * r.sz, p1.z * r.sz, p2.z * r.sz);
    let t_scaled = e0 * z0 + e1 * z1 + e2 * z2;
    if det < 0.0 && (t_scaled >= 0.0 || t_scaled < t_max * det) {
        return None;
    }
    if det > 0.0 && (t_scaled <= 0.0 || t_scaled > t_max * det) {
        return None;
    }
    let inv_det = 1.0 / det;
    let t = t_scaled * inv_det;
    // Conservative bound on the error of t; reject hits not provably in front (pbrt-v4 §6.8.4).
    let max_zt = z0.abs().max(z1.abs()).max(z2.abs());
    let max_xt = p0.x.abs().max(p1.x.abs()).max(p2.x.abs());
    let max_yt = p0.y.abs().max(p1.y.abs()).max(p2.y.abs());
    let delta_z = gamma(3) * max_zt;
    let delta_x = gamma(5) * (max_xt + max_zt);
    let delta_y = gamma(5) * (max_yt + max_zt);
    let delta_e = 2.0 * (gamma(2) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
    let max_e = e0.abs().max(e1.abs()).max(e2.abs());
    let delta_t = 3.0 * (gamma(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * inv_det.abs();
    // Written to reject a NaN t too (a zero or non-finite direction gives one).
    if !(t > delta_t) {
        return None;
    }
    Some(TriHit { t, b1: e1 * inv_det, b2: e2 * inv_det })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use covray_math::rng::Pcg32;

    fn hit(o: Vec3A, d: Vec3A, tri: &[Vec3A; 3]) -> Option<TriHit> {
        intersect_triangle(&RayShear::new(o, d), tri, f32::INFINITY)
    }

    #[test]
    fn hits_inside_and_misses_outside() {
        let tri = [Vec3A::new(0.0, 0.0, 0.0), Vec3A::new(1.0, 0.0, 0.0), Vec3A::new(0.0, 1.0, 0.0)];
        let h = hit(Vec3A::new(0.25, 0.25, 1.0), -Vec3A::Z, &tri).unwrap();
        assert!((h.t - 1.0).abs() < 1e-6 && (h.b1 - 0.25).abs() < 1e-6 && (h.b2 - 0.25).abs() < 1e-6);
        assert!(hit(Vec3A::new(0.75, 0.75, 1.0), -Vec3A::Z, &tri).is_none());
        // Behind the origin.
        assert!(hit(Vec3A::new(0.25, 0.25, -1.0), -Vec3A::Z, &tri).is_none());
        // Both windings are hit.
        let flipped = [tri[0], tri[2], tri[1]];
        assert!(hit(Vec3A::new(0.25, 0.25, 1.0), -Vec3A::Z, &flipped).is_some());
    }

    /// The SIMD form decides exactly as the scalar one, with bit-identical t and barycentrics,
    /// including rays through edges and vertices (where the f64 recomputation runs).
    #[test]
    fn soa_form_is_bit_identical_to_scalar() {
        let mut rng = Pcg32::new(7, 8);
        let mut r = || rng.next_f32() * 2.0 - 1.0;
        let mut hits = 0;
        for i in 0..200_000 {
            let tri = [Vec3A::new(r(), r(), r()), Vec3A::new(r(), r(), r()), Vec3A::new(r(), r(), r())];
            let o = Vec3A::new(r(), r(), r()) * 3.0;
            let target = match i % 4 {
                0 => tri[i % 3],
                1 => tri[0] + (tri[1] - tri[0]) * r().abs(),
                _ => tri[0] + (tri[1] - tri[0]) * r().abs() * 0.5 + (tri[2] - tri[0]) * r().abs() * 0.5,
            };
            let d = if i % 7 == 0 { Vec3A::new(r(), r(), r()) } else { target - o };
            let shear = RayShear::new(o, d);
            let t_max = if i % 5 == 0 { r().abs() * 3.0 } else { f32::INFINITY };
            let a = intersect_triangle_scalar(&shear, &tri, t_max)
                .map(|h| (h.t.to_bits(), h.b1.to_bits(), h.b2.to_bits()));
            let b = intersect_triangle_soa(&shear, &TriSoa::new(&tri), t_max)
                .map(|h| (h.t.to_bits(), h.b1.to_bits(), h.b2.to_bits()));
            assert_eq!(a, b, "ray {i}");
            hits += a.is_some() as u32;
        }
        assert!(hits > 50_000, "only {hits} hits: the test exercises too few");
    }

    /// A triangle under (0, 0, 1), and rays towards it that cannot hit anything: zero, NaN or
    /// infinite directions, NaN or infinite origins (each makes the test's arithmetic NaN).
    pub(crate) fn degenerate_rays() -> ([Vec3A; 3], [(Vec3A, Vec3A); 5]) {
        let tri = [Vec3A::new(-1.0, -1.0, 0.0), Vec3A::new(1.0, -1.0, 0.0), Vec3A::new(0.0, 1.0, 0.0)];
        let z = Vec3A::Z;
        let rays = [
            (z, Vec3A::ZERO),
            (z, Vec3A::new(0.0, 0.0, f32::NAN)),
            (z, Vec3A::new(0.0, f32::INFINITY, -1.0)),
            (Vec3A::new(f32::NAN, 0.0, 1.0), -z),
            (Vec3A::new(0.0, 0.0, f32::INFINITY), -z),
        ];
        (tri, rays)
    }

    /// Rays that cannot hit anything miss in both forms instead of returning a NaN distance.
    #[test]
    fn degenerate_rays_miss() {
        let (tri, rays) = degenerate_rays();
        for (o, d) in rays {
            let shear = RayShear::new(o, d);
            assert!(intersect_triangle_scalar(&shear, &tri, f32::INFINITY).is_none(), "{o} {d}");
            assert!(intersect_triangle_soa(&shear, &TriSoa::new(&tri), f32::INFINITY).is_none(), "{o} {d}");
        }
    }

    #[test]
    fn shared_edges_are_watertight() {
        // A fan of triangles around a vertex: every ray through the fan hits at least one.
        let c = Vec3A::new(0.3, -0.2, 0.0);
        let n = 7;
        let ring: Vec<Vec3A> = (0..n)
            .map(|k| {
                let a = k as f32 / n as f32 * std::f32::consts::TAU;
                Vec3A::new(a.cos(), a.sin(), 0.1 * (k as f32 - 3.0).sin())
            })
            .collect();
        let tris: Vec<[Vec3A; 3]> = (0..n).map(|k| [c, ring[k], ring[(k + 1) % n]]).collect();
        let mut rng = Pcg32::new(1, 2);
        for i in 0..20_000 {
            // Aim exactly at the centre vertex or at points on the shared edges.
            let k = i % n;
            let s = if i % 3 == 0 { 0.0 } else { rng.next_f32() * 0.9 };
            let target = c + (ring[k] - c) * s;
            let o = Vec3A::new(rng.next_f32() - 0.5, rng.next_f32() - 0.5, 2.0 + rng.next_f32());
            let d = target - o;
            let hits = tris.iter().filter(|t| hit(o, d, t).is_some()).count();
            assert!(hits >= 1, "ray {i} through a shared edge or vertex leaked");
        }
    }
}
