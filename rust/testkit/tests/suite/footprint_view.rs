//! The footprint debug view (`covray-cli --footprints`): the projection of predicted
//! ellipses into the image is checked against what they must be. At the first hit the
//! footprint is the pixel filter mapped onto the surface, so projected back into the image it
//! is the pixel Gaussian: a circle of 2σ = 1 px (one stratum) around the probe pixel, whatever
//! the surface's tilt. After a mirror, the second vertex's ellipse lies on the receiving wall.

use covray_core::debug_view::{ellipse_outline, probe};
use covray_core::scene::Scene;
use covray_math::Vec2;
use covray_scene::{BsdfDesc, ColorInput, ConductorFresnel, FloatInput};
use covray_testkit::scenes::{camera_scene, diffuse, instance, quad, scale_translate};

fn scene(mirror: bool) -> Scene {
    let mut d = camera_scene([0.0, -4.0, 2.0], [0.0, 0.0, 0.0], 40.0, 128);
    d.meshes.push(quad("floor", [[-5.0, -5.0, 0.0], [5.0, -5.0, 0.0], [5.0, 5.0, 0.0], [-5.0, 5.0, 0.0]]));
    d.meshes.push(quad("wall", [[-5.0, 3.0, 0.0], [5.0, 3.0, 0.0], [5.0, 3.0, 5.0], [-5.0, 3.0, 5.0]]));
    let mut floor = diffuse("floor", 0.5);
    if mirror {
        floor.bsdf = BsdfDesc::Conductor {
            roughness: FloatInput::Value(0.2),
            anisotropy: 0.0,
            fresnel: ConductorFresnel::Schlick(ColorInput::Grey(1.0)),
            multiscatter: false,
        };
    }
    d.materials.push(floor);
    d.materials.push(diffuse("wall", 0.5));
    d.instances.push(instance("floor", "floor", scale_translate(1.0, [0.0; 3])));
    d.instances.push(instance("wall", "wall", scale_translate(1.0, [0.0; 3])));
    Scene::build(&d).expect("scene")
}

#[test]
fn first_hit_ellipses_project_to_the_pixel_filter() {
    let s = scene(false);
    for (raster, spp) in
        [(Vec2::new(64.0, 100.0), 1u32), (Vec2::new(20.5, 120.5), 1), (Vec2::new(90.0, 80.0), 16)]
    {
        let path = probe(&s, raster, spp, 1);
        assert_eq!(path.len(), 1);
        let want = 1.0 / (spp as f32).sqrt();
        for q in ellipse_outline(&s, &path[0], 32) {
            let r = q.distance(raster);
            assert!(
                (r / want - 1.0).abs() < 0.02,
                "probe {raster:?} spp {spp}: outline at {r} px, want {want}"
            );
        }
    }
}

#[test]
fn after_a_glossy_floor_the_second_ellipse_lies_on_the_wall_and_is_wider() {
    let s = scene(true);
    let path = probe(&s, Vec2::new(64.0, 110.0), 1, 4);
    assert_eq!(path.len(), 2, "floor then wall");
    assert!((path[1].p.y - 3.0).abs() < 1e-3, "second vertex on the wall: {:?}", path[1].p);
    let (a0, _, _) = path[0].fp.eigen();
    let (a1, b1, _) = path[1].fp.eigen();
    assert!(b1 > a0 * 4.0, "the rough reflection widens the filter: {a0} then {a1}, {b1}");
}
