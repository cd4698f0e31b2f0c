//! `Scene::build`: every precomputation, once, from a validated description.

use super::{InstanceInfo, Scene, SceneStats, SharedMesh, convert, displace};
use crate::accel::{Accel, AccelInstance, Blas};
use crate::camera::{Camera, PixelFilter, mat4_from_row_major};
use crate::light::{EnvMap, Light, LightSampler, SceneSphere, SpotCone};
use crate::shape::TriangleMesh;
use crate::shape::mesh::MAX_ATTRIBUTES;
use crate::texture::Texture;
use covray_math::frame::Frame;
use covray_math::{Mat4, PI, Rgb, Vec2, Vec3A, Vec4};
use covray_scene::{IntegratorKind, LightDesc, MeshDesc, Report, SceneDesc, WorldDesc, validate};
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::Arc;
use std::time::Instant;

/// Why a scene could not be built.
#[derive(Debug)]
pub enum BuildError {
    /// Validation found errors; the report lists every one with its location.
    Invalid(Report),
}

impl std::fmt::Display for BuildError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BuildError::Invalid(r) => {
                let n = r.errors().count();
                writeln!(f, "the scene has {n} error(s):")?;
                for e in r.errors() {
                    writeln!(f, "  {e}")?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for BuildError {}

/// The mesh attributes the materials' `attribute` nodes read, in slot order (at most
/// [`MAX_ATTRIBUTES`]; a warning names the ones beyond, which read 0).
fn attribute_slots(desc: &SceneDesc, warnings: &mut Vec<String>) -> Vec<String> {
    let mut names: Vec<String> = desc
        .materials
        .iter()
        .flat_map(|m| m.nodes.iter())
        .filter(|n| n.kind == "attribute")
        .map(|n| n.text("name").to_string())
        .collect();
    names.sort();
    names.dedup();
    if names.len() > MAX_ATTRIBUTES {
        let beyond = names.split_off(MAX_ATTRIBUTES);
        warnings.push(format!(
            "a scene's pattern graphs read at most {MAX_ATTRIBUTES} mesh attributes: {beyond:?} read 0"
        ));
    }
    names
}

/// Object-space mesh with degenerate triangles dropped; returns it and the number dropped.
/// `attrs` names the attribute slots to carry (absent ones stay empty and read 0).
fn mesh_from_desc(m: &MeshDesc, attrs: &[String]) -> (TriangleMesh, usize) {
    let v3 = |a: &[f32]| a.chunks_exact(3).map(|c| Vec3A::new(c[0], c[1], c[2])).collect::<Vec<_>>();
    let p = v3(&m.positions);
    let n = m.normals.as_ref().map(|n| {
        v3(n).into_iter().map(|v| if v.is_finite() { v.normalize_or_zero() } else { Vec3A::ZERO }).collect()
    });
    let uv = m.uvs.as_ref().map(|uv| {
        uv.chunks_exact(2)
            .map(|c| if c[0].is_finite() && c[1].is_finite() { Vec2::new(c[0], c[1]) } else { Vec2::ZERO })
            .collect()
    });
    let tangent = m.tangents.as_ref().map(|t| {
        t.chunks_exact(4)
            .map(|c| {
                let v = Vec4::new(c[0], c[1], c[2], c[3]);
                if v.is_finite() { v } else { Vec4::ZERO }
            })
            .collect()
    });
    let mut tris = Vec::with_capacity(m.triangle_count());
    let mut tri_slot = Vec::with_capacity(m.triangle_count());
    let mut dropped = 0;
    for (k, t) in m.indices.chunks_exact(3).enumerate() {
        if covray_scene::is_degenerate(m, t) {
            dropped += 1;
            continue;
        }
        tris.push([t[0], t[1], t[2]]);
        tri_slot.push(m.face_materials.as_ref().map_or(0, |f| f[k]));
    }
    let attrs = attrs
        .iter()
        .map(|name| {
            m.attributes
                .get(name)
                .map_or_else(Vec::new, |v| v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
        })
        .collect();
    (TriangleMesh { p, n, uv, tangent, tris, tri_slot, attrs }, dropped)
}

/// Appends `src` transformed by `m` to the world mesh.
fn flatten_into(world: &mut TriangleMesh, src: &TriangleMesh, m: &Mat4) {
    let base = world.p.len() as u32;
    let nm = m.inverse().transpose();
    let count = world.p.len();
    world.p.extend(src.p.iter().map(|&p| m.transform_point3a(p)));
    // Attributes are all-or-nothing on the world mesh: fill gaps with neutral values.
    let fill_n = |w: &mut Option<Vec<Vec3A>>, s: &Option<Vec<Vec3A>>| {
        if s.is_some() || w.is_some() {
            let w = w.get_or_insert_with(|| vec![Vec3A::ZERO; count]);
            match s {
                Some(s) => w.extend(s.iter().map(|&n| nm.transform_vector3a(n).normalize_or_zero())),
                None => w.extend(std::iter::repeat_n(Vec3A::ZERO, src.p.len())),
            }
        }
    };
    fill_n(&mut world.n, &src.n);
    if src.uv.is_some() || world.uv.is_some() {
        let w = world.uv.get_or_insert_with(|| vec![Vec2::ZERO; count]);
        match &src.uv {
            Some(s) => w.extend_from_slice(s),
            None => w.extend(std::iter::repeat_n(Vec2::ZERO, src.p.len())),
        }
    }
    if src.tangent.is_some() || world.tangent.is_some() {
        let w = world.tangent.get_or_insert_with(|| vec![Vec4::ZERO; count]);
        match &src.tangent {
            Some(s) => w.extend(s.iter().map(|t| {
                let v = m.transform_vector3a(Vec3A::new(t.x, t.y, t.z)).normalize_or_zero();
                Vec4::new(v.x, v.y, v.z, t.w)
            })),
            None => w.extend(std::iter::repeat_n(Vec4::ZERO, src.p.len())),
        }
    }
    // Attribute slots: the world mesh has one list per slot once any mesh has it.
    if world.attrs.len() < src.attrs.len() {
        world.attrs.resize(src.attrs.len(), Vec::new());
    }
    for (k, w) in world.attrs.iter_mut().enumerate() {
        let s = src.attrs.get(k).filter(|s| !s.is_empty());
        if s.is_some() || !w.is_empty() {
            w.resize(count, [0.0; 3]);
            match s {
                Some(s) => w.extend_from_slice(s),
                None => w.extend(std::iter::repeat_n([0.0; 3], src.p.len())),
            }
        }
    }
    world.tris.extend(src.tris.iter().map(|t| [t[0] + base, t[1] + base, t[2] + base]));
    world.tri_slot.extend_from_slice(&src.tri_slot);
}

fn infinite_light(desc: &SceneDesc, textures: &[Texture], tex_index: &HashMap<String, u32>) -> Option<Light> {
    match &desc.world {
        WorldDesc::None => None,
        WorldDesc::Constant { radiance } => {
            let r = Rgb::from(*radiance);
            (r.max_element() > 0.0).then_some(Light::Constant { radiance: r })
        }
        WorldDesc::Environment { texture, strength, rotation_deg } => {
            let Texture::Image(img) = &textures[tex_index[texture] as usize] else {
                return None;
            };
            Some(Light::Env(Box::new(EnvMap::new(img.image.clone(), *strength, *rotation_deg))))
        }
    }
}

/// Bidirectional integrators emit light paths from a fixed emitter, which a Soft Falloff disk
/// (it faces whichever point it lights) is not: they render such lights as their spheres.
fn soft_lights_as_spheres(lights: &mut [Light], warnings: &mut Vec<String>) {
    let mut n = 0;
    for l in lights.iter_mut() {
        if let Light::Sphere { soft, .. } = l
            && *soft
        {
            *soft = false;
            n += 1;
        }
    }
    if n > 0 {
        warnings.push(format!(
            "{n} light(s) with Soft Falloff are rendered as spheres by the bidirectional integrator \
             (irradiance I/d², not I/(d² + r²), near the light)"
        ));
    }
}

fn point_lights(desc: &SceneDesc) -> Vec<Light> {
    desc.lights
        .iter()
        .map(|l| match l {
            LightDesc::Point { position, intensity, radius, soft_falloff } if *radius > 0.0 => {
                Light::Sphere {
                    center: Vec3A::from(*position),
                    radius: *radius,
                    radiance: Rgb::from(*intensity) / (PI * radius * radius),
                    cone: None,
                    soft: *soft_falloff,
                }
            }
            LightDesc::Point { position, intensity, .. } => {
                Light::Point { p: Vec3A::from(*position), intensity: Rgb::from(*intensity) }
            }
            LightDesc::Spot {
                position,
                direction,
                intensity,
                cone_angle_deg,
                cone_delta_deg,
                radius,
                soft_falloff,
            } => {
                let half = (cone_angle_deg * 0.5).to_radians();
                let start = (half - cone_delta_deg.to_radians()).max(0.0);
                let frame = Frame::from_z(Vec3A::from(*direction).normalize());
                if *radius > 0.0 {
                    Light::Sphere {
                        center: Vec3A::from(*position),
                        radius: *radius,
                        radiance: Rgb::from(*intensity) / (PI * radius * radius),
                        cone: Some(SpotCone { frame, cos_start: start.cos(), cos_end: half.cos() }),
                        soft: *soft_falloff,
                    }
                } else {
                    Light::Spot {
                        p: Vec3A::from(*position),
                        frame,
                        intensity: Rgb::from(*intensity),
                        cos_start: start.cos(),
                        cos_end: half.cos(),
                    }
                }
            }
            LightDesc::Distant { direction, irradiance, angle_deg } if *angle_deg > 0.0 => Light::sun(
                -Vec3A::from(*direction).normalize(),
                angle_deg.to_radians(),
                Rgb::from(*irradiance),
            ),
            LightDesc::Distant { direction, irradiance, .. } => Light::Distant {
                to_light: -Vec3A::from(*direction).normalize(),
                irradiance: Rgb::from(*irradiance),
            },
        })
        .collect()
}

impl Scene {
    /// Validates and builds. Warnings (dropped triangles, unreadable textures, …) are kept in
    /// `Scene::warnings`; errors abort with every finding listed.
    pub fn build(desc: &SceneDesc) -> Result<Scene, BuildError> {
        let t0 = Instant::now();
        let report = validate(desc);
        if report.has_errors() {
            return Err(BuildError::Invalid(report));
        }
        let mut warnings: Vec<String> = report.warnings().map(|w| w.to_string()).collect();
        let (mut textures, tex_index, tex_warn, tex_cached) = convert::textures(desc);
        warnings.extend(tex_warn);
        let (nmap_index, nmap_warn) = convert::normal_maps(desc, &mut textures);
        warnings.extend(nmap_warn);
        let attr_slots = attribute_slots(desc, &mut warnings);
        let mut materials = Vec::with_capacity(desc.materials.len());
        for m in &desc.materials {
            let (m, w) = convert::material(m, &tex_index, &nmap_index, &attr_slots);
            materials.push(m);
            warnings.extend(w);
        }
        let mat_index: HashMap<&str, u32> =
            desc.materials.iter().enumerate().map(|(i, m)| (m.name.as_str(), i as u32)).collect();
        let mesh_index: HashMap<&str, usize> =
            desc.meshes.iter().enumerate().map(|(i, m)| (m.name.as_str(), i)).collect();

        // A mesh stays shared (one object-space BLAS) when placed more than once without any
        // emissive material; everything else is flattened into world space.
        let inst_mats: Vec<Vec<u32>> = desc
            .instances
            .iter()
            .map(|i| i.materials.iter().map(|m| mat_index[m.as_str()]).collect())
            .collect();
        let mut uses = vec![0usize; desc.meshes.len()];
        for i in &desc.instances {
            uses[mesh_index[i.mesh.as_str()]] += 1;
        }
        let emissive: Vec<bool> = (0..desc.instances.len())
            .map(|k| inst_mats[k].iter().any(|&m| materials[m as usize].emission.is_some()))
            .collect();
        let is_shared = |k: usize| uses[mesh_index[desc.instances[k].mesh.as_str()]] > 1 && !emissive[k];
        // Normal-mapped meshes without tangents get MikkTSpace-style ones (shape::tangents).
        let mut wants_tangents = vec![false; desc.meshes.len()];
        for (k, i) in desc.instances.iter().enumerate() {
            let reads_tangents = |m: &crate::material::Material| {
                m.normal_map.is_some() || m.program.as_ref().is_some_and(|p| p.reads_tangents)
            };
            if inst_mats[k].iter().any(|&m| reads_tangents(&materials[m as usize])) {
                wants_tangents[mesh_index[i.mesh.as_str()]] = true;
            }
        }
        // Displacement: the height maps of the materials that have one, and per mesh the
        // materials of the first instance that places it with a displaced material.
        let t_disp = Instant::now();
        let mut heights: HashMap<u32, displace::HeightMap> = HashMap::new();
        for (mi, md) in desc.materials.iter().enumerate() {
            let Some(d) = &md.displacement else { continue };
            let Some(t) = desc.textures.iter().find(|t| t.name() == d.texture) else { continue };
            match convert::load_raw(t) {
                Ok((image, bad)) => {
                    if bad > 0 {
                        warnings.push(format!(
                            "/materials/{mi}/displacement: height map `{}` (material `{}`) has {bad} NaN/Inf \
                             texel value(s); they read as the midlevel",
                            d.texture, md.name
                        ));
                    }
                    let (wrap, uv_scale, uv_offset) = match t {
                        covray_scene::TextureDesc::Image { wrap, uv_scale, uv_offset, .. } => {
                            (*wrap, Vec2::from(*uv_scale), Vec2::from(*uv_offset))
                        }
                        covray_scene::TextureDesc::Checker { .. } | covray_scene::TextureDesc::Udim { .. } => {
                            continue;
                        }
                    };
                    heights.insert(
                        mi as u32,
                        displace::HeightMap { image, wrap, uv_scale, uv_offset, midlevel: d.midlevel, scale: d.scale },
                    );
                }
                Err(e) => warnings.push(format!(
                    "/materials/{mi}/displacement: height map `{}` (material `{}`): {e}; the surface is not displaced",
                    d.texture, md.name
                )),
            }
        }
        let mut disp_plan: Vec<Option<(usize, u64)>> = vec![None; desc.meshes.len()];
        for (k, i) in desc.instances.iter().enumerate() {
            let mi = mesh_index[i.mesh.as_str()];
            let budget = inst_mats[k]
                .iter()
                .filter(|&&m| heights.contains_key(&m))
                .filter_map(|&m| desc.materials[m as usize].displacement.as_ref())
                .map(|d| d.max_triangles.unwrap_or(covray_scene::DEFAULT_DISPLACEMENT_TRIANGLES))
                .min();
            match (budget, disp_plan[mi]) {
                (Some(b), None) => disp_plan[mi] = Some((k, b)),
                (_, Some((first, _))) if inst_mats[first] != inst_mats[k] => warnings.push(format!(
                    "/instances/{k}: mesh `{}` is displaced with the materials of /instances/{first}; \
                     this instance's materials are not used for its displacement",
                    i.mesh
                )),
                _ => {}
            }
        }
        let meshes: Vec<(TriangleMesh, usize, Option<displace::DiceReport>)> = desc
            .meshes
            .par_iter()
            .zip(&wants_tangents)
            .zip(&disp_plan)
            .map(|((m, &wants), plan)| {
                let (mut mesh, dropped) = mesh_from_desc(m, &attr_slots);
                let mut report = None;
                if let Some((k, budget)) = plan {
                    let maps: Vec<Option<&displace::HeightMap>> =
                        inst_mats[*k].iter().map(|mat| heights.get(mat)).collect();
                    let (diced, r) = displace::displace(&mesh, &maps, *budget);
                    mesh = diced;
                    report = Some(r);
                }
                if wants && mesh.tangent.is_none() {
                    crate::shape::tangents::generate_tangents(&mut mesh);
                }
                (mesh, dropped, report)
            })
            .collect();
        let mut stats = SceneStats {
            dropped_triangles: meshes.iter().map(|m| m.1).sum(),
            textures_loaded: textures.len(),
            textures_cached: tex_cached,
            ..SceneStats::default()
        };
        for (mi, (mesh, _, report)) in meshes.iter().enumerate() {
            let Some(r) = report else { continue };
            let name = &desc.meshes[mi].name;
            stats.displaced_meshes += 1;
            stats.displaced_triangles += r.triangles;
            stats.displacement_bytes += mesh.p.len() * (16 + 16 + 8 + 16) + mesh.tris.len() * 16;
            if r.folded > 0 {
                warnings.push(format!(
                    "mesh `{name}`: displacement folds {} of {} diced triangle(s) over (their normal turns \
                     against the surface's): the displaced surface may self-intersect; lower the scale",
                    r.folded, r.triangles
                ));
            }
            // Sub-dicing detail becomes lobe width, for each displaced material of the mesh.
            let (k, _) = disp_plan[mi].expect("reported meshes were planned");
            if r.cell_texels <= 1.0 {
                continue;
            }
            for &m in &inst_mats[k] {
                let Some(h) = heights.get(&m) else { continue };
                if materials[m as usize].sub_dicing.is_some() {
                    continue;
                }
                let pyramid = displace::slope_pyramid(h, r.dpduv);
                stats.displacement_bytes += pyramid.bytes();
                let res = Vec2::new(h.image.width as f32, h.image.height as f32) * h.uv_scale.abs();
                let wu = (r.cell_texels / res.x) as f64;
                let wv = (r.cell_texels / res.y) as f64;
                materials[m as usize].sub_dicing = Some(crate::material::SubDicingSrc {
                    tex: textures.len() as u32,
                    cell: crate::texture::UvCovariance { uu: wu * wu / 12.0, uv: 0.0, vv: wv * wv / 12.0 },
                });
                textures.push(Texture::NormalMap(pyramid));
            }
        }
        stats.displacement_seconds =
            if stats.displaced_meshes > 0 { t_disp.elapsed().as_secs_f64() } else { 0.0 };
        stats.normal_map_bytes =
            textures.iter().map(|t| if let Texture::NormalMap(m) = t { m.bytes() } else { 0 }).sum::<usize>();

        let mut world = TriangleMesh::default();
        let mut world_tri_material = Vec::new();
        let mut shared_of_mesh: HashMap<usize, u32> = HashMap::new();
        let mut shared_meshes = Vec::new();
        let mut instances = Vec::new();
        let mut accel_instances = Vec::new();
        // The bounds of the surfaces that can focus light (for `auto`, integrator/plan.rs).
        let focusing: Vec<bool> = materials.iter().map(crate::integrator::plan::focuses).collect();
        let mut focus_bounds: Option<(Vec3A, Vec3A)> = None;
        for (k, inst) in desc.instances.iter().enumerate() {
            let mi = mesh_index[inst.mesh.as_str()];
            let m = mat4_from_row_major(&inst.world_from_object);
            let mesh = &meshes[mi].0;
            if inst_mats[k].iter().any(|&i| focusing[i as usize]) {
                for q in &mesh.p {
                    let w = m.transform_point3a(*q);
                    focus_bounds = Some(match focus_bounds {
                        Some((lo, hi)) => (lo.min(w), hi.max(w)),
                        None => (w, w),
                    });
                }
            }
            stats.placed_triangles += mesh.tris.len();
            if is_shared(k) {
                let blas = *shared_of_mesh.entry(mi).or_insert_with(|| {
                    shared_meshes.push(SharedMesh { mesh: mesh.clone() });
                    stats.unique_triangles += mesh.tris.len();
                    (shared_meshes.len() - 1) as u32
                });
                instances.push(InstanceInfo {
                    world_from_object: m,
                    normal_matrix: m.inverse().transpose(),
                    materials: inst_mats[k].clone(),
                });
                accel_instances.push(AccelInstance {
                    blas,
                    world_from_object: m,
                    object_from_world: m.inverse(),
                });
            } else {
                flatten_into(&mut world, mesh, &m);
                world_tri_material.extend(mesh.tri_slot.iter().map(|&s| inst_mats[k][s as usize]));
                stats.unique_triangles += mesh.tris.len();
            }
        }
        stats.shared_instances = instances.len();

        // Area lights: one per emissive world triangle.
        let mut lights = Vec::new();
        let mut world_tri_light = vec![u32::MAX; world.tris.len()];
        for (t, tri) in world.tris.iter().enumerate() {
            let mat = &materials[world_tri_material[t] as usize];
            let Some(emission) = &mat.emission else { continue };
            let p = tri.map(|i| world.p[i as usize]);
            let uv = match &world.uv {
                Some(uv) => tri.map(|i| uv[i as usize]),
                None => [Vec2::ZERO, Vec2::X, Vec2::Y],
            };
            let c = (p[1] - p[0]).cross(p[2] - p[0]);
            world_tri_light[t] = lights.len() as u32;
            lights.push(Light::Area {
                p,
                uv,
                n: c.normalize(),
                area: 0.5 * c.length(),
                emission: emission.clone(),
                two_sided: mat.emission_two_sided,
            });
        }
        stats.area_lights = lights.len();
        lights.extend(point_lights(desc));
        // Suns with an angle are seen by escaping rays, as the world is.
        let mut escape_lights: Vec<u32> =
            (0..lights.len()).filter(|&i| lights[i].is_escape()).map(|i| i as u32).collect();
        if let Some(l) = infinite_light(desc, &textures, &tex_index) {
            escape_lights.push(lights.len() as u32);
            lights.push(l);
        }

        let blases: Vec<Blas> = shared_meshes.par_iter().map(|s| Blas::build(&s.mesh)).collect();
        let accel = Accel::build(&world, blases, accel_instances);
        let (lo, hi) = accel.bounds();
        let center = 0.5 * (lo + hi);
        let sphere = SceneSphere { center, radius: (0.5 * (hi - lo).length()).max(1e-3) };
        let light_sampler = LightSampler::new(&lights, &sphere, &textures);
        if lights.is_empty() {
            warnings.push("the scene has no lights: it renders black".into());
        }
        // `auto` goes bidirectional only where light tracing can reach the camera.
        let caustics = if desc.camera.projection == covray_scene::Projection::Orthographic {
            None
        } else {
            let focus = focus_bounds.map(|(lo, hi)| 0.5 * (lo + hi));
            crate::integrator::plan::light_side_paths(&materials, &lights, sphere.radius, focus)
        };
        let plan = crate::integrator::Plan::new(&desc.integrator, &materials, &textures, caustics.as_deref());
        if matches!(plan.kind, IntegratorKind::Bdpt | IntegratorKind::Cbdpt) {
            soft_lights_as_spheres(&mut lights, &mut warnings);
        }
        stats.filterable_materials = plan.filterable_materials;
        stats.build_seconds = t0.elapsed().as_secs_f64();
        let has_opacity = materials.iter().any(|m| m.opacity.is_some());
        Ok(Scene {
            plan,
            has_opacity,
            accel: Arc::new(accel),
            world_mesh: Arc::new(world),
            world_tri_material: world_tri_material.into(),
            world_tri_light: world_tri_light.into(),
            shared_meshes: shared_meshes.into(),
            instances: instances.into(),
            materials: materials.into(),
            textures: textures.into(),
            lights: lights.into(),
            escape_lights: escape_lights.into(),
            light_sampler: Arc::new(light_sampler),
            sphere,
            camera: Camera::new(&desc.camera, &desc.film),
            camera_desc: desc.camera.clone(),
            filter: PixelFilter::new(&desc.film.filter),
            film: desc.film.clone(),
            integrator: desc.integrator.clone(),
            sampler: desc.sampler.clone(),
            stats,
            warnings,
        })
    }
}

impl Scene {
    /// This scene seen through `camera` on `film`, sharing everything the build made (BVH,
    /// meshes, materials, textures, lights): what an interactive session does when the camera
    /// moves or the viewport is resized, in microseconds instead of a rebuild. The integrator
    /// plan stays the build's (`auto` chose it for the build camera's projection), and so do
    /// the build statistics. Errors name the camera or film field, as a build's do; a scene
    /// rendered bidirectionally (chosen or planned) cannot take an orthographic camera: that
    /// view needs a rebuild (where `auto` then plans a unidirectional integrator).
    pub fn with_view(
        &self,
        camera: &covray_scene::CameraDesc,
        film: &covray_scene::FilmDesc,
    ) -> Result<Scene, BuildError> {
        let desc = SceneDesc {
            camera: camera.clone(),
            film: film.clone(),
            integrator: self.integrator.clone(),
            ..Default::default()
        };
        let mut report = validate(&desc);
        let bidir = matches!(self.plan.kind, IntegratorKind::Bdpt | IntegratorKind::Cbdpt);
        if bidir && camera.projection == covray_scene::Projection::Orthographic && !report.has_errors() {
            report.diagnostics.push(covray_scene::Diagnostic {
                severity: covray_scene::Severity::Error,
                at: "/camera/projection".into(),
                message: format!(
                    "this scene renders with {} ({}), which cannot take an orthographic camera: build \
                     the scene again with this camera",
                    self.plan.kind.name(),
                    self.plan.reason
                ),
            });
        }
        if report.has_errors() {
            return Err(BuildError::Invalid(report));
        }
        let mut s = self.clone();
        s.camera = Camera::new(camera, film);
        s.camera_desc = camera.clone();
        s.filter = PixelFilter::new(&film.filter);
        s.film = film.clone();
        Ok(s)
    }
}
