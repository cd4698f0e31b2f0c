//! A bounded SceneDesc fuzzer: a valid scene that uses every texture, BSDF, light and world
//! type and the surface maps, damaged in its JSON by a seeded mutator, then parsed, validated,
//! built and rendered at 16x16 and 1 spp with each integrator.
//!
//! A case passes when parsing or validation refuses the scene with a message, or when it
//! renders and every film layer is finite. A panic anywhere (caught here only to name the
//! seed), or a non-finite value in the film, fails it. Mutations: numbers replaced by extreme,
//! negative, zero or overflowing values (1e300 parses to an f32 infinity), arrays truncated,
//! emptied or padded, strings renamed (dangling references), object keys deleted.
//!
//! `cargo test --release -p covray-testkit --test suite fuzz_scene::` runs `CASES` seeds;
//! `COVRAY_FUZZ_CASES=N` runs N (a campaign).

use covray_core::render::{NoProgress, RenderOptions, render};
use covray_core::scene::Scene;
use covray_math::rng::Pcg32;
use covray_scene::{IntegratorKind, from_json_str};
use serde_json::Value;

const CASES: u64 = 400;
const NUMBERS: [f64; 10] = [1e300, -1e300, 3.4e38, -1.0, 0.0, 1e-45, 1e12, 1e30, 65536.0, 4294967295.0];

const BASE: &str = r#"{
    "camera": {"fov_deg": 45, "placement": {"look_at": {"origin": [0, -3, 1.5], "target": [0, 0, 0.3], "up": [0, 0, 1]}}},
    "film": {"width": 16, "height": 16},
    "textures": [
        {"type": "checker", "name": "chk", "color0": [0.1, 0.1, 0.1], "color1": [0.9, 0.8, 0.7], "checks": [4, 4]},
        {"type": "image", "name": "img", "source": {"inline": {"width": 4, "height": 2, "channels": 3,
            "data": [0.1, 0.2, 0.3, 0.9, 0.8, 0.7, 0.5, 0.5, 0.5, 0.0, 1.0, 0.0, 0.3, 0.3, 0.9, 0.2, 0.6, 0.1, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0]}},
            "color_space": "linear", "filter": "ewa"},
        {"type": "image", "name": "nm", "source": {"inline": {"width": 2, "height": 2, "channels": 3,
            "data": [0.5, 0.5, 1.0, 0.6, 0.5, 0.9, 0.5, 0.6, 0.9, 0.4, 0.4, 1.0]}}, "color_space": "raw"},
        {"type": "image", "name": "sky", "source": {"inline": {"width": 4, "height": 2, "channels": 3,
            "data": [1, 1, 1, 2, 2, 2, 0.5, 0.5, 0.5, 3, 3, 3, 0.1, 0.1, 0.1, 0.2, 0.2, 0.2, 0.3, 0.3, 0.3, 0.4, 0.4, 0.4]}},
            "color_space": "linear"}
    ],
    "materials": [
        {"name": "floor", "bsdf": {"type": "diffuse", "reflectance": {"texture": "chk"}},
            "normal_map": {"texture": "nm", "strength": 0.5, "flip_y": true}},
        {"name": "metal", "bsdf": {"type": "conductor", "roughness": 0.3, "anisotropy": 0.2,
            "fresnel": {"schlick": [0.9, 0.6, 0.3]}}, "displacement": {"texture": "nm", "scale": 0.05}},
        {"name": "glass", "bsdf": {"type": "dielectric", "roughness": 0.1, "ior": 1.5}},
        {"name": "plastic", "bsdf": {"type": "principled", "base_color": {"texture": "img"}, "metallic": 0.2,
            "roughness": 0.4, "transmission": 0.1}, "opacity": 0.8},
        {"name": "lamp", "bsdf": {"type": "diffuse", "reflectance": 0}, "emission": [4, 4, 3], "emission_strength": 2}
    ],
    "meshes": [
        {"name": "quad", "positions": [-2, -2, 0, 2, -2, 0, 2, 2, 0, -2, 2, 0], "indices": [0, 1, 2, 0, 2, 3],
            "uvs": [0, 0, 1, 0, 1, 1, 0, 1]},
        {"name": "tet", "positions": [0, 0, 0.8, 0.5, 0, 0, -0.3, 0.4, 0, -0.3, -0.4, 0],
            "indices": [0, 1, 2, 0, 2, 3, 0, 3, 1, 1, 3, 2], "normals": [0, 0, 1, 1, 0, 0, -1, 1, 0, -1, -1, 0]}
    ],
    "instances": [
        {"mesh": "quad", "materials": ["floor"]},
        {"mesh": "tet", "materials": ["metal"], "world_from_object": [1, 0, 0, -0.8, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]},
        {"mesh": "tet", "materials": ["glass"], "world_from_object": [1, 0, 0, 0.8, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]},
        {"mesh": "tet", "materials": ["plastic"], "world_from_object": [0.5, 0, 0, 0, 0, 0.5, 0, 0.8, 0, 0, 0.5, 0, 0, 0, 0, 1]},
        {"mesh": "quad", "materials": ["lamp"], "world_from_object": [0.1, 0, 0, 0, 0, 0.1, 0, 0, 0, 0, -1, 2.5, 0, 0, 0, 1]}
    ],
    "lights": [
        {"type": "point", "position": [1, -1, 2], "intensity": [3, 3, 3]},
        {"type": "spot", "position": [-1, -1, 2], "direction": [0.3, 0.3, -1], "intensity": [5, 5, 5],
            "cone_angle_deg": 30, "cone_delta_deg": 5},
        {"type": "distant", "direction": [0.2, -0.3, 1], "irradiance": [1, 1, 1], "angle_deg": 1}
    ],
    "world": {"type": "environment", "texture": "sky", "strength": 0.5}
}"#;

/// Every leaf and container of `v`, as JSON pointers.
fn pointers(v: &Value, at: String, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                pointers(x, format!("{at}/{k}"), out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                pointers(x, format!("{at}/{i}"), out);
            }
        }
        _ => {}
    }
    out.push(at);
}

fn pick<T: Copy>(rng: &mut Pcg32, xs: &[T]) -> T {
    xs[(rng.next_u32() as usize) % xs.len()]
}

/// One mutation at a random place; returns what it did.
fn mutate(v: &mut Value, rng: &mut Pcg32) -> String {
    let mut all = Vec::new();
    pointers(v, String::new(), &mut all);
    let at = all[(rng.next_u32() as usize) % all.len()].clone();
    let Some(x) = v.pointer_mut(&at) else { return String::new() };
    match x {
        Value::Number(_) => {
            let n = pick(rng, &NUMBERS);
            *x = serde_json::json!(n);
            format!("{at} = {n:e}")
        }
        Value::Array(a) if !a.is_empty() => match rng.next_u32() % 3 {
            0 => {
                let keep = (rng.next_u32() as usize) % a.len();
                a.truncate(keep);
                format!("{at} truncated to {keep}")
            }
            1 => {
                a.clear();
                format!("{at} emptied")
            }
            _ => {
                let extra: Vec<Value> =
                    a.iter().take(1 + (rng.next_u32() as usize) % a.len()).cloned().collect();
                a.extend(extra);
                format!("{at} padded to {}", a.len())
            }
        },
        Value::String(s) => {
            *s = pick(rng, &["nope", "", "chk", "lamp", "tet"]).to_string();
            format!("{at} = {s:?}")
        }
        _ => {
            // Delete the key (or the array element) at `at`.
            let (parent, key) = at.rsplit_once('/').unwrap_or(("", ""));
            match v.pointer_mut(parent) {
                Some(Value::Object(m)) => {
                    m.remove(key);
                    format!("{at} deleted")
                }
                Some(Value::Array(a)) => {
                    if let Ok(i) = key.parse::<usize>()
                        && i < a.len()
                    {
                        a.remove(i);
                    }
                    format!("{at} removed")
                }
                _ => String::new(),
            }
        }
    }
}

/// Runs case `seed`: Ok(true) when it rendered, Ok(false) when it was refused; Err names what
/// went wrong.
fn case(seed: u64) -> Result<bool, String> {
    let mut rng = Pcg32::new(seed, 0xf022);
    let mut v: Value = serde_json::from_str(BASE).expect("the base scene is valid JSON");
    let mut what = Vec::new();
    for _ in 0..1 + rng.next_u32() % 3 {
        what.push(mutate(&mut v, &mut rng));
    }
    let integrator = pick(
        &mut rng,
        &[
            IntegratorKind::Pt,
            IntegratorKind::Cpt,
            IntegratorKind::Bdpt,
            IntegratorKind::Cbdpt,
            IntegratorKind::Auto,
        ],
    );
    let text = v.to_string();
    let outcome = std::panic::catch_unwind(|| -> Result<bool, String> {
        let Ok(mut desc) = from_json_str(&text) else { return Ok(false) };
        // Keep every case small: the film and sample count are the fuzzer's, not the mutation's.
        desc.film.width = desc.film.width.clamp(1, 16);
        desc.film.height = desc.film.height.clamp(1, 16);
        desc.film.crop = None;
        desc.integrator.kind = integrator;
        desc.integrator.max_depth = desc.integrator.max_depth.min(6);
        let Ok(scene) = Scene::build(&desc) else { return Ok(false) };
        let opts = RenderOptions { spp: Some(1), threads: 1, seed: Some(seed) };
        let (film, _) = render(&scene, &opts, &NoProgress).map_err(|e| e.to_string())?;
        for layer in film.develop() {
            if let Some(i) = layer.data.iter().position(|x| !x.is_finite()) {
                return Err(format!("layer {} holds {} at {i}", layer.name, layer.data[i]));
            }
        }
        Ok(true)
    });
    match outcome {
        Ok(Ok(rendered)) => Ok(rendered),
        Ok(Err(e)) => Err(format!("seed {seed} ({integrator:?}; {}): {e}", what.join("; "))),
        Err(_) => Err(format!("seed {seed} ({integrator:?}; {}): panicked", what.join("; "))),
    }
}

#[test]
fn damaged_scene_descs_are_refused_or_render_finite_images() {
    let n = std::env::var("COVRAY_FUZZ_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(CASES);
    // The base scene itself must render, or the fuzzer would test only the refusals.
    let desc = from_json_str(BASE).expect("the base scene parses");
    Scene::build(&desc).expect("the base scene builds");
    let outcomes: Vec<Result<bool, String>> = (0..n).map(case).collect();
    let failures: Vec<&String> = outcomes.iter().filter_map(|o| o.as_ref().err()).collect();
    assert!(
        failures.is_empty(),
        "{} of {n} cases failed:\n{}",
        failures.len(),
        failures.iter().map(|s| s.as_str()).collect::<Vec<_>>().join("\n")
    );
    // A good part of the damage must get past parsing and validation (27% at 400 cases), or the
    // renderer would go untested.
    let rendered = outcomes.iter().filter(|o| matches!(o, Ok(true))).count();
    println!("{rendered} of {n} damaged scenes rendered, the rest were refused");
    assert!(rendered * 5 >= n as usize, "only {rendered} of {n} damaged scenes rendered");
}
