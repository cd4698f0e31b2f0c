//! Bidirectional path tracing (Veach 1997 ch. 10; the shape of Tungsten's and pbrt-v3's BDPT:
//! vertex records, one short s/t loop, one MIS routine).
//!
//! Per camera sample one camera subpath and one light subpath are traced; every pair (s, t)
//! of s light and t camera vertices with s + t − 1 ≤ `max_depth` segments is connected:
//! - s = 0: the camera subpath hits an emitter (or escapes to the environment);
//! - s = 1: next-event estimation (a fresh light sample at the camera vertex);
//! - t = 1: light tracing, a lens sample joined to the light vertex and splatted on the film;
//! - otherwise a shadow ray between the two subpath ends.
//!
//! Each vertex stores the area density it was generated with (`pdf_fwd`) and the density of
//! the reverse direction (`pdf_rev`), both computed by [`pdf`], the single place where
//! densities are formed; [`mis_weight`] patches the four densities a connection changes and
//! hands the path to [`mis::power_weight`]. Light subpaths use `Transport::Importance`: the
//! shading-normal adjoint and the η² radiance scaling of refraction are applied by the BSDF
//! (`covray_bsdf::Bsdf` and the dielectric models) according to that mode, and nowhere here.
//! `bdpt` looks textures up at points. `cbdpt` (the same code with a [`cov::SubpathCov`]
//! tracker, monomorphized) carries covariance along both subpaths, filters each vertex with its
//! own subpath's footprint while walking, and re-filters the two ends of every connection with
//! the merged footprint ([`merge`], the paper's Eq. 14). The camera end is never hit by a
//! light subpath (t = 0 is not a strategy), so a thin lens is only reached by light tracing.

pub mod cov;
pub mod emit;
pub mod lens;
pub mod merge;
pub mod mis;

use super::Counters;
use crate::camera::Camera;
use crate::film::SampleValue;
use crate::geometry::{Ray, SurfaceHit, offset_ray_origin, spawn_ray};
use crate::light::Light;
use crate::sampler::Sampler;
use crate::scene::Scene;
use crate::texture::TexCtx;
use cov::{CovVertex, NoCov, SubpathCov};
use covray_bsdf::{Bsdf, Transport};
use covray_math::float::{SHADOW_RAY_SHORTEN, gamma};
use covray_math::{Rgb, Vec2, Vec3A};
use covray_scene::ConnectionFootprint;
use lens::CameraModel;
use mis::MisVertex;

/// `light` of a vertex that stands for every escape light (a camera ray that left the scene).
const ESCAPE: u32 = u32::MAX - 1;
/// `light` of a vertex that emits nothing.
const NO_LIGHT: u32 = u32::MAX;

/// What a vertex is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VertexKind {
    /// A point on the lens.
    Camera,
    /// A point on a finite light (area, point, spot): a light subpath's origin.
    Light,
    /// A light at infinity, reached along `dir`: distant, environment or constant light.
    Infinite,
    /// A surface scattering point (possibly emissive).
    Surface,
}

/// One subpath vertex.
#[derive(Clone, Copy, Debug)]
pub struct Vertex {
    /// Kind.
    pub kind: VertexKind,
    /// Position (unused for [`VertexKind::Infinite`]).
    pub p: Vec3A,
    /// Position error bound (surfaces, area lights).
    pub p_err: Vec3A,
    /// Unit geometric normal; zero for points not on a surface (lens, point lights).
    pub ng: Vec3A,
    /// Unit shading normal (zero off surfaces): the normal the vertex's BSDF was built with
    /// (a normal map tilts it away from the mesh's interpolated normal), the one every
    /// cosine of a connection is taken against, as `sample` takes it in the BSDF's weight.
    pub ns: Vec3A,
    /// For [`VertexKind::Infinite`]: the unit direction light travels, into the scene.
    pub dir: Vec3A,
    /// Unit direction towards the previous vertex of the vertex's own subpath.
    pub wo: Vec3A,
    /// Emitter index into the scene's lights (`ESCAPE`: all escape lights; `NO_LIGHT`).
    pub light: u32,
    /// Surface texture coordinates (emission lookups).
    pub uv: Vec2,
    /// The BSDF with point lookups (surfaces that scatter): what `bdpt` evaluates, and what
    /// every MIS density comes from in both integrators (see [`mis_weight`]).
    pub bsdf: Option<Bsdf>,
    /// Throughput of the subpath up to and including this vertex's arrival.
    pub beta: Rgb,
    /// Density of this vertex from its subpath's previous vertex (area; solid angle at infinity).
    pub pdf_fwd: f32,
    /// Density of this vertex generated from the other direction.
    pub pdf_rev: f32,
    /// Scattered by a delta lobe.
    pub delta: bool,
}

impl Vertex {
    fn blank(kind: VertexKind, beta: Rgb) -> Vertex {
        Vertex {
            kind,
            p: Vec3A::ZERO,
            p_err: Vec3A::ZERO,
            ng: Vec3A::ZERO,
            ns: Vec3A::ZERO,
            dir: Vec3A::ZERO,
            wo: Vec3A::ZERO,
            light: NO_LIGHT,
            uv: Vec2::ZERO,
            bsdf: None,
            beta,
            pdf_fwd: 0.0,
            pdf_rev: 0.0,
            delta: false,
        }
    }

    /// A lens point.
    pub fn camera(p: Vec3A, beta: Rgb) -> Vertex {
        Vertex { p, ..Vertex::blank(VertexKind::Camera, beta) }
    }

    fn surface(hit: &SurfaceHit, wo: Vec3A, beta: Rgb, bsdf: Option<Bsdf>) -> Vertex {
        Vertex {
            p: hit.p,
            p_err: hit.p_err,
            ng: hit.ng,
            ns: bsdf.map_or(hit.ns, |b| b.frame.n),
            wo,
            light: hit.light,
            uv: hit.uv,
            bsdf,
            ..Vertex::blank(VertexKind::Surface, beta)
        }
    }

    /// True for a vertex a connection can end at.
    #[inline]
    fn connectible(&self) -> bool {
        match self.kind {
            VertexKind::Surface => self.bsdf.is_some_and(|b| b.flags().is_non_specular()),
            VertexKind::Camera | VertexKind::Light => true,
            VertexKind::Infinite => false,
        }
    }

    /// The unit direction from this vertex towards `o`.
    #[inline]
    fn towards(&self, o: &Vertex) -> Vec3A {
        if o.kind == VertexKind::Infinite { -o.dir } else { (o.p - self.p).normalize_or_zero() }
    }

    /// The BSDF value towards `next` (`mode` of this vertex's subpath).
    #[inline]
    fn f(&self, next: &Vertex, mode: Transport) -> Rgb {
        match &self.bsdf {
            Some(b) => b.eval(self.wo, self.towards(next), mode),
            None => Rgb::ZERO,
        }
    }

    /// |cos| between the surface's normal `n` and `w`, or 1 off surfaces.
    #[inline]
    fn cos(n: Vec3A, w: Vec3A) -> f32 {
        if n == Vec3A::ZERO { 1.0 } else { n.dot(w).abs() }
    }
}

/// Converts a solid-angle density at `from` into the density of vertex `to`: area measure for
/// finite vertices, unchanged for vertices at infinity; from a light at infinity the density
/// is already per area of its disk and only the receiving cosine enters.
#[inline]
fn convert(pdf: f32, from: &Vertex, to: &Vertex) -> f32 {
    if to.kind == VertexKind::Infinite {
        return pdf;
    }
    if from.kind == VertexKind::Infinite {
        return pdf * Vertex::cos(to.ng, from.dir);
    }
    let d = to.p - from.p;
    let d2 = d.length_squared();
    if !(d2 > 0.0) {
        return 0.0;
    }
    pdf * Vertex::cos(to.ng, d / d2.sqrt()) / d2
}

/// The density with which `cur` generates `next`, given that `cur` was reached from `prev`
/// (`None`: `cur` is an endpoint, a lens point or an emitter starting a light subpath).
/// `mode` is the direction of the step: `Importance` for steps away from the light.
/// Every density of the bidirectional MIS comes from here.
pub fn pdf(
    scene: &Scene,
    cam: &CameraModel,
    cur: &Vertex,
    prev: Option<&Vertex>,
    next: &Vertex,
    mode: Transport,
) -> f32 {
    match (cur.kind, prev) {
        (VertexKind::Camera, _) => {
            let w = cur.towards(next);
            convert(cam.pdf_dir(cur.p, w), cur, next)
        }
        (VertexKind::Surface, Some(prev)) => {
            let Some(b) = &cur.bsdf else { return 0.0 };
            let p = b.pdf(cur.towards(prev), cur.towards(next), mode);
            convert(p, cur, next)
        }
        _ => pdf_emit(scene, cur, next),
    }
}

/// Density of a light subpath starting at emitter vertex `v` reaching `next`.
fn pdf_emit(scene: &Scene, v: &Vertex, next: &Vertex) -> f32 {
    if v.kind == VertexKind::Infinite {
        return convert(emit::disk_pdf(&scene.sphere), v, next);
    }
    let Some(light) = scene.lights.get(v.light as usize) else { return 0.0 };
    convert(emit::pdf_dir(light, v.towards(next)), v, next)
}

/// Density of emitter vertex `v` as a light subpath's origin (light choice included); for
/// lights at infinity the density of the direction, summed over the escape lights a camera
/// ray would see (they form one vertex).
pub fn pdf_light_origin(scene: &Scene, v: &Vertex) -> f32 {
    if v.kind == VertexKind::Infinite {
        if matches!(scene.lights.get(v.light as usize), Some(Light::Distant { .. })) {
            return scene.light_sampler.pmf(v.light as usize);
        }
        let to_light = -v.dir;
        return scene
            .escape_lights
            .iter()
            .map(|&i| {
                scene.light_sampler.pmf(i as usize)
                    * scene.lights[i as usize].pdf_li(Vec3A::ZERO, to_light, Vec3A::ZERO)
            })
            .sum();
    }
    let Some(light) = scene.lights.get(v.light as usize) else { return 0.0 };
    scene.light_sampler.pmf(v.light as usize) * emit::pdf_pos(light)
}

/// True when `v` is an emitter with a delta position or direction (never hit by chance).
fn is_delta_light(scene: &Scene, v: &Vertex) -> bool {
    matches!(v.kind, VertexKind::Light | VertexKind::Infinite)
        && scene.lights.get(v.light as usize).is_some_and(|l| l.is_delta())
}

/// Radiance emitted by vertex `v` towards `to`.
fn emitted(scene: &Scene, v: &Vertex, to: &Vertex) -> Rgb {
    match v.kind {
        VertexKind::Infinite => scene
            .escape_lights
            .iter()
            .map(|&i| scene.lights[i as usize].le_escape(-v.dir))
            .fold(Rgb::ZERO, |a, b| a + b),
        VertexKind::Surface if v.light != NO_LIGHT => scene.lights[v.light as usize].le_area(
            v.towards(to),
            &crate::texture::TexCtx::point(v.uv),
            &scene.textures,
        ),
        _ => Rgb::ZERO,
    }
}

/// The MIS weight of connecting `light[..s]` to `camera[..t]` (with `sampled` replacing the
/// light endpoint for s = 1 or the lens point for t = 1). The four densities the connection
/// changes are recomputed here, in [`pdf`]; the rest are the subpaths' records.
///
/// Weights use the densities of the BSDFs as evaluated at point lookups; a prefiltering
/// integrator keeps these (unfiltered) densities so the weights of all strategies of a path
/// still sum to one whatever footprint each connection filtered with.
pub fn mis_weight(
    scene: &Scene,
    cam: &CameraModel,
    light: &[Vertex],
    camera: &[Vertex],
    s: usize,
    t: usize,
    sampled: Option<&Vertex>,
    scratch: &mut Vec<MisVertex>,
) -> f32 {
    if s + t == 2 {
        return 1.0;
    }
    let qs = if s == 1 && sampled.is_some() {
        sampled
    } else if s > 0 {
        Some(&light[s - 1])
    } else {
        None
    };
    let pt = match sampled {
        Some(v) if t == 1 => v,
        _ => &camera[t - 1],
    };
    let qs_minus = if s >= 2 { Some(&light[s - 2]) } else { None };
    let pt_minus = if t >= 2 { Some(&camera[t - 2]) } else { None };
    scratch.clear();
    for i in 0..s {
        let v = if i == s - 1 { qs.unwrap() } else { &light[i] };
        scratch.push(MisVertex { p_light: v.pdf_fwd, p_eye: v.pdf_rev, delta: v.delta });
    }
    for j in (0..t).rev() {
        let v = if j == t - 1 { pt } else { &camera[j] };
        scratch.push(MisVertex { p_light: v.pdf_rev, p_eye: v.pdf_fwd, delta: v.delta });
    }
    let (imp, rad) = (Transport::Importance, Transport::Radiance);
    scratch[s].p_light = match qs {
        Some(q) => pdf(scene, cam, q, qs_minus, pt, imp),
        None => pdf_light_origin(scene, pt),
    };
    scratch[s].delta = false;
    if let Some(pm) = pt_minus {
        scratch[s + 1].p_light = match qs {
            Some(q) => pdf(scene, cam, pt, Some(q), pm, imp),
            None => pdf_emit(scene, pt, pm),
        };
    }
    if let Some(q) = qs {
        scratch[s - 1].p_eye = pdf(scene, cam, pt, pt_minus, q, rad);
        scratch[s - 1].delta = false;
        if let Some(qm) = qs_minus {
            scratch[s - 2].p_eye = pdf(scene, cam, q, Some(pt), qm, rad);
        }
    }
    let light_end = if s > 0 { if s == 1 { qs.unwrap() } else { &light[0] } } else { pt };
    mis::power_weight(scratch, s, is_delta_light(scene, light_end))
}

/// A contribution of one strategy.
pub struct Connection {
    /// Unweighted contribution.
    pub l: Rgb,
    /// MIS weight.
    pub w: f32,
    /// Raster position (light tracing, t = 1).
    pub raster: Option<Vec2>,
    /// The lens point or light vertex the strategy sampled (t = 1, s = 1).
    pub sampled: Option<Vertex>,
}

fn visible(scene: &Scene, a: &Vertex, b: &Vertex, counters: &mut Counters) -> bool {
    counters.shadow_rays += 1;
    let o = if a.ng != Vec3A::ZERO { offset_ray_origin(a.p, a.p_err, a.ng, b.p - a.p) } else { a.p };
    let e = if b.ng != Vec3A::ZERO { offset_ray_origin(b.p, b.p_err, b.ng, a.p - b.p) } else { b.p };
    let ray = Ray { o, d: e - o, t_max: SHADOW_RAY_SHORTEN };
    !scene.occluded(&ray)
}

fn visible_infinite(scene: &Scene, a: &Vertex, to_light: Vec3A, counters: &mut Counters) -> bool {
    counters.shadow_rays += 1;
    !scene.occluded(&spawn_ray(a.p, a.p_err, a.ng, to_light))
}

/// What `cbdpt` needs at a connection: the subpaths' covariance records (aligned with the
/// vertices; `None` off surfaces) and the settings.
pub struct ConnCov<'a> {
    /// Records of the light subpath.
    pub light: &'a [Option<CovVertex>],
    /// Records of the camera subpath.
    pub camera: &'a [Option<CovVertex>],
    /// Which footprint the ends are filtered with.
    pub mode: ConnectionFootprint,
    /// Samples per pixel (the sensor covariance of light tracing).
    pub spp: u32,
    /// 1/spp (lobe and emitter shares).
    pub lobe_scale: f64,
}

/// Strategy (s, t) for the traced subpaths (`bdpt`).
#[allow(clippy::too_many_arguments)]
pub fn connect(
    scene: &Scene,
    cam: &CameraModel,
    light: &[Vertex],
    camera: &[Vertex],
    s: usize,
    t: usize,
    sampler: &mut Sampler,
    counters: &mut Counters,
    scratch: &mut Vec<MisVertex>,
) -> Option<Connection> {
    connect_with(scene, cam, light, camera, None, s, t, sampler, counters, scratch)
}

/// The eye footprint at light vertex `y` for `mode`, merged with y's conditional light
/// footprint when the mode merges.
fn light_end_footprint(
    mode: ConnectionFootprint,
    eye: Option<covray_math::sym::Sym2>,
    ry: &CovVertex,
) -> Option<covray_math::sym::Sym2> {
    match mode {
        ConnectionFootprint::OneSided => None,
        ConnectionFootprint::Eye => eye,
        ConnectionFootprint::Merged => eye.map(|e| merge::merge(&e, &ry.cond()).unwrap_or(e)),
    }
}

/// Strategy (s, t); with `cv`, the two ends re-filtered as `cv.mode` says (`cbdpt`).
#[allow(clippy::too_many_arguments)]
pub fn connect_with(
    scene: &Scene,
    cam: &CameraModel,
    light: &[Vertex],
    camera: &[Vertex],
    cv: Option<&ConnCov>,
    s: usize,
    t: usize,
    sampler: &mut Sampler,
    counters: &mut Counters,
    scratch: &mut Vec<MisVertex>,
) -> Option<Connection> {
    let merged = cv.is_some_and(|c| c.mode == ConnectionFootprint::Merged);
    let mut sampled = None;
    let mut raster = None;
    if t > 1 && s != 0 && camera[t - 1].kind == VertexKind::Infinite {
        return None;
    }
    let l = if s == 0 {
        let pt = &camera[t - 1];
        pt.beta * emitted(scene, pt, &camera[t - 2])
    } else if t == 1 {
        let qs = &light[s - 1];
        if !qs.connectible() || qs.kind != VertexKind::Surface {
            return None;
        }
        let ls = cam.sample_wi(qs.p, sampler.get_2d())?;
        let v = Vertex::camera(ls.p_lens, Rgb::splat(ls.weight));
        let (f, nq) = match cv.and_then(|c| c.light[s - 1].as_ref().map(|r| (c, r))) {
            Some((c, ry)) => {
                // Footprints only where a lookup can use one.
                let fp = if scene.plan.filters(ry.hit.material) {
                    let eye = merge::camera_at_light(scene, ls.raster, ls.p_lens, ry, c.spp);
                    light_end_footprint(c.mode, Some(eye), ry)
                } else {
                    None
                };
                counters.refiltered += fp.is_some() as u64;
                merge::f_with(scene, qs, ry, fp, &v, Transport::Importance)
            }
            None => (qs.f(&v, Transport::Importance), qs.ns),
        };
        let l = qs.beta * f * ls.weight * Vertex::cos(nq, ls.dir);
        if !(l.max_element() > 0.0) {
            return None;
        }
        let near = Vertex::camera(ls.p_lens + ls.dir * cam.near, Rgb::ONE);
        if !visible(scene, qs, &near, counters) {
            return None;
        }
        raster = Some(ls.raster);
        sampled = Some(v);
        l
    } else if s == 1 {
        let pt = &camera[t - 1];
        if !pt.connectible() || pt.kind != VertexKind::Surface {
            return None;
        }
        let u_light = sampler.get_1d();
        let u = sampler.get_2d();
        let (index, pmf) = scene.light_sampler.sample(u_light)?;
        let light_ = &scene.lights[index];
        let ls = light_.sample_li(pt.p, u, &scene.sphere, &scene.textures)?;
        if !(ls.pdf > 0.0) || !(ls.li.max_element() > 0.0) {
            return None;
        }
        let beta = ls.li / (pmf * ls.pdf);
        let mut v = if ls.infinite {
            Vertex { dir: -ls.wi, light: index as u32, ..Vertex::blank(VertexKind::Infinite, beta) }
        } else {
            let ng = if let Light::Area { n, .. } = light_ { *n } else { Vec3A::ZERO };
            Vertex { p: ls.p_light, ng, light: index as u32, ..Vertex::blank(VertexKind::Light, beta) }
        };
        v.pdf_fwd = pdf_light_origin(scene, &v);
        let (f, np) = match cv.and_then(|c| c.camera[t - 1].as_ref().map(|r| (c, r))) {
            Some((c, rx)) => {
                let fp = if merged && !ls.infinite && scene.plan.filters(rx.hit.material) {
                    merge::merge(&rx.fp, &merge::emitter_at_eye(scene, pt, rx, &v, c.lobe_scale))
                } else {
                    None
                };
                counters.refiltered += fp.is_some() as u64;
                merge::f_with(scene, pt, rx, fp, &v, Transport::Radiance)
            }
            None => (pt.f(&v, Transport::Radiance), pt.ns),
        };
        let l = pt.beta * f * beta * Vertex::cos(np, ls.wi);
        if !(l.max_element() > 0.0) {
            return None;
        }
        let ok = if ls.infinite {
            visible_infinite(scene, pt, ls.wi, counters)
        } else {
            visible(scene, pt, &v, counters)
        };
        if !ok {
            return None;
        }
        sampled = Some(v);
        l
    } else {
        let (qs, pt) = (&light[s - 1], &camera[t - 1]);
        if !qs.connectible() || !pt.connectible() {
            return None;
        }
        let d = pt.p - qs.p;
        let d2 = d.length_squared();
        if !(d2 > 0.0) {
            return None;
        }
        let w = d / d2.sqrt();
        let recs = cv.and_then(|c| match (c.light[s - 1].as_ref(), c.camera[t - 1].as_ref()) {
            (Some(ry), Some(rx)) => Some((c, ry, rx)),
            _ => None,
        });
        let ((fq, nq), (fp, np)) = match recs {
            Some((c, ry, rx)) => {
                let eye_y = if c.mode == ConnectionFootprint::OneSided || !scene.plan.filters(ry.hit.material)
                {
                    None
                } else {
                    merge::eye_at_light(pt, rx, qs, ry, c.lobe_scale)
                };
                let fp_y = light_end_footprint(c.mode, eye_y, ry);
                let fp_x = if merged && scene.plan.filters(rx.hit.material) {
                    merge::merge(&rx.fp, &merge::light_at_eye(pt, rx, qs, ry, c.lobe_scale))
                } else {
                    None
                };
                counters.refiltered += fp_y.is_some() as u64 + fp_x.is_some() as u64;
                (
                    merge::f_with(scene, qs, ry, fp_y, pt, Transport::Importance),
                    merge::f_with(scene, pt, rx, fp_x, qs, Transport::Radiance),
                )
            }
            None => ((qs.f(pt, Transport::Importance), qs.ns), (pt.f(qs, Transport::Radiance), pt.ns)),
        };
        // Cosines against the normals of the BSDFs evaluated (the shading normals).
        let g = Vertex::cos(nq, w) * Vertex::cos(np, w) / d2;
        let l = qs.beta * fq * fp * pt.beta * g;
        if !(l.max_element() > 0.0) || !visible(scene, qs, pt, counters) {
            return None;
        }
        l
    };
    if !(l.max_element() > 0.0) {
        return None;
    }
    let w = mis_weight(scene, cam, light, camera, s, t, sampled.as_ref(), scratch);
    Some(Connection { l, w, raster, sampled })
}

/// Extends `path` (whose last vertex is the subpath's origin) by up to `max_new` vertices
/// from `ray`, `pdf_dir` being the density of `ray`'s direction at the origin and `beta` the
/// throughput it carries. Records the first-hit AOVs into `out` when given. With an active
/// tracker `trk`, each vertex is filtered with its subpath's footprint and its record pushed
/// onto `covs` (aligned with `path`).
#[allow(clippy::too_many_arguments)]
fn random_walk<T: SubpathCov>(
    scene: &Scene,
    mut ray: Ray,
    mut beta: Rgb,
    mut pdf_dir: f32,
    mode: Transport,
    max_new: usize,
    path: &mut Vec<Vertex>,
    trk: &mut T,
    covs: &mut Vec<Option<CovVertex>>,
    sampler: &mut Sampler,
    counters: &mut Counters,
    mut out: Option<&mut SampleValue>,
) {
    if max_new == 0 {
        return;
    }
    let rev = if mode == Transport::Radiance { Transport::Importance } else { Transport::Radiance };
    let rr_depth = scene.integrator.rr_depth as usize;
    let mut scale = Rgb::ONE;
    let mut eta_scale = 1.0f32;
    let mut albedo_done = false;
    let mut after_rough = false;
    let mut indirect_done = false;
    let mut added = 0usize;
    loop {
        let prev = path.len() - 1;
        let Some(mut hit) = scene.intersect(&ray) else {
            if mode == Transport::Radiance && !scene.escape_lights.is_empty() {
                let mut v = Vertex {
                    dir: -ray.d.normalize(),
                    light: ESCAPE,
                    ..Vertex::blank(VertexKind::Infinite, beta)
                };
                v.pdf_fwd = pdf_dir;
                path.push(v);
                if T::ACTIVE {
                    covs.push(None);
                }
            }
            if let Some(o) = out.as_deref_mut()
                && !albedo_done
                && mode == Transport::Radiance
            {
                let dir = ray.d.normalize();
                let le = scene
                    .escape_lights
                    .iter()
                    .map(|&i| scene.lights[i as usize].le_escape(dir))
                    .fold(Rgb::ZERO, |a, b| a + b);
                o.albedo = beta * le;
            }
            break;
        };
        let wo = -ray.d.normalize();
        if let Some(o) = out.as_deref_mut()
            && added == 0
        {
            o.normal = hit.ns;
            o.depth = scene.camera.view_depth(hit.p);
            o.alpha = 1.0;
        }
        // The subpath's own footprint, before the hit is flipped (as in `cpt`).
        let (ctx, filtered) = if T::ACTIVE {
            let vf = trk.at_hit(&hit);
            let (ctx, filtered) = scene.plan.lookup(vf.as_ref(), &hit, hit.material);
            if let Some(o) = out.as_deref_mut() {
                o.fp.filtered += filtered as u32;
                let indirect = after_rough && !indirect_done;
                if added == 0 || indirect {
                    let rec = scene.plan.record(vf.as_ref(), &hit, hit.material, &ctx, filtered);
                    if added == 0 {
                        o.fp.first = rec.ellipse;
                        o.fp.texels_first = rec.texels;
                    } else {
                        indirect_done = true;
                        o.fp.indirect = rec.ellipse;
                        o.fp.texels_indirect = rec.texels.map(|t| t[0]);
                    }
                }
            }
            (ctx, filtered)
        } else {
            (TexCtx::point(hit.uv), false)
        };
        let mat = &scene.materials[hit.material as usize];
        let mut black = false;
        if !mat.is_transmissive() && wo.dot(hit.ng) < 0.0 {
            if mat.two_sided {
                hit.flip();
            } else {
                black = true;
            }
        }
        // `bsdf`: point lookups (MIS densities); `own`: filtered with the own footprint.
        let (bsdf, own, albedo) = if black {
            (None, None, Rgb::ZERO)
        } else {
            let (b, a) = mat.bsdf(&hit, &scene.textures, &ctx);
            // A second, point-lookup BSDF only where filtering can change the densities.
            let p = if filtered && mat.pdf_reads_textures() {
                mat.bsdf(&hit, &scene.textures, &TexCtx::point(hit.uv)).0
            } else {
                b
            };
            (Some(p), Some(b), a)
        };
        let mut v = Vertex::surface(&hit, wo, beta, bsdf);
        v.pdf_fwd = convert(pdf_dir, &path[prev], &v);
        path.push(v);
        if T::ACTIVE {
            covs.push(Some(trk.record(&hit, own, filtered)));
        }
        added += 1;
        if let Some(o) = out.as_deref_mut()
            && !albedo_done
            && own.is_some_and(|b| b.flags().is_non_specular())
        {
            o.albedo = albedo;
            albedo_done = true;
        }
        if added >= max_new {
            break;
        }
        let (Some(b), Some(bp)) = (own, bsdf) else { break };
        let uc = sampler.get_1d();
        let u = sampler.get_2d();
        let Some(ws) = b.sample(wo, uc, u, mode) else { break };
        counters.extension_rays += 1;
        let cur = path.len() - 1;
        let spec = ws.local.is_specular();
        // The densities MIS sees are the point-lookup BSDF's, whichever BSDF sampled.
        let (fwd, back) = if spec {
            (0.0, 0.0)
        } else if filtered && mat.pdf_reads_textures() {
            (bp.pdf(wo, ws.wi, mode), bp.pdf(ws.wi, wo, rev))
        } else {
            (ws.local.pdf, b.pdf(ws.wi, wo, rev))
        };
        if T::ACTIVE {
            trk.scatter(&b, -wo, &ws);
            after_rough |= !spec;
        }
        let wgt = ws.weight();
        beta *= wgt;
        scale *= wgt;
        if ws.local.is_transmission() {
            eta_scale *= ws.local.eta * ws.local.eta;
        }
        path[cur].delta = spec;
        let cur_v = path[cur];
        path[prev].pdf_rev = convert(back, &cur_v, &path[prev]);
        pdf_dir = fwd;
        if !(beta.max_element() > 0.0) || !beta.is_finite() {
            break;
        }
        // Russian roulette on the scattering throughput (not on the light's emission scale).
        if added + 1 > rr_depth {
            let m = (scale * eta_scale).max_element();
            if m < 1.0 {
                let q = (1.0 - m).max(0.05);
                if sampler.get_1d() < q {
                    break;
                }
                beta /= 1.0 - q;
                scale /= 1.0 - q;
            }
        }
        ray = spawn_ray(hit.p, hit.p_err, hit.ng, ws.wi);
    }
}

/// How a subpath tracker starts (the camera's pixel covariance, an emitter's profile).
pub trait StartCov: SubpathCov + Sized {
    /// The camera subpath of the sample at raster `p` with primary direction `d`.
    fn for_camera(camera: &Camera, p: Vec2, d: Vec3A, spp: u32) -> Self;
    /// The light subpath leaving `light` at `origin` in direction `dir`.
    fn for_light(scene: &Scene, light: &Light, origin: Vec3A, dir: Vec3A, spp: u32) -> Self;
}

impl StartCov for NoCov {
    #[inline(always)]
    fn for_camera(_: &Camera, _: Vec2, _: Vec3A, _: u32) -> Self {
        NoCov
    }
    #[inline(always)]
    fn for_light(_: &Scene, _: &Light, _: Vec3A, _: Vec3A, _: u32) -> Self {
        NoCov
    }
}

impl StartCov for cov::SubpathTracer {
    fn for_camera(camera: &Camera, p: Vec2, d: Vec3A, spp: u32) -> Self {
        cov::SubpathTracer::camera(camera, p, d, spp)
    }
    fn for_light(scene: &Scene, light: &Light, origin: Vec3A, dir: Vec3A, spp: u32) -> Self {
        let r = scene.sphere.radius;
        let c = cov::emitter_covariance(light, dir, r, 1.0 / spp.max(1) as f64);
        cov::SubpathTracer::light(c, origin, dir, r, spp)
    }
}

/// Traces the camera subpath from `ray` into `camera` (cleared first).
pub fn camera_subpath(
    scene: &Scene,
    cam: &CameraModel,
    ray: Ray,
    camera: &mut Vec<Vertex>,
    sampler: &mut Sampler,
    counters: &mut Counters,
    out: Option<&mut SampleValue>,
) {
    let mut covs = Vec::new();
    camera_subpath_with(scene, cam, ray, camera, &mut NoCov, &mut covs, sampler, counters, out);
}

/// [`camera_subpath`] with tracker `trk` and its records in `covs` (cleared first).
#[allow(clippy::too_many_arguments)]
pub fn camera_subpath_with<T: SubpathCov>(
    scene: &Scene,
    cam: &CameraModel,
    ray: Ray,
    camera: &mut Vec<Vertex>,
    trk: &mut T,
    covs: &mut Vec<Option<CovVertex>>,
    sampler: &mut Sampler,
    counters: &mut Counters,
    out: Option<&mut SampleValue>,
) {
    camera.clear();
    covs.clear();
    let max_depth = scene.integrator.max_depth as usize;
    let lens = cam.lens_point(&ray);
    let d = ray.d.normalize();
    camera.push(Vertex::camera(lens, Rgb::ONE));
    if T::ACTIVE {
        covs.push(None);
    }
    counters.camera_rays += 1;
    let pdf_dir = cam.pdf_dir(lens, d);
    random_walk(
        scene,
        ray,
        Rgb::ONE,
        pdf_dir,
        Transport::Radiance,
        max_depth,
        camera,
        trk,
        covs,
        sampler,
        counters,
        out,
    );
}

/// Traces a light subpath into `light` (cleared first).
pub fn light_subpath(scene: &Scene, light: &mut Vec<Vertex>, sampler: &mut Sampler, counters: &mut Counters) {
    let mut covs = Vec::new();
    light_subpath_with::<NoCov>(scene, light, &mut covs, 1, sampler, counters);
}

/// [`light_subpath`] with a tracker of type `T` started at the emitter, its records in `covs`
/// (cleared first); `spp` as for the camera.
pub fn light_subpath_with<T: StartCov>(
    scene: &Scene,
    light: &mut Vec<Vertex>,
    covs: &mut Vec<Option<CovVertex>>,
    spp: u32,
    sampler: &mut Sampler,
    counters: &mut Counters,
) {
    light.clear();
    covs.clear();
    let max_depth = scene.integrator.max_depth as usize;
    let u_light = sampler.get_1d();
    let u_pos = sampler.get_2d();
    let u_dir = sampler.get_2d();
    if max_depth == 0 {
        return;
    }
    let Some((index, pmf)) = scene.light_sampler.sample(u_light) else { return };
    let l = &scene.lights[index];
    let Some(es) = emit::sample_le(l, u_pos, u_dir, &scene.sphere, &scene.textures) else { return };
    if !(es.pdf_pos > 0.0 && es.pdf_dir > 0.0 && es.le.max_element() > 0.0) {
        return;
    }
    let (mut v, ray, cos) = if l.is_infinite() {
        let v = Vertex { dir: es.dir, light: index as u32, ..Vertex::blank(VertexKind::Infinite, es.le) };
        (v, Ray::new(es.p, es.dir), 1.0)
    } else if let Light::Area { p: tri, .. } = l {
        let err = tri[0].abs().max(tri[1].abs()).max(tri[2].abs()) * gamma(7);
        let v = Vertex {
            p: es.p,
            p_err: err,
            ng: es.n,
            light: index as u32,
            uv: es.uv,
            ..Vertex::blank(VertexKind::Light, es.le)
        };
        (v, spawn_ray(es.p, err, es.n, es.dir), es.n.dot(es.dir).abs())
    } else {
        let v = Vertex { p: es.p, light: index as u32, ..Vertex::blank(VertexKind::Light, es.le) };
        (v, Ray::new(es.p, es.dir), 1.0)
    };
    v.pdf_fwd = pdf_light_origin(scene, &v);
    v.beta = es.le / (pmf * es.pdf_pos);
    light.push(v);
    let mut trk = T::for_light(scene, l, es.p, es.dir, spp);
    if T::ACTIVE {
        covs.push(None);
    }
    let beta = es.le * (cos / (pmf * es.pdf_pos * es.pdf_dir));
    // From a light at infinity the next vertex's density is the disk's position density.
    let pdf_next = if l.is_infinite() { es.pdf_pos } else { es.pdf_dir };
    random_walk(
        scene,
        ray,
        beta,
        pdf_next,
        Transport::Importance,
        max_depth - 1,
        light,
        &mut trk,
        covs,
        sampler,
        counters,
        None,
    );
}

/// Per-thread buffers of the bidirectional integrators.
#[derive(Default)]
pub struct Scratch {
    light: Vec<Vertex>,
    camera: Vec<Vertex>,
    light_cov: Vec<Option<CovVertex>>,
    camera_cov: Vec<Option<CovVertex>>,
    mis: Vec<MisVertex>,
}

/// One camera sample of `bdpt`: the camera strategies' radiance (and AOVs) in the returned
/// value, the light-tracing contributions pushed onto `splats` as (raster position, radiance).
pub fn li(
    scene: &Scene,
    cam: &CameraModel,
    ray: Ray,
    sampler: &mut Sampler,
    counters: &mut Counters,
    scratch: &mut Scratch,
    splats: &mut Vec<(Vec2, Rgb)>,
) -> SampleValue {
    li_with::<NoCov>(scene, cam, ray, Vec2::ZERO, 1, sampler, counters, scratch, splats)
}

/// One camera sample at raster position `p` of a render with `spp` samples per pixel, for
/// tracker type `T` ([`NoCov`]: `bdpt`; [`cov::SubpathTracer`]: `cbdpt`).
#[allow(clippy::too_many_arguments)]
pub fn li_with<T: StartCov>(
    scene: &Scene,
    cam: &CameraModel,
    ray: Ray,
    p: Vec2,
    spp: u32,
    sampler: &mut Sampler,
    counters: &mut Counters,
    scratch: &mut Scratch,
    splats: &mut Vec<(Vec2, Rgb)>,
) -> SampleValue {
    let mut out = SampleValue::default();
    let Scratch { light, camera, light_cov, camera_cov, mis } = scratch;
    let mut trk = T::for_camera(&scene.camera, p, ray.d.normalize(), spp);
    camera_subpath_with(scene, cam, ray, camera, &mut trk, camera_cov, sampler, counters, Some(&mut out));
    light_subpath_with::<T>(scene, light, light_cov, spp, sampler, counters);
    let cc = ConnCov {
        light: light_cov,
        camera: camera_cov,
        mode: scene.integrator.connection_footprint,
        spp,
        lobe_scale: 1.0 / spp.max(1) as f64,
    };
    let cv = T::ACTIVE.then_some(&cc);
    let max_depth = scene.integrator.max_depth as usize;
    let mut l = Rgb::ZERO;
    for t in 1..=camera.len() {
        for s in 0..=light.len() {
            if s + t < 2 || (s == 1 && t == 1) || s + t - 1 > max_depth {
                continue;
            }
            let Some(c) = connect_with(scene, cam, light, camera, cv, s, t, sampler, counters, mis) else {
                continue;
            };
            let v = c.l * c.w;
            match c.raster {
                Some(p) => splats.push((p, v)),
                None => l += v,
            }
        }
    }
    out.l = l;
    out
}

/// The path a strategy formed, light end first (for tests of the weights).
pub fn full_path(
    light: &[Vertex],
    camera: &[Vertex],
    s: usize,
    t: usize,
    sampled: Option<&Vertex>,
) -> Vec<Vertex> {
    let mut p = Vec::with_capacity(s + t);
    for i in 0..s {
        p.push(match sampled {
            Some(v) if s == 1 => *v,
            _ => light[i],
        });
    }
    for j in (0..t).rev() {
        p.push(match sampled {
            Some(v) if j == 0 && t == 1 => *v,
            _ => camera[j],
        });
    }
    p
}

/// The weight `path` (light end first) gets when strategy `s` produces it: the subpath
/// records are rebuilt from the vertices with [`pdf`], as the random walks would have
/// recorded them, and handed to [`mis_weight`].
pub fn resplit_weight(scene: &Scene, cam: &CameraModel, path: &[Vertex], s: usize) -> f32 {
    let n = path.len();
    let t = n - s;
    let (imp, rad) = (Transport::Importance, Transport::Radiance);
    let mut light: Vec<Vertex> = path[..s].to_vec();
    for i in 0..s {
        light[i].pdf_fwd = if i == 0 {
            pdf_light_origin(scene, &path[0])
        } else {
            pdf(scene, cam, &path[i - 1], if i >= 2 { Some(&path[i - 2]) } else { None }, &path[i], imp)
        };
        light[i].pdf_rev = if i + 2 < s {
            pdf(scene, cam, &path[i + 1], Some(&path[i + 2]), &path[i], rad)
        } else {
            f32::NAN
        };
    }
    let mut camera: Vec<Vertex> = path[s..].iter().rev().copied().collect();
    for j in 0..t {
        let c = |k: usize| &path[n - 1 - k];
        camera[j].pdf_fwd = match j {
            0 => 1.0,
            1 => pdf(scene, cam, c(0), None, c(1), rad),
            _ => pdf(scene, cam, c(j - 1), Some(c(j - 2)), c(j), rad),
        };
        camera[j].pdf_rev =
            if j + 2 < t { pdf(scene, cam, c(j + 1), Some(c(j + 2)), c(j), imp) } else { f32::NAN };
    }
    let mut scratch = Vec::new();
    mis_weight(scene, cam, &light, &camera, s, t, None, &mut scratch)
}

/// True when strategy `s` can produce `path` (light end first).
pub fn strategy_possible(scene: &Scene, path: &[Vertex], s: usize) -> bool {
    let n = path.len();
    if n == 2 {
        return s == 0;
    }
    let mv: Vec<MisVertex> =
        path.iter().map(|v| MisVertex { delta: v.delta, ..Default::default() }).collect();
    mis::strategy_valid(&mv, s, is_delta_light(scene, &path[0]))
}
