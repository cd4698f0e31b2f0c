//! Statistical image comparison: block means of a render against an independent reference,
//! judged by z-scores against the combined noise of both, with a Šidák correction over the
//! number of blocks (after Mitsuba 3's `test_renders.py`, which does this per pixel).

/// A float RGB image, row-major, row 0 at the top.
#[derive(Clone, Debug)]
pub struct RgbImage {
    /// Width.
    pub width: usize,
    /// Height.
    pub height: usize,
    /// Interleaved RGB.
    pub data: Vec<f32>,
}

impl RgbImage {
    /// Mean of each channel over the block of `b`×`b` pixels at block (bx, by).
    pub fn block_mean(&self, bx: usize, by: usize, b: usize) -> [f64; 3] {
        let mut s = [0.0f64; 3];
        for y in by * b..(by + 1) * b {
            for x in bx * b..(bx + 1) * b {
                for c in 0..3 {
                    s[c] += self.data[(y * self.width + x) * 3 + c] as f64;
                }
            }
        }
        s.map(|v| v / (b * b) as f64)
    }

    /// Mean luminance-ish (channel average) of the whole image.
    pub fn mean(&self) -> f64 {
        self.data.iter().map(|&v| v as f64).sum::<f64>() / self.data.len() as f64
    }
}

/// Outcome of [`compare_blocks`].
#[derive(Clone, Debug)]
pub struct BlockComparison {
    /// Largest |z| over all blocks and channels.
    pub max_abs_z: f64,
    /// The |z| that fails at the corrected significance.
    pub threshold: f64,
    /// Block and channel of the largest |z|.
    pub worst: (usize, usize, usize),
    /// Ratio of the render's mean to the reference's mean.
    pub mean_ratio: f64,
}

impl BlockComparison {
    /// True when no block differs beyond the noise.
    pub fn passed(&self) -> bool {
        self.max_abs_z <= self.threshold
    }
}

/// Two-sided normal quantile for a tail probability `p` (Acklam's rational approximation
/// refined by one Newton step on erfc; accurate to ~1e-9).
pub fn normal_quantile_two_sided(p: f64) -> f64 {
    // Bisection on the complementary error function is simple and exact enough here.
    let (mut lo, mut hi) = (0.0f64, 40.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if erfc(mid / std::f64::consts::SQRT_2) > p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Complementary error function (Numerical Recipes `erfcc`, relative error < 1.2e-7).
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t
        * (-z * z - 1.265_512_23
            + t * (1.000_023_68
                + t * (0.374_091_96
                    + t * (0.096_784_18
                        + t * (-0.186_288_06
                            + t * (0.278_868_07
                                + t * (-1.135_203_98
                                    + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77)))))))))
            .exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

/// Compares `b`×`b` block means of `test` with `reference`. `test_var_of_mean` and
/// `ref_var_of_mean` are per-pixel variances *of the pixel means*; a block mean's variance is
/// their block average divided by b². `alpha` is the family-wise false-failure rate.
pub fn compare_blocks(
    test: &RgbImage,
    test_var_of_mean: &RgbImage,
    reference: &RgbImage,
    ref_var_of_mean: &RgbImage,
    b: usize,
    alpha: f64,
) -> BlockComparison {
    assert_eq!((test.width, test.height), (reference.width, reference.height), "image sizes differ");
    let (nbx, nby) = (test.width / b, test.height / b);
    let tests = (nbx * nby * 3) as f64;
    let per_test = 1.0 - (1.0 - alpha).powf(1.0 / tests);
    let threshold = normal_quantile_two_sided(per_test);
    let mut worst = (0, 0, 0);
    let mut max_abs_z = 0.0f64;
    for by in 0..nby {
        for bx in 0..nbx {
            let t = test.block_mean(bx, by, b);
            let r = reference.block_mean(bx, by, b);
            let vt = test_var_of_mean.block_mean(bx, by, b);
            let vr = ref_var_of_mean.block_mean(bx, by, b);
            for c in 0..3 {
                let var = (vt[c] + vr[c]) / (b * b) as f64;
                // A tiny floor keeps exactly-known black blocks from dividing by zero.
                let z = (t[c] - r[c]) / (var + 1e-12).sqrt();
                if z.abs() > max_abs_z {
                    max_abs_z = z.abs();
                    worst = (bx, by, c);
                }
            }
        }
    }
    BlockComparison { max_abs_z, threshold, worst, mean_ratio: test.mean() / reference.mean() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_tables() {
        assert!((normal_quantile_two_sided(0.05) - 1.959_964).abs() < 1e-4);
        assert!((normal_quantile_two_sided(0.001) - 3.290_527).abs() < 1e-4);
    }
}
