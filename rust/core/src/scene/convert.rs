//! Scene description → render-ready textures and materials. Only textures that some material
//! or light uses are loaded; a texture that cannot be read becomes a visible magenta fallback
//! with a warning naming it, never a crash.

use crate::light::Emission;
use crate::material::{ColorSrc, FloatSrc, FresnelSrc, Material, MaterialKind, NormalMapSrc, OpacitySrc};
use crate::texture::{Image, ImageTexture, MAX_TEXEL, NormalMap, Texture, UdimTexture, UvTransform};
use covray_math::{Rgb, Vec2};
use covray_scene::ColorSpace;
use covray_scene::{
    BsdfDesc, ColorInput, ConductorFresnel, FloatInput, ImageSource, MaterialDesc, NormalFiltering,
    SceneDesc, TextureDesc, WorldDesc,
};
use rayon::prelude::*;
use std::collections::{HashMap, HashSet};
use std::path::Path;
use std::sync::Arc;

/// Fallback colour of a texture that could not be read: loud on purpose.
pub const MISSING_TEXTURE: Rgb = Rgb::new(1.0, 0.0, 1.0);

fn color_textures<'a>(c: &'a ColorInput, out: &mut HashSet<&'a str>) {
    if let ColorInput::Texture { texture, .. } = c {
        out.insert(texture);
    }
}

fn float_textures<'a>(f: &'a FloatInput, out: &mut HashSet<&'a str>) {
    if let FloatInput::Texture { texture, .. } = f {
        out.insert(texture);
    }
}

/// Names of the textures that the scene's materials and world use.
fn used_textures(desc: &SceneDesc) -> HashSet<&str> {
    let mut used = HashSet::new();
    for m in &desc.materials {
        match &m.bsdf {
            BsdfDesc::Diffuse { reflectance } => color_textures(reflectance, &mut used),
            BsdfDesc::Conductor { roughness, fresnel, .. } => {
                float_textures(roughness, &mut used);
                if let Some(c) = fresnel.color() {
                    color_textures(c, &mut used);
                }
            }
            BsdfDesc::Dielectric { roughness, transmittance, .. } => {
                float_textures(roughness, &mut used);
                color_textures(transmittance, &mut used);
            }
            BsdfDesc::Principled { base_color, metallic, roughness, transmission, coat, .. } => {
                color_textures(base_color, &mut used);
                for f in [metallic, roughness, transmission] {
                    float_textures(f, &mut used);
                }
                if let Some(c) = coat {
                    float_textures(&c.weight, &mut used);
                    float_textures(&c.roughness, &mut used);
                    color_textures(&c.tint, &mut used);
                }
            }
        }
        if let Some(e) = &m.emission {
            color_textures(e, &mut used);
        }
        if let Some(o) = &m.opacity {
            float_textures(o, &mut used);
        }
        for n in m.nodes.iter().filter(|n| n.kind == "texture") {
            used.insert(n.text("texture"));
        }
    }
    if let WorldDesc::Environment { texture, .. } = &desc.world {
        used.insert(texture);
    }
    used
}

fn magenta() -> Arc<Image> {
    Arc::new(Image::from_linear(1, 1, 3, MISSING_TEXTURE.to_array().to_vec()).0)
}

/// Reads one image source; a failure or bad texels become a warning starting with `what`
/// (an unreadable image renders magenta).
fn load_image(source: &ImageSource, cs: ColorSpace, what: &str, warn: &mut Vec<String>) -> Arc<Image> {
    let loaded = match source {
        ImageSource::Path(p) => Image::load(Path::new(p), cs).map_err(|e| e.to_string()),
        ImageSource::Inline { width, height, channels, data } => {
            Ok(Image::decode(*width, *height, *channels, data.clone(), cs))
        }
    };
    match loaded {
        Ok((img, bad)) => {
            if bad > 0 {
                warn.push(format!(
                    "{what} had {bad} NaN/Inf texel value(s), read as 0, or beyond ±{MAX_TEXEL:e}, clamped"
                ));
            }
            Arc::new(img)
        }
        Err(e) => {
            warn.push(format!("{what}: {e}; rendering it magenta"));
            magenta()
        }
    }
}

/// Loads the used textures (in parallel; through the process's texture cache when it is on).
/// Returns the table, the name → index map, warnings, and how many came from the cache.
pub fn textures(desc: &SceneDesc) -> (Vec<Texture>, HashMap<String, u32>, Vec<String>, usize) {
    let used = used_textures(desc);
    let todo: Vec<(usize, &TextureDesc)> =
        desc.textures.iter().enumerate().filter(|(_, t)| used.contains(t.name())).collect();
    let results: Vec<(Texture, Vec<String>, bool)> =
        todo.par_iter().map(|(i, t)| crate::texture::cache::get_or_load(t, || load_texture(*i, t))).collect();
    let mut index = HashMap::new();
    let mut table = Vec::new();
    let mut warnings = Vec::new();
    let mut hits = 0;
    for ((_, t), (tex, w, hit)) in todo.iter().zip(results) {
        index.insert(t.name().to_string(), table.len() as u32);
        table.push(tex);
        warnings.extend(w);
        hits += hit as usize;
    }
    (table, index, warnings, hits)
}

/// Loads texture `i` of the scene (the cache's miss path): the texture and its warnings.
fn load_texture(i: usize, t: &TextureDesc) -> (Texture, Vec<String>) {
    let mut warn = Vec::new();
    let tex = match t {
        TextureDesc::Checker { color0, color1, checks, .. } => {
            Texture::Checker { c0: Rgb::from(*color0), c1: Rgb::from(*color1), checks: Vec2::from(*checks) }
        }
        TextureDesc::Image {
            name,
            source,
            color_space,
            filter,
            wrap,
            wrap_v,
            uv_scale,
            uv_rotation_deg,
            uv_offset,
        } => {
            let at = format!("/textures/{i}");
            let image = load_image(source, *color_space, &format!("{at}: texture `{name}`"), &mut warn);
            let uv = UvTransform::new(Vec2::from(*uv_scale), *uv_rotation_deg, Vec2::from(*uv_offset));
            Texture::Image(
                ImageTexture::new(image, *filter, *wrap, Vec2::ONE, Vec2::ZERO)
                    .with_wrap_v(*wrap_v)
                    .with_uv(uv),
            )
        }
        TextureDesc::Udim {
            name,
            tiles,
            color_space,
            filter,
            missing,
            uv_scale,
            uv_rotation_deg,
            uv_offset,
        } => {
            let images = tiles
                .iter()
                .enumerate()
                .map(|(k, t)| {
                    let what = format!("/textures/{i}/tiles/{k}: UDIM set `{name}` tile {}", t.tile);
                    (t.tile, load_image(&t.source, *color_space, &what, &mut warn))
                })
                .collect();
            let uv = UvTransform::new(Vec2::from(*uv_scale), *uv_rotation_deg, Vec2::from(*uv_offset));
            Texture::Udim(UdimTexture::new(images, *filter, uv, *missing))
        }
    };
    (tex, warn)
}

/// Which normal-map pyramids the materials need: one per (texture, flip_y, filtering).
pub type NormalMapKey = (String, bool, NormalFiltering);

/// Reads a data texture (normal or height map) raw, whatever its `color_space`, with
/// non-finite values **kept** (the normal-map and displacement readers replace them by their
/// neutral value) and counted, and values beyond ±[`MAX_TEXEL`] clamped and counted.
pub fn load_raw(t: &TextureDesc) -> Result<(Image, usize), String> {
    let mut img = match t {
        TextureDesc::Image { source: ImageSource::Path(p), .. } => {
            Image::read(Path::new(p)).map_err(|e| e.to_string())?.0
        }
        TextureDesc::Image { source: ImageSource::Inline { width, height, channels, data }, .. } => {
            if *width == 0 || *height == 0 {
                return Err("image has zero size".into());
            }
            Image { width: *width, height: *height, channels: *channels, data: data.clone() }
        }
        TextureDesc::Checker { .. } => return Err("a checker is not an image".into()),
        TextureDesc::Udim { .. } => return Err("a UDIM set is not a single image".into()),
    };
    // Non-finite texels are counted (their readers substitute their own value); finite ones
    // beyond the texel bound are clamped to it and counted too.
    let mut bad = 0;
    for v in &mut img.data {
        if !v.is_finite() {
            bad += 1;
        } else if v.abs() > MAX_TEXEL {
            *v = v.clamp(-MAX_TEXEL, MAX_TEXEL);
            bad += 1;
        }
    }
    Ok((img, bad))
}

/// The loud fallback of a normal map that cannot be read: 8×8 texels alternately tilted 35°
/// towards ±T and ±B, so the surface looks visibly faceted (as magenta marks a colour texture).
pub fn missing_normal_map() -> Image {
    let t = 35f32.to_radians();
    let (s, c) = (0.5 * t.sin(), 0.5 + 0.5 * t.cos());
    let data = (0..64)
        .flat_map(|i| {
            let (x, y) = (i % 8, i / 8);
            match (x + y) % 4 {
                0 => [0.5 + s, 0.5, c],
                1 => [0.5, 0.5 + s, c],
                2 => [0.5 - s, 0.5, c],
                _ => [0.5, 0.5 - s, c],
            }
        })
        .collect();
    Image::from_linear(8, 8, 3, data).0
}

/// Builds the slope pyramids of every normal map some material uses and appends them to the
/// texture table. Returns the key → index map and warnings naming the texture and material.
pub fn normal_maps(desc: &SceneDesc, table: &mut Vec<Texture>) -> (HashMap<NormalMapKey, u32>, Vec<String>) {
    let mut keys: Vec<(NormalMapKey, &str)> = Vec::new();
    for m in &desc.materials {
        for (texture, flip_y, filtering) in m.normal_maps() {
            let key = (texture.to_string(), flip_y, filtering);
            if !keys.iter().any(|(k, _)| *k == key) {
                keys.push((key, m.name.as_str()));
            }
        }
    }
    let by_name: HashMap<&str, (usize, &TextureDesc)> =
        desc.textures.iter().enumerate().map(|(i, t)| (t.name(), (i, t))).collect();
    let built: Vec<(NormalMap, Vec<String>)> = keys
        .par_iter()
        .map(|((name, flip_y, mode), material)| {
            let mut warn = Vec::new();
            let (i, t) = by_name[name.as_str()];
            let at = format!("/textures/{i}");
            let image = match load_raw(t) {
                Ok((img, _)) if img.channels < 3 => {
                    warn.push(format!(
                        "{at}: normal map `{name}` (material `{material}`) has {} channel(s), needs 3 or 4; \
                         rendering the faceted fallback",
                        img.channels
                    ));
                    missing_normal_map()
                }
                Ok((img, bad)) => {
                    if bad > 0 {
                        warn.push(format!(
                            "{at}: normal map `{name}` (material `{material}`) had {bad} NaN/Inf or out-of-range value(s); \
                             those texels read as unperturbed"
                        ));
                    }
                    img
                }
                Err(e) => {
                    warn.push(format!(
                        "{at}: normal map `{name}` (material `{material}`): {e}; rendering the faceted fallback"
                    ));
                    missing_normal_map()
                }
            };
            let (filter, wrap, scale, offset) = match t {
                TextureDesc::Image { filter, wrap, uv_scale, uv_offset, .. } => {
                    (*filter, *wrap, Vec2::from(*uv_scale), Vec2::from(*uv_offset))
                }
                TextureDesc::Checker { .. } | TextureDesc::Udim { .. } => {
                    unreachable!("validation rejects checker and UDIM normal maps")
                }
            };
            let (map, _) = NormalMap::new(&image, *flip_y, *mode, filter, wrap, scale, offset);
            (map, warn)
        })
        .collect();
    let mut index = HashMap::new();
    let mut warnings = Vec::new();
    for ((key, _), (map, w)) in keys.into_iter().zip(built) {
        index.insert(key, table.len() as u32);
        table.push(Texture::NormalMap(map));
        warnings.extend(w);
    }
    (index, warnings)
}

/// The material inputs linked to pattern nodes, in the order their sources index the
/// program's outputs.
type Wanted = Vec<(covray_scene::graph::LinkDesc, covray_scene::graph::SocketType)>;

fn color(c: &ColorInput, tex: &HashMap<String, u32>, wanted: &mut Wanted) -> ColorSrc {
    if let ColorInput::Node(link) = c {
        wanted.push((link.clone(), covray_scene::graph::SocketType::Color));
        return ColorSrc::Node((wanted.len() - 1) as u16);
    }
    match c {
        ColorInput::Grey(v) => ColorSrc::Const(Rgb::splat(*v)),
        ColorInput::Rgb(v) => ColorSrc::Const(Rgb::from(*v)),
        ColorInput::Texture { texture, scale, bias } => {
            ColorSrc::Tex { tex: tex[texture], scale: Rgb::from(*scale), bias: Rgb::from(*bias) }
        }
        ColorInput::Node(_) => unreachable!(),
    }
}

fn float(f: &FloatInput, tex: &HashMap<String, u32>, wanted: &mut Wanted) -> FloatSrc {
    if let FloatInput::Node(link) = f {
        wanted.push((link.clone(), covray_scene::graph::SocketType::Float));
        return FloatSrc::Node((wanted.len() - 1) as u16);
    }
    match f {
        FloatInput::Value(v) => FloatSrc::Const(*v),
        FloatInput::Texture { texture, channel, scale, bias } => {
            FloatSrc::Tex { tex: tex[texture], channel: (*channel).min(3) as u8, scale: *scale, bias: *bias }
        }
        FloatInput::Node(_) => unreachable!(),
    }
}

/// Converts one material description, compiling its pattern graph; the warning says why a
/// graph could not be compiled (its inputs then read 0).
pub fn material(
    m: &MaterialDesc,
    tex: &HashMap<String, u32>,
    nmaps: &HashMap<NormalMapKey, u32>,
    attributes: &[String],
) -> (Material, Option<String>) {
    let mut wanted = Wanted::new();
    let w = &mut wanted;
    let kind = match &m.bsdf {
        BsdfDesc::Diffuse { reflectance } => {
            MaterialKind::Diffuse { reflectance: color(reflectance, tex, w) }
        }
        BsdfDesc::Conductor { roughness, anisotropy, fresnel, multiscatter } => MaterialKind::Conductor {
            roughness: float(roughness, tex, w),
            anisotropy: *anisotropy,
            fresnel: match fresnel {
                ConductorFresnel::Schlick(c) => FresnelSrc::Schlick(color(c, tex, w)),
                ConductorFresnel::Constant(c) => FresnelSrc::Constant(color(c, tex, w)),
                ConductorFresnel::Complex { eta, k } => {
                    let (eta, k) = (Rgb::from(*eta), Rgb::from(*k));
                    let average = covray_bsdf::ConductorFresnel::Complex { eta, k }.hemispherical_average();
                    FresnelSrc::Complex { eta, k, average }
                }
            },
            multiscatter: *multiscatter,
        },
        BsdfDesc::Dielectric { roughness, ior, transmittance } => MaterialKind::Dielectric {
            roughness: float(roughness, tex, w),
            ior: *ior,
            transmittance: color(transmittance, tex, w),
        },
        BsdfDesc::Principled {
            base_color,
            metallic,
            roughness,
            ior,
            specular,
            specular_tint,
            transmission,
            multiscatter,
            layering,
            coat,
        } => MaterialKind::Principled {
            base_color: color(base_color, tex, w),
            metallic: float(metallic, tex, w),
            roughness: float(roughness, tex, w),
            ior: *ior,
            specular: *specular,
            specular_tint: *specular_tint,
            transmission: float(transmission, tex, w),
            multiscatter: *multiscatter,
            layering: match layering {
                covray_scene::Layering::Fresnel => covray_bsdf::Layering::Fresnel,
                covray_scene::Layering::Albedo => covray_bsdf::Layering::Albedo,
            },
            coat: coat.as_ref().map(|c| crate::material::CoatSrc {
                weight: float(&c.weight, tex, w),
                roughness: float(&c.roughness, tex, w),
                ior: c.ior,
                tint: color(&c.tint, tex, w),
            }),
        },
    };
    let emission = m.emission.as_ref().and_then(|e| {
        let s = m.emission_strength;
        match color(e, tex, &mut Wanted::new()) {
            ColorSrc::Const(c) => {
                let c = c * s;
                (c.max_element() > 0.0).then_some(Emission::Const(c))
            }
            ColorSrc::Tex { tex, scale, .. } => {
                (s > 0.0).then_some(Emission::Texture { tex, scale: scale * s })
            }
            ColorSrc::Node(_) => None, // validation refuses a linked emission
        }
    });
    let opacity =
        m.opacity.as_ref().map(|o| OpacitySrc { alpha: float(o, tex, w), threshold: m.opacity_threshold });
    let normal = m.normal.as_ref().map(|link| {
        wanted.push((link.clone(), covray_scene::graph::SocketType::Vector));
        (wanted.len() - 1) as u16
    });
    let (program, warning) = if wanted.is_empty() {
        (None, None)
    } else {
        match crate::pattern::compile(
            &m.nodes,
            &wanted,
            &crate::pattern::TextureIndex { images: tex, normal_maps: nmaps, attributes },
        ) {
            Ok(p) => (Some(std::sync::Arc::new(p)), None),
            Err(e) => (
                None,
                Some(format!(
                    "material `{}`: node `{}`: {} (its linked inputs read 0)",
                    m.name, e.node, e.message
                )),
            ),
        }
    };
    let material = Material {
        name: m.name.clone(),
        kind,
        emission,
        emission_two_sided: m.emission_two_sided,
        two_sided: m.two_sided,
        normal_map: m.normal_map.as_ref().map(|nm| NormalMapSrc {
            tex: nmaps[&(nm.texture.clone(), nm.flip_y, nm.filtering)],
            strength: nm.strength,
        }),
        sub_dicing: None,
        opacity,
        normal,
        bump_correction: m.bump_correction,
        program,
    };
    (material, warning)
}
