//! The exact rotations the spectral kernels start and re-seed their
//! recurrences with, kept between calls on the same nodes and frequency
//! step (as a planner keeps FFT plans): an evolution steps many times on
//! one grid and one set of cut nodes, and these `sin_cos` calls were a
//! third of its time. The values are the ones a fresh call computes, so the
//! results do not depend on the cache.

use super::{sin_cos, RESYNC};
use crate::{Grid1, KernelError};

/// Which kernel a set of rotations was prepared for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Kernel {
    /// [`super::quadrature_transform_part`]: `e^{−i m dnu x}`, modes from 0.
    Transform,
    /// [`super::interpolate_part`]: `e^{+i m dnu x}`, modes from 1.
    Interpolation,
}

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

    /// Ready for [`super::quadrature_transform_part`]: nodes `xs`, step
    /// `dnu`, modes `0..len`.
    pub fn prepare_transform(&mut self, xs: &[f64], dnu: f64, len: usize) {
        self.prepare(xs, dnu, -1.0, 0, len);
    }

    /// Ready for [`super::interpolate_part`]: nodes `xs` on `grid`, modes
    /// `1..=modes`.
    pub fn prepare_interpolation(&mut self, xs: &[f64], grid: Grid1, modes: usize) {
        self.prepare(xs, grid.frequency_step(), 1.0, 1, modes + 1);
    }

    /// Nodes prepared.
    pub fn nodes(&self) -> usize {
        self.cr.len()
    }

    /// An error unless prepared by `kind`'s `prepare_*` for `nodes` nodes
    /// (at least that many, for an interpolation) and the modes below `end`.
    pub(super) fn check_ready(&self, kind: Kernel, nodes: usize, end: usize) -> Result<(), KernelError> {
        let (first, sign, name) = match kind {
            Kernel::Transform => (0, -1.0f64, ["transform rotations (nodes)", "transform rotations (modes)"]),
            Kernel::Interpolation => {
                (1, 1.0, ["interpolation rotations (nodes)", "interpolation rotations (modes)"])
            }
        };
        let same = self.ready && self.first == first && self.sign.to_bits() == sign.to_bits();
        let fits = match kind {
            Kernel::Transform => nodes == self.cr.len(),
            Kernel::Interpolation => nodes <= self.cr.len(),
        };
        if !(same && fits) {
            let got = if same { self.cr.len() } else { 0 };
            return Err(KernelError::LengthMismatch { what: name[0], expected: nodes, got });
        }
        let covered = first + self.seeds.len() * RESYNC;
        if end > covered {
            return Err(KernelError::LengthMismatch { what: name[1], expected: end, got: covered });
        }
        Ok(())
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
