//! covray-testkit: statistical test machinery shared by covray test suites.

pub mod scenes;
pub mod zstat;
