//! covray-bsdf: scattering models in the local shading frame.
//!
//! The contract (written once, here; every model follows it):
//! - Directions are unit vectors in the local frame (normal = +z), both pointing **away** from
//!   the surface: `wo` towards the viewer / previous vertex, `wi` towards the light / next vertex.
//! - `eval(wo, wi)` returns the BSDF value f(wo, wi) **without** the cosine factor. Delta lobes
//!   evaluate to zero.
//! - `pdf(wo, wi)` is the solid-angle density with which `sample` produces `wi`; zero for delta
//!   lobes.
//! - `sample(wo, uc, u)` draws `wi` and returns `BsdfSample { f, wi, pdf, flags, eta }` with `f`
//!   and `pdf` separately (bidirectional methods need both). For a delta lobe `pdf` is the
//!   discrete probability of choosing that lobe and `f` is the lobe's weight divided by |cos θi|,
//!   so `f |cos θi| / pdf` is the path throughput update for every kind of lobe.
//! - `Transport::Importance` selects the adjoint BSDF (light paths); the only difference inside
//!   a model is the η² radiance scaling at refraction, applied in the dielectric models.
//!
//! Further conventions of this crate:
//! - Reflection lobes are two-sided: a `wo` with z < 0 is handled by mirroring, so a model
//!   reflects on whichever side `wo` is. Only refraction distinguishes the sides: for the
//!   dielectric models `wo.z < 0` means the ray travels inside the medium of index `eta`
//!   (the exterior has index 1). One-sided materials are the renderer's business.
//! - Cosines below [`covray_math::float::COS_GRAZING`] evaluate to zero and are never sampled.
//! - The world-space [`Bsdf`] wrapper owns the two corrections that need the geometric normal
//!   (light-leak guard and the shading-normal adjoint), so models never see it.

#[cfg(test)]
mod albedo_quadrature;
#[rustfmt::skip] // generated (albedo_quadrature.rs tests), one table row per line
mod albedo_tables;
pub mod beckmann;
mod bounded_vndf;
pub mod coat;
pub mod conductor;
pub mod dielectric;
pub mod diffuse;
pub mod fresnel;
pub mod lobe;
pub mod microfacet;
pub mod multiscatter;
pub mod principled;
#[rustfmt::skip] // generated (albedo_quadrature.rs tests), one table row per line
mod specular_tables;
mod world;

pub use coat::CoatParams;
pub use conductor::{Conductor, ConductorFresnel};
pub use dielectric::Dielectric;
pub use diffuse::Diffuse;
pub use lobe::MicrofacetLobe;
pub use microfacet::{Smith, TrowbridgeReitz, WideningCompensation};
pub use principled::{Layering, Principled, PrincipledParams};
pub use world::{Bsdf, WorldSample};

use covray_math::{Rgb, Vec2, Vec3A};
use std::ops::{BitAnd, BitOr, BitOrAssign};

/// Which quantity a path carries: radiance (camera paths) or importance (light paths).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Transport {
    /// Camera paths: `wo` looks towards the camera, the BSDF is used as is.
    #[default]
    Radiance,
    /// Light paths: the adjoint BSDF (no η² scaling at refraction).
    Importance,
}

/// The kind of a lobe or of a set of lobes: a small bit set.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct LobeFlags(u8);

impl LobeFlags {
    /// No lobe (a black surface).
    pub const NONE: Self = Self(0);
    /// Scatters to the side of `wo`.
    pub const REFLECTION: Self = Self(1);
    /// Scatters through the surface.
    pub const TRANSMISSION: Self = Self(2);
    /// A lobe spread over the whole hemisphere.
    pub const DIFFUSE: Self = Self(4);
    /// A rough microfacet lobe.
    pub const GLOSSY: Self = Self(8);
    /// A Dirac delta lobe (mirror or perfect refraction).
    pub const SPECULAR: Self = Self(16);
    /// Lambertian reflection.
    pub const DIFFUSE_REFLECTION: Self = Self(1 | 4);
    /// Rough reflection.
    pub const GLOSSY_REFLECTION: Self = Self(1 | 8);
    /// Rough transmission.
    pub const GLOSSY_TRANSMISSION: Self = Self(2 | 8);
    /// Mirror reflection.
    pub const SPECULAR_REFLECTION: Self = Self(1 | 16);
    /// Perfect refraction.
    pub const SPECULAR_TRANSMISSION: Self = Self(2 | 16);

    /// The raw bits.
    #[inline(always)]
    pub const fn bits(self) -> u8 {
        self.0
    }
    /// True when no bit is set.
    #[inline(always)]
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }
    /// True when every bit of `other` is set in `self`.
    #[inline(always)]
    pub const fn contains(self, other: Self) -> bool {
        self.0 & other.0 == other.0
    }
    /// True when `self` and `other` share a bit.
    #[inline(always)]
    pub const fn intersects(self, other: Self) -> bool {
        self.0 & other.0 != 0
    }
    /// Has a reflection lobe.
    #[inline(always)]
    pub const fn is_reflection(self) -> bool {
        self.intersects(Self::REFLECTION)
    }
    /// Has a transmission lobe.
    #[inline(always)]
    pub const fn is_transmission(self) -> bool {
        self.intersects(Self::TRANSMISSION)
    }
    /// Has a diffuse lobe.
    #[inline(always)]
    pub const fn is_diffuse(self) -> bool {
        self.intersects(Self::DIFFUSE)
    }
    /// Has a glossy lobe.
    #[inline(always)]
    pub const fn is_glossy(self) -> bool {
        self.intersects(Self::GLOSSY)
    }
    /// Has a delta lobe.
    #[inline(always)]
    pub const fn is_specular(self) -> bool {
        self.intersects(Self::SPECULAR)
    }
    /// Has a lobe that light sampling (next-event estimation) can reach: diffuse or glossy.
    #[inline(always)]
    pub const fn is_non_specular(self) -> bool {
        self.intersects(Self(4 | 8))
    }
}

impl BitOr for LobeFlags {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, rhs: Self) -> Self {
        Self(self.0 | rhs.0)
    }
}

impl BitOrAssign for LobeFlags {
    #[inline(always)]
    fn bitor_assign(&mut self, rhs: Self) {
        self.0 |= rhs.0;
    }
}

impl BitAnd for LobeFlags {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, rhs: Self) -> Self {
        Self(self.0 & rhs.0)
    }
}

/// One sampled scattering direction (see the contract at the top of the crate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    /// BSDF value at `wi` (for a delta lobe: its weight divided by |cos θi|).
    pub f: Rgb,
    /// The sampled direction, pointing away from the surface.
    pub wi: Vec3A,
    /// Solid-angle density of `wi` (for a delta lobe: the discrete lobe probability).
    pub pdf: f32,
    /// The lobe that produced the sample.
    pub flags: LobeFlags,
    /// Relative index of refraction crossed, η(wi side) / η(wo side); 1 for reflection.
    pub eta: f32,
}

impl BsdfSample {
    /// The throughput update f |cos θi| / pdf (zero when pdf is zero). `wi` must be in the
    /// frame where z is the shading normal (the local frame; the world-space [`Bsdf`] applies
    /// its own cosine).
    #[inline]
    pub fn weight(&self) -> Rgb {
        if self.pdf > 0.0 { self.f * (self.wi.z.abs() / self.pdf) } else { Rgb::ZERO }
    }

    /// True when the sample came from a delta lobe.
    #[inline(always)]
    pub fn is_specular(&self) -> bool {
        self.flags.is_specular()
    }

    /// True when the sample crossed the surface.
    #[inline(always)]
    pub fn is_transmission(&self) -> bool {
        self.flags.is_transmission()
    }
}

/// A scattering model in the local shading frame (see the crate-level contract).
pub trait BxdfModel {
    /// The lobes this model has.
    fn flags(&self) -> LobeFlags;
    /// f(wo, wi), without the cosine; zero for delta lobes.
    fn eval(&self, wo: Vec3A, wi: Vec3A, mode: Transport) -> Rgb;
    /// Draws `wi` given `wo` from one lobe-choice number `uc` and a 2D sample `u`.
    fn sample(&self, wo: Vec3A, uc: f32, u: Vec2, mode: Transport) -> Option<BsdfSample>;
    /// Solid-angle density with which [`BxdfModel::sample`] produces `wi`.
    fn pdf(&self, wo: Vec3A, wi: Vec3A, mode: Transport) -> f32;
}

/// The closed set of covray's scattering models.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bxdf {
    /// Lambertian reflection.
    Diffuse(Diffuse),
    /// Smooth or GGX metal.
    Conductor(Conductor),
    /// Smooth or GGX glass.
    Dielectric(Dielectric),
    /// The principled layering (metal, glass, specular over diffuse).
    Principled(Principled),
}

/// Implements [`BxdfModel`] for [`Bxdf`] by forwarding every method to the variant, and
/// `From<Variant> for Bxdf`.
macro_rules! delegate_bxdf {
    ($($v:ident),*) => {
        impl BxdfModel for Bxdf {
            #[inline]
            fn flags(&self) -> LobeFlags {
                match self { $(Bxdf::$v(b) => b.flags(),)* }
            }
            #[inline]
            fn eval(&self, wo: Vec3A, wi: Vec3A, mode: Transport) -> Rgb {
                match self { $(Bxdf::$v(b) => b.eval(wo, wi, mode),)* }
            }
            #[inline]
            fn sample(&self, wo: Vec3A, uc: f32, u: Vec2, mode: Transport) -> Option<BsdfSample> {
                match self { $(Bxdf::$v(b) => b.sample(wo, uc, u, mode),)* }
            }
            #[inline]
            fn pdf(&self, wo: Vec3A, wi: Vec3A, mode: Transport) -> f32 {
                match self { $(Bxdf::$v(b) => b.pdf(wo, wi, mode),)* }
            }
        }
        $(impl From<$v> for Bxdf {
            #[inline]
            fn from(b: $v) -> Self { Bxdf::$v(b) }
        })*
    };
}

delegate_bxdf!(Diffuse, Conductor, Dielectric, Principled);

impl Bxdf {
    /// The GGX widths (α_x, α_y) of the model's microfacet lobes along the shading frame's
    /// tangents, which the covariance tracer turns into the lobe's angular covariance
    /// (THEORY.md §4.2; DESIGN.md §3: the BSDF exposes its lobe so that `covariance` never
    /// needs to know the models). Diffuse has none and returns (0, 0); a smooth lobe returns
    /// its clamped near-zero width, which the caller never uses because such samples are
    /// flagged specular.
    #[inline]
    pub fn microfacet_alphas(&self) -> (f32, f32) {
        match self {
            Bxdf::Diffuse(_) => (0.0, 0.0),
            Bxdf::Conductor(c) => (c.distribution().alpha_x(), c.distribution().alpha_y()),
            Bxdf::Dielectric(d) => (d.distribution().alpha_x(), d.distribution().alpha_y()),
            Bxdf::Principled(p) => p.microfacet_alphas(),
        }
    }

    /// The Beckmann share b of the model's reflection lobe (a GGX–Beckmann blend after
    /// normal-map filtering, [`lobe`]; 0 for plain GGX and for models without one).
    #[inline]
    pub fn beckmann_share(&self) -> f32 {
        match self {
            Bxdf::Conductor(c) => c.distribution().beckmann_share(),
            Bxdf::Principled(p) => p.beckmann_share(),
            Bxdf::Diffuse(_) | Bxdf::Dielectric(_) => 0.0,
        }
    }
}
