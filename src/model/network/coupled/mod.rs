//! The coupled network model: contention correlated across periods.
//!
//! Bianchi's and the exact intra-period model draw each period's
//! contenders afresh. In the real network a loop that failed retries in
//! the next period together with the loops it collided with, so failures
//! come in runs: the delivery probability of an event falls with the
//! length `k` of the loop's current run of failed periods. This model
//! computes that law, `s_k`, from the loops' own event probabilities by
//! class (the network's view of a loop, [`LoopView`]) and the exact
//! protocol, through a Markov chain on the tagged loop's state and the
//! number of other loops in a failure run ([`closure`]; the user guide's
//! chapter "the coupled network model" has the construction and its
//! measured accuracy). Its limit `s_∞ = 1 − λ*` gives the decay rate
//! `λ*` of long failure runs, and with it the tail index of the error.

pub mod closure;
pub mod contention;
pub mod view;

pub use closure::Closure;
pub use contention::ContentionTables;
pub use view::LoopView;

use crate::engine::scalar::DeliveryLaw;
use crate::error::EtdeError;
use crate::model::fixed_point::StopReason;
use crate::tolerances::{CHAIN_TAIL_TOL, CHAIN_TOL};
use closure::{Chain, Others, Tagged};

/// Settings of the coupled model's chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoupledParams {
    /// Stop when no weight of the joint law moves by more than this in a period.
    pub tol: f64,
    /// Periods at most.
    pub max_iters: usize,
    /// Stop the failure-run rate's iteration when it moves by less than this.
    pub tail_tol: f64,
    /// Its periods at most.
    pub tail_iters: usize,
    /// Whether to compute `λ*` at all (an inner iteration that needs only
    /// `s_k` skips it: `failure_run_rate` is then NaN).
    pub failure_run_rate: bool,
}

impl Default for CoupledParams {
    fn default() -> Self {
        Self {
            tol: CHAIN_TOL,
            max_iters: 20_000,
            tail_tol: CHAIN_TAIL_TOL,
            tail_iters: 20_000,
            failure_run_rate: true,
        }
    }
}

/// One loop type of a coupled network.
#[derive(Debug, Clone, Copy)]
pub struct CoupledType<'a> {
    /// The type's view as the tagged loop, with run states up to the run
    /// length whose delivery is wanted.
    pub view: &'a LoopView,
    /// The type's view as one of the others (coarser: fewer states make
    /// the chain cheaper).
    pub others_view: &'a LoopView,
    /// Loops of this type.
    pub count: usize,
}

/// A loop type's delivery by run length in the coupled network.
#[derive(Debug, Clone, PartialEq)]
pub struct RunDelivery {
    /// `s_k`, `k = 0..=K`: the probability that an event after `k`
    /// consecutive failed periods is delivered (the last pools `k ≥ K`;
    /// `k = 0` pools the fresh states).
    pub by_run: Vec<f64>,
    /// The delivery by view state, as the class-resolved evolution reads
    /// it: fresh states by delay, run states by run length.
    pub law: DeliveryLaw,
    /// `λ*`: the decay rate of long failure runs of a pending loop
    /// (`1 − lim s_k`).
    pub failure_run_rate: f64,
    /// Periods the chain took.
    pub iterations: usize,
    /// Why the chain stopped.
    pub reason: StopReason,
    /// Why the failure-run rate's iteration stopped.
    pub tail_reason: StopReason,
}

/// The chains a run delivery (`run_delivery_from`) ended with, to start the next one of a
/// nearby network from (the coupled fixed point's iterations).
#[derive(Debug, Clone, Default)]
pub struct WarmStart(Vec<Chain>);

/// `s_k` and `λ*` for every loop type.
#[cfg(test)]
pub(crate) fn run_delivery(
    persistence: &[f64],
    types: &[CoupledType<'_>],
    params: &CoupledParams,
    closure: Closure,
) -> Result<Vec<RunDelivery>, EtdeError> {
    run_delivery_from(persistence, types, params, closure, &mut WarmStart::default())
}

/// [`run_delivery`] starting from `warm` where its chains fit the views,
/// and leaving the new chains there.
pub(crate) fn run_delivery_from(
    persistence: &[f64],
    types: &[CoupledType<'_>],
    params: &CoupledParams,
    closure: Closure,
    warm: &mut WarmStart,
) -> Result<Vec<RunDelivery>, EtdeError> {
    let mut out = Vec::with_capacity(types.len());
    let mut chains = Vec::with_capacity(types.len());
    for (t, ty) in types.iter().enumerate() {
        let others: Vec<(&LoopView, usize)> = types
            .iter()
            .enumerate()
            .map(|(u, o)| (o.others_view, if u == t { o.count.saturating_sub(1) } else { o.count }))
            .filter(|&(_, n)| n > 0)
            .collect();
        let others = Others::new(&others);
        let start = warm.0.get(t).filter(|c| c.fits(view_len(ty.view), &others)).cloned();
        let (r, chain) = one_type(persistence, ty.view, &others, params, closure, start)?;
        out.push(r);
        chains.push(chain);
    }
    warm.0 = chains;
    Ok(out)
}

fn view_len(v: &LoopView) -> usize {
    v.len()
}

fn one_type(
    persistence: &[f64],
    view: &LoopView,
    others: &Others,
    params: &CoupledParams,
    closure: Closure,
    start: Option<Chain>,
) -> Result<(RunDelivery, Chain), EtdeError> {
    let tables = ContentionTables::new(others.count, persistence);
    let mut chain = start.unwrap_or_else(|| Chain::start(view, others));
    let mut iterations = 0;
    let reason = loop {
        let next = chain.step(view, others, &tables, Tagged::Free, closure);
        let moved = next.distance(&chain);
        chain = next;
        iterations += 1;
        if !moved.is_finite() {
            break StopReason::Diverged;
        }
        if moved <= params.tol {
            break StopReason::Converged;
        }
        if iterations >= params.max_iters {
            break StopReason::MaxIters;
        }
    };
    tracing::debug!(iterations, ?reason, states = view.len(), others = others.states(), "coupled chain");
    let per_state = chain.deliveries(view, others, &tables);
    let mut pooled = vec![(0.0, 0.0); view.run_cap() + 1];
    for (x, &(num, den)) in per_state.iter().enumerate() {
        let k = view.run_length(x);
        pooled[k].0 += num;
        pooled[k].1 += den;
    }
    let ratio = |v: &[(f64, f64)]| -> Vec<f64> {
        let r = v.iter().map(|&(num, den)| if den > 0.0 { num / den } else { f64::NAN }).collect();
        fill_gaps(r, tables.delivery(0))
    };
    let by_run = ratio(&pooled);
    let state = ratio(&per_state);
    let fresh: Vec<f64> = (0..view.len()).filter(|&x| !view.in_run(x)).map(|x| state[x]).collect();
    let run: Vec<f64> = (0..view.len()).filter(|&x| view.in_run(x)).map(|x| state[x]).collect();
    let law = DeliveryLaw { fresh, run: if run.is_empty() { vec![by_run[0]] } else { run } };
    let (failure_run_rate, tail_reason) = if params.failure_run_rate {
        // The others' law where the tagged loop is deepest in a run: the
        // longest run that carries weight (a lightly loaded network may
        // never reach the cap), else the whole chain.
        let deepest = (0..view.len())
            .filter(|&x| view.in_run(x) && chain.at(x).total() > 0.0)
            .max_by_key(|&x| view.run_length(x))
            .map_or_else(|| chain.pooled(), |x| chain.at(x));
        failure_run_rate(&deepest, view, others, &tables, params, closure)
    } else {
        (f64::NAN, StopReason::MaxIters)
    };
    Ok((RunDelivery { by_run, law, failure_run_rate, iterations, reason, tail_reason }, chain))
}

/// Run lengths the chain never reached take the previous value (the first
/// a lone loop's delivery).
fn fill_gaps(mut v: Vec<f64>, alone: f64) -> Vec<f64> {
    let mut prev = alone;
    for x in v.iter_mut() {
        if x.is_finite() {
            prev = *x;
        } else {
            *x = prev;
        }
    }
    v
}

/// `λ*`: the others' law given a long run of the tagged loop, iterated
/// with the tagged loop pending and failing in every period; the fraction
/// of weight that survives a period converges to `λ*`.
fn failure_run_rate(
    start: &Chain,
    view: &LoopView,
    others: &Others,
    tables: &ContentionTables,
    params: &CoupledParams,
    closure: Closure,
) -> (f64, StopReason) {
    let mut chain = start.clone();
    let total = chain.total();
    if total.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return (f64::NAN, StopReason::Diverged);
    }
    chain.scale(1.0 / total);
    let mut last = f64::NAN;
    for it in 0..params.tail_iters {
        let mut next = chain.step(view, others, tables, Tagged::AlwaysLosing, closure);
        let kept = next.total();
        if !(kept.is_finite() && kept > 0.0) {
            return (kept.max(0.0), StopReason::Converged);
        }
        next.scale(1.0 / kept);
        chain = next;
        if (kept - last).abs() <= params.tail_tol {
            tracing::debug!(iterations = it + 1, rate = kept, "failure-run rate");
            return (kept, StopReason::Converged);
        }
        last = kept;
    }
    (last, StopReason::MaxIters)
}

#[cfg(test)]
mod tests;
