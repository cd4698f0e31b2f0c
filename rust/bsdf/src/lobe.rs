//! The microfacet reflection lobe of the conductor and principled models: GGX, or, where
//! normal-map filtering widened it, a blend of GGX and the map's facet aggregate of the same
//! widths.
//!
//! A filtered normal map stands for the mixture of its narrow lobes around the bumps' normals:
//! in slope space, the base GGX lobe of width α convolved with the Gaussian of the footprint's
//! slope covariance Σ (LEAN, Olano & Baker 2010). The convolution has a GGX core and tail
//! where α² dominates, and the Gaussian (Beckmann) shape where Σ does; a single GGX lobe of
//! the widened width α'² = α² + 2Σ is too peaked in its core and far too heavy in its tail
//! when Σ dominates (at α = 0.04 under slopes of rms 0.25, 0.7x the convolution at slope 0.4
//! and 15x it at slope 1: a highlight with a dark ring and a glowing skirt). THEORY.md §8.3
//! recommends the Beckmann NDF that LEAN defines. Both limits are kept by the blend
//!
//! ```text
//! f = (1 − b) f_GGX(α') + b f_map(α'),   b = 2 tr Σ / (tr diag(α²) + 2 tr Σ)
//! ```
//!
//! (b: the map's share of the total slope variance, computed by the material). f_GGX is the
//! full microfacet BRDF with Smith masking. f_map is what a supersampled normal map converges
//! to when its facets' normals have the Beckmann NDF D: each facet mirrors wo and counts with
//! the area it covers on the surface, so f_map cos θi = D(m) cos θm / (4 |wo·m|)
//! ([`Beckmann::map_aggregate`]). A normal map has no relief, so there is no masking, and
//! the projected-area weighting of microfacet theory does not apply either: a Smith-masked
//! Beckmann lobe in its place was right within 6% up to 35° of incidence, but at 60–75° its
//! skirt was twice the supersampled one (the `normal_map_highlight` suite, now within 5% at
//! 0–75°). f_map integrates to the share of facets that face wo and reflect above the horizon,
//! which loses light at grazing incidence just as the supersampled map does. It is not
//! reciprocal, like the normal-mapped surface: light paths get its adjoint (cos θo in place of
//! cos θi, selected by [`Transport`]). In slope space the blend's distance (L1) to the
//! convolution is 0.03–0.13 over α 0.04–0.5 and slope rms 0.05–0.3, against 0.06–0.38 for
//! GGX alone and 0.03–0.37 for Beckmann alone (measured by 2-D FFT convolution on a 1601²
//! slope grid).
//!
//! Sampling picks the part by the first sample number (split, not redrawn, so the sample
//! stays stratified): GGX by its visible normals (bounded to those that can reflect above the
//! horizon, Eto & Tokuyoshi 2023, `crate::bounded_vndf`), the map part by its NDF, which
//! samples it exactly (f_map cos θi / pdf = 1 for radiance); the density is the blend of the
//! two.

use crate::Transport;
use crate::beckmann::Beckmann;
use crate::microfacet::TrowbridgeReitz;
use covray_math::{Vec2, Vec3A};

/// A GGX lobe, or a GGX–Beckmann blend of one width (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MicrofacetLobe {
    ggx: TrowbridgeReitz,
    /// The Beckmann share b in [0, 1] (0: plain GGX).
    b: f32,
}

impl MicrofacetLobe {
    /// A plain GGX lobe.
    #[inline]
    pub fn ggx(alpha_x: f32, alpha_y: f32) -> Self {
        Self { ggx: TrowbridgeReitz::new(alpha_x, alpha_y), b: 0.0 }
    }

    /// The same widths with Beckmann share `b` (clamped to [0, 1]; NaN counts as 0).
    #[inline]
    pub fn with_beckmann_share(self, b: f32) -> Self {
        Self { b: if b > 0.0 { b.min(1.0) } else { 0.0 }, ..self }
    }

    /// The GGX part (its widths are the lobe's).
    #[inline(always)]
    pub fn ggx_part(&self) -> &TrowbridgeReitz {
        &self.ggx
    }

    /// The Beckmann part of the same widths.
    #[inline(always)]
    pub fn beckmann_part(&self) -> Beckmann {
        Beckmann::new(self.ggx.alpha_x(), self.ggx.alpha_y())
    }

    /// The Beckmann share b.
    #[inline(always)]
    pub fn beckmann_share(&self) -> f32 {
        self.b
    }

    /// αx.
    #[inline(always)]
    pub fn alpha_x(&self) -> f32 {
        self.ggx.alpha_x()
    }

    /// αy.
    #[inline(always)]
    pub fn alpha_y(&self) -> f32 {
        self.ggx.alpha_y()
    }

    /// True when both widths are below the delta threshold ([`TrowbridgeReitz::effectively_smooth`]).
    #[inline(always)]
    pub fn effectively_smooth(&self) -> bool {
        self.ggx.effectively_smooth()
    }

    /// f with F = 1: (1 − b) GGX's D G2 / (4 |cos θo| |cos θi|) plus b times the normal map's
    /// aggregate of Beckmann facets ([`Beckmann::map_aggregate`], whose form depends on `mode`).
    #[inline]
    pub fn reflection_dg(&self, wo: Vec3A, wi: Vec3A, wm: Vec3A, mode: Transport) -> f32 {
        let g = self.ggx.reflection_dg(wo, wi, wm);
        if self.b == 0.0 {
            return g;
        }
        (1.0 - self.b) * g + self.b * self.beckmann_part().map_aggregate(wo, wi, wm, mode)
    }

    /// Density of `wi = reflect(wo, wm)` under [`MicrofacetLobe::sample_normal`].
    #[inline]
    pub fn reflection_pdf(&self, wo: Vec3A, wm: Vec3A) -> f32 {
        let g = self.ggx.bounded_reflection_pdf(wo, wm);
        if self.b == 0.0 {
            return g;
        }
        (1.0 - self.b) * g + self.b * self.beckmann_part().reflection_pdf(wo, wm)
    }

    /// A microfacet normal to reflect `wo` about (z ≥ 0): from the Beckmann part when
    /// u.x < b (u.x rescaled), else a visible GGX normal from the bounded cap
    /// (crate::bounded_vndf), which skips most normals that reflect below the horizon.
    #[inline]
    pub fn sample_normal(&self, wo: Vec3A, u: Vec2) -> Vec3A {
        if self.b > 0.0 && u.x < self.b {
            let ux = (u.x / self.b).min(1.0 - f32::EPSILON);
            return self.beckmann_part().sample(Vec2::new(ux, u.y));
        }
        if self.b == 0.0 {
            return self.ggx.sample_reflection_normal(wo, u);
        }
        let ux = ((u.x - self.b) / (1.0 - self.b)).clamp(0.0, 1.0 - f32::EPSILON);
        self.ggx.sample_reflection_normal(wo, Vec2::new(ux, u.y))
    }
}
