//! The Brick Texture as Cycles defines it (`svm_brick`, `brick_noise`; Blender manual, "Brick
//! Texture Node"): rows of bricks of a width and height, every `offset_frequency`-th row
//! shifted by `offset` of a brick and every `squash_frequency`-th row's bricks scaled by
//! `squash`, each brick tinted between two colours by an integer hash of its row and column,
//! mortar of a width (smoothed by `mortar_smooth`) between them.
//!
//! Over a footprint the three fields the colour is linear in, the mortar f, (1 − f) · tint and
//! 1 − f, are averaged by the unscented stencil over the footprint and faded to their averages
//! over the whole wall as the bricks shrink under it (the attenuation of a noise octave one
//! row per cell); those averages are measured once per node when it is compiled. The colour is
//! then c₁ E[(1 − f)(1 − tint)] + c₂ E[(1 − f) tint] + mortar E[f], exact for the mean.

use super::noise::NoiseFootprint;

/// The geometry of the wall (inputs read as constants: the node's row pattern).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BrickInputs {
    /// Coordinate scale.
    pub scale: f32,
    /// Mortar width.
    pub mortar_size: f32,
    /// Mortar edge smoothing.
    pub mortar_smooth: f32,
    /// Tint bias.
    pub bias: f32,
    /// Brick width.
    pub brick_width: f32,
    /// Row height.
    pub row_height: f32,
    /// Row offset, in bricks.
    pub offset: f32,
    /// Every how many rows are offset.
    pub offset_frequency: i32,
    /// Brick width scale of squashed rows.
    pub squash: f32,
    /// Every how many rows are squashed.
    pub squash_frequency: i32,
}

/// The wall's averages of the mortar f, (1 − f) · tint and 1 − f.
pub type BrickStats = [f32; 3];

/// Cycles' fast integer noise of a brick, in [0, 1).
fn brick_noise(n: u32) -> f32 {
    let mut n = n.wrapping_add(1013) & 0x7fff_ffff;
    n ^= n >> 13;
    let nn = n
        .wrapping_mul(n.wrapping_mul(n).wrapping_mul(60493).wrapping_add(19_990_303))
        .wrapping_add(1_376_312_589)
        & 0x7fff_ffff;
    0.5 * (nn as f32 / 1_073_741_824.0)
}

/// Smoothstep on [0, 1], clamped.
fn smoothstep(f: f32) -> f32 {
    if f <= 0.0 {
        0.0
    } else if f >= 1.0 {
        1.0
    } else {
        let ff = f * f;
        3.0 * ff - 2.0 * ff * f
    }
}

/// (tint, mortar) at the scaled point `p` (x, y).
pub fn brick(p: [f32; 2], b: &BrickInputs) -> (f32, f32) {
    let rownum = (p[1] / b.row_height).floor() as i32;
    let mut width = b.brick_width;
    let mut offset = 0.0;
    if b.offset_frequency != 0 && b.squash_frequency != 0 {
        width *= if rownum.wrapping_rem(b.squash_frequency) != 0 { 1.0 } else { b.squash };
        offset = if rownum.wrapping_rem(b.offset_frequency) != 0 { 0.0 } else { width * b.offset };
    }
    let bricknum = ((p[0] + offset) / width).floor() as i32;
    let x = (p[0] + offset) - width * bricknum as f32;
    let y = p[1] - b.row_height * rownum as f32;
    let key = (rownum.wrapping_shl(16)).wrapping_add(bricknum & 0xFFFF) as u32;
    let tint = (brick_noise(key) + b.bias).clamp(0.0, 1.0);
    let min_dist = x.min(y).min((width - x).min(b.row_height - y));
    let mortar = if min_dist >= b.mortar_size {
        0.0
    } else if b.mortar_smooth == 0.0 {
        1.0
    } else {
        smoothstep((1.0 - min_dist / b.mortar_size) / b.mortar_smooth)
    };
    (tint, mortar)
}

/// The fields the colour is linear in at the scaled point: f, (1 − f) tint, 1 − f.
fn fields(p: [f32; 2], b: &BrickInputs) -> [f32; 3] {
    let (t, f) = brick(p, b);
    [f, (1.0 - f) * t, 1.0 - f]
}

/// The node's colour and fac from the fields.
pub fn shade(fields: [f32; 3], c1: [f32; 3], c2: [f32; 3], mortar: [f32; 3]) -> ([f32; 3], f32) {
    let [f, ft, nf] = fields;
    let color = std::array::from_fn(|k| c1[k] * (nf - ft) + c2[k] * ft + mortar[k] * f);
    (color, f)
}

/// The fields at coordinate `v` over the footprint `fp` (cell units: the coordinate's
/// covariance times the scale² over the row height², so one cell is a row), faded to `stats`.
pub fn filtered(v: [f32; 3], b: &BrickInputs, fp: &NoiseFootprint, stats: BrickStats) -> [f32; 3] {
    let p = [v[0] * b.scale, v[1] * b.scale];
    let at_point = fields(p, b);
    if fp.rank == 0 {
        return at_point;
    }
    let w = fp.weight(1.0);
    if w < 1e-3 {
        return stats;
    }
    // The stencil: the centre and ±√3 along the footprint's axes (rows back to scaled units).
    let rank = (fp.rank as usize).min(3);
    let (spread, w_tap) = super::unscented::sigma_weights(rank);
    let spread = spread * b.row_height;
    let mut avg = at_point.map(|x| x * (1.0 - 2.0 * rank as f32 * w_tap));
    for axis in &fp.axes[..rank] {
        for sign in [-1.0f32, 1.0] {
            let q = [p[0] + sign * spread * axis[0], p[1] + sign * spread * axis[1]];
            let f = fields(q, b);
            for k in 0..3 {
                avg[k] += w_tap * f[k];
            }
        }
    }
    let a = (w / 0.5).min(1.0);
    std::array::from_fn(|k| a * avg[k] + (1.0 - a) * stats[k])
}

/// The wall's averages of the fields: 4096 points of a 2D Weyl sequence over 32 bricks by 32
/// rows.
pub fn stats(b: &BrickInputs) -> BrickStats {
    let (ax, ay) = (0.754_877_7f64, 0.569_840_3f64);
    let (sx, sy) = (32.0 * b.brick_width.abs().max(1e-6), 32.0 * b.row_height.abs().max(1e-6));
    let n = 4096;
    let mut sum = [0.0f64; 3];
    for k in 0..n {
        let p = [sx * (0.5 + k as f64 * ax).fract() as f32, sy * (0.5 + k as f64 * ay).fract() as f32];
        let f = fields(p, b);
        for c in 0..3 {
            sum[c] += f[c] as f64;
        }
    }
    sum.map(|s| (s / n as f64) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall() -> BrickInputs {
        BrickInputs {
            scale: 1.0,
            mortar_size: 0.02,
            mortar_smooth: 0.1,
            bias: 0.0,
            brick_width: 0.5,
            row_height: 0.25,
            offset: 0.5,
            offset_frequency: 2,
            squash: 1.0,
            squash_frequency: 2,
        }
    }

    #[test]
    fn mortar_lines_the_bricks_and_rows_are_offset() {
        let b = wall();
        // Row 0 is offset by half a brick (0 % 2 == 0), row 1 is not: x = 0.25 is a joint in
        // row 0 and the middle of a brick in row 1, x = 0 the other way round.
        assert_eq!(brick([0.25, 0.125], &b).1, 1.0);
        assert_eq!(brick([0.0, 0.125], &b).1, 0.0);
        assert_eq!(brick([0.25, 0.375], &b).1, 0.0);
        assert_eq!(brick([0.001, 0.375], &b).1, 1.0);
        // The wall's mortar share: 2 mortar_size / row + 2 mortar_size / width, roughly.
        let s = stats(&b);
        assert!((0.1..0.3).contains(&s[0]), "{s:?}");
        assert!((s[0] + s[2] - 1.0).abs() < 1e-5);
    }

    #[test]
    fn a_wide_footprint_reads_the_wall_average() {
        let b = wall();
        let s = stats(&b);
        let fp = NoiseFootprint::from_sym3(&[100.0, 0.0, 0.0, 100.0, 0.0, 0.0], 1.0 / b.row_height);
        assert_eq!(filtered([1.3, 0.7, 0.0], &b, &fp, s), s);
    }
}
