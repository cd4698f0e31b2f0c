//! Emission sampling for light subpaths and the light-side densities of bidirectional MIS
//! (pbrt-v3 `Light::Sample_Le`, `Pdf_Le`): where a light subpath starts and in which direction.
//!
//! - area (one triangle): uniform position, cosine-weighted direction (either face with
//!   probability ½ when two-sided);
//! - point: uniform sphere; spot: uniform cone out to the falloff's end;
//! - sphere (a point or spot with a radius): the direction as for the point or spot, then the
//!   position uniform on the disk of the sphere's silhouette across that direction, lifted
//!   onto the sphere. The position density 1/(π r²) is per projected area, so it carries the
//!   emitter's cosine and the vertex is treated as a point (no normal), with a direction
//!   density that does not depend on the position;
//! - distant, sun, environment, constant: the direction (delta, uniform in the sun's cone,
//!   importance-sampled map, uniform), and the position uniform on the disk of the scene's
//!   bounding sphere facing it, the position density 1/(π R²) being an area density on planes
//!   perpendicular to the direction.

use crate::light::{Light, SceneSphere, cone_pdf_precise, no_negative_zero, sample_cone_precise};
use crate::texture::Texture;
use covray_math::frame::Frame;
use covray_math::sampling::{
    UNIFORM_SPHERE_PDF, square_to_cosine_hemisphere, square_to_disk_concentric, square_to_triangle,
    square_to_uniform_cone, square_to_uniform_sphere, uniform_cone_pdf,
};
use covray_math::{INV_PI, PI, Rgb, Vec2, Vec3A};

/// A sampled emission: a ray leaving the light.
#[derive(Clone, Copy, Debug)]
pub struct EmissionSample {
    /// Origin (on the light; on the bounding disk for lights at infinity).
    pub p: Vec3A,
    /// Unit direction of propagation.
    pub dir: Vec3A,
    /// The emitter's unit normal at `p` (area lights), zero otherwise.
    pub n: Vec3A,
    /// Radiance (area, infinite) or intensity (point, spot) along the ray.
    pub le: Rgb,
    /// Position density (area: 1/area; infinite: 1/(π R²); point-like: 1).
    pub pdf_pos: f32,
    /// Direction density (solid angle; 1 for a delta direction).
    pub pdf_dir: f32,
    /// Texture coordinates of the emitting point (area lights).
    pub uv: Vec2,
}

fn disk_origin(sphere: &SceneSphere, to_light: Vec3A, u: Vec2) -> Vec3A {
    let f = Frame::from_z(to_light);
    let d = square_to_disk_concentric(u) * sphere.radius;
    sphere.center + to_light * sphere.radius + f.s * d.x + f.t * d.y
}

/// Density of a position on the bounding disk of an infinite light.
#[inline]
pub fn disk_pdf(sphere: &SceneSphere) -> f32 {
    1.0 / (PI * sphere.radius * sphere.radius)
}

/// Samples a ray leaving `light` from two 2D samples.
pub fn sample_le(
    light: &Light,
    u_pos: Vec2,
    u_dir: Vec2,
    sphere: &SceneSphere,
    textures: &[Texture],
) -> Option<EmissionSample> {
    let mut es = sample_le_signed(light, u_pos, u_dir, sphere, textures)?;
    es.dir = no_negative_zero(es.dir);
    Some(es)
}

fn sample_le_signed(
    light: &Light,
    u_pos: Vec2,
    u_dir: Vec2,
    sphere: &SceneSphere,
    textures: &[Texture],
) -> Option<EmissionSample> {
    match light {
        Light::Area { p: tri, uv, n, area, emission, two_sided } => {
            let b = square_to_triangle(u_pos);
            let b0 = 1.0 - b.x - b.y;
            let p = b0 * tri[0] + b.x * tri[1] + b.y * tri[2];
            let uvl = b0 * uv[0] + b.x * uv[1] + b.y * uv[2];
            let (mut u, mut side) = (u_dir, 1.0f32);
            if *two_sided {
                if u.x < 0.5 {
                    u.x *= 2.0;
                } else {
                    u.x = 2.0 * u.x - 1.0;
                    side = -1.0;
                }
            }
            let u = u.min(Vec2::splat(1.0 - f32::EPSILON));
            let local = square_to_cosine_hemisphere(u);
            let nn = *n * side;
            let dir = Frame::from_z(nn).from_local(local);
            let pdf_dir = local.z * INV_PI * if *two_sided { 0.5 } else { 1.0 };
            if !(pdf_dir > 0.0) {
                return None;
            }
            let le = emission.eval(uvl, textures);
            Some(EmissionSample { p, dir, n: *n, le, pdf_pos: 1.0 / area, pdf_dir, uv: uvl })
        }
        Light::Point { p, intensity } => Some(EmissionSample {
            p: *p,
            dir: square_to_uniform_sphere(u_dir),
            n: Vec3A::ZERO,
            le: *intensity,
            pdf_pos: 1.0,
            pdf_dir: UNIFORM_SPHERE_PDF,
            uv: Vec2::ZERO,
        }),
        Light::Spot { p, frame, intensity, cos_start, cos_end } => {
            let local = square_to_uniform_cone(u_dir, *cos_end);
            let fall = crate::light::smoothstep(*cos_end, *cos_start, local.z);
            Some(EmissionSample {
                p: *p,
                dir: frame.from_local(local),
                n: Vec3A::ZERO,
                le: *intensity * fall,
                pdf_pos: 1.0,
                pdf_dir: uniform_cone_pdf(*cos_end),
                uv: Vec2::ZERO,
            })
        }
        Light::Sphere { center, radius, radiance, cone, .. } => {
            let (dir, fall, pdf_dir) = match cone {
                None => (square_to_uniform_sphere(u_dir), 1.0, UNIFORM_SPHERE_PDF),
                Some(c) => {
                    let local = square_to_uniform_cone(u_dir, c.cos_end);
                    let dir = c.frame.from_local(local);
                    (dir, c.falloff(dir), uniform_cone_pdf(c.cos_end))
                }
            };
            if !(fall > 0.0) {
                return None;
            }
            let f = Frame::from_z(dir);
            let d = square_to_disk_concentric(u_pos);
            let h = (1.0 - d.length_squared()).max(0.0).sqrt();
            let p = *center + (f.s * d.x + f.t * d.y + dir * h) * *radius;
            Some(EmissionSample {
                p,
                dir,
                n: Vec3A::ZERO,
                le: *radiance * fall,
                pdf_pos: 1.0 / (PI * radius * radius),
                pdf_dir,
                uv: Vec2::ZERO,
            })
        }
        Light::Sun { frame, one_minus_cos, radiance, .. } => {
            let wi = frame.from_local(sample_cone_precise(u_dir, *one_minus_cos)).normalize();
            Some(EmissionSample {
                p: disk_origin(sphere, wi, u_pos),
                dir: -wi,
                n: Vec3A::ZERO,
                le: *radiance,
                pdf_pos: disk_pdf(sphere),
                pdf_dir: cone_pdf_precise(*one_minus_cos),
                uv: Vec2::ZERO,
            })
        }
        Light::Distant { to_light, irradiance } => Some(EmissionSample {
            p: disk_origin(sphere, *to_light, u_pos),
            dir: -*to_light,
            n: Vec3A::ZERO,
            le: *irradiance,
            pdf_pos: disk_pdf(sphere),
            pdf_dir: 1.0,
            uv: Vec2::ZERO,
        }),
        Light::Env(env) => {
            let (wi, le, pdf) = env.sample(u_dir)?;
            Some(EmissionSample {
                p: disk_origin(sphere, wi, u_pos),
                dir: -wi,
                n: Vec3A::ZERO,
                le,
                pdf_pos: disk_pdf(sphere),
                pdf_dir: pdf,
                uv: Vec2::ZERO,
            })
        }
        Light::Constant { radiance } => {
            let wi = square_to_uniform_sphere(u_dir);
            Some(EmissionSample {
                p: disk_origin(sphere, wi, u_pos),
                dir: -wi,
                n: Vec3A::ZERO,
                le: *radiance,
                pdf_pos: disk_pdf(sphere),
                pdf_dir: UNIFORM_SPHERE_PDF,
                uv: Vec2::ZERO,
            })
        }
    }
}

/// Solid-angle density with which [`sample_le`] emits unit direction `dir` from a finite
/// light (area, point, spot); lights at infinity use [`disk_pdf`] instead.
pub fn pdf_dir(light: &Light, dir: Vec3A) -> f32 {
    match light {
        Light::Area { n, two_sided, .. } => {
            let c = n.dot(dir);
            if *two_sided {
                0.5 * c.abs() * INV_PI
            } else if c > 0.0 {
                c * INV_PI
            } else {
                0.0
            }
        }
        Light::Point { .. } => UNIFORM_SPHERE_PDF,
        Light::Spot { frame, cos_end, .. } if frame.n.dot(dir) >= *cos_end => uniform_cone_pdf(*cos_end),
        Light::Sphere { cone: None, .. } => UNIFORM_SPHERE_PDF,
        Light::Sphere { cone: Some(c), .. } if c.frame.n.dot(dir) >= c.cos_end => uniform_cone_pdf(c.cos_end),
        _ => 0.0,
    }
}

/// Density of the position of a light vertex on `light` (area: 1/area; sphere: 1/(π r²) per
/// projected area; others 1), without the light-choice probability.
pub fn pdf_pos(light: &Light) -> f32 {
    match light {
        Light::Area { area, .. } => 1.0 / area,
        Light::Sphere { radius, .. } => 1.0 / (PI * radius * radius),
        _ => 1.0,
    }
}
