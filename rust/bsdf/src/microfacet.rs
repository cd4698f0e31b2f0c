//! The anisotropic GGX / Trowbridge-Reitz microfacet distribution.
//!
//! - D: Trowbridge & Reitz 1975; Walter et al. 2007, "Microfacet Models for Refraction through
//!   Rough Surfaces", Eq. 33, in its anisotropic form (Heitz 2014, "Understanding the
//!   Masking-Shadowing Function in Microfacet-Based BRDFs", JCGT 3(2), Eq. 85), written without
//!   trigonometry: D(h) = 1 / (π αx αy (hx²/αx² + hy²/αy² + hz²)²) for unit h.
//! - Λ: Heitz 2014 Eq. 86 with α(φ)² tan²θ = (αx² wx² + αy² wy²) / wz².
//! - G: the **height-correlated** Smith masking-shadowing G2 = 1 / (1 + Λ(wo) + Λ(wi))
//!   (Heitz 2014 Eq. 99), used for reflection and refraction alike.
//! - Visible normals: D_w(h) = G1(w) max(0, w·h) D(h) / cos θ_w (Heitz 2014 Eq. 38), sampled
//!   with Heitz 2018, "Sampling the GGX Distribution of Visible Normals", JCGT 7(4), §2–3;
//!   reflection-only lobes draw them from a bounded spherical cap instead (`crate::bounded_vndf`).
//!
//! # Widening compensation
//!
//! A filtered normal map (LEAN, Olano & Baker 2010) replaces a mixture of narrow lobes around
//! tilted normals by one GGX lobe of larger width. GGX's single-scattering albedo
//! E(wo) = ∫ F D G2 / (4 |cos θo| |cos θi|) |cos θi| dωi (with F = 1) drops with the width:
//! at normal incidence from 0.99 for α = 0.09 to 0.86 for α ≈ (0.37, 0.28), mostly because
//! GGX's heavy tails reflect ~10% of the light below the horizon, which a mixture of narrow
//! lobes whose normals tilt by ~18° does not. [`WideningCompensation`] is built on the constant
//!
//! ```text
//! c = E₁(α_narrow) / E₁(α_wide),   E₁(α) = E(wo = +z; α, F = 1),
//! ```
//!
//! by which a model multiplies its widened microfacet lobe, so that the lobe keeps the narrow
//! lobe's albedo at normal incidence. Why this and not the alternatives (measured against
//! supersampled normal maps in `testkit/tests/suite/normal_map_filtering.rs`):
//! - Kulla & Conty 2017 ("Revisiting Physically Based Shading at Imageworks", SIGGRAPH course
//!   notes, §"Energy compensation") add a multiple-scattering lobe with albedo 1 − E(μo; α).
//!   Full compensation of the wide lobe would also brighten unfiltered rough metal (and break
//!   agreement with the Mitsuba/Cycles peers); compensating only the widening, i.e. restoring
//!   E(μo; α_narrow) − E(μo; α_wide) at every μo, over-restores at grazing incidence: the
//!   supersampled mixture also loses light there (its tilted normals reflect below the
//!   geometric horizon), and the restored albedo is 6.6% too high at θo = 60°.
//! - A direction-independent factor keeps the wide lobe's own angular fall-off, which mimics
//!   that grazing loss: within 1.8% of the mixture at θo = 0°, 35° and 60° for footprints
//!   up to 14 texels. Being a constant it is **reciprocal** (f(wo, wi) = f(wi, wo) still
//!   holds) and leaves sampling and `pdf` untouched.
//! - A constant alone could create energy: GGX's E(μ) is *not* largest at normal incidence
//!   (α = 0.3: E₁ = 0.88 but E(μ = 0.05) = 0.93, visible normals at grazing incidence face
//!   the viewer and rarely reflect below the horizon). So the factor of a pair is
//!   c' = min(c, 1/E_b(μo), 1/E_b(μi)), with E_b(μ) = E₁(αx, αy) · maxₖ E(μ; αₖ)/E(1; αₖ) an
//!   upper bound of the wide lobe's albedo built from the isotropic curves of its two widths
//!   (E at grazing incidence is not monotone in α, so neither width alone bounds it).
//!   It is symmetric in (wo, wi), so the lobe stays reciprocal, and its albedo is at most
//!   E(μo)/E(μo) = 1 from every direction; it departs from c only near grazing incidence.
//!
//! E₁ is tabulated over (αx, αy) ∈ [0, [`COMPENSATION_ALPHA_MAX`]]² and E(μ; α) over
//! α ∈ [0, α_max] × μ ∈ [0, 1], on grids that are dense at small α and at grazing μ
//! (x_k = x_max (k/(N−1))², interpolated bilinearly in √x), computed by quadrature over this
//! module's own visible-normal sampler (the weight of a visible normal is G2/G1(wo); the radial
//! sample number is warped towards the tail) and stored in `albedo_tables.rs`, so that no
//! render waits for them: a test recomputes them, and
//! `cargo test -p covray-bsdf --release -- --ignored regenerate_albedo_tables` rewrites the
//! file. These are Kulla & Conty's E(μ) tables; their E_avg is not needed. Widths beyond the
//! table's range use its edge.
//!
//! The tables exist for both parts of [`crate::lobe`]'s blend ([`Shape`]): GGX, and the
//! normal map's aggregate of Beckmann facets (by quadrature over its NDF sampler). The
//! aggregate keeps all the light its facets mirror above the horizon (E₁ ≈ 1), so where the
//! map dominates the constant c is below 1: it scales the aggregate down to the narrow lobes'
//! albedo. For the blend, E₁ and the albedo
//! bound are the blends of the two shapes' values (a sum of bounds bounds the sum).

use crate::albedo_tables;
use crate::lobe::MicrofacetLobe;
use covray_math::float::ALPHA_SPECULAR;
use covray_math::{PI, Vec2, Vec3A};

/// Below this α (both axes) a lobe is treated as a delta mirror / refractor by its callers.
pub const SMOOTH_ALPHA: f32 = 1e-3;

/// Anisotropic GGX with widths αx (along the first tangent) and αy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrowbridgeReitz {
    ax: f32,
    ay: f32,
}

impl TrowbridgeReitz {
    /// A distribution with widths clamped to at least [`ALPHA_SPECULAR`] (NaN counts as 0).
    #[inline]
    pub fn new(alpha_x: f32, alpha_y: f32) -> Self {
        Self { ax: alpha_x.max(ALPHA_SPECULAR), ay: alpha_y.max(ALPHA_SPECULAR) }
    }

    /// An isotropic distribution.
    #[inline]
    pub fn isotropic(alpha: f32) -> Self {
        Self::new(alpha, alpha)
    }

    /// αx.
    #[inline(always)]
    pub fn alpha_x(&self) -> f32 {
        self.ax
    }

    /// αy.
    #[inline(always)]
    pub fn alpha_y(&self) -> f32 {
        self.ay
    }

    /// True when both widths are below [`SMOOTH_ALPHA`]: callers switch to their delta lobe.
    #[inline(always)]
    pub fn effectively_smooth(&self) -> bool {
        self.ax.max(self.ay) < SMOOTH_ALPHA
    }

    /// The normal distribution D(h) for a unit `wm` (zero below the horizon).
    #[inline]
    pub fn d(&self, wm: Vec3A) -> f32 {
        if !(wm.z > 0.0) {
            return 0.0;
        }
        let x = wm.x / self.ax;
        let y = wm.y / self.ay;
        let t = x * x + y * y + wm.z * wm.z;
        1.0 / (PI * self.ax * self.ay * t * t)
    }

    /// Density of visible normals D_w(h) = G1(w) max(0, w·h) D(h) / |cos θ_w|, with `w`
    /// mirrored into the upper hemisphere first (the normals a ray from either side sees).
    #[inline]
    pub fn visible_pdf(&self, w: Vec3A, wm: Vec3A) -> f32 {
        let cz = w.z.abs();
        if cz == 0.0 {
            return 0.0;
        }
        let dot = w.dot(wm) * w.z.signum();
        if !(dot > 0.0) {
            return 0.0;
        }
        self.g1(w) * dot * self.d(wm) / cz
    }

    /// Samples a visible normal for `w` (mirrored into the upper hemisphere) following
    /// Heitz 2018: stretch to the α = 1 configuration (§3 step 1), sample the projected
    /// hemisphere as a disk with its lower half warped (step 2–3), unstretch (step 4).
    /// The result has z ≥ 0.
    #[inline]
    pub fn sample_visible(&self, w: Vec3A, u: Vec2) -> Vec3A {
        let w = if w.z < 0.0 { -w } else { w };
        let vh = Vec3A::new(self.ax * w.x, self.ay * w.y, w.z).normalize();
        let len2 = vh.x * vh.x + vh.y * vh.y;
        let t1 = if len2 > 1e-14 { Vec3A::new(-vh.y, vh.x, 0.0) / len2.sqrt() } else { Vec3A::X };
        let t2 = vh.cross(t1);
        let r = u.x.sqrt();
        let (sin_phi, cos_phi) = (2.0 * PI * u.y).sin_cos();
        let p1 = r * cos_phi;
        let s = 0.5 * (1.0 + vh.z);
        let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * sin_phi;
        let nh = p1 * t1 + p2 * t2 + (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt() * vh;
        Vec3A::new(self.ax * nh.x, self.ay * nh.y, nh.z.max(0.0)).normalize()
    }

    /// The microfacet reflection value without Fresnel, D(wm) G2(wo, wi) / (4 |cos θo| |cos θi|)
    /// (Walter et al. 2007 Eq. 20 with F = 1).
    #[inline]
    pub fn reflection_dg(&self, wo: Vec3A, wi: Vec3A, wm: Vec3A) -> f32 {
        self.d(wm) * self.g(wo, wi) / (4.0 * (wo.z * wi.z).abs())
    }

    /// Density of `wi = reflect(wo, wm)` when `wm` is a visible normal of `wo`: D_wo(wm) times
    /// the reflection Jacobian 1 / (4 |wo·wm|) (Walter et al. 2007 Eq. 14).
    #[inline]
    pub fn reflection_pdf(&self, wo: Vec3A, wm: Vec3A) -> f32 {
        self.visible_pdf(wo, wm) / (4.0 * wo.dot(wm).abs())
    }
}

/// Smith masking-shadowing from a distribution's Λ (Heitz 2014 §5).
pub trait Smith {
    /// Smith's Λ(w) (∞ at grazing).
    fn lambda(&self, w: Vec3A) -> f32;

    /// Smith masking G1(w) = 1 / (1 + Λ(w)).
    #[inline]
    fn g1(&self, w: Vec3A) -> f32 {
        1.0 / (1.0 + self.lambda(w))
    }

    /// Height-correlated masking-shadowing G2(wo, wi) = 1 / (1 + Λ(wo) + Λ(wi)).
    #[inline]
    fn g(&self, wo: Vec3A, wi: Vec3A) -> f32 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }
}

/// α(φ)² tan²θ of the direction `w` for widths (`ax`, `ay`) (Heitz 2014 Eq. 86), the
/// argument of both shapes' Λ; `None` at grazing (Λ = ∞).
#[inline]
pub(crate) fn alpha2_tan2(ax: f32, ay: f32, w: Vec3A) -> Option<f32> {
    let z2 = w.z * w.z;
    (z2 != 0.0).then(|| (ax * ax * w.x * w.x + ay * ay * w.y * w.y) / z2)
}

impl Smith for TrowbridgeReitz {
    #[inline]
    fn lambda(&self, w: Vec3A) -> f32 {
        let Some(a2t2) = alpha2_tan2(self.ax, self.ay, w) else { return f32::INFINITY };
        // (√(1+x) − 1)/2 rewritten as x / (2(√(1+x) + 1)): no cancellation for small α.
        a2t2 / (2.0 * ((1.0 + a2t2).sqrt() + 1.0))
    }
}

/// The largest GGX width the widening-compensation tables cover (larger widths use the edge).
pub const COMPENSATION_ALPHA_MAX: f32 = 2.0;
/// Grid points per axis of the tables (widths and cosines).
pub(crate) const TAB_N: usize = 33;
/// The k-th grid value x_max (k/(N−1))² (widths: dense at small α; cosines: dense at grazing).
#[inline]
pub(crate) fn grid_value(k: usize, max: f32) -> f32 {
    let t = k as f32 / (TAB_N - 1) as f32;
    max * t * t
}

/// Index and fraction of `x` ∈ [0, max] on the grid x_k = max (k/(N−1))² (interpolation in √x).
#[inline]
pub(crate) fn grid_coord(x: f32, max: f32) -> (usize, f32) {
    let x = if x > 0.0 { x.min(max) } else { 0.0 };
    let g = (x / max).sqrt() * (TAB_N - 1) as f32;
    let k = (g.floor() as usize).min(TAB_N - 2);
    (k, g - k as f32)
}

/// The two microfacet shapes the albedo tables cover ([`crate::lobe`] blends them).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// GGX / Trowbridge-Reitz.
    Ggx = 0,
    /// The normal-map aggregate of Beckmann facets ([`crate::beckmann::Beckmann::map_aggregate`]),
    /// the map's part of a blended lobe.
    MapAggregate = 1,
}

/// E₁ of `shape`: the stored table (`albedo_tables.rs`, written from the quadrature in
/// `albedo_quadrature.rs`, which a test reruns), so no render pays the quadrature.
#[inline]
pub(crate) fn e1_table(shape: Shape) -> &'static [f32] {
    match shape {
        Shape::Ggx => &albedo_tables::E1_GGX,
        Shape::MapAggregate => &albedo_tables::E1_MAP,
    }
}

/// E(μ; α) of `shape`: the stored table, as [`e1_table`].
#[inline]
pub(crate) fn e_table(shape: Shape) -> &'static [f32] {
    match shape {
        Shape::Ggx => &albedo_tables::E_GGX,
        Shape::MapAggregate => &albedo_tables::E_MAP,
    }
}

/// Bilinear lookup in a [`TAB_N`]² table at grid coordinates (i, fx), (j, fy).
#[inline]
fn bilinear(t: &[f32], (i, fx): (usize, f32), (j, fy): (usize, f32)) -> f32 {
    let at = |i: usize, j: usize| t[i * TAB_N + j];
    let lo = at(i, j) + (at(i + 1, j) - at(i, j)) * fx;
    let hi = at(i, j + 1) + (at(i + 1, j + 1) - at(i, j + 1)) * fx;
    lo + (hi - lo) * fy
}

/// The single-scattering albedo at normal incidence with F = 1, E₁(αx, αy), of `shape`, from
/// the table (module docs; E₁ is symmetric in its two widths).
#[inline]
pub fn normal_incidence_albedo(shape: Shape, alpha_x: f32, alpha_y: f32) -> f32 {
    let m = COMPENSATION_ALPHA_MAX;
    bilinear(e1_table(shape), grid_coord(alpha_x, m), grid_coord(alpha_y, m))
}

/// The isotropic single-scattering albedo E(μ; α) of `shape` with F = 1 at |cos θo| = `mu`,
/// from the table (module docs).
#[inline]
pub fn directional_albedo(shape: Shape, mu: f32, alpha: f32) -> f32 {
    bilinear(e_table(shape), grid_coord(alpha, COMPENSATION_ALPHA_MAX), grid_coord(mu.abs(), 1.0))
}

/// The widening compensation of a microfacet lobe (module docs): the constant
/// c = E₁(narrow)/E₁(wide), bounded per pair so that no direction gains energy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WideningCompensation {
    c: f32,
    /// The wide lobe's widths on the α grid ([`grid_coord`]), and per shape (GGX, map aggregate)
    /// and width the factor weight · E₁ / E(1; αₖ), so that the albedo bound at μ is
    /// Σ over shapes of max over the widths of factor · E(μ; αₖ) (module docs); a zero factor
    /// skips the shape.
    alpha: [(usize, f32); 2],
    k: [[f32; 2]; 2],
}

impl WideningCompensation {
    /// No compensation (factor 1 everywhere).
    pub const NONE: Self = Self { c: 1.0, alpha: [(0, 0.0); 2], k: [[0.0; 2]; 2] };

    /// The compensation of a GGX lobe widened from `narrow` to the lobe `wide` (GGX or a
    /// blend with the map's aggregate; none when nothing was widened).
    #[inline]
    pub fn new(narrow: &TrowbridgeReitz, wide: &MicrofacetLobe) -> Self {
        let (ax, ay, b) = (wide.alpha_x(), wide.alpha_y(), wide.beckmann_share());
        if narrow == wide.ggx_part() && b == 0.0 {
            return Self::NONE;
        }
        let e_n = normal_incidence_albedo(Shape::Ggx, narrow.alpha_x(), narrow.alpha_y());
        let weights = [1.0 - b, b];
        let mut e1 = [0.0f32; 2];
        for shape in [Shape::Ggx, Shape::MapAggregate] {
            if weights[shape as usize] > 0.0 {
                e1[shape as usize] = normal_incidence_albedo(shape, ax, ay);
            }
        }
        // Below 1 when the map's aggregate dominates: it keeps all the light its facets
        // mirror, and the narrow lobes it stands for do not.
        let c = e_n / (weights[0] * e1[0] + weights[1] * e1[1]);
        if !(c.is_finite() && c > 0.0) || c == 1.0 || (c < 1.0 && b == 0.0) {
            return Self::NONE;
        }
        let alpha = [grid_coord(ax, COMPENSATION_ALPHA_MAX), grid_coord(ay, COMPENSATION_ALPHA_MAX)];
        let mut k = [[0.0f32; 2]; 2];
        for shape in [Shape::Ggx, Shape::MapAggregate] {
            let w = weights[shape as usize];
            if w > 0.0 {
                for (kk, &a) in k[shape as usize].iter_mut().zip(&alpha) {
                    *kk = w * e1[shape as usize] / bilinear(e_table(shape), a, grid_coord(1.0, 1.0));
                }
            }
        }
        Self { c, alpha, k }
    }

    /// The constant c (1 when none).
    #[inline(always)]
    pub fn constant(&self) -> f32 {
        self.c
    }

    /// An upper bound of the wide lobe's albedo E(μ) with F = 1: per part, its E₁ times the
    /// larger of the two isotropic shape ratios E(μ; αₖ)/E(1; αₖ), blended by the share
    /// (module docs; checked against direct quadrature of anisotropic lobes by the unit tests).
    #[inline]
    pub fn albedo_bound(&self, mu: f32) -> f32 {
        let m = grid_coord(mu.abs(), 1.0);
        let mut bound = 0.0;
        for shape in [Shape::Ggx, Shape::MapAggregate] {
            let [kx, ky] = self.k[shape as usize];
            if kx > 0.0 {
                let t = e_table(shape);
                bound += (kx * bilinear(t, self.alpha[0], m)).max(ky * bilinear(t, self.alpha[1], m));
            }
        }
        bound
    }

    /// The factor for a pair: min(c, 1/E_b(|cos θo|), 1/E_b(|cos θi|)) with E_b the
    /// [`WideningCompensation::albedo_bound`]; symmetric in the two directions (so the scaled
    /// BSDF stays reciprocal), and such that the scaled lobe's albedo is at most 1 from every
    /// direction.
    #[inline]
    pub fn factor(&self, cos_o: f32, cos_i: f32) -> f32 {
        if self.c == 1.0 {
            return 1.0;
        }
        let e = self.albedo_bound(cos_o).max(self.albedo_bound(cos_i));
        if e > 0.0 { self.c.min(1.0 / e) } else { self.c }
    }
}

/// The reflection half vector normalize(wo + wi), turned into the upper hemisphere; `None`
/// when wo and wi are opposite.
#[inline]
pub fn half_vector(wo: Vec3A, wi: Vec3A) -> Option<Vec3A> {
    let h = wo + wi;
    let len2 = h.length_squared();
    if !(len2 > 1e-20) {
        return None;
    }
    let h = h / len2.sqrt();
    Some(if h.z < 0.0 { -h } else { h })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::beckmann::Beckmann;
    use covray_math::frame::reflect;

    /// Midpoint quadrature over the hemisphere in (θ, φ): Σ f(h) sinθ dθ dφ.
    fn integrate_hemisphere(n_theta: usize, n_phi: usize, f: impl Fn(Vec3A) -> f64) -> f64 {
        let dt = 0.5 * std::f64::consts::PI / n_theta as f64;
        let dp = 2.0 * std::f64::consts::PI / n_phi as f64;
        let mut sum = 0.0;
        for i in 0..n_theta {
            let t = (i as f64 + 0.5) * dt;
            let (st, ct) = t.sin_cos();
            for j in 0..n_phi {
                let p = (j as f64 + 0.5) * dp;
                let h = Vec3A::new((st * p.cos()) as f32, (st * p.sin()) as f32, ct as f32);
                sum += f(h) * st;
            }
        }
        sum * dt * dp
    }

    fn distributions() -> [TrowbridgeReitz; 5] {
        [
            TrowbridgeReitz::isotropic(0.1),
            TrowbridgeReitz::isotropic(0.3),
            TrowbridgeReitz::isotropic(0.8),
            TrowbridgeReitz::new(0.1, 0.5),
            TrowbridgeReitz::new(0.7, 0.2),
        ]
    }

    #[test]
    fn d_projected_area_is_one() {
        for d in distributions() {
            let i = integrate_hemisphere(3000, 256, |h| d.d(h) as f64 * h.z as f64);
            assert!((i - 1.0).abs() < 2e-3, "{d:?}: ∫ D cos = {i}");
        }
    }

    #[test]
    fn visible_normal_pdf_is_normalized() {
        for d in distributions() {
            for (cos, phi) in [(1.0f32, 0.0f32), (0.7, 0.4), (0.3, 2.0), (0.1, 4.0), (-0.5, 1.0)] {
                let s = (1.0 - cos * cos).sqrt();
                let w = Vec3A::new(s * phi.cos(), s * phi.sin(), cos);
                let i = integrate_hemisphere(3000, 256, |h| d.visible_pdf(w, h) as f64);
                assert!((i - 1.0).abs() < 3e-3, "{d:?} cos {cos}: ∫ D_wo = {i}");
            }
        }
    }

    #[test]
    fn lambda_limits() {
        let d = TrowbridgeReitz::isotropic(0.5);
        assert_eq!(d.lambda(Vec3A::Z), 0.0);
        assert_eq!(d.g1(Vec3A::X), 0.0);
        // Closed form Λ = (−1 + √(1 + α² tan²θ)) / 2 at θ = 60°.
        let (s, c) = 60f32.to_radians().sin_cos();
        let want = 0.5 * (-1.0 + (1.0 + 0.25 * (s / c).powi(2)).sqrt());
        assert!((d.lambda(Vec3A::new(s, 0.0, c)) - want).abs() < 1e-6);
        assert!(TrowbridgeReitz::isotropic(0.0).alpha_x() >= ALPHA_SPECULAR);
        assert!(TrowbridgeReitz::isotropic(5e-4).effectively_smooth());
        assert!(!TrowbridgeReitz::new(5e-4, 0.1).effectively_smooth());
    }

    /// E(wo) with F = 1 by plain midpoint quadrature over visible normals, n² points.
    fn albedo(d: &TrowbridgeReitz, wo: Vec3A, n: usize) -> f32 {
        let mut sum = 0.0f64;
        for i in 0..n {
            for j in 0..n {
                let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                let wm = d.sample_visible(wo, u);
                let wi = reflect(wo, wm);
                if wi.z > 0.0 {
                    sum += (d.g(wo, wi) / d.g1(wo)) as f64;
                }
            }
        }
        (sum / (n * n) as f64) as f32
    }

    fn at(cos: f32, phi: f32) -> Vec3A {
        let s = (1.0 - cos * cos).sqrt();
        Vec3A::new(s * phi.cos(), s * phi.sin(), cos)
    }

    #[test]
    fn albedo_tables_match_direct_quadrature() {
        // Grid points, points between them, anisotropic pairs.
        for (ax, ay) in
            [(0.0, 0.0), (0.09, 0.09), (0.3, 0.3), (0.37, 0.28), (0.8, 0.1), (1.0, 1.0), (1.7, 0.5)]
        {
            let want = albedo(&TrowbridgeReitz::new(ax, ay), Vec3A::Z, 512);
            let got = normal_incidence_albedo(Shape::Ggx, ax, ay);
            assert!((got - want).abs() < 2e-3, "E1({ax}, {ay}) = {got}, quadrature {want}");
            assert!((normal_incidence_albedo(Shape::Ggx, ay, ax) - got).abs() < 1e-6, "symmetric");
        }
        assert!(normal_incidence_albedo(Shape::Ggx, 1e-4, 1e-4) > 0.999);
        for a in [0.05f32, 0.2, 0.37, 0.7, 1.3] {
            let d = TrowbridgeReitz::isotropic(a);
            for cos in [1.0f32, 0.83, 0.5, 0.21, 0.06] {
                let (got, want) = (directional_albedo(Shape::Ggx, cos, a), albedo(&d, at(cos, 0.4), 512));
                assert!((got - want).abs() < 3e-3, "E({cos}; {a}) = {got}, quadrature {want}");
            }
            assert!(
                (directional_albedo(Shape::Ggx, 1.0, a) - normal_incidence_albedo(Shape::Ggx, a, a)).abs()
                    < 1e-3
            );
        }
    }

    #[test]
    fn the_bound_width_bounds_an_anisotropic_lobe() {
        // E_b(μ) ≥ E(μ, φ; αx, αy): the premise of the per-pair bound.
        for (ax, ay) in [(0.37, 0.28), (0.8, 0.2), (0.3, 0.1), (0.5, 0.5)] {
            let d = TrowbridgeReitz::new(ax, ay);
            let comp =
                WideningCompensation::new(&TrowbridgeReitz::isotropic(0.01), &MicrofacetLobe::ggx(ax, ay));
            for cos in [1.0f32, 0.7, 0.3, 0.08, 0.02] {
                for phi in [0.0f32, 0.8, 1.6] {
                    let e = albedo(&d, at(cos, phi), 256);
                    let b = comp.albedo_bound(cos);
                    assert!(e <= b + 3e-3, "({ax}, {ay}) cos {cos} φ {phi}: {e} > {b}");
                }
            }
        }
    }

    #[test]
    fn widening_compensation_restores_the_narrow_albedo() {
        let n = TrowbridgeReitz::isotropic(0.09);
        let lobe = |d: &TrowbridgeReitz| MicrofacetLobe::ggx(d.alpha_x(), d.alpha_y());
        assert_eq!(WideningCompensation::new(&n, &lobe(&n)), WideningCompensation::NONE);
        assert_eq!(WideningCompensation::NONE.factor(0.3, 0.9), 1.0);
        let w = TrowbridgeReitz::new(0.37, 0.28);
        let comp = WideningCompensation::new(&n, &lobe(&w));
        let c = comp.constant();
        let (e_n, e_w) = (albedo(&n, Vec3A::Z, 512), albedo(&w, Vec3A::Z, 512));
        assert!((c * e_w - e_n).abs() < 3e-3, "c {c}: {} vs {e_n}", c * e_w);
        assert!(c > 1.1 && c < 1.2, "{c}");
        assert_eq!(comp.factor(1.0, 1.0), c, "at normal incidence the factor is the constant");
        assert!(comp.factor(0.5, 0.9) > 0.97 * c, "away from grazing it is close to it");
        assert_eq!(comp.factor(0.4, 0.05), comp.factor(0.05, 0.4), "symmetric");
        // Near grazing the bound takes over: c' E(μ) ≤ 1.
        for cos in [0.3f32, 0.1, 0.03, 0.01] {
            let f = comp.factor(cos, 1.0);
            assert!(f * comp.albedo_bound(cos) <= 1.0 + 1e-6 && f <= c, "{cos}: {f}");
        }
        // A smooth lobe widened: the narrow albedo is 1.
        let c = WideningCompensation::new(&TrowbridgeReitz::isotropic(0.0), &lobe(&w)).constant();
        assert!((c * e_w - 1.0).abs() < 3e-3);
        // A GGX lobe is never darkened.
        assert_eq!(WideningCompensation::new(&w, &lobe(&n)), WideningCompensation::NONE);
    }

    #[test]
    fn sampled_visible_normals_face_the_viewer() {
        let d = TrowbridgeReitz::new(0.6, 0.2);
        let w = Vec3A::new(0.8, 0.3, 0.2).normalize();
        for i in 0..64 {
            for j in 0..64 {
                let u = Vec2::new((i as f32 + 0.5) / 64.0, (j as f32 + 0.5) / 64.0);
                let h = d.sample_visible(w, u);
                assert!((h.length() - 1.0).abs() < 1e-5 && h.z >= 0.0);
                assert!(w.dot(h) >= -1e-5, "{h}");
                assert!(d.sample_visible(-w, u) == h, "mirrored wo sees the same normals");
            }
        }
    }

    /// E(wo) with F = 1 of the normal-map aggregate of Beckmann facets by a (θ, φ) midpoint
    /// rule over wi.
    fn aggregate_albedo(d: &Beckmann, wo: Vec3A) -> f32 {
        let e = integrate_hemisphere(1500, 256, |wi| match half_vector(wo, wi) {
            Some(wm) => (d.map_aggregate(wo, wi, wm, crate::Transport::Radiance) * wi.z) as f64,
            None => 0.0,
        });
        e as f32
    }

    #[test]
    fn map_aggregate_albedo_tables_match_direct_quadrature() {
        for (ax, ay) in [(0.09, 0.09), (0.37, 0.37), (0.37, 0.28), (0.8, 0.1), (1.3, 1.3)] {
            let want = aggregate_albedo(&Beckmann::new(ax, ay), Vec3A::Z);
            let got = normal_incidence_albedo(Shape::MapAggregate, ax, ay);
            assert!((got - want).abs() < 3e-3, "aggregate E1({ax}, {ay}) = {got}, quadrature {want}");
        }
        for a in [0.1f32, 0.37, 0.8] {
            for cos in [1.0f32, 0.7, 0.35, 0.12] {
                let want = aggregate_albedo(&Beckmann::new(a, a), at(cos, 0.0));
                let got = directional_albedo(Shape::MapAggregate, cos, a);
                // The aggregate's cut at the horizon is a step: 1% at grazing incidence.
                assert!((got - want).abs() < 1e-2, "aggregate E({cos}; {a}) = {got}, quadrature {want}");
            }
        }
        // Unmasked facets keep all the light they mirror above the horizon: at normal
        // incidence only facets tilted past 45° lose it, a share exp(−1/α²) of an isotropic
        // Beckmann NDF.
        for a in [0.37f32, 0.8] {
            let want = 1.0 - (-1.0 / (a * a)).exp();
            let got = normal_incidence_albedo(Shape::MapAggregate, a, a);
            assert!((got - want).abs() < 3e-3, "aggregate E1({a}) = {got}, closed form {want}");
        }
    }

    #[test]
    fn a_blended_lobe_is_compensated_to_the_narrow_albedo_and_bounded() {
        let n = TrowbridgeReitz::isotropic(0.04);
        for b in [0.0f32, 0.5, 0.99, 1.0] {
            let wide = MicrofacetLobe::ggx(0.37, 0.3).with_beckmann_share(b);
            let comp = WideningCompensation::new(&n, &wide);
            let e = |wo: Vec3A| {
                let g = albedo(wide.ggx_part(), wo, 384) as f64;
                let k = aggregate_albedo(&wide.beckmann_part(), wo) as f64;
                ((1.0 - b as f64) * g + b as f64 * k) as f32
            };
            let e_n = albedo(&n, Vec3A::Z, 512);
            let got = comp.constant() * e(Vec3A::Z);
            assert!((got - e_n).abs() < 4e-3, "b {b}: compensated E1 {got} vs narrow {e_n}");
            for cos in [0.8f32, 0.4, 0.15] {
                let want = e(at(cos, 0.9));
                assert!(want <= comp.albedo_bound(cos) + 4e-3, "b {b} cos {cos}: {want} > bound");
                assert!(comp.factor(cos, 1.0) * want <= 1.0 + 4e-3);
            }
        }
    }
}
