//! Texture lookup counts by kind, per thread, so that a scene's texture cost can be seen in the
//! render statistics.
//!
//! Every filtered lookup of an image texture or a normal map counts once, as the kind of lookup
//! it ended up as: an EWA lookup whose footprint is below [`EWA_BILINEAR_SIGMA`] counts as
//! bilinear, a trilinear one under a texel as bilinear too, and a footprint so wide that it
//! reads the pyramid's 1×1 top level as nearest. EWA lookups also count their taps
//! (texels weighted, over both levels). The render loop adds the counts to its counters per
//! tile, as it does the covariance safeguards.
//!
//! [`EWA_BILINEAR_SIGMA`]: super::EWA_BILINEAR_SIGMA

use std::cell::Cell;

/// Lookups by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LookupCounts {
    /// Nearest-texel lookups.
    pub nearest: u64,
    /// Bilinear lookups (one level, four texels).
    pub bilinear: u64,
    /// Trilinear lookups (two bilinear levels).
    pub trilinear: u64,
    /// EWA lookups.
    pub ewa: u64,
    /// Texels the EWA lookups weighted.
    pub ewa_taps: u64,
}

impl LookupCounts {
    /// Adds another count.
    pub fn merge(&mut self, o: &LookupCounts) {
        self.nearest += o.nearest;
        self.bilinear += o.bilinear;
        self.trilinear += o.trilinear;
        self.ewa += o.ewa;
        self.ewa_taps += o.ewa_taps;
    }

    /// All lookups, of every kind.
    pub fn total(&self) -> u64 {
        self.nearest + self.bilinear + self.trilinear + self.ewa
    }
}

/// A lookup kind, for [`count`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Nearest texel.
    Nearest,
    /// Bilinear.
    Bilinear,
    /// Trilinear.
    Trilinear,
    /// EWA with this many taps.
    Ewa(u32),
}

thread_local! {
    static COUNTS: Cell<LookupCounts> = const {
        Cell::new(LookupCounts { nearest: 0, bilinear: 0, trilinear: 0, ewa: 0, ewa_taps: 0 })
    };
}

/// Counts one lookup on this thread.
#[inline(always)]
pub fn count(kind: Kind) {
    COUNTS.with(|c| {
        let mut n = c.get();
        match kind {
            Kind::Nearest => n.nearest += 1,
            Kind::Bilinear => n.bilinear += 1,
            Kind::Trilinear => n.trilinear += 1,
            Kind::Ewa(taps) => {
                n.ewa += 1;
                n.ewa_taps += taps as u64;
            }
        }
        c.set(n);
    });
}

/// The lookups counted on this thread since the last call, and resets them.
pub fn take_counts() -> LookupCounts {
    COUNTS.with(|c| c.replace(LookupCounts::default()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_are_per_thread_and_taken_once() {
        let _ = take_counts();
        count(Kind::Ewa(12));
        count(Kind::Ewa(30));
        count(Kind::Bilinear);
        std::thread::spawn(|| count(Kind::Nearest)).join().unwrap();
        let c = take_counts();
        assert_eq!((c.ewa, c.ewa_taps, c.bilinear, c.nearest, c.total()), (2, 42, 1, 0, 3));
        assert_eq!(take_counts(), LookupCounts::default());
    }
}
