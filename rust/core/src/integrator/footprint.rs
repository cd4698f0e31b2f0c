//! Where an eye path's texture footprints come from.
//!
//! The path loop is written once ([`super::path`]) and asks a [`Footprints`] tracker two
//! things: at each hit, the spatial footprint in the tangent plane (a primal 2×2 covariance,
//! THEORY.md §6.2), and, after sampling, to follow the path through the scattering event.
//! Three trackers exist, monomorphized so that the one not used costs nothing:
//!
//! - [`NoFootprint`]: point lookups (scenes with nothing to filter, or filtering switched off).
//! - [`RayDifferentials`]: the paper's baseline (its `PT + ray diff.`). Camera differentials
//!   scaled by max(1/8, 1/√spp) (pbrt-v4 `rayDiffScale`), transferred exactly through specular
//!   reflection and refraction (Igehy 1999), and pbrt-v4's camera-based `Approximate_dp_dxy`
//!   once the path has scattered off a rough surface.
//! - [`CovarianceTracer`]: CPT (Belcour et al. 2017 §4, THEORY.md §3): the 4×4 primal
//!   covariance carried through travel, projection, curvature, reflection/refraction and the
//!   BSDF lobe, footprint read at every vertex before that vertex's own scattering.
//!
//! Differential vectors and covariances share one set of operators ([`crate::covariance::ops`]):
//! a ray differential is a tangent vector of the same ray phase space, transformed by the same
//! matrices (the first-order transfer that Igehy derived), and the Gaussian it stands for has
//! covariance ¼ d dᵀ (one differential = 2σ, texture/footprint.rs).

use super::dv;
use crate::camera::Camera;
use crate::covariance::ops::{
    RayCov, SurfaceFrame, add_lobe, blended_lobe, footprint, footprint_along, lambert_lobe, mat_vec,
    ray_frame, ray_to_surface, rotate2, scatter, scatter_matrix, shape_operator, surface_to_ray,
};
use crate::geometry::SurfaceHit;
use crate::material::Material;
use covray_bsdf::{Bsdf, WorldSample};
use covray_math::sym::{Sym2, Sym4};
use covray_math::{DVec3, Vec2, Vec3A};

/// The tangent frame a footprint is expressed in, and the footprint.
#[derive(Clone, Copy, Debug)]
pub struct VertexFootprint {
    /// The hit's interpolated shading frame (t₁ = mesh tangent or ∂p/∂u).
    pub frame: SurfaceFrame,
    /// Primal spatial covariance in (t₁, t₂), scene units².
    pub fp: Sym2,
}

/// A footprint tracker along one eye path (see the module documentation).
pub trait Footprints {
    /// True for trackers that produce footprints (and so the footprint passes).
    const ACTIVE: bool;
    /// The tracker for the camera sample at raster position `p` of a render with `spp` samples
    /// per pixel, whose primary ray has unit direction `d`.
    fn start(camera: &Camera, p: Vec2, d: Vec3A, spp: u32) -> Self;
    /// The footprint at `hit`, reached by the unit direction `d` (propagation direction).
    fn at_hit(&mut self, d: Vec3A, hit: &SurfaceHit) -> Option<VertexFootprint>;
    /// Follows the path through the scattering event sampled at the last hit: from unit
    /// propagation direction `d_in` to `ws.wi`, by `bsdf` (the hit's normal may since have
    /// been flipped to the side of the ray; the tracker keeps what it took at `at_hit`).
    fn scatter(&mut self, hit: &SurfaceHit, bsdf: &Bsdf, d_in: Vec3A, ws: &WorldSample);
    /// The footprint, in `at` (a frame at distance `dist`), of a direction `d_out` that the
    /// last hit's `bsdf` did not sample but a next-event connection chose, from propagation
    /// direction `d_in`; called between [`Footprints::at_hit`] and [`Footprints::scatter`].
    /// None: the tracker has no footprint there (point lookups).
    fn toward(
        &mut self,
        _bsdf: &Bsdf,
        _d_in: Vec3A,
        _d_out: Vec3A,
        _dist: f64,
        _at: &SurfaceFrame,
    ) -> Option<Sym2> {
        None
    }
}

/// The hit's interpolated shading frame in f64 (the frame materials build their BSDF in when
/// no normal map perturbs it).
#[inline]
pub fn surface_frame(hit: &SurfaceHit) -> SurfaceFrame {
    let f = Material::shading_frame(hit);
    SurfaceFrame { t1: dv(f.s), t2: dv(f.t), n: dv(f.n) }
}

/// The deterministic part of a scattering event in the surface phase space (THEORY.md §3 step
/// 3): g = (ω_o·n) − η(ω_i·n) with η = η_i/η_t (1 for reflection), and the shape operator.
/// `w` is the shape operator taken with the frame `f` at the hit (both from the same normal,
/// so g·W does not depend on which way the normal points).
#[inline]
fn deterministic(
    f: &SurfaceFrame,
    w: [[f64; 2]; 2],
    d_in: DVec3,
    ws: &WorldSample,
) -> (f64, [[f64; 2]; 2], f64) {
    let eta = if ws.local.is_transmission() && ws.local.eta > 0.0 { 1.0 / ws.local.eta as f64 } else { 1.0 };
    let d_out = dv(ws.wi);
    let g = d_out.dot(f.n) - eta * d_in.dot(f.n);
    (g, w, eta)
}

/// The hit's shape operator in frame `f` (built from the same normal).
#[inline]
fn hit_shape(hit: &SurfaceHit, f: &SurfaceFrame) -> [[f64; 2]; 2] {
    shape_operator(f, dv(hit.dpdu), dv(hit.dpdv), dv(hit.dndu), dv(hit.dndv))
}

/// The angular covariance (a-space, in `f`'s tangents) of the lobe that produced `ws`
/// (THEORY.md §4.2): none for a delta lobe, I/4 for a diffuse one, g_h² α²/4 per GGX axis for
/// a glossy one, with g_h = |(ω_o·h) − η(ω_i·h)| at the sampled half vector.
fn lobe(bsdf: &Bsdf, f: &SurfaceFrame, d_in: Vec3A, ws: &WorldSample) -> Option<Sym2> {
    let flags = ws.local.flags;
    if flags.is_specular() {
        return None;
    }
    if flags.is_diffuse() {
        return Some(lambert_lobe());
    }
    let etap = flags.is_transmission().then(|| ws.local.eta.max(1e-6));
    Some(ggx_lobe_in(bsdf, f, bsdf.frame.to_local(-d_in), ws.local.wi, etap))
}

/// The GGX lobe of `bsdf` between local directions `wo` and `wi` (THEORY.md §4.2), with
/// g_h = |(ω_o·h) − η(ω_i·h)| at their (generalized, for transmission with relative index
/// `etap`) half vector, in the tangents of `f`.
fn ggx_lobe_in(bsdf: &Bsdf, f: &SurfaceFrame, wo: Vec3A, wi: Vec3A, etap: Option<f32>) -> Sym2 {
    let (ax, ay) = bsdf.bxdf.microfacet_alphas();
    let g_h = match etap {
        Some(eta) => {
            let h = (wo + wi * eta).normalize_or_zero();
            (wi.dot(h) + wo.dot(h) / eta).abs()
        }
        None => {
            let h = (wo + wi).normalize_or_zero();
            2.0 * wo.dot(h).abs()
        }
    };
    // Refraction lobes are plain GGX; widened reflection lobes may be a GGX–Beckmann blend.
    let b = if etap.is_some() { 0.0 } else { bsdf.bxdf.beckmann_share() as f64 };
    let l = blended_lobe(ax as f64, ay as f64, b, g_h as f64);
    // The BSDF's tangents may differ from the interpolated frame (normal maps): rotate.
    let (t1, t2) = (dv(bsdf.frame.s), dv(bsdf.frame.t));
    let r = [[f.t1.dot(t1), f.t1.dot(t2)], [f.t2.dot(t1), f.t2.dot(t2)]];
    rotate2(&l, r)
}

/// The angular covariance of the lobe scattering from `d_in` (propagation direction) to the
/// unsampled direction `wi` (a bidirectional connection): the GGX lobe when the BSDF has one
/// (the narrower constraint of a mixture), the Lambertian one otherwise, none for delta lobes.
pub fn lobe_towards(bsdf: &Bsdf, f: &SurfaceFrame, d_in: Vec3A, wi: Vec3A) -> Option<Sym2> {
    let flags = bsdf.flags();
    if !flags.is_non_specular() {
        return None;
    }
    if !flags.is_glossy() {
        return Some(lambert_lobe());
    }
    let wo = bsdf.frame.to_local(-d_in);
    let wi = bsdf.frame.to_local(wi);
    let etap = (wo.z * wi.z < 0.0).then(|| {
        let eta = match &bsdf.bxdf {
            covray_bsdf::Bxdf::Dielectric(d) => d.eta(),
            _ => 1.5,
        };
        if wo.z > 0.0 { eta } else { 1.0 / eta }
    });
    Some(ggx_lobe_in(bsdf, f, wo, wi, etap))
}

/// The covariance `surf` (surface phase space at a vertex with frame `f` and shape operator
/// `w`, before scattering) carried through the vertex's BSDF from propagation direction `d_in`
/// to `d_out` (unit), still in the surface phase space of `f`: THEORY.md §3 steps 3–4 for a
/// direction a connection chose rather than one the BSDF sampled (step 5,
/// [`RayCov::from_surface`] around `d_out`, is the caller's, or [`footprint_along`] when
/// only a footprint further on is needed). `lobe_scale` as in [`CovarianceTracer`].
pub fn scatter_towards(
    surf: &Sym4,
    f: &SurfaceFrame,
    w: [[f64; 2]; 2],
    bsdf: &Bsdf,
    d_in: Vec3A,
    d_out: Vec3A,
    lobe_scale: f64,
) -> Sym4 {
    let (din, dout) = (dv(d_in), dv(d_out));
    let transmit = din.dot(f.n) * dout.dot(f.n) > 0.0;
    let eta = if transmit {
        let eta = match &bsdf.bxdf {
            covray_bsdf::Bxdf::Dielectric(d) => d.eta() as f64,
            _ => 1.0,
        };
        // η = η_i/η_t: entering when travelling against the normal.
        if din.dot(f.n) < 0.0 { 1.0 / eta } else { eta }
    } else {
        1.0
    };
    let g = dout.dot(f.n) - eta * din.dot(f.n);
    let mut s = scatter(surf, g, w, eta);
    if let Some(l) = lobe_towards(bsdf, f, d_in, d_out) {
        let k = lobe_scale;
        s = add_lobe(&s, &Sym2 { a: l.a * k, b: l.b * k, c: l.c * k });
    }
    s
}

/// Point lookups everywhere; no work at all.
pub struct NoFootprint;

impl Footprints for NoFootprint {
    const ACTIVE: bool = false;
    #[inline(always)]
    fn start(_: &Camera, _: Vec2, _: Vec3A, _: u32) -> Self {
        NoFootprint
    }
    #[inline(always)]
    fn at_hit(&mut self, _: Vec3A, _: &SurfaceHit) -> Option<VertexFootprint> {
        None
    }
    #[inline(always)]
    fn scatter(&mut self, _: &SurfaceHit, _: &Bsdf, _: Vec3A, _: &WorldSample) {}
}

/// pbrt-v4's differential scale for `spp` samples per pixel: max(1/8, 1/√spp).
#[inline]
pub fn differential_scale(spp: u32) -> f64 {
    (1.0 / (spp.max(1) as f64).sqrt()).max(0.125)
}

/// Ray differentials: exact through specular chains, camera-approximated after rough bounces.
pub struct RayDifferentials {
    /// Offsets (x, y, u, v) of the two differential rays in `frame`, while exact.
    exact: Option<([f64; 4], [f64; 4], [DVec3; 3])>,
    /// The offsets mapped into the surface phase space at the last hit.
    surf: ([f64; 4], [f64; 4]),
    last_frame: SurfaceFrame,
    last_w: [[f64; 2]; 2],
    origin: DVec3,
    camera_pos: DVec3,
    camera_right: DVec3,
    min_angle: [f64; 2],
    /// An orthographic camera's pixel step (world units), scaled: its rays are parallel, so
    /// the camera approximation after rough bounces is this spatial step, not an angle.
    spacing: Option<[f64; 2]>,
}

impl Footprints for RayDifferentials {
    const ACTIVE: bool = true;

    fn start(camera: &Camera, p: Vec2, d: Vec3A, spp: u32) -> Self {
        // Perspective: angular offsets only; orthographic: spatial ones only.
        let (frame, jx, jy) = camera.pixel_differentials(p);
        let k = differential_scale(spp);
        // The sample ray may be jittered off the frame's axis: re-centre on its direction.
        let frame = if dv(d).dot(frame[2]) < 1.0 - 1e-9 { ray_frame(dv(d)) } else { frame };
        let (right, _) = camera.right_up();
        let a = camera.min_pixel_angle();
        let scaled = |v: [f64; 4]| v.map(|x| k * x);
        RayDifferentials {
            exact: Some((scaled(jx), scaled(jy), frame)),
            surf: ([0.0; 4], [0.0; 4]),
            last_frame: SurfaceFrame { t1: DVec3::X, t2: DVec3::Y, n: DVec3::Z },
            last_w: [[0.0; 2]; 2],
            origin: dv(camera.position),
            camera_pos: dv(camera.position),
            camera_right: dv(right),
            min_angle: [k * a[0], k * a[1]],
            spacing: camera.pixel_spacing().map(|s| [k * s[0], k * s[1]]),
        }
    }

    fn at_hit(&mut self, _: Vec3A, hit: &SurfaceHit) -> Option<VertexFootprint> {
        let f = surface_frame(hit);
        let p = dv(hit.p);
        let t = (p - self.origin).length();
        let (vx, vy, e) = match self.exact {
            Some((dx, dy, e)) => (dx, dy, e),
            None => {
                // pbrt-v4 Approximate_dp_dxy: the camera's smallest differentials, as if the
                // camera looked straight at the point.
                let dir = p - self.camera_pos;
                let dist = dir.length();
                if !(dist > 0.0) {
                    return None;
                }
                let z = dir / dist;
                let ex = (self.camera_right - z * z.dot(self.camera_right)).normalize_or_zero();
                let ex = if ex == DVec3::ZERO { ray_frame(z)[0] } else { ex };
                let ey = z.cross(ex);
                match self.spacing {
                    // Orthographic: the pixel's spatial step, whatever the distance.
                    Some([sx, sy]) => ([sx, 0.0, 0.0, 0.0], [0.0, sy, 0.0, 0.0], [ex, ey, z]),
                    None => {
                        let (ax, ay) = (self.min_angle[0], self.min_angle[1]);
                        ([dist * ax, 0.0, ax, 0.0], [0.0, dist * ay, 0.0, ay], [ex, ey, z])
                    }
                }
            }
        };
        // Travel (exact mode only: the approximate offsets are already at the point).
        let (vx, vy) = if self.exact.is_some() {
            let tr = |v: [f64; 4]| [v[0] + t * v[2], v[1] + t * v[3], v[2], v[3]];
            (tr(vx), tr(vy))
        } else {
            (vx, vy)
        };
        let m = ray_to_surface(&e, &f);
        let (sx, sy) = (mat_vec(&m, vx), mat_vec(&m, vy));
        self.surf = (sx, sy);
        self.last_frame = f;
        self.last_w = hit_shape(hit, &f);
        self.origin = p;
        let fp = Sym2 {
            a: 0.25 * (sx[0] * sx[0] + sy[0] * sy[0]),
            b: 0.25 * (sx[0] * sx[1] + sy[0] * sy[1]),
            c: 0.25 * (sx[1] * sx[1] + sy[1] * sy[1]),
        };
        fp.a.is_finite().then_some(VertexFootprint { frame: f, fp })
    }

    fn scatter(&mut self, _: &SurfaceHit, _: &Bsdf, d_in: Vec3A, ws: &WorldSample) {
        if !ws.local.is_specular() || self.exact.is_none() {
            self.exact = None;
            return;
        }
        let f = self.last_frame;
        let (g, w, eta) = deterministic(&f, self.last_w, dv(d_in), ws);
        let a = scatter_matrix(g, w, eta);
        let e = ray_frame(dv(ws.wi));
        let back = surface_to_ray(&e, &f);
        let (sx, sy) = self.surf;
        let (vx, vy) = (mat_vec(&back, mat_vec(&a, sx)), mat_vec(&back, mat_vec(&a, sy)));
        if vx.iter().chain(vy.iter()).all(|v| v.is_finite()) {
            self.exact = Some((vx, vy, e));
        } else {
            self.exact = None;
        }
    }
}

/// CPT's eye covariance (THEORY.md §3).
///
/// Lobes are scaled by the sample count: with N stratified samples per pixel, each sample
/// stands for one N-th of the lobe's domain, as it stands for one N-th of the pixel (the
/// covariance form of pbrt's 1/√spp differential scaling, which THEORY.md §5.1 applies at the
/// sensor; the paper scales only there). Without it, lookups after a rough bounce stay blurred
/// by the whole lobe however many samples are taken, and a filtered render converges to a
/// doubly blurred image instead of the unfiltered one; with it, CPT is consistent (the
/// `no over-blur` benchmark) and unchanged at one sample per pixel, where it matters most.
///
/// The 4×4 covariance at a hit is formed only when something needs it (a scattering, a
/// next-event footprint, a bidirectional record): the footprint at the hit itself comes from
/// the scattered covariance by one 2×4 map ([`footprint_along`]), so the last vertex of a path,
/// and a scattered ray that escapes, cost no 4×4 congruence (on TWO PLANES, whose paths end at
/// their second vertex, that is half of the tracer's work).
pub struct CovarianceTracer {
    /// The ray covariance, unless `lazy` holds what it would be made from.
    cov: RayCov,
    /// 1/spp: the lobe share of one sample.
    lobe_scale: f64,
    /// The covariance in the surface phase space at the last hit, before its scattering
    /// (unless `lazy` holds what it would be made from).
    surf: Sym4,
    last_frame: SurfaceFrame,
    last_w: [[f64; 2]; 2],
    origin: DVec3,
    /// The last scattering, not yet turned into a ray covariance.
    lazy: Option<Pending>,
}

/// A scattering whose ray covariance the tracer has not formed yet.
struct Pending {
    /// The scattered covariance in the surface phase space of `frame`.
    s: Sym4,
    frame: SurfaceFrame,
    /// The scattered direction.
    wi: DVec3,
    /// The distance travelled to the next hit, once that hit is reached.
    dist: Option<f64>,
}

impl CovarianceTracer {
    /// A tracer for a ray leaving `origin` with covariance `cov` (a light subpath's emitter,
    /// or a camera ray whose covariance was built elsewhere).
    pub fn from_ray(cov: RayCov, origin: DVec3, lobe_scale: f64) -> CovarianceTracer {
        CovarianceTracer {
            cov,
            lobe_scale,
            surf: Sym4::ZERO,
            last_frame: SurfaceFrame { t1: DVec3::X, t2: DVec3::Y, n: DVec3::Z },
            last_w: [[0.0; 2]; 2],
            origin,
            lazy: None,
        }
    }

    /// Forms the ray covariance (and, once the next hit is reached, the surface covariance
    /// there) that the last scattering left pending.
    fn materialize(&mut self) {
        let Some(p) = self.lazy.take() else { return };
        self.cov = RayCov::from_surface(&p.s, &p.frame, p.wi);
        if let Some(d) = p.dist {
            self.cov.travel(d);
            self.surf = self.cov.to_surface(&self.last_frame);
        }
    }

    /// The covariance in the surface phase space at the last hit (before scattering).
    pub fn surface_covariance(&mut self) -> &Sym4 {
        self.materialize();
        &self.surf
    }

    /// The ray covariance: after [`Footprints::scatter`], around the scattered ray at the
    /// last hit, not yet travelled.
    pub fn ray_covariance(&mut self) -> &RayCov {
        self.materialize();
        &self.cov
    }

    /// The frame and shape operator taken at the last hit.
    pub fn last_surface(&self) -> (SurfaceFrame, [[f64; 2]; 2]) {
        (self.last_frame, self.last_w)
    }

    /// The point the ray covariance is centred on before travel (the last hit, or the origin).
    pub fn origin(&self) -> DVec3 {
        self.origin
    }

    /// 1/spp.
    pub fn lobe_scale(&self) -> f64 {
        self.lobe_scale
    }
}

impl Footprints for CovarianceTracer {
    const ACTIVE: bool = true;

    fn start(camera: &Camera, p: Vec2, _: Vec3A, spp: u32) -> Self {
        CovarianceTracer {
            cov: camera.ray_covariance(p, spp),
            lobe_scale: 1.0 / spp.max(1) as f64,
            surf: Sym4::ZERO,
            last_frame: SurfaceFrame { t1: DVec3::X, t2: DVec3::Y, n: DVec3::Z },
            last_w: [[0.0; 2]; 2],
            origin: dv(camera.position),
            lazy: None,
        }
    }

    fn at_hit(&mut self, _: Vec3A, hit: &SurfaceHit) -> Option<VertexFootprint> {
        let f = surface_frame(hit);
        let p = dv(hit.p);
        let dist = (p - self.origin).length();
        self.origin = p;
        self.last_frame = f;
        self.last_w = hit_shape(hit, &f);
        let fp = match &mut self.lazy {
            Some(p) => {
                p.dist = Some(dist);
                clamp_psd2(footprint_along(&p.s, &p.frame, p.wi, dist, &f))?
            }
            None => {
                self.cov.travel(dist);
                self.surf = self.cov.to_surface(&f);
                footprint(&self.surf)
            }
        };
        Some(VertexFootprint { frame: f, fp })
    }

    fn scatter(&mut self, _: &SurfaceHit, bsdf: &Bsdf, d_in: Vec3A, ws: &WorldSample) {
        self.follow(bsdf, d_in, ws);
    }

    fn toward(
        &mut self,
        bsdf: &Bsdf,
        d_in: Vec3A,
        d_out: Vec3A,
        dist: f64,
        at: &SurfaceFrame,
    ) -> Option<Sym2> {
        self.materialize();
        let f = &self.last_frame;
        let s = scatter_towards(&self.surf, f, self.last_w, bsdf, d_in, d_out, self.lobe_scale);
        // Only the footprint at `at` is needed: one 2×4 map instead of three 4×4 congruences.
        clamp_psd2(footprint_along(&s, f, dv(d_out), dist, at))
    }
}

/// A footprint from [`footprint_along`] (a congruence of a PSD matrix, PSD up to round-off),
/// with that round-off clamped away; None when not finite.
#[inline]
fn clamp_psd2(fp: Sym2) -> Option<Sym2> {
    if !(fp.a.is_finite() && fp.b.is_finite() && fp.c.is_finite()) {
        return None;
    }
    let (a, c) = (fp.a.max(0.0), fp.c.max(0.0));
    let lim = (a * c).sqrt();
    Some(Sym2 { a, b: fp.b.clamp(-lim, lim), c })
}

impl CovarianceTracer {
    /// [`Footprints::scatter`]: the tracer needs only what it took at the last hit. The
    /// scattered covariance becomes a ray covariance only when the next hit needs it.
    pub fn follow(&mut self, bsdf: &Bsdf, d_in: Vec3A, ws: &WorldSample) {
        self.materialize();
        let f = self.last_frame;
        let (g, w, eta) = deterministic(&f, self.last_w, dv(d_in), ws);
        let mut s = scatter(&self.surf, g, w, eta);
        if let Some(l) = lobe(bsdf, &f, d_in, ws) {
            let k = self.lobe_scale;
            s = add_lobe(&s, &Sym2 { a: l.a * k, b: l.b * k, c: l.c * k });
        }
        self.lazy = Some(Pending { s, frame: f, wi: dv(ws.wi), dist: None });
    }
}
