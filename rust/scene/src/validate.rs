//! One validation pass over a [`SceneDesc`], before anything is built.
//!
//! Every problem is reported with its JSON pointer (`/meshes/2/indices/17`) and, where the
//! element has one, its name, so a user can find it in the file or in the DCC that wrote it.
//! Errors make the scene unrenderable; warnings describe what the build will drop or fix.

use crate::*;
use std::collections::HashMap;
use std::fmt;

/// Largest distance from the origin, in scene units, that geometry, lights and instance
/// placements may reach. f32 positions that far apart keep 5 significant digits at most, and
/// the traversal's quantized node bounds overflow long before f32 does (a 1e30 scale crashed
/// the BVH conversion); a scene that needs more is out of range, not merely imprecise.
pub const MAX_COORDINATE: f32 = 1e12;

/// Largest emitted radiance, light intensity or irradiance (and world radiance or environment
/// strength): a sample's estimate and its square for the variance pass stay far inside f32
/// and f64 with the geometry and BSDF factors on top (1e30 overflowed on its way to the film).
pub const MAX_RADIANCE: f32 = 1e18;

fn bounded(v: &[f32], max: f32) -> bool {
    v.iter().all(|x| x.abs() <= max)
}

/// How bad a finding is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    /// The build will work around it (and say so).
    Warning,
    /// The scene cannot be rendered as described.
    Error,
}

/// One finding.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// Warning or error.
    pub severity: Severity,
    /// JSON pointer of the offending element.
    pub at: String,
    /// What is wrong, naming the element.
    pub message: String,
}

/// All findings of one validation pass.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Report {
    /// Findings in scene order.
    pub diagnostics: Vec<Diagnostic>,
}

impl Report {
    /// True when at least one finding is an error.
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(|d| d.severity == Severity::Error)
    }
    /// The errors only.
    pub fn errors(&self) -> impl Iterator<Item = &Diagnostic> {
        self.diagnostics.iter().filter(|d| d.severity == Severity::Error)
    }
    /// The warnings only.
    pub fn warnings(&self) -> impl Iterator<Item = &Diagnostic> {
        self.diagnostics.iter().filter(|d| d.severity == Severity::Warning)
    }
    pub(crate) fn error(&mut self, at: String, message: String) {
        self.diagnostics.push(Diagnostic { severity: Severity::Error, at, message });
    }
    pub(crate) fn warn(&mut self, at: String, message: String) {
        self.diagnostics.push(Diagnostic { severity: Severity::Warning, at, message });
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = match self.severity {
            Severity::Warning => "warning",
            Severity::Error => "error",
        };
        write!(f, "{s}: {}: {}", self.at, self.message)
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for d in &self.diagnostics {
            writeln!(f, "{d}")?;
        }
        Ok(())
    }
}

/// Checks a scene; see the module docs.
pub fn validate(desc: &SceneDesc) -> Report {
    let mut r = Report::default();
    check_camera(&desc.camera, &mut r);
    let bidir = matches!(desc.integrator.kind, IntegratorKind::Bdpt | IntegratorKind::Cbdpt);
    if desc.camera.projection == Projection::Orthographic && bidir {
        r.error(
            "/integrator/type".into(),
            format!(
                "{} cannot render an orthographic camera (light tracing cannot reach a camera of \
                 parallel rays); use pt, cpt or auto",
                desc.integrator.kind.name()
            ),
        );
    }
    check_film(&desc.film, &mut r);
    if desc.sampler.spp == 0 {
        r.error("/sampler/spp".into(), "samples per pixel must be at least 1".into());
    }
    if !(desc.integrator.clamp >= 0.0 && desc.integrator.clamp.is_finite()) {
        r.error("/integrator/clamp".into(), "clamp must be finite and >= 0 (0 turns it off)".into());
    }
    if desc.integrator.max_depth == 0 {
        r.error("/integrator/max_depth".into(), "max_depth must be at least 1".into());
    }
    let textures = unique_names(desc.textures.iter().map(|t| t.name()), "/textures", &mut r);
    for (i, t) in desc.textures.iter().enumerate() {
        check_texture(t, &format!("/textures/{i}"), &mut r);
    }
    let materials = unique_names(desc.materials.iter().map(|m| m.name.as_str()), "/materials", &mut r);
    for (i, m) in desc.materials.iter().enumerate() {
        let at = format!("/materials/{i}");
        check_material(m, &at, &textures, &mut r);
        check_surface_maps(m, &at, &desc.textures, &textures, &mut r);
    }
    let meshes = unique_names(desc.meshes.iter().map(|m| m.name.as_str()), "/meshes", &mut r);
    for (i, m) in desc.meshes.iter().enumerate() {
        check_mesh(m, &format!("/meshes/{i}"), &mut r);
    }
    // Each mesh's largest |coordinate|, once (instances may place a mesh millions of times).
    let radii: Vec<f64> =
        desc.meshes.iter().map(|m| m.positions.iter().fold(0.0f64, |a, x| a.max(x.abs() as f64))).collect();
    for (i, inst) in desc.instances.iter().enumerate() {
        check_instance(desc, inst, &format!("/instances/{i}"), (&meshes, &radii), &materials, &mut r);
    }
    for (i, l) in desc.lights.iter().enumerate() {
        check_light(l, &format!("/lights/{i}"), &mut r);
    }
    check_world(&desc.world, &textures, &mut r);
    r
}

fn finite(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn non_negative(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite() && *x >= 0.0)
}

fn unique_names<'a>(
    names: impl Iterator<Item = &'a str>,
    at: &str,
    r: &mut Report,
) -> HashMap<&'a str, usize> {
    let mut map = HashMap::new();
    for (i, n) in names.enumerate() {
        if n.is_empty() {
            r.error(format!("{at}/{i}/name"), "name must not be empty".into());
        } else if let Some(first) = map.insert(n, i) {
            r.error(format!("{at}/{i}/name"), format!("name `{n}` is also used by {at}/{first}"));
        }
    }
    map
}

fn check_camera(c: &CameraDesc, r: &mut Report) {
    let ortho = c.projection == Projection::Orthographic;
    let fov_ok = c.fov_deg > 0.0 && c.fov_deg < 180.0;
    if !ortho && !fov_ok {
        r.error("/camera/fov_deg".into(), format!("field of view {} must be in (0, 180) degrees", c.fov_deg));
    }
    if ortho && !(c.ortho_size > 0.0 && c.ortho_size.is_finite()) {
        r.error(
            "/camera/ortho_size".into(),
            format!("orthographic view size {} must be finite and > 0", c.ortho_size),
        );
    }
    if ortho && c.lens_radius != 0.0 {
        r.error(
            "/camera/lens_radius".into(),
            "an orthographic camera has no thin lens: lens_radius must be 0".into(),
        );
    }
    if !(c.lens_radius >= 0.0 && c.lens_radius.is_finite()) {
        r.error("/camera/lens_radius".into(), "lens radius must be finite and >= 0".into());
    }
    if c.lens_radius > 0.0 && !(c.focus_distance > 0.0 && c.focus_distance.is_finite()) {
        r.error("/camera/focus_distance".into(), "focus distance must be finite and > 0".into());
    }
    if !finite(&c.shift) {
        r.error("/camera/shift".into(), "shift must be finite".into());
    }
    if c.far_clip.is_some_and(|f| !(f > c.near_clip)) || !(c.near_clip >= 0.0) {
        r.error("/camera/near_clip".into(), "need 0 <= near_clip < far_clip".into());
    }
    match &c.placement {
        Placement::LookAt { origin, target, up } => {
            let d: Vec<f32> = (0..3).map(|k| target[k] - origin[k]).collect();
            let len2: f32 = d.iter().map(|x| x * x).sum();
            let cross =
                [d[1] * up[2] - d[2] * up[1], d[2] * up[0] - d[0] * up[2], d[0] * up[1] - d[1] * up[0]];
            let c2: f32 = cross.iter().map(|x| x * x).sum();
            if !finite(origin) || !finite(target) || !finite(up) {
                r.error("/camera/placement".into(), "look_at vectors must be finite".into());
            } else if !(len2 > 0.0) {
                r.error("/camera/placement".into(), "look_at origin and target coincide".into());
            } else if !(c2 > 1e-12 * len2) {
                r.error(
                    "/camera/placement".into(),
                    "look_at up vector is parallel to the view direction".into(),
                );
            }
        }
        Placement::Matrix(m) => check_matrix(m, "/camera/placement", r),
    }
}

fn check_matrix(m: &[f32; 16], at: &str, r: &mut Report) {
    if !finite(m) {
        r.error(at.into(), "matrix has non-finite entries".into());
        return;
    }
    let a = |i: usize, j: usize| m[i * 4 + j] as f64;
    let det = a(0, 0) * (a(1, 1) * a(2, 2) - a(1, 2) * a(2, 1))
        - a(0, 1) * (a(1, 0) * a(2, 2) - a(1, 2) * a(2, 0))
        + a(0, 2) * (a(1, 0) * a(2, 1) - a(1, 1) * a(2, 0));
    if det.abs() < 1e-30 {
        r.error(at.into(), "matrix is singular (a zero scale flattens the object)".into());
    }
    if m[12] != 0.0 || m[13] != 0.0 || m[14] != 0.0 || m[15] != 1.0 {
        r.error(
            at.into(),
            "matrix must be affine: last row must be [0, 0, 0, 1] (row-major, column vectors)".into(),
        );
    }
}

fn check_film(f: &FilmDesc, r: &mut Report) {
    const MAX: u32 = 1 << 16;
    if f.width == 0 || f.height == 0 || f.width > MAX || f.height > MAX {
        r.error("/film".into(), format!("resolution {}x{} must be between 1 and {MAX}", f.width, f.height));
    }
    if let Some([x0, y0, x1, y1]) = f.crop
        && (x0 >= x1 || y0 >= y1 || x1 > f.width || y1 > f.height)
    {
        r.error(
            "/film/crop".into(),
            format!("crop [{x0}, {y0}, {x1}, {y1}) is empty or outside the {}x{} image", f.width, f.height),
        );
    }
    match f.filter {
        FilterDesc::Box { radius } if !(radius > 0.0 && radius <= 8.0) => {
            r.error("/film/filter/radius".into(), "box radius must be in (0, 8] pixels".into())
        }
        FilterDesc::Gaussian { radius, sigma } if !(radius > 0.0 && radius <= 8.0 && sigma > 0.0) => {
            r.error("/film/filter".into(), "gaussian needs radius in (0, 8] and sigma > 0".into())
        }
        _ => {}
    }
}

fn check_source(source: &ImageSource, name: &str, at: &str, r: &mut Report) {
    if let ImageSource::Inline { width, height, channels, data } = source {
        if *width == 0 || *height == 0 {
            r.error(format!("{at}/source"), format!("texture `{name}` has zero size"));
        } else if ![1, 3, 4].contains(channels) {
            r.error(format!("{at}/source/channels"), format!("texture `{name}`: channels must be 1, 3 or 4"));
        } else if data.len() != (*width as usize) * (*height as usize) * (*channels as usize) {
            r.error(
                format!("{at}/source/data"),
                format!(
                    "texture `{name}`: expected {}x{}x{} values, got {}",
                    width,
                    height,
                    channels,
                    data.len()
                ),
            );
        } else if !finite(data) {
            r.warn(
                format!("{at}/source/data"),
                format!("texture `{name}` has NaN/Inf texels; they will read as 0"),
            );
        }
    }
}

fn check_texture(t: &TextureDesc, at: &str, r: &mut Report) {
    match t {
        TextureDesc::Image { name, source, uv_scale, uv_offset, uv_rotation_deg, .. } => {
            check_source(source, name, at, r);
            if !finite(uv_scale) || !finite(uv_offset) || !uv_rotation_deg.is_finite() {
                r.error(at.into(), format!("texture `{name}`: uv transform must be finite"));
            }
        }
        TextureDesc::Udim { name, tiles, missing, uv_scale, uv_offset, uv_rotation_deg, .. } => {
            if tiles.is_empty() {
                r.error(format!("{at}/tiles"), format!("UDIM set `{name}` has no tiles"));
            }
            let mut seen = std::collections::HashSet::new();
            for (k, tile) in tiles.iter().enumerate() {
                let tat = format!("{at}/tiles/{k}");
                match tile.cell() {
                    Some((_, row)) if row < 100 => {}
                    _ => r.error(
                        format!("{tat}/tile"),
                        format!("UDIM set `{name}`: tile number {} must be in 1001..=1999", tile.tile),
                    ),
                }
                if !seen.insert(tile.tile) {
                    r.error(
                        format!("{tat}/tile"),
                        format!("UDIM set `{name}`: tile {} is listed twice", tile.tile),
                    );
                }
                check_source(&tile.source, name, &tat, r);
            }
            if !finite(uv_scale) || !finite(uv_offset) || !uv_rotation_deg.is_finite() || !finite(missing) {
                r.error(
                    at.into(),
                    format!("UDIM set `{name}`: uv transform and missing value must be finite"),
                );
            }
        }
        TextureDesc::Checker { name, color0, color1, checks } => {
            if !finite(color0) || !finite(color1) || !finite(checks) {
                r.error(at.into(), format!("checker `{name}` has non-finite values"));
            }
        }
    }
}

/// What a material input may refer to: the scene's textures and the material's own nodes.
struct Refs<'a> {
    textures: &'a HashMap<&'a str, usize>,
    material: &'a str,
    nodes: &'a [crate::graph::NodeDesc],
    ids: HashMap<&'a str, usize>,
}

fn check_color(c: &ColorInput, at: &str, refs: &Refs<'_>, r: &mut Report) {
    let textures = refs.textures;
    match c {
        ColorInput::Grey(v) if !(v.is_finite() && *v >= 0.0) => {
            r.error(at.into(), format!("value {v} must be finite and >= 0"))
        }
        ColorInput::Rgb(v) if !non_negative(v) => {
            r.error(at.into(), format!("colour {v:?} must be finite and >= 0"))
        }
        ColorInput::Texture { texture, scale, bias } => {
            if !textures.contains_key(texture.as_str()) {
                r.error(at.into(), format!("unknown texture `{texture}`"));
            }
            if !finite(scale) || !finite(bias) {
                r.error(format!("{at}/scale"), "scale and bias must be finite".into());
            }
        }
        ColorInput::Node(link) => {
            crate::graph_check::check_link(refs.material, link, refs.nodes, &refs.ids, at, r)
        }
        _ => {}
    }
}

fn check_float(f: &FloatInput, at: &str, range: (f32, f32), refs: &Refs<'_>, r: &mut Report) {
    let textures = refs.textures;
    match f {
        FloatInput::Value(v) if !(*v >= range.0 && *v <= range.1) => {
            r.error(at.into(), format!("value {v} must be in [{}, {}]", range.0, range.1))
        }
        FloatInput::Texture { texture, channel, scale, bias } => {
            if !textures.contains_key(texture.as_str()) {
                r.error(at.into(), format!("unknown texture `{texture}`"));
            }
            if *channel > 3 || !scale.is_finite() || !bias.is_finite() {
                r.error(at.into(), "channel must be 0..3 and scale and bias finite".into());
            }
        }
        FloatInput::Node(link) => {
            crate::graph_check::check_link(refs.material, link, refs.nodes, &refs.ids, at, r)
        }
        _ => {}
    }
}

fn check_material(m: &MaterialDesc, at: &str, textures: &HashMap<&str, usize>, r: &mut Report) {
    let ids = crate::graph_check::check_nodes(&m.name, &m.nodes, &format!("{at}/nodes"), r);
    for (i, n) in m.nodes.iter().enumerate() {
        let name = n.text("texture");
        if (n.kind == "texture" || n.kind == "normal_map") && !name.is_empty() && !textures.contains_key(name)
        {
            r.error(
                format!("{at}/nodes/{i}/params/texture"),
                format!(
                    "material `{}`: node `{}` reads texture `{name}`, which the scene does not have",
                    m.name, n.id
                ),
            );
        }
    }
    let tex = &Refs { textures, material: &m.name, nodes: &m.nodes, ids };
    let b = format!("{at}/bsdf");
    match &m.bsdf {
        BsdfDesc::Diffuse { reflectance } => check_color(reflectance, &format!("{b}/reflectance"), tex, r),
        BsdfDesc::Conductor { roughness, anisotropy, fresnel, .. } => {
            check_float(roughness, &format!("{b}/roughness"), (0.0, 1.0), tex, r);
            if !(0.0..1.0).contains(anisotropy) {
                r.error(format!("{b}/anisotropy"), "anisotropy must be in [0, 1)".into());
            }
            match fresnel {
                ConductorFresnel::Schlick(f0) => check_color(f0, &format!("{b}/fresnel/schlick"), tex, r),
                ConductorFresnel::Constant(f) => check_color(f, &format!("{b}/fresnel/constant"), tex, r),
                ConductorFresnel::Complex { eta, k } => {
                    if !(eta.iter().all(|x| *x > 0.0 && x.is_finite()) && non_negative(k)) {
                        r.error(format!("{b}/fresnel/complex"), "need eta > 0 and k >= 0".into());
                    }
                }
            }
        }
        BsdfDesc::Dielectric { roughness, ior, transmittance } => {
            check_float(roughness, &format!("{b}/roughness"), (0.0, 1.0), tex, r);
            check_ior(*ior, &format!("{b}/ior"), r);
            check_color(transmittance, &format!("{b}/transmittance"), tex, r);
        }
        BsdfDesc::Principled {
            base_color,
            metallic,
            roughness,
            ior,
            specular,
            specular_tint,
            transmission,
            coat,
            ..
        } => {
            if let Some(c) = coat {
                check_float(&c.weight, &format!("{b}/coat/weight"), (0.0, 1.0), tex, r);
                check_float(&c.roughness, &format!("{b}/coat/roughness"), (0.0, 1.0), tex, r);
                check_color(&c.tint, &format!("{b}/coat/tint"), tex, r);
                check_ior(c.ior, &format!("{b}/coat/ior"), r);
            }
            check_color(base_color, &format!("{b}/base_color"), tex, r);
            check_float(metallic, &format!("{b}/metallic"), (0.0, 1.0), tex, r);
            check_float(roughness, &format!("{b}/roughness"), (0.0, 1.0), tex, r);
            check_float(transmission, &format!("{b}/transmission"), (0.0, 1.0), tex, r);
            check_ior(*ior, &format!("{b}/ior"), r);
            let specular_ok = *specular >= 0.0 && specular.is_finite();
            if !specular_ok || !(0.0..=1.0).contains(specular_tint) {
                r.error(b.clone(), "need specular >= 0 and specular_tint in [0, 1]".into());
            }
        }
    }
    if let Some(link) = &m.normal {
        let a = format!("{at}/normal");
        crate::graph_check::check_link(&m.name, link, &m.nodes, &tex.ids, &a, r);
        let ty = tex.ids.get(link.node.as_str()).and_then(|&j| {
            crate::graph::node_spec(&m.nodes[j].kind)?.output(link.output.as_deref()).map(|o| o.1)
        });
        if ty.is_some_and(|t| t != crate::graph::SocketType::Vector) {
            r.error(
                a.clone(),
                format!("material `{}`: `normal` must link to a vector output (a bump node's)", m.name),
            );
        }
        if m.normal_map.is_some() {
            r.error(
                a,
                format!(
                    "material `{}`: `normal` and `normal_map` cannot both be set (one shading normal)",
                    m.name
                ),
            );
        }
    }
    if let Some(e) = &m.emission {
        if matches!(e, ColorInput::Node(_)) {
            r.error(
                format!("{at}/emission"),
                format!("material `{}`: emission cannot be linked to a pattern node yet", m.name),
            );
        }
        check_color(e, &format!("{at}/emission"), tex, r);
    }
    if let Some(o) = &m.opacity {
        check_float(o, &format!("{at}/opacity"), (0.0, 1.0), tex, r);
    }
    if !(0.0..=1.0).contains(&m.opacity_threshold) {
        r.error(format!("{at}/opacity_threshold"), "must be in [0, 1]".into());
    }
    if !(m.emission_strength >= 0.0 && m.emission_strength.is_finite()) {
        r.error(format!("{at}/emission_strength"), "must be finite and >= 0".into());
    }
    let peak = match &m.emission {
        Some(ColorInput::Grey(v)) => v.abs(),
        Some(ColorInput::Rgb(v)) => v.iter().fold(0.0f32, |a, x| a.max(x.abs())),
        Some(ColorInput::Texture { scale, bias, .. }) => {
            scale.iter().zip(bias).fold(0.0f32, |a, (s, b)| a.max(s.abs() + b.abs()))
        }
        Some(ColorInput::Node(_)) | None => 0.0,
    };
    if peak as f64 * m.emission_strength as f64 > MAX_RADIANCE as f64 {
        r.error(
            format!("{at}/emission"),
            format!(
                "material `{}`: emission {peak:e} x strength {} is beyond covray's bound of {MAX_RADIANCE:e}",
                m.name, m.emission_strength
            ),
        );
    }
}

/// The image texture a normal or height map names, or an error at `at`.
fn check_map_texture(
    material: &str,
    what: &str,
    texture: &str,
    at: &str,
    all: &[TextureDesc],
    index: &HashMap<&str, usize>,
    r: &mut Report,
) {
    match index.get(texture).map(|&i| &all[i]) {
        None => r.error(at.into(), format!("material `{material}`: unknown {what} texture `{texture}`")),
        Some(TextureDesc::Checker { .. }) => r.error(
            at.into(),
            format!("material `{material}`: {what} `{texture}` must be an image texture, not a checker"),
        ),
        Some(TextureDesc::Udim { .. }) => r.error(
            at.into(),
            format!("material `{material}`: {what} `{texture}` must be an image texture, not a UDIM set"),
        ),
        Some(TextureDesc::Image { uv_rotation_deg, .. }) if *uv_rotation_deg != 0.0 => r.error(
            at.into(),
            format!("material `{material}`: {what} `{texture}` cannot have a uv rotation (colour and scalar inputs only)"),
        ),
        Some(TextureDesc::Image { .. }) => {}
    }
}

fn check_surface_maps(
    m: &MaterialDesc,
    at: &str,
    all: &[TextureDesc],
    index: &HashMap<&str, usize>,
    r: &mut Report,
) {
    let name = &m.name;
    if let Some(nm) = &m.normal_map {
        let a = format!("{at}/normal_map");
        check_map_texture(name, "normal map", &nm.texture, &format!("{a}/texture"), all, index, r);
        if !(nm.strength >= 0.0 && nm.strength.is_finite()) {
            r.error(
                format!("{a}/strength"),
                format!("material `{name}`: normal map strength {} must be finite and >= 0", nm.strength),
            );
        }
    }
    for (i, n) in m.nodes.iter().enumerate().filter(|(_, n)| n.kind == "normal_map") {
        let a = format!("{at}/nodes/{i}/params/texture");
        if index.contains_key(n.text("texture")) {
            check_map_texture(name, "normal map", n.text("texture"), &a, all, index, r);
        }
    }
    if let Some(d) = &m.displacement {
        let a = format!("{at}/displacement");
        check_map_texture(name, "displacement", &d.texture, &format!("{a}/texture"), all, index, r);
        if !d.midlevel.is_finite() {
            r.error(format!("{a}/midlevel"), format!("material `{name}`: midlevel must be finite"));
        }
        if !d.scale.is_finite() {
            r.error(format!("{a}/scale"), format!("material `{name}`: displacement scale must be finite"));
        }
        if d.max_triangles == Some(0) {
            r.error(
                format!("{a}/max_triangles"),
                format!("material `{name}`: max_triangles must be at least 1 (absent = the default budget)"),
            );
        }
    }
}

fn check_ior(ior: f32, at: &str, r: &mut Report) {
    if !(ior > 0.0 && ior.is_finite()) {
        r.error(at.into(), format!("index of refraction {ior} must be finite and > 0"));
    }
}

fn check_mesh(m: &MeshDesc, at: &str, r: &mut Report) {
    let name = &m.name;
    let nv = m.vertex_count();
    if !m.positions.len().is_multiple_of(3) {
        r.error(
            format!("{at}/positions"),
            format!("mesh `{name}`: positions length {} is not a multiple of 3", m.positions.len()),
        );
        return;
    }
    if !m.indices.len().is_multiple_of(3) || m.indices.is_empty() {
        r.error(
            format!("{at}/indices"),
            format!("mesh `{name}`: needs a non-zero multiple of 3 indices, got {}", m.indices.len()),
        );
        return;
    }
    if let Some((i, &bad)) = m.indices.iter().enumerate().find(|(_, ix)| **ix as usize >= nv) {
        r.error(
            format!("{at}/indices/{i}"),
            format!("mesh `{name}`: index {bad} out of range (mesh has {nv} vertices)"),
        );
        return;
    }
    if let Some(i) = m.positions.iter().position(|x| !x.is_finite()) {
        r.error(
            format!("{at}/positions/{i}"),
            format!("mesh `{name}`: vertex {} has a NaN or infinite coordinate", i / 3),
        );
    } else if let Some(i) = m.positions.iter().position(|x| x.abs() > MAX_COORDINATE) {
        r.error(
            format!("{at}/positions/{i}"),
            format!(
                "mesh `{name}`: vertex {} has coordinate {:e}, beyond covray's bound of {MAX_COORDINATE:e} scene units",
                i / 3,
                m.positions[i]
            ),
        );
    }
    let attr = |len: Option<usize>, per: usize, field: &str, r: &mut Report| {
        if let Some(len) = len
            && len != nv * per
        {
            r.error(
                format!("{at}/{field}"),
                format!("mesh `{name}`: {field} has {len} values, expected {} ({per} per vertex)", nv * per),
            );
        }
    };
    attr(m.normals.as_ref().map(Vec::len), 3, "normals", r);
    attr(m.uvs.as_ref().map(Vec::len), 2, "uvs", r);
    attr(m.tangents.as_ref().map(Vec::len), 4, "tangents", r);
    for (attr_name, values) in &m.attributes {
        let field = format!("attributes/{}", pointer_escape(attr_name));
        if values.len() != nv * 3 {
            r.error(
                format!("{at}/{field}"),
                format!(
                    "mesh `{name}`: attribute `{attr_name}` has {} values, expected {} (3 per vertex)",
                    values.len(),
                    nv * 3
                ),
            );
        } else if !finite(values) {
            r.error(
                format!("{at}/{field}"),
                format!("mesh `{name}`: attribute `{attr_name}` contains NaN/Inf values"),
            );
        }
    }
    for (field, v) in [("normals", &m.normals), ("uvs", &m.uvs), ("tangents", &m.tangents)] {
        if v.as_ref().is_some_and(|v| !finite(v)) {
            r.warn(
                format!("{at}/{field}"),
                format!(
                    "mesh `{name}`: {field} contain NaN/Inf; affected vertices fall back to geometric values"
                ),
            );
        }
    }
    if let Some(fm) = &m.face_materials
        && fm.len() != m.triangle_count()
    {
        r.error(
            format!("{at}/face_materials"),
            format!("mesh `{name}`: {} face materials for {} triangles", fm.len(), m.triangle_count()),
        );
    }
    let degenerate = degenerate_triangles(m);
    if degenerate > 0 {
        r.warn(
            at.into(),
            format!(
                "mesh `{name}`: {degenerate} degenerate (zero-area or non-finite) triangle(s) will be dropped"
            ),
        );
    }
}

/// Counts triangles with zero area or non-finite corners (the build drops them).
pub fn degenerate_triangles(m: &MeshDesc) -> usize {
    m.indices.chunks_exact(3).filter(|t| is_degenerate(m, t)).count()
}

/// True when a triangle has (relatively) zero area or a non-finite corner.
pub fn is_degenerate(m: &MeshDesc, tri: &[u32]) -> bool {
    let p = |i: u32| {
        let i = i as usize * 3;
        [m.positions[i] as f64, m.positions[i + 1] as f64, m.positions[i + 2] as f64]
    };
    let (a, b, c) = (p(tri[0]), p(tri[1]), p(tri[2]));
    let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let cr = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]];
    let area2: f64 = cr.iter().map(|x| x * x).sum();
    let l1: f64 = e1.iter().map(|x| x * x).sum();
    let l2: f64 = e2.iter().map(|x| x * x).sum();
    let scale = l1.max(l2);
    !(area2.is_finite() && scale.is_finite()) || area2 <= 1e-24 * scale * scale || scale == 0.0
}

fn check_instance(
    desc: &SceneDesc,
    inst: &InstanceDesc,
    at: &str,
    (meshes, radii): (&HashMap<&str, usize>, &[f64]),
    materials: &HashMap<&str, usize>,
    r: &mut Report,
) {
    let label = inst.name.as_deref().unwrap_or(&inst.mesh);
    let Some(&mi) = meshes.get(inst.mesh.as_str()) else {
        r.error(format!("{at}/mesh"), format!("instance `{label}`: unknown mesh `{}`", inst.mesh));
        return;
    };
    if inst.materials.is_empty() {
        r.error(format!("{at}/materials"), format!("instance `{label}`: needs at least one material"));
    }
    for (k, m) in inst.materials.iter().enumerate() {
        let Some(&mat) = materials.get(m.as_str()) else {
            r.error(format!("{at}/materials/{k}"), format!("instance `{label}`: unknown material `{m}`"));
            continue;
        };
        let md = &desc.materials[mat];
        if desc.meshes[mi].uvs.is_none() && (!md.normal_maps().is_empty() || md.displacement.is_some()) {
            r.warn(
                format!("{at}/materials/{k}"),
                format!(
                    "instance `{label}`: material `{m}` has a normal or height map but mesh `{}` has no uvs; \
                     the map is read at the triangles' barycentrics",
                    inst.mesh
                ),
            );
        }
    }
    if let Some(fm) = &desc.meshes[mi].face_materials
        && let Some(&max) = fm.iter().max()
        && max as usize >= inst.materials.len()
    {
        r.error(
            format!("{at}/materials"),
            format!(
                "instance `{label}`: mesh `{}` uses material slot {max} but only {} given",
                inst.mesh,
                inst.materials.len()
            ),
        );
    }
    let m = &inst.world_from_object;
    check_matrix(m, &format!("{at}/world_from_object"), r);
    let radius = radii[mi];
    // |world coordinate| ≤ Σ_j |m_ij| max|p| + |t_i|, row by row.
    let reach = (0..3)
        .map(|i| {
            (0..3).map(|j| (m[i * 4 + j] as f64).abs()).sum::<f64>() * radius + (m[i * 4 + 3] as f64).abs()
        })
        .fold(0.0f64, f64::max);
    if finite(m) && reach > MAX_COORDINATE as f64 {
        r.error(
            format!("{at}/world_from_object"),
            format!(
                "instance `{label}` places mesh `{}` up to {reach:.2e} scene units from the origin, beyond \
                 covray's bound of {MAX_COORDINATE:e}",
                inst.mesh
            ),
        );
    }
}

fn check_light(l: &LightDesc, at: &str, r: &mut Report) {
    let radius_ok = |radius: f32, r: &mut Report| {
        if !(radius.is_finite() && radius >= 0.0) {
            r.error(at.into(), format!("light radius must be finite and >= 0 (got {radius})"));
        }
    };
    let ok = match l {
        LightDesc::Point { position, intensity, radius, .. } => {
            radius_ok(*radius, r);
            finite(position) && non_negative(intensity)
        }
        LightDesc::Spot {
            position, direction, intensity, cone_angle_deg, cone_delta_deg, radius, ..
        } => {
            if !(*cone_angle_deg > 0.0 && *cone_angle_deg <= 180.0 && *cone_delta_deg >= 0.0) {
                r.error(
                    at.into(),
                    "spot light: cone_angle_deg must be in (0, 180] and cone_delta_deg >= 0".into(),
                );
            }
            radius_ok(*radius, r);
            finite(position) && non_negative(intensity) && nonzero(direction)
        }
        LightDesc::Distant { direction, irradiance, angle_deg } => {
            if !(*angle_deg >= 0.0 && *angle_deg < 180.0) {
                r.error(at.into(), format!("distant light: angle_deg must be in [0, 180) (got {angle_deg})"));
            }
            non_negative(irradiance) && nonzero(direction)
        }
    };
    if !ok {
        r.error(at.into(), "light has non-finite or negative values, or a zero direction".into());
        return;
    }
    let (power, position, radius): (&[f32], &[f32], f32) = match l {
        LightDesc::Point { position, intensity, radius, .. } => (intensity, position, *radius),
        LightDesc::Spot { position, intensity, radius, .. } => (intensity, position, *radius),
        LightDesc::Distant { irradiance, .. } => (irradiance, &[], 0.0),
    };
    if !bounded(power, MAX_RADIANCE) {
        r.error(at.into(), format!("light intensity {power:?} is beyond covray's bound of {MAX_RADIANCE:e}"));
    }
    if !bounded(position, MAX_COORDINATE) || radius > MAX_COORDINATE {
        r.error(
            at.into(),
            format!(
                "light position {position:?} or radius {radius} is beyond {MAX_COORDINATE:e} scene units"
            ),
        );
    }
}

fn nonzero(v: &[f32; 3]) -> bool {
    finite(v) && v.iter().any(|x| *x != 0.0)
}

fn check_world(w: &WorldDesc, textures: &HashMap<&str, usize>, r: &mut Report) {
    match w {
        WorldDesc::Constant { radiance } if !non_negative(radiance) || !bounded(radiance, MAX_RADIANCE) => r
            .error(
                "/world/radiance".into(),
                format!("radiance must be finite, >= 0 and <= {MAX_RADIANCE:e}"),
            ),
        WorldDesc::Environment { texture, strength, rotation_deg } => {
            if !textures.contains_key(texture.as_str()) {
                r.error("/world/texture".into(), format!("unknown texture `{texture}`"));
            }
            if !(*strength >= 0.0 && *strength <= MAX_RADIANCE && rotation_deg.is_finite()) {
                r.error(
                    "/world".into(),
                    format!("strength must be in [0, {MAX_RADIANCE:e}] and rotation finite"),
                );
            }
        }
        _ => {}
    }
}

/// A key as a JSON-pointer segment (RFC 6901: `~` as `~0`, `/` as `~1`).
fn pointer_escape(key: &str) -> String {
    key.replace('~', "~0").replace('/', "~1")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> SceneDesc {
        crate::from_json_str(
            r#"{
            "camera": {"fov_deg": 45},
            "materials": [{"name": "m", "bsdf": {"type": "diffuse", "reflectance": [0.5, 0.5, 0.5]}}],
            "meshes": [{"name": "quad", "positions": [0,0,0, 1,0,0, 1,1,0, 0,1,0], "indices": [0,1,2, 0,2,3]}],
            "instances": [{"mesh": "quad", "materials": ["m"]}]
        }"#,
        )
        .unwrap()
    }

    #[test]
    fn clean_scene_has_no_findings() {
        assert!(validate(&scene()).diagnostics.is_empty());
    }

    #[test]
    fn nan_vertex_is_an_error_naming_the_mesh() {
        let mut s = scene();
        s.meshes[0].positions[4] = f32::NAN;
        let rep = validate(&s);
        assert!(rep.has_errors());
        let e = rep.errors().next().unwrap();
        assert_eq!(e.at, "/meshes/0/positions/4");
        assert!(e.message.contains("`quad`") && e.message.contains("vertex 1"), "{e}");
    }

    #[test]
    fn geometry_placements_and_emitters_beyond_the_bounds_are_errors() {
        // Each of these crashed the BVH build or overflowed on its way to the film.
        let mut s = scene();
        s.meshes[0].positions[3] = 3.4e38;
        let rep = validate(&s);
        let e = rep.errors().next().unwrap();
        assert_eq!(e.at, "/meshes/0/positions/3");
        assert!(e.message.contains("beyond covray's bound"), "{e}");
        // A mesh of unit size scaled 1e30 (the positions are fine, the placement is not).
        let mut s = scene();
        s.instances[0].world_from_object[0] = 1e30;
        s.instances[0].world_from_object[5] = 1e30;
        s.instances[0].world_from_object[10] = 1e30;
        let rep = validate(&s);
        assert!(
            rep.errors().any(|e| e.at == "/instances/0/world_from_object" && e.message.contains("1.00e30")),
            "{rep}"
        );
        // At the bound itself the scene is fine.
        let mut s = scene();
        s.instances[0].world_from_object[3] = MAX_COORDINATE - 1.0e6;
        assert!(!validate(&s).has_errors(), "{}", validate(&s));
        let mut s = scene();
        s.materials[0].emission = Some(ColorInput::Rgb([1e30, 0.0, 0.0]));
        assert!(validate(&s).errors().any(|e| e.at == "/materials/0/emission"));
        s.materials[0].emission = Some(ColorInput::Rgb([1e9, 0.0, 0.0]));
        s.materials[0].emission_strength = 1e10;
        assert!(validate(&s).errors().any(|e| e.at == "/materials/0/emission"));
        s.materials[0].emission_strength = 1.0;
        assert!(!validate(&s).has_errors());
        s.lights.push(LightDesc::Distant {
            direction: [0.0, 0.0, 1.0],
            irradiance: [3.4e38; 3],
            angle_deg: 0.5,
        });
        s.lights.push(LightDesc::Point {
            position: [1e13, 0.0, 0.0],
            intensity: [1.0; 3],
            radius: 0.0,
            soft_falloff: false,
        });
        s.world = WorldDesc::Constant { radiance: [1e19, 0.0, 0.0] };
        let at: Vec<String> = validate(&s).errors().map(|e| e.at.clone()).collect();
        assert_eq!(at, ["/lights/0", "/lights/1", "/world/radiance"], "{at:?}");
    }

    #[test]
    fn out_of_range_index_is_an_error() {
        let mut s = scene();
        s.meshes[0].indices[5] = 99;
        let rep = validate(&s);
        assert!(rep.errors().any(|e| e.at == "/meshes/0/indices/5" && e.message.contains("99")));
    }

    #[test]
    fn degenerate_triangle_is_a_warning() {
        let mut s = scene();
        s.meshes[0].indices.extend([0, 1, 1]);
        let rep = validate(&s);
        assert!(!rep.has_errors());
        assert!(rep.warnings().any(|w| w.message.contains("1 degenerate")));
    }

    #[test]
    fn dangling_references_are_errors() {
        let mut s = scene();
        s.instances[0].materials[0] = "nope".into();
        s.instances.push(InstanceDesc {
            name: Some("/World/Obj".into()),
            mesh: "gone".into(),
            materials: vec!["m".into()],
            world_from_object: identity16(),
        });
        let rep = validate(&s);
        let msgs: Vec<String> = rep.errors().map(|e| e.to_string()).collect();
        assert!(msgs.iter().any(|m| m.contains("unknown material `nope`")), "{msgs:?}");
        assert!(
            msgs.iter().any(|m| m.contains("/World/Obj") && m.contains("unknown mesh `gone`")),
            "{msgs:?}"
        );
    }

    #[test]
    fn singular_transform_and_bad_ranges_are_errors() {
        let mut s = scene();
        s.instances[0].world_from_object[0] = 0.0;
        s.materials[0].bsdf = BsdfDesc::Conductor {
            roughness: FloatInput::Value(1.5),
            anisotropy: 0.0,
            fresnel: ConductorFresnel::Schlick(ColorInput::Grey(1.0)),
            multiscatter: false,
        };
        s.camera.fov_deg = 0.0;
        let rep = validate(&s);
        let at: Vec<&str> = rep.errors().map(|e| e.at.as_str()).collect();
        assert!(at.contains(&"/instances/0/world_from_object"), "{at:?}");
        assert!(at.contains(&"/materials/0/bsdf/roughness"), "{at:?}");
        assert!(at.contains(&"/camera/fov_deg"), "{at:?}");
    }

    #[test]
    fn surface_maps_are_checked_with_pointers() {
        let mut s = crate::from_json_str(
            r#"{
            "camera": {"fov_deg": 45},
            "textures": [
                {"type": "checker", "name": "chk", "color0": [0,0,0], "color1": [1,1,1], "checks": [2,2]},
                {"type": "image", "name": "nm", "source": {"path": "n.png"}, "color_space": "raw"}
            ],
            "materials": [{"name": "m", "bsdf": {"type": "diffuse", "reflectance": 0.5},
                "normal_map": {"texture": "nm", "strength": 0.5, "flip_y": true},
                "displacement": {"texture": "nm", "scale": 0.1}}]
        }"#,
        )
        .unwrap();
        assert!(validate(&s).diagnostics.is_empty(), "{}", validate(&s));
        let nm = s.materials[0].normal_map.as_mut().unwrap();
        nm.texture = "chk".into();
        nm.strength = f32::NAN;
        let d = s.materials[0].displacement.as_mut().unwrap();
        d.texture = "gone".into();
        d.midlevel = f32::INFINITY;
        d.max_triangles = Some(0);
        let rep = validate(&s);
        let at: Vec<&str> = rep.errors().map(|e| e.at.as_str()).collect();
        for want in [
            "/materials/0/normal_map/texture",
            "/materials/0/normal_map/strength",
            "/materials/0/displacement/texture",
            "/materials/0/displacement/midlevel",
            "/materials/0/displacement/max_triangles",
        ] {
            assert!(at.contains(&want), "{want} missing from {at:?}");
        }
        assert!(rep.errors().any(|e| e.message.contains("`m`") && e.message.contains("checker")), "{rep}");
        assert!(rep.errors().any(|e| e.message.contains("unknown displacement texture `gone`")), "{rep}");
    }

    #[test]
    fn duplicate_names_are_errors() {
        let mut s = scene();
        s.materials.push(s.materials[0].clone());
        assert!(validate(&s).errors().any(|e| e.at == "/materials/1/name"));
    }

    #[test]
    fn orthographic_camera_rules() {
        let mut s = scene();
        s.camera.projection = Projection::Orthographic;
        s.camera.fov_deg = 0.0; // unused by an orthographic camera
        s.camera.ortho_size = 3.0;
        assert_eq!(validate(&s).errors().count(), 0, "{}", validate(&s));
        s.integrator.kind = IntegratorKind::Bdpt;
        let r = validate(&s);
        let e = r.errors().find(|e| e.at == "/integrator/type").expect("bdpt refused");
        assert!(e.message.contains("orthographic"), "{}", e.message);
        s.integrator.kind = IntegratorKind::Cbdpt;
        let r = validate(&s);
        let e = r.errors().find(|e| e.at == "/integrator/type").expect("cbdpt refused");
        assert!(e.message.starts_with("cbdpt"), "{}", e.message);
        s.integrator.kind = IntegratorKind::Cpt;
        s.camera.ortho_size = 0.0;
        s.camera.lens_radius = 0.1;
        let at: Vec<String> = validate(&s).errors().map(|e| e.at.clone()).collect();
        assert!(
            at.contains(&"/camera/ortho_size".into()) && at.contains(&"/camera/lens_radius".into()),
            "{at:?}"
        );
    }

    #[test]
    fn udim_sets_are_checked_and_are_not_normal_maps() {
        let mut s = scene();
        let tile = |t: u32| UdimTile {
            tile: t,
            source: ImageSource::Inline { width: 1, height: 1, channels: 1, data: vec![0.5] },
        };
        s.textures.push(TextureDesc::Udim {
            name: "u".into(),
            tiles: vec![tile(1001), tile(1002), tile(1002), tile(999)],
            color_space: ColorSpace::Raw,
            filter: TexFilter::Ewa,
            missing: [0.0; 4],
            uv_scale: [1.0; 2],
            uv_rotation_deg: 0.0,
            uv_offset: [0.0; 2],
        });
        s.materials[0].normal_map = Some(NormalMapDesc {
            texture: "u".into(),
            strength: 1.0,
            flip_y: false,
            filtering: NormalFiltering::Lean,
        });
        let r = validate(&s);
        let at: Vec<&str> = r.errors().map(|e| e.at.as_str()).collect();
        assert!(at.contains(&"/textures/0/tiles/2/tile"), "{at:?}");
        assert!(at.contains(&"/textures/0/tiles/3/tile"), "{at:?}");
        assert!(r.errors().any(|e| e.message.contains("not a UDIM set")), "{r}");
        // Round trip through JSON.
        let back = crate::from_json_str(&crate::to_json_string(&s)).unwrap();
        assert_eq!(back.textures, s.textures);
    }
}
