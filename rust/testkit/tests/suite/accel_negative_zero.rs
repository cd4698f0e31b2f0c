//! Rays whose direction has −0.0 components hit what the same rays with +0.0 hit, through the
//! flattened world BVH and through instances (a sun straight overhead, an unrotated
//! orthographic camera and mirror bounces off axis-aligned planes all make such directions).

use covray_core::geometry::Ray;
use covray_core::scene::Scene;
use covray_math::Vec3A;
use covray_scene::*;
use covray_testkit::scenes::*;

fn scene(instanced: bool) -> Scene {
    let mut d = camera_scene([0.0, -3.0, 1.0], [0.0, 0.0, 0.0], 40.0, 8);
    d.meshes.push(quad("floor", [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]]));
    d.materials.push(diffuse("white", 0.5));
    d.instances.push(instance("floor", "white", identity16()));
    if instanced {
        // Placed twice: a shared mesh under the top-level BVH.
        d.instances.push(instance("floor", "white", scale_translate(1.0, [0.0, 0.0, -2.0])));
    }
    d.lights.push(LightDesc::Point {
        position: [0.0, 0.0, 2.0],
        intensity: [1.0; 3],
        radius: 0.0,
        soft_falloff: false,
    });
    Scene::build(&d).unwrap()
}

#[test]
fn negative_zero_directions_hit_and_are_blocked() {
    for instanced in [false, true] {
        let s = scene(instanced);
        for d in [
            Vec3A::new(0.0, -0.0, -1.0),
            Vec3A::new(-0.0, 0.0, -1.0),
            Vec3A::new(-0.0, -0.0, -1.0),
            Vec3A::new(0.0, 0.0, -1.0),
        ] {
            let ray = Ray { o: Vec3A::new(0.1, 0.2, 1.0), d, t_max: f32::INFINITY };
            let hit = s.intersect(&ray);
            assert!(hit.is_some_and(|h| (h.p.z).abs() < 1e-5), "instanced {instanced}, d {d:?}: {hit:?}");
            assert!(s.occluded(&Ray { t_max: 2.0, ..ray }), "instanced {instanced}, d {d:?} not blocked");
        }
    }
}
