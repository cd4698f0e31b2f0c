//! The bidirectional merge (Belcour et al. 2017 §5.3–5.4, Eq. 14; THEORY.md §7.2–7.4): the
//! footprint at each end of a connection, and the BSDF value re-evaluated with it.
//!
//! In primal form the restricted sum of Eq. 14 is the product of the eye Gaussian and the
//! light Gaussian conditioned on the next light vertex, so the footprint is
//! S_F = (S_E⁻¹ + S_{L|}⁻¹)⁻¹, never wider than either. At the eye end x the eye footprint is
//! x's own and S_{L|} is the light covariance at the light end y, scattered through y's BSDF
//! towards x, conditioned on y. At the light end y the eye footprint is x's covariance
//! scattered through x's BSDF towards y and travelled (the camera's, for light tracing), and
//! S_{L|} is y's light footprint conditioned on the light vertex before it.

use super::Vertex;
use super::cov::{CovVertex, emitter_covariance, is_unconstrained};
use crate::covariance::ops::{RayCov, footprint};
use crate::integrator::dv;
use crate::integrator::footprint::{VertexFootprint, scatter_towards};
use crate::light::Light;
use crate::scene::Scene;
use covray_bsdf::Transport;
use covray_math::sym::Sym2;
use covray_math::{Rgb, Vec3A};

/// When the light footprint is this many times wider than the eye footprint in every
/// direction (tr(S_L⁻¹ S_E) below it), the merge narrows the footprint by under 1%, far below
/// what a texture filter resolves, and the vertex's own BSDF is kept (no second lookup).
const NEGLIGIBLE: f64 = 1e-2;

/// S_F = (S_E⁻¹ + S_L⁻¹)⁻¹, written S_E − S_E (S_E + S_L)⁻¹ S_E so that an unconstrained
/// or singular S_L and a zero S_E need no inverse of their own. `None` when the result equals
/// `e` to within [`NEGLIGIBLE`] (the light constrains nothing).
pub fn merge(e: &Sym2, l: &Sym2) -> Option<Sym2> {
    if is_unconstrained(l) {
        return None;
    }
    let (sa, sb, sc) = (e.a + l.a, e.b + l.b, e.c + l.c);
    let det = sa * sc - sb * sb;
    if !(det > 0.0) || !det.is_finite() {
        // Both (nearly) zero along some axis: the product is as narrow as the narrower one.
        return if l.a + l.c < e.a + e.c { Some(*l) } else { None };
    }
    // The largest eigenvalue of S_L⁻¹ S_E measures how much S_L constrains S_E.
    let dl = l.a * l.c - l.b * l.b;
    if dl > 0.0 {
        let tr = (l.c * e.a - 2.0 * l.b * e.b + l.a * e.c) / dl;
        if tr < NEGLIGIBLE {
            return None;
        }
    }
    let inv = [[sc / det, -sb / det], [-sb / det, sa / det]];
    let m = [[e.a, e.b], [e.b, e.c]];
    let mut q = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            let mut v = 0.0;
            for k in 0..2 {
                for n in 0..2 {
                    v += m[i][k] * inv[k][n] * m[n][j];
                }
            }
            q[i][j] = v;
        }
    }
    let f =
        Sym2 { a: (e.a - q[0][0]).max(0.0), b: e.b - 0.5 * (q[0][1] + q[1][0]), c: (e.c - q[1][1]).max(0.0) };
    f.a.is_finite().then_some(f)
}

/// The ray covariance leaving vertex `v` (record `r`) towards `to`: its subpath's covariance
/// scattered through its own filtered BSDF in the connection's direction.
fn leaving(v: &Vertex, r: &CovVertex, to: Vec3A, lobe_scale: f64) -> Option<RayCov> {
    let b = r.bsdf.as_ref()?;
    let s = scatter_towards(&r.surf, &r.frame, r.w, b, -v.wo, to, lobe_scale);
    Some(RayCov::from_surface(&s, &r.frame, dv(to)))
}

/// S_{L|} at eye vertex `x` from light vertex `y` (THEORY.md §7.2). When y scatters
/// diffusely the result is at least d² × (lobe I/4) × `lobe_scale` in every direction (the
/// lobe's spread is independent of position, so conditioning keeps it, and the map to ray
/// angles and onto x's plane only widens it): if even that bound makes the merge negligible
/// against x's own footprint, the covariance work is skipped.
pub fn light_at_eye(x: &Vertex, rx: &CovVertex, y: &Vertex, ry: &CovVertex, lobe_scale: f64) -> Sym2 {
    let d = dv(x.p - y.p).length();
    if ry.bsdf.is_some_and(|b| !b.flags().is_glossy() && b.flags().is_diffuse()) {
        let bound = d * d * 0.25 * lobe_scale;
        if rx.fp.a + rx.fp.c < NEGLIGIBLE * bound {
            return super::cov::unconstrained();
        }
    }
    match leaving(y, ry, (x.p - y.p).normalize_or_zero(), lobe_scale) {
        Some(c) => super::cov::conditional_footprint(&c, d, &rx.frame),
        None => super::cov::unconstrained(),
    }
}

/// S_{L|} at eye vertex `x` lit directly by emitter vertex `y` (next-event estimation).
pub fn emitter_at_eye(scene: &Scene, x: &Vertex, rx: &CovVertex, y: &Vertex, lobe_scale: f64) -> Sym2 {
    let Some(light) = scene.lights.get(y.light as usize) else { return super::cov::unconstrained() };
    if light.is_infinite() || matches!(light, Light::Constant { .. }) {
        return super::cov::unconstrained();
    }
    let dir = (x.p - y.p).normalize_or_zero();
    match emitter_covariance(light, dir, scene.sphere.radius, lobe_scale) {
        Some(c) => super::cov::conditional_footprint(&c, dv(x.p - y.p).length(), &rx.frame),
        None => super::cov::unconstrained(),
    }
}

/// The eye footprint at light vertex `y`, from eye vertex `x`'s covariance carried through
/// x's BSDF and the connecting segment.
pub fn eye_at_light(x: &Vertex, rx: &CovVertex, y: &Vertex, ry: &CovVertex, lobe_scale: f64) -> Option<Sym2> {
    let mut c = leaving(x, rx, (y.p - x.p).normalize_or_zero(), lobe_scale)?;
    c.travel(dv(y.p - x.p).length());
    Some(footprint(&c.to_surface(&ry.frame)))
}

/// The eye footprint at light vertex `y` seen by the camera at `lens` through raster
/// position `raster` (light tracing, THEORY.md §7.4 step 2: the camera's covariance travelled
/// straight to y).
pub fn camera_at_light(
    scene: &Scene,
    raster: covray_math::Vec2,
    lens: Vec3A,
    ry: &CovVertex,
    spp: u32,
) -> Sym2 {
    let mut c = scene.camera.ray_covariance(raster, spp);
    c.travel(dv(ry.hit.p - lens).length());
    footprint(&c.to_surface(&ry.frame))
}

/// The BSDF value of vertex `v` (record `r`) towards `to`, with the lookups redone over
/// footprint `fp` when one is given and differs from the vertex's own; else with the BSDF
/// the vertex's own footprint gave. Also the shading normal of the BSDF evaluated, which the
/// connection's cosine must use (a filtered normal map moves it).
pub fn f_with(
    scene: &Scene,
    v: &Vertex,
    r: &CovVertex,
    fp: Option<Sym2>,
    to: &Vertex,
    mode: Transport,
) -> (Rgb, Vec3A) {
    let wi = v.towards(to);
    let own = |r: &CovVertex| match r.bsdf {
        Some(b) => (b.eval(v.wo, wi, mode), b.frame.n),
        None => (Rgb::ZERO, v.ns),
    };
    let Some(fp) = fp else { return own(r) };
    if r.bsdf.is_none() || !scene.plan.filters(r.hit.material) {
        return own(r);
    }
    let vf = VertexFootprint { frame: r.frame, fp };
    let (ctx, filtered) = scene.plan.lookup(Some(&vf), &r.hit, r.hit.material);
    if !filtered && !r.filtered {
        // Point lookups both ways: the same BSDF.
        return own(r);
    }
    let mat = &scene.materials[r.hit.material as usize];
    let (b, _) = mat.bsdf(&r.hit, &scene.textures, &ctx);
    (b.eval(v.wo, wi, mode), b.frame.n)
}
