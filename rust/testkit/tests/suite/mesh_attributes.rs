//! Mesh attributes through the pattern graph's `attribute` node: per-vertex values reach the
//! BSDF on flattened (world-space) and shared (instanced) meshes alike, a mesh without the
//! attribute reads 0, and the name picks the attribute ("" is the mesh's default colour).
//!
//! Independent answer: a diffuse plane under a uniform white environment, one bounce, has
//! outgoing radiance equal to its albedo (the furnace identity ∫ ρ/π cos θ dω = ρ), so each
//! quad's pixels must show the colour its vertices carry.

use covray_core::render::{NoProgress, RenderOptions, render};
use covray_core::scene::Scene;
use covray_scene::*;
use covray_testkit::scenes::{camera_scene, instance, quad, scale_translate};

const RES: u32 = 48;
const PAINT: [f32; 3] = [0.8, 0.2, 0.1];
const DEFAULT: [f32; 3] = [0.1, 0.5, 0.9];

fn reading(name: &str, attribute: &str) -> MaterialDesc {
    let mut m = MaterialDesc::diffuse(name, 0.5);
    m.nodes = serde_json::from_value(serde_json::json!([
        {"id": "a", "type": "attribute", "params": {"name": attribute}}
    ]))
    .expect("nodes");
    m.bsdf = BsdfDesc::Diffuse {
        reflectance: ColorInput::Node(graph::LinkDesc { node: "a".into(), output: None }),
    };
    m
}

fn scene() -> SceneDesc {
    let mut d = camera_scene([0.0, 0.0, 8.0], [0.0, 0.0, 0.0], 60.0, RES);
    if let Placement::LookAt { up, .. } = &mut d.camera.placement {
        *up = [0.0, 1.0, 0.0];
    }
    d.integrator.max_depth = 2;
    d.sampler.spp = 64;
    d.world = WorldDesc::Constant { radiance: [1.0; 3] };
    let square = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]];
    let mut painted = quad("painted", square);
    painted.attributes.insert("paint".into(), PAINT.repeat(4));
    painted.attributes.insert(String::new(), DEFAULT.repeat(4));
    d.meshes.push(painted);
    d.meshes.push(quad("bare", square));
    d.materials.push(reading("paint", "paint"));
    d.materials.push(reading("default", ""));
    // The painted quad twice (one shared mesh, two instances), the bare one once (flattened
    // into the world mesh beside nothing else).
    d.instances.push(instance("painted", "paint", scale_translate(1.0, [-2.2, 0.0, 0.0])));
    d.instances.push(instance("painted", "default", scale_translate(1.0, [2.2, 0.0, 0.0])));
    d.instances.push(instance("bare", "paint", scale_translate(1.0, [0.0, 0.0, 0.0])));
    d
}

/// The mean RGB of the 3×3 pixels around the image of world point (x, 0, 0).
fn pixels_at(rgb: &[[f32; 3]], x: f32) -> [f32; 3] {
    let half = 8.0 * (30f32).to_radians().tan();
    let col = ((0.5 + x / (2.0 * half)) * RES as f32) as i64;
    let row = (RES / 2) as i64;
    let mut sum = [0.0f32; 3];
    for dy in -1..=1 {
        for dx in -1..=1 {
            let p = rgb[((row + dy) * RES as i64 + col + dx) as usize];
            for k in 0..3 {
                sum[k] += p[k] / 9.0;
            }
        }
    }
    sum
}

#[test]
fn attributes_reach_the_bsdf_on_shared_and_flattened_meshes() {
    let d = scene();
    let s = Scene::build(&d).expect("scene");
    assert!(s.warnings.iter().all(|w| !w.contains("attribute")), "{:?}", s.warnings);
    let (film, _) =
        render(&s, &RenderOptions { spp: None, threads: 0, seed: Some(3) }, &NoProgress).expect("render");
    let l = film.develop().into_iter().find(|l| l.name == "beauty").expect("beauty");
    let rgb: Vec<[f32; 3]> = l.data.chunks_exact(l.channels.len()).map(|p| [p[0], p[1], p[2]]).collect();
    for (x, want) in [(-2.2, PAINT), (2.2, DEFAULT), (0.0, [0.0; 3])] {
        let got = pixels_at(&rgb, x);
        for k in 0..3 {
            assert!(
                (got[k] - want[k]).abs() < 0.02 * want[k].max(0.5),
                "quad at x = {x}: {got:?}, want {want:?}"
            );
        }
    }
}

#[test]
fn attributes_must_have_three_values_per_vertex() {
    let mut d = scene();
    d.meshes[0].attributes.insert("paint".into(), vec![0.5; 5]);
    let err = Scene::build(&d).err().expect("refused").to_string();
    assert!(err.contains("/meshes/0/attributes/paint") && err.contains("expected 12"), "{err}");
}
