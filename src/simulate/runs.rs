//! Failure runs in the simulated network: the delivery of an event by the
//! length `k` of the loop's current run of failed periods, and from its
//! long-run value the decay rate `λ̂` of failure runs and the tail index
//! `κ̂ = ln(1/λ̂) / ln ρ(A)` of the error it implies (the coupled network
//! model's `λ*` and `κ`, measured).

use super::engine::{RunCounts, RUN_BINS};
use super::estimate::{ratio, Estimate};

/// Fewest events at run lengths `≥ k₀` the pooled estimate wants.
pub(crate) const MIN_TAIL_EVENTS: u64 = 400;

/// The longest run length at which the pooled estimate may start.
pub(crate) const MAX_START: usize = 8;

/// The failure-run rate measured in the simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunRate {
    /// `λ̂ = 1 − ŝ_{≥k₀}`: the pooled failure probability of events after at
    /// least `k₀` consecutive failed periods.
    pub value: f64,
    /// Its standard error across the units.
    pub se: f64,
    /// The 95 % interval `λ̂ ± 1.96 se`, clamped to `[0, 1]`.
    pub interval: (f64, f64),
    /// `k₀`.
    pub from_run: usize,
    /// Events pooled.
    pub events: u64,
    /// `κ̂ = ln(1/λ̂)/ln ρ(A)` and its interval (from the interval of `λ̂`;
    /// `None` for `ρ(A) ≤ 1`, where failure runs do not grow the error).
    pub tail_index: Option<(f64, (f64, f64))>,
}

/// `ŝ_k` per run length, over the units (`units[u]` the type's counts in unit `u`).
pub fn delivery_by_run(units: &[&RunCounts]) -> Vec<Estimate> {
    (0..RUN_BINS)
        .map(|k| {
            let num: Vec<f64> = units.iter().map(|u| u.delivered[k] as f64).collect();
            let den: Vec<f64> = units.iter().map(|u| u.attempts[k] as f64).collect();
            ratio(&num, &den)
        })
        .collect()
}

/// The failure-run rate from the counts, starting at the longest run
/// length `k₀ ≤ MAX_START` with at least `MIN_TAIL_EVENTS` events at or
/// beyond it (or `k₀ = 1`); `None` without events after a failure.
pub fn failure_run_rate(units: &[&RunCounts], rho: f64) -> Option<RunRate> {
    let beyond = |k: usize| -> u64 { units.iter().map(|u| u.attempts[k..].iter().sum::<u64>()).sum() };
    let from_run = (1..=MAX_START).rev().find(|&k| beyond(k) >= MIN_TAIL_EVENTS).unwrap_or(1);
    let events = beyond(from_run);
    if events == 0 {
        return None;
    }
    let num: Vec<f64> = units.iter().map(|u| u.delivered[from_run..].iter().sum::<u64>() as f64).collect();
    let den: Vec<f64> = units.iter().map(|u| u.attempts[from_run..].iter().sum::<u64>() as f64).collect();
    let s = ratio(&num, &den);
    let value = 1.0 - s.value;
    let half = 1.96 * s.se;
    let interval = if half.is_finite() {
        ((value - half).clamp(0.0, 1.0), (value + half).clamp(0.0, 1.0))
    } else {
        (0.0, 1.0)
    };
    let index = |l: f64| if l <= 0.0 { f64::INFINITY } else { (1.0 / l).ln() / rho.ln() };
    let tail_index = (rho > 1.0).then(|| (index(value), (index(interval.1), index(interval.0))));
    Some(RunRate { value, se: s.se, interval, from_run, events, tail_index })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_geometric_run_law_gives_its_rate_and_index() {
        // Every event delivered with probability 0.6 whatever its run:
        // λ = 0.4, κ = ln(2.5)/ln(1.5).
        let mk = |scale: u64| {
            let mut c = RunCounts { attempts: vec![0; RUN_BINS], delivered: vec![0; RUN_BINS] };
            let mut n = 1e9 * scale as f64;
            for k in 0..RUN_BINS {
                c.attempts[k] = n as u64;
                c.delivered[k] = (0.6 * n).round() as u64;
                n *= 0.4;
            }
            c
        };
        let (a, b) = (mk(1), mk(2));
        let r = failure_run_rate(&[&a, &b], 1.5).unwrap();
        assert!(r.from_run >= 5 && r.events >= MIN_TAIL_EVENTS, "{r:?}");
        assert!((r.value - 0.4).abs() < 2e-3, "{r:?}");
        let (k, (lo, hi)) = r.tail_index.unwrap();
        assert!((k - (2.5f64).ln() / (1.5f64).ln()).abs() < 0.02 && lo <= k && k <= hi, "{r:?}");
        assert!(failure_run_rate(&[&a], 0.9).unwrap().tail_index.is_none());
    }
}
