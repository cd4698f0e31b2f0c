//! covray-core: everything that renders.
