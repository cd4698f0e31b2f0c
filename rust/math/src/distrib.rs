//! Piecewise-constant distributions, built in f64 and sampled in f32 (pbrt-v4 §A.4.4, §A.5.5).
//! They drive light selection by power and environment-map importance sampling.

use glam::Vec2;

/// A piecewise-constant 1D distribution over [0, 1) with `n` equal bins.
#[derive(Clone, Debug)]
pub struct Distribution1D {
    func: Vec<f32>,
    cdf: Vec<f64>,
    integral: f64,
}

impl Distribution1D {
    /// Builds from non-negative bin weights. Negative or non-finite weights count as zero;
    /// an all-zero input becomes uniform so sampling stays defined.
    pub fn new(weights: &[f32]) -> Self {
        assert!(!weights.is_empty(), "Distribution1D needs at least one bin");
        let n = weights.len();
        let func: Vec<f32> =
            weights.iter().map(|&w| if w.is_finite() && w > 0.0 { w } else { 0.0 }).collect();
        let mut cdf = Vec::with_capacity(n + 1);
        cdf.push(0.0f64);
        let mut acc = 0.0f64;
        for &f in &func {
            acc += f as f64 / n as f64;
            cdf.push(acc);
        }
        let integral = acc;
        if integral > 0.0 {
            for c in &mut cdf {
                *c /= integral;
            }
        } else {
            for (i, c) in cdf.iter_mut().enumerate() {
                *c = i as f64 / n as f64;
            }
        }
        Distribution1D { func, cdf, integral }
    }

    /// Number of bins.
    pub fn len(&self) -> usize {
        self.func.len()
    }

    /// True when there are no bins (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.func.is_empty()
    }

    /// ∫ f over [0,1) (the mean weight).
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// Samples a continuous position in [0,1); returns (x, pdf(x), bin).
    pub fn sample_continuous(&self, u: f32) -> (f32, f32, usize) {
        let i = self.find(u as f64);
        let c0 = self.cdf[i];
        let c1 = self.cdf[i + 1];
        let du = if c1 > c0 { (u as f64 - c0) / (c1 - c0) } else { 0.5 };
        let x = ((i as f64 + du.clamp(0.0, 1.0)) / self.len() as f64) as f32;
        (x.min(1.0 - f32::EPSILON * 0.5), self.pdf_bin(i), i)
    }

    /// Samples a bin; returns (bin, probability of that bin, remapped u in [0,1)).
    pub fn sample_discrete(&self, u: f32) -> (usize, f32, f32) {
        let i = self.find(u as f64);
        let c0 = self.cdf[i];
        let p = self.cdf[i + 1] - c0;
        let rem = if p > 0.0 { ((u as f64 - c0) / p).clamp(0.0, 1.0) } else { 0.0 };
        (i, p as f32, (rem as f32).min(1.0 - f32::EPSILON * 0.5))
    }

    /// Probability of choosing bin `i` in [`Self::sample_discrete`].
    pub fn discrete_pdf(&self, i: usize) -> f32 {
        (self.cdf[i + 1] - self.cdf[i]) as f32
    }

    /// Density (w.r.t. x on [0,1)) of the continuous sample within bin `i`.
    pub fn pdf_bin(&self, i: usize) -> f32 {
        if self.integral > 0.0 { (self.func[i] as f64 / self.integral) as f32 } else { 1.0 }
    }

    /// Density at continuous position `x`.
    pub fn pdf(&self, x: f32) -> f32 {
        let i = ((x * self.len() as f32) as usize).min(self.len() - 1);
        self.pdf_bin(i)
    }

    fn find(&self, u: f64) -> usize {
        // Largest i with cdf[i] <= u, restricted to bins of non-zero width.
        let n = self.len();
        let mut i = self.cdf.partition_point(|&c| c <= u).saturating_sub(1).min(n - 1);
        while i > 0 && self.cdf[i + 1] <= self.cdf[i] && u < self.cdf[i + 1] {
            i -= 1;
        }
        while i + 1 < n && self.cdf[i + 1] <= self.cdf[i] {
            i += 1;
        }
        i
    }
}

/// A piecewise-constant 2D distribution on [0,1)²: a marginal over rows (v) and one
/// conditional per row (u). Row-major weights, `width` × `height`.
#[derive(Clone, Debug)]
pub struct Distribution2D {
    conditional: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// Builds from row-major weights of `width` × `height` cells.
    pub fn new(weights: &[f32], width: usize, height: usize) -> Self {
        assert_eq!(weights.len(), width * height, "Distribution2D size mismatch");
        let conditional: Vec<Distribution1D> = weights.chunks(width).map(Distribution1D::new).collect();
        let row_integrals: Vec<f32> = conditional.iter().map(|d| d.integral() as f32).collect();
        Distribution2D { marginal: Distribution1D::new(&row_integrals), conditional }
    }

    /// Samples (u, v) ∈ [0,1)² and returns it with its density.
    pub fn sample(&self, u: Vec2) -> (Vec2, f32) {
        let (y, pdf_y, row) = self.marginal.sample_continuous(u.y);
        let (x, pdf_x, _) = self.conditional[row].sample_continuous(u.x);
        (Vec2::new(x, y), pdf_x * pdf_y)
    }

    /// Density at (u, v).
    pub fn pdf(&self, p: Vec2) -> f32 {
        let h = self.conditional.len();
        let row = ((p.y * h as f32) as usize).min(h - 1);
        self.marginal.pdf_bin(row) * self.conditional[row].pdf(p.x)
    }

    /// ∫ f over the unit square (mean weight).
    pub fn integral(&self) -> f64 {
        self.marginal.integral()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discrete_sampling_frequencies_match_weights() {
        let w = [1.0, 0.0, 3.0, 0.0, 4.0];
        let d = Distribution1D::new(&w);
        let n = 80_000;
        let mut counts = [0usize; 5];
        for k in 0..n {
            let (i, p, rem) = d.sample_discrete((k as f32 + 0.5) / n as f32);
            assert!((0.0..1.0).contains(&rem));
            assert!((p - w[i] / 8.0).abs() < 1e-6);
            counts[i] += 1;
        }
        assert_eq!(counts[1], 0);
        assert_eq!(counts[3], 0);
        for i in [0, 2, 4] {
            let f = counts[i] as f32 / n as f32;
            assert!((f - w[i] / 8.0).abs() < 1e-3, "bin {i}: {f}");
        }
    }

    #[test]
    fn continuous_pdf_is_consistent_and_normalized() {
        let w: Vec<f32> = (0..37).map(|i| ((i * 7) % 11) as f32).collect();
        let d = Distribution1D::new(&w);
        // ∫ pdf = 1
        let m = 10_000;
        let s: f32 = (0..m).map(|i| d.pdf((i as f32 + 0.5) / m as f32)).sum::<f32>() / m as f32;
        assert!((s - 1.0).abs() < 1e-3);
        for k in 0..1000 {
            let (x, pdf, _) = d.sample_continuous((k as f32 + 0.5) / 1000.0);
            assert!((pdf - d.pdf(x)).abs() < 1e-4 * pdf.max(1.0));
            assert!(pdf > 0.0, "never lands in a zero bin");
        }
    }

    #[test]
    fn all_zero_weights_fall_back_to_uniform() {
        let d = Distribution1D::new(&[0.0, f32::NAN, -1.0]);
        let (x, pdf, _) = d.sample_continuous(0.5);
        assert!((x - 0.5).abs() < 1e-6 && pdf == 1.0);
    }

    #[test]
    fn distribution_2d_pdf_matches_samples() {
        let (w, h) = (8, 4);
        let weights: Vec<f32> = (0..w * h).map(|i| (i % 5) as f32 + 0.25).collect();
        let d = Distribution2D::new(&weights, w, h);
        for k in 0..500 {
            let u = Vec2::new(((k * 37) % 500) as f32 / 500.0, (k as f32 + 0.5) / 500.0);
            let (p, pdf) = d.sample(u);
            assert!((pdf - d.pdf(p)).abs() < 1e-3 * pdf, "{pdf} vs {}", d.pdf(p));
            let cell = (p.y * h as f32) as usize * w + (p.x * w as f32) as usize;
            let expect = weights[cell] as f64 / d.integral();
            assert!((pdf as f64 - expect).abs() < 1e-3 * expect);
        }
    }
}
