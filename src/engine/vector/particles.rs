//! Weighted-particle density evolution for any order n: the filter's
//! reweighting (1 inside the ball, 1 − s outside), systematic resampling
//! when the effective sample size falls below half, the push x ↦ Ax + w.
//! Independent replications (one xoshiro256++ jump stream each) give every
//! figure its standard error; results depend on (seed, replications,
//! particles) only, never on the thread count.

pub use super::particle_params::ParticleParams;
use super::plant::VectorPlant;
use super::request::VectorRequest;
use crate::engine::Schedule;
use crate::error::{invalid, EtdeError};
use crate::par::Par;
use etde_kernels::rng::Stream;
use nalgebra::DMatrix;

/// Particle estimates with standard errors.
#[derive(Debug, Clone)]
pub struct ParticleEvolution {
    /// `Δ_d`, `d = 1..=D` (given, or the mean of the replications' particle quantiles).
    pub thresholds: Vec<f64>,
    /// Its standard error (0 when given).
    pub thresholds_se: Vec<f64>,
    /// `p_γ,d`, `d = 1..=D`.
    pub p_event: Vec<f64>,
    /// Its standard error.
    pub p_event_se: Vec<f64>,
    /// `tr Cov φ_d`, `d = 0..=D`.
    pub cov_trace: Vec<f64>,
    /// Its standard error.
    pub cov_trace_se: Vec<f64>,
    /// `tr P̂_d`, `d = 0..=D`.
    pub bound_trace: Vec<f64>,
    /// Particle-steps done (all replications).
    pub particle_steps: u64,
}

struct Rep {
    th: Vec<f64>,
    p: Vec<f64>,
    tr: Vec<f64>,
}

/// `Δ²` with the weight outside `xᵀWx > Δ²` equal to `target` of the total
/// (midway between the particles on either side of the crossing).
fn quantile2(q: &[f64], w: &[f64], target: f64) -> f64 {
    let mut idx: Vec<usize> = (0..q.len()).collect();
    idx.sort_by(|&a, &b| q[b].total_cmp(&q[a]));
    let total: f64 = w.iter().sum();
    let mut acc = 0.0;
    for (k, &i) in idx.iter().enumerate() {
        acc += w[i];
        if acc >= target * total {
            let next = idx.get(k + 1).map_or(0.0, |&j| q[j]);
            return 0.5 * (q[i] + next);
        }
    }
    0.0
}

/// The filter on the weights: particles with `xᵀWx > Δ²` (`q > d2`) keep
/// `1 − s` of their weight; returns the event probability, then the weights
/// are normalised.
fn reweight(q2: &[f64], w: &mut [f64], d2: f64, s: f64) -> f64 {
    let mut outside = 0.0;
    let mut total = 0.0;
    for (&q, wi) in q2.iter().zip(w.iter_mut()) {
        total += *wi;
        if q > d2 {
            outside += *wi;
            *wi *= 1.0 - s;
        }
    }
    let sum: f64 = w.iter().sum();
    if sum > 0.0 {
        w.iter_mut().for_each(|v| *v /= sum);
    }
    outside / total
}

/// Systematic resampling below half the sample size: each new particle's
/// ancestor into `ancestors` (weights reset to equal) and true, or false
/// when the weights are kept.
fn resample(w: &mut [f64], rng: &mut Stream, ancestors: &mut Vec<usize>) -> bool {
    let np = w.len();
    let ess = 1.0 / w.iter().map(|v| v * v).sum::<f64>();
    if ess >= 0.5 * np as f64 {
        return false;
    }
    let u0 = rng.uniform() / np as f64;
    let mut c = w[0];
    let mut j = 0;
    ancestors.clear();
    for k in 0..np {
        let u = u0 + k as f64 / np as f64;
        while u > c && j + 1 < np {
            j += 1;
            c += w[j];
        }
        ancestors.push(j);
    }
    w.iter_mut().for_each(|v| *v = 1.0 / np as f64);
    true
}

fn weighted_trace(xs: &[f64], w: &[f64], n: usize) -> f64 {
    let mut mean = vec![0.0; n];
    let mut sq = 0.0;
    for (x, &wi) in xs.chunks_exact(n).zip(w) {
        for i in 0..n {
            mean[i] += wi * x[i];
            sq += wi * x[i] * x[i];
        }
    }
    sq - mean.iter().map(|m| m * m).sum::<f64>()
}

/// One replication: fixed-size state vectors for n ≤ 8 (the compiler
/// unrolls the small products), the dynamic loop beyond.
fn one(plant: &VectorPlant, l: &DMatrix<f64>, src: &Schedule, s: f64, np: usize, rng: Stream) -> Rep {
    match plant.n() {
        1 => one_fixed::<1>(plant, l, src, s, np, rng),
        2 => one_fixed::<2>(plant, l, src, s, np, rng),
        3 => one_fixed::<3>(plant, l, src, s, np, rng),
        4 => one_fixed::<4>(plant, l, src, s, np, rng),
        5 => one_fixed::<5>(plant, l, src, s, np, rng),
        6 => one_fixed::<6>(plant, l, src, s, np, rng),
        7 => one_fixed::<7>(plant, l, src, s, np, rng),
        8 => one_fixed::<8>(plant, l, src, s, np, rng),
        _ => one_dyn(plant, l, src, s, np, rng),
    }
}

/// The squared cut radius Δ² at `step`: given, or the weighted quantile
/// of the particles' `q2 = xᵀWx` for the target.
#[inline]
fn cut_radius2(src: &Schedule, step: usize, q2: &[f64], w: &[f64]) -> f64 {
    match src {
        Schedule::Thresholds(t) => t[step] * t[step],
        Schedule::Targets(t) => quantile2(q2, w, t[step]),
    }
}

/// `one` for a fixed order `N`: the same arithmetic in the same order as
/// [`one_dyn`], with the push, the next step's `xᵀWx` and the trace sums
/// fused into one pass over the particles.
fn one_fixed<const N: usize>(
    plant: &VectorPlant,
    l: &DMatrix<f64>,
    src: &Schedule,
    s: f64,
    np: usize,
    mut rng: Stream,
) -> Rep {
    let len = src.len();
    let mat = |m: &nalgebra::DMatrix<f64>| -> [[f64; N]; N] {
        let mut out = [[0.0; N]; N];
        for (i, row) in out.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = m[(i, j)];
            }
        }
        out
    };
    let (af, lf, wf) = (mat(plant.a()), mat(l), mat(plant.weight()));
    let quad = |x: &[f64; N]| -> f64 {
        let mut v = 0.0;
        for i in 0..N {
            let mut r = 0.0;
            for j in 0..N {
                r += wf[i][j] * x[j];
            }
            v += x[i] * r;
        }
        v
    };
    let mut xs: Vec<[f64; N]> = Vec::with_capacity(np);
    for _ in 0..np {
        let mut z = [0.0; N];
        z.iter_mut().for_each(|v| *v = rng.normal());
        let mut x = [0.0; N];
        for i in 0..N {
            x[i] = (0..=i).map(|j| lf[i][j] * z[j]).sum();
        }
        xs.push(x);
    }
    let mut w = vec![1.0 / np as f64; np];
    let trace_of = |xs: &[[f64; N]], w: &[f64]| -> f64 {
        let mut mean = [0.0; N];
        let mut sq = 0.0;
        for (x, &wi) in xs.iter().zip(w) {
            for i in 0..N {
                mean[i] += wi * x[i];
                sq += wi * x[i] * x[i];
            }
        }
        sq - mean.iter().map(|m| m * m).sum::<f64>()
    };
    let mut q2: Vec<f64> = xs.iter().map(quad).collect();
    let mut p = Vec::with_capacity(len);
    let mut th = Vec::with_capacity(len);
    let mut tr = vec![trace_of(&xs, &w)];
    let mut next: Vec<[f64; N]> = vec![[0.0; N]; np];
    let mut next_q: Vec<f64> = vec![0.0; np];
    let mut ancestors = Vec::with_capacity(np);
    for step in 0..len {
        let d2 = cut_radius2(src, step, &q2, &w);
        th.push(d2.sqrt());
        p.push(reweight(&q2, &mut w, d2, s));
        if resample(&mut w, &mut rng, &mut ancestors) {
            for (slot, &j) in next.iter_mut().zip(&ancestors) {
                *slot = xs[j];
            }
            std::mem::swap(&mut xs, &mut next);
        }
        // Push x ↦ A x + L ξ, the next xᵀWx and the trace sums in one pass.
        let mut mean = [0.0; N];
        let mut sq = 0.0;
        for ((x, q), &wi) in xs.iter_mut().zip(next_q.iter_mut()).zip(&w) {
            let mut z = [0.0; N];
            z.iter_mut().for_each(|v| *v = rng.normal());
            let old = *x;
            for i in 0..N {
                let mut v = 0.0;
                for j in 0..N {
                    v += af[i][j] * old[j];
                }
                for j in 0..=i {
                    v += lf[i][j] * z[j];
                }
                x[i] = v;
            }
            for i in 0..N {
                mean[i] += wi * x[i];
                sq += wi * x[i] * x[i];
            }
            *q = quad(x);
        }
        std::mem::swap(&mut q2, &mut next_q);
        tr.push(sq - mean.iter().map(|m| m * m).sum::<f64>());
    }
    Rep { th, p, tr }
}

fn one_dyn(plant: &VectorPlant, l: &DMatrix<f64>, src: &Schedule, s: f64, np: usize, mut rng: Stream) -> Rep {
    let len = src.len();
    let n = plant.n();
    let a = plant.a();
    let wt = plant.weight();
    let mut xs = vec![0.0; np * n];
    let mut z = vec![0.0; n];
    for x in xs.chunks_exact_mut(n) {
        z.iter_mut().for_each(|v| *v = rng.normal());
        for i in 0..n {
            x[i] = (0..=i).map(|j| l[(i, j)] * z[j]).sum();
        }
    }
    let mut w = vec![1.0 / np as f64; np];
    let mut p = Vec::with_capacity(len);
    let mut th = Vec::with_capacity(len);
    let mut tr = vec![weighted_trace(&xs, &w, n)];
    let mut next = vec![0.0; np * n];
    let mut ancestors = Vec::with_capacity(np);
    let mut q2 = vec![0.0; np];
    let mut old = vec![0.0; n];
    // Row-major copies for the inner loops.
    let flat = |m: &nalgebra::DMatrix<f64>| -> Vec<f64> {
        (0..n).flat_map(|i| (0..n).map(move |j| m[(i, j)])).collect()
    };
    let (af, lf, wf) = (flat(a), flat(l), flat(wt));
    for step in 0..len {
        for (x, q) in xs.chunks_exact(n).zip(q2.iter_mut()) {
            let mut v = 0.0;
            for i in 0..n {
                let row = &wf[i * n..(i + 1) * n];
                let mut r = 0.0;
                for j in 0..n {
                    r += row[j] * x[j];
                }
                v += x[i] * r;
            }
            *q = v;
        }
        let d2 = cut_radius2(src, step, &q2, &w);
        th.push(d2.sqrt());
        p.push(reweight(&q2, &mut w, d2, s));
        if resample(&mut w, &mut rng, &mut ancestors) {
            for (k, &j) in ancestors.iter().enumerate() {
                next[k * n..(k + 1) * n].copy_from_slice(&xs[j * n..(j + 1) * n]);
            }
            std::mem::swap(&mut xs, &mut next);
        }
        // Push: x ↦ A x + L ξ.
        for x in xs.chunks_exact_mut(n) {
            z.iter_mut().for_each(|v| *v = rng.normal());
            old.copy_from_slice(x);
            for i in 0..n {
                let mut v = 0.0;
                for j in 0..n {
                    v += af[i * n + j] * old[j];
                }
                for j in 0..=i {
                    v += lf[i * n + j] * z[j];
                }
                x[i] = v;
            }
        }
        tr.push(weighted_trace(&xs, &w, n));
    }
    Rep { th, p, tr }
}

/// The lower Cholesky factor `L` of the noise covariance (`Σw = L Lᵀ`), the
/// push's noise `L ξ`. A validated plant's `Σw` is positive definite; a
/// matrix without a factor is an error naming it, never a stand-in.
fn noise_factor(cov: &DMatrix<f64>) -> Result<DMatrix<f64>, EtdeError> {
    cov.clone().cholesky().map(|c| c.l()).ok_or_else(|| {
        EtdeError::Numerics(format!(
            "the noise covariance noise_cov (Σw, {n}×{n}) has no Cholesky factor (not positive definite): \
             the particles cannot draw its noise",
            n = cov.nrows()
        ))
    })
}

fn mean_se(v: &[f64]) -> (f64, f64) {
    let r = v.len() as f64;
    let m = v.iter().sum::<f64>() / r;
    let var =
        if v.len() > 1 { v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (r - 1.0) } else { f64::NAN };
    (m, (var / r).sqrt())
}

/// The particle engine: the request's thresholds, or (targets) each
/// replication's particle quantiles, with standard errors from the
/// replications' spread.
pub fn evolve_particles(
    req: &VectorRequest<'_>,
    params: &ParticleParams,
    par: Par,
) -> Result<ParticleEvolution, EtdeError> {
    let schedule = req.resolved()?;
    if let Schedule::Targets(targets) = &schedule {
        if let Some(t) = targets.iter().find(|t| !(**t > 0.0 && **t < 1.0)) {
            return Err(EtdeError::Numerics(format!("target event probability {t} outside (0, 1)")));
        }
    }
    run_particles(req.plant, &schedule, req.delivery, params, par)
}

fn run_particles(
    plant: &VectorPlant,
    src: &Schedule,
    s: f64,
    params: &ParticleParams,
    par: Par,
) -> Result<ParticleEvolution, EtdeError> {
    if params.particles < 100 || params.particles > 100_000_000 {
        return Err(invalid("numerics.particles", params.particles, "an integer in [100, 1e8]"));
    }
    if params.replications < 2 || params.replications > 100_000 {
        return Err(invalid(
            "numerics.replications",
            params.replications,
            "an integer in [2, 100000] (standard errors need two)",
        ));
    }
    let l = noise_factor(plant.noise_cov())?;
    let streams = Stream::sequence(params.seed, params.replications);
    let reps = par
        .map_indexed(params.replications, |r| one(plant, &l, src, s, params.particles, streams[r].clone()));
    let d = src.len();
    let col = |f: &dyn Fn(&Rep) -> f64| -> (f64, f64) { mean_se(&reps.iter().map(f).collect::<Vec<_>>()) };
    let (mut p, mut pse, mut t, mut tse) = (vec![], vec![], vec![], vec![]);
    let (mut th, mut thse) = (vec![], vec![]);
    for k in 0..d {
        let (m, e) = col(&|r| r.th[k]);
        th.push(m);
        thse.push(if src.is_targets() { e } else { 0.0 });
        let (m, e) = col(&|r| r.p[k]);
        p.push(m);
        pse.push(e);
    }
    for k in 0..=d {
        let (m, e) = col(&|r| r.tr[k]);
        t.push(m);
        tse.push(e);
    }
    Ok(ParticleEvolution {
        thresholds: th,
        thresholds_se: thse,
        p_event: p,
        p_event_se: pse,
        cov_trace: t,
        cov_trace_se: tse,
        bound_trace: plant.bound_traces(d),
        particle_steps: (params.particles * params.replications * d) as u64,
    })
}

#[cfg(test)]
mod fused_tests {
    use super::*;

    #[test]
    fn the_fixed_size_fused_loop_gives_the_dynamic_loops_bits() {
        let a = nalgebra::DMatrix::from_row_slice(
            4,
            4,
            &[0.9, 0.3, 0.0, 0.0, 0.0, 0.8, 0.2, 0.0, 0.0, 0.0, 1.1, 0.1, 0.1, 0.0, 0.0, 0.7],
        );
        let q = nalgebra::DMatrix::from_row_slice(
            4,
            4,
            &[1.0, 0.2, 0.0, 0.0, 0.2, 0.9, 0.1, 0.0, 0.0, 0.1, 1.1, 0.0, 0.0, 0.0, 0.0, 0.8],
        );
        let p = VectorPlant::new(a, q, None, "system").unwrap();
        for src in [Schedule::Thresholds(vec![2.0, 1.5, 2.5, 2.2]), Schedule::Targets(vec![0.6, 0.7, 0.5])] {
            let src = &src;
            let s = Stream::sequence(9, 1).remove(0);
            let l = noise_factor(p.noise_cov()).unwrap();
            let f = one_fixed::<4>(&p, &l, src, 0.6, 3000, s.clone());
            let d = one_dyn(&p, &l, src, 0.6, 3000, s);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&f.p), bits(&d.p));
            assert_eq!(bits(&f.tr), bits(&d.tr));
            assert_eq!(bits(&f.th), bits(&d.th));
        }
    }
}

#[cfg(test)]
mod factor_tests {
    use super::*;

    #[test]
    fn a_covariance_without_a_cholesky_factor_is_an_error_naming_it() {
        // Singular (rank 1) and indefinite: neither has a Cholesky factor.
        for m in [[1.0, 1.0, 1.0, 1.0], [1.0, 2.0, 2.0, 1.0]] {
            let cov = DMatrix::from_row_slice(2, 2, &m);
            let err = noise_factor(&cov).unwrap_err().to_string();
            assert!(err.contains("noise_cov"), "{err}");
        }
        let cov = DMatrix::from_row_slice(2, 2, &[4.0, 2.0, 2.0, 2.0]);
        let l = noise_factor(&cov).unwrap();
        assert!((&l * l.transpose() - &cov).abs().max() < 1e-15);
    }
}
