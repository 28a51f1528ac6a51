//! The exact rotations the spectral kernels start and re-seed their
//! recurrences with, kept between calls on the same nodes and frequency
//! step (as a planner keeps FFT plans): an evolution steps many times on
//! one grid and one set of cut nodes, and these `sin_cos` calls were a
//! third of its time. The values are the ones a fresh call computes, so the
//! results do not depend on the cache.

use super::{sin_cos, RESYNC};

/// `e^{sign·i·m·dnu·x_k}` at `m = 1` and at every re-seed mode
/// `m = first + j·RESYNC`, for nodes `x_k`.
#[derive(Debug, Clone, Default)]
pub struct Rotations {
    xs: Vec<f64>,
    dnu: u64,
    sign: f64,
    first: usize,
    ready: bool,
    /// `cos(dnu·x_k)`.
    pub(super) cr: Vec<f64>,
    /// `sign·sin(dnu·x_k)`.
    pub(super) ci: Vec<f64>,
    /// Per re-seed `j`: the real and imaginary parts at `m = first + j·RESYNC`.
    pub(super) seeds: Vec<(Vec<f64>, Vec<f64>)>,
}

impl Rotations {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// Ready for nodes `xs`, step `dnu`, sign `sign` and the re-seeds at
    /// modes `first + j·RESYNC < end` (kept when the nodes, step, sign and
    /// first mode are bit for bit the last call's).
    pub(super) fn prepare(&mut self, xs: &[f64], dnu: f64, sign: f64, first: usize, end: usize) {
        let same = self.ready
            && self.dnu == dnu.to_bits()
            && self.sign.to_bits() == sign.to_bits()
            && self.first == first
            && self.xs.len() == xs.len()
            && self.xs.iter().zip(xs).all(|(a, b)| a.to_bits() == b.to_bits());
        if !same {
            self.xs.clear();
            self.xs.extend_from_slice(xs);
            (self.dnu, self.sign, self.first, self.ready) = (dnu.to_bits(), sign, first, true);
            (self.cr, self.ci) = xs
                .iter()
                .map(|&x| {
                    let (s, c) = sin_cos(dnu * x);
                    (c, sign * s)
                })
                .unzip();
            self.seeds.clear();
        }
        let needed = end.saturating_sub(first).div_ceil(RESYNC);
        while self.seeds.len() < needed {
            let m = first + self.seeds.len() * RESYNC;
            let seed = if m == 1 {
                // The first mode's seed is the unit rotation itself.
                (self.cr.clone(), self.ci.clone())
            } else {
                let nu = m as f64 * dnu;
                xs.iter()
                    .map(|&x| {
                        let (s, c) = sin_cos(nu * x);
                        (c, sign * s)
                    })
                    .unzip()
            };
            self.seeds.push(seed);
        }
    }
}
