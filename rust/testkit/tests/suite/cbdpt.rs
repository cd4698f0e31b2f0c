//! `cbdpt`: the merge limits of THEORY.md §7.3 (a point light seen directly leaves the eye
//! footprint unchanged; a caustic focused on the vertex gives a caustic-sized footprint, from
//! light subpaths traced through a real concave mirror and checked against paraxial optics),
//! the paper's Fig. 9 (spot light, rough reflection, textured receiver: the naive connection
//! over-blurs the texture, the merged footprint does not, measured against `bdpt`'s unfiltered
//! render, an independent reference), finite results under stress inputs, and `auto`.

use covray_core::covariance::ops::{SurfaceFrame, ray_frame};
use covray_core::integrator::Counters;
use covray_core::integrator::bdpt::{self, cov, merge};
use covray_core::light::Light;
use covray_core::render::{NoProgress, RenderOptions, render};
use covray_core::sampler::Sampler;
use covray_core::scene::Scene;
use covray_math::sym::Sym2;
use covray_math::{DVec3, Rgb, Vec2, Vec3A};
use covray_scene::*;
use covray_testkit::scenes::*;

fn frame_facing(n: DVec3) -> SurfaceFrame {
    let f = ray_frame(n);
    SurfaceFrame { t1: f[0], t2: f[1], n }
}

/// A point light 3 units from a surface it lights head-on: the conditional light footprint
/// is d² × the emitter's angular spread (1 rad², THEORY.md §5.2), and merging it with a
/// pixel-sized eye footprint changes nothing.
#[test]
fn point_light_seen_directly_leaves_the_eye_footprint_unchanged() {
    let light = Light::Point { p: Vec3A::new(0.0, 0.0, 3.0), intensity: Rgb::ONE };
    let dir = Vec3A::new(0.0, 0.0, -1.0);
    let c = cov::emitter_covariance(&light, dir, 10.0, 1.0).unwrap();
    let f = frame_facing(DVec3::Z);
    let sl = cov::conditional_footprint(&c, 3.0, &f);
    assert!((sl.a - 9.0).abs() < 1e-6 && (sl.c - 9.0).abs() < 1e-6 && sl.b.abs() < 1e-9, "{sl:?}");
    // The naive reading (the light's spatial marginal at a fixed direction) would be the
    // emitter's 1e-3-unit extent: a pathologically small footprint.
    let e = Sym2 { a: 2.5e-5, b: 3e-6, c: 1.2e-5 };
    assert!(merge::merge(&e, &sl).is_none(), "a direct point light must not constrain the footprint");
    // An oblique receiver: still no change.
    let n = DVec3::new(0.6, 0.0, 0.8);
    let sl = cov::conditional_footprint(&c, 3.0, &frame_facing(n));
    assert!(merge::merge(&e, &sl).is_none());
    // Lights at infinity constrain nothing at all.
    let sun = Light::Distant { to_light: Vec3A::Z, irradiance: Rgb::ONE };
    assert!(cov::emitter_covariance(&sun, dir, 10.0, 1.0).is_none());
    // A sphere light of radius 0.1: extent r²/4 per axis, so still unconstrained directly.
    let ball = Light::Sphere {
        center: Vec3A::new(0.0, 0.0, 3.0),
        radius: 0.1,
        radiance: Rgb::ONE,
        cone: None,
        soft: false,
    };
    let c = cov::emitter_covariance(&ball, dir, 10.0, 1.0).unwrap();
    assert!((c.s.get(0, 0) - 0.0025).abs() < 1e-9, "{:?}", c.s);
    let sl = cov::conditional_footprint(&c, 3.0, &f);
    assert!(merge::merge(&e, &sl).is_none());
    assert!(cov::emitter_covariance(&sun, dir, 10.0, 1.0).is_none());
}

/// The merge itself: never wider than either input, symmetric, and the two limits.
#[test]
fn merge_is_the_product_of_the_two_gaussians() {
    let e = Sym2 { a: 4.0, b: 1.0, c: 2.0 };
    let l = Sym2 { a: 1.0, b: -0.3, c: 3.0 };
    let m = merge::merge(&e, &l).unwrap();
    // (E⁻¹ + L⁻¹)⁻¹ computed directly.
    let inv = |s: &Sym2| {
        let d = s.det();
        Sym2 { a: s.c / d, b: -s.b / d, c: s.a / d }
    };
    let (ei, li) = (inv(&e), inv(&l));
    let want = inv(&Sym2 { a: ei.a + li.a, b: ei.b + li.b, c: ei.c + li.c });
    for (x, y) in [(m.a, want.a), (m.b, want.b), (m.c, want.c)] {
        assert!((x - y).abs() < 1e-12 * (1.0 + y.abs()), "{m:?} vs {want:?}");
    }
    let m2 = merge::merge(&l, &e).unwrap();
    assert!((m.a - m2.a).abs() < 1e-12 && (m.b - m2.b).abs() < 1e-12 && (m.c - m2.c).abs() < 1e-12);
    // Never wider than either: E − M and L − M are positive semi-definite.
    for s in [e, l] {
        let d = Sym2 { a: s.a - m.a, b: s.b - m.b, c: s.c - m.c };
        assert!(d.a >= -1e-12 && d.c >= -1e-12 && d.det() >= -1e-12, "{d:?}");
    }
    // A light footprint far narrower than the eye's: the result is the light's.
    let tiny = Sym2 { a: 1e-8, b: 0.0, c: 2e-8 };
    let m = merge::merge(&e, &tiny).unwrap();
    assert!((m.a - 1e-8).abs() < 1e-13 && (m.c - 2e-8).abs() < 1e-13, "{m:?}");
    // A zero eye footprint (a point lookup) stays zero.
    let z = Sym2 { a: 0.0, b: 0.0, c: 0.0 };
    let m = merge::merge(&z, &l).map(|m| m.a + m.c).unwrap_or(0.0);
    assert!(m.abs() < 1e-15);
}

/// A point light of extent ε at distance o = 1.5 in front of a concave spherical mirror of
/// radius R = 2 images at i = 1/(2/R − 1/o) = 3 with magnification m = i/o = 2. Light
/// subpaths traced by the renderer through the (tessellated, smooth-shaded) mirror onto a
/// receiver at the image plane carry, at the receiver, a conditional footprint of the image
/// size (ε m)², and merging it with a wide eye footprint gives that caustic-sized footprint.
#[test]
fn caustic_focused_on_the_vertex_gives_a_caustic_sized_footprint() {
    // The mirror's axis is x, so the paraxial zone lies on the tessellation's regular equator.
    let mut d = camera_scene([0.0, 0.0, -1.5], [1.0, 0.0, -1.5], 30.0, 16);
    d.meshes.push(uv_sphere("mirror", [0.0; 3], 2.0, 96, 192, true));
    // The receiver: a small plane at the image, 3 from the mirror's pole (2, 0, 0), facing it.
    let xi = 2.0 - 3.0;
    d.meshes.push(quad("receiver", [[xi, -0.3, -0.3], [xi, 0.3, -0.3], [xi, 0.3, 0.3], [xi, -0.3, 0.3]]));
    let mut mirror = diffuse("mirror", 0.0);
    mirror.bsdf = BsdfDesc::Conductor {
        roughness: FloatInput::Value(0.0),
        anisotropy: 0.0,
        fresnel: ConductorFresnel::Schlick(ColorInput::Grey(1.0)),
        multiscatter: false,
    };
    d.materials.push(mirror);
    d.materials.push(diffuse("white", 0.8));
    d.instances.push(instance("mirror", "mirror", identity16()));
    d.instances.push(instance("receiver", "white", identity16()));
    d.lights.push(LightDesc::Spot {
        position: [2.0 - 1.5, 0.0, 0.0],
        direction: [1.0, 0.0, 0.0],
        intensity: [1.0; 3],
        cone_angle_deg: 6.0,
        cone_delta_deg: 0.0,
        radius: 0.0,
        soft_falloff: false,
    });
    d.integrator.kind = IntegratorKind::Cbdpt;
    d.integrator.max_depth = 3;
    let scene = Scene::build(&d).unwrap();
    let eps = 1e-4 * scene.sphere.radius as f64;
    let want = (eps * 2.0).powi(2);
    let mut c = Counters::default();
    let (mut light, mut covs) = (Vec::new(), Vec::new());
    let mut found = 0;
    for i in 0..400u32 {
        let mut sampler = Sampler::new(SamplerKind::Independent, 5, i, 0, i);
        bdpt::light_subpath_with::<cov::SubpathTracer>(
            &scene,
            &mut light,
            &mut covs,
            1,
            &mut sampler,
            &mut c,
        );
        if light.len() < 3 || light[1].p.x < 1.99 {
            continue;
        }
        // Paraxial: the mirror hit within 0.1 of the pole, the receiver hit near the image.
        let off = light[1].p.y.hypot(light[1].p.z);
        if off > 0.1 || (light[2].p.x - xi).abs() > 1e-3 {
            continue;
        }
        let rec = covs[2].as_ref().unwrap();
        let cond = rec.cond();
        let (l0, l1, _) = cond.eigen();
        if found == 0 {
            eprintln!("caustic: cond {l0:e} {l1:e}, marginal {:e}, want {want:e}", rec.fp.eigen().0);
        }
        assert!(
            (l0 / want - 1.0).abs() < 0.05 && (l1 / want - 1.0).abs() < 0.05,
            "cond {l0:e} {l1:e} vs {want:e}"
        );
        // The light's marginal there is the caustic too (its focus), not the 6° cone.
        let (m0, _, _) = rec.fp.eigen();
        assert!(m0 < 2.0 * want, "marginal {m0:e} vs caustic {want:e}");
        let eye = Sym2 { a: 1e-2, b: 0.0, c: 1e-2 };
        let m = merge::merge(&eye, &cond).unwrap();
        let (k0, k1, _) = m.eigen();
        assert!((k0 / want - 1.0).abs() < 0.06 && (k1 / want - 1.0).abs() < 0.06, "merged {k0:e} {k1:e}");
        found += 1;
    }
    eprintln!("caustic: {found} paraxial paths, image variance {want:e}");
    assert!(found >= 20, "only {found} paraxial caustic paths");
}

/// The checker receiver of [`fig9_scene`]: 12 × 12 squares on the 2 × 2 floor.
const CHECKS: f32 = 12.0;

/// The paper's Fig. 9: a spot light aimed at a glossy patch on the ceiling, whose reflection
/// casts a caustic onto a checkerboard floor seen by the camera. The spot does not light the
/// floor directly.
fn fig9_scene(res: u32, kind: IntegratorKind, mode: ConnectionFootprint) -> SceneDesc {
    let mut d = camera_scene([0.0, -2.2, 2.2], [0.0, 0.0, 0.0], 40.0, res);
    d.meshes.push(quad("floor", [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]]));
    d.meshes.push(quad("patch", [[0.1, -0.3, 2.0], [0.1, 0.3, 2.0], [0.7, 0.3, 2.0], [0.7, -0.3, 2.0]]));
    d.textures.push(TextureDesc::Checker {
        name: "checks".into(),
        color0: [0.8; 3],
        color1: [0.05; 3],
        checks: [CHECKS, CHECKS],
    });
    let mut floor = diffuse("floor", 0.0);
    floor.bsdf = BsdfDesc::Diffuse {
        reflectance: ColorInput::Texture { texture: "checks".into(), scale: [1.0; 3], bias: [0.0; 3] },
    };
    d.materials.push(floor);
    let mut glossy = diffuse("glossy", 0.0);
    glossy.bsdf = BsdfDesc::Conductor {
        roughness: FloatInput::Value(0.2),
        anisotropy: 0.0,
        fresnel: ConductorFresnel::Schlick(ColorInput::Grey(0.95)),
        multiscatter: false,
    };
    d.materials.push(glossy);
    d.instances.push(instance("floor", "floor", identity16()));
    d.instances.push(instance("patch", "glossy", identity16()));
    d.lights.push(LightDesc::Spot {
        position: [0.8, 0.0, 0.05],
        direction: [-0.4, 0.0, 1.95],
        intensity: [40.0; 3],
        cone_angle_deg: 10.0,
        cone_delta_deg: 2.0,
        radius: 0.0,
        soft_falloff: false,
    });
    d.integrator.kind = kind;
    d.integrator.max_depth = 3;
    d.integrator.connection_footprint = mode;
    d.sampler.kind = SamplerKind::Independent;
    d
}

/// Mean of the white squares minus mean of the black squares over the caustic, from
/// pixels whose centre ray lands well inside a square (a quarter square from any edge).
fn checker_contrast(scene: &Scene, rgb: &[f32], res: u32) -> (f64, usize) {
    let (mut w, mut nw, mut b, mut nb) = (0.0f64, 0usize, 0.0f64, 0usize);
    for y in 0..res {
        for x in 0..res {
            let ray = scene.camera.generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), Vec2::splat(0.5));
            let t = -ray.o.z / ray.d.z;
            let p = ray.o + ray.d * t;
            // The caustic lies around the origin.
            if !(t > 0.0) || p.x.hypot(p.y) > 0.35 {
                continue;
            }
            let (u, v) = ((p.x + 1.0) * 0.5 * CHECKS, (p.y + 1.0) * 0.5 * CHECKS);
            let (fu, fv) = (u - u.floor(), v - v.floor());
            if !(0.25..0.75).contains(&fu) || !(0.25..0.75).contains(&fv) {
                continue;
            }
            let even = (u.floor() as i64 + v.floor() as i64) % 2 == 0;
            let i = ((y * res + x) * 3) as usize;
            let l = (rgb[i] + rgb[i + 1] + rgb[i + 2]) as f64 / 3.0;
            if even {
                w += l;
                nw += 1;
            } else {
                b += l;
                nb += 1;
            }
        }
    }
    (w / nw.max(1) as f64 - b / nb.max(1) as f64, nw.min(nb))
}

fn render_rgb(d: &SceneDesc, spp: u32, seed: u64) -> (Scene, Vec<f32>) {
    let scene = Scene::build(d).unwrap();
    let opts = RenderOptions { spp: Some(spp), threads: 0, seed: Some(seed) };
    let (film, stats) = render(&scene, &opts, &NoProgress).unwrap();
    assert_eq!(stats.counters.rejected, 0);
    let data = film.develop()[0].data.chunks_exact(4).flat_map(|p| p[..3].to_vec()).collect();
    (scene, data)
}

/// Fig. 9: the checker contrast under the caustic. `bdpt` with point lookups (unfiltered) is
/// the reference; `cbdpt` with the merged footprint keeps the contrast, the naive connection
/// (each end filtered with its own subpath's footprint) loses much of it to the blur of the
/// light footprint. The contrast is linear in the image, so averages over seeds converge.
#[test]
fn fig9_naive_connection_overblurs_and_the_merge_does_not() {
    let res = 64;
    let spp = 2;
    let seeds = 6;
    let contrast = |kind, mode| {
        let mut sum = 0.0;
        let mut n = 0;
        for s in 0..seeds {
            let (scene, rgb) = render_rgb(&fig9_scene(res, kind, mode), spp, 300 + s);
            let (c, k) = checker_contrast(&scene, &rgb, res);
            sum += c;
            n = k;
        }
        (sum / seeds as f64, n)
    };
    let (reference, n) = contrast(IntegratorKind::Bdpt, ConnectionFootprint::Merged);
    let (merged, _) = contrast(IntegratorKind::Cbdpt, ConnectionFootprint::Merged);
    let (naive, _) = contrast(IntegratorKind::Cbdpt, ConnectionFootprint::OneSided);
    let (eye, _) = contrast(IntegratorKind::Cbdpt, ConnectionFootprint::Eye);
    eprintln!(
        "fig9 contrast over {n}+ pixels: bdpt {reference:.4}, merged {merged:.4}, eye {eye:.4}, naive {naive:.4}"
    );
    assert!(n > 20, "{n} pixels per colour");
    assert!(reference > 0.05, "the caustic must show the checker: {reference}");
    assert!((merged / reference - 1.0).abs() < 0.12, "merged {merged} vs reference {reference}");
    assert!(naive / reference < 0.8, "naive {naive} should lose contrast against {reference}");
    assert!(merged - naive > 0.15 * reference, "merged {merged} naive {naive}");
}

/// Stress inputs of the CPT suite through `cbdpt`: a grazing textured plane, scene scales
/// 1e-3 and 1e5, near-specular roughness 1e-4, glass, degenerate uvs. Every sample finite
/// (none rejected), every record's covariance finite.
#[test]
fn stress_inputs_stay_finite() {
    for (scale, rough, degenerate_uv) in [(1.0f32, 0.2f32, false), (1e-3, 1e-4, false), (1e5, 0.5, true)] {
        let mut d = fig9_scene(24, IntegratorKind::Cbdpt, ConnectionFootprint::Merged);
        if let BsdfDesc::Conductor { roughness, .. } = &mut d.materials[1].bsdf {
            *roughness = FloatInput::Value(rough);
        }
        if degenerate_uv {
            d.meshes[0].uvs = Some(vec![0.5; 8]);
        }
        // A glass ball and a grazing view.
        d.meshes.push(uv_sphere("ball", [0.0, 0.2, 0.3], 0.3, 12, 24, false));
        let mut glass = diffuse("glass", 0.0);
        glass.bsdf = BsdfDesc::Dielectric {
            roughness: FloatInput::Value(rough),
            ior: 1.5,
            transmittance: ColorInput::Grey(1.0),
        };
        d.materials.push(glass);
        d.instances.push(instance("ball", "glass", identity16()));
        d.camera.placement =
            Placement::LookAt { origin: [0.0, -3.0, 0.02], target: [0.0, 1.0, 0.0], up: [0.0, 0.0, 1.0] };
        d.world = WorldDesc::Constant { radiance: [0.2; 3] };
        for inst in &mut d.instances {
            inst.world_from_object = scale_translate(scale, [0.0; 3]);
        }
        if let Some(LightDesc::Spot { position, .. }) = d.lights.first_mut() {
            *position = position.map(|v| v * scale);
        }
        if let Placement::LookAt { origin, target, .. } = &mut d.camera.placement {
            *origin = origin.map(|v| v * scale);
            *target = target.map(|v| v * scale);
        }
        d.integrator.max_depth = 8;
        let scene = Scene::build(&d).unwrap();
        let opts = RenderOptions { spp: Some(4), threads: 0, seed: Some(1) };
        let (film, stats) = render(&scene, &opts, &NoProgress).unwrap();
        assert_eq!(stats.counters.rejected, 0, "scale {scale} roughness {rough}");
        assert!(film.develop()[0].data.iter().all(|v| v.is_finite()));
        // The records themselves.
        let mut c = Counters::default();
        let (mut light, mut covs) = (Vec::new(), Vec::new());
        for i in 0..2000u32 {
            let mut sampler = Sampler::new(SamplerKind::Independent, 9, i, 0, i);
            bdpt::light_subpath_with::<cov::SubpathTracer>(
                &scene,
                &mut light,
                &mut covs,
                4,
                &mut sampler,
                &mut c,
            );
            for r in covs.iter().flatten() {
                let cond = r.cond();
                assert!(r.surf.is_finite() && cond.a.is_finite() && r.fp.a.is_finite(), "{r:?}");
                assert!(cond.a >= 0.0 && cond.c >= 0.0 && r.fp.a >= 0.0 && r.fp.c >= 0.0);
            }
        }
    }
}

/// `auto` picks `cbdpt` for a textured scene whose point-like light is focused by a mirror,
/// `cpt` when the reflector is glossy (next-event estimation at the reflector finds the
/// light), `bdpt` when nothing is filterable, and says why.
#[test]
fn auto_picks_cbdpt_for_focused_point_lights() {
    let with_roughness = |r: f32| {
        let mut d = fig9_scene(16, IntegratorKind::Auto, ConnectionFootprint::Merged);
        if let BsdfDesc::Conductor { roughness, .. } = &mut d.materials[1].bsdf {
            *roughness = FloatInput::Value(r);
        }
        d
    };
    let scene = Scene::build(&with_roughness(0.01)).unwrap();
    assert_eq!(scene.plan.kind, IntegratorKind::Cbdpt, "{}", scene.plan.reason);
    assert!(scene.plan.reason.contains("`glossy`"), "{}", scene.plan.reason);
    let scene = Scene::build(&with_roughness(0.2)).unwrap();
    assert_eq!(scene.plan.kind, IntegratorKind::Cpt, "{}", scene.plan.reason);
    // Nothing to filter: the bidirectional integrator without covariance work.
    let mut d = with_roughness(0.01);
    d.materials[0].bsdf = BsdfDesc::Diffuse { reflectance: ColorInput::Grey(0.5) };
    let scene = Scene::build(&d).unwrap();
    assert_eq!(scene.plan.kind, IntegratorKind::Bdpt, "{}", scene.plan.reason);
    // A small area lamp above clear glass counts too; a large one does not.
    for (half, want) in [(0.05f32, IntegratorKind::Cbdpt), (1.5, IntegratorKind::Cpt)] {
        let mut d = with_roughness(0.6);
        d.lights.clear();
        d.meshes.push(quad(
            "lamp",
            [[-half, -half, 1.5], [-half, half, 1.5], [half, half, 1.5], [half, -half, 1.5]],
        ));
        let mut lamp = diffuse("lamp", 0.0);
        lamp.emission = Some(ColorInput::Grey(10.0));
        d.materials.push(lamp);
        d.instances.push(instance("lamp", "lamp", identity16()));
        d.meshes.push(uv_sphere("ball", [0.0, 0.0, 0.5], 0.3, 8, 16, false));
        let mut glass = diffuse("glass", 0.0);
        glass.bsdf = BsdfDesc::Dielectric {
            roughness: FloatInput::Value(0.0),
            ior: 1.5,
            transmittance: ColorInput::Grey(1.0),
        };
        d.materials.push(glass);
        d.instances.push(instance("ball", "glass", identity16()));
        let scene = Scene::build(&d).unwrap();
        assert_eq!(scene.plan.kind, want, "half size {half}: {}", scene.plan.reason);
    }
}

/// The re-filtered ends do not change what MIS sees: on a scene whose texture varies far
/// slower than any footprint, `cbdpt` and `bdpt` agree in every block mean.
#[test]
fn cbdpt_matches_bdpt_where_filtering_cannot_matter() {
    let res = 32;
    let mut a = fig9_scene(res, IntegratorKind::Bdpt, ConnectionFootprint::Merged);
    if let TextureDesc::Checker { checks, .. } = &mut a.textures[0] {
        *checks = [0.5, 0.5];
    }
    let mut b = a.clone();
    b.integrator.kind = IntegratorKind::Cbdpt;
    let mean = |d: &SceneDesc| {
        let mut acc = vec![0.0f64; (res * res * 3) as usize];
        let seeds = 4;
        for s in 0..seeds {
            let (_, rgb) = render_rgb(d, 16, 50 + s);
            for (x, v) in acc.iter_mut().zip(rgb) {
                *x += v as f64 / seeds as f64;
            }
        }
        acc
    };
    let (ma, mb) = (mean(&a), mean(&b));
    let (sa, sb): (f64, f64) = (ma.iter().sum(), mb.iter().sum());
    assert!((sb / sa - 1.0).abs() < 0.02, "image means {sa} vs {sb}");
    // 8×8 blocks (the checker's one edge lies inside the caustic at most).
    for by in 0..4 {
        for bx in 0..4 {
            let blk = |m: &[f64]| {
                let mut s = 0.0;
                for y in by * 8..by * 8 + 8 {
                    for x in bx * 8..bx * 8 + 8 {
                        let i = ((y * res + x) * 3) as usize;
                        s += m[i] + m[i + 1] + m[i + 2];
                    }
                }
                s
            };
            let (x, y) = (blk(&ma), blk(&mb));
            assert!((x - y).abs() <= 0.08 * x.max(y) + 0.5, "block ({bx},{by}): {x} vs {y}");
        }
    }
}

/// The footprint passes come from `cbdpt` too: its first-hit ellipses are the camera's, the
/// same as `cpt`'s for the same camera samples (the eye side of the first vertex).
#[test]
fn footprint_passes_come_from_the_eye_side() {
    let layer = |kind| {
        let d = fig9_scene(24, kind, ConnectionFootprint::Merged);
        let scene = Scene::build(&d).unwrap();
        let opts = RenderOptions { spp: Some(2), threads: 0, seed: Some(3) };
        let (film, _) = render(&scene, &opts, &NoProgress).unwrap();
        film.develop().into_iter().find(|l| l.name == "footprint0").expect("footprint0 layer").data
    };
    let (a, b) = (layer(IntegratorKind::Cpt), layer(IntegratorKind::Cbdpt));
    assert_eq!(a.len(), b.len());
    let mut seen = 0;
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        // Major and minor axes (the angle wraps).
        if k % 3 == 2 {
            continue;
        }
        assert!((x - y).abs() <= 1e-4 * x.abs().max(1e-6), "value {k}: cpt {x} vs cbdpt {y}");
        seen += (*x > 0.0) as usize;
    }
    assert!(seen > 500, "{seen} non-zero footprint values");
}

/// The covariance safeguards are counted: none fire on a clean scene, with either
/// covariance integrator.
#[test]
fn a_clean_scene_reports_no_covariance_safeguards() {
    for kind in [IntegratorKind::Cpt, IntegratorKind::Cbdpt] {
        let d = fig9_scene(24, kind, ConnectionFootprint::Merged);
        let scene = Scene::build(&d).unwrap();
        let opts = RenderOptions { spp: Some(4), threads: 0, seed: Some(2) };
        let (_, stats) = render(&scene, &opts, &NoProgress).unwrap();
        let c = &stats.counters;
        assert_eq!((c.rejected, c.psd_repairs, c.clamped), (0, 0, 0), "{kind:?}");
    }
}
