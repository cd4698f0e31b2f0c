//! Covariance along the two subpaths of `cbdpt` (Belcour et al. 2017 §5.4, §6 step 1;
//! THEORY.md §7.4): the camera subpath carries the pixel filter's covariance exactly as `cpt`
//! does, the light subpath its emitter's (THEORY.md §5.2), and every surface vertex keeps what
//! a connection needs to re-filter it: its covariance in the surface phase space before
//! scattering, the footprint of its own subpath, the light footprint conditioned on the
//! previous light vertex, the hit itself and the BSDF its own footprint gave.
//!
//! The walk is generic over [`SubpathCov`]; `bdpt` uses [`NoCov`] and pays nothing.

use crate::camera::Camera;
use crate::covariance::ops::{RayCov, SurfaceFrame, VAR_MAX, footprint, ray_frame, ray_to_surface_blocks};
use crate::geometry::SurfaceHit;
use crate::integrator::dv;
use crate::integrator::footprint::{CovarianceTracer, Footprints, VertexFootprint};
use crate::light::Light;
use covray_bsdf::{Bsdf, WorldSample};
use covray_math::sym::{Sym2, Sym4};
use covray_math::{DVec3, Vec2, Vec3A};

/// What `cbdpt` keeps of one surface vertex.
#[derive(Clone, Copy, Debug)]
pub struct CovVertex {
    /// The hit as shaded (normals flipped to the side of the ray for two-sided materials).
    pub hit: SurfaceHit,
    /// The interpolated shading frame the covariance is expressed in.
    pub frame: SurfaceFrame,
    /// The shape operator in `frame`.
    pub w: [[f64; 2]; 2],
    /// The subpath's covariance at the vertex, surface phase space, before scattering.
    pub surf: Sym4,
    /// The subpath's own spatial footprint (the marginal of `surf`).
    pub fp: Sym2,
    /// Light subpaths: the ray covariance that arrived here, as it left the previous light
    /// vertex (before travel); `None` when there is no constraint (eye subpaths, lights at
    /// infinity). [`CovVertex::cond`] turns it into S_{L|} when a connection needs it.
    pub prev: Option<RayCov>,
    /// Distance to the previous vertex of the subpath.
    pub dist: f64,
    /// The BSDF as filtered with `fp` (the vertex's `Vertex::bsdf` is the point-lookup one
    /// the MIS densities come from).
    pub bsdf: Option<Bsdf>,
    /// `fp` was used for the lookups (it covers more than a texel of a filtered texture).
    pub filtered: bool,
}

impl CovVertex {
    /// The light footprint conditioned on the previous light vertex (THEORY.md §7.2 S_{L|});
    /// [`unconstrained`] when there is none.
    pub fn cond(&self) -> Sym2 {
        match &self.prev {
            Some(r) => conditional_footprint(r, self.dist, &self.frame),
            None => unconstrained(),
        }
    }
}

/// A spatial covariance that constrains nothing (an infinitely wide footprint).
#[inline]
pub fn unconstrained() -> Sym2 {
    Sym2 { a: VAR_MAX, b: 0.0, c: VAR_MAX }
}

/// True for [`unconstrained`] footprints (and anything as wide).
#[inline]
pub fn is_unconstrained(s: &Sym2) -> bool {
    s.a >= VAR_MAX && s.c >= VAR_MAX
}

/// The angular covariance of a ray covariance conditioned on the ray's position:
/// S_uu − S_ux S_xx⁻¹ S_xu (THEORY.md §7.2, the Schur complement). S_xx is regularized by a
/// relative ε, so a point source (S_xx → 0) gives S_uu, never a NaN; the result is clamped
/// to positive semi-definite.
pub fn conditional_angular(s: &Sym4) -> Sym2 {
    let (a, b, d) = s.blocks();
    let eps = 1e-9 * (a[0][0] + a[1][1]).abs() + 1e-300;
    let (a00, a01, a11) = (a[0][0] + eps, a[0][1], a[1][1] + eps);
    let det = a00 * a11 - a01 * a01;
    if !(det > 0.0) || !det.is_finite() {
        return Sym2 { a: d[0][0], b: d[0][1], c: d[1][1] };
    }
    let inv = Sym2 { a: a11 / det, b: -a01 / det, c: a00 / det };
    // Bᵀ A⁻¹ B with B = S_xu (rows x, columns u).
    let q = inv.congruence(&[[b[0][0], b[1][0]], [b[0][1], b[1][1]]]);
    psd2(Sym2 { a: d[0][0] - q.a, b: d[0][1] - q.b, c: d[1][1] - q.c })
}

/// `s` with negative eigenvalues set to zero.
fn psd2(s: Sym2) -> Sym2 {
    if s.a >= 0.0 && s.c >= 0.0 && s.a * s.c >= s.b * s.b {
        return s;
    }
    let (l0, l1, phi) = s.eigen();
    let (l0, l1) = (l0.max(0.0), l1.max(0.0));
    let (c, sn) = (phi.cos(), phi.sin());
    Sym2 { a: l0 * c * c + l1 * sn * sn, b: (l0 - l1) * c * sn, c: l0 * sn * sn + l1 * c * c }
}

/// The transverse covariance `t` (in `ray`'s frame, at the surface) mapped onto the tangent
/// plane of frame `f`: J_pos t J_posᵀ.
pub fn transverse_to_surface(t: &Sym2, e: &[DVec3; 3], f: &SurfaceFrame) -> Sym2 {
    let (p, _) = ray_to_surface_blocks(e, f);
    clamp2(t.congruence(&p))
}

fn clamp2(s: Sym2) -> Sym2 {
    let c = |v: f64| if v.is_finite() { v.clamp(-VAR_MAX, VAR_MAX) } else { VAR_MAX };
    Sym2 { a: c(s.a), b: if s.b.is_finite() { c(s.b) } else { 0.0 }, c: c(s.c) }
}

/// The footprint at a vertex at distance `d` along the ray whose covariance `ray` was taken
/// at the previous vertex, conditioned on that vertex's position: d² times the conditional
/// angular covariance, mapped onto the tangent plane of `f` (THEORY.md §7.2).
pub fn conditional_footprint(ray: &RayCov, d: f64, f: &SurfaceFrame) -> Sym2 {
    let c = conditional_angular(&ray.s);
    let d2 = d * d;
    transverse_to_surface(&Sym2 { a: d2 * c.a, b: d2 * c.b, c: d2 * c.c }, &ray.frame, f)
}

/// The light's covariance leaving an emitter point in unit direction `dir` (THEORY.md §5.2),
/// scaled by `scale` (1/spp, each light subpath's share of the emitter's extent and profile,
/// as for the pixel filter and the lobes). `None` for lights at infinity, whose light field is
/// spatially constant and constrains no footprint.
pub fn emitter_covariance(light: &Light, dir: Vec3A, scene_radius: f32, scale: f64) -> Option<RayCov> {
    let frame = ray_frame(dv(dir));
    let mut s = Sym4::ZERO;
    let iso = |s: &mut Sym4, xx: f64, uu: f64| {
        for i in 0..2 {
            s.set(i, i, xx * scale);
            s.set(i + 2, i + 2, uu * scale);
        }
    };
    match light {
        Light::Area { n, area, .. } => {
            // A square proxy of the triangle's area for the extent, a Lambertian profile
            // (I/4 in projected-disk coordinates) for the directions, both in the emitter's
            // tangent plane, then into ray coordinates.
            let nd = dv(*n);
            let t = ray_frame(nd);
            let f = SurfaceFrame { t1: t[0], t2: t[1], n: nd };
            let mut surf = Sym4::ZERO;
            iso(&mut surf, *area as f64 / 12.0, 0.25);
            return Some(RayCov::from_surface(&surf, &f, dv(dir)));
        }
        Light::Spot { cos_end, .. } => {
            // A point of 1e-4 scene radii; directions spread over the cone (a disk of angular
            // radius θ: θ²/4 per axis).
            let eps = 1e-4 * scene_radius as f64;
            let th = (*cos_end as f64).clamp(-1.0, 1.0).acos().min(1.0);
            iso(&mut s, eps * eps, th * th / 4.0);
        }
        Light::Sphere { radius, cone, .. } => {
            // A sphere of radius r: r²/4 per axis (THEORY.md §5.2), directions isotropic or
            // over the spot cone.
            let r = *radius as f64;
            let th = cone.map_or(1.0, |c| (c.cos_end as f64).clamp(-1.0, 1.0).acos().min(1.0));
            let uu = if cone.is_some() { th * th / 4.0 } else { 1.0 };
            iso(&mut s, r * r / 4.0, uu);
        }
        Light::Point { .. } => {
            let eps = 1e-4 * scene_radius as f64;
            // Isotropic: capped at 1 rad² (THEORY.md §5.2).
            iso(&mut s, eps * eps, 1.0);
        }
        _ if light.is_infinite() => return None,
        // Any other finite emitter: treated as a small isotropic source.
        _ => {
            let eps = 1e-4 * scene_radius as f64;
            iso(&mut s, eps * eps, 1.0);
        }
    }
    Some(RayCov { s, frame })
}

/// The covariance a subpath carries (see the module documentation).
pub trait SubpathCov {
    /// True for trackers that carry covariance.
    const ACTIVE: bool;
    /// The subpath's own footprint at `hit` (arrival; before the hit is flipped).
    fn at_hit(&mut self, hit: &SurfaceHit) -> Option<VertexFootprint>;
    /// Follows the subpath through the scattering event just sampled at the last hit.
    fn scatter(&mut self, bsdf: &Bsdf, d_in: Vec3A, ws: &WorldSample);
    /// The record of the last hit (`hit` as shaded).
    fn record(&mut self, hit: &SurfaceHit, bsdf: Option<Bsdf>, filtered: bool) -> CovVertex;
}

/// No covariance (`bdpt`).
pub struct NoCov;

impl SubpathCov for NoCov {
    const ACTIVE: bool = false;
    #[inline(always)]
    fn at_hit(&mut self, _: &SurfaceHit) -> Option<VertexFootprint> {
        None
    }
    #[inline(always)]
    fn scatter(&mut self, _: &Bsdf, _: Vec3A, _: &WorldSample) {}
    fn record(&mut self, hit: &SurfaceHit, bsdf: Option<Bsdf>, filtered: bool) -> CovVertex {
        CovVertex {
            hit: *hit,
            frame: SurfaceFrame { t1: DVec3::X, t2: DVec3::Y, n: DVec3::Z },
            w: [[0.0; 2]; 2],
            surf: Sym4::ZERO,
            fp: Sym2 { a: 0.0, b: 0.0, c: 0.0 },
            prev: None,
            dist: 0.0,
            bsdf,
            filtered,
        }
    }
}

/// One subpath's covariance: the `cpt` tracer plus, on light subpaths, the conditional
/// footprint at each vertex.
pub struct SubpathTracer {
    inner: CovarianceTracer,
    /// The conditional footprint is wanted (light subpaths).
    light: bool,
    /// The angular covariance conditioned on position of the ray leaving the previous vertex
    /// is finite (false: a light at infinity, no constraint).
    has_prev: bool,
    prev: Option<RayCov>,
    dist: f64,
}

impl SubpathTracer {
    /// The camera subpath of the sample at raster position `p` (`spp` samples per pixel).
    pub fn camera(camera: &Camera, p: Vec2, d: Vec3A, spp: u32) -> SubpathTracer {
        SubpathTracer {
            inner: CovarianceTracer::start(camera, p, d, spp),
            light: false,
            has_prev: false,
            prev: None,
            dist: 0.0,
        }
    }

    /// A light subpath leaving `origin` with covariance `cov` (`None`: a light at infinity,
    /// whose covariance is taken spatially unconstrained and directionally sharp).
    pub fn light(
        cov: Option<RayCov>,
        origin: Vec3A,
        dir: Vec3A,
        scene_radius: f32,
        spp: u32,
    ) -> SubpathTracer {
        let scale = 1.0 / spp.max(1) as f64;
        let has_prev = cov.is_some();
        let cov = cov.unwrap_or_else(|| {
            // The scene's disk for the extent (THEORY.md §5.2, directional emitters).
            let r2 = (scene_radius as f64).powi(2);
            let mut s = Sym4::ZERO;
            s.set(0, 0, r2);
            s.set(1, 1, r2);
            RayCov { s, frame: ray_frame(dv(dir)) }
        });
        SubpathTracer {
            inner: CovarianceTracer::from_ray(cov, dv(origin), scale),
            light: true,
            has_prev,
            prev: None,
            dist: 0.0,
        }
    }

    /// 1/spp.
    pub fn lobe_scale(&self) -> f64 {
        self.inner.lobe_scale()
    }
}

impl SubpathCov for SubpathTracer {
    const ACTIVE: bool = true;

    fn at_hit(&mut self, hit: &SurfaceHit) -> Option<VertexFootprint> {
        let d = (dv(hit.p) - self.inner.origin()).length();
        self.dist = d;
        // Every bidirectional vertex keeps its 4×4 covariance (connections re-filter with it),
        // so the tracer's deferred ray covariance is formed now, before the hit.
        let cov = *self.inner.ray_covariance();
        if self.light {
            self.prev = self.has_prev.then_some(cov);
        }
        // The d_in argument is unused by the covariance tracer.
        self.inner.at_hit(Vec3A::ZERO, hit)
    }

    fn scatter(&mut self, bsdf: &Bsdf, d_in: Vec3A, ws: &WorldSample) {
        self.inner.follow(bsdf, d_in, ws);
        self.has_prev = true;
    }

    fn record(&mut self, hit: &SurfaceHit, bsdf: Option<Bsdf>, filtered: bool) -> CovVertex {
        let (frame, w) = self.inner.last_surface();
        let surf = *self.inner.surface_covariance();
        CovVertex {
            hit: *hit,
            frame,
            w,
            surf,
            fp: footprint(&surf),
            prev: self.prev,
            dist: self.dist,
            bsdf,
            filtered,
        }
    }
}
