//! Writing developed films: one multi-layer OpenEXR file, and an sRGB PNG preview.
//!
//! EXR layout (stable API, see docs/aovs.md): a single part whose default layer `R G B A` is
//! `beauty`, and every other pass as channels `<pass>.<channel>` (`albedo.R`, `normal.X`,
//! `depth.Z`, `variance.R`, …), 32-bit float, ZIP compression.

use crate::film::Layer;
use covray_math::spectrum::linear_to_srgb;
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

/// The EXR channel name of `channel` in `layer`.
pub fn exr_channel_name(layer: &str, channel: &str) -> String {
    if layer == "beauty" { channel.to_string() } else { format!("{layer}.{channel}") }
}

/// Writes `layers` (each `width × height`) to one EXR file.
pub fn write_exr(path: &Path, width: u32, height: u32, layers: &[Layer]) -> Result<(), OutputError> {
    use exr::prelude::*;
    let n = (width * height) as usize;
    let mut channels = Vec::new();
    for layer in layers {
        let nc = layer.channels.len();
        assert_eq!(layer.data.len(), n * nc, "layer {} has the wrong size", layer.name);
        for (c, ch) in layer.channels.iter().enumerate() {
            let samples: Vec<f32> = layer.data.iter().skip(c).step_by(nc).copied().collect();
            channels
                .push(AnyChannel::new(exr_channel_name(layer.name, ch).as_str(), FlatSamples::F32(samples)));
        }
    }
    let image = Image::from_layer(exr::image::Layer::new(
        (width as usize, height as usize),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels.into()),
    ));
    image.write().to_file(path).map_err(|e| OutputError(format!("cannot write {}: {e}", path.display())))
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
/// channel names): returns (width, height, interleaved RGB).
pub fn read_exr_rgb(path: &Path, layer: &str) -> Result<(u32, u32, Vec<f32>), OutputError> {
    use exr::prelude::*;
    let err = |e: &dyn std::fmt::Display| OutputError(format!("cannot read {}: {e}", path.display()));
    let img = read_all_flat_layers_from_file(path).map_err(|e| err(&e))?;
    let part = img.layer_data.first().ok_or_else(|| err(&"no layers"))?;
    let (w, h) = (part.size.0, part.size.1);
    let mut out = vec![0.0f32; w * h * 3];
    for (c, ch) in ["R", "G", "B"].iter().enumerate() {
        let name = exr_channel_name(layer, ch);
        let chan = part
            .channel_data
            .list
            .iter()
            .find(|x| x.name.to_string() == name)
            .ok_or_else(|| err(&format!("no channel {name}")))?;
        for (i, v) in chan.sample_data.values_as_f32().enumerate() {
            out[i * 3 + c] = v;
        }
    }
    Ok((w as u32, h as u32, out))
}
