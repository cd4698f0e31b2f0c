//! covray-bsdf: scattering models in the local shading frame.
