//! covray-testkit: statistical test machinery shared by covray test suites.
