//! Pieces shared by the integrators: next-event estimation with MIS, emission on hit, and
//! Russian roulette (Veach 1997, ch. 9; pbrt-v4 §13.4).

use super::Counters;
use crate::geometry::{SurfaceHit, spawn_ray, spawn_ray_to};
use crate::light::{Light, LightSample};
use crate::sampler::Sampler;
use crate::scene::Scene;
use covray_bsdf::{Bsdf, Transport};
use covray_math::sampling::power_heuristic;
use covray_math::{Rgb, Vec3A};

/// Direct illumination at `hit` from one light chosen by power, one light sample, weighted
/// against BSDF sampling by the power heuristic. `wo` is the unit direction to the previous
/// vertex. `refilter`, when given, may look a visible sample's emission up again over a
/// footprint (CPT's textured area lights; its None keeps the sampled value). Returns
/// f · Li · |cos| / pdf · w (without the path throughput).
#[inline]
pub fn sample_direct(
    scene: &Scene,
    hit: &SurfaceHit,
    bsdf: &Bsdf,
    wo: Vec3A,
    sampler: &mut Sampler,
    counters: &mut Counters,
    refilter: Option<impl FnOnce(&Light, &LightSample) -> Option<Rgb>>,
) -> Rgb {
    let u_light = sampler.get_1d();
    let u = sampler.get_2d();
    let Some((li_index, pmf)) = scene.light_sampler.sample(u_light) else {
        return Rgb::ZERO;
    };
    let light = &scene.lights[li_index];
    let Some(ls) = light.sample_li(hit.p, u, &scene.sphere, &scene.textures) else {
        return Rgb::ZERO;
    };
    // A texel of zero emission may still filter to a bright footprint: only samples that
    // cannot be looked up again skip when black.
    let refilter = refilter.filter(|_| light.emission_param().is_some());
    if !(ls.pdf > 0.0) || (ls.li.max_element() <= 0.0 && refilter.is_none()) {
        return Rgb::ZERO;
    }
    // The cosine is taken against the normal the BSDF was built with (a normal map tilts it
    // away from the interpolated `hit.ns`), as the BSDF-sampling weight takes it.
    let f = bsdf.eval(wo, ls.wi, Transport::Radiance) * ls.wi.dot(bsdf.frame.n).abs();
    if f.max_element() <= 0.0 {
        return Rgb::ZERO;
    }
    counters.shadow_rays += 1;
    let shadow = if ls.infinite {
        spawn_ray(hit.p, hit.p_err, hit.ng, ls.wi)
    } else {
        spawn_ray_to(hit.p, hit.p_err, hit.ng, ls.p_light)
    };
    if scene.occluded(&shadow) {
        return Rgb::ZERO;
    }
    let pdf_light = pmf * ls.pdf;
    let k = if ls.delta {
        f / pdf_light
    } else {
        let pdf_bsdf = bsdf.pdf(wo, ls.wi, Transport::Radiance);
        f * (power_heuristic(pdf_light, pdf_bsdf) / pdf_light)
    };
    // Looking the emission up again over the footprint pays only where the sample carries
    // weight: a point lookup is an unbiased estimate of the same footprint's mean, and a
    // sample of weight k carries k² of a unit-weight sample's texture variance.
    let refilter = refilter.filter(|_| k.max_element() >= REFILTER_MIN_WEIGHT);
    let li = refilter.and_then(|r| r(light, &ls)).unwrap_or(ls.li);
    k * li
}

/// The MIS-weighted throughput f |cos| w / p of a light sample (per unit emission) under which
/// next-event estimation keeps the sampled emission instead of filtering it again: glossy
/// lobes facing a large emitter draw most light samples where the BSDF or the MIS weight is
/// near zero (on TWO PLANES most of them).
const REFILTER_MIN_WEIGHT: f32 = 1.0 / 32.0;

/// MIS weight of emission found by BSDF sampling: the light-sampling strategy could have
/// produced the same point with density `pmf · pdf_li`.
#[inline]
pub fn emission_weight(specular_bounce: bool, pdf_bsdf: f32, pdf_light: f32) -> f32 {
    if specular_bounce { 1.0 } else { power_heuristic(pdf_bsdf, pdf_light) }
}

/// Russian roulette on the throughput (including the η² of refractions, so paths inside
/// glass are not killed for the radiance scaling they will undo on exit). Returns false when
/// the path ends; otherwise scales `beta` to stay unbiased.
#[inline]
pub fn russian_roulette(beta: &mut Rgb, eta_scale: f32, sampler: &mut Sampler) -> bool {
    let m = (*beta * eta_scale).max_element();
    if m < 1.0 {
        let q = (1.0 - m).max(0.05);
        if sampler.get_1d() < q {
            return false;
        }
        *beta /= 1.0 - q;
    }
    true
}
