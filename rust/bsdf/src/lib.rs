//! covray-bsdf: scattering models in the local shading frame.
//!
//! The contract (written once, here; every model follows it):
//! - Directions are unit vectors in the local frame (normal = +z), both pointing **away** from
//!   the surface: `wo` towards the viewer / previous vertex, `wi` towards the light / next vertex.
//! - `eval(wo, wi)` returns the BSDF value f(wo, wi) **without** the cosine factor. Delta lobes
//!   evaluate to zero.
//! - `pdf(wo, wi)` is the solid-angle density with which `sample` produces `wi`; zero for delta
//!   lobes.
//! - `sample(wo, uc, u)` draws `wi` and returns `BsdfSample { f, wi, pdf, flags, eta }` with `f`
//!   and `pdf` separately (bidirectional methods need both). For a delta lobe `pdf` is the
//!   discrete probability of choosing that lobe and `f` is the lobe's weight divided by |cos θi|,
//!   so `f |cos θi| / pdf` is the path throughput update for every kind of lobe.
//! - `Transport::Importance` selects the adjoint BSDF (light paths); the only difference inside
//!   a model is the η² radiance scaling at refraction, applied in the dielectric models.
