//! Renders with known answers for the orthographic camera, texture placement (rotation,
//! per-axis and black wrap, scale/bias), UDIM sets, opacity, and checker edges filtered under
//! sub-check footprints.
//!
//! Most scenes are seen by an orthographic camera looking straight down at a 2 × 2 plane it
//! frames exactly, so pixel (i, j) sees the uv square [i/N, (i+1)/N] × [1 − (j+1)/N, 1 − j/N]:
//! textures aligned with pixels give exact per-pixel values with point lookups.

use covray_core::render::{NoProgress, RenderOptions, render};
use covray_core::scene::Scene;
use covray_scene::*;
use covray_testkit::scenes::{diffuse, instance, quad, scale_translate};

const N: u32 = 16;

/// An orthographic camera `height` above the plane z = 0, framing [−1, 1]² (image up = +y).
fn ortho_camera(height: f32) -> CameraDesc {
    CameraDesc {
        placement: Placement::LookAt { origin: [0.0, 0.0, height], target: [0.0; 3], up: [0.0, 1.0, 0.0] },
        projection: Projection::Orthographic,
        ortho_size: 2.0,
        fov_axis: FovAxis::X,
        ..CameraDesc::default()
    }
}

/// The 2 × 2 plane (uv [0, 1]²) with material `m`, seen by `camera`.
fn plane_scene(camera: CameraDesc, m: MaterialDesc) -> SceneDesc {
    let mut d = SceneDesc {
        camera,
        film: FilmDesc { width: N, height: N, filter: FilterDesc::Box { radius: 0.5 }, crop: None },
        ..SceneDesc::default()
    };
    d.integrator.filter_textures = false;
    d.integrator.max_depth = 1;
    d.sampler.spp = 4;
    d.meshes.push(quad("plane", [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]]));
    d.instances.push(instance("plane", &m.name, scale_translate(1.0, [0.0; 3])));
    d.materials.push(m);
    d
}

fn self_lit(texture: &str) -> MaterialDesc {
    let mut m = diffuse("lit", 0.0);
    m.emission = Some(ColorInput::Texture { texture: texture.into(), scale: [1.0; 3], bias: [0.0; 3] });
    m
}

fn inline(w: u32, h: u32, data: Vec<f32>) -> ImageSource {
    ImageSource::Inline { width: w, height: h, channels: 1, data }
}

fn image(name: &str, source: ImageSource) -> TextureDesc {
    TextureDesc::Image {
        name: name.into(),
        source,
        color_space: ColorSpace::Linear,
        filter: TexFilter::Nearest,
        wrap: WrapMode::Repeat,
        wrap_v: None,
        uv_scale: [1.0; 2],
        uv_rotation_deg: 0.0,
        uv_offset: [0.0; 2],
    }
}

/// The developed layer `name`: (channels, data).
fn layer(d: &SceneDesc, name: &str, seed: u64) -> (usize, Vec<f32>) {
    let s = Scene::build(d).expect("scene");
    let opts = RenderOptions { spp: None, threads: 0, seed: Some(seed) };
    let (film, _) = render(&s, &opts, &NoProgress).expect("render");
    let l = film.develop().into_iter().find(|l| l.name == name).unwrap_or_else(|| panic!("no {name} layer"));
    (l.channels.len(), l.data)
}

/// Channel 0 of `name` per pixel, row 0 at the top.
fn red(d: &SceneDesc, name: &str) -> Vec<f32> {
    let (c, data) = layer(d, name, 1);
    data.chunks_exact(c).map(|p| p[0]).collect()
}

#[test]
fn orthographic_view_frames_a_fixed_rectangle() {
    // A checker of 8 × 8 squares over the plane: two pixels per square.
    let mut d = plane_scene(ortho_camera(3.0), self_lit("c"));
    d.textures.push(TextureDesc::Checker {
        name: "c".into(),
        color0: [0.25; 3],
        color1: [1.0; 3],
        checks: [8.0, 8.0],
    });
    let img = red(&d, "beauty");
    for j in 0..N as usize {
        for i in 0..N as usize {
            // uv square of the pixel: column i / 2, row (from the bottom) (N − 1 − j) / 2.
            let want = if (i / 2 + (N as usize - 1 - j) / 2).is_multiple_of(2) { 0.25 } else { 1.0 };
            assert_eq!(img[j * N as usize + i], want, "pixel ({i}, {j})");
        }
    }
    // The same from ten times farther: parallel rays see the same rectangle.
    let mut far = d.clone();
    far.camera = ortho_camera(30.0);
    assert_eq!(red(&far, "beauty"), img);
}

#[test]
fn orthographic_footprint_is_half_a_pixel_at_every_distance() {
    let mut d = plane_scene(ortho_camera(1.0), self_lit("c"));
    d.textures.push(TextureDesc::Checker {
        name: "c".into(),
        color0: [0.0; 3],
        color1: [1.0; 3],
        checks: [8.0; 2],
    });
    d.integrator.kind = IntegratorKind::Cpt;
    d.integrator.filter_textures = true;
    d.sampler.spp = 1;
    // σ = ½ pixel: 0.5 · 2 / N scene units, as major and minor axes, whatever the distance.
    let sigma = 0.5 * 2.0 / N as f32;
    // `pt`'s ray differentials give the same first-hit footprint (spatial pixel steps).
    for kind in [IntegratorKind::Cpt, IntegratorKind::Pt] {
        d.integrator.kind = kind;
        for h in [1.0, 8.0] {
            d.camera = ortho_camera(h);
            let (c, fp) = layer(&d, "footprint0", 3);
            for p in fp.chunks_exact(c) {
                let ok = (p[0] / sigma - 1.0).abs() < 1e-3 && (p[1] / sigma - 1.0).abs() < 1e-3;
                assert!(ok, "{kind:?}: {p:?} at {h}");
            }
        }
    }
    d.integrator.kind = IntegratorKind::Cpt;
    // A perspective camera's footprint grows with the distance instead.
    let persp = |h: f32| CameraDesc {
        placement: Placement::LookAt { origin: [0.0, 0.0, h], target: [0.0; 3], up: [0.0, 1.0, 0.0] },
        fov_deg: 10.0,
        ..CameraDesc::default()
    };
    d.camera = persp(1.0);
    let near = layer(&d, "footprint0", 3).1[0];
    d.camera = persp(2.0);
    let far = layer(&d, "footprint0", 3).1[0];
    assert!((far / near - 2.0).abs() < 0.02, "{near} {far}");
}

#[test]
fn bdpt_refuses_an_orthographic_camera() {
    let mut d = plane_scene(ortho_camera(1.0), diffuse("m", 0.5));
    d.integrator.kind = IntegratorKind::Bdpt;
    let e = Scene::build(&d).err().expect("bdpt must be refused").to_string();
    assert!(e.contains("/integrator/type") && e.contains("orthographic"), "{e}");
}

#[test]
fn rotated_placement_black_wrap_and_colour_bias() {
    // A 2 × 1 texture (left 0.2, right 0.6) rotated 90° about the origin then moved by (1, 0):
    // st = (1 − v, u), so the left texel shows where v > ½ (the image's top half).
    let mut m = diffuse("m", 0.0);
    m.bsdf = BsdfDesc::Diffuse {
        reflectance: ColorInput::Texture { texture: "t".into(), scale: [0.5; 3], bias: [0.25; 3] },
    };
    let mut d = plane_scene(ortho_camera(2.0), m);
    d.integrator.max_depth = 2; // the albedo pass is written where the BSDF is evaluated
    let mut t = image("t", inline(2, 1, vec![0.2, 0.6]));
    if let TextureDesc::Image { uv_rotation_deg, uv_offset, .. } = &mut t {
        *uv_rotation_deg = 90.0;
        *uv_offset = [1.0, 0.0];
    }
    d.textures.push(t);
    let albedo = red(&d, "albedo");
    let n = N as usize;
    for j in 0..n {
        // 0.5 · texel + 0.25.
        let want = if j < n / 2 { 0.35 } else { 0.55 };
        for i in 0..n {
            assert!((albedo[j * n + i] - want).abs() < 1e-6, "pixel ({i}, {j}): {}", albedo[j * n + i]);
        }
    }
    // Per-axis wrap: uv × 2, u repeats, v is black above 1 (the top half of the image).
    let mut t = image("t", inline(2, 1, vec![0.2, 0.6]));
    if let TextureDesc::Image { uv_scale, wrap_v, .. } = &mut t {
        *uv_scale = [2.0, 2.0];
        *wrap_v = Some(WrapMode::Black);
    }
    d.textures[0] = t;
    let albedo = red(&d, "albedo");
    for j in 0..n {
        for i in 0..n {
            let texel = if j < n / 2 {
                0.0
            } else if (i % (n / 2)) < n / 4 {
                0.2
            } else {
                0.6
            };
            let want = 0.5 * texel + 0.25;
            assert!((albedo[j * n + i] - want).abs() < 1e-6, "pixel ({i}, {j}): {}", albedo[j * n + i]);
        }
    }
}

#[test]
fn udim_tiles_render_side_by_side_with_the_missing_value_elsewhere() {
    // uv × 2 covers tiles 1001, 1002 (bottom row) and 1011, 1012 (top row); 1011 is absent.
    let tile = |t: u32, w: u32, v: f32| UdimTile { tile: t, source: inline(w, w, vec![v; (w * w) as usize]) };
    let mut d = plane_scene(ortho_camera(2.0), self_lit("u"));
    d.textures.push(TextureDesc::Udim {
        name: "u".into(),
        tiles: vec![tile(1001, 4, 0.2), tile(1002, 16, 0.8), tile(1012, 1, 0.1)],
        color_space: ColorSpace::Linear,
        filter: TexFilter::Ewa,
        missing: [0.5, 0.5, 0.5, 1.0],
        uv_scale: [2.0, 2.0],
        uv_rotation_deg: 0.0,
        uv_offset: [0.0, 0.0],
    });
    let img = red(&d, "beauty");
    let n = N as usize;
    for j in 0..n {
        for i in 0..n {
            let want = match (i < n / 2, j < n / 2) {
                (true, false) => 0.2,
                (false, false) => 0.8,
                (true, true) => 0.5,
                (false, true) => 0.1,
            };
            assert!((img[j * n + i] - want).abs() < 1e-6, "pixel ({i}, {j}): {}", img[j * n + i]);
        }
    }
}

#[test]
fn fractional_opacity_lets_the_background_through() {
    // A black plane of coverage ¼ filling the view, in front of a white world: ¾ gets through.
    let mut m = diffuse("m", 0.0);
    m.opacity = Some(FloatInput::Value(0.25));
    let mut d = plane_scene(ortho_camera(1.0), m);
    d.world = WorldDesc::Constant { radiance: [1.0; 3] };
    d.integrator.max_depth = 4;
    d.sampler.spp = 256;
    let img = red(&d, "beauty");
    let mean = img.iter().map(|v| *v as f64).sum::<f64>() / img.len() as f64;
    // 256 × 256 Bernoulli(¾) samples: σ ≈ 0.0017.
    assert!((mean - 0.75).abs() < 0.01, "{mean}");
    // Opaque: nothing gets through.
    d.materials[0].opacity = Some(FloatInput::Value(1.0));
    assert!(red(&d, "beauty").iter().all(|v| *v == 0.0));
}

#[test]
fn cutout_opacity_is_exact_per_pixel() {
    // Coverage from a checker (0 or 1 in 8 × 8 squares), threshold ½: the holes show the
    // white world exactly, the rest is the black plane.
    let mut m = diffuse("m", 0.0);
    m.opacity = Some(FloatInput::Texture { texture: "c".into(), channel: 0, scale: 1.0, bias: 0.0 });
    m.opacity_threshold = 0.5;
    let mut d = plane_scene(ortho_camera(1.0), m);
    d.textures.push(TextureDesc::Checker {
        name: "c".into(),
        color0: [0.0; 3],
        color1: [1.0; 3],
        checks: [8.0; 2],
    });
    d.world = WorldDesc::Constant { radiance: [1.0; 3] };
    d.integrator.max_depth = 4;
    let img = red(&d, "beauty");
    let n = N as usize;
    for j in 0..n {
        for i in 0..n {
            let hole = (i / 2 + (n - 1 - j) / 2).is_multiple_of(2);
            assert_eq!(img[j * n + i], if hole { 1.0 } else { 0.0 }, "pixel ({i}, {j})");
        }
    }
}

/// A plane lit by a low sun through a blocker of coverage α that the camera does not see:
/// the floor receives (1 − α) of the light through a fractional blocker, all of it through a
/// cutout's holes and none through an opaque one (shadow rays see opacity as camera rays do).
#[test]
fn shadows_see_opacity() {
    let floor = |blocker: Option<(Option<FloatInput>, f32)>| {
        let mut d = plane_scene(ortho_camera(3.0), diffuse("floor", 1.0));
        if let Some((alpha, threshold)) = blocker {
            // Light travels along (3, 0, −1): a blocker at height 1 shadows the floor 3 to its
            // +x side, so [−4, −2] × [−2, 2] covers the viewed [−1, 1]² and stays out of view.
            d.meshes.push(quad(
                "blocker",
                [[-4.5, -2.0, 1.0], [-1.5, -2.0, 1.0], [-1.5, 2.0, 1.0], [-4.5, 2.0, 1.0]],
            ));
            let mut b = diffuse("blocker", 0.0);
            b.opacity = alpha;
            b.opacity_threshold = threshold;
            d.materials.push(b);
            d.instances.push(instance("blocker", "blocker", identity16()));
        }
        d.lights.push(LightDesc::Distant {
            direction: [3.0, 0.0, -1.0],
            irradiance: [1.0; 3],
            angle_deg: 0.0,
        });
        d.integrator.max_depth = 2;
        d.sampler.spp = 64;
        let img = red(&d, "beauty");
        img.iter().map(|v| *v as f64).sum::<f64>() / img.len() as f64
    };
    let open = floor(None);
    assert!(open > 0.05, "{open}");
    let frac = floor(Some((Some(FloatInput::Value(0.25)), 0.0))) / open;
    // 16 × 16 pixels × 64 shadow rays of Bernoulli(¾): σ ≈ 0.003.
    assert!((frac - 0.75).abs() < 0.02, "fractional coverage ¼ lets {frac} through");
    let hole = floor(Some((Some(FloatInput::Value(0.0)), 0.5))) / open;
    assert!((hole - 1.0).abs() < 1e-4, "a cutout hole lets {hole} through");
    let solid = floor(Some((Some(FloatInput::Value(1.0)), 0.5))) / open;
    assert!(solid < 1e-4, "a solid cutout lets {solid} through");
    let opaque = floor(Some((None, 0.0))) / open;
    assert!(opaque < 1e-4, "an opaque blocker lets {opaque} through");
}

/// ∫₀ˣ of the square wave ±1 (period 2): the triangle wave.
fn tri(x: f64) -> f64 {
    let r = x.rem_euclid(2.0);
    if r < 1.0 { r } else { 2.0 - r }
}

#[test]
fn checker_edges_are_filtered_under_footprints_narrower_than_a_check() {
    // Squares 5.3 px wide seen at 1 spp: a point sample on an edge pixel is one colour or the
    // other, while the filtered lookup reads the footprint's share of each. The reference is
    // each pixel's exact box average (the board is separable, so the average over the pixel's
    // uv rectangle is a product of triangle-wave differences), not a render.
    let n = 64usize;
    let checks = n as f64 / 5.3;
    let mut d = plane_scene(ortho_camera(3.0), self_lit("c"));
    d.film.width = n as u32;
    d.film.height = n as u32;
    d.textures.push(TextureDesc::Checker {
        name: "c".into(),
        color0: [1.0; 3],
        color1: [0.0; 3],
        checks: [checks as f32; 2],
    });
    d.sampler.spp = 1;
    let mut exact = vec![0.0f64; n * n];
    for j in 0..n {
        for i in 0..n {
            let (u0, u1) = (i as f64 / n as f64 * checks, (i + 1) as f64 / n as f64 * checks);
            let (v0, v1) = ((n - 1 - j) as f64 / n as f64 * checks, (n - j) as f64 / n as f64 * checks);
            let q = (tri(u1) - tri(u0)) / (u1 - u0) * (tri(v1) - tri(v0)) / (v1 - v0);
            exact[j * n + i] = 0.5 + 0.5 * q;
        }
    }
    let mse = |kind: IntegratorKind, filter: bool| {
        let mut d = d.clone();
        d.integrator.kind = kind;
        d.integrator.filter_textures = filter;
        let (mut err, mut mean) = (0.0f64, 0.0f64);
        for seed in 1..=8 {
            let (c, img) = layer(&d, "beauty", seed);
            for (p, b) in img.chunks_exact(c).zip(&exact) {
                err += (p[0] as f64 - b).powi(2);
                mean += p[0] as f64 - b;
            }
        }
        let m = (8 * n * n) as f64;
        (err / m, mean / m)
    };
    let (point, _) = mse(IntegratorKind::Pt, false);
    for kind in [IntegratorKind::Pt, IntegratorKind::Cpt] {
        let (filtered, bias) = mse(kind, true);
        assert!(filtered < 0.5 * point, "{kind:?}: filtered MSE {filtered:.3e}, point {point:.3e}");
        assert!(bias.abs() < 5e-3, "{kind:?}: mean moved by {bias:.2e}");
    }
}
