//! Lights with an extent: the sun with an angular diameter (`distant`, `angle_deg` > 0) and
//! point and spot lights with a radius (spheres). Irradiance against closed forms and an
//! independent quadrature, penumbra widths against the geometry of the sun's disk, sphere
//! lights against point lights of the same intensity, and `bdpt` (whose light subpaths start
//! on these lights) against `pt`, with the bidirectional MIS weights summing to one.

use covray_core::integrator::Counters;
use covray_core::integrator::bdpt::{self, lens::CameraModel};
use covray_core::light::Light;
use covray_core::render::{NoProgress, RenderOptions, render};
use covray_core::sampler::Sampler;
use covray_core::scene::Scene;
use covray_math::rng::Pcg32;
use covray_math::{Vec2, Vec3A};
use covray_scene::*;
use covray_testkit::batches::{rgb_of, t_quantile_two_sided};
use covray_testkit::scenes::*;
use covray_testkit::zstat::RgbImage;

const PI: f64 = std::f64::consts::PI;

fn render_rgb(desc: &SceneDesc, spp: u32, seed: u64) -> (RgbImage, RgbImage) {
    let scene = Scene::build(desc).expect("scene builds");
    let (film, stats) =
        render(&scene, &RenderOptions { spp: Some(spp), threads: 0, seed: Some(seed) }, &NoProgress).unwrap();
    assert_eq!(stats.counters.rejected, 0);
    let layers = film.develop();
    let (w, h) = (film.width as usize, film.height as usize);
    (
        RgbImage { width: w, height: h, data: rgb_of(&layers[0].data, 4) },
        RgbImage { width: w, height: h, data: layers[4].data.iter().map(|v| v / spp as f32).collect() },
    )
}

fn floor(d: &mut SceneDesc, half: f32, albedo: f32) {
    d.meshes.push(quad(
        "floor",
        [[-half, -half, 0.0], [half, -half, 0.0], [half, half, 0.0], [-half, half, 0.0]],
    ));
    d.materials.push(diffuse("floor", albedo));
    d.instances.push(instance("floor", "floor", identity16()));
}

fn sun(d: &mut SceneDesc, zenith_deg: f32, angle_deg: f32, e: f32) {
    let t = zenith_deg.to_radians();
    d.lights.push(LightDesc::Distant { direction: [t.sin(), 0.0, -t.cos()], irradiance: [e; 3], angle_deg });
}

/// A white plane under a sun of irradiance E (on a surface facing it) at zenith angle t has
/// radiance ρ E cos t / π whatever the sun's angle: the projected solid angle of a cone above
/// the horizon is π sin²θ cos t, and the radiance is E / (π sin²θ). Delta and 10° suns, facing
/// and tilted, within 1%.
#[test]
fn sun_irradiance_on_a_plane_matches_the_closed_form() {
    for (angle, zenith) in [(0.0f32, 0.0f32), (10.0, 0.0), (10.0, 30.0), (0.53, 30.0), (40.0, 20.0)] {
        let mut d = camera_scene([0.0, 0.0, 3.0], [0.0, 0.0, 0.0], 30.0, 16);
        if let Placement::LookAt { up, .. } = &mut d.camera.placement {
            *up = [0.0, 1.0, 0.0];
        }
        floor(&mut d, 50.0, 0.5);
        sun(&mut d, zenith, angle, 2.0);
        d.integrator.max_depth = 2;
        let (img, _) = render_rgb(&d, 64, 1);
        let expect = 0.5 * 2.0 * (zenith as f64).to_radians().cos() / PI;
        let got = img.mean();
        println!("sun {angle}° at {zenith}°: {got:.5} expected {expect:.5}");
        assert!((got / expect - 1.0).abs() < 0.01, "sun {angle}° at {zenith}°: {got} expected {expect}");
    }
}

/// The visible fraction of a uniform disk of unit radius cut by a line at signed distance u
/// from its centre (the part beyond the line hidden).
fn disk_visible(u: f64) -> f64 {
    let u = u.clamp(-1.0, 1.0);
    1.0 - (u.acos() - u * (1.0 - u * u).sqrt()) / PI
}

/// The 10–90% width of the edge profile of a disk of radius `r`.
fn disk_edge_width(r: f64) -> f64 {
    let solve = |f: f64| {
        let (mut lo, mut hi) = (-1.0f64, 1.0f64);
        for _ in 0..60 {
            let m = 0.5 * (lo + hi);
            if disk_visible(m) < f { lo = m } else { hi = m }
        }
        0.5 * (lo + hi)
    };
    (solve(0.9) - solve(0.1)) * r
}

/// A long bar at height h shadows the floor under a sun at 30° from the zenith. Across the
/// shadow's edge the lit fraction follows the disk of the sun projected on the floor, whose
/// half-width along the edge normal is h (tan(t + θ) − tan(t − θ)) / 2; the measured 10–90%
/// width matches it within 10% for 5° and 10° suns and is under two pixels for the delta sun.
#[test]
fn sun_penumbra_widens_with_the_angle() {
    let (h, zenith) = (1.0f64, 30.0f64);
    let x0 = 0.25 + h * zenith.to_radians().tan(); // the right edge of the shadow
    let (w, fov) = (128u32, 12.0f32);
    let half_view = 6.0 * (0.5 * fov as f64).to_radians().tan();
    let px = 2.0 * half_view / w as f64;
    let mut widths = Vec::new();
    for angle in [0.0f32, 5.0, 10.0] {
        let mut d = camera_scene([x0 as f32, 0.0, 6.0], [x0 as f32, 0.0, 0.0], fov, w);
        if let Placement::LookAt { up, .. } = &mut d.camera.placement {
            *up = [0.0, 1.0, 0.0];
        }
        d.film.height = 8;
        floor(&mut d, 20.0, 0.5);
        d.meshes.push(quad(
            "bar",
            [[-0.25, -20.0, 1.0], [0.25, -20.0, 1.0], [0.25, 20.0, 1.0], [-0.25, 20.0, 1.0]],
        ));
        d.materials.push(diffuse("bar", 0.0));
        d.instances.push(instance("bar", "bar", identity16()));
        sun(&mut d, zenith as f32, angle, 1.0);
        d.integrator.max_depth = 2;
        let (img, _) = render_rgb(&d, 256, 3);
        // Column means; x grows with the column (the camera's right is +X).
        let col: Vec<f64> = (0..w as usize)
            .map(|x| (0..8).map(|y| img.data[(y * w as usize + x) * 3] as f64).sum::<f64>() / 8.0)
            .collect();
        let lit = 0.5 * (zenith.to_radians().cos()) / PI;
        let f: Vec<f64> = col.iter().map(|c| c / lit).collect();
        let x_of = |i: f64| (i + 0.5) * px - half_view + x0;
        // The profile rises from the umbra (left) to full light (right) across x0.
        let cross = |level: f64| -> f64 {
            let i = f.iter().rposition(|&v| v < level).expect("the profile reaches the level");
            let (a, b) = (f[i], f[(i + 1).min(f.len() - 1)]);
            x_of(i as f64 + ((level - a) / (b - a)).clamp(0.0, 1.0))
        };
        let width = cross(0.9) - cross(0.1);
        let th = 0.5 * (angle as f64).to_radians();
        let t = zenith.to_radians();
        let r = 0.5 * h * ((t + th).tan() - (t - th).tan());
        let expect = disk_edge_width(r);
        println!("sun {angle}°: 10-90% width {width:.4} expected {expect:.4} (pixel {px:.4})");
        // Columns 28..48 are in the umbra (x in [0.47, 0.67]) and beyond 96 in full light.
        assert!(f[28..48].iter().all(|&v| v < 0.05), "sun {angle}°: no umbra left of the edge");
        assert!(f[96..].iter().all(|&v| (v - 1.0).abs() < 0.05), "sun {angle}°: lit side");
        if angle == 0.0 {
            assert!(width < 2.0 * px, "delta sun: edge {width} wider than two pixels");
        } else {
            assert!((width / expect - 1.0).abs() < 0.1, "sun {angle}°: width {width} expected {expect}");
        }
        widths.push(width);
    }
    assert!(widths[0] < widths[1] && widths[1] < widths[2], "{widths:?}");
}

/// Irradiance at `p` (normal `n`) from a sphere of radiance `l`, by quadrature over the part
/// of its surface that faces `p` and lies above p's horizon, `k` × 2k cells.
fn sphere_irradiance_quadrature(c: [f64; 3], r: f64, l: f64, p: [f64; 3], n: [f64; 3], k: usize) -> f64 {
    let mut e = 0.0;
    for i in 0..k {
        let th = (i as f64 + 0.5) * PI / k as f64;
        for j in 0..2 * k {
            let ph = (j as f64 + 0.5) * PI / k as f64;
            let m = [th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()];
            let q = [c[0] + r * m[0], c[1] + r * m[1], c[2] + r * m[2]];
            let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
            let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            let dl = d2.sqrt();
            let cos_r = (n[0] * d[0] + n[1] * d[1] + n[2] * d[2]) / dl;
            let cos_s = -(m[0] * d[0] + m[1] * d[1] + m[2] * d[2]) / dl;
            if cos_r > 0.0 && cos_s > 0.0 {
                let da = r * r * th.sin() * (PI / k as f64) * (PI / k as f64);
                e += l * cos_r * cos_s / d2 * da;
            }
        }
    }
    e
}

fn the_light(desc: &SceneDesc) -> (Scene, usize) {
    let scene = Scene::build(desc).unwrap();
    let i = scene.lights.iter().position(|l| matches!(l, Light::Sphere { .. })).expect("a sphere light");
    (scene, i)
}

/// Monte Carlo irradiance from next-event samples of light `i` at `p` with normal `n`.
fn nee_irradiance(scene: &Scene, i: usize, p: Vec3A, n: Vec3A, samples: u32) -> f64 {
    let mut rng = Pcg32::new(7, 1);
    let mut e = 0.0f64;
    for _ in 0..samples {
        let u = Vec2::new(rng.next_f32(), rng.next_f32());
        if let Some(ls) = scene.lights[i].sample_li(p, u, &scene.sphere, &scene.textures) {
            assert!(ls.delta && !ls.infinite && ls.pdf > 0.0);
            let on_sphere = (ls.p_light - p).normalize();
            assert!(on_sphere.dot(ls.wi) > 0.9999, "p_light lies along wi");
            e += (ls.li.y * n.dot(ls.wi).max(0.0) / ls.pdf) as f64;
        }
    }
    e / samples as f64
}

/// Sphere lights by light sampling against the quadrature of the sphere's form factor, near
/// (d = 1.2 r, so the visible cap is large) and far, facing, tilted and partly below the
/// horizon; where the sphere is wholly above the horizon the answer is also the point light's
/// I cos γ / d² (a sphere of radiance I / (π r²) has intensity I from afar, the same power).
#[test]
fn sphere_light_irradiance_matches_the_form_factor() {
    let (r, intensity) = (0.5f64, 3.0f64);
    let mut d = SceneDesc::default();
    d.lights.push(LightDesc::Point {
        position: [0.0; 3],
        intensity: [intensity as f32; 3],
        radius: r as f32,
        soft_falloff: false,
    });
    let (scene, i) = the_light(&d);
    let l = intensity / (PI * r * r);
    for (dist, tilt_deg) in
        [(0.6f64, 0.0f64), (0.6, 20.0), (1.0, 45.0), (2.0, 60.0), (5.0, 0.0), (40.0, 30.0), (1.0, 80.0)]
    {
        let p = [0.0, 0.0, -dist];
        let t = tilt_deg.to_radians();
        let n = [t.sin(), 0.0, t.cos()];
        let expect = sphere_irradiance_quadrature([0.0; 3], r, l, p, n, 600);
        let got = nee_irradiance(
            &scene,
            i,
            Vec3A::new(p[0] as f32, p[1] as f32, p[2] as f32),
            Vec3A::new(n[0] as f32, n[1] as f32, n[2] as f32),
            200_000,
        );
        let sin_a = r / dist;
        let above = t <= PI / 2.0 - sin_a.asin();
        println!(
            "d {dist} tilt {tilt_deg}: {got:.5} quadrature {expect:.5}, point {:.5}",
            intensity * t.cos() / (dist * dist)
        );
        assert!((got / expect - 1.0).abs() < 0.01, "d {dist} tilt {tilt_deg}: {got} vs {expect}");
        if above {
            let point = intensity * t.cos() / (dist * dist);
            assert!((expect / point - 1.0).abs() < 2e-3, "quadrature {expect} vs I cos/d² {point}");
        }
    }
}

/// A floor lit by a sphere light and by a point light of the same intensity renders the same
/// image (every floor point sees the whole sphere), and so does a spot with a radius where
/// every ray from the sphere to the floor lies inside the cone's inner angle: block z-tests of
/// two independent `pt` renders. The spot's cone still bounds its light.
#[test]
fn sphere_lights_conserve_the_point_lights_power() {
    for spot in [false, true] {
        let mut imgs = Vec::new();
        for radius in [0.0f32, 0.4] {
            let mut d = camera_scene([0.0, -4.0, 3.0], [0.0, 0.0, 0.0], 60.0, 24);
            // Spot: inner half-angle 50°; floor corners 35° off the axis, the sphere 11.5°
            // wide seen from the floor.
            floor(&mut d, if spot { 1.0 } else { 4.0 }, 0.6);
            d.lights.push(if spot {
                LightDesc::Spot {
                    position: [0.0, 0.0, 2.0],
                    direction: [0.0, 0.0, -1.0],
                    intensity: [3.0, 2.0, 1.0],
                    cone_angle_deg: 120.0,
                    cone_delta_deg: 10.0,
                    radius,
                    soft_falloff: false,
                }
            } else {
                LightDesc::Point {
                    position: [0.3, 0.2, 1.2],
                    intensity: [3.0, 2.0, 1.0],
                    radius,
                    soft_falloff: false,
                }
            });
            d.integrator.max_depth = 2;
            imgs.push(render_rgb(&d, 128, 5 + (radius > 0.0) as u64));
        }
        let c =
            covray_testkit::zstat::compare_blocks(&imgs[1].0, &imgs[1].1, &imgs[0].0, &imgs[0].1, 4, 1e-3);
        println!("spot {spot}: {c:?}");
        assert!(c.passed(), "spot {spot}: sphere light vs point light {c:?}");
        assert!((c.mean_ratio - 1.0).abs() < 0.01, "spot {spot}: mean ratio {}", c.mean_ratio);
    }
    // A narrow spot with a radius: a floor point 45° off its axis gets nothing.
    let mut d = SceneDesc::default();
    d.lights.push(LightDesc::Spot {
        position: [0.0, 0.0, 2.0],
        direction: [0.0, 0.0, -1.0],
        intensity: [3.0; 3],
        cone_angle_deg: 40.0,
        cone_delta_deg: 5.0,
        radius: 0.2,
        soft_falloff: false,
    });
    let (scene, i) = the_light(&d);
    let inside = nee_irradiance(&scene, i, Vec3A::ZERO, Vec3A::Z, 20_000);
    let outside = nee_irradiance(&scene, i, Vec3A::new(2.0, 0.0, 0.0), Vec3A::Z, 20_000);
    assert!((inside / (3.0 / 4.0) - 1.0).abs() < 0.01 && outside == 0.0, "{inside} {outside}");
}

/// A small box lit by every light with an extent: a 10° sun through the open top and front,
/// a sphere point light, a sphere spot light, and a dim constant sky.
fn extent_scene(res: u32) -> SceneDesc {
    let mut d = camera_scene([0.0, -3.6, 1.2], [0.0, 0.0, 0.8], 45.0, res);
    d.meshes.push(quad("floor", [[-1.5, -4.0, 0.0], [1.5, -4.0, 0.0], [1.5, 1.5, 0.0], [-1.5, 1.5, 0.0]]));
    d.meshes.push(quad("back", [[-1.5, 1.5, 0.0], [1.5, 1.5, 0.0], [1.5, 1.5, 2.5], [-1.5, 1.5, 2.5]]));
    d.meshes.push(quad("left", [[-1.5, -4.0, 0.0], [-1.5, 1.5, 0.0], [-1.5, 1.5, 2.5], [-1.5, -4.0, 2.5]]));
    d.meshes.push(uv_sphere("ball", [0.4, 0.2, 0.45], 0.45, 10, 16, true));
    d.materials.push(diffuse("white", 0.7));
    let mut metal = diffuse("metal", 0.0);
    metal.bsdf = BsdfDesc::Conductor {
        roughness: FloatInput::Value(0.3),
        anisotropy: 0.0,
        fresnel: ConductorFresnel::Schlick(ColorInput::Rgb([0.9, 0.7, 0.4])),
        multiscatter: false,
    };
    d.materials.push(metal);
    for (m, mat) in [("floor", "white"), ("back", "white"), ("left", "white"), ("ball", "metal")] {
        d.instances.push(instance(m, mat, identity16()));
    }
    d.lights.push(LightDesc::Distant {
        direction: [0.4, 0.5, -0.75],
        irradiance: [1.5, 1.3, 1.0],
        angle_deg: 10.0,
    });
    d.lights.push(LightDesc::Point {
        position: [-0.7, -0.8, 1.6],
        intensity: [0.8, 0.9, 1.0],
        radius: 0.25,
        soft_falloff: false,
    });
    d.lights.push(LightDesc::Spot {
        position: [1.1, -1.6, 2.0],
        direction: [-0.5, 0.7, -0.6],
        intensity: [3.0, 2.0, 1.5],
        cone_angle_deg: 40.0,
        cone_delta_deg: 10.0,
        radius: 0.15,
        soft_falloff: false,
    });
    d.world = WorldDesc::Constant { radiance: [0.05, 0.07, 0.1] };
    d.integrator.max_depth = 5;
    d.sampler.kind = SamplerKind::Independent;
    d
}

/// Every strategy's weight for a path, recomputed from its vertices, sums to one with the
/// sun, sphere and spot-sphere lights (the densities of their emission in `emit.rs` agree
/// with those of their light samples as the MIS routine forms them).
#[test]
fn mis_weights_sum_to_one_with_extended_lights() {
    let d = extent_scene(24);
    let scene = Scene::build(&d).unwrap();
    assert_eq!(scene.escape_lights.len(), 2, "the sun and the sky are escape lights");
    let cam = CameraModel::new(&scene.camera, &scene.film, scene.filter.radius());
    let mut c = Counters::default();
    let (mut light, mut camera, mut mis) = (Vec::new(), Vec::new(), Vec::new());
    let mut checked = 0usize;
    for i in 0..2000u32 {
        let mut sampler = Sampler::new(SamplerKind::Independent, 3, i % 24, i / 24, i);
        let p = Vec2::new(sampler.get_1d() * 24.0, sampler.get_1d() * 24.0);
        let ray = scene.camera.generate_ray(p, Vec2::splat(0.5));
        bdpt::camera_subpath(&scene, &cam, ray, &mut camera, &mut sampler, &mut c, None);
        bdpt::light_subpath(&scene, &mut light, &mut sampler, &mut c);
        for t in 1..=camera.len() {
            for s in 0..=light.len() {
                if s + t < 3 || (s == 1 && t == 1) || s + t - 1 > 5 {
                    continue;
                }
                let Some(con) =
                    bdpt::connect(&scene, &cam, &light, &camera, s, t, &mut sampler, &mut c, &mut mis)
                else {
                    continue;
                };
                let path = bdpt::full_path(&light, &camera, s, t, con.sampled.as_ref());
                let again = bdpt::resplit_weight(&scene, &cam, &path, s);
                assert!((con.w - again).abs() <= 2e-3 * con.w.max(1e-2), "s={s} t={t}: {} vs {again}", con.w);
                let sum: f64 = (0..path.len())
                    .filter(|&sp| bdpt::strategy_possible(&scene, &path, sp))
                    .map(|sp| bdpt::resplit_weight(&scene, &cam, &path, sp) as f64)
                    .sum();
                assert!((sum - 1.0).abs() < 2e-3, "s={s} t={t}: weights sum to {sum}");
                checked += 1;
            }
        }
    }
    assert!(checked > 1000, "{checked}");
}

/// `bdpt` converges to `pt` with these lights: K independent `bdpt` renders, the variance of
/// each block mean taken from their spread (light-tracing splats correlate pixels), Student's
/// t at the Šidák-corrected level, plus the whole image's mean.
#[test]
fn bdpt_matches_pt_with_extended_lights() {
    let mut d = extent_scene(16);
    d.integrator.kind = IntegratorKind::Pt;
    let (reference, ref_var) = render_rgb(&d, 2048, 1);
    d.integrator.kind = IntegratorKind::Bdpt;
    let k = 12usize;
    let imgs: Vec<RgbImage> = (0..k).map(|j| render_rgb(&d, 16, 100 + j as u64).0).collect();
    let block = 4;
    let (nbx, nby) = (reference.width / block, reference.height / block);
    let threshold = t_quantile_two_sided(covray_testkit::special::sidak(1e-3, nbx * nby * 3), (k - 1) as f64);
    let mut worst = 0.0f64;
    for by in 0..nby {
        for bx in 0..nbx {
            let ms: Vec<[f64; 3]> = imgs.iter().map(|i| i.block_mean(bx, by, block)).collect();
            let r = reference.block_mean(bx, by, block);
            let vr = ref_var.block_mean(bx, by, block);
            for ch in 0..3 {
                let m = ms.iter().map(|v| v[ch]).sum::<f64>() / k as f64;
                let var = ms.iter().map(|v| (v[ch] - m).powi(2)).sum::<f64>() / ((k - 1) * k) as f64;
                let z = (m - r[ch]) / (var + vr[ch] / (block * block) as f64 + 1e-12).sqrt();
                worst = worst.max(z.abs());
            }
        }
    }
    let means: Vec<f64> = imgs.iter().map(|i| i.mean()).collect();
    let m = means.iter().sum::<f64>() / k as f64;
    let var = means.iter().map(|v| (v - m).powi(2)).sum::<f64>() / ((k - 1) * k) as f64;
    let ratio = m / reference.mean();
    println!("bdpt vs pt: worst block |t| {worst:.2} (threshold {threshold:.2}), mean ratio {ratio:.4}");
    let t_all = (m - reference.mean()) / var.sqrt();
    assert!(t_all.abs() <= t_quantile_two_sided(1e-3, (k - 1) as f64), "image mean t = {t_all:.2}");
    assert!(worst <= threshold, "a block differs by |t| = {worst:.2} (threshold {threshold:.2})");
    assert!((ratio - 1.0).abs() < 0.02, "mean ratio {ratio}");
}

/// Light subpaths carry the lights' power: E[Le / (pdf_pos pdf_dir)] is 4π I for a sphere of
/// intensity I (radiance I/(π r²) over its projected disk and every direction), and every
/// emitted ray starts on the sphere and leaves it outward.
#[test]
fn sphere_emission_carries_the_power() {
    let mut d = SceneDesc::default();
    d.lights.push(LightDesc::Point {
        position: [1.0, 2.0, 3.0],
        intensity: [2.0; 3],
        radius: 0.3,
        soft_falloff: false,
    });
    let (scene, i) = the_light(&d);
    let mut rng = Pcg32::new(9, 3);
    let n = 100_000;
    let mut phi = 0.0f64;
    for _ in 0..n {
        let up = Vec2::new(rng.next_f32(), rng.next_f32());
        let ud = Vec2::new(rng.next_f32(), rng.next_f32());
        let es = bdpt::emit::sample_le(&scene.lights[i], up, ud, &scene.sphere, &scene.textures).unwrap();
        let rel = es.p - Vec3A::new(1.0, 2.0, 3.0);
        assert!((rel.length() - 0.3).abs() < 1e-4 && rel.dot(es.dir) >= -1e-5);
        assert_eq!(es.pdf_dir, bdpt::emit::pdf_dir(&scene.lights[i], es.dir));
        assert_eq!(es.pdf_pos, bdpt::emit::pdf_pos(&scene.lights[i]));
        phi += (es.le.y / (es.pdf_pos * es.pdf_dir)) as f64;
    }
    let phi = phi / n as f64;
    assert!((phi / (4.0 * PI * 2.0) - 1.0).abs() < 1e-3, "flux {phi}");
}

/// Soft Falloff (Blender): next-event estimation sees a disk of the light's radius facing the
/// lit point, so a facing surface at distance d receives I / (d² + r²) (the disk's form factor
/// r² / (d² + r²) times π r² radiance I / (π r²)), where the sphere gives I / d²; a tilted
/// surface gets the disk's exact form factor. Bidirectional integrators render it as the sphere
/// and say so.
#[test]
fn soft_falloff_is_a_disk_facing_the_lit_point() {
    let (i0, r) = (2.0f64, 0.5f64);
    let soft = |integrator: IntegratorKind| {
        let mut d = SceneDesc::default();
        d.integrator.kind = integrator;
        d.lights.push(LightDesc::Point {
            position: [0.0; 3],
            intensity: [i0 as f32; 3],
            radius: r as f32,
            soft_falloff: true,
        });
        d
    };
    let (scene, i) = the_light(&soft(IntegratorKind::Pt));
    for dist in [0.3f64, 1.0, 2.0, 6.0] {
        let p = Vec3A::new(0.0, 0.0, -dist as f32);
        let e = nee_irradiance(&scene, i, p, Vec3A::Z, 200_000);
        let want = i0 / (dist * dist + r * r);
        assert!((e / want - 1.0).abs() < 0.01, "d {dist}: {e} vs {want}");
    }
    // Tilted by 60°: the disk (normal towards p) seen from a plane whose normal makes 60° with
    // the axis; the form factor of a coaxial disk onto a tilted element is cos 60° times the
    // facing one when the disk stays above the element's horizon.
    let p = Vec3A::new(0.0, 0.0, -2.0);
    let n = Vec3A::new(60f32.to_radians().sin(), 0.0, 60f32.to_radians().cos());
    let e = nee_irradiance(&scene, i, p, n, 200_000);
    let want = 0.5 * i0 / (4.0 + r * r);
    assert!((e / want - 1.0).abs() < 0.01, "tilted: {e} vs {want}");
    // Bidirectional: the sphere, reported.
    let scene = Scene::build(&soft(IntegratorKind::Bdpt)).unwrap();
    assert!(scene.lights.iter().all(|l| !matches!(l, Light::Sphere { soft: true, .. })));
    assert!(scene.warnings.iter().any(|w| w.contains("Soft Falloff")), "{:?}", scene.warnings);
    let e = nee_irradiance(&scene, 0, Vec3A::new(0.0, 0.0, -1.0), Vec3A::Z, 200_000);
    assert!((e / i0 - 1.0).abs() < 0.01, "the sphere gives I/d²: {e}");
}
