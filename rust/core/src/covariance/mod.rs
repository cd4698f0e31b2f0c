//! Covariance tracing: the 4×4 spatial-angular covariance of the pixel filter's light field,
//! carried along a path (Belcour, Yan, Ramamoorthi, Nowrouzezahrai 2017, §4; the formulation
//! of THEORY.md §3: the *primal* covariance S in f64, mapped to the surface phase space at each
//! vertex, exact at oblique incidence, with no rotations or symmetry flips).
//!
//! Coordinates around a ray with frame (e_x, e_y, e_z): a neighbouring ray is (x, y, u, v), where
//! (x, y) is its offset in the transverse plane and (u, v) its direction offset (tangent-plane,
//! first order: radians). At a surface with shading frame (t₁, t₂, n) the phase space is (p, a):
//! p the position in the tangent plane, a the tangential components of the propagation
//! direction (projected-disk coordinates).
//!
//! Design choice (STYLE.md §3.1): the footprint is *path-propagated*, so filtered integrators
//! converge to the footprint-averaged image, not to the unfiltered one; `pt` and `bdpt` are
//! compared with each other with filtering off.

pub mod footprint;
pub mod ops;

pub use footprint::uv_covariance;
pub use ops::{RayCov, SurfaceFrame, ggx_lobe, lambert_lobe};
