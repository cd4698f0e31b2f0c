//! Displacement at scene build: dicing and displaced vertices against the height field, a
//! constant map against an offset plane, the triangle budget and the sub-dicing lobe, statistics,
//! and bad input (unreadable map, NaN heights, folding displacement).

use covray_core::geometry::Ray;
use covray_core::scene::Scene;
use covray_core::texture::{Image, TexCtx};
use covray_math::rng::Pcg32;
use covray_math::{Vec2, Vec3A};
use covray_scene::{
    BsdfDesc, ColorInput, ColorSpace, ConductorFresnel, DisplacementDesc, FloatInput, ImageSource, SceneDesc,
    TexFilter, TextureDesc, WrapMode, identity16,
};
use covray_testkit::scenes::{camera_scene, diffuse, instance, quad};

const RES: u32 = 16;

fn height_texture(name: &str, data: Vec<f32>, res: u32) -> TextureDesc {
    TextureDesc::Image {
        name: name.into(),
        source: ImageSource::Inline { width: res, height: res, channels: 1, data },
        color_space: ColorSpace::Srgb, // ignored: height maps are data
        filter: TexFilter::Bilinear,
        wrap: WrapMode::Clamp,
        wrap_v: None,
        uv_rotation_deg: 0.0,
        uv_scale: [1.0; 2],
        uv_offset: [0.0; 2],
    }
}

fn smooth_heights(res: u32) -> Vec<f32> {
    (0..res * res)
        .map(|i| {
            let (x, y) = ((i % res) as f32 / res as f32, (i / res) as f32 / res as f32);
            0.5 + 0.3 * (6.0 * x).sin() * (4.0 * y + 1.0).cos()
        })
        .collect()
}

/// A unit quad in z = 0 (uv = xy), material `m` displaced by `tex` with `scale` and budget.
fn plane(tex: TextureDesc, scale: f32, max_triangles: Option<u64>) -> SceneDesc {
    let mut desc = camera_scene([0.5, -2.0, 2.0], [0.5, 0.5, 0.0], 40.0, 8);
    let mut q = quad("plane", [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]);
    q.normals = Some([0.0, 0.0, 1.0].repeat(4));
    desc.meshes.push(q);
    let mut m = diffuse("m", 0.5);
    m.bsdf = BsdfDesc::Conductor {
        roughness: FloatInput::Value(0.2),
        anisotropy: 0.0,
        fresnel: ConductorFresnel::Schlick(ColorInput::Grey(0.9)),
        multiscatter: false,
    };
    m.displacement =
        Some(DisplacementDesc { texture: tex.name().into(), midlevel: 0.5, scale, max_triangles });
    desc.textures.push(tex);
    desc.materials.push(m);
    desc.instances.push(instance("plane", "m", identity16()));
    desc.world = covray_scene::WorldDesc::Constant { radiance: [1.0; 3] };
    desc
}

#[test]
fn displaced_plane_vertices_follow_the_height_field() {
    let data = smooth_heights(RES);
    let scene = Scene::build(&plane(height_texture("h", data.clone(), RES), 0.1, None)).unwrap();
    let img = Image::from_linear(RES, RES, 1, data).0;
    let m = &scene.world_mesh;
    // The diagonal edge spans √2·16 = 22.6 texels: rate 23, 2·23² triangles.
    assert_eq!(m.tris.len(), 2 * 23 * 23);
    assert_eq!(scene.stats.displaced_meshes, 1);
    assert_eq!(scene.stats.displaced_triangles, 2 * 23 * 23);
    assert!(scene.stats.displacement_bytes > m.p.len() * 12);
    // Shared edges: (23 + 1)(23 + 2)/2 per triangle, the diagonal's 24 vertices counted once.
    assert_eq!(m.p.len(), 24 * 24);
    let uv = m.uv.as_ref().unwrap();
    let mut worst = 0.0f32;
    for (p, t) in m.p.iter().zip(uv) {
        assert!((p.x - t.x).abs() < 1e-6 && (p.y - t.y).abs() < 1e-6, "xy stays at uv: {p} {t}");
        let want = (img.bilinear(*t, [WrapMode::Clamp; 2])[0] - 0.5) * 0.1;
        worst = worst.max((p.z - want).abs());
    }
    assert!(worst < 1e-6, "vertex heights off by {worst}");
    // Recomputed normals lean against the height gradient: at a vertex where h rises with x,
    // the normal tilts towards −x.
    let n = m.n.as_ref().unwrap();
    let (k, _) = uv
        .iter()
        .enumerate()
        .filter(|(_, t)| t.x > 0.1 && t.x < 0.9 && t.y > 0.1 && t.y < 0.9)
        .map(|(k, t)| {
            (
                k,
                (img.bilinear(*t + Vec2::new(0.02, 0.0), [WrapMode::Clamp; 2])[0]
                    - img.bilinear(*t - Vec2::new(0.02, 0.0), [WrapMode::Clamp; 2])[0]),
            )
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    assert!(n[k].x < -0.05 && n[k].z > 0.9, "normal at a rising slope: {}", n[k]);
}

#[test]
fn constant_height_map_equals_an_offset_plane() {
    let scene = Scene::build(&plane(height_texture("h", vec![0.8; 16], 4), 0.5, None)).unwrap();
    let m = &scene.world_mesh;
    for (p, n) in m.p.iter().zip(m.n.as_ref().unwrap()) {
        assert!((p.z - 0.15).abs() < 1e-6, "{p}");
        assert!((*n - Vec3A::Z).length() < 1e-5, "{n}");
    }
    // A ray hits it where it would hit the plane z = 0.15.
    let mut rng = Pcg32::new(2, 3);
    for _ in 0..100 {
        let o = Vec3A::new(rng.next_f32(), rng.next_f32(), 2.0);
        let target = Vec3A::new(0.1 + 0.8 * rng.next_f32(), 0.1 + 0.8 * rng.next_f32(), 0.15);
        let d = target - o;
        let hit = scene.intersect(&Ray::new(o, d)).expect("hit");
        assert!((hit.t - 1.0).abs() < 1e-5 && (hit.ns - Vec3A::Z).length() < 1e-5, "{}", hit.t);
    }
    // No sub-dicing detail in a constant map: no lobe widening.
    assert!(scene.materials[0].sub_dicing.is_none());
}

#[test]
fn the_budget_caps_dicing_and_the_missing_detail_widens_the_lobe() {
    let res = 64;
    let mut rng = Pcg32::new(5, 6);
    let noisy: Vec<f32> = (0..res * res).map(|_| rng.next_f32()).collect();
    let fine = Scene::build(&plane(height_texture("h", noisy.clone(), res), 0.004, None)).unwrap();
    let coarse = Scene::build(&plane(height_texture("h", noisy, res), 0.004, Some(200))).unwrap();
    // Budget 200 on 2 triangles: rate ⌊√100⌋ = 10, 200 triangles.
    assert_eq!(coarse.stats.displaced_triangles, 200);
    assert_eq!(coarse.world_mesh.tris.len(), 200);
    assert!(fine.stats.displaced_triangles > 2 * 90 * 90);
    assert!(fine.materials[0].sub_dicing.is_none(), "diced at the map's rate: nothing below it");
    assert!(coarse.materials[0].sub_dicing.is_some());
    let alpha_at = |scene: &Scene| {
        let ray = Ray::new(Vec3A::new(0.43, 0.57, 1.0), Vec3A::new(0.001, 0.002, -1.0));
        let hit = scene.intersect(&ray).unwrap();
        let (b, _) = scene.materials[0].bsdf(&hit, &scene.textures, &TexCtx::point(hit.uv));
        b.bxdf.microfacet_alphas()
    };
    let (fx, fy) = alpha_at(&fine);
    let (cx, cy) = alpha_at(&coarse);
    // Roughness 0.2: α = 0.04. The noisy map's slopes (≈ 0.004 · 64 · 0.3 ≈ 0.08 per texel
    // step, spread over the 6.4-texel cells) widen it; the finely diced surface keeps it.
    assert!((fx - 0.04).abs() < 1e-3 && (fy - 0.04).abs() < 1e-3, "{fx} {fy}");
    assert!(cx > 0.08 && cy > 0.06, "coarse dicing must widen the lobe: {cx} {cy}");
}

#[test]
fn bad_height_maps_warn_and_never_panic() {
    // Missing file: undisplaced, with a warning naming the texture and material.
    let missing = TextureDesc::Image {
        name: "gone_h".into(),
        source: ImageSource::Path("/nonexistent/covray/height.png".into()),
        color_space: ColorSpace::Raw,
        filter: TexFilter::Bilinear,
        wrap: WrapMode::Repeat,
        wrap_v: None,
        uv_rotation_deg: 0.0,
        uv_scale: [1.0; 2],
        uv_offset: [0.0; 2],
    };
    let scene = Scene::build(&plane(missing, 0.1, None)).unwrap();
    let w = scene.warnings.join("\n");
    assert!(
        w.contains("height map `gone_h`") && w.contains("material `m`") && w.contains("not displaced"),
        "{w}"
    );
    assert_eq!(scene.stats.displaced_meshes, 0);
    assert!(scene.world_mesh.p.iter().all(|p| p.z == 0.0));
    // NaN heights read as the midlevel.
    let mut data = vec![0.7f32; 16];
    data[5] = f32::NAN;
    let scene = Scene::build(&plane(height_texture("nan_h", data, 4), 1.0, None)).unwrap();
    assert!(scene.warnings.iter().any(|w| w.contains("nan_h") && w.contains("NaN")), "{:?}", scene.warnings);
    assert!(scene.world_mesh.p.iter().all(|p| p.z.is_finite()));
    // Displacement along converging normals (a curved surface) with a scale past their focus
    // folds triangles over: a warning naming the mesh.
    let mut rng = Pcg32::new(9, 9);
    let noisy: Vec<f32> = (0..32 * 32).map(|_| 0.5 + 0.5 * rng.next_f32()).collect();
    let mut desc = plane(height_texture("wild_h", noisy, 32), 4.0, Some(5000));
    let inward = |x: f32, y: f32| Vec3A::new(0.5 - x, 0.5 - y, 0.5).normalize();
    desc.meshes[0].normals = Some(
        [inward(0.0, 0.0), inward(1.0, 0.0), inward(1.0, 1.0), inward(0.0, 1.0)]
            .iter()
            .flat_map(|n| [n.x, n.y, n.z])
            .collect(),
    );
    let scene = Scene::build(&desc).unwrap();
    assert!(
        scene.warnings.iter().any(|w| w.contains("mesh `plane`") && w.contains("self-intersect")),
        "{:?}",
        scene.warnings
    );
}
