//! `pt`'s ray differentials against finite differences of actual neighbour rays (issue: ray
//! differentials through a mirror and a flat glass slab; Igehy 1999). The neighbour rays are
//! traced through the real meshes with exact reflection and Snell refraction, one pixel step
//! apart (scaled by pbrt-v4's max(1/8, 1/√spp)); their hit points on the receiver give the
//! footprint ¼(∂p/∂x ∂p/∂xᵀ + ∂p/∂y ∂p/∂yᵀ) that the tracker must predict. Also: at the primary
//! hit the differential footprint equals the covariance tracer's (THEORY.md §11.3 item 3), and
//! after a rough bounce the camera-based approximation takes over.

use covray_bsdf::{Bsdf, BsdfSample, Bxdf, Diffuse, LobeFlags, WorldSample};
use covray_core::geometry::{Ray, SurfaceHit, spawn_ray};
use covray_core::integrator::footprint::{
    CovarianceTracer, Footprints, RayDifferentials, VertexFootprint, differential_scale,
};
use covray_core::material::Material;
use covray_core::scene::Scene;
use covray_math::frame::{reflect, refract};
use covray_math::sym::Sym2;
use covray_math::{DVec3, Rgb, Vec2, Vec3A};
use covray_scene::SceneDesc;
use covray_testkit::scenes::{camera_scene, diffuse, instance, quad, scale_translate, uv_sphere};
use covray_testkit::trace::{dv, facing};

/// What happens at each vertex of the test paths.
#[derive(Clone, Copy)]
enum Event {
    Mirror,
    /// Refraction into a medium of relative index η_t/η_i.
    Refract(f32),
}

fn next_dir(hit: &SurfaceHit, d: Vec3A, e: Event) -> Option<Vec3A> {
    match e {
        Event::Mirror => Some(reflect(-d, hit.ns)),
        Event::Refract(eta) => refract(-d, hit.ns, eta).map(|(w, _)| w),
    }
}

fn trace(scene: &Scene, p: Vec2, events: &[Event]) -> Option<Vec<(SurfaceHit, Vec3A)>> {
    let mut ray: Ray = scene.camera.generate_ray(p, Vec2::splat(0.5));
    let mut out = Vec::new();
    for k in 0..=events.len() {
        let d = ray.d.normalize();
        let hit = facing(scene.intersect(&ray)?, d);
        out.push((hit, d));
        if k == events.len() {
            break;
        }
        let wi = next_dir(&hit, d, events[k])?;
        ray = spawn_ray(hit.p, hit.p_err, hit.ng, wi);
    }
    Some(out)
}

/// Runs a tracker along the central path through `p`; footprints at every vertex.
fn run<F: Footprints>(scene: &Scene, p: Vec2, events: &[Event], spp: u32) -> Vec<VertexFootprint> {
    let path = trace(scene, p, events).expect("central path");
    let mut t = F::start(&scene.camera, p, path[0].1, spp);
    let mut out = Vec::new();
    for (k, (hit, d)) in path.iter().enumerate() {
        out.push(t.at_hit(*d, hit).expect("footprint"));
        if k == events.len() {
            break;
        }
        let wi = next_dir(hit, *d, events[k]).unwrap();
        let bxdf: Bxdf = Diffuse::new(Rgb::ONE).into();
        let bsdf = Bsdf::new(Material::shading_frame(hit), hit.ng, bxdf);
        let (flags, eta) = match events[k] {
            Event::Mirror => (LobeFlags::SPECULAR_REFLECTION, 1.0),
            Event::Refract(e) => (LobeFlags::SPECULAR_TRANSMISSION, e),
        };
        let local = bsdf.frame.to_local(wi);
        let ws = WorldSample { local: BsdfSample { f: Rgb::ONE, wi: local, pdf: 1.0, flags, eta }, wi };
        t.scatter(hit, &bsdf, *d, &ws);
    }
    out
}

/// The footprint of finite differences at the last vertex, in `f`'s tangent basis.
fn finite_difference(scene: &Scene, p: Vec2, events: &[Event], vf: &VertexFootprint, k: f64) -> Sym2 {
    let end = |q: Vec2| dv(trace(scene, q, events).expect("neighbour path").last().unwrap().0.p);
    let h = 0.05f32;
    let dx = (end(p + Vec2::new(h, 0.0)) - end(p - Vec2::new(h, 0.0))) * (k / (2.0 * h as f64));
    let dy = (end(p + Vec2::new(0.0, h)) - end(p - Vec2::new(0.0, h))) * (k / (2.0 * h as f64));
    let t = |v: DVec3| [v.dot(vf.frame.t1), v.dot(vf.frame.t2)];
    let (a, b) = (t(dx), t(dy));
    Sym2 {
        a: 0.25 * (a[0] * a[0] + b[0] * b[0]),
        b: 0.25 * (a[0] * a[1] + b[0] * b[1]),
        c: 0.25 * (a[1] * a[1] + b[1] * b[1]),
    }
}

fn rel(a: &Sym2, b: &Sym2) -> f64 {
    let scale = a.a.abs().max(a.c.abs()).max(b.a.abs()).max(b.c.abs());
    ((a.a - b.a).abs().max((a.b - b.b).abs()).max((a.c - b.c).abs())) / scale
}

fn build(d: &SceneDesc) -> Scene {
    Scene::build(d).expect("test scene")
}

fn mirror_scene(curved: bool) -> Scene {
    let mut d = camera_scene([0.0, -4.0, 2.0], [0.0, 0.0, 0.3], 30.0, 96);
    if curved {
        d.meshes.push(uv_sphere("mirror", [0.0, 0.0, -0.7], 1.0, 512, 1024, false));
    } else {
        // A mirror tilted about x.
        d.meshes
            .push(quad("mirror", [[-3.0, -3.0, -0.4], [3.0, -3.0, -0.4], [3.0, 3.0, 0.6], [-3.0, 3.0, 0.6]]));
    }
    d.meshes.push(quad("wall", [[-9.0, 4.0, -9.0], [-9.0, 4.0, 9.0], [9.0, 4.0, 9.0], [9.0, 4.0, -9.0]]));
    d.materials.push(diffuse("m", 0.5));
    for m in ["mirror", "wall"] {
        d.instances.push(instance(m, "m", scale_translate(1.0, [0.0; 3])));
    }
    build(&d)
}

fn slab_scene() -> Scene {
    let mut d = camera_scene([0.5, -3.0, 2.5], [0.0, 0.0, 0.0], 30.0, 96);
    let s = 6.0;
    d.meshes.push(quad("top", [[-s, -s, 0.0], [s, -s, 0.0], [s, s, 0.0], [-s, s, 0.0]]));
    d.meshes.push(quad("bottom", [[-s, -s, -0.5], [s, -s, -0.5], [s, s, -0.5], [-s, s, -0.5]]));
    d.meshes.push(quad("floor", [[-s, -s, -2.0], [s, -s, -2.0], [s, s, -2.0], [-s, s, -2.0]]));
    d.materials.push(diffuse("m", 0.5));
    for m in ["top", "bottom", "floor"] {
        d.instances.push(instance(m, "m", scale_translate(1.0, [0.0; 3])));
    }
    build(&d)
}

#[test]
fn differentials_through_mirrors_and_a_glass_slab_match_neighbour_rays() {
    let cases: Vec<(&str, Scene, Vec<Event>)> = vec![
        ("flat mirror", mirror_scene(false), vec![Event::Mirror]),
        ("curved mirror", mirror_scene(true), vec![Event::Mirror]),
        ("glass slab", slab_scene(), vec![Event::Refract(1.5), Event::Refract(1.0 / 1.5)]),
    ];
    for (name, scene, events) in cases {
        for (p, spp) in [(Vec2::new(48.3, 47.6), 1u32), (Vec2::new(41.5, 52.25), 16)] {
            let fps = run::<RayDifferentials>(&scene, p, &events, spp);
            let last = fps.last().unwrap();
            let want = finite_difference(&scene, p, &events, last, differential_scale(spp));
            let e = rel(&last.fp, &want);
            println!("{name} at {p:?}, spp {spp}: predicted {:?}, neighbours {want:?}, rel {e:.2e}", last.fp);
            // The tessellated sphere's normal field is piecewise: neighbour rays that straddle
            // facets limit the agreement there, hence the fine tessellation (observed: ≤ 8e-4).
            assert!(e < 2e-3, "{name}: predicted {:?} vs neighbour rays {want:?} (rel {e:.2e})", last.fp);
        }
    }
}

#[test]
fn primary_hit_differentials_equal_the_covariance_footprint() {
    let scene = slab_scene();
    for (p, spp) in [(Vec2::new(48.0, 48.0), 1u32), (Vec2::new(5.5, 90.0), 4), (Vec2::new(90.0, 3.0), 256)] {
        let a = run::<RayDifferentials>(&scene, p, &[], spp)[0];
        let b = run::<CovarianceTracer>(&scene, p, &[], spp)[0];
        let e = rel(&a.fp, &b.fp);
        assert!(
            e < 1e-6,
            "differentials {:?} vs covariance {:?} at {p:?} spp {spp} (rel {e:.2e})",
            a.fp,
            b.fp
        );
    }
}

#[test]
fn after_a_rough_bounce_the_camera_approximation_takes_over() {
    // pbrt-v4 Approximate_dp_dxy: after a diffuse bounce the footprint at a point is the
    // camera's smallest pixel cone at that point's distance, whatever the path did before.
    let scene = slab_scene();
    let path = trace(&scene, Vec2::new(48.0, 48.0), &[]).unwrap();
    let (hit, d) = path[0];
    let mut t = RayDifferentials::start(&scene.camera, Vec2::new(48.0, 48.0), d, 1);
    t.at_hit(d, &hit);
    let bxdf: Bxdf = Diffuse::new(Rgb::ONE).into();
    let bsdf = Bsdf::new(Material::shading_frame(&hit), hit.ng, bxdf);
    let wi = Vec3A::new(0.3, 0.2, 0.9).normalize();
    let ws = WorldSample {
        local: BsdfSample {
            f: Rgb::ONE,
            wi: bsdf.frame.to_local(wi),
            pdf: 1.0,
            flags: LobeFlags::DIFFUSE_REFLECTION,
            eta: 1.0,
        },
        wi,
    };
    t.scatter(&hit, &bsdf, d, &ws);
    // A point straight ahead of the camera, seen face-on: the footprint is isotropic-ish with
    // σ = ½ · distance · smallest pixel angle.
    let mut far = hit;
    let cam = &scene.camera;
    far.p = cam.position + cam.forward * 10.0;
    far.ns = -cam.forward;
    far.ng = -cam.forward;
    far.dpdu = Vec3A::ZERO;
    far.tangent = Vec3A::ZERO;
    let fp = t.at_hit(cam.forward, &far).unwrap().fp;
    let a = cam.min_pixel_angle();
    let want = [0.25 * (10.0 * a[0]).powi(2), 0.25 * (10.0 * a[1]).powi(2)];
    let (l0, l1, _) = fp.eigen();
    let (w0, w1) = (want[0].max(want[1]), want[0].min(want[1]));
    assert!((l0 / w0 - 1.0).abs() < 1e-3 && (l1 / w1 - 1.0).abs() < 1e-3, "{fp:?} vs {want:?}");
}
