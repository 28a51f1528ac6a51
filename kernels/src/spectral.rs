//! Spectral interpolation and Fourier transforms of quadrature sums.
//!
//! Both kernels evaluate `e^{±i m Δν x_q}` for many `m` and a few hundred
//! nodes `x_q` by a rotation recurrence across the nodes (vectorisable),
//! re-seeded with exact `sin_cos` every [`RESYNC`] modes so that rounding
//! does not accumulate.

use crate::error::check_len;
use crate::{Complex64, Grid1, KernelError};

/// Modes between exact re-seeds of the rotation recurrence.
pub const RESYNC: usize = 64;

/// Evaluate the trigonometric interpolant of a real function from its
/// transform samples `spectrum[m] = F(m·π/L)` (`L` the half-width of `grid`),
/// using modes `m = 0..=modes`:
/// `f(x) = (1/2L) [F_0 + 2 Σ_{m=1}^{modes} Re(F_m e^{i m π x / L})]`.
pub fn interpolate(
    spectrum: &[Complex64],
    grid: Grid1,
    modes: usize,
    xs: &[f64],
    out: &mut [f64],
) -> Result<(), KernelError> {
    interpolate_with(&mut Rotations::new(), spectrum, grid, modes, xs, out)
}

/// [`interpolate`], keeping its rotations in `rot` for the next call on the
/// same nodes and grid (the same results, without their `sin_cos` calls).
pub fn interpolate_with(
    rot: &mut Rotations,
    spectrum: &[Complex64],
    grid: Grid1,
    modes: usize,
    xs: &[f64],
    out: &mut [f64],
) -> Result<(), KernelError> {
    check_len("interpolation output", xs.len(), out.len())?;
    if modes + 1 > spectrum.len() {
        return Err(KernelError::LengthMismatch {
            what: "interpolation spectrum (modes + 1)",
            expected: modes + 1,
            got: spectrum.len(),
        });
    }
    rot.prepare_interpolation(xs, grid, modes);
    interpolate_part(rot, spectrum, grid, modes, 0, out)
}

/// The nodes `from..from + out.len()` of [`interpolate_with`], on
/// rotations made ready by [`Rotations::prepare_interpolation`] for all the
/// nodes: each node's value is the one the whole call gives, bit for bit,
/// so that parts of the nodes may run on different threads.
pub fn interpolate_part(
    rot: &Rotations,
    spectrum: &[Complex64],
    grid: Grid1,
    modes: usize,
    from: usize,
    out: &mut [f64],
) -> Result<(), KernelError> {
    if modes + 1 > spectrum.len() {
        return Err(KernelError::LengthMismatch {
            what: "interpolation spectrum (modes + 1)",
            expected: modes + 1,
            got: spectrum.len(),
        });
    }
    rot.check_ready(rotations::Kernel::Interpolation, from + out.len(), modes + 1)?;
    let spectrum = &spectrum[..=modes];
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX (checked just above).
        let done = unsafe { avx::interpolate(spectrum, rot, from, out) };
        interpolate_body(spectrum, rot, from + done, &mut out[done..]);
    } else {
        interpolate_body(spectrum, rot, from, out);
    }
    #[cfg(not(target_arch = "x86_64"))]
    interpolate_body(spectrum, rot, from, out);
    let scale = 1.0 / grid.half_width();
    out.iter_mut().for_each(|o| *o *= scale);
    Ok(())
}

/// [`interpolate`]'s sum before its scale at the nodes `from..` (`out`
/// holds theirs): per mode, the rotation and the accumulation in one pass
/// over the nodes (the same operations, in the same order, as a rotation
/// pass followed by an accumulation pass).
fn interpolate_body(spectrum: &[Complex64], rot: &Rotations, from: usize, out: &mut [f64]) {
    let q = out.len();
    let (cr, ci) = (&rot.cr[from..from + q], &rot.ci[from..from + q]);
    let (mut zr, mut zi) = (vec![0.0; q], vec![0.0; q]);
    out.iter_mut().for_each(|o| *o = 0.5 * spectrum[0].re);
    for (m, f) in spectrum.iter().enumerate().skip(1) {
        let (fr, fi) = (f.re, f.im);
        if (m - 1) % RESYNC == 0 {
            let (sr, si) = &rot.seeds[(m - 1) / RESYNC];
            zr.copy_from_slice(&sr[from..from + q]);
            zi.copy_from_slice(&si[from..from + q]);
            for k in 0..q {
                out[k] += fr * zr[k] - fi * zi[k];
            }
        } else {
            for k in 0..q {
                let (a, b) = (zr[k], zi[k]);
                let (r, i) = (a * cr[k] - b * ci[k], a * ci[k] + b * cr[k]);
                zr[k] = r;
                zi[k] = i;
                out[k] += fr * r - fi * i;
            }
        }
    }
}

/// `out[m] = Σ_q c_q e^{−i m·dnu·x_q}` for `m = 0..out.len()`: the Fourier
/// transform, at `ν_m = m·dnu`, of a quadrature sum with nodes `xs` and
/// weighted values `c_q = w_q f(x_q)`.
///
/// Each mode's sum runs over the nodes in order (one accumulator per mode);
/// on a CPU with AVX four modes are summed side by side, which changes the
/// speed, not the bits.
pub fn quadrature_transform(
    xs: &[f64],
    cs: &[f64],
    dnu: f64,
    out: &mut [Complex64],
) -> Result<(), KernelError> {
    quadrature_transform_with(&mut Rotations::new(), xs, cs, dnu, out)
}

/// [`quadrature_transform`], keeping its rotations in `rot` for the next
/// call on the same nodes and step (the same results, without their
/// `sin_cos` calls).
pub fn quadrature_transform_with(
    rot: &mut Rotations,
    xs: &[f64],
    cs: &[f64],
    dnu: f64,
    out: &mut [Complex64],
) -> Result<(), KernelError> {
    check_len("transform coefficients", xs.len(), cs.len())?;
    rot.prepare_transform(xs, dnu, out.len());
    quadrature_transform_part(rot, cs, 0, out)
}

/// The modes `from..from + out.len()` of [`quadrature_transform_with`]
/// (`from` a multiple of [`RESYNC`], where the recurrence is re-seeded), on
/// rotations made ready by [`Rotations::prepare_transform`] for every mode:
/// each mode's sum is the one the whole call gives, bit for bit, so that
/// parts of the modes may run on different threads.
pub fn quadrature_transform_part(
    rot: &Rotations,
    cs: &[f64],
    from: usize,
    out: &mut [Complex64],
) -> Result<(), KernelError> {
    if !from.is_multiple_of(RESYNC) {
        return Err(KernelError::LengthMismatch {
            what: "transform part's first mode (a multiple of RESYNC)",
            expected: from.next_multiple_of(RESYNC),
            got: from,
        });
    }
    rot.check_ready(rotations::Kernel::Transform, cs.len(), from + out.len())?;
    let seed0 = from / RESYNC;
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX (checked just above).
        unsafe { avx::quadrature_transform(rot, seed0, cs, out) };
        return Ok(());
    }
    quadrature_transform_body(rot, seed0, cs, out);
    Ok(())
}

/// [`quadrature_transform`] on any CPU: per mode a rotation pass and the
/// sums (the reference the AVX kernel reproduces bit for bit); the modes
/// from the re-seed `seed0` on.
fn quadrature_transform_body(rot: &Rotations, seed0: usize, cs: &[f64], out: &mut [Complex64]) {
    let q = cs.len();
    let (mut zr, mut zi) = (vec![0.0; q], vec![0.0; q]);
    for (m, o) in out.iter_mut().enumerate() {
        if m % RESYNC == 0 {
            let (sr, si) = &rot.seeds[seed0 + m / RESYNC];
            zr.copy_from_slice(sr);
            zi.copy_from_slice(si);
        } else {
            rotate(&mut zr, &mut zi, &rot.cr, &rot.ci);
        }
        let (mut re, mut im) = (0.0, 0.0);
        for k in 0..q {
            re += cs[k] * zr[k];
            im += cs[k] * zi[k];
        }
        *o = Complex64::new(re, im);
    }
}

/// `x.sin_cos()`, with the zero argument (the mode 0, or a node at 0)
/// written out: `(±0, 1)`, what the call returns.
#[inline]
fn sin_cos(x: f64) -> (f64, f64) {
    if x == 0.0 {
        (x, 1.0)
    } else {
        x.sin_cos()
    }
}

/// [`interpolate`] for several *even* functions at once, at nodes `xs`:
/// `out_k(x) = (1/L) [F_{k,0}/2 + Σ_{m=1}^{modes} Re F_{k,m} cos(m π x / L)]`
/// (the imaginary parts of an even function's transform are rounding).
/// The cosines are made once for every function.
pub fn interpolate_even(
    spectra: &[&[Complex64]],
    grid: Grid1,
    modes: usize,
    xs: &[f64],
    outs: &mut [Vec<f64>],
) -> Result<(), KernelError> {
    interpolate_even_with(&mut Rotations::new(), spectra, grid, modes, xs, outs)
}

/// [`interpolate_even`], keeping its rotations in `rot` for the next call
/// on the same nodes and grid.
pub fn interpolate_even_with(
    rot: &mut Rotations,
    spectra: &[&[Complex64]],
    grid: Grid1,
    modes: usize,
    xs: &[f64],
    outs: &mut [Vec<f64>],
) -> Result<(), KernelError> {
    check_len("even interpolation outputs", spectra.len(), outs.len())?;
    for s in spectra {
        if modes + 1 > s.len() {
            return Err(KernelError::LengthMismatch {
                what: "even interpolation spectrum (modes + 1)",
                expected: modes + 1,
                got: s.len(),
            });
        }
    }
    rot.prepare(xs, grid.frequency_step(), 1.0, 1, modes + 1);
    for (o, s) in outs.iter_mut().zip(spectra) {
        o.clear();
        o.resize(xs.len(), 0.5 * s[0].re);
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX (checked just above).
        unsafe { avx::interpolate_even(rot, spectra, modes, outs) };
    } else {
        interpolate_even_body(rot, spectra, modes, outs);
    }
    #[cfg(not(target_arch = "x86_64"))]
    interpolate_even_body(rot, spectra, modes, outs);
    let scale = 1.0 / grid.half_width();
    for o in outs.iter_mut() {
        o.iter_mut().for_each(|v| *v *= scale);
    }
    Ok(())
}

/// [`interpolate_even`]'s sums (lane-wise operations only: compiled for
/// AVX too, with the same bits).
#[inline(always)]
pub(crate) fn interpolate_even_body(
    rot: &Rotations,
    spectra: &[&[Complex64]],
    modes: usize,
    outs: &mut [Vec<f64>],
) {
    let q = rot.cr.len();
    let (mut zr, mut zi) = (vec![0.0; q], vec![0.0; q]);
    for m in 1..=modes {
        if (m - 1) % RESYNC == 0 {
            let (sr, si) = &rot.seeds[(m - 1) / RESYNC];
            zr.copy_from_slice(sr);
            zi.copy_from_slice(si);
        } else {
            rotate(&mut zr, &mut zi, &rot.cr, &rot.ci);
        }
        for (o, s) in outs.iter_mut().zip(spectra) {
            let fr = s[m].re;
            for (v, z) in o.iter_mut().zip(&zr) {
                *v += fr * z;
            }
        }
    }
}

/// `outs[k][m] = Σ_q cs[k][q] cos(m·dnu·x_q)`, `m = 0..len`, for several
/// coefficient sets on the same nodes (the transform of even quadrature
/// sums from their nodes on `[0, Δ]`, halved). The cosines are made once.
pub fn cosine_transform(
    xs: &[f64],
    cs: &[Vec<f64>],
    dnu: f64,
    len: usize,
    outs: &mut [Vec<f64>],
) -> Result<(), KernelError> {
    cosine_transform_with(&mut Rotations::new(), xs, cs, dnu, len, outs)
}

/// [`cosine_transform`], keeping its rotations in `rot` for the next call
/// on the same nodes and step.
pub fn cosine_transform_with(
    rot: &mut Rotations,
    xs: &[f64],
    cs: &[Vec<f64>],
    dnu: f64,
    len: usize,
    outs: &mut [Vec<f64>],
) -> Result<(), KernelError> {
    check_len("cosine transform outputs", cs.len(), outs.len())?;
    for c in cs {
        check_len("cosine transform coefficients", xs.len(), c.len())?;
    }
    rot.prepare(xs, dnu, 1.0, 0, len);
    for o in outs.iter_mut() {
        o.clear();
        o.resize(len, 0.0);
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX (checked just above).
        unsafe { avx::cosine_transform(rot, cs, len, outs) };
        return Ok(());
    }
    cosine_transform_body(rot, cs, len, outs);
    Ok(())
}

/// [`cosine_transform`]'s sums (lane-wise operations only: compiled for
/// AVX too, with the same bits).
#[inline(always)]
pub(crate) fn cosine_transform_body(rot: &Rotations, cs: &[Vec<f64>], len: usize, outs: &mut [Vec<f64>]) {
    let q = rot.cr.len();
    let (mut zr, mut zi) = (vec![0.0; q], vec![0.0; q]);
    for m in 0..len {
        if m % RESYNC == 0 {
            let (sr, si) = &rot.seeds[m / RESYNC];
            zr.copy_from_slice(sr);
            zi.copy_from_slice(si);
        } else {
            rotate(&mut zr, &mut zi, &rot.cr, &rot.ci);
        }
        for (o, c) in outs.iter_mut().zip(cs) {
            o[m] = dot(c, &zr);
        }
    }
}

/// `Σ a_i b_i` in eight interleaved partial sums (so that it vectorises).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..8 {
            acc[l] += x[l] * y[l];
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

#[inline(always)]
fn rotate(zr: &mut [f64], zi: &mut [f64], cr: &[f64], ci: &[f64]) {
    for k in 0..zr.len() {
        let (a, b) = (zr[k], zi[k]);
        zr[k] = a * cr[k] - b * ci[k];
        zi[k] = a * ci[k] + b * cr[k];
    }
}

#[cfg(target_arch = "x86_64")]
mod avx;
mod rotations;

pub use rotations::Rotations;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{normal, oracle, GaussLegendre, Panels, SpectralPlanner};

    /// Pseudo-random values in [−1, 1) (a fixed LCG: the test is
    /// deterministic).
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
    #[cfg(target_arch = "x86_64")]
    fn avx_kernels_are_the_portable_ones_bit_for_bit() {
        if !std::arch::is_x86_feature_detected!("avx") {
            return;
        }
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
        // Node counts around the vector widths (4, 16), mode counts around
        // the block (4) and the re-seed period (64).
        for (t, &q) in [1usize, 3, 4, 5, 15, 16, 17, 48, 64, 83].iter().enumerate() {
            let xs: Vec<f64> = values(q, 11 + t as u64).iter().map(|v| 3.0 * v).collect();
            let cs = values(q, 97 + t as u64);
            for len in [0usize, 1, 3, 4, 5, 63, 64, 65, 66, 128, 131, 300] {
                let mut rot = Rotations::new();
                rot.prepare(&xs, 0.173, -1.0, 0, len);
                let mut want = vec![Complex64::new(0.0, 0.0); len];
                quadrature_transform_body(&rot, 0, &cs, &mut want);
                let mut got = want.clone();
                // SAFETY: AVX checked above.
                unsafe { avx::quadrature_transform(&rot, 0, &cs, &mut got) };
                // The seeds a fresh call makes (no cache), through the API.
                let mut fresh = want.clone();
                quadrature_transform(&xs, &cs, 0.173, &mut fresh).unwrap();
                for (m, (a, b)) in got.iter().zip(&want).enumerate() {
                    assert!(
                        same(a.re, b.re) && same(a.im, b.im),
                        "q = {q}, len = {len}, m = {m}: {a} vs {b}"
                    );
                }
                if len < 2 {
                    continue;
                }
                let spec: Vec<Complex64> =
                    values(2 * len, 5 + len as u64).chunks(2).map(|p| Complex64::new(p[0], p[1])).collect();
                let mut rot = Rotations::new();
                rot.prepare(&xs, 0.173, 1.0, 1, len);
                let mut want = vec![0.0; q];
                interpolate_body(&spec, &rot, 0, &mut want);
                let mut got = vec![0.0; q];
                // SAFETY: AVX checked above.
                let done = unsafe { avx::interpolate(&spec, &rot, 0, &mut got) };
                assert_eq!(done, q / 16 * 16);
                interpolate_body(&spec, &rot, done, &mut got[done..]);
                for (k, (a, b)) in got.iter().zip(&want).enumerate() {
                    assert!(same(*a, *b), "q = {q}, modes = {}, k = {k}: {a} vs {b}", len - 1);
                }
            }
        }
    }

    #[test]
    fn parts_give_the_whole_calls_bits() {
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
        let grid = Grid1::with_half_width(1024, 9.0).unwrap();
        let spec: Vec<Complex64> = values(2 * 513, 7).chunks(2).map(|p| Complex64::new(p[0], p[1])).collect();
        for q in [1usize, 16, 17, 83, 200] {
            let xs: Vec<f64> = values(q, 3 + q as u64).iter().map(|v| 8.0 * v).collect();
            let cs = values(q, 5 + q as u64);
            for len in [1usize, 64, 65, 130, 300] {
                let mut whole = vec![Complex64::new(0.0, 0.0); len];
                quadrature_transform(&xs, &cs, 0.173, &mut whole).unwrap();
                let mut rot = Rotations::new();
                rot.prepare_transform(&xs, 0.173, len);
                let mut parts = vec![Complex64::new(0.0, 0.0); len];
                let mut from = 0;
                for chunk in parts.chunks_mut(RESYNC) {
                    quadrature_transform_part(&rot, &cs, from, chunk).unwrap();
                    from += chunk.len();
                }
                for (m, (a, b)) in parts.iter().zip(&whole).enumerate() {
                    assert!(same(a.re, b.re) && same(a.im, b.im), "q = {q}, len = {len}, m = {m}");
                }
                let modes = len.min(512);
                let mut whole = vec![0.0; q];
                interpolate(&spec, grid, modes, &xs, &mut whole).unwrap();
                let mut rot = Rotations::new();
                rot.prepare_interpolation(&xs, grid, modes);
                let mut parts = vec![0.0; q];
                let cut = q / 3;
                let (a, b) = parts.split_at_mut(cut);
                interpolate_part(&rot, &spec, grid, modes, 0, a).unwrap();
                interpolate_part(&rot, &spec, grid, modes, cut, b).unwrap();
                assert!(parts.iter().zip(&whole).all(|(a, b)| same(*a, *b)), "q = {q}, modes = {modes}");
            }
        }
        // Misuse is refused with the sizes: a part off a re-seed, modes
        // beyond the prepared ones, a transform on interpolation rotations.
        let xs = values(10, 1);
        let cs = values(10, 2);
        let mut rot = Rotations::new();
        rot.prepare_transform(&xs, 0.2, 64);
        let mut out = vec![Complex64::new(0.0, 0.0); 8];
        assert!(quadrature_transform_part(&rot, &cs, 3, &mut out).is_err());
        assert!(quadrature_transform_part(&rot, &cs, 64, &mut out).is_err());
        assert!(quadrature_transform_part(&rot, &cs[..9], 0, &mut out).is_err());
        let mut ipol = Rotations::new();
        ipol.prepare_interpolation(&xs, grid, 8);
        assert!(quadrature_transform_part(&ipol, &cs, 0, &mut out).is_err());
        let mut v = vec![0.0; 10];
        assert!(interpolate_part(&rot, &spec, grid, 8, 0, &mut v).is_err());
        assert!(interpolate_part(&ipol, &spec, grid, 8, 1, &mut v).is_err());
        assert!(interpolate_part(&ipol, &spec, grid, 8, 0, &mut v).is_ok());
    }

    #[test]
    fn kept_rotations_give_a_fresh_calls_bits_and_follow_their_inputs() {
        let same = |a: &[Complex64], b: &[Complex64]| {
            a.iter().zip(b).all(|(x, y)| x.re.to_bits() == y.re.to_bits() && x.im.to_bits() == y.im.to_bits())
        };
        let grid = Grid1::with_half_width(512, 9.0).unwrap();
        let spec: Vec<Complex64> = values(2 * 257, 3).chunks(2).map(|p| Complex64::new(p[0], p[1])).collect();
        let xs1: Vec<f64> = values(37, 1).iter().map(|v| 2.0 * v).collect();
        let mut xs2 = xs1.clone();
        xs2[20] = f64::from_bits(xs2[20].to_bits() + 1); // one ulp
        let cs = values(37, 2);
        let mut rot = Rotations::new();
        let mut ipol = Rotations::new();
        // Lengths that shrink and grow (the kept seeds extended), nodes
        // and steps that change by an ulp (the cache dropped).
        for (xs, dnu, len) in [
            (&xs1, 0.3, 70),
            (&xs1, 0.3, 200),
            (&xs1, 0.3, 5),
            (&xs2, 0.3, 200),
            (&xs2, 0.3000000000000001, 200),
        ] {
            let mut kept = vec![Complex64::new(0.0, 0.0); len];
            quadrature_transform_with(&mut rot, xs, &cs, dnu, &mut kept).unwrap();
            let mut fresh = kept.clone();
            quadrature_transform(xs, &cs, dnu, &mut fresh).unwrap();
            assert!(same(&kept, &fresh), "transform: len = {len}, dnu = {dnu}");
            let modes = len.min(256);
            let (mut a, mut b) = (vec![0.0; xs.len()], vec![0.0; xs.len()]);
            interpolate_with(&mut ipol, &spec, grid, modes, xs, &mut a).unwrap();
            interpolate(&spec, grid, modes, xs, &mut b).unwrap();
            assert!(
                a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
                "interpolate: modes = {modes}"
            );
        }
    }

    #[test]
    fn even_kernels_match_the_general_ones() {
        let grid = Grid1::with_half_width(256, 12.0).unwrap();
        let mut spectra = Vec::new();
        for var in [0.7, 1.3, 2.1] {
            let mut f: Vec<f64> = grid.points().iter().map(|&x| normal::pdf(x, var)).collect();
            let mut spec = vec![Complex64::new(0.0, 0.0); grid.spectrum_len()];
            SpectralPlanner::new().forward(grid).process(&mut f, &mut spec).unwrap();
            spectra.push(spec);
        }
        let xs: Vec<f64> = (0..41).map(|k| 0.0731 * k as f64).collect();
        let refs: Vec<&[Complex64]> = spectra.iter().map(|s| s.as_slice()).collect();
        let mut outs = vec![Vec::new(); 3];
        interpolate_even(&refs, grid, 100, &xs, &mut outs).unwrap();
        for (spec, out) in spectra.iter().zip(&outs) {
            let mut want = vec![0.0; xs.len()];
            interpolate(spec, grid, 100, &xs, &mut want).unwrap();
            for (a, b) in out.iter().zip(&want) {
                assert!((a - b).abs() < 1e-15, "{a} vs {b}");
            }
        }
        let cs: Vec<Vec<f64>> = (0..3).map(|j| xs.iter().map(|x| (x + j as f64).cos()).collect()).collect();
        let mut outs = vec![Vec::new(); 3];
        cosine_transform(&xs, &cs, 0.37, 150, &mut outs).unwrap();
        for (c, out) in cs.iter().zip(&outs) {
            let mut want = vec![Complex64::new(0.0, 0.0); 150];
            quadrature_transform(&xs, c, 0.37, &mut want).unwrap();
            for (a, b) in out.iter().zip(&want) {
                assert!((a - b.re).abs() < 1e-12, "{a} vs {}", b.re);
            }
        }
    }

    #[test]
    fn interpolant_reproduces_gaussian_off_grid() {
        let var = 0.8;
        let grid = Grid1::with_half_width(128, 10.0).unwrap();
        let mut f: Vec<f64> = grid.points().iter().map(|&x| normal::pdf(x, var)).collect();
        let mut spec = vec![Complex64::new(0.0, 0.0); grid.spectrum_len()];
        SpectralPlanner::new().forward(grid).process(&mut f, &mut spec).unwrap();
        let xs: Vec<f64> = (0..57).map(|k| -3.1 + 0.1234 * k as f64).collect();
        let mut out = vec![0.0; xs.len()];
        interpolate(&spec, grid, 63, &xs, &mut out).unwrap();
        for (x, v) in xs.iter().zip(&out) {
            assert!((v - normal::pdf(*x, var)).abs() < 1e-14, "x = {x}");
        }
    }

    #[test]
    fn transform_matches_direct_sum_and_closed_form() {
        // ∫_{−Δ}^{Δ} cos(νx) dx = 2 sin(νΔ)/ν; the sine part vanishes.
        let delta = 1.7;
        let gl = GaussLegendre::new(16).unwrap();
        let p = Panels::new(-delta, delta, 8, &gl).unwrap();
        let dnu = 0.37;
        let mut out = vec![Complex64::new(0.0, 0.0); 60];
        quadrature_transform(p.nodes(), p.weights(), dnu, &mut out).unwrap();
        for (m, z) in out.iter().enumerate() {
            let nu = m as f64 * dnu;
            let exact = if m == 0 { 2.0 * delta } else { 2.0 * (nu * delta).sin() / nu };
            assert!((z.re - exact).abs() < 1e-13, "m = {m}");
            assert!(z.im.abs() < 1e-13);
            let direct = oracle::direct_transform(p.nodes(), p.weights(), nu);
            assert!((z - direct).norm() < 1e-13);
        }
    }
}
