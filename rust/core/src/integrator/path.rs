//! Unidirectional path tracing with next-event estimation and multiple importance sampling
//! (Veach 1997 §9; the shape of pbrt-v4 `PathIntegrator::Li`, §13.4).
//!
//! Depth counts path segments as Mitsuba does: `max_depth = 1` shows emitters only, 2 adds
//! direct lighting, and so on.
//!
//! One loop serves `pt` and `cpt`: the [`Footprints`] tracker type parameter decides where the
//! texture footprint at each vertex comes from (none, ray differentials, covariance tracing).

use super::Counters;
use super::dv;
use super::footprint::Footprints;
use super::kit::{emission_weight, russian_roulette, sample_direct};
use crate::covariance::ops::SurfaceFrame;
use crate::film::SampleValue;
use crate::geometry::{Ray, spawn_ray};
use crate::light::{Light, LightSample};
use crate::material::Material;
use crate::sampler::Sampler;
use crate::scene::Scene;
use crate::texture::TexCtx;
use covray_bsdf::Transport;
use covray_math::{DVec3, Rgb};

/// Radiance along camera ray `ray`, with the first-hit AOVs, texture footprints from `fpt`.
pub fn li<F: Footprints>(
    scene: &Scene,
    mut ray: Ray,
    fpt: &mut F,
    sampler: &mut Sampler,
    counters: &mut Counters,
) -> SampleValue {
    let max_depth = scene.integrator.max_depth;
    let rr_depth = scene.integrator.rr_depth;
    let mut out = SampleValue::default();
    let mut l = Rgb::ZERO;
    let mut beta = Rgb::ONE;
    let mut eta_scale = 1.0f32;
    let mut specular_bounce = true;
    let mut albedo_done = false;
    let mut prev_pdf = 0.0f32;
    let mut prev_p = ray.o;
    let mut depth = 1u32;
    let mut after_rough = false;
    let mut indirect_done = false;
    counters.camera_rays += 1;
    loop {
        // --- Find the next vertex; add what escaping rays see ---
        let Some(mut hit) = scene.intersect(&ray) else {
            let dir = ray.d.normalize();
            for &i in scene.escape_lights.iter() {
                let light = &scene.lights[i as usize];
                let le = light.le_escape(dir);
                let pdf_light = scene.light_sampler.pmf(i as usize) * light.pdf_li(prev_p, dir, prev_p);
                l += beta * le * emission_weight(specular_bounce, prev_pdf, pdf_light);
            }
            if !albedo_done {
                out.albedo = l;
            }
            break;
        };
        let wo = -ray.d.normalize();
        if depth == 1 {
            out.normal = hit.ns;
            out.depth = scene.camera.view_depth(hit.p);
            out.alpha = 1.0;
        }

        // --- The footprint at this vertex (before any lookup, emission included) ---
        let ctx = if F::ACTIVE {
            let first = depth == 1;
            let indirect = after_rough && !indirect_done;
            let vf = fpt.at_hit(ray.d, &hit);
            let (ctx, filtered) = scene.plan.lookup(vf.as_ref(), &hit, hit.material);
            out.fp.filtered += filtered as u32;
            if first || indirect {
                let rec = scene.plan.record(vf.as_ref(), &hit, hit.material, &ctx, filtered);
                if first {
                    out.fp.first = rec.ellipse;
                    out.fp.texels_first = rec.texels;
                } else {
                    indirect_done = true;
                    out.fp.indirect = rec.ellipse;
                    out.fp.texels_indirect = rec.texels.map(|t| t[0]);
                }
            }
            ctx
        } else {
            TexCtx::point(hit.uv)
        };

        // --- Emission at the hit, weighted against light sampling ---
        if hit.is_emitter() {
            let light = &scene.lights[hit.light as usize];
            let le = light.le_area(wo, &ctx, &scene.textures);
            if le.max_element() > 0.0 {
                let pdf_light =
                    scene.light_sampler.pmf(hit.light as usize) * light.pdf_li(prev_p, -wo, hit.p);
                l += beta * le * emission_weight(specular_bounce, prev_pdf, pdf_light);
            }
        }
        if depth >= max_depth {
            break;
        }

        // --- The BSDF, with back faces of opaque two-sided materials shaded as front faces ---
        let mat: &Material = &scene.materials[hit.material as usize];
        if !mat.is_transmissive() && wo.dot(hit.ng) < 0.0 {
            if !mat.two_sided {
                // A one-sided opaque surface seen from behind is black (the BSDF models
                // themselves mirror such directions, so the choice is made here).
                break;
            }
            hit.flip();
        }
        // Borrowed in place: moving the 272-byte BSDF out of the pair was a memcpy per vertex.
        let built = mat.bsdf(&hit, &scene.textures, &ctx);
        let bsdf = &built.0;
        let non_specular = bsdf.flags().is_non_specular();
        if !albedo_done && non_specular {
            out.albedo = built.1;
            albedo_done = true;
        }

        // --- Next-event estimation ---
        if non_specular {
            // A textured emitter's sampled point is a path vertex too: trackers that can
            // follow the connection's direction give its footprint there.
            let d_in = ray.d;
            let p = hit.p;
            let refilter = |light: &Light, ls: &LightSample| {
                let (tex, dpdu, dpdv, n) = light.emission_param()?;
                let tex = &scene.textures[tex as usize];
                if !scene.plan.filters_texture(tex) {
                    return None;
                }
                let frame = light_frame(dv(dpdu), dv(n))?;
                let fp = fpt.toward(bsdf, d_in, ls.wi, (ls.p_light - p).length() as f64, &frame)?;
                let ctx = scene.plan.emission_lookup(tex, ls.uv, &fp, &frame, dv(dpdu), dv(dpdv))?;
                Some(light.le_area(-ls.wi, &ctx, &scene.textures))
            };
            let refilter = (F::ACTIVE && scene.plan.filter).then_some(refilter);
            l += beta * sample_direct(scene, &hit, bsdf, wo, sampler, counters, refilter);
        }

        // --- Sample the BSDF for the next direction ---
        let uc = sampler.get_1d();
        let u = sampler.get_2d();
        let Some(ws) = bsdf.sample(wo, uc, u, Transport::Radiance) else {
            break;
        };
        let bs = ws.local;
        if F::ACTIVE {
            fpt.scatter(&hit, bsdf, ray.d, &ws);
            after_rough |= !bs.is_specular();
        }
        beta *= ws.weight();
        if !(beta.max_element() > 0.0) || !beta.is_finite() {
            break;
        }
        specular_bounce = bs.is_specular();
        prev_pdf = bs.pdf;
        prev_p = hit.p;
        if bs.is_transmission() {
            eta_scale *= bs.eta * bs.eta;
        }
        ray = spawn_ray(hit.p, hit.p_err, hit.ng, ws.wi);
        counters.extension_rays += 1;
        depth += 1;

        // --- Russian roulette ---
        if depth > rr_depth && !russian_roulette(&mut beta, eta_scale, sampler) {
            break;
        }
    }
    out.l = l;
    out
}

/// A frame on a flat emitter with normal `n` whose first tangent follows ∂p/∂u.
fn light_frame(dpdu: DVec3, n: DVec3) -> Option<SurfaceFrame> {
    let t1 = (dpdu - n * n.dot(dpdu)).try_normalize()?;
    Some(SurfaceFrame { t1, t2: n.cross(t1), n })
}
