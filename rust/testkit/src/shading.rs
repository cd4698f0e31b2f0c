//! Shading points for tests that evaluate materials directly, without tracing: a flat hit at
//! a uv, a normal-mapped metal, and stratified points of a Gaussian footprint (the
//! supersampled pixel that filtered lookups are compared with).

use covray_core::geometry::SurfaceHit;
use covray_core::material::{ColorSrc, FloatSrc, FresnelSrc, Material, MaterialKind, NormalMapSrc};
use covray_core::texture::UvCovariance;
use covray_math::rng::Pcg32;
use covray_math::{Rgb, Vec2, Vec3A};
use std::f64::consts::TAU;

/// A hit on the plane z = 0 at `uv`, with tangent frame (x, y, z) and dp/du = x, dp/dv = y.
pub fn hit_at(uv: Vec2) -> SurfaceHit {
    SurfaceHit {
        p: Vec3A::ZERO,
        p_err: Vec3A::ZERO,
        t: 1.0,
        ng: Vec3A::Z,
        ns: Vec3A::Z,
        tangent: Vec3A::X,
        uv,
        dpdu: Vec3A::X,
        dpdv: Vec3A::Y,
        dndu: Vec3A::ZERO,
        dndv: Vec3A::ZERO,
        material: 0,
        light: u32::MAX,
        attrs: Default::default(),
    }
}

/// A two-sided Schlick metal of artist `roughness` and grey F0 `f0`, normal-mapped by
/// texture 0 at strength 1.
pub fn normal_mapped_conductor(roughness: f32, f0: f32) -> Material {
    Material {
        name: "metal".into(),
        kind: MaterialKind::Conductor {
            roughness: FloatSrc::Const(roughness),
            anisotropy: 0.0,
            fresnel: FresnelSrc::Schlick(ColorSrc::Const(Rgb::splat(f0))),
            multiscatter: false,
        },
        emission: None,
        emission_two_sided: false,
        two_sided: true,
        normal_map: Some(NormalMapSrc { tex: 0, strength: 1.0 }),
        sub_dicing: None,
        normal: None,
        bump_correction: false,
        opacity: None,
        program: None,
    }
}

/// `side`² points of N(uv, cov), stratified (side × side cells through Box-Muller).
pub fn gaussian_points(uv: Vec2, cov: UvCovariance, side: usize, rng: &mut Pcg32) -> Vec<Vec2> {
    let (hi, lo, e) = cov.eigen();
    let (s1, s2) = (hi.sqrt(), lo.sqrt());
    let n = side as f64;
    (0..side * side)
        .map(|k| {
            let u1 = ((k % side) as f64 + rng.next_f32() as f64 + 1e-6) / n;
            let u2 = ((k / side) as f64 + rng.next_f32() as f64) / n;
            let r = (-2.0 * u1.min(1.0).ln()).sqrt();
            let (z1, z2) = (r * (TAU * u2).cos(), r * (TAU * u2).sin());
            let (a, b) = (z1 * s1, z2 * s2);
            Vec2::new(uv.x + (a * e[0] - b * e[1]) as f32, uv.y + (a * e[1] + b * e[0]) as f32)
        })
        .collect()
}
