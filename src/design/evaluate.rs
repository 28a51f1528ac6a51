//! One design point: the job at the point's values, the network's steady
//! state (the coupled model by default), each loop's thresholds for its
//! targets with `delays = "auto"`, and the objective. The fast path of
//! `etde thresholds` (one grid, no refined run); the chosen design is then
//! rerun by `etde thresholds` itself for its table and error estimates.

use super::problem::{DesignProblem, Objective};
use crate::config::{self, NetworkChoice};
use crate::engine::scalar::{solve, DensitySelection, EvolutionRequest};
use crate::engine::{Horizon, Schedule};
use crate::error::EtdeError;
use crate::model::certificate::{certify, Certificate, CertificateStatus, ThresholdBound};
use crate::model::fixed_point::{FixedPointParams, StopReason};
use crate::model::joint::LoopType;
use crate::par::Par;
use crate::progress::Progress;

/// What one design point gives.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Per loop type: `Σ_d π(I,d) tr Cov φ_d` (∞ where the sum diverges).
    pub variance: Vec<f64>,
    /// Per loop type: `π(I,0)`.
    pub reliability: Vec<f64>,
    /// Per loop type: `τ = π(I,0)/s`.
    pub event_rate: Vec<f64>,
    /// Per loop type: `s`.
    pub delivery: Vec<f64>,
    /// Loops per type.
    pub counts: Vec<usize>,
    /// The objective (as reported: reliability is a reliability).
    pub value: f64,
    /// `None` when feasible, else the constraint that fails.
    pub violation: Option<String>,
    /// `Σ_j max(0, V_j / cap − 1)`: how far over the variance cap (0 when
    /// within it or without a cap), plus `Σ_j max(0, r_j − (1 − margin))`
    /// over the certificate's limit with `design.certified`.
    pub excess: f64,
    /// Per loop type: the worst-contention ratio `r = (1 − s_worst) ρ²`.
    pub worst_contention_ratio: Vec<f64>,
    /// Per loop type: the real-network certificate's answer.
    pub certificate: Vec<CertificateStatus>,
}

/// Relative excess over the variance cap still counted as meeting it.
pub(crate) const CAP_TOL: f64 = 1e-6;

impl Evaluation {
    /// The minimised figure: the objective (negated when maximised), plus a
    /// penalty above any feasible value where a constraint fails.
    ///
    /// Over the variance cap the penalty is exact and continuous,
    /// `1e3 (1 + |objective|) × excess`, so that the search can settle on
    /// the cap from either side; a diverging variance costs 1e9.
    pub fn cost(&self, obj: Objective) -> f64 {
        let base = if obj.maximise() { -self.value } else { self.value };
        if self.variance.iter().any(|v| !v.is_finite()) {
            return crate::tolerances::DESIGN_DIVERGING_COST;
        }
        base + 1e3 * (1.0 + self.value.abs()) * self.excess
    }
}

/// A design point as the search sees it.
#[derive(Debug, Clone, PartialEq)]
pub enum Point {
    /// Evaluated (feasible or not: see [`Evaluation::violation`]).
    Evaluated(Evaluation),
    /// Infeasible before any figure exists, for one of the reasons of
    /// [`evaluate_point`] (in words).
    Infeasible(String),
}

/// Theorem 2's condition on a loop's limiting target fails,
/// `(1 − p_∞ s) A² ≥ 1`: the error density spreads without bound there.
fn unstable_limit(a: f64, p_limit: f64, s: f64) -> bool {
    (1.0 - p_limit * s) * a * a >= 1.0
}

/// Evaluate the design at `x`: an infeasible point is an error saying why.
pub fn evaluate(pb: &DesignProblem, x: &[f64], progress: &Progress) -> Result<Evaluation, EtdeError> {
    match evaluate_point(pb, x, progress)? {
        Point::Evaluated(e) => Ok(e),
        Point::Infeasible(why) => Err(EtdeError::Numerics(format!("the design is infeasible: {why}"))),
    }
}

/// Evaluate the design at `x`. Two kinds of point have no evaluation and
/// are [`Point::Infeasible`]: the network has no steady state there (the
/// joint fixed point saturates, delivery → 0), or a loop's thresholds
/// cannot be synthesised where its limiting target fails Theorem 2's
/// condition `(1 − p_∞ s) A² ≥ 1` (the density outgrows the grid). Every
/// other error (bad input, a numerical failure at a stable point) is an
/// error.
pub fn evaluate_point(pb: &DesignProblem, x: &[f64], progress: &Progress) -> Result<Point, EtdeError> {
    let job = pb.point(x)?;
    let NetworkChoice::Csma { csma, nodes } = &job.network else {
        return Err(EtdeError::Unsupported("`design` needs a CSMA network".into()));
    };
    let counts = job.counts(*nodes);
    // The search needs the objective to ~1e-10, not to rounding: a looser
    // horizon keeps slowly decaying designs cheap, and the smallest window
    // (no density is kept) keeps steep plants' grids small (the chosen
    // design is rerun by `etde thresholds` at the job's own numerics).
    let mut params = job.params;
    params.horizon_tol = params.horizon_tol.max(crate::tolerances::SEARCH_HORIZON_TOL);
    params.window_points = params.window_points.min(crate::tolerances::SEARCH_WINDOW_POINTS);
    let types = job.loop_types(&counts);
    let sol = match crate::model::steady::solve(
        &types,
        csma,
        &params,
        &FixedPointParams::default(),
        Par::Seq,
        progress,
    ) {
        Ok(sol) => sol,
        Err(e) if csma.model == crate::model::network::NetworkModel::Coupled => {
            return coupled_failure(&job.loops, &types, csma, &params, e, progress)
        }
        Err(e) => return Err(e),
    };
    if sol.report.reason == StopReason::Saturated {
        return Ok(Point::Infeasible(format!(
            "the network has no steady state (delivery {:.1e}: busy -> 1)",
            crate::reduce::max_nan(sol.delivery.iter().copied())
        )));
    }
    let (mut variance, mut reliability, mut violation, mut excess) = (Vec::new(), Vec::new(), None, 0.0);
    let worst = job.network.worst_contention();
    let certs: Vec<Certificate> =
        job.loops.iter().map(|l| certify(worst.clone(), l.a.abs(), l.policy.threshold_bound())).collect();
    if pb.certified {
        (excess, violation) = certified_excess(&certs, pb.certified_margin);
    }
    for (k, (l, &s)) in job.loops.iter().zip(&sol.delivery).enumerate() {
        let req = EvolutionRequest::new(l.a, l.noise_var, s, Schedule::Targets(l.targets.clone()))
            .params(params)
            .keep(DensitySelection::None)
            .horizon(Horizon::Auto { limit: Some(l.policy.limit()) });
        let req = req.law_if(sol.law(k));
        let ev = match solve(&req, Par::Seq, progress) {
            Ok(ev) => ev,
            Err(e) if unstable_limit(l.a, l.policy.limit(), s) => {
                return Ok(Point::Infeasible(format!(
                    "loop {}: (1 - p s) A^2 = {:.4} >= 1 at delivery s = {s:.4}, and its thresholds fail ({e})",
                    k + 1,
                    (1.0 - l.policy.limit() * s) * l.a * l.a
                )));
            }
            Err(e) => return Err(e),
        };
        let no_horizon = || EtdeError::Internal("a design evaluation kept no horizon estimate".into());
        let (res, h) = (ev.result, ev.horizon.ok_or_else(no_horizon)?);
        let idle = res.idle(s);
        let v = h.expected_variance.map_or(f64::INFINITY, |v| v.value);
        if !v.is_finite() && violation.is_none() {
            violation = Some(format!("loop {}: the expected variance diverges (unstable)", k + 1));
        }
        if let (Some(cap), true) = (pb.variance_cap, v.is_finite()) {
            excess += (v / cap - 1.0).max(0.0);
            if v > cap * (1.0 + CAP_TOL) && violation.is_none() {
                violation = Some(format!(
                    "loop {}: expected variance {v:.6} above design.variance_cap = {cap}",
                    k + 1
                ));
            }
        }
        if let Some(cap) = pb.certified_variance_cap {
            let (e, why) = certified_cap_excess(k, &certs[k], l, &res.thresholds, cap);
            excess += e;
            violation = violation.or(why);
        }
        variance.push(v);
        reliability.push(idle.pi_idle[0]);
    }
    let value = objective(pb.objective, &variance, &reliability, &sol.event_rate, &counts);
    Ok(Point::Evaluated(Evaluation {
        variance,
        reliability,
        event_rate: sol.event_rate.clone(),
        delivery: sol.delivery.clone(),
        counts,
        value,
        violation,
        excess,
        worst_contention_ratio: certs.iter().map(|c| c.ratio).collect(),
        certificate: certs.iter().map(|c| c.status).collect(),
    }))
}

/// The design's objective from the loops' figures (`counts` loops of each type).
fn objective(
    objective: Objective,
    variance: &[f64],
    reliability: &[f64],
    rate: &[f64],
    counts: &[usize],
) -> f64 {
    let total = |v: &[f64]| v.iter().zip(counts).map(|(a, &c)| a * c as f64).sum::<f64>();
    match objective {
        Objective::TotalVariance => total(variance),
        Objective::WorstVariance => crate::reduce::max_nan(variance.iter().copied()),
        Objective::WorstReliability => crate::reduce::min_nan(reliability.iter().copied()),
        Objective::EventRate => total(rate),
    }
}

/// The coupled model evolves every loop inside its fixed point: where it
/// fails at a point at which a loop's limiting target fails Theorem 2 at
/// the exact model's delivery (the density outgrows the grid there), the
/// point is infeasible; any other failure is an error.
fn coupled_failure(
    loops: &[crate::config::ThresholdLoop],
    types: &[LoopType],
    csma: &crate::model::network::Csma,
    params: &crate::engine::scalar::EvolutionParams,
    e: EtdeError,
    progress: &Progress,
) -> Result<Point, EtdeError> {
    let exact =
        crate::model::network::Csma { model: crate::model::network::NetworkModel::Exact, ..csma.clone() };
    let start = crate::model::joint::solve(types, &exact, params, &FixedPointParams::default(), progress)?;
    match loops.iter().zip(&start.delivery).position(|(l, &s)| unstable_limit(l.a, l.policy.limit(), s)) {
        Some(k) => Ok(Point::Infeasible(format!(
            "loop {}: (1 - p s) A^2 >= 1 at the exact model's delivery, and the coupled model fails ({e})",
            k + 1
        ))),
        None => Err(e),
    }
}

/// With `design.certified_variance_cap`: loop `k`'s excess over the cap of
/// its certified variance bound (1 and the reason where it has none: not
/// certified) and the violation, if any.
fn certified_cap_excess(
    k: usize,
    cert: &Certificate,
    l: &config::ThresholdLoop,
    thresholds: &[f64],
    cap: f64,
) -> (f64, Option<String>) {
    let bound = (cert.status == CertificateStatus::Certified)
        .then(|| {
            crate::model::certified_variance::certified_variance_scalar(
                l.a,
                l.noise_var,
                crate::model::stability::delta_max(thresholds),
                cert.worst.delivery,
            )
        })
        .flatten();
    match bound {
        None => (
            1.0 + (cert.ratio - 1.0).max(0.0),
            Some(format!(
                "loop {}: not certified in the real network (r = {:.6}), so it has no certified variance bound \
                 (design.certified_variance_cap = {cap})",
                k + 1,
                cert.ratio
            )),
        ),
        Some(b) => {
            let over = b.value > cap * (1.0 + CAP_TOL);
            let why = over.then(|| {
                format!(
                    "loop {}: certified variance bound {:.6} above design.certified_variance_cap = {cap}",
                    k + 1,
                    b.value
                )
            });
            ((b.value / cap - 1.0).max(0.0), why)
        }
    }
}

/// With `design.certified`: how far the loops are over the certificate's
/// limit `1 − margin` (plus 1 for a loop it does not cover) and the first
/// loop that fails it.
fn certified_excess(certs: &[Certificate], margin: f64) -> (f64, Option<String>) {
    let limit = 1.0 - margin;
    let (mut excess, mut violation) = (0.0, None);
    for (k, c) in certs.iter().enumerate() {
        excess += (c.ratio - limit).max(0.0);
        if violation.is_none() {
            if let ThresholdBound::Unbounded(why) = &c.bound {
                excess += 1.0;
                violation = Some(format!(
                    "loop {}: not covered by the real-network certificate ({why}); \
                     set design.certified = false to design for the paper's model only",
                    k + 1
                ));
            } else if c.ratio > limit {
                violation = Some(format!(
                    "loop {}: not certified in the real network: worst-contention ratio r = {:.6} > \
                     1 - design.certified_margin = {limit} (design.certified = true)",
                    k + 1,
                    c.ratio
                ));
            }
        }
    }
    (excess, violation)
}
