//! Scenes with known answers, rendered by `pt` with every sampler (after pbrt-v4's
//! `integrators_test.cpp`): the expected values are analytic, not produced by covray.

use covray_core::film::Film;
use covray_core::render::{NoProgress, RenderOptions, RenderStats, render};
use covray_core::scene::Scene;
use covray_scene::*;
use covray_testkit::scenes::*;

const PI: f64 = std::f64::consts::PI;

fn run(desc: &SceneDesc, spp: u32) -> (Film, RenderStats, Vec<f32>, Vec<f32>) {
    let scene = Scene::build(desc).expect("scene builds");
    let opts = RenderOptions { spp: Some(spp), threads: 0, seed: Some(1) };
    let (film, stats) = render(&scene, &opts, &NoProgress).unwrap();
    let layers = film.develop();
    let beauty = layers[0].data.clone();
    let var = layers[4].data.clone();
    (film, stats, beauty, var)
}

/// Mean of channel-averaged beauty over pixels whose alpha satisfies `keep`.
fn masked_mean(beauty: &[f32], keep: impl Fn(f32) -> bool) -> (f64, usize) {
    let mut s = 0.0f64;
    let mut n = 0;
    for px in beauty.chunks_exact(4) {
        if keep(px[3]) {
            s += (px[0] + px[1] + px[2]) as f64 / 3.0;
            n += 1;
        }
    }
    (s / n.max(1) as f64, n)
}

fn for_each_sampler(f: impl Fn(SamplerKind)) {
    for k in [SamplerKind::Sobol, SamplerKind::Independent] {
        f(k);
    }
}

/// pbrt's classic: a point light of intensity I at the centre of a closed diffuse sphere of
/// radius R and albedo ρ. Every interior point has radiance ρ I / (π R² (1 − ρ)) (direct
/// light plus the geometric series of interreflections inside a sphere).
#[test]
fn point_light_inside_diffuse_sphere() {
    for_each_sampler(|kind| {
        let (r, rho, intensity) = (2.0f32, 0.5f32, PI as f32);
        let mut d = camera_scene([0.3, -0.2, 0.1], [1.0, 0.5, 0.3], 60.0, 24);
        d.meshes.push(uv_sphere("ball", [0.0; 3], r, 64, 128, true));
        d.materials.push(diffuse("grey", rho));
        d.instances.push(instance("ball", "grey", identity16()));
        d.lights.push(LightDesc::Point {
            position: [0.0; 3],
            intensity: [intensity; 3],
            radius: 0.0,
            soft_falloff: false,
        });
        d.integrator.max_depth = 200;
        d.sampler.kind = kind;
        let (_, stats, beauty, _) = run(&d, 64);
        let expect = rho as f64 * intensity as f64 / (PI * (r * r) as f64 * (1.0 - rho as f64));
        let (mean, n) = masked_mean(&beauty, |_| true);
        assert_eq!(n, 24 * 24);
        assert!((mean / expect - 1.0).abs() < 0.01, "{kind:?}: mean {mean} expected {expect}");
        assert_eq!(stats.counters.rejected, 0);
    });
}

/// A convex diffuse object of albedo ρ in a uniform environment L reflects exactly ρ L, and
/// the environment seen directly is L. Rendered at scene scales 1e-3, 1 and 1e5, far from the
/// origin: any self-intersection of spawned rays darkens the object measurably.
#[test]
fn furnace_sphere_at_every_scale() {
    for_each_sampler(|kind| {
        for s in [1e-3f32, 1.0, 1e5] {
            let c = [3.0 * s, -2.0 * s, 5.0 * s];
            let mut d = camera_scene([c[0], c[1] - 3.5 * s, c[2]], c, 40.0, 24);
            d.meshes.push(uv_sphere("ball", [0.0; 3], 1.0, 32, 64, false));
            d.materials.push(diffuse("grey", 0.8));
            d.instances.push(instance("ball", "grey", scale_translate(s, c)));
            d.world = WorldDesc::Constant { radiance: [1.0; 3] };
            d.sampler.kind = kind;
            let (_, stats, beauty, _) = run(&d, 32);
            let (on, n_on) = masked_mean(&beauty, |a| a > 0.999);
            let (off, n_off) = masked_mean(&beauty, |a| a < 1e-3);
            assert!(n_on > 100 && n_off > 50, "scale {s}: {n_on} {n_off}");
            assert!((on - 0.8).abs() < 0.01, "{kind:?} scale {s}: sphere reads {on}, expected 0.8");
            assert!((off - 1.0).abs() < 1e-6, "{kind:?} scale {s}: background reads {off}");
            // No pixel on the object is much darker than the rest (acne shows as dark specks).
            let darkest =
                beauty.chunks_exact(4).filter(|p| p[3] > 0.999).map(|p| p[0]).fold(f32::MAX, f32::min);
            assert!(darkest > 0.6, "{kind:?} scale {s}: darkest sphere pixel {darkest}");
            assert_eq!(stats.counters.rejected, 0);
        }
    });
}

/// A diffuse plane under an environment whose radiance is a + b cos θ reflects
/// ρ (a + 2b/3): tests environment importance sampling, its pdf and MIS with BSDF sampling.
#[test]
fn plane_under_gradient_environment() {
    let (a, b, rho) = (0.25f32, 2.0f32, 0.7f32);
    let (w, h) = (64u32, 256u32);
    let mut data = Vec::new();
    for y in 0..h {
        let theta = std::f32::consts::PI * (y as f32 + 0.5) / h as f32;
        for _ in 0..w {
            data.push((a + b * theta.cos()).max(0.0));
        }
    }
    for_each_sampler(|kind| {
        let mut d = camera_scene([0.0, -0.5, 3.0], [0.0, 0.0, 0.0], 20.0, 16);
        d.textures.push(TextureDesc::Image {
            name: "sky".into(),
            source: ImageSource::Inline { width: w, height: h, channels: 1, data: data.clone() },
            color_space: ColorSpace::Linear,
            filter: TexFilter::Bilinear,
            wrap: WrapMode::Repeat,
            wrap_v: None,
            uv_rotation_deg: 0.0,
            uv_scale: [1.0; 2],
            uv_offset: [0.0; 2],
        });
        d.world = WorldDesc::Environment { texture: "sky".into(), strength: 1.0, rotation_deg: 37.0 };
        d.meshes.push(quad(
            "floor",
            [[-50.0, -50.0, 0.0], [50.0, -50.0, 0.0], [50.0, 50.0, 0.0], [-50.0, 50.0, 0.0]],
        ));
        let mut m = diffuse("floor", rho);
        m.two_sided = false;
        d.materials.push(m);
        d.instances.push(instance("floor", "floor", identity16()));
        d.integrator.max_depth = 2;
        d.sampler.kind = kind;
        let (_, _, beauty, _) = run(&d, 256);
        // The lower hemisphere is below the plane: only a + b cos θ for θ < 90° counts, and
        // it is clamped at 0 nowhere there.
        let expect = rho as f64 * (a as f64 + 2.0 * b as f64 / 3.0);
        let (mean, _) = masked_mean(&beauty, |al| al > 0.999);
        assert!((mean / expect - 1.0).abs() < 0.01, "{kind:?}: {mean} vs {expect}");
    });
}

/// Irradiance from a Lambertian polygon by Lambert's formula: E = L/2 Σ γ_i (n · ĉ_i), with γ_i
/// the angle subtended by edge i and ĉ_i the unit normal of the plane through the point and
/// that edge.
fn polygon_irradiance(p: [f64; 3], n: [f64; 3], poly: &[[f64; 3]], radiance: f64) -> f64 {
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    };
    let norm = |a: [f64; 3]| {
        let l = dot(a, a).sqrt();
        [a[0] / l, a[1] / l, a[2] / l]
    };
    let mut e = 0.0;
    for i in 0..poly.len() {
        let r0 = norm(sub(poly[i], p));
        let r1 = norm(sub(poly[(i + 1) % poly.len()], p));
        let gamma = dot(r0, r1).clamp(-1.0, 1.0).acos();
        e += gamma * dot(n, norm(cross(r0, r1)));
    }
    (0.5 * radiance * e).abs()
}

/// A small emitting square above a diffuse floor; the camera looks straight down at the point
/// below the light through a narrow field of view. Radiance there is ρ/π · E with E from
/// Lambert's polygon formula. Also checks point, spot and distant lights the same way.
#[test]
fn lights_match_analytic_irradiance() {
    let rho = 0.5f64;
    let h = 2.0f32;
    let floor =
        || quad("floor", [[-20.0, -20.0, 0.0], [20.0, -20.0, 0.0], [20.0, 20.0, 0.0], [-20.0, 20.0, 0.0]]);
    let base = || {
        let mut d = camera_scene([0.0, 0.0, 1.0], [0.0, 0.0, 0.0], 0.5, 8);
        if let Placement::LookAt { up, .. } = &mut d.camera.placement {
            *up = [0.0, 1.0, 0.0];
        }
        d.meshes.push(floor());
        d.materials.push(diffuse("floor", rho as f32));
        d.instances.push(instance("floor", "floor", identity16()));
        d.integrator.max_depth = 2;
        d
    };
    let check = |d: &SceneDesc, expect: f64, what: &str| {
        let (_, _, beauty, _) = run(d, 64);
        let (mean, _) = masked_mean(&beauty, |_| true);
        assert!((mean / expect - 1.0).abs() < 0.01, "{what}: {mean} vs {expect}");
    };
    // Area light: a 0.6 x 0.6 square at height h, offset so the camera's point is off-centre,
    // facing down (counter-clockwise seen from below).
    let (x0, x1, y0, y1) = (-0.2f32, 0.4f32, -0.3f32, 0.3f32);
    let mut d = base();
    d.meshes.push(quad("lamp", [[x0, y0, h], [x0, y1, h], [x1, y1, h], [x1, y0, h]]));
    let mut lamp = diffuse("lamp", 0.0);
    lamp.emission = Some(ColorInput::Grey(10.0));
    d.materials.push(lamp);
    d.instances.push(instance("lamp", "lamp", identity16()));
    // The camera sits at z = 1 below the lamp and occludes nothing (it is not geometry).
    let poly = [
        [x0 as f64, y0 as f64, h as f64],
        [x0 as f64, y1 as f64, h as f64],
        [x1 as f64, y1 as f64, h as f64],
        [x1 as f64, y0 as f64, h as f64],
    ];
    let e = polygon_irradiance([0.0; 3], [0.0, 0.0, 1.0], &poly, 10.0);
    for kind in [SamplerKind::Sobol, SamplerKind::Independent] {
        d.sampler.kind = kind;
        check(&d, rho / PI * e, "area light");
    }
    // Point light straight above: E = I / h².
    let mut d = base();
    d.lights.push(LightDesc::Point {
        position: [0.0, 0.0, h],
        intensity: [5.0; 3],
        radius: 0.0,
        soft_falloff: false,
    });
    check(&d, rho / PI * 5.0 / (h * h) as f64, "point light");
    // Spot pointing down, the point well inside the cone.
    let mut d = base();
    d.lights.push(LightDesc::Spot {
        position: [0.0, 0.0, h],
        direction: [0.0, 0.0, -1.0],
        intensity: [5.0; 3],
        cone_angle_deg: 60.0,
        cone_delta_deg: 5.0,
        radius: 0.0,
        soft_falloff: false,
    });
    check(&d, rho / PI * 5.0 / (h * h) as f64, "spot light");
    // Distant light from 60° off the normal: E cos 60°.
    let mut d = base();
    let t = 60f32.to_radians();
    d.lights.push(LightDesc::Distant {
        direction: [-t.sin(), 0.0, -t.cos()],
        irradiance: [3.0; 3],
        angle_deg: 0.0,
    });
    check(&d, rho / PI * 3.0 * 0.5, "distant light");
}
