//! `etde rate`: the constant threshold `k(α)` of `[policy] kind = "rate"`
//! for every rate of a list, with the rates and distortions it gives.
//!
//! The rates are sorted (largest first) and dealt round-robin to
//! [`RUNS`] runs; within a run each root-find starts from the previous
//! thresholds (extrapolated), so that a table costs a few evolutions per
//! rate. The runs are fixed whatever the threads (`Par` only schedules
//! them), so the bits do not depend on the threads; each root is bracketed
//! and polished to [`crate::tolerances::RATE_ROOT_TOL`].

use crate::config::{NetworkChoice, RateJob};
use crate::error::EtdeError;
use crate::model::rate::{csma_delivery, solve_rate, CurveErrors, CurvePoint, Guess, RatePlant};
use crate::par::Par;
use crate::progress::Progress;
use crate::tolerances::RATE_ROW_TOL;

/// Runs of warm-started root-finds a table is dealt to (the parallelism
/// available to it; fixed, so that results do not depend on the threads).
pub(crate) const RUNS: usize = 8;

/// One row of the table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateRow {
    /// `α`.
    pub alpha: f64,
    /// The delivery probability `s` (given, or the network's at this rate).
    pub delivery: f64,
    /// `k(α)` and the figures there.
    pub point: CurvePoint,
    /// Their error estimates.
    pub errors: CurveErrors,
    /// Error estimate of `k(α)`.
    pub delta_error: f64,
    /// Evolutions the root-find spent.
    pub evaluations: usize,
    /// `dτ/dΔ` at `k(α)`.
    pub slope: f64,
}

/// Everything the table run produces.
#[derive(Debug, Clone)]
pub struct RateOutput {
    /// The validated job.
    pub job: RateJob,
    /// One row per rate, in the job's order.
    pub rows: Vec<RateRow>,
}

/// The delivery probability at rate `alpha`.
fn delivery_at(job: &RateJob, alpha: f64, key: &str) -> Result<f64, EtdeError> {
    match &job.plant.network {
        NetworkChoice::Fixed { delivery, .. } => Ok(*delivery),
        NetworkChoice::Csma { csma, nodes } => csma_delivery(csma, *nodes, alpha, job.of, key),
    }
}

/// One rate, with a guess of its threshold.
fn row(job: &RateJob, i: usize, guess: Option<Guess>, progress: &Progress) -> Result<RateRow, EtdeError> {
    let alpha = job.rates[i];
    let key = format!("rates.values.{}", i + 1);
    let s = delivery_at(job, alpha, &key)?;
    let target = job.of.event_rate(alpha, s);
    if target >= 1.0 {
        return Err(crate::error::invalid(
            &key,
            alpha,
            &format!(
                "a delivery rate below the delivery probability s = {s:.6} (at most one event per period)"
            ),
        ));
    }
    let plant = RatePlant { a: job.plant.a, noise_var: job.plant.noise_var, delivery: s, delays: None };
    let sol = solve_rate(&plant, target, guess, &job.plant.params, &key, progress)?;
    // A root-find that ended away from its target must not become a row
    // (a guard: the far-threshold regime reaches what underflowed before).
    let got = sol.point.event_rate;
    if !(got.is_finite() && (got - target).abs() <= RATE_ROW_TOL * target) {
        return Err(EtdeError::Numerics(format!(
            "`{key}` = {alpha}: the threshold found (Δ = {}) gives an event rate of {got:e}, not the target {target:e}; \
             the rate is out of this engine's reach for this plant",
            sol.point.delta
        )));
    }
    Ok(RateRow {
        alpha,
        delivery: s,
        point: CurvePoint::of(&sol.point, s),
        errors: CurveErrors::between(&sol.point, &sol.refined, s),
        delta_error: sol.delta_error,
        evaluations: sol.evaluations,
        slope: sol.slope,
    })
}

/// Run a validated `rate` job.
pub fn run_rate(job: RateJob, par: Par, progress: &Progress) -> Result<RateOutput, EtdeError> {
    let n = job.rates.len();
    // Largest rate first (the cheapest evolutions), so that every small
    // rate starts from its neighbours; rows dealt round-robin to the runs,
    // which balances the costly small rates.
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| job.rates[b].total_cmp(&job.rates[a]));
    let chunks = RUNS.min(n).max(1);
    let runs = par.map_indexed(chunks, |c| {
        let mut out: Vec<(usize, RateRow)> = Vec::new();
        for &i in order.iter().skip(c).step_by(chunks) {
            let guess = extrapolate(&out, job.rates[i]);
            let r = row(&job, i, guess, progress)?;
            out.push((i, r));
            progress.report("rate table: rates of this thread", out.len(), Some(n.div_ceil(chunks)));
        }
        Ok::<_, EtdeError>(out)
    });
    let mut rows: Vec<Option<RateRow>> = vec![None; n];
    for run in runs {
        for (i, r) in run? {
            rows[i] = Some(r);
        }
    }
    let rows = rows
        .into_iter()
        .map(|r| r.ok_or_else(|| EtdeError::Internal("a rate of the table was not solved".into())))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(RateOutput { job, rows })
}

/// The threshold at `alpha` extrapolated from the solved rates: the
/// parabola through the last three in `(ln α, ln Δ)` (for small rates
/// `Δ` grows like a power of `1/α`), a line through two, the last one's
/// threshold with one; with the last slope `dτ/dΔ`.
fn extrapolate(done: &[(usize, RateRow)], alpha: f64) -> Option<Guess> {
    let last = done.last()?.1;
    let pts: Vec<(f64, f64)> =
        done.iter().rev().take(3).map(|(_, r)| (r.alpha.ln(), r.point.delta.ln())).collect();
    let x = alpha.ln();
    let g = match pts.as_slice() {
        [(x0, y0), (x1, y1), (x2, y2)] if (x0 - x1) * (x1 - x2) * (x0 - x2) != 0.0 => {
            let l0 = (x - x1) * (x - x2) / ((x0 - x1) * (x0 - x2));
            let l1 = (x - x0) * (x - x2) / ((x1 - x0) * (x1 - x2));
            let l2 = (x - x0) * (x - x1) / ((x2 - x0) * (x2 - x1));
            (y0 * l0 + y1 * l1 + y2 * l2).exp()
        }
        [(x0, y0), (x1, y1), ..] if (x0 - x1).abs() > 0.0 => (y0 + (y0 - y1) / (x0 - x1) * (x - x0)).exp(),
        _ => last.point.delta,
    };
    let delta = if g.is_finite() && g > 0.0 { g } else { last.point.delta };
    Some(Guess { delta, slope: last.slope })
}
