//! What an integrator does for a given scene, decided once at scene build (DESIGN.md §6), and
//! the per-vertex decision of how to look textures up.

use super::dv;
use super::footprint::VertexFootprint;
use crate::covariance::ops::SurfaceFrame;
use crate::covariance::uv_covariance;
use crate::geometry::SurfaceHit;
use crate::light::Light;
use crate::material::{FloatSrc, Material, MaterialKind};
use crate::texture::{TexCtx, Texture, UvCovariance};
use covray_math::sym::Sym2;
use covray_math::{DVec3, Vec2};
use covray_scene::{IntegratorDesc, IntegratorKind};

/// Where texture footprints come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FootprintSource {
    /// Point lookups.
    None,
    /// Ray differentials (`pt`).
    RayDifferentials,
    /// Covariance tracing (`cpt`, and both subpaths of `cbdpt`).
    Covariance,
}

/// Artist roughness under which glass counts as focusing for `auto` (α < 0.09).
const FOCUSING_GLASS_ROUGHNESS: f32 = 0.3;
/// Artist roughness under which a mirror counts as focusing (α < 0.0025): rougher reflections
/// of a small light are found by next-event estimation at the reflector.
const FOCUSING_MIRROR_ROUGHNESS: f32 = 0.05;
/// Solid angle (sr) under which the area lights, seen from the focusing surfaces, count as
/// small: a lamp eye paths reach only by chance through a specular chain.
const SMALL_EMITTER_SR: f32 = 0.05;

/// True when `m` focuses light into caustics eye paths cannot sample: clear or slightly rough
/// glass, or a near-perfect mirror (also as the glass or metal part of a principled material).
pub fn focuses(m: &Material) -> bool {
    let below = |r: &FloatSrc, t: f32| matches!(r, FloatSrc::Const(v) if *v < t);
    match &m.kind {
        MaterialKind::Diffuse { .. } => false,
        MaterialKind::Dielectric { roughness, .. } => below(roughness, FOCUSING_GLASS_ROUGHNESS),
        MaterialKind::Conductor { roughness, .. } => below(roughness, FOCUSING_MIRROR_ROUGHNESS),
        MaterialKind::Principled { roughness, metallic, transmission, .. } => {
            (transmission.maybe_nonzero() && below(roughness, FOCUSING_GLASS_ROUGHNESS))
                || (metallic.maybe_nonzero() && below(roughness, FOCUSING_MIRROR_ROUGHNESS))
        }
    }
}

/// Why the light side samples some of the scene's paths better than eye paths can
/// (DESIGN.md §6): a small emitter and a surface that focuses it. Small emitters are point
/// and spot lights, sphere lights under 1% of the scene radius `radius`, and area lights
/// subtending under [`SMALL_EMITTER_SR`] in all from `focus`, the centre of the focusing
/// surfaces' bounds. `None` when eye paths with next-event estimation find every light.
pub fn light_side_paths(
    materials: &[Material],
    lights: &[Light],
    radius: f32,
    focus: Option<covray_math::Vec3A>,
) -> Option<String> {
    let focus = focus?;
    let points = lights
        .iter()
        .filter(|l| match l {
            Light::Point { .. } | Light::Spot { .. } => true,
            // Spheres count when small against the scene (their extent is what eye paths hit).
            Light::Sphere { radius: r, .. } => *r < 0.01 * radius,
            _ => false,
        })
        .count();
    // The area lights' solid angle from the focusing surfaces (each triangle's area · |cos| / d²).
    let (mut area, mut sr) = (0.0f32, 0.0f32);
    for l in lights {
        if let Light::Area { p, n, area: a, .. } = l {
            let c = (p[0] + p[1] + p[2]) / 3.0;
            let v = focus - c;
            let d2 = v.length_squared().max(1e-12);
            area += a;
            sr += a * n.dot(v).abs() / (d2 * d2.sqrt());
        }
    }
    let small_area = area > 0.0 && sr < SMALL_EMITTER_SR;
    let focusing: Vec<&str> = materials.iter().filter(|m| focuses(m)).map(|m| m.name.as_str()).collect();
    if (points == 0 && !small_area) || focusing.is_empty() {
        return None;
    }
    let names = focusing.iter().take(3).map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ");
    let more = if focusing.len() > 3 { format!(" and {} more", focusing.len() - 3) } else { String::new() };
    let what = match (points, small_area) {
        (0, _) => format!("small emitters ({area:.3} units², {sr:.3} sr from the focusing surfaces)"),
        (n, false) => format!("{n} point-like light(s)"),
        (n, true) => format!("{n} point-like light(s) and small emitters"),
    };
    Some(format!("{what} focused by {names}{more}"))
}

/// Texel density of one material's textures.
#[derive(Clone, Copy, Debug, Default)]
struct MaterialTexels {
    /// Texels per uv unit of the main texture (0 when untextured).
    main: [f32; 2],
    /// The largest texel density over the material's textures whose lookups use the
    /// footprint (0 when none does).
    max: [f32; 2],
    /// One of those textures has edges at every scale (the procedural checker): any footprint
    /// is filtered, not only one wider than a texel.
    edges: bool,
    /// The material's pattern graph reads world positions: lookups carry the footprint's
    /// tangent-plane covariance in world space too.
    position: bool,
}

/// The resolved integrator.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The integrator that runs (`auto` resolved).
    pub kind: IntegratorKind,
    /// Where footprints come from.
    pub source: FootprintSource,
    /// Whether lookups use the footprint (else point lookups, footprints only reported).
    pub filter: bool,
    /// Why, in words, for the log and the statistics.
    pub reason: String,
    /// Materials that read a texture whose lookups use the footprint.
    pub filterable_materials: usize,
    texels: Vec<MaterialTexels>,
}

/// What a vertex's lookup decision was, for the footprint passes.
#[derive(Clone, Copy, Debug, Default)]
pub struct LookupRecord {
    /// (major σ, minor σ, cos 2θ, sin 2θ) of the spatial footprint, θ the major axis' angle.
    pub ellipse: Option<[f32; 4]>,
    /// (log₂ 2σ_minor in main-texture texels, major/minor).
    pub texels: Option<[f32; 2]>,
    /// The lookup was prefiltered (its footprint covers more than a texel, or it reads a
    /// checker, which is filtered under any footprint).
    pub filtered: bool,
}

/// Anisotropy reported for a footprint of zero width.
const ANISO_MAX: f64 = 1e4;
/// log₂ texel footprint reported for a footprint of zero width.
const LOD_MIN: f64 = -16.0;

impl Plan {
    /// Resolves `desc` against the scene's materials and textures; `caustics` is
    /// [`light_side_paths`] of the scene (what makes `auto` pick a bidirectional integrator).
    pub fn new(
        desc: &IntegratorDesc,
        materials: &[Material],
        textures: &[Texture],
        caustics: Option<&str>,
    ) -> Plan {
        let texels: Vec<MaterialTexels> = materials
            .iter()
            .map(|m| {
                let ts = m.textures();
                let mut t = MaterialTexels::default();
                for (k, &i) in ts.iter().enumerate() {
                    let tex = &textures[i as usize];
                    let d = tex.texels_per_uv();
                    if k == 0 {
                        t.main = d;
                    }
                    if tex.uses_footprint() {
                        t.max = [t.max[0].max(d[0]), t.max[1].max(d[1])];
                        t.edges |= !tex.smooth_below_texel();
                    }
                }
                // A pattern graph band-limits its procedurals to any footprint (docs/pattern_graph.md):
                // filterable, and filtered at every size, as the checker is.
                if let Some(p) = m.program.as_ref().filter(|p| p.reads_footprint) {
                    t.max = [t.max[0].max(1.0), t.max[1].max(1.0)];
                    t.edges = true;
                    t.position = p.reads_position;
                }
                t
            })
            .collect();
        // Filterable: the material reads a texture whose lookups use the footprint.
        let n_filterable = texels.iter().filter(|t| t.max != [0.0, 0.0]).count();
        let any = n_filterable > 0;
        let (kind, source, reason) = match desc.kind {
            IntegratorKind::Pt if any && desc.filter_textures => (
                IntegratorKind::Pt,
                FootprintSource::RayDifferentials,
                format!("pt with ray differentials ({n_filterable} textured materials)"),
            ),
            IntegratorKind::Pt => (
                IntegratorKind::Pt,
                FootprintSource::None,
                if any { "pt, texture filtering off".into() } else { "pt, nothing to filter".into() },
            ),
            IntegratorKind::Cpt if any => (
                IntegratorKind::Cpt,
                FootprintSource::Covariance,
                format!("cpt: covariance footprints for {n_filterable} textured materials"),
            ),
            IntegratorKind::Cpt => (
                IntegratorKind::Cpt,
                FootprintSource::None,
                "cpt without covariance work: no material reads a texture (costs what pt costs)".into(),
            ),
            IntegratorKind::Bdpt => (
                IntegratorKind::Bdpt,
                FootprintSource::None,
                if any {
                    format!("bdpt with point lookups ({n_filterable} textured materials are not prefiltered)")
                } else {
                    "bdpt, nothing to filter".into()
                },
            ),
            IntegratorKind::Cbdpt if any => (
                IntegratorKind::Cbdpt,
                FootprintSource::Covariance,
                format!(
                    "cbdpt: covariance on both subpaths, merged at connections, for {n_filterable} textured materials"
                ),
            ),
            IntegratorKind::Cbdpt => (
                IntegratorKind::Bdpt,
                FootprintSource::None,
                "cbdpt ran as bdpt: no material reads a texture, so there is no covariance work to do".into(),
            ),
            IntegratorKind::Auto if caustics.is_some() && any => (
                IntegratorKind::Cbdpt,
                FootprintSource::Covariance,
                format!(
                    "auto chose cbdpt: {} (light paths only the light side samples well); {n_filterable} textured materials to prefilter",
                    caustics.unwrap_or_default()
                ),
            ),
            IntegratorKind::Auto if caustics.is_some() => (
                IntegratorKind::Bdpt,
                FootprintSource::None,
                format!(
                    "auto chose bdpt: {} (light paths only the light side samples well); nothing to prefilter",
                    caustics.unwrap_or_default()
                ),
            ),
            IntegratorKind::Auto if any => (
                IntegratorKind::Cpt,
                FootprintSource::Covariance,
                format!("auto chose cpt: {n_filterable} textured materials to prefilter"),
            ),
            IntegratorKind::Auto => (
                IntegratorKind::Pt,
                FootprintSource::None,
                "auto chose pt: no material reads a texture".into(),
            ),
        };
        let filter = desc.filter_textures && source != FootprintSource::None;
        Plan { kind, source, filter, reason, filterable_materials: n_filterable, texels }
    }

    /// True when lookups of `material` can use a footprint (filtering on, and the material
    /// reads a footprint-aware texture).
    #[inline]
    pub fn filters(&self, material: u32) -> bool {
        self.filter && self.texels.get(material as usize).is_some_and(|t| t.max != [0.0, 0.0])
    }

    /// The lookup context at `hit` for footprint `vf` (none: a point lookup), and whether the
    /// lookup was prefiltered. A footprint narrower than a texel of the material's densest
    /// footprint-reading texture gives a point lookup (DESIGN.md §6), unless that texture has
    /// edges at every scale: a checker's edge aliases under any footprint, and its closed-form
    /// filter costs about what a point lookup does.
    #[inline]
    pub fn lookup(&self, vf: Option<&VertexFootprint>, hit: &SurfaceHit, material: u32) -> (TexCtx, bool) {
        let point = TexCtx::point(hit.uv);
        let Some(vf) = vf else {
            return (point, false);
        };
        if !self.filter {
            return (point, false);
        }
        let t = self.texels.get(material as usize).copied().unwrap_or_default();
        if t.max == [0.0, 0.0] {
            return (point, false);
        }
        let uv = uv_covariance(&vf.fp, &vf.frame, dv(hit.dpdu), dv(hit.dpdv));
        // Densest texture: filter once the footprint's 2σ major axis covers a texel.
        if !t.edges && !(4.0 * in_texels(&uv, t.max).max_eigen() >= 1.0) {
            return (point, false);
        }
        let mut ctx = TexCtx::with_covariance(hit.uv, UvCovariance::from_sym2(&uv));
        if t.position {
            ctx.p_cov = world_covariance(&vf.fp, &vf.frame);
        }
        (ctx, true)
    }

    /// Whether lookups of `tex` read footprints in this render (filtering on, and a texture
    /// whose filter uses them): callers skip computing footprints nothing will read.
    #[inline]
    pub fn filters_texture(&self, tex: &Texture) -> bool {
        self.filter && tex.uses_footprint()
    }

    /// The lookup context for a textured area light's emission at `uv`, read by a next-event
    /// sample whose footprint on the light is `fp` (in `frame`; the triangle's ∂p/∂u, ∂p/∂v):
    /// the light's point is a vertex of the path like any other, and CPT prefilters what is
    /// read there (Belcour et al. 2017 §4). None (a point lookup) when filtering is off, the
    /// texture ignores footprints, or the footprint is narrower than a texel.
    pub fn emission_lookup(
        &self,
        tex: &Texture,
        uv: Vec2,
        fp: &Sym2,
        frame: &SurfaceFrame,
        dpdu: DVec3,
        dpdv: DVec3,
    ) -> Option<TexCtx> {
        if !self.filters_texture(tex) {
            return None;
        }
        let c = uv_covariance(fp, frame, dpdu, dpdv);
        if tex.smooth_below_texel() && !(4.0 * in_texels(&c, tex.texels_per_uv()).max_eigen() >= 1.0) {
            return None;
        }
        Some(TexCtx::with_covariance(uv, UvCovariance::from_sym2(&c)))
    }

    /// What the footprint passes record at a vertex: the ellipse, and its size in texels of
    /// the material's main texture (computed only at the vertices the passes report). `ctx`
    /// is the vertex's lookup from [`Plan::lookup`]: a filtered one carries the uv footprint
    /// already.
    pub fn record(
        &self,
        vf: Option<&VertexFootprint>,
        hit: &SurfaceHit,
        material: u32,
        ctx: &TexCtx,
        filtered: bool,
    ) -> LookupRecord {
        let Some(vf) = vf else {
            return LookupRecord::default();
        };
        let (l0, l1, c2, s2) = vf.fp.eigen_doubled_angle();
        let mut rec = LookupRecord {
            ellipse: Some([l0.sqrt() as f32, l1.sqrt() as f32, c2 as f32, s2 as f32]),
            texels: None,
            filtered,
        };
        let t = self.texels.get(material as usize).copied().unwrap_or_default();
        if t.main != [0.0, 0.0] {
            let uv = if filtered {
                ctx.cov.to_sym2()
            } else {
                uv_covariance(&vf.fp, &vf.frame, dv(hit.dpdu), dv(hit.dpdv))
            };
            let (m0, m1) = in_texels(&uv, t.main).eigenvalues();
            let lod = (2.0 * m1.sqrt()).log2().max(LOD_MIN);
            let aniso = if m1 > 0.0 { (m0 / m1).sqrt().min(ANISO_MAX) } else { ANISO_MAX };
            rec.texels = Some([lod as f32, aniso as f32]);
        }
        rec
    }
}

/// The tangent-plane covariance `fp` (in the frame's t₁, t₂) as a world-space 3×3 covariance
/// F Σ Fᵀ with F = [t₁ t₂]: xx, xy, xz, yy, yz, zz (zero if not finite).
fn world_covariance(fp: &Sym2, frame: &SurfaceFrame) -> [f32; 6] {
    let (t1, t2) = (frame.t1, frame.t2);
    let e = |i: usize, j: usize| {
        fp.a * t1[i] * t1[j] + fp.b * (t1[i] * t2[j] + t2[i] * t1[j]) + fp.c * t2[i] * t2[j]
    };
    let c = [e(0, 0), e(0, 1), e(0, 2), e(1, 1), e(1, 2), e(2, 2)];
    if c.iter().all(|x| x.is_finite()) { c.map(|x| x as f32) } else { [0.0; 6] }
}

/// A uv covariance measured in texels of a texture with `d` texels per uv unit.
#[inline]
fn in_texels(uv: &Sym2, d: [f32; 2]) -> Sym2 {
    let (a, b) = (d[0] as f64, d[1] as f64);
    Sym2 { a: uv.a * a * a, b: uv.b * a * b, c: uv.c * b * b }
}
