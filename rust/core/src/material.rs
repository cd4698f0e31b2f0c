//! Materials: textured parameters resolved at a hit into a BSDF.
//!
//! Parameter conventions follow the scene description: α = roughness², anisotropy stretches α
//! as α_u = α/√(1−0.9a), α_v = α√(1−0.9a) (the Disney/Blender mapping), colours linear.
//!
//! # Normal maps
//!
//! A normal map's lookup over the footprint gives tangent-space slope statistics (mean μ,
//! covariance Σ_map; `texture::normal_map`). The material then
//! 1. tilts the shading normal to the filtered mean normal normalize(μ_x T + μ_y B + N), with
//!    B = w N × T and w the hit's bitangent sign; every lobe, diffuse included, uses it;
//! 2. widens every GGX lobe by the slope covariance: the lobe's own slope covariance
//!    diag(α_x², α_y²)/[`GGX_SLOPE_VAR_DIVISOR`] along the frame's tangents plus Σ_map is
//!    diagonalized, the frame's tangent is turned to its major axis, and the widths become
//!    α'ᵢ = √(K λᵢ). Because the BSDF's widths are the widened ones,
//!    `Bxdf::microfacet_alphas` (which the covariance tracer reads) sees them too;
//! 3. makes the widened conductor and principled (metal, specular) lobes a blend of GGX and
//!    the map's facet aggregate (Beckmann facets, unmasked) of those widths, whose share is
//!    the map's share of the total slope variance, tr Σ_map / tr Σ_total (`covray_bsdf::lobe`;
//!    the "Beckmann share" of the API): the base GGX lobe convolved with Gaussian slopes is
//!    GGX-like where α dominates and Beckmann-like where Σ_map does. With plain GGX the
//!    filtered highlight of random bumps had a core 22% too bright and a flank 23% too dark;
//!    the blend is within 5% at 0–75° of incidence (`normal_map_highlight` suite). Glass keeps
//!    plain GGX.
//!
//! The map from a GGX width to a slope variance, σ² = α²/K with K = [`GGX_SLOPE_VAR_DIVISOR`]
//! = 2, is the Beckmann one (a Beckmann lobe of width α has slope variance α²/2 per axis,
//! Walter et al. 2007 Eq. 25; THEORY.md §4.2), applied to GGX through α_GGX ≈ α_Beckmann
//! (Walter et al. 2007 §5.2, where the two are fitted to the same data with nearly equal α;
//! THEORY.md §8.3 step 2). GGX itself has no finite slope variance. THEORY §4.2's
//! peak-curvature match (K = 4) keeps the lobe's peak but sends too much energy into GGX's
//! tails: against supersampled references (`normal_map_filtering` suite) a smooth environment
//! lobe is off by up to 16% with K = 2 and 50% with K = 4.
//!
//! Energy: a widened GGX lobe loses more light (to its tails below the horizon and to
//! masking) than the supersampled mixture of narrow lobes it stands for; the conductor and
//! principled models are given the pre-widening widths and scale the widened lobe back
//! (`covray_bsdf::microfacet`'s widening compensation), which keeps the filtered albedo within
//! 2% of the supersampled one at every footprint size (the `normal_map_filtering` suite).
//! Glass lobes are not compensated yet (that needs η-dependent albedo tables).
//!
//! The Principled model has one isotropic width for all its lobes: there the widened width
//! keeps the trace, α'² = α² + K (Σ_xx + Σ_yy)/2 (its anisotropy is lost until
//! `PrincipledParams` takes two widths).

use crate::geometry::SurfaceHit;
use crate::light::Emission;
use crate::pattern::{MAX_OUTPUTS, PatternCtx, Program, Reg};
use crate::shape::tangents::bitangent_sign;
use crate::texture::{SlopeStats, TexCtx, Texture};
use covray_bsdf::{
    Bsdf, Bxdf, CoatParams, Conductor, ConductorFresnel, Dielectric, Diffuse, Principled, PrincipledParams,
};
use covray_math::frame::Frame;
use covray_math::{Rgb, Vec3A};

/// A colour parameter.
#[derive(Clone, Debug)]
pub enum ColorSrc {
    /// Constant.
    Const(Rgb),
    /// Texture index, scale and bias: scale · texel + bias.
    Tex {
        /// Texture index.
        tex: u32,
        /// Multiplier.
        scale: Rgb,
        /// Offset added after the multiplier.
        bias: Rgb,
    },
    /// Output `k` of the material's pattern program (components clamped to [0, MAX_TEXEL],
    /// NaN read as 0).
    Node(u16),
}

/// A scalar parameter.
#[derive(Clone, Debug)]
pub enum FloatSrc {
    /// Constant.
    Const(f32),
    /// One channel of a texture, scaled and offset: scale · texel + bias.
    Tex {
        /// Texture index.
        tex: u32,
        /// Channel (0 = R).
        channel: u8,
        /// Multiplier.
        scale: f32,
        /// Offset added after the multiplier.
        bias: f32,
    },
    /// Output `k` of the material's pattern program, clamped to [0, 1] (the range of every
    /// scalar material input).
    Node(u16),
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
        /// The Fresnel term's hemispherical average (for multiple scattering).
        average: Rgb,
    },
    /// The same reflectance at every angle.
    Constant(ColorSrc),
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
        /// Multiple-scattering compensation.
        multiscatter: bool,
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
        /// Multiple-scattering compensation of the metal and specular lobes.
        multiscatter: bool,
        /// The diffuse base's layering.
        layering: covray_bsdf::Layering,
        /// A clear coat.
        coat: Option<CoatSrc>,
    },
}

/// A principled material's clear coat parameters.
#[derive(Clone, Debug)]
pub struct CoatSrc {
    /// Weight.
    pub weight: FloatSrc,
    /// Artist roughness.
    pub roughness: FloatSrc,
    /// Index of refraction.
    pub ior: f32,
    /// Tint.
    pub tint: ColorSrc,
}

/// K in σ²_slope = α²/K, the slope variance a GGX width stands for (module docs).
pub const GGX_SLOPE_VAR_DIVISOR: f32 = 2.0;

/// A normal map as a material applies it.
#[derive(Clone, Copy, Debug)]
pub struct NormalMapSrc {
    /// Index of a [`Texture::NormalMap`].
    pub tex: u32,
    /// Multiplier on the tangent-space slopes.
    pub strength: f32,
}

/// The slopes of a height map below its mesh's dicing rate (`scene::displace`): a LEAN
/// pyramid looked up over the diced cell convolved with the footprint, covariance only.
#[derive(Clone, Copy, Debug)]
pub struct SubDicingSrc {
    /// Index of a [`Texture::NormalMap`] built from the height map's gradients.
    pub tex: u32,
    /// The diced cell as a uv covariance (a box of the cell's width: w²/12 per axis).
    pub cell: crate::texture::UvCovariance,
}

/// A material's coverage: stochastic pass-through (threshold 0) or a cutout.
#[derive(Clone, Debug)]
pub struct OpacitySrc {
    /// Coverage α in [0, 1].
    pub alpha: FloatSrc,
    /// Cutout threshold: α < threshold passes, else opaque; 0 = fractional.
    pub threshold: f32,
}

impl OpacitySrc {
    /// True when the hit lets the path through: a cutout compares α with the threshold; a
    /// fractional coverage passes with probability 1 − α, decided by `u` ∈ [0, 1). `outs` are
    /// the material's pattern outputs at the hit (empty without a program).
    #[inline]
    pub fn passes(&self, ctx: &TexCtx, textures: &[Texture], outs: &[Reg], u: f32) -> bool {
        let a = self.alpha.eval(ctx, textures, outs).clamp(0.0, 1.0);
        if self.threshold > 0.0 { a < self.threshold } else { u >= a }
    }
}

/// The uniform number in [0, 1) that decides a fractional pass-through at `hit`: a hash of
/// the hit point and distance. The material has no sampler dimension of its own; each
/// sample's hit point differs (pixel jitter, lens and scattering samples vary it
/// continuously), so the choice is a fresh one per sample, and the render stays a
/// deterministic function of the seed.
#[inline]
pub fn pass_through_number(hit: &SurfaceHit) -> f32 {
    let mut h: u64 = 0x9e37_79b9_7f4a_7c15;
    for b in [hit.p.x.to_bits(), hit.p.y.to_bits(), hit.p.z.to_bits(), hit.t.to_bits()] {
        h ^= b as u64;
        h = h.wrapping_mul(0xbf58_476d_1ce4_e5b9);
        h ^= h >> 31;
    }
    h = h.wrapping_mul(0x94d0_49bb_1331_11eb);
    h ^= h >> 29;
    (h >> 40) as f32 / (1u64 << 24) as f32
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
    /// Tangent-space normal map, if any.
    pub normal_map: Option<NormalMapSrc>,
    /// Height-map detail below the dicing rate of displaced geometry, if any.
    pub sub_dicing: Option<SubDicingSrc>,
    /// Coverage (absent = opaque).
    pub opacity: Option<OpacitySrc>,
    /// The pattern output that gives the shading normal (a Bump's), if any: its mean is the
    /// normal in world space, its covariance the slope variance the lobe takes on.
    pub normal: Option<u16>,
    /// Apply the bump correction (`covray_bsdf::world`) under a normal map or graph normal.
    pub bump_correction: bool,
    /// The compiled pattern graph whose outputs `ColorSrc::Node` and `FloatSrc::Node` read.
    pub program: Option<std::sync::Arc<Program>>,
}

impl ColorSrc {
    #[inline]
    fn eval(&self, ctx: &TexCtx, textures: &[Texture], outs: &[Reg]) -> Rgb {
        match self {
            ColorSrc::Const(c) => *c,
            ColorSrc::Tex { tex, scale, bias } => textures[*tex as usize].eval_rgb(ctx) * *scale + *bias,
            ColorSrc::Node(k) => {
                let m = outs.get(*k as usize).map_or([0.0; 3], |r| r.m);
                // max() also turns NaN into 0; the ceiling is the texels' (an Exponent node
                // overflows f32 long before a colour means anything).
                let c = |x: f32| if x > 0.0 { x.min(crate::texture::MAX_TEXEL) } else { 0.0 };
                Rgb::new(c(m[0]), c(m[1]), c(m[2]))
            }
        }
    }
}

impl FloatSrc {
    #[inline]
    fn eval(&self, ctx: &TexCtx, textures: &[Texture], outs: &[Reg]) -> f32 {
        match self {
            FloatSrc::Const(v) => *v,
            FloatSrc::Tex { tex, channel, scale, bias } => {
                textures[*tex as usize].eval(ctx)[*channel as usize] * *scale + *bias
            }
            FloatSrc::Node(k) => {
                outs.get(*k as usize).map_or(0.0, |r| if r.m[0] > 0.0 { r.m[0].min(1.0) } else { 0.0 })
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

/// Widens GGX widths (`ax`, `ay`) along `frame`'s tangents by a slope covariance
/// `[xx, xy, yy]` in the same axes: the total covariance is diagonalized and the frame turned
/// to its major axis (module docs). Returns the frame, the new widths and the map's share of
/// the total slope variance (the Beckmann share of the widened lobe, module docs).
#[inline]
pub fn widen_lobe(frame: Frame, ax: f32, ay: f32, cov: [f32; 3]) -> (Frame, f32, f32, f32) {
    if cov == [0.0; 3] {
        return (frame, ax, ay, 0.0);
    }
    let k = GGX_SLOPE_VAR_DIVISOR;
    let (a, b, c) = (ax * ax / k + cov[0], cov[1], ay * ay / k + cov[2]);
    let mean = 0.5 * (a + c);
    let r = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let hi = mean + r;
    let lo = if hi > 0.0 { ((a * c - b * b) / hi).clamp(0.0, hi) } else { 0.0 };
    if !(hi.is_finite() && lo.is_finite()) {
        return (frame, ax, ay, 0.0);
    }
    let share = beckmann_share(cov, a + c);
    let phi = 0.5 * (2.0 * b).atan2(a - c);
    let (sin, cos) = phi.sin_cos();
    let s = frame.s * cos + frame.t * sin;
    let turned = Frame { s, t: frame.n.cross(s), n: frame.n };
    (turned, (k * hi).sqrt(), (k * lo).sqrt(), share)
}

/// The map's share tr Σ_map / tr Σ_total of a lobe's total slope variance (trace `total`):
/// the Beckmann share of the widened lobe (module docs).
#[inline]
fn beckmann_share(cov: [f32; 3], total: f32) -> f32 {
    let s = (cov[0] + cov[2]) / total;
    if s > 0.0 { s.min(1.0) } else { 0.0 }
}

impl NormalMapSrc {
    /// The frame with the filtered mean normal and the slope covariance in its tangent axes.
    #[inline]
    fn apply(&self, hit: &SurfaceHit, textures: &[Texture], ctx: &TexCtx) -> (Frame, [f32; 3]) {
        let base = Material::shading_frame(hit);
        let Texture::NormalMap(map) = &textures[self.tex as usize] else {
            return (base, [0.0; 3]);
        };
        let st: SlopeStats = map.stats(ctx).scaled(self.strength);
        let w = bitangent_sign(base.n, base.s, hit.dpdv);
        let n = base.s * st.mean.x + base.t * (w * st.mean.y) + base.n;
        let n = n.normalize_or_zero();
        if !n.is_finite() || n == Vec3A::ZERO {
            return (base, [0.0; 3]);
        }
        let frame = Frame::from_z_and_tangent(n, base.s);
        (frame, [st.cov[0], w * st.cov[1], st.cov[2]])
    }
}

/// The shading frame from a pattern output (a Bump's or a normal map's normal) and its
/// covariance as a slope covariance in the shading frame's tangent axes (as
/// [`NormalMapSrc::apply`] gives a map's); the plain shading frame when the output is missing
/// or not a usable normal.
#[inline]
fn graph_normal(hit: &SurfaceHit, out: Option<&Reg>) -> (Frame, [f32; 3]) {
    let base = Material::shading_frame(hit);
    let Some(r) = out else {
        return (base, [0.0; 3]);
    };
    let n = Vec3A::from(r.m).normalize_or_zero();
    if !n.is_finite() || n == Vec3A::ZERO {
        return (base, [0.0; 3]);
    }
    let frame = Frame::from_z_and_tangent(n, base.s);
    let [xx, xy, xz, yy, yz, zz] = r.c;
    let q = |a: Vec3A, b: Vec3A| {
        a.x * (xx * b.x + xy * b.y + xz * b.z)
            + a.y * (xy * b.x + yy * b.y + yz * b.z)
            + a.z * (xz * b.x + yz * b.y + zz * b.z)
    };
    // In the shading frame's tangent axes, as a normal map's slope covariance is taken: the
    // two paths agree.
    let cov = [q(base.s, base.s), q(base.s, base.t), q(base.t, base.t)];
    if cov.iter().all(|x| x.is_finite()) && cov[0] >= 0.0 && cov[2] >= 0.0 {
        (frame, cov)
    } else {
        (frame, [0.0; 3])
    }
}

impl Material {
    /// Runs the material's pattern program at `hit` over the footprint in `ctx` into `buf`;
    /// the outputs that `ColorSrc::Node` and `FloatSrc::Node` index (empty without a program).
    #[inline]
    pub fn pattern_outputs<'a>(
        &self,
        hit: &SurfaceHit,
        textures: &[Texture],
        ctx: &TexCtx,
        buf: &'a mut [Reg; MAX_OUTPUTS],
    ) -> &'a [Reg] {
        let Some(p) = &self.program else {
            return &[];
        };
        let pc = PatternCtx {
            uv: ctx.uv,
            uv_cov: [ctx.cov.uu as f32, ctx.cov.uv as f32, ctx.cov.vv as f32],
            p: hit.p,
            p_cov: ctx.p_cov,
            n: hit.ns,
            ng: hit.ng,
            dpdu: hit.dpdu,
            dpdv: hit.dpdv,
            tangent: hit.tangent,
            textures,
            stencil: true,
            attrs: hit.attrs,
        };
        let n = p.run_outputs(&pc, buf);
        &buf[..n]
    }

    /// True when the path passes through the surface at `hit` (its opacity; see
    /// [`OpacitySrc::passes`]), with the pattern evaluated at the point.
    #[inline]
    pub fn passes_through(&self, hit: &SurfaceHit, textures: &[Texture]) -> bool {
        let Some(o) = &self.opacity else {
            return false;
        };
        let ctx = TexCtx::point(hit.uv);
        let mut buf = [Reg::default(); MAX_OUTPUTS];
        let outs = self.pattern_outputs(hit, textures, &ctx, &mut buf);
        o.passes(&ctx, textures, outs, pass_through_number(hit))
    }

    /// True when the model can transmit light (so back faces are not mirrored to the front).
    /// Opacity does not count: the null BSDF passes straight through from either side.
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
    ///
    /// A hit that the material's opacity lets through gets the null BSDF: a smooth interface
    /// of relative index 1 (no Fresnel reflection, no bending, weight 1), so the path goes on
    /// straight as a specular event, and the albedo is 0.
    #[inline]
    pub fn bsdf(&self, hit: &SurfaceHit, textures: &[Texture], ctx: &TexCtx) -> (Bsdf, Rgb) {
        let mut outs = [Reg::default(); MAX_OUTPUTS];
        let outs = self.pattern_outputs(hit, textures, ctx, &mut outs);
        if let Some(o) = &self.opacity
            && o.passes(ctx, textures, outs, pass_through_number(hit))
        {
            let null = Dielectric::new(0.0, 0.0, 1.0, Rgb::ONE);
            return (Bsdf::new(Self::shading_frame(hit), hit.ng, null.into()), Rgb::ZERO);
        }
        let ctx = *ctx;
        let (mut frame, mut cov) = match (&self.normal_map, self.normal) {
            (Some(nm), _) => nm.apply(hit, textures, &ctx),
            (None, Some(k)) => graph_normal(hit, outs.get(k as usize)),
            (None, None) => (Self::shading_frame(hit), [0.0; 3]),
        };
        if let Some(sd) = &self.sub_dicing
            && let Texture::NormalMap(map) = &textures[sd.tex as usize]
        {
            // The geometry shows the mean slope of every diced cell; its spread inside the cell
            // (and over the footprint) becomes lobe width. Expressed in the frame's tangents.
            let f = ctx.cov;
            let sum = crate::texture::UvCovariance {
                uu: f.uu + sd.cell.uu,
                uv: f.uv + sd.cell.uv,
                vv: f.vv + sd.cell.vv,
            };
            let st = map.stats(&TexCtx::with_covariance(ctx.uv, sum));
            let w = bitangent_sign(frame.n, frame.s, hit.dpdv);
            cov = [cov[0] + st.cov[0], cov[1] + w * st.cov[1], cov[2] + st.cov[2]];
        }
        let mut widen = |ax: f32, ay: f32| {
            let (f, ax, ay, share) = widen_lobe(frame, ax, ay, cov);
            frame = f;
            (ax, ay, share)
        };
        let (bxdf, albedo): (Bxdf, Rgb) = match &self.kind {
            MaterialKind::Diffuse { reflectance } => {
                let r = reflectance.eval(&ctx, textures, outs);
                (Diffuse::new(r).into(), r)
            }
            MaterialKind::Conductor { roughness, anisotropy, fresnel, multiscatter } => {
                let (ax0, ay0) = alphas(roughness.eval(&ctx, textures, outs), *anisotropy);
                let (ax, ay, share) = widen(ax0, ay0);
                let (f, albedo) = match fresnel {
                    FresnelSrc::Schlick(f0) => {
                        let f0 = f0.eval(&ctx, textures, outs);
                        (ConductorFresnel::Schlick(f0), f0)
                    }
                    FresnelSrc::Constant(c) => {
                        let c = c.eval(&ctx, textures, outs);
                        (ConductorFresnel::Constant(c), c)
                    }
                    FresnelSrc::Complex { eta, k, .. } => {
                        let f0 = covray_bsdf::fresnel::fr_conductor_rgb(1.0, *eta, *k);
                        (ConductorFresnel::Complex { eta: *eta, k: *k }, f0)
                    }
                };
                let mut c = Conductor::new(ax, ay, f).with_beckmann_share(share);
                if *multiscatter {
                    // Closed forms for Schlick and constant; the complex index's is stored.
                    let fss = match fresnel {
                        FresnelSrc::Complex { average, .. } => *average,
                        _ => f.hemispherical_average(),
                    };
                    c = c.with_multiscatter(fss);
                }
                (c.with_widening_compensation(ax0, ay0).into(), albedo)
            }
            MaterialKind::Dielectric { roughness, ior, transmittance } => {
                let (a, _) = alphas(roughness.eval(&ctx, textures, outs), 0.0);
                // Glass keeps plain GGX (covray_bsdf::principled docs): no Beckmann share.
                let (ax, ay, _) = widen(a, a);
                let t = transmittance.eval(&ctx, textures, outs);
                (Dielectric::new(ax, ay, *ior, t).with_widening_compensation(a, a).into(), t)
            }
            MaterialKind::Principled {
                base_color,
                metallic,
                roughness,
                ior,
                specular,
                specular_tint,
                transmission,
                multiscatter,
                layering,
                coat,
            } => {
                let base = base_color.eval(&ctx, textures, outs);
                let coat = coat.as_ref().map_or_else(CoatParams::default, |c| CoatParams {
                    weight: c.weight.eval(&ctx, textures, outs),
                    alpha: alphas(c.roughness.eval(&ctx, textures, outs), 0.0).0,
                    eta: c.ior,
                    tint: c.tint.eval(&ctx, textures, outs),
                });
                let (a0, _) = alphas(roughness.eval(&ctx, textures, outs), 0.0);
                // One isotropic width: keep the trace of the total slope covariance.
                let a2 = a0 * a0 + 0.5 * GGX_SLOPE_VAR_DIVISOR * (cov[0] + cov[2]);
                let a = a2.sqrt();
                let share = beckmann_share(cov, 2.0 * a2 / GGX_SLOPE_VAR_DIVISOR);
                let p = Principled::new(PrincipledParams {
                    base_color: base,
                    metallic: metallic.eval(&ctx, textures, outs),
                    alpha: a,
                    eta: *ior,
                    specular: *specular,
                    specular_tint: *specular_tint,
                    transmission: transmission.eval(&ctx, textures, outs),
                    multiscatter: *multiscatter,
                    layering: *layering,
                    coat,
                })
                .with_beckmann_share(share)
                .with_widening_compensation(a0);
                (p.into(), base)
            }
        };
        let bsdf = Bsdf::new(frame, hit.ng, bxdf);
        let tilted = self.normal_map.is_some() || self.normal.is_some();
        if self.bump_correction && tilted {
            return (bsdf.with_bump_correction(hit.ns), albedo);
        }
        (bsdf, albedo)
    }
}

impl ColorSrc {
    /// The texture this parameter reads, if any.
    pub fn texture(&self) -> Option<u32> {
        match self {
            ColorSrc::Tex { tex, .. } => Some(*tex),
            ColorSrc::Const(_) | ColorSrc::Node(_) => None,
        }
    }
}

impl FloatSrc {
    /// The texture this parameter reads, if any.
    pub fn texture(&self) -> Option<u32> {
        match self {
            FloatSrc::Tex { tex, .. } => Some(*tex),
            FloatSrc::Const(_) | FloatSrc::Node(_) => None,
        }
    }
}

impl Material {
    /// True when the BSDF's sampling densities can depend on texture lookups (and so on the
    /// footprint they are filtered over): through a normal map or sub-dicing slopes (the
    /// shading frame and lobe width), a roughness texture, or the textured weights a
    /// principled material picks its lobes by. Colour textures of the other models scale the
    /// value only.
    pub fn pdf_reads_textures(&self) -> bool {
        if self.normal_map.is_some() || self.sub_dicing.is_some() {
            return true;
        }
        match &self.kind {
            MaterialKind::Diffuse { .. } => false,
            MaterialKind::Conductor { roughness, .. } | MaterialKind::Dielectric { roughness, .. } => {
                roughness.texture().is_some()
            }
            MaterialKind::Principled { .. } => !self.textures().is_empty(),
        }
    }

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
                if let FresnelSrc::Schlick(f0) | FresnelSrc::Constant(f0) = fresnel {
                    push(f0.texture());
                }
                push(roughness.texture());
            }
            MaterialKind::Dielectric { roughness, transmittance, .. } => {
                push(transmittance.texture());
                push(roughness.texture());
            }
            MaterialKind::Principled { base_color, metallic, roughness, transmission, coat, .. } => {
                push(base_color.texture());
                push(roughness.texture());
                push(metallic.texture());
                push(transmission.texture());
                if let Some(c) = coat {
                    push(c.weight.texture());
                    push(c.roughness.texture());
                    push(c.tint.texture());
                }
            }
        }
        if let Some(o) = &self.opacity {
            push(o.alpha.texture());
        }
        // Emission, the normal map and sub-dicing slopes read the footprint too.
        push(self.emission.as_ref().and_then(|e| e.texture()));
        push(self.normal_map.as_ref().map(|n| n.tex));
        push(self.sub_dicing.as_ref().map(|n| n.tex));
        out
    }
}
