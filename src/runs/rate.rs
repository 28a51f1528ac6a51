//! `etde rate`: the constant threshold `k(α)` of `[policy] kind = "rate"`
//! for every rate of a list, with the rates and distortions it gives.
//!
//! The rates are sorted (largest first) and cut into [`RUNS`] runs of
//! neighbouring rates; within a run each root-find starts from the
//! previous thresholds (extrapolated), so that a table costs a few
//! evolutions per rate. The refined evaluations that give the error
//! estimates come afterwards, every root's side by side. The runs are
//! fixed whatever the threads (`Par` only schedules them, and splits the
//! large evolutions' kernels), so the bits do not depend on the threads;
//! each root is bracketed and polished to
//! [`crate::tolerances::RATE_ROOT_TOL`].

use crate::config::{NetworkChoice, RateJob};
use crate::error::EtdeError;
use crate::model::rate::{
    csma_delivery, find_root, refine_root, CurveErrors, CurvePoint, Guess, RatePlant, RateRoot,
};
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

/// The plant and target of rate `i`, with its job key.
fn rate_plant(job: &RateJob, i: usize) -> Result<(RatePlant, f64, String), EtdeError> {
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
    Ok((plant, target, key))
}

/// The root of rate `i`, from a guess of its threshold, with its curve
/// point and its plant.
fn root(
    job: &RateJob,
    i: usize,
    guess: Option<Guess>,
    par: Par,
    progress: &Progress,
) -> Result<(RateRoot, CurvePoint, RatePlant), EtdeError> {
    let (plant, target, key) = rate_plant(job, i)?;
    let root = find_root(&plant, target, guess, &job.plant.params, &key, par, progress)?;
    // A root-find that ended away from its target must not become a row
    // (a guard: the far-threshold regime reaches what underflowed before).
    let got = root.point.event_rate;
    if !(got.is_finite() && (got - target).abs() <= RATE_ROW_TOL * target) {
        return Err(EtdeError::Numerics(format!(
            "`{key}` = {}: the threshold found (Δ = {}) gives an event rate of {got:e}, not the target {target:e}; \
             the rate is out of this engine's reach for this plant",
            job.rates[i], root.point.delta
        )));
    }
    let point = CurvePoint::of(&root.point, plant.delivery);
    Ok((root, point, plant))
}

/// Rate `i`'s row: its root on `plant` with the refined evaluation there.
fn row(
    job: &RateJob,
    i: usize,
    (root, plant): (RateRoot, RatePlant),
    par: Par,
    progress: &Progress,
) -> Result<RateRow, EtdeError> {
    let s = plant.delivery;
    let sol = refine_root(&plant, root, &job.plant.params, par, progress)?;
    Ok(RateRow {
        alpha: job.rates[i],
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
    run_rate_then(job, par, progress, |_, _| ()).map(|(t, _)| t)
}

/// [`run_rate`], and `then(job, points)` on the roots' curve points (base
/// settings, in the job's order) as soon as every root is found, beside
/// the refined runs still going (the table's Lagrangian points).
pub fn run_rate_then<T: Send>(
    job: RateJob,
    par: Par,
    progress: &Progress,
    then: impl FnOnce(&RateJob, Vec<CurvePoint>) -> T + Send + Sync,
) -> Result<(RateOutput, T), EtdeError> {
    let n = job.rates.len();
    // Largest rate first (the cheapest evolutions), cut into runs of
    // neighbours, so that every rate but a run's first starts from the
    // rates just above it. The smallest rates' run costs most: it starts
    // first, its large kernels split over idle threads, and each root's
    // refined evaluation is left to another thread while the run goes on.
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| job.rates[b].total_cmp(&job.rates[a]));
    let chunks = RUNS.min(n).max(1);
    let per = n.div_ceil(chunks);
    let slots = Slots::new(n, chunks);
    let left = std::sync::atomic::AtomicUsize::new(chunks);
    let then = std::sync::Mutex::new(Some(then));
    let after: std::sync::Mutex<Option<T>> = std::sync::Mutex::new(None);
    let (job_ref, slots_ref, order_ref, left_ref, then_ref, after_ref) =
        (&job, &slots, &order, &left, &then, &after);
    par.scope(move |scope| {
        for (c, failure) in slots_ref.failed.iter().enumerate() {
            scope.spawn(move |scope| {
                let block = chunks - 1 - c;
                // Each root's threshold and slope, for the next guesses.
                let mut done: Vec<(usize, Guess)> = Vec::new();
                for &i in order_ref.iter().skip(block * per).take(per) {
                    let guess = extrapolate(&done, &job_ref.rates, job_ref.rates[i]);
                    match root(job_ref, i, guess, par, progress) {
                        Ok((r, point, plant)) => {
                            *lock(&slots_ref.points[i]) = Some(point);
                            done.push((i, Guess { delta: r.point.delta, slope: r.slope }));
                            scope.spawn(move |_| {
                                let out = row(job_ref, i, (r, plant), par, progress);
                                *lock(&slots_ref.rows[i]) = Some(out);
                            });
                            progress.report("rate table: roots of this run", done.len(), Some(per));
                        }
                        Err(e) => {
                            *lock(failure) = Some(e);
                            break;
                        }
                    }
                }
                // The last run to end hands every root's point on.
                if left_ref.fetch_sub(1, std::sync::atomic::Ordering::AcqRel) == 1 {
                    let points: Option<Vec<CurvePoint>> = slots_ref.points.iter().map(|p| *lock(p)).collect();
                    if let (Some(points), Some(f)) = (points, lock(then_ref).take()) {
                        scope.spawn(move |_| *lock(after_ref) = Some(f(job_ref, points)));
                    }
                }
            });
        }
    });
    slots.finish(job, inner(after))
}

/// What the table's jobs leave, by rate (and by run for the failures).
struct Slots {
    points: Vec<std::sync::Mutex<Option<CurvePoint>>>,
    rows: Vec<std::sync::Mutex<Option<Result<RateRow, EtdeError>>>>,
    failed: Vec<std::sync::Mutex<Option<EtdeError>>>,
}

impl Slots {
    fn new(n: usize, runs: usize) -> Self {
        Self { points: empty(n), rows: empty(n), failed: empty(runs) }
    }

    /// The table, or the first failure in the runs' order, then in the
    /// rates' (the same whatever the threads).
    fn finish<T>(self, job: RateJob, after: Option<T>) -> Result<(RateOutput, T), EtdeError> {
        if let Some(e) = self.failed.into_iter().find_map(inner) {
            return Err(e);
        }
        let rows = self
            .rows
            .into_iter()
            .map(|r| {
                inner(r)
                    .unwrap_or_else(|| Err(EtdeError::Internal("a rate of the table was not solved".into())))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let after =
            after.ok_or_else(|| EtdeError::Internal("the table's points were not handed on".into()))?;
        Ok((RateOutput { job, rows }, after))
    }
}

/// `k` empty slots.
fn empty<T>(k: usize) -> Vec<std::sync::Mutex<Option<T>>> {
    (0..k).map(|_| std::sync::Mutex::new(None)).collect()
}

/// A slot's value, whether or not a holder panicked.
fn inner<T>(m: std::sync::Mutex<T>) -> T {
    m.into_inner().unwrap_or_else(|p| p.into_inner())
}

/// A lock that a panicked holder does not poison for the others.
fn lock<T>(m: &std::sync::Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// The threshold at `alpha` extrapolated from the solved rates: the
/// parabola through the last three in `(ln α, ln Δ)` (for small rates
/// `Δ` grows like a power of `1/α`), a line through two, the last one's
/// threshold with one; with the last slope `dτ/dΔ`.
fn extrapolate(done: &[(usize, Guess)], rates: &[f64], alpha: f64) -> Option<Guess> {
    let last = done.last()?.1;
    let pts: Vec<(f64, f64)> =
        done.iter().rev().take(3).map(|(i, r)| (rates[*i].ln(), r.delta.ln())).collect();
    let x = alpha.ln();
    let g = match pts.as_slice() {
        [(x0, y0), (x1, y1), (x2, y2)] if (x0 - x1) * (x1 - x2) * (x0 - x2) != 0.0 => {
            let l0 = (x - x1) * (x - x2) / ((x0 - x1) * (x0 - x2));
            let l1 = (x - x0) * (x - x2) / ((x1 - x0) * (x1 - x2));
            let l2 = (x - x0) * (x - x1) / ((x2 - x0) * (x2 - x1));
            (y0 * l0 + y1 * l1 + y2 * l2).exp()
        }
        [(x0, y0), (x1, y1), ..] if (x0 - x1).abs() > 0.0 => (y0 + (y0 - y1) / (x0 - x1) * (x - x0)).exp(),
        _ => last.delta,
    };
    let delta = if g.is_finite() && g > 0.0 { g } else { last.delta };
    Some(Guess { delta, slope: last.slope })
}
