//! `--calibrate`: correct the designed thresholds with the Monte Carlo
//! itself, so that the simulated event probability at each delay matches
//! its target within 2 standard errors — which neither Bianchi nor the
//! exact intra-period model achieves (they leave p_γ,d drifting upwards
//! with d: the real error has spread further than the model's φ_d).
//!
//! Stochastic root-finding with common random numbers: every simulation
//! uses the same seed, so the simulated `p̂_d(Δ)` is a deterministic
//! function of the thresholds; each round moves every `Δ_d` by a Newton
//! step `(p̂_d − p_d) / |∂p/∂Δ|`, the slope first from the model
//! (`2 φ_{d−1}(Δ_d)` with φ_{d−1} taken Gaussian of the model's variance),
//! then by secants between rounds; steps are capped at 20 % of `Δ_d`.
//! Delays seen fewer than `MIN_COUNT` times keep their thresholds.

use crate::error::EtdeError;
use crate::runs::SimulateOutput;
use crate::tolerances::{CALIBRATE_MIN_MOVE, CALIBRATE_VARIANCE_FLOOR};

/// Delays visited fewer times than this (over all replications) are not
/// calibrated: their SE is too large to steer by.
pub const MIN_COUNT: u64 = 2000;
/// Rounds at most.
pub(crate) const MAX_ROUNDS: usize = 25;
/// The goal: every calibrated delay within this many standard errors.
pub(crate) const Z_GOAL: f64 = 2.0;

/// A simulation of the design at given thresholds (per loop type).
pub type SimulateFn<'a> = dyn Fn(&[Vec<f64>]) -> Result<SimulateOutput, EtdeError> + 'a;

/// One delay of one loop type.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibratedDelay {
    /// `p_γ,d` asked.
    pub target: f64,
    /// `Δ_d` designed, and calibrated.
    pub delta: (f64, f64),
    /// Simulated `p̂_d` with the designed thresholds, and its SE.
    pub before: (f64, f64),
    /// The same with the calibrated thresholds.
    pub after: (f64, f64),
    /// Visits to delay d in the last simulation.
    pub count: u64,
    /// Whether this delay was steered (enough visits).
    pub steered: bool,
}

/// The calibration's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Per loop type, per delay d = 1..=D.
    pub delays: Vec<Vec<CalibratedDelay>>,
    /// Simulations run (the first is the designed thresholds').
    pub rounds: usize,
    /// Largest |z| over the steered delays, before and after.
    pub max_z: (f64, f64),
    /// Whether every steered delay ended within `Z_GOAL` SE.
    pub converged: bool,
    /// The calibrated thresholds per loop type.
    pub thresholds: Vec<Vec<f64>>,
}

fn normal_pdf(x: f64, var: f64) -> f64 {
    (-x * x / (2.0 * var)).exp() / (std::f64::consts::TAU * var).sqrt()
}

/// Calibrate `thresholds` (per loop type) to `targets` by simulations
/// `simulate(thresholds)` (the same seed every time); `variance[k][d]` is
/// the model's `Var φ_d` (first slopes). Returns the calibration and the
/// last simulation (of the calibrated thresholds).
pub fn calibrate(
    thresholds: &[Vec<f64>],
    targets: &[Vec<f64>],
    variance: &[Vec<f64>],
    simulate: &SimulateFn<'_>,
    progress: &crate::progress::Progress,
) -> Result<(Calibration, SimulateOutput), EtdeError> {
    let types = thresholds.len();
    let mut th: Vec<Vec<f64>> = thresholds.to_vec();
    let first = simulate(&th)?;
    let read = |out: &SimulateOutput, k: usize, d: usize| -> (f64, f64, u64) {
        let ty = &out.result.types[k];
        match (ty.p_event.get(d), ty.count.get(d)) {
            (Some(e), Some(&c)) => (e.value, e.se, c),
            _ => (f64::NAN, f64::NAN, 0),
        }
    };
    let steer = |out: &SimulateOutput, k: usize, d: usize| read(out, k, d).2 >= MIN_COUNT;
    let lens: Vec<usize> = (0..types).map(|k| thresholds[k].len().min(targets[k].len())).collect();
    let z_of = |out: &SimulateOutput| -> f64 {
        let mut m: f64 = 0.0;
        for k in 0..types {
            for (d, target) in targets[k].iter().enumerate().take(lens[k]) {
                let (p, se, c) = read(out, k, d);
                if c >= MIN_COUNT && se > 0.0 {
                    m = m.max(((p - target) / se).abs());
                }
            }
        }
        m
    };
    let z0 = z_of(&first);
    let mut slope: Vec<Vec<f64>> = (0..types)
        .map(|k| {
            (0..th[k].len())
                .map(|d| {
                    let v = variance[k].get(d).copied().unwrap_or(1.0).max(CALIBRATE_VARIANCE_FLOOR);
                    (2.0 * normal_pdf(th[k][d], v)).max(1e-6)
                })
                .collect()
        })
        .collect();
    let (mut last, mut prev_th, mut prev_p) = (first.clone(), th.clone(), None::<Vec<Vec<f64>>>);
    let mut rounds = 1;
    let mut z = z0;
    while z > Z_GOAL && rounds < MAX_ROUNDS {
        let p_now: Vec<Vec<f64>> =
            (0..types).map(|k| (0..th[k].len()).map(|d| read(&last, k, d).0).collect()).collect();
        // Secant slopes from the last two rounds where they moved.
        if let Some(pp) = &prev_p {
            for k in 0..types {
                for d in 0..th[k].len() {
                    let (dd, dp) = (th[k][d] - prev_th[k][d], p_now[k][d] - pp[k][d]);
                    if dd.abs() > CALIBRATE_MIN_MOVE * th[k][d].abs() && dp.is_finite() && -dp / dd > 0.0 {
                        slope[k][d] = -dp / dd;
                    }
                }
            }
        }
        let mut next = th.clone();
        for k in 0..types {
            for d in 0..th[k].len().min(targets[k].len()) {
                if !steer(&last, k, d) {
                    continue;
                }
                let step =
                    ((p_now[k][d] - targets[k][d]) / slope[k][d]).clamp(-0.2 * th[k][d], 0.2 * th[k][d]);
                next[k][d] = th[k][d] + step;
            }
        }
        prev_th = std::mem::replace(&mut th, next);
        prev_p = Some(p_now);
        last = simulate(&th)?;
        rounds += 1;
        z = z_of(&last);
        progress.report_or_stop("design: calibration round", rounds, Some(MAX_ROUNDS))?;
    }
    let delays = (0..types)
        .map(|k| {
            (0..th[k].len().min(targets[k].len()))
                .map(|d| {
                    let (pb, sb, _) = read(&first, k, d);
                    let (pa, sa, c) = read(&last, k, d);
                    CalibratedDelay {
                        target: targets[k][d],
                        delta: (thresholds[k][d], th[k][d]),
                        before: (pb, sb),
                        after: (pa, sa),
                        count: c,
                        steered: steer(&last, k, d),
                    }
                })
                .collect()
        })
        .collect();
    Ok((Calibration { delays, rounds, max_z: (z0, z), converged: z <= Z_GOAL, thresholds: th }, last))
}
