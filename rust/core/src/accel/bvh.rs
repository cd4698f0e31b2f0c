//! A two-level BVH over obvhs compressed wide BVHs (CWBVH; Ylitie, Karras, Laine, "Efficient
//! Incoherent Ray Traversal on GPUs Through Compressed Wide BVHs", HPG 2017), built with PLOC.
//!
//! obvhs has no instancing of its own, and leaves the primitive test to the caller. Here:
//! - every mesh placed once is flattened into one world-space BLAS ("world geometry");
//! - a mesh placed several times keeps one object-space BLAS, shared by its instances, and a
//!   TLAS over the instances' world bounds transforms rays into object space;
//! - the triangle test is covray's own watertight one ([`intersect_triangle`](crate::shape::intersect_triangle), in its SIMD form);
//!   a BLAS of at most [`LINEAR_MAX`] triangles skips the BVH and tests them all, four at a time
//!   ([`intersect_triangles4`]);
//! - shadow rays use obvhs' early-out miss traversal.
//!
//! No obvhs type leaves this module.

use crate::geometry::Ray;
#[cfg(test)]
use crate::shape::intersect_triangle;
use crate::shape::{
    RayShear, TriHit, TriPack4, TriSoa, TriangleMesh, intersect_triangle_soa, intersect_triangles4, occludes4,
};
use covray_math::{Mat4, Vec3A};
use obvhs::BvhBuildParams;
use obvhs::aabb::Aabb;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::builder::{build_cwbvh, build_cwbvh_from_tris};
use obvhs::triangle::Triangle;
use std::time::Duration;

/// `PrimHit::geom` of a hit on the flattened world geometry.
pub const WORLD_GEOM: u32 = u32::MAX;

/// obvhs' node test starts every interval at t = 1e-4 (`cwbvh::node::EPSILON`), which would
/// cull geometry closer than 1e-4 × |d| to a ray's origin: a visible leak in a scene modelled
/// at millimetre scale. Traversal therefore runs on a copy of the ray whose origin is moved
/// back by this many t units, so the culled interval lies behind the true origin; triangle
/// tests use the true ray, and distances handed to obvhs are shifted by the same amount.
const NODE_T_MIN: f32 = 1e-4;

/// A BLAS of at most this many triangles is searched by testing every triangle, four at a
/// time ([`TriPack4`]): for small meshes obvhs' traversal (ray setup, node decoding, the
/// stack) costs more than the triangle tests it would save. Measured on bumpy patches, one
/// thread (`accel_timings`, rust/testkit/tests/suite/accel_timings.rs, two runs), closest-hit /
/// shadow query: 8 triangles 37 / 37–40 ns by packs against 64 / 60–61 ns through the BVH,
/// 32 triangles 65–82 / 60–73 against 77–95 / 71–90 ns; at 48 about even, at 64 the BVH wins.
const LINEAR_MAX: usize = 32;

/// The closest hit found by [`Accel::intersect`].
#[derive(Clone, Copy, Debug)]
pub struct PrimHit {
    /// [`WORLD_GEOM`], or the index of the instance hit.
    pub geom: u32,
    /// Triangle index within its mesh.
    pub tri: u32,
    /// Distance and barycentrics.
    pub hit: TriHit,
}

/// A bottom-level BVH over one mesh's triangles.
pub struct Blas {
    bvh: CwBvh,
    /// Triangle corners in BVH leaf order, so the traversal reads them sequentially (empty
    /// for a small BLAS, which keeps `packs` instead).
    tris: Vec<TriSoa>,
    /// Leaf slot → triangle index in the mesh.
    prims: Vec<u32>,
    /// A small BLAS's triangles in leaf order, four per pack (empty when the BVH is searched).
    packs: Vec<TriPack4>,
}

impl Blas {
    /// Builds over every triangle of `mesh` (positions in the mesh's own space).
    pub fn build(mesh: &TriangleMesh) -> Blas {
        Blas::build_searching(mesh, LINEAR_MAX)
    }

    /// [`Blas::build`], with meshes of at most `linear_max` triangles searched by testing them
    /// all (packs of four) instead of through the BVH: the threshold's timing
    /// (`accel_timings` in rust/testkit/tests/suite/accel_timings.rs) builds both sides of it.
    pub fn build_searching(mesh: &TriangleMesh, linear_max: usize) -> Blas {
        let obvhs_tris: Vec<Triangle> = mesh
            .tris
            .iter()
            .map(|&[a, b, c]| Triangle {
                v0: mesh.p[a as usize],
                v1: mesh.p[b as usize],
                v2: mesh.p[c as usize],
            })
            .collect();
        let bvh =
            build_cwbvh_from_tris(&obvhs_tris, BvhBuildParams::medium_build(), &mut Duration::default());
        let prims = bvh.primitive_indices.clone();
        let corners: Vec<[Vec3A; 3]> = prims
            .iter()
            .map(|&i| {
                let t = &obvhs_tris[i as usize];
                [t.v0, t.v1, t.v2]
            })
            .collect();
        // One layout per BLAS: packs for a small one, per-triangle SoA for the BVH's leaves.
        let (tris, packs) = if corners.len() <= linear_max {
            (Vec::new(), TriPack4::pack_all(&corners))
        } else {
            (corners.iter().map(TriSoa::new).collect(), Vec::new())
        };
        Blas { bvh, tris, prims, packs }
    }

    /// Bounds of the mesh.
    pub fn bounds(&self) -> (Vec3A, Vec3A) {
        (self.bvh.total_aabb.min, self.bvh.total_aabb.max)
    }

    /// The closest triangle hit by o + t d in (0, t_max): (triangle index in the mesh, hit).
    #[inline]
    pub fn closest(&self, o: Vec3A, d: Vec3A, t_max: f32) -> Option<(u32, TriHit)> {
        let shear = RayShear::new(o, d);
        let mut best: Option<(u32, TriHit)> = None;
        let mut best_t = t_max;
        if !self.packs.is_empty() {
            for (k, pack) in self.packs.iter().enumerate() {
                if let Some((lane, h)) = intersect_triangles4(&shear, pack, best_t) {
                    best = Some((self.prims[4 * k + lane], h));
                    best_t = h.t;
                }
            }
            return best;
        }
        let mut hit = obvhs::ray::RayHit::none();
        self.bvh.ray_traverse(traversal_ray(o, d, t_max), &mut hit, |_, slot| {
            match intersect_triangle_soa(&shear, &self.tris[slot], best_t) {
                Some(h) => {
                    best = Some((self.prims[slot], h));
                    best_t = h.t;
                    h.t + NODE_T_MIN
                }
                None => f32::INFINITY,
            }
        });
        best
    }

    /// True when o + t d hits any triangle in (0, t_max).
    #[inline]
    pub fn any(&self, o: Vec3A, d: Vec3A, t_max: f32) -> bool {
        let shear = RayShear::new(o, d);
        if !self.packs.is_empty() {
            return self.packs.iter().any(|pack| occludes4(&shear, pack, t_max));
        }
        !self.bvh.ray_traverse_miss(traversal_ray(o, d, t_max), |_, slot| {
            intersect_triangle_soa(&shear, &self.tris[slot], t_max)
                .map_or(f32::INFINITY, |h| h.t + NODE_T_MIN)
        })
    }
}

/// The ray obvhs traverses: the true ray moved back by [`NODE_T_MIN`] (see there). Negative
/// zeros in the direction are made positive (`+ 0.0`): a direction with a −0.0 component
/// missed every node while the same ray with +0.0 hit (measured; an axis-aligned sun cast no
/// shadow, an unrotated orthographic camera saw nothing). `accel_negative_zero` tests it.
#[inline(always)]
fn traversal_ray(o: Vec3A, d: Vec3A, t_max: f32) -> obvhs::ray::Ray {
    let d = d + Vec3A::ZERO;
    obvhs::ray::Ray::new(o - d * NODE_T_MIN, d, 0.0, t_max + NODE_T_MIN)
}

/// One placement of a shared mesh.
pub struct AccelInstance {
    /// Index into [`Accel::blases`] (and the scene's shared-mesh table).
    pub blas: u32,
    /// World from object.
    pub world_from_object: Mat4,
    /// Object from world.
    pub object_from_world: Mat4,
}

/// The scene's ray-query structure.
pub struct Accel {
    world: Option<Blas>,
    /// BLASes of meshes shared by several instances.
    pub blases: Vec<Blas>,
    /// Instances of shared meshes.
    pub instances: Vec<AccelInstance>,
    tlas: Option<CwBvh>,
    bounds: (Vec3A, Vec3A),
}

impl Accel {
    /// Builds from the flattened world mesh (if it has triangles) and instanced BLASes.
    pub fn build(world: &TriangleMesh, blases: Vec<Blas>, instances: Vec<AccelInstance>) -> Accel {
        let world = (!world.tris.is_empty()).then(|| Blas::build(world));
        let mut lo = Vec3A::splat(f32::INFINITY);
        let mut hi = Vec3A::splat(f32::NEG_INFINITY);
        if let Some(w) = &world {
            let (a, b) = w.bounds();
            lo = lo.min(a);
            hi = hi.max(b);
        }
        let inst_aabbs: Vec<Aabb> = instances
            .iter()
            .map(|inst| {
                let (a, b) = blases[inst.blas as usize].bounds();
                let mut bb = Aabb::empty();
                for k in 0..8 {
                    let c = Vec3A::new(
                        if k & 1 == 0 { a.x } else { b.x },
                        if k & 2 == 0 { a.y } else { b.y },
                        if k & 4 == 0 { a.z } else { b.z },
                    );
                    bb.extend(inst.world_from_object.transform_point3a(c));
                }
                bb
            })
            .collect();
        for bb in &inst_aabbs {
            lo = lo.min(bb.min);
            hi = hi.max(bb.max);
        }
        let tlas = (!inst_aabbs.is_empty())
            .then(|| build_cwbvh(&inst_aabbs, BvhBuildParams::medium_build(), &mut Duration::default()));
        if lo.x > hi.x {
            lo = Vec3A::ZERO;
            hi = Vec3A::ZERO;
        }
        Accel { world, blases, instances, tlas, bounds: (lo, hi) }
    }

    /// World-space bounds of all geometry (a zero box for an empty scene).
    pub fn bounds(&self) -> (Vec3A, Vec3A) {
        self.bounds
    }

    /// The closest hit along `ray` within `(0, ray.t_max)`.
    pub fn intersect(&self, ray: &Ray) -> Option<PrimHit> {
        let mut t_max = ray.t_max;
        let mut best = None;
        if let Some(w) = &self.world
            && let Some((tri, h)) = w.closest(ray.o, ray.d, t_max)
        {
            t_max = h.t;
            best = Some(PrimHit { geom: WORLD_GEOM, tri, hit: h });
        }
        if let Some(tlas) = &self.tlas {
            let mut hit = obvhs::ray::RayHit::none();
            tlas.ray_traverse(traversal_ray(ray.o, ray.d, t_max), &mut hit, |_, slot| {
                let i = tlas.primitive_indices[slot];
                let inst = &self.instances[i as usize];
                let o = inst.object_from_world.transform_point3a(ray.o);
                let d = inst.object_from_world.transform_vector3a(ray.d);
                match self.blases[inst.blas as usize].closest(o, d, t_max) {
                    Some((tri, h)) => {
                        best = Some(PrimHit { geom: i, tri, hit: h });
                        t_max = h.t;
                        h.t + NODE_T_MIN
                    }
                    None => f32::INFINITY,
                }
            });
        }
        best
    }

    /// True when anything blocks `ray` within `(0, ray.t_max)`.
    pub fn occluded(&self, ray: &Ray) -> bool {
        if let Some(w) = &self.world
            && w.any(ray.o, ray.d, ray.t_max)
        {
            return true;
        }
        if let Some(tlas) = &self.tlas {
            return !tlas.ray_traverse_miss(traversal_ray(ray.o, ray.d, ray.t_max), |_, slot| {
                let inst = &self.instances[tlas.primitive_indices[slot] as usize];
                let o = inst.object_from_world.transform_point3a(ray.o);
                let d = inst.object_from_world.transform_vector3a(ray.d);
                if self.blases[inst.blas as usize].any(o, d, ray.t_max) { 0.0 } else { f32::INFINITY }
            });
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri_mesh(z: f32, half: f32) -> TriangleMesh {
        TriangleMesh {
            p: vec![Vec3A::new(-half, -half, z), Vec3A::new(half, -half, z), Vec3A::new(0.0, half, z)],
            tris: vec![[0, 1, 2]],
            tri_slot: vec![0],
            attrs: Vec::new(),
            ..TriangleMesh::default()
        }
    }

    /// Geometry closer to a ray origin than obvhs' internal node epsilon is still found, for
    /// closest-hit and shadow queries, flattened and instanced.
    #[test]
    fn hits_very_close_to_the_origin_are_found() {
        for z in [1.0f32, 1e-3, 5e-5, 1e-6, 1e-9] {
            let world = tri_mesh(z, 10.0 * z);
            let accel = Accel::build(&world, vec![], vec![]);
            let ray = Ray::new(Vec3A::ZERO, Vec3A::Z);
            let h = accel.intersect(&ray).unwrap_or_else(|| panic!("missed the triangle at {z}"));
            assert!((h.hit.t - z).abs() < 1e-3 * z);
            assert!(accel.occluded(&Ray { t_max: 2.0 * z, ..ray }));
            assert!(!accel.occluded(&Ray { t_max: 0.5 * z, ..ray }), "blocked before the triangle at {z}");
            // The same through the CWBVH, which a mesh this small would skip.
            let bvh = Blas::build_searching(&world, 0);
            let h = bvh.closest(ray.o, ray.d, f32::INFINITY).unwrap_or_else(|| panic!("BVH missed at {z}"));
            assert!((h.1.t - z).abs() < 1e-3 * z);
            assert!(bvh.any(ray.o, ray.d, 2.0 * z) && !bvh.any(ray.o, ray.d, 0.5 * z), "BVH shadow at {z}");
            let shared = Blas::build(&tri_mesh(z, 10.0 * z));
            let inst = AccelInstance {
                blas: 0,
                world_from_object: Mat4::IDENTITY,
                object_from_world: Mat4::IDENTITY,
            };
            let accel = Accel::build(&TriangleMesh::default(), vec![shared], vec![inst]);
            assert!(accel.intersect(&ray).is_some(), "instanced: missed at {z}");
            assert!(accel.occluded(&Ray { t_max: 2.0 * z, ..ray }), "instanced shadow: missed at {z}");
        }
    }

    /// The BVH finds exactly the hits a brute-force loop over the triangles finds.
    #[test]
    fn bvh_agrees_with_brute_force() {
        let mut rng = covray_math::rng::Pcg32::new(5, 6);
        let mut r = || rng.next_f32() * 2.0 - 1.0;
        for n in [1usize, 3, 9, 40, 300] {
            let mut mesh = TriangleMesh::default();
            for k in 0..n {
                let c = Vec3A::new(r(), r(), r()) * 3.0;
                let base = mesh.p.len() as u32;
                mesh.p.extend([c, c + Vec3A::new(r(), r(), r()), c + Vec3A::new(r(), r(), r())]);
                mesh.tris.push([base, base + 1, base + 2]);
                mesh.tri_slot.push(k as u32);
            }
            let blas = Blas::build(&mesh);
            for _ in 0..2000 {
                let o = Vec3A::new(r(), r(), r()) * 6.0;
                let d = Vec3A::new(r(), r(), r()).normalize_or(Vec3A::X);
                let shear = RayShear::new(o, d);
                let mut want: Option<(u32, f32)> = None;
                for (i, t) in mesh.tris.iter().enumerate() {
                    let tri = t.map(|v| mesh.p[v as usize]);
                    if let Some(h) = intersect_triangle(&shear, &tri, want.map_or(f32::INFINITY, |w| w.1)) {
                        want = Some((i as u32, h.t));
                    }
                }
                let got = blas.closest(o, d, f32::INFINITY).map(|(i, h)| (i, h.t));
                assert_eq!(got, want, "{n} triangles");
                assert_eq!(blas.any(o, d, f32::INFINITY), want.is_some(), "{n} triangles");
            }
        }
    }

    /// Directions with −0.0 components hit through the CWBVH itself, which small meshes skip
    /// (`accel_negative_zero` covers whole scenes).
    #[test]
    fn negative_zero_directions_traverse_the_bvh() {
        let bvh = Blas::build_searching(&tri_mesh(0.0, 1.0), 0);
        let o = Vec3A::new(0.0, 0.0, 1.0);
        for d in [Vec3A::new(0.0, -0.0, -1.0), Vec3A::new(-0.0, 0.0, -1.0), Vec3A::new(-0.0, -0.0, -1.0)] {
            assert!(bvh.closest(o, d, f32::INFINITY).is_some(), "missed along {d:?}");
            assert!(bvh.any(o, d, f32::INFINITY), "shadow missed along {d:?}");
        }
    }

    /// The closest of several hits wins, across world geometry and instances.
    #[test]
    fn closest_hit_across_levels() {
        let world = tri_mesh(3.0, 5.0);
        let shared = Blas::build(&tri_mesh(0.0, 5.0));
        let m = Mat4::from_translation(covray_math::Vec3::new(0.0, 0.0, 2.0));
        let inst = AccelInstance { blas: 0, world_from_object: m, object_from_world: m.inverse() };
        let accel = Accel::build(&world, vec![shared], vec![inst]);
        let h = accel.intersect(&Ray::new(Vec3A::ZERO, Vec3A::Z)).unwrap();
        assert_eq!(h.geom, 0);
        assert!((h.hit.t - 2.0).abs() < 1e-5);
        let h = accel.intersect(&Ray::new(Vec3A::new(0.0, 0.0, 2.5), Vec3A::Z)).unwrap();
        assert_eq!(h.geom, WORLD_GEOM);
    }
}
