//! Light sources: emissive triangles, point, spot, distant, environment map and constant
//! background. `sample_li` draws a direction towards the light for next-event estimation;
//! `pdf_li` gives the solid-angle density of that choice for multiple importance sampling.

mod env;
mod sampler;

pub use env::EnvMap;
pub use sampler::LightSampler;

use crate::texture::{TexCtx, Texture};
use covray_math::frame::Frame;
use covray_math::sampling::{UNIFORM_SPHERE_PDF, square_to_triangle, square_to_uniform_sphere};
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
    /// True for point, spot and delta distant lights (no MIS with BSDF sampling).
    pub delta: bool,
    /// True when the light is at infinity (shadow rays are open-ended).
    pub infinite: bool,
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

/// Bounding sphere of the scene, used by infinite lights (power, shadow-ray length).
#[derive(Clone, Copy, Debug)]
pub struct SceneSphere {
    /// Centre.
    pub center: Vec3A,
    /// Radius (at least a small positive value).
    pub radius: f32,
}

impl Light {
    /// True for lights with a delta distribution in position or direction.
    #[inline]
    pub fn is_delta(&self) -> bool {
        matches!(self, Light::Point { .. } | Light::Spot { .. } | Light::Distant { .. })
    }

    /// True for lights at infinity.
    #[inline]
    pub fn is_infinite(&self) -> bool {
        matches!(self, Light::Distant { .. } | Light::Env(_) | Light::Constant { .. })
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
                })
            }
            Light::Distant { to_light, irradiance } => Some(LightSample {
                li: *irradiance,
                wi: *to_light,
                p_light: p + *to_light * (2.0 * sphere.radius + (p - sphere.center).length()),
                pdf: 1.0,
                delta: true,
                infinite: true,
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
            Light::Env(env) => env.pdf(wi),
            Light::Constant { .. } => UNIFORM_SPHERE_PDF,
            _ => 0.0,
        }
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
            Light::Env(env) => env.eval(dir),
            Light::Constant { radiance } => *radiance,
            _ => Rgb::ZERO,
        }
    }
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
