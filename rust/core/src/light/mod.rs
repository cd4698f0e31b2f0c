//! Light sources: emissive triangles, point, spot, spheres (points and spots with a radius),
//! distant (delta or with an angular radius), environment map and constant background.
//! `sample_li` draws a direction towards the light for next-event estimation; `pdf_li` gives
//! the solid-angle density of that choice for multiple importance sampling.
//!
//! Which lights rays can find: area triangles are scene geometry; the sun with an angle, the
//! environment and the constant background are seen by rays that escape the scene (the scene
//! lists them in `escape_lights`). Point, spot and sphere lights and the delta sun are found by
//! light sampling only, so their samples are flagged `delta` (full weight, no MIS) and
//! [`Light::is_delta`] tells the bidirectional integrator that no camera path reaches them.

mod env;
mod sampler;

pub use env::EnvMap;
pub use sampler::LightSampler;

use crate::texture::{TexCtx, Texture};
use covray_math::frame::Frame;
use covray_math::sampling::{
    UNIFORM_SPHERE_PDF, square_to_disk_concentric, square_to_triangle, square_to_uniform_sphere,
};
use covray_math::spectrum::luminance;
use covray_math::{PI, Rgb, Vec2, Vec3A};

/// Emitted radiance of an area light: constant or a texture lookup at the surface uv.
#[derive(Clone, Debug)]
pub enum Emission {
    /// Constant radiance.
    Const(Rgb),
    /// Texture (index into the scene's texture table) times a scale.
    Texture {
        /// Texture index.
        tex: u32,
        /// Multiplier (includes the strength).
        scale: Rgb,
    },
}

impl Emission {
    /// Radiance at `uv`.
    #[inline]
    pub fn eval(&self, uv: Vec2, textures: &[Texture]) -> Rgb {
        self.eval_ctx(&TexCtx::point(uv), textures)
    }

    /// Radiance looked up over the footprint in `ctx` (what a camera path that reaches the
    /// emitter sees, prefiltered like any other texture).
    #[inline]
    pub fn eval_ctx(&self, ctx: &TexCtx, textures: &[Texture]) -> Rgb {
        match self {
            Emission::Const(c) => *c,
            Emission::Texture { tex, scale } => textures[*tex as usize].eval_rgb(ctx) * *scale,
        }
    }

    /// The texture the emission reads, if any.
    pub fn texture(&self) -> Option<u32> {
        match self {
            Emission::Const(_) => None,
            Emission::Texture { tex, .. } => Some(*tex),
        }
    }
}

/// A light-sampling result: radiance arriving at the reference point from the sampled light
/// point, with the direction, distance and density of the choice.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// Incident radiance (before visibility).
    pub li: Rgb,
    /// Unit direction from the reference point towards the light.
    pub wi: Vec3A,
    /// The sampled point on the light (for shadow rays); far away for infinite lights.
    pub p_light: Vec3A,
    /// Solid-angle density (1 for delta lights).
    pub pdf: f32,
    /// True for lights no ray can hit: point, spot, sphere and delta distant lights (no MIS
    /// with BSDF sampling).
    pub delta: bool,
    /// True when the light is at infinity (shadow rays are open-ended).
    pub infinite: bool,
    /// Texture coordinates of the sampled point (area lights; zero otherwise), for looking
    /// the emission up again over a footprint.
    pub uv: Vec2,
}

/// A light source.
#[derive(Clone, Debug)]
pub enum Light {
    /// One emissive triangle (world space).
    Area {
        /// Corners.
        p: [Vec3A; 3],
        /// Texture coordinates of the corners.
        uv: [Vec2; 3],
        /// Unit front-face normal.
        n: Vec3A,
        /// Area.
        area: f32,
        /// Emitted radiance.
        emission: Emission,
        /// Emits from both faces.
        two_sided: bool,
    },
    /// Isotropic point source.
    Point {
        /// Position.
        p: Vec3A,
        /// Radiant intensity (W/sr).
        intensity: Rgb,
    },
    /// Point source restricted to a cone with a smoothstep falloff (pbrt-v4 `SpotLight`).
    Spot {
        /// Position.
        p: Vec3A,
        /// Frame whose z is the cone axis.
        frame: Frame,
        /// Intensity on the axis.
        intensity: Rgb,
        /// cos of the half-angle where the falloff starts.
        cos_start: f32,
        /// cos of the half-angle where the light ends.
        cos_end: f32,
    },
    /// A sphere of uniform radiance (a point or spot light with a radius), sampled by the cone
    /// it subtends (uniform in solid angle, after pbrt-v4 `Sphere::Sample`). It is not scene
    /// geometry: rays pass through it and it casts no shadow.
    Sphere {
        /// Centre.
        center: Vec3A,
        /// Radius (> 0).
        radius: f32,
        /// Radiance of the surface (on the axis for a spot).
        radiance: Rgb,
        /// A spot cone weighting each emitted ray by the direction it leaves in.
        cone: Option<SpotCone>,
        /// Blender's Soft Falloff: next-event estimation sees a disk of the same radius and
        /// radiance facing the lit point instead of the sphere (`LightDesc::Point`). Only
        /// unidirectional integrators keep it (the scene build clears it for the others).
        soft: bool,
    },
    /// A light at infinity with an angular radius: uniform radiance from the cone of
    /// directions within θ of `frame.n` (the direction towards the light).
    Sun {
        /// Frame whose z points towards the light.
        frame: Frame,
        /// cos θ.
        cos_max: f32,
        /// 1 − cos θ, kept separately for the precision of small suns.
        one_minus_cos: f32,
        /// sin² θ (the cone test for θ < 90°).
        sin2_max: f32,
        /// Radiance inside the cone.
        radiance: Rgb,
    },
    /// Parallel light from one direction.
    Distant {
        /// Unit direction *towards* the light.
        to_light: Vec3A,
        /// Irradiance on a surface facing the light.
        irradiance: Rgb,
    },
    /// Lat-long environment map.
    Env(Box<EnvMap>),
    /// Uniform radiance from all directions.
    Constant {
        /// Radiance.
        radiance: Rgb,
    },
}

/// The spot cone of a sphere light: a smoothstep falloff on the cosine between the axis and
/// the direction a ray leaves the light in.
#[derive(Clone, Copy, Debug)]
pub struct SpotCone {
    /// Frame whose z is the cone axis.
    pub frame: Frame,
    /// cos of the half-angle where the falloff starts.
    pub cos_start: f32,
    /// cos of the half-angle where the light ends.
    pub cos_end: f32,
}

impl SpotCone {
    /// The falloff for light leaving along unit `w`.
    #[inline]
    pub fn falloff(&self, w: Vec3A) -> f32 {
        smoothstep(self.cos_end, self.cos_start, self.frame.n.dot(w))
    }
}

/// Projected solid angle π sin²θ of a cone of half-angle θ seen from a plane facing its axis
/// (π once the cone covers the hemisphere): the irradiance of unit radiance from the cone.
pub fn cone_projected_solid_angle(half_angle: f64) -> f64 {
    if half_angle >= std::f64::consts::FRAC_PI_2 {
        std::f64::consts::PI
    } else {
        std::f64::consts::PI * half_angle.sin().powi(2)
    }
}

impl Light {
    /// A sun of full angular diameter `angle_rad` (> 0) whose irradiance on a surface facing
    /// it is `irradiance`, shining from unit direction `to_light`.
    pub fn sun(to_light: Vec3A, angle_rad: f32, irradiance: Rgb) -> Light {
        let half = 0.5 * angle_rad as f64;
        let radiance = irradiance * (1.0 / cone_projected_solid_angle(half)) as f32;
        Light::Sun {
            frame: Frame::from_z(to_light),
            cos_max: half.cos() as f32,
            one_minus_cos: (2.0 * (0.5 * half).sin().powi(2)) as f32,
            sin2_max: half.sin().powi(2) as f32,
            radiance,
        }
    }

    /// True when unit `w` lies in the cone of a [`Light::Sun`] (false for other lights).
    #[inline]
    pub fn sun_contains(&self, w: Vec3A) -> bool {
        match self {
            Light::Sun { frame, cos_max, sin2_max, .. } => {
                let c = frame.n.dot(w);
                if *cos_max >= 0.0 {
                    // |w × n|² is sin² to full precision near the axis, where c is not.
                    c > 0.0 && frame.n.cross(w).length_squared() <= *sin2_max
                } else {
                    c >= *cos_max
                }
            }
            _ => false,
        }
    }
}

/// A uniform direction in the cone of half-angle θ around +z, from 1 − cos θ (accurate for
/// small cones: sin θ is formed from 1 − cos, not from cos).
#[inline]
pub(crate) fn sample_cone_precise(u: Vec2, one_minus_cos: f32) -> Vec3A {
    let omz = u.x * one_minus_cos;
    let sin = (omz * (2.0 - omz)).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3A::new(sin * phi.cos(), sin * phi.sin(), 1.0 - omz)
}

/// Density of [`sample_cone_precise`].
#[inline]
pub(crate) fn cone_pdf_precise(one_minus_cos: f32) -> f32 {
    1.0 / (2.0 * PI * one_minus_cos)
}

/// Samples the sphere (`center`, `r`) as seen from `p`: (point on the sphere, unit direction
/// from `p` to it, solid-angle density). Uniform in the visible cone from outside (after
/// pbrt-v4 `Sphere::Sample`, with its small-angle form), uniform by area from inside.
pub(crate) fn sample_sphere(center: Vec3A, r: f32, p: Vec3A, u: Vec2) -> Option<(Vec3A, Vec3A, f32)> {
    let dc = center - p;
    let dc2 = dc.length_squared();
    if dc2 <= r * r {
        let n = square_to_uniform_sphere(u);
        let pl = center + n * r;
        let d = pl - p;
        let dist2 = d.length_squared();
        if !(dist2 > 0.0) {
            return None;
        }
        let wi = d / dist2.sqrt();
        let cos = n.dot(wi).abs();
        if !(cos > 0.0) {
            return None;
        }
        return Some((pl, wi, dist2 / (cos * 4.0 * PI * r * r)));
    }
    let sin2_max = r * r / dc2;
    let sin_max = sin2_max.sqrt();
    let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
    let mut one_minus_cos = 1.0 - cos_max;
    let mut cos_t = (cos_max - 1.0) * u.x + 1.0;
    let mut sin2_t = 1.0 - cos_t * cos_t;
    if sin2_max < 0.000_685_23 {
        // sin²(1.5°): below it, sample sin² directly (Taylor form of the cone).
        sin2_t = sin2_max * u.x;
        cos_t = (1.0 - sin2_t).sqrt();
        one_minus_cos = 0.5 * sin2_max;
    }
    // The angle at the centre between the direction to p and the sampled point.
    let cos_a = sin2_t / sin_max + cos_t * (1.0 - sin2_t / sin2_max).max(0.0).sqrt();
    let sin_a = (1.0 - cos_a * cos_a).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    let f = Frame::from_z(-dc / dc2.sqrt());
    let n = f.from_local(Vec3A::new(sin_a * phi.cos(), sin_a * phi.sin(), cos_a));
    let pl = center + n * r;
    let wi = (pl - p).normalize_or_zero();
    if wi == Vec3A::ZERO {
        return None;
    }
    Some((pl, wi, 1.0 / (2.0 * PI * one_minus_cos)))
}

/// Samples the disk (`center`, `r`) that faces `p`, uniformly by area: (point, unit direction
/// from `p` to it, solid-angle density dist² / (cos θ_l π r²)). A Soft Falloff light (after
/// Cycles' `point_light_sample`, the disk branch); unit radiance gives a facing surface at
/// distance d the irradiance π r² / (d² + r²).
pub(crate) fn sample_facing_disk(center: Vec3A, r: f32, p: Vec3A, u: Vec2) -> Option<(Vec3A, Vec3A, f32)> {
    let to_p = p - center;
    let d = to_p.length();
    if !(d > 0.0) {
        return None;
    }
    let f = Frame::from_z(to_p / d);
    let q = square_to_disk_concentric(u) * r;
    let pl = center + f.s * q.x + f.t * q.y;
    let v = pl - p;
    let dist2 = v.length_squared();
    if !(dist2 > 0.0) {
        return None;
    }
    let wi = v / dist2.sqrt();
    let cos_l = -f.n.dot(wi);
    if !(cos_l > 0.0) {
        return None;
    }
    Some((pl, wi, dist2 / (cos_l * PI * r * r)))
}

/// Bounding sphere of the scene, used by infinite lights (power, shadow-ray length).
#[derive(Clone, Copy, Debug)]
pub struct SceneSphere {
    /// Centre.
    pub center: Vec3A,
    /// Radius (at least a small positive value).
    pub radius: f32,
}

impl Light {
    /// True for lights no camera path can reach: those with a delta distribution in position
    /// or direction, and sphere lights (not scene geometry).
    #[inline]
    pub fn is_delta(&self) -> bool {
        matches!(
            self,
            Light::Point { .. } | Light::Spot { .. } | Light::Sphere { .. } | Light::Distant { .. }
        )
    }

    /// True for lights at infinity.
    #[inline]
    pub fn is_infinite(&self) -> bool {
        matches!(self, Light::Distant { .. } | Light::Sun { .. } | Light::Env(_) | Light::Constant { .. })
    }

    /// True for lights a ray leaving the scene sees (they belong in the scene's escape list).
    #[inline]
    pub fn is_escape(&self) -> bool {
        matches!(self, Light::Sun { .. } | Light::Env(_) | Light::Constant { .. })
    }

    /// Approximate emitted power (luminance), used only to choose lights in proportion.
    pub fn power(&self, sphere: &SceneSphere, textures: &[Texture]) -> f32 {
        let disk = PI * sphere.radius * sphere.radius;
        match self {
            Light::Area { area, emission, two_sided, uv, .. } => {
                let centroid = (uv[0] + uv[1] + uv[2]) / 3.0;
                let l = luminance(emission.eval(centroid, textures)).max(0.0);
                PI * area * l * if *two_sided { 2.0 } else { 1.0 }
            }
            Light::Point { intensity, .. } => 4.0 * PI * luminance(*intensity),
            Light::Spot { intensity, cos_start, cos_end, .. } => {
                2.0 * PI * luminance(*intensity) * (1.0 - 0.5 * (cos_start + cos_end))
            }
            Light::Sphere { radius, radiance, cone, .. } => {
                // The intensity seen from afar is L π r².
                let i = luminance(*radiance) * PI * radius * radius;
                match cone {
                    None => 4.0 * PI * i,
                    Some(c) => 2.0 * PI * i * (1.0 - 0.5 * (c.cos_start + c.cos_end)),
                }
            }
            Light::Sun { radiance, one_minus_cos, .. } => {
                let half = ((1.0 - *one_minus_cos) as f64).clamp(-1.0, 1.0).acos();
                disk * luminance(*radiance) * cone_projected_solid_angle(half) as f32
            }
            Light::Distant { irradiance, .. } => disk * luminance(*irradiance),
            Light::Env(env) => 4.0 * PI * disk * env.mean_luminance(),
            Light::Constant { radiance } => 4.0 * PI * disk * luminance(*radiance),
        }
    }

    /// Samples incident illumination at `p`.
    #[inline]
    pub fn sample_li(
        &self,
        p: Vec3A,
        u: Vec2,
        sphere: &SceneSphere,
        textures: &[Texture],
    ) -> Option<LightSample> {
        let mut s = self.sample_li_signed(p, u, sphere, textures)?;
        s.wi = no_negative_zero(s.wi);
        Some(s)
    }

    #[inline]
    fn sample_li_signed(
        &self,
        p: Vec3A,
        u: Vec2,
        sphere: &SceneSphere,
        textures: &[Texture],
    ) -> Option<LightSample> {
        match self {
            Light::Area { p: tri, uv, n, area, emission, two_sided } => {
                let b = square_to_triangle(u);
                let b0 = 1.0 - b.x - b.y;
                let pl = b0 * tri[0] + b.x * tri[1] + b.y * tri[2];
                let d = pl - p;
                let dist2 = d.length_squared();
                if !(dist2 > 0.0) {
                    return None;
                }
                let wi = d / dist2.sqrt();
                let cos_l = -n.dot(wi);
                if !(cos_l > 0.0 || (*two_sided && cos_l < 0.0)) {
                    return None;
                }
                let pdf = dist2 / (cos_l.abs() * area);
                let uvl = b0 * uv[0] + b.x * uv[1] + b.y * uv[2];
                Some(LightSample {
                    li: emission.eval(uvl, textures),
                    wi,
                    p_light: pl,
                    pdf,
                    delta: false,
                    infinite: false,
                    uv: uvl,
                })
            }
            Light::Point { p: pl, intensity } => {
                let d = *pl - p;
                let dist2 = d.length_squared();
                if !(dist2 > 0.0) {
                    return None;
                }
                let wi = d / dist2.sqrt();
                Some(LightSample {
                    li: *intensity / dist2,
                    wi,
                    p_light: *pl,
                    pdf: 1.0,
                    delta: true,
                    infinite: false,
                    uv: Vec2::ZERO,
                })
            }
            Light::Spot { p: pl, frame, intensity, cos_start, cos_end } => {
                let d = *pl - p;
                let dist2 = d.length_squared();
                if !(dist2 > 0.0) {
                    return None;
                }
                let wi = d / dist2.sqrt();
                let cos = frame.n.dot(-wi);
                let fall = smoothstep(*cos_end, *cos_start, cos);
                if fall <= 0.0 {
                    return None;
                }
                Some(LightSample {
                    li: *intensity * (fall / dist2),
                    wi,
                    p_light: *pl,
                    pdf: 1.0,
                    delta: true,
                    infinite: false,
                    uv: Vec2::ZERO,
                })
            }
            Light::Sphere { center, radius, radiance, cone, soft } => {
                let (pl, wi, pdf) = if *soft {
                    sample_facing_disk(*center, *radius, p, u)?
                } else {
                    sample_sphere(*center, *radius, p, u)?
                };
                let fall = cone.as_ref().map_or(1.0, |c| c.falloff(-wi));
                if !(fall > 0.0) {
                    return None;
                }
                Some(LightSample {
                    li: *radiance * fall,
                    wi,
                    p_light: pl,
                    pdf,
                    delta: true,
                    infinite: false,
                    uv: Vec2::ZERO,
                })
            }
            Light::Sun { frame, one_minus_cos, radiance, .. } => {
                let wi = frame.from_local(sample_cone_precise(u, *one_minus_cos)).normalize();
                Some(LightSample {
                    li: *radiance,
                    wi,
                    p_light: far_point(p, wi, sphere),
                    pdf: cone_pdf_precise(*one_minus_cos),
                    delta: false,
                    infinite: true,
                    uv: Vec2::ZERO,
                })
            }
            Light::Distant { to_light, irradiance } => Some(LightSample {
                li: *irradiance,
                wi: *to_light,
                p_light: p + *to_light * (2.0 * sphere.radius + (p - sphere.center).length()),
                pdf: 1.0,
                delta: true,
                infinite: true,
                uv: Vec2::ZERO,
            }),
            Light::Env(env) => {
                let (wi, li, pdf) = env.sample(u)?;
                Some(LightSample {
                    li,
                    wi,
                    p_light: far_point(p, wi, sphere),
                    pdf,
                    delta: false,
                    infinite: true,
                    uv: Vec2::ZERO,
                })
            }
            Light::Constant { radiance } => {
                let wi = square_to_uniform_sphere(u);
                Some(LightSample {
                    li: *radiance,
                    wi,
                    p_light: far_point(p, wi, sphere),
                    pdf: UNIFORM_SPHERE_PDF,
                    delta: false,
                    infinite: true,
                    uv: Vec2::ZERO,
                })
            }
        }
    }

    /// Solid-angle density with which `sample_li` from `p` picks the point `p_light` on this
    /// area light (reached along unit `wi`), or direction `wi` for an infinite light.
    #[inline]
    pub fn pdf_li(&self, p: Vec3A, wi: Vec3A, p_light: Vec3A) -> f32 {
        match self {
            Light::Area { n, area, two_sided, .. } => {
                let cos_l = -n.dot(wi);
                if !(cos_l > 0.0 || (*two_sided && cos_l < 0.0)) {
                    return 0.0;
                }
                (p_light - p).length_squared() / (cos_l.abs() * area)
            }
            Light::Sun { one_minus_cos, .. } if self.sun_contains(wi) => cone_pdf_precise(*one_minus_cos),
            Light::Env(env) => env.pdf(wi),
            Light::Constant { .. } => UNIFORM_SPHERE_PDF,
            _ => 0.0,
        }
    }

    /// A textured emissive triangle's parameterization, for prefiltering the emission that
    /// next-event estimation reads at a sampled point: the texture, ∂p/∂u, ∂p/∂v (constant over
    /// the triangle) and the front normal. None for constant emission, other lights and
    /// degenerate uv mappings (which then keep their point lookup).
    pub fn emission_param(&self) -> Option<(u32, Vec3A, Vec3A, Vec3A)> {
        let Light::Area { p, uv, n, emission: Emission::Texture { tex, .. }, .. } = self else {
            return None;
        };
        let (dp1, dp2) = (p[1] - p[0], p[2] - p[0]);
        let (d1, d2) = (uv[1] - uv[0], uv[2] - uv[0]);
        let det = d1.x * d2.y - d1.y * d2.x;
        if !(det.abs() > 1e-12) {
            return None;
        }
        let dpdu = (dp1 * d2.y - dp2 * d1.y) / det;
        let dpdv = (dp2 * d1.x - dp1 * d2.x) / det;
        (dpdu.is_finite() && dpdv.is_finite()).then_some((*tex, dpdu, dpdv, *n))
    }

    /// Radiance leaving an area light towards `wo` (unit, pointing away from the surface) at `uv`.
    #[inline]
    pub fn le_area(&self, wo: Vec3A, ctx: &TexCtx, textures: &[Texture]) -> Rgb {
        match self {
            Light::Area { n, emission, two_sided, .. } if *two_sided || n.dot(wo) > 0.0 => {
                emission.eval_ctx(ctx, textures)
            }
            _ => Rgb::ZERO,
        }
    }

    /// Radiance arriving along a ray that escapes the scene in unit direction `dir`.
    #[inline]
    pub fn le_escape(&self, dir: Vec3A) -> Rgb {
        match self {
            Light::Sun { radiance, .. } if self.sun_contains(dir) => *radiance,
            Light::Env(env) => env.eval(dir),
            Light::Constant { radiance } => *radiance,
            _ => Rgb::ZERO,
        }
    }
}

/// `v` with every −0.0 component made +0.0. `Scene::intersect` and `Scene::occluded` miss
/// everything along a direction with a −0.0 component (measured: a ray that hits with
/// d.y = +0.0 misses with d.y = −0.0), and light directions are exactly where such zeros
/// arise: the negated direction of an axis-aligned sun, an on-axis cone sample. The proper
/// fix belongs in the acceleration structure; this keeps shadow rays to lights right.
#[inline(always)]
pub fn no_negative_zero(v: Vec3A) -> Vec3A {
    v + Vec3A::ZERO
}

fn far_point(p: Vec3A, wi: Vec3A, sphere: &SceneSphere) -> Vec3A {
    p + wi * (2.0 * sphere.radius + (p - sphere.center).length())
}

/// Hermite smoothstep from 0 at `a` to 1 at `b` (the spot light's falloff; a step when a = b).
#[inline]
pub(crate) fn smoothstep(a: f32, b: f32, x: f32) -> f32 {
    if a == b {
        return if x < a { 0.0 } else { 1.0 };
    }
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}
