//! The render-ready scene: geometry behind a BVH, materials, textures, lights and camera,
//! built once from a validated [`SceneDesc`](covray_scene::SceneDesc).

mod build;
mod convert;
pub mod displace;

pub use build::BuildError;

/// The textures a pattern graph's `texture` and `normal_map` nodes read, outside a scene:
/// `textures` (scene texture descriptions) loaded as a scene build loads them, with their
/// indices and the load warnings (an unreadable image is magenta and named there).
pub fn pattern_textures(
    textures: &[covray_scene::TextureDesc],
    nodes: &[covray_scene::graph::NodeDesc],
) -> (Vec<Texture>, PatternTextureIndex, Vec<String>) {
    let desc = covray_scene::SceneDesc {
        textures: textures.to_vec(),
        materials: vec![covray_scene::MaterialDesc {
            nodes: nodes.to_vec(),
            ..covray_scene::MaterialDesc::diffuse("pattern", 0.5)
        }],
        ..Default::default()
    };
    let (mut table, images, mut warnings, _) = convert::textures(&desc);
    let (normal_maps, nm_warnings) = convert::normal_maps(&desc, &mut table);
    warnings.extend(nm_warnings);
    (table, PatternTextureIndex { images, normal_maps }, warnings)
}

/// The owned tables behind a [`crate::pattern::TextureIndex`] (see [`pattern_textures`]).
#[derive(Clone, Debug, Default)]
pub struct PatternTextureIndex {
    /// Scene textures by name.
    pub images: std::collections::HashMap<String, u32>,
    /// Normal maps by (texture, flip_y, filtering).
    pub normal_maps: std::collections::HashMap<(String, bool, covray_scene::NormalFiltering), u32>,
}

impl PatternTextureIndex {
    /// The index a compile reads.
    pub fn index(&self) -> crate::pattern::TextureIndex<'_> {
        crate::pattern::TextureIndex { images: &self.images, normal_maps: &self.normal_maps, attributes: &[] }
    }
}

use crate::accel::{Accel, WORLD_GEOM};
use crate::camera::{Camera, PixelFilter};
use crate::geometry::{Ray, SurfaceHit, offset_ray_origin};
use crate::light::{Light, LightSampler, SceneSphere};
use crate::material::Material;
use crate::shape::TriangleMesh;
use crate::shape::mesh::{surface_hit, transform_hit};
use crate::texture::Texture;
use covray_math::Mat4;
use covray_scene::{CameraDesc, FilmDesc, IntegratorDesc, SamplerDesc};
use std::sync::Arc;

/// Facts about a built scene, for the log and for choosing work (DESIGN.md §6).
#[derive(Clone, Debug, Default)]
pub struct SceneStats {
    /// Triangles after dropping degenerate ones, counting each shared mesh once.
    pub unique_triangles: usize,
    /// Triangles as placed in the world (instances expanded).
    pub placed_triangles: usize,
    /// Instances of shared meshes (in the top-level BVH).
    pub shared_instances: usize,
    /// Degenerate triangles dropped.
    pub dropped_triangles: usize,
    /// Textures loaded (only those some material or light uses).
    pub textures_loaded: usize,
    /// Of those, how many the process's texture cache held (`texture::cache`).
    pub textures_cached: usize,
    /// Emissive triangles turned into area lights.
    pub area_lights: usize,
    /// Wall-clock seconds of `Scene::build`.
    pub build_seconds: f64,
    /// Materials whose lookups can be prefiltered (they read a texture).
    pub filterable_materials: usize,
    /// Meshes diced and displaced at build.
    pub displaced_meshes: usize,
    /// Triangles those meshes have after dicing (each counted once).
    pub displaced_triangles: usize,
    /// Bytes of the displaced meshes' vertex and index arrays plus their slope pyramids.
    pub displacement_bytes: usize,
    /// Wall-clock seconds spent dicing and displacing (part of `build_seconds`).
    pub displacement_seconds: f64,
    /// Bytes of the normal-map slope pyramids.
    pub normal_map_bytes: usize,
}

/// An object-space mesh shared by several instances.
pub struct SharedMesh {
    /// Geometry.
    pub mesh: TriangleMesh,
}

/// One placement of a shared mesh.
pub struct InstanceInfo {
    /// World from object.
    pub world_from_object: Mat4,
    /// Inverse transpose, for normals.
    pub normal_matrix: Mat4,
    /// Material index per slot of the mesh.
    pub materials: Vec<u32>,
}

/// The render-ready scene.
///
/// What a build makes once (geometry, BVH, materials, textures, lights) sits behind `Arc`s, so a
/// scene seen through another camera or film ([`Scene::with_view`]) shares all of it: an
/// interactive session moves the camera without rebuilding anything.
#[derive(Clone)]
pub struct Scene {
    /// Ray queries.
    pub accel: Arc<Accel>,
    /// Meshes placed once, flattened into world space.
    pub world_mesh: Arc<TriangleMesh>,
    /// Material of each world triangle.
    pub world_tri_material: Arc<[u32]>,
    /// Area light of each world triangle (`u32::MAX` when not emissive).
    pub world_tri_light: Arc<[u32]>,
    /// Meshes placed several times.
    pub shared_meshes: Arc<[SharedMesh]>,
    /// Their placements (indexed like `accel.instances`).
    pub instances: Arc<[InstanceInfo]>,
    /// Materials.
    pub materials: Arc<[Material]>,
    /// Textures (only those in use).
    pub textures: Arc<[Texture]>,
    /// All lights.
    pub lights: Arc<[Light]>,
    /// Lights that rays escaping the scene see (environment, constant).
    pub escape_lights: Arc<[u32]>,
    /// Power-proportional light choice.
    pub light_sampler: Arc<LightSampler>,
    /// Bounding sphere.
    pub sphere: SceneSphere,
    /// Camera.
    pub camera: Camera,
    /// The description the camera was made from (a new view may change part of it).
    pub camera_desc: CameraDesc,
    /// Pixel filter.
    pub filter: PixelFilter,
    /// Film settings.
    pub film: FilmDesc,
    /// Integrator settings.
    pub integrator: IntegratorDesc,
    /// The resolved integrator and footprint source, with the reason (DESIGN.md §6).
    pub plan: crate::integrator::Plan,
    /// Some material has an opacity: shadow rays must look at what they hit.
    pub has_opacity: bool,
    /// Sampler settings.
    pub sampler: SamplerDesc,
    /// Build statistics.
    pub stats: SceneStats,
    /// Warnings from validation and build, each naming its source.
    pub warnings: Vec<String>,
}

/// Surfaces a shadow ray passes through before it counts as blocked (a bound on the walk
/// through stacked cutouts).
pub const MAX_PASS_THROUGH: usize = 64;

impl Scene {
    /// The closest surface along `ray`, fully reconstructed in world space.
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceHit> {
        let h = self.accel.intersect(ray)?;
        if h.geom == WORLD_GEOM {
            let mut s = surface_hit(&self.world_mesh, h.tri, h.hit.b1, h.hit.b2, h.hit.t);
            s.material = self.world_tri_material[h.tri as usize];
            s.light = self.world_tri_light[h.tri as usize];
            Some(s)
        } else {
            let inst = &self.instances[h.geom as usize];
            let blas = self.accel.instances[h.geom as usize].blas as usize;
            let mesh = &self.shared_meshes[blas].mesh;
            let mut s = surface_hit(mesh, h.tri, h.hit.b1, h.hit.b2, h.hit.t);
            transform_hit(&mut s, &inst.world_from_object, &inst.normal_matrix);
            s.material = inst.materials[mesh.tri_slot[h.tri as usize] as usize];
            Some(s)
        }
    }

    /// True when `ray` is blocked before `ray.t_max`. Surfaces whose opacity lets the ray
    /// through (a cutout's holes, a fractional coverage's pass-through, decided as camera
    /// paths decide it) do not block; scenes without opacity take the any-hit fast path.
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        if !self.has_opacity {
            return self.accel.occluded(ray);
        }
        self.occluded_through_opacity(ray)
    }

    /// [`Scene::occluded`] along a ray that may pass through partly transparent surfaces: the
    /// hits in order, each tested against its material's opacity, at most
    /// [`MAX_PASS_THROUGH`] of them.
    fn occluded_through_opacity(&self, ray: &Ray) -> bool {
        let mut r = *ray;
        for _ in 0..MAX_PASS_THROUGH {
            let Some(hit) = self.intersect(&r) else { return false };
            let m = &self.materials[hit.material as usize];
            let through = m.passes_through(&hit, &self.textures);
            if !through {
                return true;
            }
            // On past the surface, with what is left of the segment (d is unchanged).
            let o = offset_ray_origin(hit.p, hit.p_err, hit.ng, r.d);
            let t_left = r.t_max - hit.t;
            if !(t_left > 0.0) {
                return false;
            }
            r = Ray { o, d: r.d, t_max: t_left };
        }
        true
    }
}
