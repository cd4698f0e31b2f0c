//! Pearson's χ² goodness-of-fit test of a direction sampler against its density, after
//! Mitsuba's `chi2` module (Jakob et al., Mitsuba 0.5/3 test suites).
//!
//! The sphere is cut into `cos_bins × phi_bins` cells of equal solid angle in (cos θ, φ).
//! Observed counts come from `samples` draws of the sampler (a draw that fails, or that lands
//! on a delta lobe, counts in no cell). Expected counts are `samples · ∫_cell pdf dω`, the
//! integral taken with nested adaptive Simpson quadrature in (cos θ, φ), so that peaked GGX
//! lobes are resolved. Cells with expected count below `min_expected` are pooled (smallest
//! first, Cochran 1952's rule), the statistic Σ (O − E)²/E is referred to χ² with
//! (cells − 1) degrees of freedom, and the test fails when the p-value is below
//! `significance` (callers apply [`crate::special::sidak`] over their family of tests).
//! Observations in a cell whose expected count is zero, and a non-finite pdf anywhere, fail
//! outright. On failure both tables
//! are written to `dump_dir/<name>.txt`.

use crate::special::chi2_sf;
use covray_math::rng::{Pcg32, hash_words};
use covray_math::{Vec2, Vec3A};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Configuration of one χ² test.
#[derive(Clone, Debug)]
pub struct Chi2Test {
    /// Name used in messages and the dump file.
    pub name: String,
    /// Cells along cos θ ∈ [−1, 1].
    pub cos_bins: usize,
    /// Cells along φ ∈ [0, 2π).
    pub phi_bins: usize,
    /// Number of sampler calls.
    pub samples: usize,
    /// Seed of the random numbers fed to the sampler.
    pub seed: u64,
    /// Cells expecting fewer samples than this are pooled.
    pub min_expected: f64,
    /// Reject when the p-value is below this.
    pub significance: f64,
    /// Where failing tables are written.
    pub dump_dir: Option<PathBuf>,
}

/// The outcome of [`Chi2Test::run`].
#[derive(Clone, Debug)]
pub struct Chi2Report {
    /// Pearson's statistic.
    pub statistic: f64,
    /// Degrees of freedom after pooling.
    pub dof: usize,
    /// Upper tail probability of the statistic.
    pub p_value: f64,
    /// Samples that landed in a cell.
    pub observed_total: u64,
    /// Σ expected counts (= samples · ∫ pdf).
    pub expected_total: f64,
    /// True when the sampler is consistent with the density.
    pub passed: bool,
    /// Density evaluations spent on the expected counts.
    pub pdf_evals: u64,
    /// A one-paragraph summary (and the dump path on failure).
    pub message: String,
}

impl Chi2Test {
    /// A test with 20 × 40 cells, 10⁶ samples, pooling below 5, significance 0.01 and a seed
    /// derived from the name.
    pub fn new(name: impl Into<String>) -> Self {
        let name = name.into();
        let seed = hash_words(&name.bytes().map(u64::from).collect::<Vec<_>>());
        Self {
            name,
            cos_bins: 20,
            phi_bins: 40,
            samples: 1_000_000,
            seed,
            min_expected: 5.0,
            significance: 0.01,
            dump_dir: None,
        }
    }

    /// Cell of a unit direction.
    fn cell(&self, w: Vec3A) -> usize {
        let z = ((w.z.clamp(-1.0, 1.0) as f64 + 1.0) * 0.5 * self.cos_bins as f64) as usize;
        let mut phi = (w.y as f64).atan2(w.x as f64);
        if phi < 0.0 {
            phi += std::f64::consts::TAU;
        }
        let p = (phi / std::f64::consts::TAU * self.phi_bins as f64) as usize;
        z.min(self.cos_bins - 1) * self.phi_bins + p.min(self.phi_bins - 1)
    }

    /// Runs the test. `sample(uc, u)` returns a unit direction or `None` (failure / delta
    /// lobe); `pdf(w)` is the claimed solid-angle density of the non-delta samples.
    pub fn run(
        &self,
        mut sample: impl FnMut(f32, Vec2) -> Option<Vec3A>,
        pdf: impl Fn(Vec3A) -> f64,
    ) -> Chi2Report {
        let n_cells = self.cos_bins * self.phi_bins;
        let mut observed = vec![0u64; n_cells];
        let mut rng = Pcg32::new(self.seed, 0x5eed);
        for _ in 0..self.samples {
            let uc = rng.next_f32();
            let u = Vec2::new(rng.next_f32(), rng.next_f32());
            if let Some(w) = sample(uc, u) {
                assert!(w.is_finite() && (w.length() - 1.0).abs() < 1e-3, "{}: bad direction {w}", self.name);
                observed[self.cell(w)] += 1;
            }
        }
        let evals = std::cell::Cell::new(0u64);
        let bad_pdf = std::cell::Cell::new(None);
        let expected = self.expected(&|w| {
            evals.set(evals.get() + 1);
            let p = pdf(w);
            if p.is_finite() {
                p
            } else {
                bad_pdf.set(Some((w, p)));
                0.0
            }
        });
        let mut report = self.evaluate(&observed, &expected);
        report.pdf_evals = evals.get();
        if let Some((w, p)) = bad_pdf.get() {
            report.passed = false;
            report.p_value = 0.0;
            report.message = format!("{}; the pdf is {p} at {w}", report.message);
        }
        report
    }

    /// samples · ∫_cell pdf for every cell.
    fn expected(&self, pdf: &impl Fn(Vec3A) -> f64) -> Vec<f64> {
        let dz = 2.0 / self.cos_bins as f64;
        let dp = std::f64::consts::TAU / self.phi_bins as f64;
        // Absolute tolerance on a cell's probability mass: 10⁻³ of a sample.
        let eps = 1e-3 / self.samples as f64;
        let mut out = Vec::with_capacity(self.cos_bins * self.phi_bins);
        for i in 0..self.cos_bins {
            let z0 = -1.0 + i as f64 * dz;
            for j in 0..self.phi_bins {
                let p0 = j as f64 * dp;
                let mut inner = |z: f64| {
                    let r = (1.0 - z * z).max(0.0).sqrt();
                    let mut f = |phi: f64| {
                        let w = Vec3A::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32);
                        pdf(w).max(0.0)
                    };
                    adaptive_simpson(&mut f, p0, p0 + dp, eps / dz, 3, 18)
                };
                out.push(self.samples as f64 * adaptive_simpson(&mut inner, z0, z0 + dz, eps, 3, 18));
            }
        }
        out
    }

    fn evaluate(&self, observed: &[u64], expected: &[f64]) -> Chi2Report {
        let observed_total: u64 = observed.iter().sum();
        let expected_total: f64 = expected.iter().sum();
        let mut order: Vec<usize> = (0..observed.len()).collect();
        order.sort_by(|&a, &b| expected[a].total_cmp(&expected[b]));
        let (mut stat, mut cells) = (0.0f64, 0usize);
        let (mut pool_o, mut pool_e) = (0.0f64, 0.0f64);
        let mut impossible = None;
        for &k in &order {
            let (o, e) = (observed[k] as f64, expected[k]);
            if e == 0.0 && o > 0.0 {
                impossible = Some(k);
            }
            if pool_e < self.min_expected {
                pool_o += o;
                pool_e += e;
            } else {
                stat += (o - e) * (o - e) / e;
                cells += 1;
            }
        }
        if pool_e > 0.0 {
            stat += (pool_o - pool_e) * (pool_o - pool_e) / pool_e;
            cells += 1;
        }
        let dof = cells.saturating_sub(1);
        let p_value = if impossible.is_some() { 0.0 } else { chi2_sf(stat, dof as f64) };
        let passed = p_value >= self.significance && dof > 0;
        let mut message = format!(
            "χ² test '{}': statistic {stat:.1}, {dof} dof, p = {p_value:.3e} (reject below {:.2e}); \
             observed {observed_total} of {} samples, expected {expected_total:.1}",
            self.name, self.significance, self.samples
        );
        if let Some(k) = impossible {
            let _ = write!(message, "; {} samples in cell {k} whose expected count is 0", observed[k]);
        }
        if !passed && let Some(path) = self.dump(observed, expected, &message) {
            let _ = write!(message, "; tables in {}", path.display());
        }
        Chi2Report {
            statistic: stat,
            dof,
            p_value,
            observed_total,
            expected_total,
            passed,
            pdf_evals: 0,
            message,
        }
    }

    /// Writes observed and expected tables (rows: cos θ from −1 up; columns: φ).
    fn dump(&self, observed: &[u64], expected: &[f64], message: &str) -> Option<PathBuf> {
        let dir = self.dump_dir.as_ref()?;
        std::fs::create_dir_all(dir).ok()?;
        let safe: String =
            self.name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect();
        let path = dir.join(format!("{safe}.txt"));
        let mut s = format!("{message}\n\n# observed (rows cos θ ascending, columns φ)\n");
        for row in observed.chunks(self.phi_bins) {
            let line: Vec<String> = row.iter().map(|o| o.to_string()).collect();
            let _ = writeln!(s, "{}", line.join(" "));
        }
        s.push_str("\n# expected\n");
        for row in expected.chunks(self.phi_bins) {
            let line: Vec<String> = row.iter().map(|e| format!("{e:.2}")).collect();
            let _ = writeln!(s, "{}", line.join(" "));
        }
        std::fs::write(&path, s).ok()?;
        Some(path)
    }
}

/// Relative accuracy accepted by [`adaptive_simpson`] for each piece.
pub const SIMPSON_REL: f64 = 1e-5;

/// Adaptive Simpson quadrature of `f` over [a, b]: a piece is accepted when its Richardson
/// error estimate is below `eps` or below [`SIMPSON_REL`] of its own value (so peaks do not
/// force absolute accuracy far beyond what a count can resolve). Always subdivides at least
/// `min_depth` times (so narrow peaks are seen) and at most `max_depth` (Lyness 1969, "Notes on
/// the adaptive Simpson quadrature routine").
pub fn adaptive_simpson(
    f: &mut impl FnMut(f64) -> f64,
    a: f64,
    b: f64,
    eps: f64,
    min_depth: u32,
    max_depth: u32,
) -> f64 {
    let m = 0.5 * (a + b);
    let (fa, fm, fb) = (f(a), f(m), f(b));
    let whole = (b - a) / 6.0 * (fa + 4.0 * fm + fb);
    simpson_step(f, [a, m, b], [fa, fm, fb], whole, eps, 0, min_depth, max_depth)
}

fn simpson_step(
    f: &mut impl FnMut(f64) -> f64,
    [a, m, b]: [f64; 3],
    [fa, fm, fb]: [f64; 3],
    whole: f64,
    eps: f64,
    depth: u32,
    min_depth: u32,
    max_depth: u32,
) -> f64 {
    let (lm, rm) = (0.5 * (a + m), 0.5 * (m + b));
    let (flm, frm) = (f(lm), f(rm));
    let left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
    let right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
    let diff = left + right - whole;
    let tol = eps.max(SIMPSON_REL * (left + right).abs());
    if depth >= max_depth || depth >= min_depth && diff.abs() <= 15.0 * tol {
        return left + right + diff / 15.0;
    }
    simpson_step(f, [a, lm, m], [fa, flm, fm], left, 0.5 * eps, depth + 1, min_depth, max_depth)
        + simpson_step(f, [m, rm, b], [fm, frm, fb], right, 0.5 * eps, depth + 1, min_depth, max_depth)
}

#[cfg(test)]
mod tests {
    use super::*;
    use covray_math::sampling::{cosine_hemisphere_pdf, square_to_cosine_hemisphere};

    #[test]
    fn simpson_integrates_a_peak() {
        let w = 1e-3;
        let mut f = |x: f64| 1.0 / (1.0 + ((x - 0.3) / w).powi(2)) / (std::f64::consts::PI * w);
        let i = adaptive_simpson(&mut f, 0.0, 1.0, 1e-9, 4, 30);
        let want = ((0.7 / w).atan() + (0.3 / w).atan()) / std::f64::consts::PI;
        assert!((i - want).abs() < 1e-6, "{i} {want}");
    }

    #[test]
    fn accepts_a_correct_sampler_and_rejects_a_wrong_pdf() {
        let mut t = Chi2Test::new("cosine");
        t.samples = 200_000;
        let good = t.run(|_, u| Some(square_to_cosine_hemisphere(u)), |w| cosine_hemisphere_pdf(w.z) as f64);
        assert!(good.passed, "{}", good.message);
        // Uniform-hemisphere density claimed for cosine samples: must fail.
        let bad = t.run(
            |_, u| Some(square_to_cosine_hemisphere(u)),
            |w| if w.z > 0.0 { 0.5 / std::f64::consts::PI } else { 0.0 },
        );
        assert!(!bad.passed, "{}", bad.message);
        // Samples where the density is zero: must fail.
        let leak = t.run(|_, u| Some(-square_to_cosine_hemisphere(u)), |w| cosine_hemisphere_pdf(w.z) as f64);
        assert!(!leak.passed && leak.p_value == 0.0, "{}", leak.message);
        // An infinite density somewhere: must fail, not produce a NaN that passes.
        let inf = t.run(
            |_, u| Some(square_to_cosine_hemisphere(u)),
            |w| if w.z > 0.999 { f64::INFINITY } else { cosine_hemisphere_pdf(w.z) as f64 },
        );
        assert!(!inf.passed, "{}", inf.message);
    }
}
