//! How small a mesh must be for testing all its triangles (four per SIMD pack) to beat the
//! BVH: closest-hit and shadow queries on meshes of 2 to 64 triangles, each built both ways
//! (`Blas::build_searching`), on the same rays. Both ways must agree on every answer; the
//! timings (`#[ignore]`d, release only) set the threshold `LINEAR_MAX` in rust/core/src/accel/bvh.rs:
//!
//! ```text
//! cargo test --release -p covray-testkit --test suite accel_timings:: -- --ignored --nocapture
//! ```

use covray_core::accel::Blas;
use covray_core::shape::TriangleMesh;
use covray_math::Vec3A;
use covray_math::rng::Pcg32;

/// A bumpy height field of about `n` triangles over the unit square (a card, a ground patch,
/// a low-poly prop: the meshes this threshold is about).
fn patch(n: usize, rng: &mut Pcg32) -> TriangleMesh {
    let cells = n.div_ceil(2);
    let cols = (cells as f32).sqrt().ceil() as usize;
    let rows = cells.div_ceil(cols);
    let mut m = TriangleMesh::default();
    for j in 0..=rows {
        for i in 0..=cols {
            let z = 0.05 * (rng.next_f32() - 0.5);
            m.p.push(Vec3A::new(i as f32 / cols as f32, j as f32 / rows as f32, z));
        }
    }
    let v = |i: usize, j: usize| (j * (cols + 1) + i) as u32;
    'outer: for j in 0..rows {
        for i in 0..cols {
            for tri in [[v(i, j), v(i + 1, j), v(i + 1, j + 1)], [v(i, j), v(i + 1, j + 1), v(i, j + 1)]] {
                if m.tris.len() == n {
                    break 'outer;
                }
                m.tris.push(tri);
                m.tri_slot.push(0);
            }
        }
    }
    m
}

/// Rays from a shell around the patch towards points near it: most hit, some miss.
fn rays(count: usize, rng: &mut Pcg32) -> Vec<(Vec3A, Vec3A)> {
    let mut r = || rng.next_f32();
    (0..count)
        .map(|_| {
            let o = Vec3A::new(0.5, 0.5, 0.0)
                + Vec3A::new(r() - 0.5, r() - 0.5, r() * 0.5 + 0.2).normalize() * 2.0;
            let target = Vec3A::new(r() * 1.4 - 0.2, r() * 1.4 - 0.2, 0.0);
            (o, (target - o).normalize())
        })
        .collect()
}

#[test]
#[ignore]
fn accel_timings() {
    let mut rng = Pcg32::new(3, 4);
    let rays = rays(200_000, &mut rng);
    println!(
        "{:>9} {:>16} {:>16} {:>14} {:>14}",
        "triangles", "closest packs", "closest BVH", "any packs", "any BVH"
    );
    for n in [2usize, 4, 6, 8, 12, 16, 24, 32, 48, 64] {
        let mesh = patch(n, &mut rng);
        let packs = Blas::build_searching(&mesh, usize::MAX);
        let bvh = Blas::build_searching(&mesh, 0);
        for &(o, d) in &rays[..5_000] {
            // Distances only: on a shared edge the two may pick different neighbours.
            let a = packs.closest(o, d, f32::INFINITY).map(|(_, h)| h.t);
            let b = bvh.closest(o, d, f32::INFINITY).map(|(_, h)| h.t);
            assert_eq!(a, b, "{n} triangles: the two searches disagree");
            assert_eq!(packs.any(o, d, f32::INFINITY), b.is_some());
            assert_eq!(bvh.any(o, d, f32::INFINITY), b.is_some());
        }
        let time = |f: &dyn Fn(Vec3A, Vec3A) -> u32| {
            let mut best = f64::INFINITY;
            for _ in 0..5 {
                let t = std::time::Instant::now();
                let sum: u32 = rays.iter().map(|&(o, d)| f(std::hint::black_box(o), d)).sum();
                std::hint::black_box(sum);
                best = best.min(t.elapsed().as_nanos() as f64 / rays.len() as f64);
            }
            best
        };
        let closest = |b: &Blas| time(&|o, d| b.closest(o, d, f32::INFINITY).map_or(0, |(i, _)| i + 1));
        let any = |b: &Blas| time(&|o, d| b.any(o, d, f32::INFINITY) as u32);
        println!(
            "{n:>9} {:>13.1} ns {:>13.1} ns {:>11.1} ns {:>11.1} ns",
            closest(&packs),
            closest(&bvh),
            any(&packs),
            any(&bvh)
        );
    }
}
