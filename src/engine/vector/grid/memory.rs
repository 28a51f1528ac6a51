//! What the grid engine's lattices take, checked before each is allocated
//! against `numerics.max_memory` (over it: exit 2 naming the key and the
//! estimate).

use crate::error::{invalid, EtdeError};
use crate::limits::human_bytes;

/// Bytes per lattice point while a run steps: `h`, `f` and a real work
/// array (8 each) and three half spectra (`spec` and two work spectra,
/// 16 bytes per point over half the lattice each).
pub(super) const LIVE_BYTES: f64 = 48.0;

/// Bytes per point that a refit adds on top of the old lattice's while
/// both exist: the resampled values and their spectrum, then the work
/// arrays regrown to the new size.
pub(super) const REFIT_BYTES: f64 = 64.0;

/// Bytes per point of a kept density (its lattice values `h` alone).
pub(super) const KEPT_BYTES: f64 = 8.0;

/// What one run may hold: the limit for the whole evolution, what the
/// other run holds per byte of this run's lattice, and this run's kept
/// densities so far.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Budget {
    /// `numerics.max_memory` (bytes).
    pub limit: u64,
    /// The other run's lattice per byte of this one's (the refined run is
    /// `refine^n` times larger; 0 when alone).
    pub others: f64,
    /// Bytes of the kept densities so far (this run).
    pub kept: f64,
}

impl Budget {
    /// A run alone with `limit` bytes.
    pub fn alone(limit: u64) -> Self {
        Self { limit, others: 0.0, kept: 0.0 }
    }

    /// The bytes held with a new lattice of `new` points beside an old one
    /// of `old` points (0 for the first).
    pub fn estimate(&self, new: usize, old: usize) -> f64 {
        let own = REFIT_BYTES * new as f64 + LIVE_BYTES * old as f64;
        own + self.others * LIVE_BYTES * new as f64 + self.kept
    }

    /// Refuse a lattice of `shape` at delay `d` (beside `old` points) whose
    /// estimate exceeds the limit.
    pub fn check(&self, shape: &[usize], old: usize, d: usize) -> Result<(), EtdeError> {
        let new: usize = shape.iter().product();
        let bytes = self.estimate(new, old);
        if bytes <= self.limit as f64 {
            return Ok(());
        }
        Err(invalid(
            "numerics.max_memory",
            human_bytes(self.limit as f64),
            &format!(
                "the order-n grid needs about {} at d = {d} (a lattice of {shape:?} = {new} points, the refined run's \
                 beside it, {} of kept densities), more than numerics.max_memory; raise numerics.max_memory, keep fewer \
                 densities ([output] densities), lower the delays, or use numerics.method = \"quadrature\"",
                human_bytes(bytes),
                human_bytes(self.kept)
            ),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lattice_over_the_limit_is_refused_naming_the_key() {
        let b = Budget { limit: 1 << 30, others: 1.5625, kept: 0.0 };
        // 2^22 points: 64 + 1.5625 × 48 = 139 bytes each = 583 MB: fits.
        assert!(b.check(&[2048, 2048], 0, 3).is_ok());
        // 2^23 points: 1.17 GB.
        let e = b.check(&[4096, 2048], 0, 7).unwrap_err().to_string();
        assert!(e.contains("numerics.max_memory") && e.contains("d = 7") && e.contains("GiB"), "{e}");
        // Kept densities count.
        let k = Budget { kept: 6e8, ..b };
        assert!(k.check(&[2048, 2048], 0, 3).is_err());
    }
}
