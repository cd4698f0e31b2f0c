//! Images in linear float, decoded once at scene build, and their point lookups.
//!
//! Texels are decoded to linear values *before* any lookup or filtering (sRGB EOTF for colour
//! data, raw for data maps): filtering encoded values darkens high-contrast detail.

use covray_math::Vec2;
use covray_math::spectrum::srgb_to_linear;
use covray_scene::{ColorSpace, WrapMode};
use std::path::Path;

/// Largest |texel| kept: the SceneDesc's radiance bound ([`covray_scene::MAX_RADIANCE`]).
pub const MAX_TEXEL: f32 = covray_scene::MAX_RADIANCE;

/// A linear float image, row 0 at the top, 1, 3 or 4 channels per texel.
#[derive(Clone, Debug)]
pub struct Image {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Channels per texel.
    pub channels: u32,
    /// Row-major texels.
    pub data: Vec<f32>,
}

/// Why an image could not be read.
#[derive(Debug)]
pub struct ImageError(pub String);

impl std::fmt::Display for ImageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ImageError {}

impl Image {
    /// Wraps decoded texels; non-finite texels become 0, texels beyond ±[`MAX_TEXEL`] are
    /// clamped to it, and the count of both is returned.
    pub fn from_linear(width: u32, height: u32, channels: u32, mut data: Vec<f32>) -> (Image, usize) {
        let mut bad = 0;
        for v in &mut data {
            if !v.is_finite() {
                *v = 0.0;
                bad += 1;
            } else if v.abs() > MAX_TEXEL {
                // A texel's filtered sums and a path's throughput must stay finite (a 3.4e38
                // texel made an infinite albedo pass).
                *v = v.clamp(-MAX_TEXEL, MAX_TEXEL);
                bad += 1;
            }
        }
        (Image { width, height, channels, data }, bad)
    }

    /// Decodes texels given in the file's encoding.
    pub fn decode(width: u32, height: u32, channels: u32, data: Vec<f32>, cs: ColorSpace) -> (Image, usize) {
        let (mut img, bad) = Image::from_linear(width, height, channels, data);
        if cs == ColorSpace::Srgb {
            let c = channels as usize;
            for (i, v) in img.data.iter_mut().enumerate() {
                // Alpha is never encoded.
                if c != 4 || i % 4 != 3 {
                    *v = srgb_to_linear(*v);
                }
            }
        }
        (img, bad)
    }

    /// Reads PNG, JPEG, TIFF, HDR or EXR. 8- and 16-bit files are normalized to [0, 1] and
    /// decoded with `cs`; float files (EXR, HDR) are taken as linear unless `cs` is `Srgb`
    /// *and* the file is integer-valued.
    pub fn load(path: &Path, cs: ColorSpace) -> Result<(Image, usize), ImageError> {
        let (img, is_float) = Image::read(path)?;
        let cs = if is_float && cs == ColorSpace::Srgb { ColorSpace::Linear } else { cs };
        Ok(Image::decode(img.width, img.height, img.channels, img.data, cs))
    }

    /// Reads a file's texels as stored (8- and 16-bit normalized to [0, 1], no decode, non-finite
    /// values kept), for data maps whose readers treat bad texels themselves. Returns the image
    /// and whether the file holds floats.
    pub fn read(path: &Path) -> Result<(Image, bool), ImageError> {
        let err =
            |e: &dyn std::fmt::Display| ImageError(format!("cannot read image {}: {e}", path.display()));
        let img = ::image::ImageReader::open(path)
            .map_err(|e| err(&e))?
            .with_guessed_format()
            .map_err(|e| err(&e))?
            .decode()
            .map_err(|e| err(&e))?;
        let is_float = matches!(img.color(), ::image::ColorType::Rgb32F | ::image::ColorType::Rgba32F);
        let (w, h) = (img.width(), img.height());
        if w == 0 || h == 0 {
            return Err(ImageError(format!("image {} has zero size", path.display())));
        }
        let (channels, data): (u32, Vec<f32>) = match img.color().channel_count() {
            1 | 2 => (1, img.to_luma32f().into_raw()),
            3 => (3, img.to_rgb32f().into_raw()),
            _ => (4, img.to_rgba32f().into_raw()),
        };
        Ok((Image { width: w, height: h, channels, data }, is_float))
    }

    /// Texel (x, y) as RGBA; single-channel images replicate, alpha defaults to 1.
    #[inline(always)]
    pub fn texel(&self, x: u32, y: u32) -> [f32; 4] {
        let c = self.channels as usize;
        let i = (y as usize * self.width as usize + x as usize) * c;
        let d = &self.data[i..i + c];
        match c {
            1 => [d[0], d[0], d[0], 1.0],
            3 => [d[0], d[1], d[2], 1.0],
            _ => [d[0], d[1], d[2], d[3]],
        }
    }

    /// Texel (x, y) as RGBA, or a black texel (zero in the stored channels, alpha 1 when none
    /// is stored) where `black` wrapping put the index outside the image.
    #[inline(always)]
    fn texel_or_black(&self, x: Option<u32>, y: Option<u32>) -> [f32; 4] {
        match (x, y) {
            (Some(x), Some(y)) => self.texel(x, y),
            _ if self.channels == 4 => [0.0; 4],
            _ => [0.0, 0.0, 0.0, 1.0],
        }
    }

    /// [`Image::texel_n`], or zeros outside the image (`black` wrapping).
    #[inline(always)]
    fn texel_n_or_black<const C: usize>(&self, x: Option<u32>, y: Option<u32>) -> [f32; C] {
        match (x, y) {
            (Some(x), Some(y)) => self.texel_n(x, y),
            _ => [0.0; C],
        }
    }

    /// Maps a uv coordinate to continuous texel coordinates (row 0 at the top, v = 0 at the bottom).
    #[inline(always)]
    fn to_texel_space(&self, st: Vec2) -> Vec2 {
        Vec2::new(st.x * self.width as f32, (1.0 - st.y) * self.height as f32)
    }

    /// The texel under `st`; `wrap` is per axis (u, v).
    #[inline]
    pub fn nearest(&self, st: Vec2, wrap: [WrapMode; 2]) -> [f32; 4] {
        let t = self.to_texel_space(st);
        let x = fetch_index(t.x.floor() as i64, self.width, wrap[0]);
        let y = fetch_index(t.y.floor() as i64, self.height, wrap[1]);
        self.texel_or_black(x, y)
    }

    /// Bilinear interpolation of the four texels around `st`; `wrap` is per axis (u, v).
    #[inline]
    pub fn bilinear(&self, st: Vec2, wrap: [WrapMode; 2]) -> [f32; 4] {
        let t = self.to_texel_space(st) - Vec2::splat(0.5);
        let (fx, fy) = (t.x.floor(), t.y.floor());
        let (dx, dy) = (t.x - fx, t.y - fy);
        let (x0, y0) = (fx as i64, fy as i64);
        let xs = [fetch_index(x0, self.width, wrap[0]), fetch_index(x0 + 1, self.width, wrap[0])];
        let ys = [fetch_index(y0, self.height, wrap[1]), fetch_index(y0 + 1, self.height, wrap[1])];
        let w = [(1.0 - dx) * (1.0 - dy), dx * (1.0 - dy), (1.0 - dx) * dy, dx * dy];
        let mut out = [0.0f32; 4];
        for (k, &(x, y)) in
            [(xs[0], ys[0]), (xs[1], ys[0]), (xs[0], ys[1]), (xs[1], ys[1])].iter().enumerate()
        {
            let v = self.texel_or_black(x, y);
            for c in 0..4 {
                out[c] += w[k] * v[c];
            }
        }
        out
    }

    /// The first `C` channels of texel (x, y), for images of any channel count ≥ `C` (the
    /// slope-moment images have five).
    #[inline(always)]
    pub fn texel_n<const C: usize>(&self, x: u32, y: u32) -> [f32; C] {
        let i = (y as usize * self.width as usize + x as usize) * self.channels as usize;
        std::array::from_fn(|k| self.data[i + k])
    }

    /// [`Image::nearest`] for the first `C` channels.
    #[inline]
    pub fn nearest_n<const C: usize>(&self, st: Vec2, wrap: [WrapMode; 2]) -> [f32; C] {
        let t = self.to_texel_space(st);
        let x = fetch_index(t.x.floor() as i64, self.width, wrap[0]);
        let y = fetch_index(t.y.floor() as i64, self.height, wrap[1]);
        self.texel_n_or_black(x, y)
    }

    /// [`Image::bilinear`] for the first `C` channels.
    #[inline]
    pub fn bilinear_n<const C: usize>(&self, st: Vec2, wrap: [WrapMode; 2]) -> [f32; C] {
        let t = self.to_texel_space(st) - Vec2::splat(0.5);
        let (fx, fy) = (t.x.floor(), t.y.floor());
        let (dx, dy) = (t.x - fx, t.y - fy);
        let (x0, y0) = (fx as i64, fy as i64);
        let xs = [fetch_index(x0, self.width, wrap[0]), fetch_index(x0 + 1, self.width, wrap[0])];
        let ys = [fetch_index(y0, self.height, wrap[1]), fetch_index(y0 + 1, self.height, wrap[1])];
        let w = [(1.0 - dx) * (1.0 - dy), dx * (1.0 - dy), (1.0 - dx) * dy, dx * dy];
        let mut out = [0.0f32; C];
        for (k, &(x, y)) in
            [(xs[0], ys[0]), (xs[1], ys[0]), (xs[0], ys[1]), (xs[1], ys[1])].iter().enumerate()
        {
            let v = self.texel_n_or_black::<C>(x, y);
            for c in 0..C {
                out[c] += w[k] * v[c];
            }
        }
        out
    }

    /// Luminance of every texel, row-major (for importance sampling).
    pub fn luminance_texels(&self) -> Vec<f32> {
        (0..self.height)
            .flat_map(|y| (0..self.width).map(move |x| (x, y)))
            .map(|(x, y)| {
                let t = self.texel(x, y);
                covray_math::spectrum::luminance(covray_math::Rgb::new(t[0], t[1], t[2])).max(0.0)
            })
            .collect()
    }
}

/// Texel index `i` wrapped into `0..n`; `black` clamps here (readers of raw texels), and
/// [`fetch_index`] is the lookup form that knows the texel is black.
#[inline(always)]
pub(super) fn wrap_index(i: i64, n: u32, wrap: WrapMode) -> u32 {
    let n = n as i64;
    let j = match wrap {
        WrapMode::Repeat => i.rem_euclid(n),
        WrapMode::Clamp | WrapMode::Black => i.clamp(0, n - 1),
        WrapMode::Mirror => {
            let m = i.rem_euclid(2 * n);
            if m < n { m } else { 2 * n - 1 - m }
        }
    };
    j as u32
}

/// The texel a lookup reads at index `i`: `None` for a black texel (`black` wrapping outside
/// `0..n`).
#[inline(always)]
pub(super) fn fetch_index(i: i64, n: u32, wrap: WrapMode) -> Option<u32> {
    if wrap == WrapMode::Black && !(0..n as i64).contains(&i) { None } else { Some(wrap_index(i, n, wrap)) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp() -> Image {
        // 4x2, one channel: value = x + 10 y (row 0 at the top).
        let data = (0..8).map(|i| (i % 4) as f32 + 10.0 * (i / 4) as f32).collect();
        Image::from_linear(4, 2, 1, data).0
    }

    #[test]
    fn v_zero_is_the_bottom_row() {
        let img = ramp();
        assert_eq!(img.nearest(Vec2::new(0.1, 0.1), [WrapMode::Clamp; 2])[0], 10.0);
        assert_eq!(img.nearest(Vec2::new(0.1, 0.9), [WrapMode::Clamp; 2])[0], 0.0);
    }

    #[test]
    fn wrap_modes() {
        assert_eq!(wrap_index(-1, 4, WrapMode::Repeat), 3);
        assert_eq!(wrap_index(-1, 4, WrapMode::Clamp), 0);
        assert_eq!(wrap_index(-1, 4, WrapMode::Mirror), 0);
        assert_eq!(wrap_index(5, 4, WrapMode::Mirror), 2);
    }

    #[test]
    fn black_wrap_is_zero_outside_and_blends_at_the_border() {
        let img = ramp();
        let w = [WrapMode::Black, WrapMode::Clamp];
        assert_eq!(img.nearest(Vec2::new(-0.1, 0.9), w), [0.0, 0.0, 0.0, 1.0]);
        assert_eq!(img.nearest(Vec2::new(1.1, 0.9), w)[0], 0.0);
        // v is clamped: far below the image still reads the bottom row.
        assert_eq!(img.nearest(Vec2::new(0.1, -3.0), w)[0], 10.0);
        // On the left border of the top row (texel 0 = 0 ... texel 3 = 3), half outside.
        let v = img.bilinear(Vec2::new(1.0, 0.75), w)[0];
        assert!((v - 1.5).abs() < 1e-6, "{v}");
        let v = img.bilinear_n::<1>(Vec2::new(1.0, 0.25), w)[0];
        assert!((v - 6.5).abs() < 1e-6, "{v}");
    }

    #[test]
    fn bilinear_interpolates_between_texel_centres() {
        let img = ramp();
        // Halfway between texel centres x=1 and x=2 on the top row.
        let v = img.bilinear(Vec2::new(0.5, 0.75), [WrapMode::Clamp; 2])[0];
        assert!((v - 1.5).abs() < 1e-5, "{v}");
    }

    #[test]
    fn non_finite_texels_are_zeroed_and_counted() {
        let (img, bad) = Image::from_linear(2, 1, 1, vec![f32::NAN, 1.0]);
        assert_eq!(bad, 1);
        assert_eq!(img.data, vec![0.0, 1.0]);
    }

    #[test]
    fn srgb_decode_skips_alpha() {
        let (img, _) = Image::decode(1, 1, 4, vec![0.5, 0.5, 0.5, 0.5], ColorSpace::Srgb);
        assert!((img.data[0] - 0.214).abs() < 1e-3 && img.data[3] == 0.5);
    }
}
