//! The image test of pattern-graph prefiltering: a plane at a grazing angle whose albedo is a
//! Color Ramp of fBm noise on world positions, lit by a sun. At 4 spp, prefiltered (the noise
//! band-limited to the footprint, the ramp convolved with the noise's filtered Gaussian)
//! against point evaluation, both against the converged pixel integral.
//!
//! The reference is independent of the prefiltering: the same scene with filtering off (each
//! sample evaluates the graph at its point, as Cycles does) at 2048 spp, i.e. the box-filtered
//! pixel integral estimated by brute-force supersampling. A delta sun on a flat diffuse plane
//! makes the lighting exact, so the error is the pattern's aliasing alone. Prefiltering
//! converges to a slightly different image (its bias is part of the measured RMSE); what it
//! must do is trade the aliasing for much less error at low sample counts.
//!
//! Measured (release build, 3 seeds): RMSE ratio point / prefiltered 1.71 for `pt` (ray
//! differentials); the test requires 1.5. Towards the horizon prefiltering cuts the error 3x
//! (0.131 to 0.044 in the farthest rows); near the camera, where the noise is resolved, the
//! footprint's blur of the steep ramp costs a little (0.016 to 0.024 in the nearest rows).

use covray_core::scene::Scene;
use covray_scene::*;
use covray_testkit::images::{beauty_red, rmse};
use covray_testkit::scenes::{camera_scene, instance, quad, scale_translate};

const RES: u32 = 48;

fn scene(filter: bool, kind: IntegratorKind, spp: u32) -> SceneDesc {
    let nodes = serde_json::json!([
        {"id": "tc", "type": "texture_coordinate"},
        {"id": "n", "type": "noise", "inputs": {"vector": {"node": "tc", "output": "position"}, "scale": 3.0, "detail": 3.0}},
        {"id": "ramp", "type": "color_ramp", "inputs": {"fac": {"node": "n"}},
         "params": {"stops": [[0.42, 0.05, 0.05, 0.05, 1], [0.58, 0.9, 0.8, 0.6, 1]]}}
    ]);
    graph_scene(nodes, "ramp", filter, kind, spp)
}

/// The plane of [`scene`] with its albedo the output `out` (colour) of `nodes`.
fn graph_scene(
    nodes: serde_json::Value,
    out: &str,
    filter: bool,
    kind: IntegratorKind,
    spp: u32,
) -> SceneDesc {
    let mut d = camera_scene([0.0, -6.0, 0.6], [0.0, 10.0, 0.0], 20.0, RES);
    d.integrator.kind = kind;
    d.integrator.max_depth = 2;
    d.integrator.filter_textures = filter;
    d.sampler.spp = spp;
    d.film.filter = FilterDesc::Box { radius: 0.5 };
    d.meshes.push(quad(
        "plane",
        [[-20.0, -20.0, 0.0], [20.0, -20.0, 0.0], [20.0, 20.0, 0.0], [-20.0, 20.0, 0.0]],
    ));
    let mut m = covray_testkit::scenes::diffuse("noise", 0.5);
    m.nodes = serde_json::from_value(nodes).expect("nodes");
    m.bsdf = BsdfDesc::Diffuse {
        reflectance: ColorInput::Node(graph::LinkDesc { node: out.into(), output: None }),
    };
    d.materials.push(m);
    d.instances.push(instance("plane", "noise", scale_translate(1.0, [0.0; 3])));
    d.lights.push(LightDesc::Distant { direction: [0.0, 0.3, -1.0], irradiance: [3.0; 3], angle_deg: 0.0 });
    d
}

#[test]
fn prefiltered_noise_and_ramp_at_4_spp_beat_point_evaluation() {
    let reference = beauty_red(&scene(false, IntegratorKind::Pt, 2048), 99);
    for kind in [IntegratorKind::Pt, IntegratorKind::Cpt] {
        let (mut e_point, mut e_filtered) = (0.0, 0.0);
        for seed in 0..3 {
            e_point += rmse(&beauty_red(&scene(false, kind, 4), seed), &reference);
            e_filtered += rmse(&beauty_red(&scene(true, kind, 4), seed), &reference);
        }
        let ratio = e_point / e_filtered;
        println!(
            "{kind:?}: RMSE point {:.4}, filtered {:.4}, ratio {ratio:.2}",
            e_point / 3.0,
            e_filtered / 3.0
        );
        assert!(
            ratio >= 1.5,
            "{kind:?}: prefiltering must cut the 4 spp error by 1.5x: {e_point} vs {e_filtered}"
        );
    }
}

/// Point against prefiltered RMSE at 4 spp (3 seeds) against the 2048-spp point-evaluated
/// reference, for `kind`.
fn ratio_at_4_spp(make: impl Fn(bool, IntegratorKind, u32) -> SceneDesc, kind: IntegratorKind) -> f64 {
    let reference = beauty_red(&make(false, IntegratorKind::Pt, 2048), 99);
    let (mut e_point, mut e_filtered) = (0.0, 0.0);
    for seed in 0..3 {
        e_point += rmse(&beauty_red(&make(false, kind, 4), seed), &reference);
        e_filtered += rmse(&beauty_red(&make(true, kind, 4), seed), &reference);
    }
    println!("{kind:?}: RMSE point {:.4}, filtered {:.4}", e_point / 3.0, e_filtered / 3.0);
    e_point / e_filtered
}

#[test]
fn prefiltered_waves_curves_and_vector_math_at_4_spp_beat_point_evaluation() {
    // Saw-profile bands on world x through RGB Curves (a steep S), and rings around the
    // origin through a Vector Math length: both alias towards the horizon unless filtered.
    let nodes = serde_json::json!([
        {"id": "tc", "type": "texture_coordinate"},
        {"id": "w", "type": "wave", "inputs": {"vector": {"node": "tc", "output": "position"}, "scale": 0.6},
         "params": {"profile": "saw", "bands_direction": "diagonal"}},
        {"id": "curve", "type": "rgb_curves", "inputs": {"color": {"node": "w", "output": "color"}},
         "params": {"curves": [[0.0, 0.0, 0.0], [0.05, 0.1, 0.0], [0.9, 0.8, 0.7], [1.0, 1.0, 1.0]]}},
        {"id": "len", "type": "vector_math", "inputs": {"a": {"node": "tc", "output": "position"}},
         "params": {"operation": "length"}},
        {"id": "rings", "type": "math", "inputs": {"a": {"node": "len", "output": "value"}, "b": 0.7},
         "params": {"operation": "pingpong"}},
        {"id": "mix", "type": "mix", "inputs": {"factor": {"node": "rings"}, "a": {"node": "curve"}, "b": [0.1, 0.2, 0.6]}}
    ]);
    let make = |filter, kind, spp| graph_scene(nodes.clone(), "mix", filter, kind, spp);
    let ratio = ratio_at_4_spp(make, IntegratorKind::Pt);
    println!("ratio {ratio:.2}");
    assert!(ratio >= 1.5, "prefiltering must cut the 4 spp error by 1.5x: ratio {ratio:.2}");
}

#[test]
fn prefiltered_voronoi_at_4_spp_beats_point_evaluation() {
    // Fractal F1 distances through a steep ramp (cell centres dark, borders bright), and the
    // cells' colours mixed in: the cells shrink below a pixel towards the horizon.
    let nodes = serde_json::json!([
        {"id": "tc", "type": "texture_coordinate"},
        {"id": "v", "type": "voronoi", "inputs": {"vector": {"node": "tc", "output": "position"}, "scale": 1.5, "detail": 1.0},
         "params": {"feature": "f1"}},
        {"id": "ramp", "type": "color_ramp", "inputs": {"fac": {"node": "v", "output": "distance"}},
         "params": {"stops": [[0.25, 0.05, 0.05, 0.05, 1], [0.45, 0.9, 0.85, 0.8, 1]]}},
        {"id": "mix", "type": "mix", "inputs": {"factor": 0.3, "a": {"node": "ramp", "output": "color"}, "b": {"node": "v", "output": "color"}}}
    ]);
    let make = |filter, kind, spp| graph_scene(nodes.clone(), "mix", filter, kind, spp);
    // Measured 1.24 (point 0.0194, filtered 0.0156): the octaves' fade to their mean and the
    // stencil average leave more of the cells' crease than the noise's regression does (noise
    // 1.71 above); the filtered image still converges, 0.0033 at 64 spp.
    let ratio = ratio_at_4_spp(make, IntegratorKind::Pt);
    println!("ratio {ratio:.2}");
    assert!(ratio >= 1.15, "prefiltering must cut the 4 spp error by 1.15x: ratio {ratio:.2}");
}

#[test]
fn prefiltered_bricks_at_4_spp_beat_point_evaluation() {
    // Offset rows of tinted bricks in dark mortar on the ground: bricks shrink below a pixel
    // towards the horizon.
    let nodes = serde_json::json!([
        {"id": "tc", "type": "texture_coordinate"},
        {"id": "b", "type": "brick", "inputs": {"vector": {"node": "tc", "output": "position"}, "scale": 1.0,
         "mortar_size": 0.03, "color1": [0.9, 0.5, 0.3], "color2": [0.6, 0.2, 0.1], "mortar": [0.05, 0.05, 0.05]}}
    ]);
    let make = |filter, kind, spp| graph_scene(nodes.clone(), "b", filter, kind, spp);
    // Measured 2.10 (point 0.0807, filtered 0.0385).
    let ratio = ratio_at_4_spp(make, IntegratorKind::Pt);
    println!("ratio {ratio:.2}");
    assert!(ratio >= 1.5, "prefiltering must cut the 4 spp error by 1.5x: ratio {ratio:.2}");
}

#[test]
fn a_graph_material_is_filterable_and_named_in_the_plan() {
    let s = Scene::build(&scene(true, IntegratorKind::Auto, 1)).expect("scene");
    assert_eq!(s.plan.kind, IntegratorKind::Cpt, "{}", s.plan.reason);
    assert_eq!(s.plan.filterable_materials, 1);
}

#[test]
fn an_overflowing_graph_renders_a_finite_image() {
    // e^200 overflows f32: the material clamps the colour it reads (NaN reads as 0).
    let mut d = scene(true, IntegratorKind::Cpt, 1);
    d.film.width = 8;
    d.film.height = 8;
    d.materials[0].nodes.push(
        serde_json::from_value(serde_json::json!(
            {"id": "huge", "type": "math", "inputs": {"a": 200.0}, "params": {"operation": "exponent"}}
        ))
        .unwrap(),
    );
    d.materials[0].bsdf = BsdfDesc::Diffuse {
        reflectance: ColorInput::Node(graph::LinkDesc { node: "huge".into(), output: None }),
    };
    let image = beauty_red(&d, 1);
    assert!(image.iter().all(|x| x.is_finite()), "{image:?}");
    // Clamped, not rejected: the plane is there, at the diffuse BSDF's ceiling (albedo 1:
    // 3 W/m² x cos / π ≈ 0.91).
    assert!(image.iter().any(|x| *x > 0.9), "{image:?}");
}

/// A glossy plane bumped by fine fBm (Bump on world-position noise), seen at a grazing angle
/// with the sun in its mirror direction: point-evaluated bumps alias into sparkle, the
/// prefiltered Bump hands the sub-footprint slopes to the lobe. Same reference construction
/// as above (filtering off, 2048 spp: the brute-force pixel integral; mean 7.97, highlight
/// up to 108).
///
/// Measured (release build, 3 seeds): RMSE point 20.8, prefiltered 6.04 at 4 spp, ratio 3.45
/// (an MSE ratio of 12); the test requires 2. Prefiltering converges to a 4% brighter image
/// (RMSE 3.85 at 256 spp, where point evaluation is at 1.97): the slope ratio's isotropic
/// footprint and Gaussian slopes are approximations (docs/pattern_graph.md, "Bump").
fn bumped(filter: bool, kind: IntegratorKind, spp: u32) -> SceneDesc {
    let mut d = scene(filter, kind, spp);
    let m = &mut d.materials[0];
    m.nodes = serde_json::from_value(serde_json::json!([
        {"id": "tc", "type": "texture_coordinate"},
        {"id": "n", "type": "noise", "inputs": {"vector": {"node": "tc", "output": "position"}, "scale": 6.0, "detail": 3.0}},
        {"id": "bump", "type": "bump", "inputs": {"height": {"node": "n"}, "distance": 0.04}}
    ]))
    .expect("nodes");
    m.bsdf = BsdfDesc::Conductor {
        roughness: FloatInput::Value(0.2),
        anisotropy: 0.0,
        fresnel: ConductorFresnel::Schlick(ColorInput::Grey(0.9)),
        multiscatter: false,
    };
    m.normal = Some(graph::LinkDesc { node: "bump".into(), output: None });
    d.lights[0] = LightDesc::Distant { direction: [0.0, -1.0, -0.2], irradiance: [3.0; 3], angle_deg: 0.0 };
    d
}

#[test]
fn a_prefiltered_bump_at_4_spp_beats_point_evaluation() {
    let reference = beauty_red(&bumped(false, IntegratorKind::Pt, 2048), 99);
    let bright = reference.iter().copied().fold(0.0f64, f64::max);
    assert!(bright > 0.2, "the highlight is in view: max {bright}");
    for kind in [IntegratorKind::Pt, IntegratorKind::Cpt] {
        let (mut e_point, mut e_filtered) = (0.0, 0.0);
        for seed in 0..3 {
            e_point += rmse(&beauty_red(&bumped(false, kind, 4), seed), &reference);
            e_filtered += rmse(&beauty_red(&bumped(true, kind, 4), seed), &reference);
        }
        let ratio = e_point / e_filtered;
        println!(
            "bump {kind:?}: RMSE point {:.4}, filtered {:.4}, ratio {ratio:.2}",
            e_point / 3.0,
            e_filtered / 3.0
        );
        assert!(
            ratio >= 2.0,
            "{kind:?}: a prefiltered bump must cut the 4 spp error by 2x: {e_point} vs {e_filtered}"
        );
    }
}

/// A scene texture read through the graph (a `texture` node, here behind a Mapping that
/// scales the uv by 3) and through a material slot (the same texture with `uv_scale` 3) is
/// one lookup: the same EWA over the same footprint, so the images agree to rounding.
#[test]
fn a_texture_node_reads_as_the_texture_slot_does() {
    let texels: Vec<f32> = (0..16 * 16).map(|i| ((i * 37 % 101) as f32) / 100.0).collect();
    let with = |graph: bool| {
        let mut d = scene(true, IntegratorKind::Cpt, 4);
        let mut tex = serde_json::json!({"type": "image", "name": "img", "color_space": "raw", "filter": "ewa",
            "source": {"inline": {"width": 16, "height": 16, "channels": 1, "data": texels}}});
        if !graph {
            tex["uv_scale"] = serde_json::json!([3.0, 3.0]);
        }
        d.textures.push(serde_json::from_value(tex).expect("texture"));
        let m = &mut d.materials[0];
        if graph {
            m.nodes = serde_json::from_value(serde_json::json!([
                {"id": "tc", "type": "texture_coordinate"},
                {"id": "map", "type": "mapping", "inputs": {"vector": {"node": "tc", "output": "uv"}, "scale": 3.0}},
                {"id": "t", "type": "texture", "inputs": {"vector": {"node": "map"}}, "params": {"texture": "img"}}
            ]))
            .expect("nodes");
            m.bsdf = BsdfDesc::Diffuse {
                reflectance: ColorInput::Node(graph::LinkDesc { node: "t".into(), output: None }),
            };
        } else {
            m.nodes.clear();
            m.bsdf = BsdfDesc::Diffuse {
                reflectance: serde_json::from_value(serde_json::json!({"texture": "img"})).unwrap(),
            };
        }
        d
    };
    let meshes_have_uvs = with(false).meshes.iter().all(|m| m.uvs.is_some());
    assert!(meshes_have_uvs, "the plane is uv-mapped");
    let (slot, node) = (beauty_red(&with(false), 3), beauty_red(&with(true), 3));
    let mean = slot.iter().sum::<f64>() / slot.len() as f64;
    let e = rmse(&slot, &node);
    assert!(mean > 0.05, "the texture shows: mean {mean}");
    assert!(e < 1e-3 * mean, "graph and slot lookups differ: RMSE {e} on a mean of {mean}");
}

/// A normal map read through the graph (a `normal_map` node linked as the material's normal)
/// and through the material's `normal_map` slot is one lookup: the same LEAN statistics over the
/// same footprint in the same tangent frame, so a glossy plane renders the same image.
#[test]
fn a_normal_map_node_reads_as_the_normal_map_slot_does() {
    // 8 × 8 texels of tilted normals (encoded (n + 1) / 2), varying per texel.
    let texels: Vec<f32> = (0..64)
        .flat_map(|i| {
            let (a, b) =
                (((i * 13 % 17) as f32 / 17.0 - 0.5) * 0.8, ((i * 7 % 11) as f32 / 11.0 - 0.5) * 0.8);
            let n = covray_math::Vec3A::new(a, b, 1.0).normalize();
            [0.5 * (n.x + 1.0), 0.5 * (n.y + 1.0), 0.5 * (n.z + 1.0)]
        })
        .collect();
    let with = |graph: bool| {
        let mut d = bumped(true, IntegratorKind::Cpt, 4);
        d.textures.push(
            serde_json::from_value(serde_json::json!({"type": "image", "name": "nm", "color_space": "raw",
                "filter": "ewa", "uv_scale": [6.0, 6.0],
                "source": {"inline": {"width": 8, "height": 8, "channels": 3, "data": texels}}}))
            .expect("texture"),
        );
        let m = &mut d.materials[0];
        if graph {
            m.nodes = serde_json::from_value(serde_json::json!([
                {"id": "nm", "type": "normal_map", "inputs": {"strength": 0.8}, "params": {"texture": "nm"}}
            ]))
            .expect("nodes");
            m.normal = Some(graph::LinkDesc { node: "nm".into(), output: None });
        } else {
            m.nodes.clear();
            m.normal = None;
            m.normal_map =
                Some(serde_json::from_value(serde_json::json!({"texture": "nm", "strength": 0.8})).unwrap());
        }
        d
    };
    let (slot, node) = (beauty_red(&with(false), 3), beauty_red(&with(true), 3));
    let off = |g: bool| {
        let mut d = with(g);
        d.integrator.filter_textures = false;
        beauty_red(&d, 3)
    };
    let e_point = rmse(&off(false), &off(true));
    let mean = slot.iter().sum::<f64>() / slot.len() as f64;
    let e = rmse(&slot, &node);
    assert!(mean > 0.05, "the plane shows: mean {mean}");
    assert!(e < 1e-3 * mean, "graph and slot normal maps differ: RMSE {e} on a mean of {mean}");
    assert!(e_point < 1e-4 * mean, "point lookups differ: RMSE {e_point} on a mean of {mean}");
}
