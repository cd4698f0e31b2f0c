//! Linear RGB radiometry.
//!
//! covray renders in linear Rec.709/sRGB primaries (the working space of Blender's default
//! config and of UsdPreviewSurface's `lin_rec709`); conversion to display encodings happens only
//! when writing previews.

use glam::Vec3;

/// Linear RGB radiance, reflectance or throughput. A plain `Vec3` so glam's arithmetic applies.
pub type Rgb = Vec3;

/// Rec.709 luminance weights (ITU-R BT.709), used for Russian roulette and light power.
pub const LUMINANCE: Vec3 = Vec3::new(0.212_671, 0.715_160, 0.072_169);

/// Luminance of a linear RGB value.
#[inline(always)]
pub fn luminance(c: Rgb) -> f32 {
    c.dot(LUMINANCE)
}

/// The sRGB electro-optical transfer function (IEC 61966-2-1): encoded [0,1] → linear.
#[inline]
pub fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 { v / 12.92 } else { ((v + 0.055) / 1.055).powf(2.4) }
}

/// Inverse of [`srgb_to_linear`]: linear → encoded, for PNG previews.
#[inline]
pub fn linear_to_srgb(v: f32) -> f32 {
    if v <= 0.003_130_8 { 12.92 * v } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 }
}

/// True when every channel is finite.
#[inline(always)]
pub fn is_finite(c: Rgb) -> bool {
    c.is_finite()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trip() {
        for i in 0..=100 {
            let v = i as f32 / 100.0;
            assert!((linear_to_srgb(srgb_to_linear(v)) - v).abs() < 1e-5);
        }
        // Mid-grey: encoded 0.5 is linear 0.214.
        assert!((srgb_to_linear(0.5) - 0.214_041).abs() < 1e-5);
    }
}
