//! Light-transport algorithms. Each sees only the [`Scene`](crate::scene::Scene), a
//! [`Sampler`](crate::sampler::Sampler) and per-thread counters, and returns one camera
//! sample's [`SampleValue`](crate::film::SampleValue).

pub mod bdpt;
pub mod footprint;
pub mod kit;
pub mod path;
pub mod plan;

pub use plan::{FootprintSource, Plan};

use covray_math::{DVec3, Vec3A};

/// A shading-precision vector in the f64 of the covariance algebra.
#[inline]
pub(crate) fn dv(v: Vec3A) -> DVec3 {
    DVec3::new(v.x as f64, v.y as f64, v.z as f64)
}

/// Per-thread event counts, merged after rendering.
#[derive(Clone, Copy, Debug, Default)]
pub struct Counters {
    /// Camera rays traced.
    pub camera_rays: u64,
    /// Continuation rays after scattering.
    pub extension_rays: u64,
    /// Shadow (visibility) rays.
    pub shadow_rays: u64,
    /// Samples whose radiance was NaN, infinite or negative and was rejected.
    pub rejected: u64,
    /// Connection ends `cbdpt` re-filtered with a footprint other than their own.
    pub refiltered: u64,
    /// Covariances that rounding had made indefinite, repaired (THEORY.md §10).
    pub psd_repairs: u64,
    /// Covariances with non-finite or out-of-range entries, clamped.
    pub clamped: u64,
    /// Texture lookups by kind.
    pub lookups: crate::texture::stats::LookupCounts,
}

impl Counters {
    /// Adds another thread's counts.
    pub fn merge(&mut self, o: &Counters) {
        self.camera_rays += o.camera_rays;
        self.extension_rays += o.extension_rays;
        self.shadow_rays += o.shadow_rays;
        self.rejected += o.rejected;
        self.refiltered += o.refiltered;
        self.psd_repairs += o.psd_repairs;
        self.clamped += o.clamped;
        self.lookups.merge(&o.lookups);
    }

    /// Adds the covariance safeguards that fired and the texture lookups made on this thread
    /// since the last call.
    pub fn take_thread_events(&mut self) {
        let (r, c) = crate::covariance::ops::take_events();
        self.psd_repairs += r;
        self.clamped += c;
        self.lookups.merge(&crate::texture::stats::take_counts());
    }
}
