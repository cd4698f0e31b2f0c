//! Materials: textured parameters resolved at a hit into a BSDF.
//!
//! Parameter conventions follow the scene description: α = roughness², anisotropy stretches α
//! as α_u = α/√(1−0.9a), α_v = α√(1−0.9a) (the Disney/Blender mapping), colours linear.

use crate::geometry::SurfaceHit;
use crate::light::Emission;
use crate::texture::{TexCtx, Texture};
use covray_bsdf::{
    Bsdf, Bxdf, Conductor, ConductorFresnel, Dielectric, Diffuse, Principled, PrincipledParams,
};
use covray_math::frame::Frame;
use covray_math::{Rgb, Vec3A};

/// A colour parameter.
#[derive(Clone, Debug)]
pub enum ColorSrc {
    /// Constant.
    Const(Rgb),
    /// Texture index and scale.
    Tex {
        /// Texture index.
        tex: u32,
        /// Multiplier.
        scale: Rgb,
    },
}

/// A scalar parameter.
#[derive(Clone, Debug)]
pub enum FloatSrc {
    /// Constant.
    Const(f32),
    /// One channel of a texture, scaled.
    Tex {
        /// Texture index.
        tex: u32,
        /// Channel (0 = R).
        channel: u8,
        /// Multiplier.
        scale: f32,
    },
}

/// Conductor Fresnel parameters.
#[derive(Clone, Debug)]
pub enum FresnelSrc {
    /// Schlick with F0.
    Schlick(ColorSrc),
    /// Complex IOR per channel.
    Complex {
        /// Real part.
        eta: Rgb,
        /// Imaginary part.
        k: Rgb,
    },
}

/// The scattering model and its parameter sources.
#[derive(Clone, Debug)]
pub enum MaterialKind {
    /// Lambertian.
    Diffuse {
        /// Albedo.
        reflectance: ColorSrc,
    },
    /// Metal.
    Conductor {
        /// Artist roughness.
        roughness: FloatSrc,
        /// Anisotropy in [0, 1).
        anisotropy: f32,
        /// Fresnel.
        fresnel: FresnelSrc,
    },
    /// Glass.
    Dielectric {
        /// Artist roughness.
        roughness: FloatSrc,
        /// Interior IOR.
        ior: f32,
        /// Transmission tint.
        transmittance: ColorSrc,
    },
    /// Principled layering.
    Principled {
        /// Base colour.
        base_color: ColorSrc,
        /// Metal weight.
        metallic: FloatSrc,
        /// Artist roughness.
        roughness: FloatSrc,
        /// IOR of the specular layer.
        ior: f32,
        /// Specular IOR level.
        specular: f32,
        /// Specular tint.
        specular_tint: f32,
        /// Glass weight.
        transmission: FloatSrc,
    },
}

/// A material ready for shading.
#[derive(Clone, Debug)]
pub struct Material {
    /// Name (for messages).
    pub name: String,
    /// Scattering.
    pub kind: MaterialKind,
    /// Emission, if any.
    pub emission: Option<Emission>,
    /// Emits from both faces.
    pub emission_two_sided: bool,
    /// Back faces shade like front faces (ignored by transmissive models).
    pub two_sided: bool,
}

impl ColorSrc {
    #[inline]
    fn eval(&self, ctx: &TexCtx, textures: &[Texture]) -> Rgb {
        match self {
            ColorSrc::Const(c) => *c,
            ColorSrc::Tex { tex, scale } => textures[*tex as usize].eval_rgb(ctx) * *scale,
        }
    }
}

impl FloatSrc {
    #[inline]
    fn eval(&self, ctx: &TexCtx, textures: &[Texture]) -> f32 {
        match self {
            FloatSrc::Const(v) => *v,
            FloatSrc::Tex { tex, channel, scale } => {
                textures[*tex as usize].eval(ctx)[*channel as usize] * *scale
            }
        }
    }

    /// True when the value may be non-zero somewhere.
    pub fn maybe_nonzero(&self) -> bool {
        !matches!(self, FloatSrc::Const(v) if *v == 0.0)
    }
}

fn alphas(roughness: f32, anisotropy: f32) -> (f32, f32) {
    let a = roughness.clamp(0.0, 1.0).powi(2);
    if anisotropy > 0.0 {
        let s = (1.0 - 0.9 * anisotropy).sqrt();
        (a / s, a * s)
    } else {
        (a, a)
    }
}

impl Material {
    /// True when the model can transmit light (so back faces are not mirrored to the front).
    pub fn is_transmissive(&self) -> bool {
        match &self.kind {
            MaterialKind::Dielectric { .. } => true,
            MaterialKind::Principled { transmission, .. } => transmission.maybe_nonzero(),
            _ => false,
        }
    }

    /// The shading frame at a hit: the shading normal, with the mesh tangent (or ∂p/∂u) as
    /// first tangent when available.
    #[inline]
    pub fn shading_frame(hit: &SurfaceHit) -> Frame {
        if hit.tangent != Vec3A::ZERO {
            Frame::from_z_and_tangent(hit.ns, hit.tangent)
        } else {
            Frame::from_z_and_tangent(hit.ns, hit.dpdu)
        }
    }

    /// The BSDF at `hit` and the surface albedo for the albedo AOV, with every texture
    /// looked up over the footprint in `ctx` (its uv is the hit's; the footprint comes from
    /// the integrator: none, ray differentials or the covariance tracer).
    #[inline]
    pub fn bsdf(&self, hit: &SurfaceHit, textures: &[Texture], ctx: &TexCtx) -> (Bsdf, Rgb) {
        let ctx = *ctx;
        let (bxdf, albedo): (Bxdf, Rgb) = match &self.kind {
            MaterialKind::Diffuse { reflectance } => {
                let r = reflectance.eval(&ctx, textures);
                (Diffuse::new(r).into(), r)
            }
            MaterialKind::Conductor { roughness, anisotropy, fresnel } => {
                let (ax, ay) = alphas(roughness.eval(&ctx, textures), *anisotropy);
                let (f, albedo) = match fresnel {
                    FresnelSrc::Schlick(f0) => {
                        let f0 = f0.eval(&ctx, textures);
                        (ConductorFresnel::Schlick(f0), f0)
                    }
                    FresnelSrc::Complex { eta, k } => {
                        let f0 = covray_bsdf::fresnel::fr_conductor_rgb(1.0, *eta, *k);
                        (ConductorFresnel::Complex { eta: *eta, k: *k }, f0)
                    }
                };
                (Conductor::new(ax, ay, f).into(), albedo)
            }
            MaterialKind::Dielectric { roughness, ior, transmittance } => {
                let (a, _) = alphas(roughness.eval(&ctx, textures), 0.0);
                let t = transmittance.eval(&ctx, textures);
                (Dielectric::new(a, a, *ior, t).into(), t)
            }
            MaterialKind::Principled {
                base_color,
                metallic,
                roughness,
                ior,
                specular,
                specular_tint,
                transmission,
            } => {
                let base = base_color.eval(&ctx, textures);
                let (a, _) = alphas(roughness.eval(&ctx, textures), 0.0);
                let p = Principled::new(PrincipledParams {
                    base_color: base,
                    metallic: metallic.eval(&ctx, textures),
                    alpha: a,
                    eta: *ior,
                    specular: *specular,
                    specular_tint: *specular_tint,
                    transmission: transmission.eval(&ctx, textures),
                });
                (p.into(), base)
            }
        };
        (Bsdf::new(Self::shading_frame(hit), hit.ng, bxdf), albedo)
    }
}

impl ColorSrc {
    /// The texture this parameter reads, if any.
    pub fn texture(&self) -> Option<u32> {
        match self {
            ColorSrc::Tex { tex, .. } => Some(*tex),
            ColorSrc::Const(_) => None,
        }
    }
}

impl FloatSrc {
    /// The texture this parameter reads, if any.
    pub fn texture(&self) -> Option<u32> {
        match self {
            FloatSrc::Tex { tex, .. } => Some(*tex),
            FloatSrc::Const(_) => None,
        }
    }
}

impl Material {
    /// Every texture the material reads, its "main" (colour) texture first: the one whose
    /// texel size the `footprint_texels` pass reports.
    pub fn textures(&self) -> Vec<u32> {
        let mut out = Vec::new();
        let mut push = |t: Option<u32>| {
            if let Some(t) = t
                && !out.contains(&t)
            {
                out.push(t);
            }
        };
        match &self.kind {
            MaterialKind::Diffuse { reflectance } => push(reflectance.texture()),
            MaterialKind::Conductor { roughness, fresnel, .. } => {
                if let FresnelSrc::Schlick(f0) = fresnel {
                    push(f0.texture());
                }
                push(roughness.texture());
            }
            MaterialKind::Dielectric { roughness, transmittance, .. } => {
                push(transmittance.texture());
                push(roughness.texture());
            }
            MaterialKind::Principled { base_color, metallic, roughness, transmission, .. } => {
                push(base_color.texture());
                push(roughness.texture());
                push(metallic.texture());
                push(transmission.texture());
            }
        }
        out
    }
}
