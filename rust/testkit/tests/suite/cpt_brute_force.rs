//! The covariance tracer's predicted footprints against brute force (the paper's Fig. 8,
//! THEORY.md §11.3 item 4): many rays through one pixel's filter are traced through real
//! intersections with glossy surfaces to the second and third vertex, and the empirical
//! covariance of their hit points in the tangent plane is compared with the footprint that
//! `CovarianceTracer` predicts along the central path.
//!
//! The brute force is independent of the covariance algebra: it samples the pixel Gaussian
//! (σ = 0.5 px, one stratum), intersects the actual meshes (a plane pair, and a tessellated
//! sphere whose curvature comes from interpolated vertex normals), and reflects about
//! perturbed microfacet normals. The microfacet slopes are drawn from the Gaussian that the
//! covariance model assigns to a GGX lobe of width α (variance α²/4 per axis, its
//! peak-curvature match, THEORY.md §4.2): what is tested is the propagation (travel,
//! projection at oblique incidence, curvature, reflection and the slope → direction map
//! g_h = 2 cos θ_h), not GGX's heavy tails, which no Gaussian footprint represents.
//!
//! Tolerances (the issue's): principal axes within 15%, orientation within 10° where the
//! footprint is anisotropic. Controls show the comparison can fail: dropping the curvature or
//! halving g_h moves the prediction outside the tolerance.

use covray_bsdf::{Bsdf, BsdfSample, Bxdf, Conductor, ConductorFresnel, LobeFlags, WorldSample};
use covray_core::geometry::{Ray, SurfaceHit, spawn_ray};
use covray_core::integrator::footprint::{CovarianceTracer, Footprints, VertexFootprint};
use covray_core::material::Material;
use covray_core::scene::Scene;
use covray_math::frame::reflect;
use covray_math::rng::Pcg32;
use covray_math::sym::Sym2;
use covray_math::{DVec3, Rgb, Vec2, Vec3A};
use covray_scene::SceneDesc;
use covray_testkit::scenes::{camera_scene, diffuse, instance, quad, uv_sphere};
use covray_testkit::trace::{dv, facing};

const SIGMA_PX: f32 = 0.5;
const RES: u32 = 64;

/// Standard normal pair (Box–Muller).
fn gauss2(rng: &mut Pcg32) -> (f32, f32) {
    let u1 = rng.next_f32().max(1e-12);
    let u2 = rng.next_f32();
    let r = (-2.0 * u1.ln()).sqrt();
    let (s, c) = (std::f32::consts::TAU * u2).sin_cos();
    (r * c, r * s)
}

fn conductor_bsdf(hit: &SurfaceHit, alpha: f32) -> Bsdf {
    let bxdf: Bxdf = Conductor::new(alpha, alpha, ConductorFresnel::Schlick(Rgb::ONE)).into();
    Bsdf::new(Material::shading_frame(hit), hit.ng, bxdf)
}

/// Reflection of propagation direction `d` about the microfacet normal with slopes `m` in the
/// hit's shading frame (m = 0: the mirror direction).
fn reflect_about(hit: &SurfaceHit, d: Vec3A, m: (f32, f32)) -> Vec3A {
    let f = Material::shading_frame(hit);
    let h = f.from_local(Vec3A::new(-m.0, -m.1, 1.0).normalize());
    reflect(-d, h)
}

/// One scene of the test: the camera, and the glossy width of each vertex on the way.
struct Setup {
    scene: Scene,
    pixel: Vec2,
    alphas: Vec<f32>,
}

/// Traces the path through raster point `p` with slopes `m[k]` at glossy vertex k; returns
/// the hits.
fn trace(s: &Setup, p: Vec2, m: &[(f32, f32)]) -> Option<Vec<(SurfaceHit, Vec3A)>> {
    let mut ray: Ray = s.scene.camera.generate_ray(p, Vec2::splat(0.5));
    let mut out = Vec::new();
    for k in 0..=s.alphas.len() {
        let d = ray.d.normalize();
        let hit = facing(s.scene.intersect(&ray)?, d);
        out.push((hit, d));
        if k == s.alphas.len() {
            break;
        }
        let wi = reflect_about(&hit, d, m[k]);
        if wi.dot(hit.ng) <= 0.0 {
            return None;
        }
        ray = spawn_ray(hit.p, hit.p_err, hit.ng, wi);
    }
    Some(out)
}

/// The footprints the covariance tracer predicts at every vertex of the central path. With
/// `curvature` false the normal derivatives are dropped; `g_scale` scales the lobe (controls).
fn predict(s: &Setup, curvature: bool, g_scale: f32) -> Vec<VertexFootprint> {
    let central = trace(s, s.pixel, &vec![(0.0, 0.0); s.alphas.len()]).expect("central path");
    let cam = &s.scene.camera;
    let mut t = CovarianceTracer::start(cam, s.pixel, central[0].1, 1);
    let mut out = Vec::new();
    for (k, (hit, d)) in central.iter().enumerate() {
        let mut hit = *hit;
        if !curvature {
            hit.dndu = Vec3A::ZERO;
            hit.dndv = Vec3A::ZERO;
        }
        out.push(t.at_hit(*d, &hit).expect("footprint"));
        if k == s.alphas.len() {
            break;
        }
        let a = s.alphas[k] * g_scale;
        let bsdf = conductor_bsdf(&hit, a);
        let wi = reflect_about(&hit, *d, (0.0, 0.0));
        let local = bsdf.frame.to_local(wi);
        let ws = WorldSample {
            local: BsdfSample {
                f: Rgb::ONE,
                wi: local,
                pdf: 1.0,
                flags: LobeFlags::GLOSSY_REFLECTION,
                eta: 1.0,
            },
            wi,
        };
        t.scatter(&hit, &bsdf, *d, &ws);
    }
    out
}

/// The empirical covariance of the hit points at every vertex, in the tangent frames of the
/// central path's vertices.
fn brute_force(s: &Setup, frames: &[VertexFootprint], centers: &[DVec3], n: usize) -> Vec<Sym2> {
    let mut rng = Pcg32::new(7, 11);
    let k = frames.len();
    let mut sums = vec![[0.0f64; 5]; k];
    let mut count = 0usize;
    for _ in 0..n {
        let (gx, gy) = gauss2(&mut rng);
        let p = s.pixel + Vec2::new(gx, gy) * SIGMA_PX;
        let m: Vec<(f32, f32)> = s
            .alphas
            .iter()
            .map(|a| {
                let (x, y) = gauss2(&mut rng);
                (x * a / 2.0, y * a / 2.0)
            })
            .collect();
        let Some(path) = trace(s, p, &m) else { continue };
        count += 1;
        for (v, (hit, _)) in path.iter().enumerate() {
            let q = dv(hit.p) - centers[v];
            let (x, y) = (q.dot(frames[v].frame.t1), q.dot(frames[v].frame.t2));
            let acc = &mut sums[v];
            acc[0] += x;
            acc[1] += y;
            acc[2] += x * x;
            acc[3] += x * y;
            acc[4] += y * y;
        }
    }
    assert!(count > n * 99 / 100, "too many brute-force paths lost: {count} of {n}");
    sums.iter()
        .map(|a| {
            let c = count as f64;
            let (mx, my) = (a[0] / c, a[1] / c);
            Sym2 { a: a[2] / c - mx * mx, b: a[3] / c - mx * my, c: a[4] / c - my * my }
        })
        .collect()
}

/// Relative error of the principal axes and the orientation error (degrees; 0 when the
/// empirical footprint is nearly round, where orientation is meaningless).
fn compare(pred: &Sym2, emp: &Sym2) -> (f64, f64, f64) {
    let (p0, p1, pphi) = pred.eigen();
    let (e0, e1, ephi) = emp.eigen();
    let r0 = (p0.sqrt() / e0.sqrt() - 1.0).abs();
    let r1 = (p1.sqrt() / e1.sqrt() - 1.0).abs();
    let mut dphi = (pphi - ephi).to_degrees().rem_euclid(180.0);
    if dphi > 90.0 {
        dphi = 180.0 - dphi;
    }
    let aniso = (e0 / e1).sqrt();
    (r0, r1, if aniso > 1.15 { dphi } else { 0.0 })
}

fn setups(alpha: f32) -> Vec<(&'static str, Setup)> {
    let big = 8.0;
    let mut out = Vec::new();
    // Two glossy planes (floor, then a wall), then a receiving panel: vertices 2 and 3.
    let mut d: SceneDesc = camera_scene([0.0, -4.0, 2.0], [0.0, 0.0, 0.0], 30.0, RES);
    d.meshes.push(quad("floor", [[-big, -big, 0.0], [big, -big, 0.0], [big, big, 0.0], [-big, big, 0.0]]));
    d.meshes.push(quad("wall", [[-big, 3.0, -big], [-big, 3.0, big], [big, 3.0, big], [big, 3.0, -big]]));
    d.meshes.push(quad("panel", [[-7.0, 1.0, 0.9], [7.0, 1.0, 0.9], [7.0, 1.0, 7.0], [-7.0, 1.0, 7.0]]));
    d.materials.push(diffuse("m", 0.5));
    for m in ["floor", "wall", "panel"] {
        d.instances.push(instance(m, "m", covray_testkit::scenes::scale_translate(1.0, [0.0; 3])));
    }
    let scene = Scene::build(&d).expect("planes scene");
    out.push((
        "planes",
        Setup {
            scene,
            pixel: Vec2::new(RES as f32 / 2.0 + 3.3, RES as f32 / 2.0 - 2.1),
            alphas: vec![alpha, alpha],
        },
    ));
    // A glossy sphere seen at about 30° incidence, a glossy ceiling, then the floor.
    let mut d: SceneDesc = camera_scene([0.0, -5.0, 1.5], [0.0, 0.0, 1.5], 30.0, RES);
    d.meshes.push(uv_sphere("ball", [0.0, 0.0, 1.0], 1.0, 384, 768, false));
    d.meshes.push(quad("ceiling", [[-big, -big, 4.0], [-big, big, 4.0], [big, big, 4.0], [big, -big, 4.0]]));
    d.meshes.push(quad("floor", [[-big, -big, 0.0], [big, -big, 0.0], [big, -1.2, 0.0], [-big, -1.2, 0.0]]));
    d.materials.push(diffuse("m", 0.5));
    for m in ["ball", "ceiling", "floor"] {
        d.instances.push(instance(m, "m", covray_testkit::scenes::scale_translate(1.0, [0.0; 3])));
    }
    let scene = Scene::build(&d).expect("sphere scene");
    out.push((
        "sphere",
        Setup {
            scene,
            pixel: Vec2::new(RES as f32 / 2.0 + 1.7, RES as f32 / 2.0 + 0.6),
            alphas: vec![alpha, alpha],
        },
    ));
    out
}

#[test]
fn predicted_footprints_match_brute_force_at_the_second_and_third_vertex() {
    for alpha in [0.02f32, 0.06] {
        for (name, s) in setups(alpha) {
            let pred = predict(&s, true, 1.0);
            let central = trace(&s, s.pixel, &vec![(0.0, 0.0); s.alphas.len()]).unwrap();
            let centers: Vec<DVec3> = central.iter().map(|(h, _)| dv(h.p)).collect();
            let emp = brute_force(&s, &pred, &centers, 60_000);
            for v in 1..pred.len() {
                let (r0, r1, dphi) = compare(&pred[v].fp, &emp[v]);
                println!("{name} α={alpha} vertex {}: axes {r0:.3} {r1:.3}, angle {dphi:.1}°", v + 1);
                assert!(
                    r0 < 0.15 && r1 < 0.15 && dphi < 10.0,
                    "{name} α={alpha} vertex {}: predicted {:?} vs brute force {:?} (axes off by {r0:.3}, {r1:.3}; angle {dphi:.1}°)",
                    v + 1,
                    pred[v].fp,
                    emp[v]
                );
            }
        }
    }
}

#[test]
fn the_comparison_fails_without_curvature_or_with_a_wrong_lobe_scale() {
    // Controls: each injected error must be caught somewhere by the 15% / 10° criterion.
    let alpha = 0.02f32;
    for (name, s) in setups(alpha) {
        let good = predict(&s, true, 1.0);
        let central = trace(&s, s.pixel, &[(0.0, 0.0), (0.0, 0.0)]).unwrap();
        let centers: Vec<DVec3> = central.iter().map(|(h, _)| dv(h.p)).collect();
        let emp = brute_force(&s, &good, &centers, 60_000);
        let fails = |pred: &[VertexFootprint]| {
            (1..pred.len()).any(|v| {
                let (r0, r1, dphi) = compare(&pred[v].fp, &emp[v]);
                r0 >= 0.15 || r1 >= 0.15 || dphi >= 10.0
            })
        };
        assert!(!fails(&good), "{name}: the correct prediction must pass");
        if name == "sphere" {
            // Curvature dominates on the small sphere.
            assert!(fails(&predict(&s, false, 1.0)), "a flat-shaded sphere must not pass for a curved one");
        } else {
            // The lobe dominates on the planes.
            assert!(fails(&predict(&s, true, 0.5)), "half the lobe width must not pass");
        }
    }
}
