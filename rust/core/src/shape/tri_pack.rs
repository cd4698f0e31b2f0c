//! The watertight ray-triangle test of [`super::triangle`] on four triangles at once, one per
//! SIMD lane.
//!
//! Small BLASes (an instanced mesh of a few triangles, a leaf or a card, or a whole scene that
//! small) are searched without a BVH: every triangle is tested. One triangle per call decides a
//! miss in a few instructions but through data-dependent branches, one per triangle; four per
//! call run the test in the lanes and take a few branches per pack. Every lane performs the
//! IEEE operations of [`intersect_triangle_scalar`](super::triangle::intersect_triangle_scalar)
//! in its order, so hits, distances and barycentrics are bit-identical to it for finite rays
//! (tested); rays that give NaN (zero or non-finite directions) miss in both.

use super::triangle::{RayShear, TriHit};
use covray_math::float::gamma;
use covray_math::{Vec3A, Vec4};

/// Up to four triangles stored by corner and axis, lane j holding triangle j. Unused lanes hold
/// NaN corners, which every comparison of the test rejects.
#[derive(Clone, Copy, Debug)]
pub struct TriPack4 {
    /// `c[k][a]`: axis a of corner k.
    c: [[Vec4; 3]; 3],
}

impl TriPack4 {
    /// Packs `tris` (one to four triangles, corners p0, p1, p2).
    fn new(tris: &[[Vec3A; 3]]) -> TriPack4 {
        debug_assert!(!tris.is_empty() && tris.len() <= 4, "a pack holds one to four triangles");
        let mut c = [[[f32::NAN; 4]; 3]; 3];
        for (lane, tri) in tris.iter().enumerate() {
            for (k, p) in tri.iter().enumerate() {
                c[k][0][lane] = p.x;
                c[k][1][lane] = p.y;
                c[k][2][lane] = p.z;
            }
        }
        TriPack4 { c: c.map(|corner| corner.map(Vec4::from_array)) }
    }

    /// Packs a triangle list four at a time (the last pack padded).
    pub fn pack_all(tris: &[[Vec3A; 3]]) -> Vec<TriPack4> {
        tris.chunks(4).map(TriPack4::new).collect()
    }
}

/// Lanes of `pack` that `r` hits within (0, t_max): (lane bit mask, t, b1, b2 per lane).
#[inline(always)]
fn lanes(r: &RayShear, pack: &TriPack4, t_max: f32) -> (u32, Vec4, Vec4, Vec4) {
    let [ax, ay, az] = r.axes();
    let (o, s) = r.origin_and_shear();
    let (ox, oy, oz) = (Vec4::splat(o.x), Vec4::splat(o.y), Vec4::splat(o.z));
    let (sx, sy, sz) = (Vec4::splat(s.x), Vec4::splat(s.y), Vec4::splat(s.z));
    // Corner k in the sheared space, as RayShear::transform computes it.
    let corner = |k: usize| {
        let c = &pack.c[k];
        let qz = c[az] - oz;
        ((c[ax] - ox) + sx * qz, (c[ay] - oy) + sy * qz, qz)
    };
    let (x0, y0, q0) = corner(0);
    let (x1, y1, q1) = corner(1);
    let (x2, y2, q2) = corner(2);
    let mut e0 = x1 * y2 - y1 * x2;
    let mut e1 = x2 * y0 - y2 * x0;
    let mut e2 = x0 * y1 - y0 * x1;
    let zero = Vec4::ZERO;
    let any_zero = e0.cmpeq(zero) | e1.cmpeq(zero) | e2.cmpeq(zero);
    if any_zero.any() {
        recompute_edges_f64(any_zero.bitmask(), [x0, x1, x2], [y0, y1, y2], [&mut e0, &mut e1, &mut e2]);
    }
    // Inside: no two edge functions of opposite sign. NaN lanes are neither all ≥ 0 nor all
    // ≤ 0, so padding is rejected here.
    let all_ge = e0.cmpge(zero) & e1.cmpge(zero) & e2.cmpge(zero);
    let all_le = e0.cmple(zero) & e1.cmple(zero) & e2.cmple(zero);
    let mut ok = all_ge | all_le;
    if !ok.any() {
        return (0, zero, zero, zero);
    }
    let det = e0 + e1 + e2;
    ok &= det.cmpne(zero);
    let (z0, z1, z2) = (q0 * sz, q1 * sz, q2 * sz);
    let t_scaled = e0 * z0 + e1 * z1 + e2 * z2;
    let lim = Vec4::splat(t_max) * det;
    let neg = det.cmplt(zero) & t_scaled.cmplt(zero) & t_scaled.cmpge(lim);
    let pos = det.cmpgt(zero) & t_scaled.cmpgt(zero) & t_scaled.cmple(lim);
    ok &= neg | pos;
    if !ok.any() {
        return (0, zero, zero, zero);
    }
    let inv_det = Vec4::ONE / det;
    let t = t_scaled * inv_det;
    // pbrt-v4 §6.8.4's conservative bound on t, lane by lane.
    let max3 = |a: Vec4, b: Vec4, c: Vec4| a.abs().max(b.abs()).max(c.abs());
    let max_zt = max3(z0, z1, z2);
    let max_xt = max3(x0, x1, x2);
    let max_yt = max3(y0, y1, y2);
    let g = |n: i32| Vec4::splat(gamma(n));
    let delta_z = g(3) * max_zt;
    let delta_x = g(5) * (max_xt + max_zt);
    let delta_y = g(5) * (max_yt + max_zt);
    let delta_e = Vec4::splat(2.0) * (g(2) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
    let max_e = max3(e0, e1, e2);
    let delta_t =
        Vec4::splat(3.0) * (g(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * inv_det.abs();
    ok &= t.cmpgt(delta_t);
    (ok.bitmask(), t, e1 * inv_det, e2 * inv_det)
}

/// Lanes with an exactly zero edge function get all three recomputed in f64, as the scalar
/// test does, so rays through shared edges and vertices are decided consistently.
#[cold]
#[inline(never)]
fn recompute_edges_f64(mask: u32, x: [Vec4; 3], y: [Vec4; 3], e: [&mut Vec4; 3]) {
    let c = |ax: f32, ay: f32, bx: f32, by: f32| (ax as f64 * by as f64 - ay as f64 * bx as f64) as f32;
    let [e0, e1, e2] = e;
    let (mut a0, mut a1, mut a2) = (e0.to_array(), e1.to_array(), e2.to_array());
    for lane in 0..4 {
        if mask & (1 << lane) == 0 {
            continue;
        }
        let (px, py) = (x.map(|v| v[lane]), y.map(|v| v[lane]));
        a0[lane] = c(px[1], py[1], px[2], py[2]);
        a1[lane] = c(px[2], py[2], px[0], py[0]);
        a2[lane] = c(px[0], py[0], px[1], py[1]);
    }
    (*e0, *e1, *e2) = (Vec4::from_array(a0), Vec4::from_array(a1), Vec4::from_array(a2));
}

/// The closest of `pack`'s triangles that `r` hits within (0, t_max): (lane, hit). Among equal
/// distances the lowest lane wins.
#[inline]
pub fn intersect_triangles4(r: &RayShear, pack: &TriPack4, t_max: f32) -> Option<(usize, TriHit)> {
    let (mask, t, b1, b2) = lanes(r, pack, t_max);
    if mask == 0 {
        return None;
    }
    let lane = if mask.is_power_of_two() {
        mask.trailing_zeros() as usize
    } else {
        let ts = t.to_array();
        (0..4)
            .filter(|&j| mask & (1 << j) != 0)
            .fold(4, |best, j| if best == 4 || ts[j] < ts[best] { j } else { best })
    };
    Some((lane, TriHit { t: t[lane], b1: b1[lane], b2: b2[lane] }))
}

/// True when `r` hits any of `pack`'s triangles within (0, t_max).
#[inline]
pub fn occludes4(r: &RayShear, pack: &TriPack4, t_max: f32) -> bool {
    lanes(r, pack, t_max).0 != 0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::triangle::intersect_triangle_scalar;
    use covray_math::rng::Pcg32;

    /// Packs of one to four triangles decide, lane by lane, exactly as the scalar test, with
    /// bit-identical t and barycentrics, including rays aimed at vertices and edges (the f64
    /// recomputation), finite t_max, and padded lanes that must never hit.
    #[test]
    fn packs_are_bit_identical_to_the_scalar_test() {
        let mut rng = Pcg32::new(11, 12);
        let mut r = || rng.next_f32() * 2.0 - 1.0;
        let (mut hits, mut multi) = (0, 0);
        for i in 0..100_000 {
            let n = 1 + i % 4;
            let tris: Vec<[Vec3A; 3]> = (0..n)
                .map(|_| [Vec3A::new(r(), r(), r()), Vec3A::new(r(), r(), r()), Vec3A::new(r(), r(), r())])
                .collect();
            let aim = &tris[i % n];
            let o = Vec3A::new(r(), r(), r()) * 3.0;
            let target = match i % 5 {
                0 => aim[i % 3],
                1 => aim[0] + (aim[1] - aim[0]) * r().abs(),
                _ => aim[0] + (aim[1] - aim[0]) * r().abs() * 0.5 + (aim[2] - aim[0]) * r().abs() * 0.5,
            };
            let d = if i % 7 == 0 { Vec3A::new(r(), r(), r()) } else { target - o };
            let shear = RayShear::new(o, d);
            let t_max = if i % 6 == 0 { r().abs() * 3.0 } else { f32::INFINITY };
            let bits = |h: TriHit| (h.t.to_bits(), h.b1.to_bits(), h.b2.to_bits());
            let scalar: Vec<Option<TriHit>> =
                tris.iter().map(|t| intersect_triangle_scalar(&shear, t, t_max)).collect();
            let pack = TriPack4::new(&tris);
            let (mask, t, b1, b2) = lanes(&shear, &pack, t_max);
            for lane in 0..4 {
                let got =
                    (mask & (1 << lane) != 0).then(|| TriHit { t: t[lane], b1: b1[lane], b2: b2[lane] });
                let want = scalar.get(lane).copied().flatten();
                assert_eq!(got.map(bits), want.map(bits), "ray {i}, lane {lane} of {n}");
            }
            let closest = scalar.iter().enumerate().filter_map(|(j, h)| h.map(|h| (j, h))).fold(
                None::<(usize, TriHit)>,
                |b, (j, h)| match b {
                    Some((_, bh)) if bh.t <= h.t => b,
                    _ => Some((j, h)),
                },
            );
            let got = intersect_triangles4(&shear, &pack, t_max);
            assert_eq!(got.map(|(j, h)| (j, bits(h))), closest.map(|(j, h)| (j, bits(h))), "ray {i}");
            assert_eq!(occludes4(&shear, &pack, t_max), closest.is_some(), "ray {i}");
            hits += closest.is_some() as u32;
            multi += (mask.count_ones() > 1) as u32;
        }
        assert!(hits > 30_000 && multi > 1_000, "{hits} hits, {multi} multi-lane: too few exercised");
    }

    /// Rays that give NaN in the test (zero or non-finite directions, NaN origins) hit no lane.
    #[test]
    fn degenerate_rays_miss() {
        let (tri, rays) = crate::shape::triangle::tests::degenerate_rays();
        let pack = TriPack4::new(&[tri, tri]);
        for (o, d) in rays {
            let shear = RayShear::new(o, d);
            assert!(intersect_triangles4(&shear, &pack, f32::INFINITY).is_none(), "{o} {d}");
            assert!(!occludes4(&shear, &pack, f32::INFINITY), "{o} {d}");
        }
    }
}
