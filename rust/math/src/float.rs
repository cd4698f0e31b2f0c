//! Floating-point bounds and every named tolerance of the renderer.
//!
//! Error bounds follow pbrt-v4 (Pharr, Jakob, Humphreys, *Physically Based Rendering*, 4th ed.,
//! §6.8 "Managing Rounding Error"): `gamma(n)` bounds the relative error of `n` chained f32
//! operations, and ray origins are moved off surfaces by their computed error bound with
//! `next_float_up`/`next_float_down`, never by a global epsilon.

/// Machine epsilon for f32 as used by pbrt: half an ulp of 1.
pub const MACHINE_EPSILON: f32 = f32::EPSILON * 0.5;

/// γ(n) = nε / (1 − nε), the relative error bound of n rounded f32 operations (pbrt-v4 Eq. 6.6).
#[inline(always)]
pub const fn gamma(n: i32) -> f32 {
    let ne = n as f32 * MACHINE_EPSILON;
    ne / (1.0 - ne)
}

/// The next representable f32 above `v` (identity for +∞ and NaN).
#[inline]
pub fn next_float_up(v: f32) -> f32 {
    if v.is_infinite() && v > 0.0 || v.is_nan() {
        return v;
    }
    let v = if v == -0.0 { 0.0 } else { v };
    let bits = v.to_bits();
    let bits = if v >= 0.0 { bits + 1 } else { bits - 1 };
    f32::from_bits(bits)
}

/// The next representable f32 below `v` (identity for −∞ and NaN).
#[inline]
pub fn next_float_down(v: f32) -> f32 {
    if v.is_infinite() && v < 0.0 || v.is_nan() {
        return v;
    }
    let v = if v == 0.0 { -0.0 } else { v };
    let bits = v.to_bits();
    let bits = if v > 0.0 { bits - 1 } else { bits + 1 };
    f32::from_bits(bits)
}

/// Shadow rays stop this fraction short of their target so the target surface itself is not
/// reported as an occluder (relative, so it holds at every scene scale).
pub const SHADOW_RAY_SHORTEN: f32 = 1.0 - 1e-4;

/// Cosines below this are treated as grazing: BSDFs return zero and footprints are clamped
/// (THEORY.md §10 "grazing angles").
pub const COS_GRAZING: f32 = 1e-6;

/// Smallest GGX α accepted as rough; below it a lobe is treated as a perfect mirror or
/// refractor. Also the floor on α for numerically safe D and G evaluation.
pub const ALPHA_SPECULAR: f32 = 1e-4;

/// Smallest pdf value a sampling routine may report as a valid sample.
pub const PDF_MIN: f32 = 1e-12;

/// Triangles whose area is below this fraction of the squared longest edge are degenerate and
/// rejected at validation (a sliver with a near-zero normal).
pub const DEGENERATE_AREA_RATIO: f32 = 1e-12;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn next_float_steps_one_ulp() {
        for v in [0.0f32, -0.0, 1.0, -1.0, 1e-30, -3.5e10, f32::MIN_POSITIVE] {
            let up = next_float_up(v);
            let down = next_float_down(v);
            assert!(up > v && down < v, "{v}: {down} {up}");
            assert_eq!(next_float_down(up), if v == -0.0 { 0.0 } else { v });
        }
        assert_eq!(next_float_up(f32::INFINITY), f32::INFINITY);
        assert!(next_float_up(f32::NAN).is_nan());
    }

    #[test]
    fn gamma_bounds_grow_with_n() {
        assert!(gamma(1) > 0.0 && gamma(1) < gamma(3) && gamma(3) < 1e-6);
    }
}
