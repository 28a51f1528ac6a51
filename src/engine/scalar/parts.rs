//! A step's two spectral kernels on more than one thread.
//!
//! The cut's transform is split by modes (each part starting at a re-seed
//! of the rotation recurrence) and the interpolation at the cut nodes by
//! nodes; every mode's sum and every node's value is computed exactly as in
//! one piece ([`spectral::quadrature_transform_part`],
//! [`spectral::interpolate_part`]), so the bits do not depend on the split
//! or on the threads. A kernel smaller than [`SPLIT_PAIRS`] runs in one
//! piece: below that a fork costs about what it saves.

use crate::error::EtdeError;
use crate::par::Par;
use etde_kernels::spectral::{self, Rotations, RESYNC};
use etde_kernels::{Complex64, Grid1};

/// Node–mode pairs from which a kernel is split in two (about 35 µs of
/// work on the development machine; a rayon fork costs a few µs).
pub(crate) const SPLIT_PAIRS: usize = 1 << 16;

/// Nodes per vector group of the AVX interpolation (splits fall on them).
const NODE_GROUP: usize = 16;

/// `out[m] = Σ_q cs_q e^{−i m·dnu·x_q}` (as
/// [`spectral::quadrature_transform_with`]), its modes in parts under `par`.
pub(crate) fn transform(
    par: Par,
    rot: &mut Rotations,
    xs: &[f64],
    cs: &[f64],
    dnu: f64,
    out: &mut [Complex64],
) -> Result<(), EtdeError> {
    rot.prepare_transform(xs, dnu, out.len());
    transform_from(par, rot, cs, 0, out)
}

fn transform_from(
    par: Par,
    rot: &Rotations,
    cs: &[f64],
    from: usize,
    out: &mut [Complex64],
) -> Result<(), EtdeError> {
    let n = out.len();
    let mid = (n / 2).next_multiple_of(RESYNC);
    if par == Par::Seq || n.saturating_mul(cs.len()) < SPLIT_PAIRS || mid >= n {
        return Ok(spectral::quadrature_transform_part(rot, cs, from, out)?);
    }
    let (a, b) = out.split_at_mut(mid);
    let (ra, rb) =
        par.join(|| transform_from(par, rot, cs, from, a), || transform_from(par, rot, cs, from + mid, b));
    ra.and(rb)
}

/// The trigonometric interpolant of `spectrum` at `xs` (as
/// [`spectral::interpolate_with`]), its nodes in parts under `par`.
pub(crate) fn interpolate(
    par: Par,
    rot: &mut Rotations,
    spectrum: &[Complex64],
    grid: Grid1,
    modes: usize,
    xs: &[f64],
    out: &mut [f64],
) -> Result<(), EtdeError> {
    etde_kernels::check_len("interpolation output", xs.len(), out.len())?;
    rot.prepare_interpolation(xs, grid, modes);
    interpolate_from(par, rot, spectrum, grid, modes, 0, out)
}

fn interpolate_from(
    par: Par,
    rot: &Rotations,
    spectrum: &[Complex64],
    grid: Grid1,
    modes: usize,
    from: usize,
    out: &mut [f64],
) -> Result<(), EtdeError> {
    let n = out.len();
    let mid = (n / 2).next_multiple_of(NODE_GROUP);
    if par == Par::Seq || n.saturating_mul(modes) < SPLIT_PAIRS || mid >= n {
        return Ok(spectral::interpolate_part(rot, spectrum, grid, modes, from, out)?);
    }
    let (a, b) = out.split_at_mut(mid);
    let (ra, rb) = par.join(
        || interpolate_from(par, rot, spectrum, grid, modes, from, a),
        || interpolate_from(par, rot, spectrum, grid, modes, from + mid, b),
    );
    ra.and(rb)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values in [−1, 1) from a fixed LCG.
    fn values(n: usize, seed: u64) -> Vec<f64> {
        let mut x = seed;
        (0..n)
            .map(|_| {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
            })
            .collect()
    }

    #[test]
    fn split_kernels_give_the_one_piece_bits() {
        // Big enough to split two levels deep.
        let (q, len) = (700usize, 400usize);
        let xs: Vec<f64> = values(q, 1).iter().map(|v| 9.0 * v).collect();
        let cs = values(q, 2);
        let grid = Grid1::with_half_width(1024, 12.0).unwrap();
        let spec: Vec<Complex64> = values(2 * 513, 3).chunks(2).map(|p| Complex64::new(p[0], p[1])).collect();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        let mut one = vec![Complex64::new(0.0, 0.0); len];
        transform(Par::Seq, &mut Rotations::new(), &xs, &cs, 0.21, &mut one).unwrap();
        let mut split = vec![Complex64::new(0.0, 0.0); len];
        pool.install(|| transform(Par::Rayon, &mut Rotations::new(), &xs, &cs, 0.21, &mut split)).unwrap();
        assert!(one
            .iter()
            .zip(&split)
            .all(|(a, b)| a.re.to_bits() == b.re.to_bits() && a.im.to_bits() == b.im.to_bits()));
        let mut one = vec![0.0; q];
        interpolate(Par::Seq, &mut Rotations::new(), &spec, grid, 500, &xs, &mut one).unwrap();
        let mut split = vec![0.0; q];
        pool.install(|| interpolate(Par::Rayon, &mut Rotations::new(), &spec, grid, 500, &xs, &mut split))
            .unwrap();
        assert!(one.iter().zip(&split).all(|(a, b)| a.to_bits() == b.to_bits()));
        let mut short = vec![0.0; q - 1];
        assert!(interpolate(Par::Rayon, &mut Rotations::new(), &spec, grid, 500, &xs, &mut short).is_err());
    }
}
