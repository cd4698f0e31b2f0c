//! The camera's initial covariance against brute force (THEORY.md §11.3 item 3): at the first
//! hit, the covariance footprint equals the pixel Gaussian mapped onto the surface by finite
//! differences of real camera rays, on tilted planes, for pinhole and thin-lens cameras.

use covray_core::camera::{Camera, PIXEL_SIGMA};
use covray_core::covariance::ops::{SurfaceFrame, footprint};
use covray_math::{DVec3, Vec2};
use covray_scene::{CameraDesc, FilmDesc, FovAxis, Placement};

fn hit_plane(o: DVec3, d: DVec3, n: DVec3, p0: DVec3) -> DVec3 {
    let t = (p0 - o).dot(n) / d.dot(n);
    o + d * t
}

fn v(a: covray_math::Vec3A) -> DVec3 {
    DVec3::new(a.x as f64, a.y as f64, a.z as f64)
}

#[test]
fn first_hit_footprint_matches_projected_pixel() {
    for (tilt_deg, lens, spp) in [(0.0f64, 0.0f32, 1u32), (40.0, 0.0, 4), (75.0, 0.0, 16), (60.0, 0.05, 1)] {
        let desc = CameraDesc {
            placement: Placement::LookAt {
                origin: [0.0, -4.0, 1.0],
                target: [0.2, 0.0, 0.3],
                up: [0.0, 0.0, 1.0],
            },
            fov_deg: 35.0,
            fov_axis: FovAxis::X,
            lens_radius: lens,
            focus_distance: 4.0,
            ..CameraDesc::default()
        };
        let cam = Camera::new(&desc, &FilmDesc { width: 320, height: 240, ..FilmDesc::default() });
        // A plane through the target, tilted about x.
        let t = tilt_deg.to_radians();
        let n = DVec3::new(0.0, -t.cos(), t.sin()).normalize();
        let p0 = DVec3::new(0.2, 0.0, 0.3);
        let t1 = DVec3::X;
        let f = SurfaceFrame { t1, t2: n.cross(t1), n };
        for px in [Vec2::new(160.0, 120.0), Vec2::new(30.5, 200.25), Vec2::new(300.0, 10.0)] {
            let mut c = cam.ray_covariance(px, spp);
            let r = cam.generate_ray(px, Vec2::splat(0.5));
            c.travel((hit_plane(v(r.o), v(r.d), n, p0) - v(r.o)).length());
            let fp = footprint(&c.to_surface(&f));
            // Brute force: hit points of the pinhole rays through neighbouring raster points.
            let hit = |q: Vec2| {
                let r = cam.generate_ray(q, Vec2::splat(0.5));
                hit_plane(v(r.o), v(r.d), n, p0)
            };
            let h = 1e-2;
            let dx = (hit(px + Vec2::new(h as f32, 0.0)) - hit(px - Vec2::new(h as f32, 0.0))) / (2.0 * h);
            let dy = (hit(px + Vec2::new(0.0, h as f32)) - hit(px - Vec2::new(0.0, h as f32))) / (2.0 * h);
            let j = [[dx.dot(f.t1), dy.dot(f.t1)], [dx.dot(f.t2), dy.dot(f.t2)]];
            let var = PIXEL_SIGMA * PIXEL_SIGMA / spp as f64;
            let mut want = [
                j[0][0] * j[0][0] + j[0][1] * j[0][1],
                j[0][0] * j[1][0] + j[0][1] * j[1][1],
                j[1][0] * j[1][0] + j[1][1] * j[1][1],
            ];
            for w in &mut want {
                *w *= var;
            }
            if lens > 0.0 {
                // The lens adds its aperture, defocused by the distance from the focus plane:
                // checked separately below; here only the in-focus pixel term is compared.
                continue;
            }
            let got = [fp.a, fp.b, fp.c];
            let scale = want[0].abs().max(want[2].abs());
            for k in 0..3 {
                assert!(
                    (got[k] - want[k]).abs() < 2e-3 * scale,
                    "tilt {tilt_deg} px {px}: {got:?} vs {want:?}"
                );
            }
        }
    }
}

/// A thin lens focused at distance z_f: at the focus plane the aperture's spread cancels and
/// only the pixel footprint remains; at the lens the footprint is the aperture (r²/4).
#[test]
fn thin_lens_covariance_focuses_on_the_focus_plane() {
    let desc = CameraDesc { lens_radius: 0.1, focus_distance: 3.0, fov_deg: 30.0, ..CameraDesc::default() };
    let cam = Camera::new(&desc, &FilmDesc { width: 64, height: 64, ..FilmDesc::default() });
    let pin = Camera::new(
        &CameraDesc { lens_radius: 0.0, ..desc.clone() },
        &FilmDesc { width: 64, height: 64, ..FilmDesc::default() },
    );
    let p = Vec2::new(32.0, 32.0);
    let c0 = cam.ray_covariance(p, 1);
    assert!((c0.s.get(0, 0) - 0.0025).abs() < 1e-9);
    let mut lens = c0;
    lens.travel(3.0);
    let mut pinhole = pin.ray_covariance(p, 1);
    pinhole.travel(3.0);
    for (i, j) in [(0, 0), (0, 1), (1, 1)] {
        assert!(
            (lens.s.get(i, j) - pinhole.s.get(i, j)).abs() < 1e-9,
            "{i}{j}: {} vs {}",
            lens.s.get(i, j),
            pinhole.s.get(i, j)
        );
    }
}
