//! A picture of the filters: predicted footprint ellipses drawn over the image (the paper's
//! Fig. 12), so a person can see where and how much covray prefilters.
//!
//! For a probe pixel the central path is traced deterministically (mirror or refraction
//! direction at every glossy or specular vertex, ending at the first diffuse one) with the
//! covariance tracer, and each vertex's 2σ footprint ellipse is projected into the image.
//! At the first hit that ellipse is the pixel filter itself (σ = ½ px); at later vertices it is
//! the indirect pixel filter, drawn where the receiving surface appears in the image.

use crate::covariance::ops::SurfaceFrame;
use crate::geometry::{Ray, spawn_ray};
use crate::integrator::footprint::{CovarianceTracer, Footprints};
use crate::material::MaterialKind;
use crate::scene::Scene;
use crate::texture::TexCtx;
use covray_bsdf::{BsdfSample, LobeFlags, WorldSample};
use covray_math::frame::{reflect, refract};
use covray_math::sym::Sym2;
use covray_math::{DVec3, Rgb, Vec2, Vec3A};

/// One vertex of a probe path.
#[derive(Clone, Copy, Debug)]
pub struct ProbeVertex {
    /// World position.
    pub p: Vec3A,
    /// The tangent frame the footprint is in.
    pub frame: SurfaceFrame,
    /// Primal footprint covariance in (t₁, t₂).
    pub fp: Sym2,
}

/// The footprints along the central path through raster point `raster`, for a render of
/// `spp` samples per pixel, up to `max_vertices` vertices.
pub fn probe(scene: &Scene, raster: Vec2, spp: u32, max_vertices: usize) -> Vec<ProbeVertex> {
    let mut ray: Ray = scene.camera.generate_ray(raster, Vec2::splat(0.5));
    let mut tracker = CovarianceTracer::start(&scene.camera, raster, ray.d, spp);
    let mut out = Vec::new();
    while out.len() < max_vertices {
        let Some(mut hit) = scene.intersect(&ray) else { break };
        let d = ray.d.normalize();
        let entering = d.dot(hit.ng) < 0.0;
        if !entering {
            hit.flip();
        }
        let Some(vf) = tracker.at_hit(d, &hit) else { break };
        out.push(ProbeVertex { p: hit.p, frame: vf.frame, fp: vf.fp });
        let mat = &scene.materials[hit.material as usize];
        let (bsdf, _) = mat.bsdf(&hit, &scene.textures, &TexCtx::point(hit.uv));
        let flags = bsdf.flags();
        if flags.is_diffuse() || hit.is_emitter() {
            break;
        }
        // The lobe's centre: refraction for transmissive models, else the mirror direction.
        let (wi, f, eta) = if flags.is_transmission() {
            let ior = match &mat.kind {
                MaterialKind::Dielectric { ior, .. } | MaterialKind::Principled { ior, .. } => *ior,
                _ => 1.0,
            };
            match refract(-d, hit.ns, if entering { ior } else { 1.0 / ior }) {
                Some((w, e)) => (
                    w,
                    if flags.is_glossy() {
                        LobeFlags::GLOSSY_TRANSMISSION
                    } else {
                        LobeFlags::SPECULAR_TRANSMISSION
                    },
                    e,
                ),
                None => (reflect(-d, hit.ns), LobeFlags::SPECULAR_REFLECTION, 1.0),
            }
        } else {
            let f =
                if flags.is_glossy() { LobeFlags::GLOSSY_REFLECTION } else { LobeFlags::SPECULAR_REFLECTION };
            (reflect(-d, hit.ns), f, 1.0)
        };
        let local = bsdf.frame.to_local(wi);
        let ws = WorldSample { local: BsdfSample { f: Rgb::ONE, wi: local, pdf: 1.0, flags: f, eta }, wi };
        tracker.scatter(&hit, &bsdf, d, &ws);
        ray = spawn_ray(hit.p, hit.p_err, hit.ng, wi);
    }
    out
}

/// Raster points of vertex `v`'s 2σ ellipse (`n` points around it).
pub fn ellipse_outline(scene: &Scene, v: &ProbeVertex, n: usize) -> Vec<Vec2> {
    let (l0, l1, phi) = v.fp.eigen();
    let (a, b) = (2.0 * l0.sqrt(), 2.0 * l1.sqrt());
    let e0 = v.frame.t1 * phi.cos() + v.frame.t2 * phi.sin();
    let e1 = v.frame.t2 * phi.cos() - v.frame.t1 * phi.sin();
    let p = DVec3::new(v.p.x as f64, v.p.y as f64, v.p.z as f64);
    (0..n)
        .filter_map(|k| {
            let t = std::f64::consts::TAU * k as f64 / n as f64;
            let q = p + e0 * (a * t.cos()) + e1 * (b * t.sin());
            scene.camera.raster_from_world(Vec3A::new(q.x as f32, q.y as f32, q.z as f32))
        })
        .collect()
}

/// Colours of the ellipses by vertex index: first hit, second, third and later.
const COLOURS: [[f32; 3]; 3] = [[1.0, 0.9, 0.1], [0.1, 1.0, 0.3], [1.0, 0.2, 0.9]];

/// Draws the footprint ellipses of probes on a `cols` × `rows` grid of pixels into an
/// interleaved RGB(A) image of `channels` floats per pixel (linear), and marks each probe
/// pixel. Returns the probes, for the log.
pub fn draw_footprints(
    scene: &Scene,
    img: &mut [f32],
    channels: usize,
    spp: u32,
    cols: u32,
    rows: u32,
) -> Vec<(Vec2, Vec<ProbeVertex>)> {
    let (w, h) = (scene.film.width, scene.film.height);
    let mut put = |x: f32, y: f32, c: [f32; 3]| {
        if x >= 0.0 && y >= 0.0 && (x as u32) < w && (y as u32) < h {
            let i = ((y as u32 * w + x as u32) as usize) * channels;
            img[i..i + 3].copy_from_slice(&c);
        }
    };
    let mut probes = Vec::new();
    for j in 0..rows {
        for i in 0..cols {
            let raster = Vec2::new(
                w as f32 * (i as f32 + 0.5) / cols as f32,
                h as f32 * (j as f32 + 0.5) / rows as f32,
            );
            let path = probe(scene, raster, spp, 4);
            for (k, v) in path.iter().enumerate() {
                let c = COLOURS[k.min(2)];
                // Enough points that neighbouring ones are about a pixel apart.
                let outline = ellipse_outline(scene, v, 64);
                let mut prev: Option<Vec2> = None;
                for q in outline.iter().chain(outline.first()) {
                    if let Some(p0) = prev {
                        let steps = (p0.distance(*q).ceil() as usize).clamp(1, 4096);
                        for s in 0..=steps {
                            let t = s as f32 / steps as f32;
                            let r = p0.lerp(*q, t);
                            put(r.x, r.y, c);
                        }
                    }
                    prev = Some(*q);
                }
            }
            for dx in -1..=1 {
                put(raster.x + dx as f32, raster.y, [1.0, 0.1, 0.1]);
                put(raster.x, raster.y + dx as f32, [1.0, 0.1, 0.1]);
            }
            probes.push((raster, path));
        }
    }
    probes
}
