//! The image test of texture prefiltering: a textured plane at a grazing angle, rendered by
//! `pt` at 4 spp with EWA lookups driven by ray differentials, has a lower RMSE than nearest
//! lookups at 4 spp against the converged pixel integral.
//!
//! The reference is independent of the filters under test: the same scene with point
//! (bilinear, the reconstruction EWA filters) lookups at 4096 spp, i.e. the box-filtered
//! pixel integral of the texture estimated by brute-force supersampling; the texture is
//! minified everywhere in view, so nearest and bilinear reconstructions agree there. The plane is self-lit (it emits its texture), so
//! there is no lighting noise and the error is texture aliasing alone. EWA converges to a
//! slightly blurred image (its bias is part of the measured RMSE); what it must do is trade
//! the aliasing for much less error at low sample counts. Measured margin (release build):
//! RMSE ratio nearest / EWA ≈ 5.5; the test requires at least 3. (A first version of this
//! scene magnified the texture near the camera against a nearest-lookup reference and EWA lost:
//! there the comparison measured bilinear-versus-nearest reconstruction, not filtering.)

use covray_scene::*;
use covray_testkit::images::{beauty_red, rmse};
use covray_testkit::scenes::{camera_scene, instance, quad, scale_translate};

const RES: u32 = 64;

fn scene(filter: TexFilter, spp: u32) -> SceneDesc {
    let mut d = camera_scene([0.0, -6.0, 0.6], [0.0, 10.0, 0.0], 20.0, RES);
    d.integrator.max_depth = 1;
    d.sampler.spp = spp;
    d.film.filter = FilterDesc::Box { radius: 0.5 };
    // A random texture, 2048 texels across a 40-unit plane (256² repeated 8×): about a pixel
    // wide at the bottom of the image, far below a pixel towards the horizon.
    let n = 256u32;
    let mut state = 12345u64;
    let data: Vec<f32> = (0..n * n)
        .flat_map(|_| {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let v = ((state >> 40) as f32 / (1u64 << 24) as f32) * 0.9 + 0.05;
            [v, v, v]
        })
        .collect();
    d.textures.push(TextureDesc::Image {
        name: "tex".into(),
        source: ImageSource::Inline { width: n, height: n, channels: 3, data },
        color_space: ColorSpace::Linear,
        filter,
        wrap: WrapMode::Repeat,
        wrap_v: None,
        uv_rotation_deg: 0.0,
        uv_scale: [8.0, 8.0],
        uv_offset: [0.0, 0.0],
    });
    d.meshes.push(quad(
        "plane",
        [[-20.0, -20.0, 0.0], [20.0, -20.0, 0.0], [20.0, 20.0, 0.0], [-20.0, 20.0, 0.0]],
    ));
    let mut m = covray_testkit::scenes::diffuse("lit", 0.0);
    m.emission = Some(ColorInput::Texture { texture: "tex".into(), scale: [1.0; 3], bias: [0.0; 3] });
    d.materials.push(m);
    d.instances.push(instance("plane", "lit", scale_translate(1.0, [0.0; 3])));
    d
}

#[test]
fn ewa_at_4_spp_beats_nearest_against_the_converged_pixel_integral() {
    let reference = beauty_red(&scene(TexFilter::Bilinear, 4096), 99);
    let (mut e_near, mut e_ewa) = (0.0, 0.0);
    for seed in 0..3 {
        e_near += rmse(&beauty_red(&scene(TexFilter::Nearest, 4), seed), &reference);
        e_ewa += rmse(&beauty_red(&scene(TexFilter::Ewa, 4), seed), &reference);
    }
    let ratio = e_near / e_ewa;
    println!("RMSE nearest {:.4}, EWA {:.4}, ratio {ratio:.2}", e_near / 3.0, e_ewa / 3.0);
    assert!(ratio >= 3.0, "EWA must cut the 4 spp error by at least 3x: nearest {e_near}, EWA {e_ewa}");
}
