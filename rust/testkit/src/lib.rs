//! covray-testkit: statistical test machinery shared by covray test suites.
//!
//! - [`batches`]: independent renders against a `pt` reference (Student's t, light tracing).
//! - [`chi2`]: Pearson's χ² goodness-of-fit test of a direction sampler against its claimed
//!   density, in the style of Mitsuba's `chi2` module.
//! - [`furnace`]: white-furnace energy estimates ∫ f |cos θ| dω of BSDFs.
//! - [`special`]: the regularized incomplete gamma function behind χ² p-values.
//! - [`scenes`]: builders of small scenes with known answers.
//! - [`shading`]: shading points, a normal-mapped metal and Gaussian footprints for tests that
//!   evaluate materials directly.
//! - [`trace`]: small helpers for tests that trace paths by hand.
//! - [`zstat`]: block z-tests of a render against an independent reference image.

pub mod batches;
pub mod chi2;
pub mod furnace;
pub mod images;
pub mod scenes;
pub mod shading;
pub mod special;
pub mod trace;
pub mod zstat;
