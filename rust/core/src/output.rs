//! Writing developed films: one multi-layer OpenEXR file, and an sRGB PNG preview.
//!
//! EXR layout (stable API, see docs/aovs.md): one part, 32-bit float channels, ZIP
//! compression. The default layer (`beauty` unless the caller says otherwise) is written with
//! bare channel names `R G B A`, which Nuke shows as `rgba` and every single-layer viewer
//! shows as the image; every other pass is `<pass>.<channel>` (`albedo.R`, `normal.X`,
//! `depth.Z`, `footprint0.major`, …), at most four channels per pass. The header carries the
//! Rec.709 `chromaticities`, and for each pass `covray/<pass>/colorspace` (`lin_rec709` for
//! colour, `raw` for data a compositor must not colour-manage) and `covray/<pass>/units`,
//! plus any caller metadata (renderer settings) as string attributes.

use crate::film::Layer;
use covray_math::spectrum::linear_to_srgb;
use std::collections::HashSet;
use std::path::Path;

/// Why an output file could not be written.
#[derive(Debug)]
pub struct OutputError(pub String);

impl std::fmt::Display for OutputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for OutputError {}

/// The layer [`write_exr`] writes with bare channel names.
pub const DEFAULT_LAYER: &str = "beauty";

/// The most channels one pass may have (what every compositor maps onto one layer).
pub const MAX_CHANNELS: usize = 4;

/// What a pass holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PassKind {
    /// Scene-linear Rec.709 colour: view it through a display transform, grade it.
    Color,
    /// Numbers (vectors, distances, counts): a compositor must not colour-manage them.
    Data,
}

impl PassKind {
    /// The value of the `covray/<pass>/colorspace` attribute.
    pub fn colorspace(self) -> &'static str {
        match self {
            PassKind::Color => "lin_rec709",
            PassKind::Data => "raw",
        }
    }
}

/// What the writer knows about a pass name of DESIGN.md §4.
#[derive(Clone, Copy, Debug)]
pub struct PassInfo {
    /// Pass name.
    pub name: &'static str,
    /// Channel names, in order.
    pub channels: &'static [&'static str],
    /// Colour or data.
    pub kind: PassKind,
    /// What the numbers measure.
    pub units: &'static str,
}

/// Every pass covray produces or will produce, with its channels and units.
pub const PASSES: &[PassInfo] = &[
    PassInfo {
        name: "beauty",
        channels: &["R", "G", "B", "A"],
        kind: PassKind::Color,
        units: "RGB: radiance in the scene's radiance scale; A: fraction of camera rays that hit geometry",
    },
    PassInfo {
        name: "albedo",
        channels: &["R", "G", "B"],
        kind: PassKind::Color,
        units: "reflectance in [0, 1]",
    },
    PassInfo {
        name: "normal",
        channels: &["X", "Y", "Z"],
        kind: PassKind::Data,
        units: "world-space unit vector, Z up",
    },
    PassInfo {
        name: "depth",
        channels: &["Z"],
        kind: PassKind::Data,
        units: "scene units along the camera's view axis, 0 where nothing was hit",
    },
    PassInfo {
        name: "variance",
        channels: &["R", "G", "B"],
        kind: PassKind::Data,
        units: "radiance squared: variance of one sample's radiance",
    },
    PassInfo {
        name: "footprint0",
        channels: &["major", "minor", "angle"],
        kind: PassKind::Data,
        units: "major, minor: 1-sigma semi-axes in scene units; angle: radians in the hit's tangent frame",
    },
    PassInfo {
        name: "footprint1",
        channels: &["major", "minor", "angle"],
        kind: PassKind::Data,
        units: "major, minor: 1-sigma semi-axes in scene units; angle: radians in the hit's tangent frame",
    },
    PassInfo {
        name: "footprint_texels",
        channels: &["lod0", "lod1", "aniso"],
        kind: PassKind::Data,
        units: "lod0, lod1: log2 texels; aniso: major/minor ratio",
    },
    PassInfo {
        name: "filtered_depth",
        channels: &["X"],
        kind: PassKind::Data,
        units: "vertices per path where prefiltering changed the lookup",
    },
];

/// The known pass called `name`.
pub fn pass_info(name: &str) -> Option<&'static PassInfo> {
    PASSES.iter().find(|p| p.name == name)
}

/// Colour or data: a known pass says; an unknown one is colour when its channels are all of
/// `R G B A`, data otherwise.
pub fn pass_kind(name: &str, channels: &[&str]) -> PassKind {
    match pass_info(name) {
        Some(p) => p.kind,
        None if channels.iter().all(|c| matches!(*c, "R" | "G" | "B" | "A")) => PassKind::Color,
        None => PassKind::Data,
    }
}

/// Channel names for a pass of `count` channels: the known pass's first `count`, or for an
/// unknown pass `X`, `X Y`, `R G B`, `R G B A`. `None` when `count` is 0, above
/// [`MAX_CHANNELS`], or above what the known pass has.
pub fn default_channels(name: &str, count: usize) -> Option<&'static [&'static str]> {
    let names: &'static [&'static str] = match pass_info(name) {
        Some(p) => p.channels,
        None => match count {
            1 => &["X"],
            2 => &["X", "Y"],
            3 => &["R", "G", "B"],
            _ => &["R", "G", "B", "A"],
        },
    };
    (count >= 1 && count <= names.len()).then(|| &names[..count])
}

/// The EXR channel name of `channel` in `layer` as [`write_exr`] writes it.
pub fn exr_channel_name(layer: &str, channel: &str) -> String {
    if layer == DEFAULT_LAYER { channel.to_string() } else { format!("{layer}.{channel}") }
}

/// One pass to write: interleaved samples, `channels.len()` per pixel, row 0 at the top.
#[derive(Clone, Debug)]
pub struct ExrLayer<'a> {
    /// Pass name (no `.`).
    pub name: &'a str,
    /// Channel names (1 to 4, no `.`).
    pub channels: Vec<&'a str>,
    /// `width × height × channels` values.
    pub data: &'a [f32],
}

/// How [`write_exr_layers`] names and annotates the file.
#[derive(Clone, Debug, Default)]
pub struct ExrOptions<'a> {
    /// The pass written with bare channel names (`R G B A`); `None` prefixes every pass.
    pub default_layer: Option<&'a str>,
    /// Extra string attributes for the header (renderer settings, units of the scene, …).
    pub metadata: &'a [(String, String)],
}

/// Header attribute names the file structure owns; metadata may not use them.
const RESERVED_ATTRIBUTES: &[&str] = &[
    "channels",
    "compression",
    "dataWindow",
    "displayWindow",
    "lineOrder",
    "pixelAspectRatio",
    "screenWindowCenter",
    "screenWindowWidth",
    "chromaticities",
    "tiles",
    "type",
    "name",
    "version",
    "chunkCount",
    "view",
    "multiView",
];

fn latin1(what: &str, s: &str) -> Result<exr::prelude::Text, String> {
    exr::prelude::Text::new_or_none(s)
        .ok_or_else(|| format!("{what} {s:?} has characters outside Latin-1, which EXR cannot store"))
}

/// Checks what [`write_exr_layers`] would write: sizes, names, channel counts, metadata keys.
/// The message names the offending layer, channel or key.
pub fn check_exr_layers(
    width: u32,
    height: u32,
    layers: &[ExrLayer<'_>],
    opts: &ExrOptions<'_>,
) -> Result<(), String> {
    if width == 0 || height == 0 {
        return Err(format!("the image is {width}x{height}; both sides must be at least 1"));
    }
    if layers.is_empty() {
        return Err("no layers to write".into());
    }
    let n = width as usize * height as usize;
    let mut seen = HashSet::new();
    for layer in layers {
        let name = layer.name;
        if name.is_empty() || name.contains('.') {
            return Err(format!("layer name {name:?} must be non-empty and contain no '.'"));
        }
        if !seen.insert(name) {
            return Err(format!("layer {name} is given twice"));
        }
        let nc = layer.channels.len();
        if nc == 0 || nc > MAX_CHANNELS {
            return Err(format!("layer {name} has {nc} channels; a layer has 1 to {MAX_CHANNELS}"));
        }
        let mut seen_ch = HashSet::new();
        for ch in &layer.channels {
            if ch.is_empty() || ch.contains('.') {
                return Err(format!(
                    "layer {name}: channel name {ch:?} must be non-empty and contain no '.'"
                ));
            }
            if !seen_ch.insert(*ch) {
                return Err(format!("layer {name}: channel {ch} is given twice"));
            }
        }
        if layer.data.len() != n * nc {
            return Err(format!(
                "layer {name} has {} values; {width}x{height} pixels of {nc} channels need {}",
                layer.data.len(),
                n * nc
            ));
        }
    }
    for (k, v) in opts.metadata {
        if k.is_empty()
            || RESERVED_ATTRIBUTES.contains(&k.as_str())
            || k.starts_with("covray/") && k.ends_with("/colorspace")
        {
            return Err(format!("metadata key {k:?} is empty or a name the writer sets itself"));
        }
        latin1("metadata key", k)?;
        latin1("metadata value", v)?;
    }
    Ok(())
}

/// Writes `layers` (each `width × height`) to one EXR file with the naming and attributes of
/// the module documentation. Every argument is checked before the file is touched.
pub fn write_exr_layers(
    path: &Path,
    width: u32,
    height: u32,
    layers: &[ExrLayer<'_>],
    opts: &ExrOptions<'_>,
) -> Result<(), OutputError> {
    use exr::meta::attribute::{AttributeValue, Chromaticities};
    use exr::prelude::*;
    check_exr_layers(width, height, layers, opts)
        .map_err(|m| OutputError(format!("cannot write {}: {m}", path.display())))?;
    let mut channels = Vec::new();
    let mut attrs = std::collections::HashMap::new();
    let mut text_attr = |k: &str, v: &str| -> std::result::Result<(), OutputError> {
        let t = |s: &str| latin1("attribute", s).map_err(OutputError);
        attrs.insert(t(k)?, AttributeValue::Text(t(v)?));
        Ok(())
    };
    for layer in layers {
        let name = layer.name;
        let nc = layer.channels.len();
        let bare = opts.default_layer == Some(name);
        for (c, ch) in layer.channels.iter().enumerate() {
            let full = if bare { ch.to_string() } else { format!("{name}.{ch}") };
            let samples: Vec<f32> = layer.data.iter().skip(c).step_by(nc).copied().collect();
            let full = latin1("channel name", &full).map_err(OutputError)?;
            channels.push(AnyChannel::new(full, FlatSamples::F32(samples)));
        }
        let kind = pass_kind(name, &layer.channels);
        text_attr(&format!("covray/{name}/colorspace"), kind.colorspace())?;
        if let Some(p) = pass_info(name) {
            text_attr(&format!("covray/{name}/units"), p.units)?;
        }
    }
    if let Some(d) = opts.default_layer.filter(|d| layers.iter().any(|l| l.name == *d)) {
        text_attr("covray/default_layer", d)?;
    }
    text_attr("covray/version", env!("CARGO_PKG_VERSION"))?;
    for (k, v) in opts.metadata {
        text_attr(k, v)?;
    }
    let size = (width as usize, height as usize);
    let layer_attrs = LayerAttributes { other: attrs, ..LayerAttributes::default() };
    let layer = exr::image::Layer::new(
        size,
        layer_attrs,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels.into()),
    );
    let mut image_attrs = ImageAttributes::new(IntegerBounds::from_dimensions(size));
    image_attrs.chromaticities = Some(Chromaticities {
        red: Vec2(0.64, 0.33),
        green: Vec2(0.30, 0.60),
        blue: Vec2(0.15, 0.06),
        white: Vec2(0.3127, 0.3290),
    });
    Image::new(image_attrs, layer)
        .write()
        .to_file(path)
        .map_err(|e| OutputError(format!("cannot write {}: {e}", path.display())))
}

/// Writes a developed film's `layers` (each `width × height`) to one EXR file, `beauty` as
/// the default layer, with `metadata` in the header.
pub fn write_exr_with(
    path: &Path,
    width: u32,
    height: u32,
    layers: &[Layer],
    metadata: &[(String, String)],
) -> Result<(), OutputError> {
    let layers: Vec<ExrLayer<'_>> = layers
        .iter()
        .map(|l| ExrLayer { name: l.name, channels: l.channels.to_vec(), data: &l.data })
        .collect();
    write_exr_layers(
        path,
        width,
        height,
        &layers,
        &ExrOptions { default_layer: Some(DEFAULT_LAYER), metadata },
    )
}

/// Writes `layers` (each `width × height`) to one EXR file, `beauty` as the default layer.
pub fn write_exr(path: &Path, width: u32, height: u32, layers: &[Layer]) -> Result<(), OutputError> {
    write_exr_with(path, width, height, layers, &[])
}

/// Writes an 8-bit sRGB PNG of an RGB(A) layer, scaled by `exposure` and clamped.
pub fn write_png_preview(
    path: &Path,
    width: u32,
    height: u32,
    layer: &Layer,
    exposure: f32,
) -> Result<(), OutputError> {
    let nc = layer.channels.len();
    let mut px = Vec::with_capacity((width * height * 3) as usize);
    for p in layer.data.chunks_exact(nc) {
        for &v in &p[..3] {
            let v = if v.is_finite() { (v * exposure).clamp(0.0, 1.0) } else { 0.0 };
            px.push((linear_to_srgb(v) * 255.0 + 0.5) as u8);
        }
    }
    image::save_buffer(path, &px, width, height, image::ColorType::Rgb8)
        .map_err(|e| OutputError(format!("cannot write {}: {e}", path.display())))
}

/// Reads the RGB channels of an EXR layer written by [`write_exr`] (or any EXR with those
/// channel names: `<layer>.R G B`, or bare `R G B` for [`DEFAULT_LAYER`]): returns
/// (width, height, interleaved RGB).
pub fn read_exr_rgb(path: &Path, layer: &str) -> Result<(u32, u32, Vec<f32>), OutputError> {
    use exr::prelude::*;
    let err = |e: &dyn std::fmt::Display| OutputError(format!("cannot read {}: {e}", path.display()));
    let img = read_all_flat_layers_from_file(path).map_err(|e| err(&e))?;
    let part = img.layer_data.first().ok_or_else(|| err(&"no layers"))?;
    let (w, h) = (part.size.0, part.size.1);
    let mut out = vec![0.0f32; w * h * 3];
    for (c, ch) in ["R", "G", "B"].iter().enumerate() {
        let dotted = format!("{layer}.{ch}");
        let find = |name: &str| part.channel_data.list.iter().find(|x| x.name.to_string() == name);
        let chan = find(&dotted)
            .or_else(|| if layer == DEFAULT_LAYER { find(ch) } else { None })
            .ok_or_else(|| err(&format!("no channel {dotted}")))?;
        for (i, v) in chan.sample_data.values_as_f32().enumerate() {
            out[i * 3 + c] = v;
        }
    }
    Ok((w as u32, h as u32, out))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::film::Layer;
    use exr::meta::attribute::AttributeValue;
    use exr::prelude::{FlatSamples, Text, read_all_flat_layers_from_file};

    fn tmp(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("covray-output-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    fn film_layers(w: usize, h: usize) -> Vec<Layer> {
        let n = w * h;
        let ramp = |nc: usize, k: f32| (0..n * nc).map(|i| i as f32 * k).collect::<Vec<f32>>();
        vec![
            Layer { name: "beauty", channels: &["R", "G", "B", "A"], data: ramp(4, 0.5) },
            Layer { name: "normal", channels: &["X", "Y", "Z"], data: ramp(3, -1.0) },
            Layer { name: "depth", channels: &["Z"], data: ramp(1, 2.0) },
            Layer { name: "footprint0", channels: &["major", "minor", "angle"], data: ramp(3, 0.25) },
        ]
    }

    fn text(img: &exr::image::FlatImage, key: &str) -> Option<String> {
        match img.layer_data[0].attributes.other.get(&Text::new_or_panic(key)) {
            Some(AttributeValue::Text(t)) => Some(t.to_string()),
            _ => None,
        }
    }

    #[test]
    fn layers_channels_values_and_attributes_round_trip() {
        let (w, h) = (5usize, 3usize);
        let layers = film_layers(w, h);
        let path = tmp("round_trip.exr");
        let meta = vec![("covray/integrator".to_string(), "pt".to_string())];
        write_exr_with(&path, w as u32, h as u32, &layers, &meta).unwrap();
        let img = read_all_flat_layers_from_file(&path).unwrap();
        let part = &img.layer_data[0];
        assert_eq!((part.size.0, part.size.1), (w, h));
        let mut names: Vec<String> = part.channel_data.list.iter().map(|c| c.name.to_string()).collect();
        names.sort();
        let mut want = vec![
            "A",
            "B",
            "G",
            "R",
            "depth.Z",
            "footprint0.angle",
            "footprint0.major",
            "footprint0.minor",
            "normal.X",
            "normal.Y",
            "normal.Z",
        ];
        want.sort();
        assert_eq!(names, want);
        for layer in &layers {
            let nc = layer.channels.len();
            for (c, ch) in layer.channels.iter().enumerate() {
                let name = exr_channel_name(layer.name, ch);
                let chan = part.channel_data.list.iter().find(|x| x.name.to_string() == name).unwrap();
                assert!(matches!(chan.sample_data, FlatSamples::F32(_)), "{name} is not f32");
                let got: Vec<f32> = chan.sample_data.values_as_f32().collect();
                let expect: Vec<f32> = layer.data.iter().skip(c).step_by(nc).copied().collect();
                assert_eq!(got, expect, "{name}");
            }
        }
        assert_eq!(text(&img, "covray/beauty/colorspace").as_deref(), Some("lin_rec709"));
        assert_eq!(text(&img, "covray/normal/colorspace").as_deref(), Some("raw"));
        assert_eq!(text(&img, "covray/footprint0/colorspace").as_deref(), Some("raw"));
        assert!(text(&img, "covray/footprint0/units").unwrap().contains("radians"));
        assert_eq!(text(&img, "covray/default_layer").as_deref(), Some("beauty"));
        assert_eq!(text(&img, "covray/integrator").as_deref(), Some("pt"));
        let chroma = img.attributes.chromaticities.expect("chromaticities");
        assert!((chroma.white.0 - 0.3127).abs() < 1e-6 && (chroma.red.0 - 0.64).abs() < 1e-6);
        // The RGB reader finds the bare default layer and a dotted one.
        let (rw, rh, rgb) = read_exr_rgb(&path, "beauty").unwrap();
        assert_eq!((rw, rh), (w as u32, h as u32));
        assert_eq!(&rgb[..6], &[0.0, 0.5, 1.0, 2.0, 2.5, 3.0]);
        assert!(read_exr_rgb(&path, "normal").is_err());
    }

    #[test]
    fn no_default_layer_prefixes_every_pass() {
        let data = vec![1.0f32; 4 * 2 * 2];
        let layers = [ExrLayer { name: "beauty", channels: vec!["R", "G", "B", "A"], data: &data }];
        let path = tmp("prefixed.exr");
        write_exr_layers(&path, 2, 2, &layers, &ExrOptions::default()).unwrap();
        let img = read_all_flat_layers_from_file(&path).unwrap();
        let names: Vec<String> =
            img.layer_data[0].channel_data.list.iter().map(|c| c.name.to_string()).collect();
        assert_eq!(names, ["beauty.A", "beauty.B", "beauty.G", "beauty.R"]);
        assert!(text(&img, "covray/default_layer").is_none());
        assert_eq!(read_exr_rgb(&path, "beauty").unwrap().2, vec![1.0; 12]);
    }

    #[test]
    fn bad_layers_and_metadata_are_errors_naming_the_problem_and_write_nothing() {
        let d4 = vec![0.0f32; 4];
        let d5 = vec![0.0f32; 5];
        let one = |name, channels: Vec<&'static str>, data| vec![ExrLayer { name, channels, data }];
        type Case<'a> = (Vec<ExrLayer<'a>>, Vec<(String, String)>, &'a str);
        let cases: Vec<Case<'_>> = vec![
            (one("big", vec!["a", "b", "c", "d", "e"], &d5), vec![], "5 channels"),
            (one("x", vec!["R"], &d5), vec![], "has 5 values"),
            (one("a.b", vec!["R"], &d4), vec![], "contain no '.'"),
            (one("x", vec!["R", "R"], &d4), vec![], "given twice"),
            (one("x", vec!["R"], &d4), vec![("channels".into(), "x".into())], "sets itself"),
            (one("x", vec!["R"], &d4), vec![("k".into(), "\u{263a}".into())], "Latin-1"),
            (vec![], vec![], "no layers"),
        ];
        for (i, (layers, meta, want)) in cases.iter().enumerate() {
            let path = tmp(&format!("bad{i}.exr"));
            let opts = ExrOptions { default_layer: None, metadata: meta };
            let e = write_exr_layers(&path, 2, 2, layers, &opts).unwrap_err().0;
            assert!(e.contains(want), "case {i}: {e}");
            assert!(!path.exists(), "case {i} wrote a file");
        }
    }

    #[test]
    fn default_channel_names() {
        assert_eq!(default_channels("beauty", 3), Some(&["R", "G", "B"][..]));
        assert_eq!(default_channels("footprint_texels", 3), Some(&["lod0", "lod1", "aniso"][..]));
        assert_eq!(default_channels("depth", 2), None);
        assert_eq!(default_channels("mask", 1), Some(&["X"][..]));
        assert_eq!(default_channels("mask", 5), None);
        assert_eq!(pass_kind("mask", &["R", "G", "B"]), PassKind::Color);
        assert_eq!(pass_kind("mask", &["X"]), PassKind::Data);
        assert_eq!(pass_kind("variance", &["R", "G", "B"]), PassKind::Data);
    }
}
