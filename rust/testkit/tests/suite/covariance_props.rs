//! The covariance operators against algebraic identities, geometric optics with known answers
//! (mirror and lens foci, Coddington's oblique astigmatism) and brute-force tracing of
//! neighbouring rays, and under adversarial inputs (THEORY.md §11.3 items 1–2, §10).

use covray_core::covariance::ops::{
    RayCov, SurfaceFrame, add_lobe, footprint, ray_frame, ray_to_surface, scatter,
};
use covray_core::covariance::{ggx_lobe, lambert_lobe};
use covray_math::DVec3;
use covray_math::rng::Pcg32;
use covray_math::sym::{Sym2, Sym4};

fn rnd(r: &mut Pcg32) -> f64 {
    r.next_f32() as f64 * 2.0 - 1.0
}

fn random_unit(r: &mut Pcg32) -> DVec3 {
    loop {
        let v = DVec3::new(rnd(r), rnd(r), rnd(r));
        if v.length_squared() > 0.01 && v.length_squared() <= 1.0 {
            return v.normalize();
        }
    }
}

fn random_psd(r: &mut Pcg32, scale: f64) -> Sym4 {
    let mut g = [[0.0; 4]; 4];
    for row in &mut g {
        for v in row.iter_mut() {
            *v = rnd(r) * scale;
        }
    }
    Sym4::diag([1.0; 4]).congruence(&g)
}

fn surface(n: DVec3) -> SurfaceFrame {
    let [t1, t2, n] = ray_frame(n);
    SurfaceFrame { t1, t2, n }
}

fn spatial_eigen(c: &RayCov) -> (f64, f64) {
    let (a, b, _) = c.s.block(0).eigen();
    (a, b)
}

#[test]
fn travel_is_additive_and_invertible() {
    let mut r = Pcg32::new(1, 1);
    for _ in 0..2000 {
        let s = random_psd(&mut r, 1.0);
        let frame = ray_frame(random_unit(&mut r));
        let (a, b) = (rnd(&mut r) * 10.0, rnd(&mut r) * 10.0);
        let mut c1 = RayCov { s, frame };
        c1.travel(a);
        c1.travel(b);
        let mut c2 = RayCov { s, frame };
        c2.travel(a + b);
        let mut c3 = c2;
        c3.travel(-(a + b));
        for k in 0..10 {
            let tol = 1e-9 * (1.0 + c2.s.m[k].abs());
            assert!((c1.s.m[k] - c2.s.m[k]).abs() < tol, "T(a)T(b) != T(a+b)");
            assert!((c3.s.m[k] - s.m[k]).abs() < 1e-8 * (1.0 + s.m[k].abs()), "T(-d)T(d) != I");
        }
    }
}

#[test]
fn surface_jacobians_conserve_etendue() {
    let mut r = Pcg32::new(2, 2);
    for _ in 0..5000 {
        let e = ray_frame(random_unit(&mut r));
        let mut n = random_unit(&mut r);
        if n.dot(e[2]).abs() < 0.01 {
            n = (n + e[2]).normalize();
        }
        let f = surface(n);
        let d = ray_to_surface(&e, &f);
        let det_pos = d[0][0] * d[1][1] - d[0][1] * d[1][0];
        let det_dir = d[2][2] * d[3][3] - d[2][3] * d[3][2];
        assert!(((det_pos * det_dir).abs() - 1.0).abs() < 1e-9, "{}", det_pos * det_dir);
    }
}

/// One reflection or refraction of a unit collimated beam off a sphere of radius `radius`
/// (convex: normal towards the ray; `concave` flips the shape operator), then travel `d`.
fn through_sphere(incidence_deg: f64, radius: f64, concave: bool, eta_t: f64, d: f64) -> RayCov {
    let th = incidence_deg.to_radians();
    let n = DVec3::Z;
    let wi = DVec3::new(th.sin(), 0.0, -th.cos());
    let f = SurfaceFrame { t1: DVec3::X, t2: DVec3::Y, n };
    let k = if concave { -1.0 / radius } else { 1.0 / radius };
    let w = [[k, 0.0], [0.0, k]];
    let (wo, eta) = if eta_t == 1.0 {
        (DVec3::new(th.sin(), 0.0, th.cos()), 1.0)
    } else {
        let eta = 1.0 / eta_t;
        let sin_t = eta * th.sin();
        (DVec3::new(sin_t, 0.0, -(1.0 - sin_t * sin_t).sqrt()), eta)
    };
    let g = wo.dot(n) - eta * wi.dot(n);
    let beam = RayCov { s: Sym4::diag([1.0, 1.0, 0.0, 0.0]), frame: ray_frame(wi) };
    let s = scatter(&beam.to_surface(&f), g, w, eta);
    let mut out = RayCov::from_surface(&s, &f, wo);
    out.travel(d);
    out
}

/// Brute force: trace neighbouring rays of a collimated beam through a real sphere with the
/// vector laws of reflection and refraction and measure their spread at distance `d` after
/// the surface, on the plane normal to the central outgoing ray. Returns the eigenvalues of
/// the spatial covariance of a unit beam (J Jᵀ for the numerical Jacobian J).
fn brute_force(incidence_deg: f64, radius: f64, concave: bool, eta_t: f64, d: f64) -> (f64, f64) {
    let th = incidence_deg.to_radians();
    let wi = DVec3::new(th.sin(), 0.0, -th.cos());
    // Sphere tangent to z = 0 at the origin; centre below (convex) or above (concave).
    let centre = if concave { DVec3::new(0.0, 0.0, radius) } else { DVec3::new(0.0, 0.0, -radius) };
    let e = ray_frame(wi);
    let hit = |dx: f64, dy: f64| -> (DVec3, DVec3) {
        let o0 = -wi * 20.0 + e[0] * dx + e[1] * dy;
        let oc = o0 - centre;
        let b = oc.dot(wi);
        let c = oc.length_squared() - radius * radius;
        let disc = (b * b - c).sqrt();
        let t = if concave { -b + disc } else { -b - disc };
        let p = o0 + wi * t;
        let mut n = (p - centre).normalize();
        if n.dot(wi) > 0.0 {
            n = -n;
        }
        let w = if eta_t == 1.0 {
            wi - 2.0 * wi.dot(n) * n
        } else {
            let eta = 1.0 / eta_t;
            let ci = -wi.dot(n);
            let ct = (1.0 - eta * eta * (1.0 - ci * ci)).sqrt();
            eta * wi + (eta * ci - ct) * n
        };
        (p, w)
    };
    let (p0, w0) = hit(0.0, 0.0);
    let q0 = p0 + w0 * d;
    let fo = ray_frame(w0);
    let measure = |dx: f64, dy: f64| -> [f64; 2] {
        let (p, w) = hit(dx, dy);
        let t = (q0 - p).dot(w0) / w.dot(w0);
        let q = p + w * t - q0;
        [q.dot(fo[0]), q.dot(fo[1])]
    };
    let h = 1e-5;
    let jx = {
        let (a, b) = (measure(h, 0.0), measure(-h, 0.0));
        [(a[0] - b[0]) / (2.0 * h), (a[1] - b[1]) / (2.0 * h)]
    };
    let jy = {
        let (a, b) = (measure(0.0, h), measure(0.0, -h));
        [(a[0] - b[0]) / (2.0 * h), (a[1] - b[1]) / (2.0 * h)]
    };
    // Spatial covariance of a unit beam: J Jᵀ with J's columns jx, jy.
    let s = Sym2 {
        a: jx[0] * jx[0] + jy[0] * jy[0],
        b: jx[0] * jx[1] + jy[0] * jy[1],
        c: jx[1] * jx[1] + jy[1] * jy[1],
    };
    let (l0, l1, _) = s.eigen();
    (l0, l1)
}

#[test]
fn coddington_oblique_reflection() {
    // THEORY.md §3: R = 10, 45°, unit collimated beam, travel 5: sagittal 2.9142, tangential 5.8284.
    let c = through_sphere(45.0, 10.0, false, 1.0, 5.0);
    let (big, small) = spatial_eigen(&c);
    assert!((big - 5.8284).abs() < 1e-3 && (small - 2.9142).abs() < 1e-3, "{big} {small}");
    let (b_big, b_small) = brute_force(45.0, 10.0, false, 1.0, 5.0);
    assert!((big / b_big - 1.0).abs() < 1e-4 && (small / b_small - 1.0).abs() < 1e-4, "{b_big} {b_small}");
}

#[test]
fn mirrors_and_lenses_focus_where_optics_says() {
    // A concave mirror focuses a collimated beam at R/2 and re-images it at R.
    let focus = through_sphere(0.0, 10.0, true, 1.0, 5.0);
    let (a, b) = spatial_eigen(&focus);
    assert!(a < 1e-12 && b < 1e-12, "concave mirror focus: {a} {b}");
    let (a, _) = spatial_eigen(&through_sphere(0.0, 10.0, true, 1.0, 10.0));
    assert!((a - 1.0).abs() < 1e-9);
    // A convex mirror diverges as if from a virtual focus R/2 behind it: width (1 + 2d/R).
    let (a, _) = spatial_eigen(&through_sphere(0.0, 10.0, false, 1.0, 5.0));
    assert!((a - 4.0).abs() < 1e-9, "{a}");
    // A convex refracting surface 1 → 1.5 focuses at n₂R/(n₂ − n₁) = 30.
    let (a, b) = spatial_eigen(&through_sphere(0.0, 10.0, false, 1.5, 30.0));
    assert!(a < 1e-12 && b < 1e-12, "refraction focus: {a} {b}");
}

#[test]
fn oblique_cases_match_brute_force_tracing() {
    for (deg, concave, eta, d) in [
        (30.0, false, 1.5, 5.0),
        (60.0, false, 1.5, 3.0),
        (20.0, true, 1.0, 2.0),
        (70.0, false, 1.0, 7.0),
        (40.0, true, 1.33, 4.0),
    ] {
        let (a, b) = spatial_eigen(&through_sphere(deg, 10.0, concave, eta, d));
        let (ba, bb) = brute_force(deg, 10.0, concave, eta, d);
        assert!(
            (a / ba - 1.0).abs() < 1e-4 && (b / bb - 1.0).abs() < 1e-4,
            "{deg}° {concave} {eta}: {a} {b} vs {ba} {bb}"
        );
    }
    // Coddington at 30°, n 1 → 1.5, R = 10 (collimated input): the sagittal focus is at
    // n'R/(n' cos θt − cos θi) = 27.36 and the tangential one at n' cos²θt R/(n' cos θt − cos θi)
    // = 24.32. After 5 units the sagittal width is 1 − 5/27.36 = 0.81727; the tangential width
    // also carries the anamorphic factor cos θt / cos θi of refraction: 1.0887 (1 − 5/24.32)
    // = 0.86487. (THEORY.md §3 lists 0.79443 for the tangential ratio: that is the convergence
    // factor alone, without cos θt / cos θi; the brute-force tracing above agrees with 0.86487.)
    let (a, b) = spatial_eigen(&through_sphere(30.0, 10.0, false, 1.5, 5.0));
    let (tangential, sagittal) = (a.sqrt(), b.sqrt());
    let (ci, st): (f64, f64) = (30f64.to_radians().cos(), 0.5 / 1.5);
    let ct = (1.0 - st * st).sqrt();
    let power = 1.5 * ct - ci;
    let (s_sag, s_tan) = (1.5 * 10.0 / power, 1.5 * ct * ct * 10.0 / power);
    let want_sag = 1.0 - 5.0 / s_sag;
    let want_tan = ct / ci * (1.0 - 5.0 / s_tan);
    assert!((sagittal - want_sag).abs() < 1e-6 && (sagittal - 0.81727).abs() < 1e-5, "{sagittal}");
    assert!((tangential - want_tan).abs() < 1e-6, "{tangential} vs {want_tan}");
}

/// The primal lobe addition equals the paper's spectral Woodbury update (App. A) and its
/// explicit double inversion, with Σ = S⁻¹/4π².
#[test]
fn primal_lobe_equals_spectral_woodbury_and_diffuse_limit_is_the_schur_complement() {
    let mut r = Pcg32::new(3, 3);
    let inv4 = |m: &Sym4| -> [[f64; 4]; 4] {
        // Gauss-Jordan on a well-conditioned SPD test matrix.
        let mut a = m.to_mat();
        let mut inv = covray_math::sym::IDENTITY4;
        for c in 0..4 {
            let p = a[c][c];
            for k in 0..4 {
                a[c][k] /= p;
                inv[c][k] /= p;
            }
            for row in 0..4 {
                if row != c {
                    let f = a[row][c];
                    for k in 0..4 {
                        a[row][k] -= f * a[c][k];
                        inv[row][k] -= f * inv[c][k];
                    }
                }
            }
        }
        inv
    };
    let four_pi2 = 4.0 * std::f64::consts::PI * std::f64::consts::PI;
    for _ in 0..500 {
        let s = random_psd(&mut r, 1.0).add(&Sym4::diag([0.1; 4]));
        let lobe = Sym2 { a: 0.3 + r.next_f32() as f64, b: 0.1 * rnd(&mut r), c: 0.2 + r.next_f32() as f64 };
        let s2 = add_lobe(&s, &lobe);
        // Spectral: Σ = S⁻¹/4π², B = S_lobe⁻¹/4π²; Woodbury Σ' = Σ − ΣU(B + UᵀΣU)⁻¹UᵀΣ.
        let sigma = inv4(&s).map(|row| row.map(|v| v / four_pi2));
        let ldet = lobe.a * lobe.c - lobe.b * lobe.b;
        let b = [
            [lobe.c / ldet / four_pi2, -lobe.b / ldet / four_pi2],
            [-lobe.b / ldet / four_pi2, lobe.a / ldet / four_pi2],
        ];
        let g = {
            let m = [
                [b[0][0] + sigma[2][2], b[0][1] + sigma[2][3]],
                [b[1][0] + sigma[3][2], b[1][1] + sigma[3][3]],
            ];
            let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            [[m[1][1] / det, -m[0][1] / det], [-m[1][0] / det, m[0][0] / det]]
        };
        let mut woodbury = sigma;
        for i in 0..4 {
            for j in 0..4 {
                let mut acc = 0.0;
                for k in 0..2 {
                    for l in 0..2 {
                        acc += sigma[i][2 + k] * g[k][l] * sigma[2 + l][j];
                    }
                }
                woodbury[i][j] -= acc;
            }
        }
        let expect = inv4(&s2).map(|row| row.map(|v| v / four_pi2));
        for i in 0..4 {
            for j in 0..4 {
                assert!((woodbury[i][j] - expect[i][j]).abs() < 1e-9 * (1.0 + expect[i][j].abs()));
            }
        }
        // Diffuse limit (b → 0, an infinitely wide lobe): the spatial spectrum becomes the
        // Schur complement A − C D⁻¹ Cᵀ of Σ, i.e. S_pp⁻¹/4π².
        let wide = add_lobe(&s, &Sym2 { a: 1e9, b: 0.0, c: 1e9 });
        let sw = inv4(&wide).map(|row| row.map(|v| v / four_pi2));
        let spp = s.block(0);
        let schur = [
            [spp.c / spp.det() / four_pi2, -spp.b / spp.det() / four_pi2],
            [0.0, spp.a / spp.det() / four_pi2],
        ];
        assert!((sw[0][0] - schur[0][0]).abs() < 1e-6 * schur[0][0].abs());
        assert!((sw[0][1] - schur[0][1]).abs() < 1e-6 * (schur[0][0].abs() + schur[0][1].abs()));
        assert!((sw[1][1] - schur[1][1]).abs() < 1e-6 * schur[1][1].abs());
    }
}

/// 64-bounce random walks with grazing angles down to 1e-6, distances from 1e-6 to 1e6 and
/// roughness from 1e-4 to 1 stay finite and positive semi-definite at every vertex.
#[test]
fn adversarial_paths_stay_finite_and_psd() {
    let mut r = Pcg32::new(4, 4);
    for _path in 0..300 {
        let mut c = RayCov { s: Sym4::diag([0.0, 0.0, 1e-6, 1e-6]), frame: ray_frame(random_unit(&mut r)) };
        for _bounce in 0..64 {
            c.travel(10f64.powf(rnd(&mut r) * 6.0));
            // A surface whose normal is nearly perpendicular to the ray half of the time.
            let wi = c.frame[2];
            let mut n = random_unit(&mut r);
            if r.next_f32() < 0.5 {
                let grazing = 10f64.powf(-6.0 * r.next_f32() as f64);
                let side = (n - wi * n.dot(wi)).normalize_or(c.frame[0]);
                n = (side + wi * grazing).normalize();
            }
            if n.dot(wi) > 0.0 {
                n = -n;
            }
            let f = surface(n);
            let s = c.to_surface(&f);
            let fp = footprint(&s);
            assert!(
                fp.a.is_finite() && fp.c.is_finite() && fp.a >= 0.0 && fp.c >= 0.0,
                "{fp:?} from {:?}",
                c.s
            );
            let k = rnd(&mut r) * 1e3;
            let wo = (wi - 2.0 * wi.dot(n) * n).normalize();
            let s = scatter(&s, wo.dot(n) - wi.dot(n), [[k, 0.0], [0.0, -k]], 1.0);
            let alpha = 10f64.powf(-4.0 * r.next_f32() as f64);
            let lobe = if r.next_f32() < 0.2 {
                lambert_lobe()
            } else {
                ggx_lobe(alpha, alpha, 2.0 * wi.dot(n).abs())
            };
            let s = add_lobe(&s, &lobe);
            c = RayCov::from_surface(&s, &f, wo);
            assert!(c.s.is_finite(), "non-finite covariance");
            assert!(c.s.is_psd(), "not PSD: {:?}", c.s);
        }
    }
}
