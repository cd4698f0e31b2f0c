//! Light-transport algorithms. Each sees only the [`Scene`](crate::scene::Scene), a
//! [`Sampler`](crate::sampler::Sampler) and per-thread counters, and returns one camera
//! sample's [`SampleValue`](crate::film::SampleValue).

pub mod bdpt;
pub mod footprint;
pub mod kit;
pub mod path;
pub mod plan;

pub use plan::{FootprintSource, Plan};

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
}

impl Counters {
    /// Adds another thread's counts.
    pub fn merge(&mut self, o: &Counters) {
        self.camera_rays += o.camera_rays;
        self.extension_rays += o.extension_rays;
        self.shadow_rays += o.shadow_rays;
        self.rejected += o.rejected;
        self.refiltered += o.refiltered;
    }
}
