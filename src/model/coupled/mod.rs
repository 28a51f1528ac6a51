//! The coupled network's fixed point: each loop type's class-resolved
//! evolution under its delivery law `s_k` gives the network's view of the
//! loop (class masses and event probabilities); the counted closure
//! ([`crate::model::network::coupled`]) gives every type's `s_k` from the
//! views; iterate until the laws stop moving. The start is the exact
//! intra-period model's fixed point (one `s` for every `k`).

use crate::engine::scalar::DeliveryLaw;
use crate::model::fixed_point::StopReason;
use crate::model::network::coupled::CoupledParams;

mod solve;
pub use solve::solve;

/// The model error estimate of a figure from its value under the counted
/// closure and under the next lower one ([`crate::tolerances::COUPLED_MODEL_ERROR_FACTOR`]).
pub(crate) fn model_error(counted: f64, lower: f64) -> f64 {
    crate::tolerances::COUPLED_MODEL_ERROR_FACTOR * (counted - lower).abs()
        + crate::tolerances::COUPLED_MODEL_ERROR_FLOOR * counted.abs()
}

/// [`model_error`] of an event probability (an absolute floor).
pub(crate) fn model_error_p(counted: f64, lower: f64) -> f64 {
    crate::tolerances::COUPLED_MODEL_ERROR_FACTOR * (counted - lower).abs()
        + crate::tolerances::COUPLED_P_EVENT_FLOOR
}

/// Settings of the coupled fixed point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoupledSettings {
    /// Fresh states of a loop's view (delays from `fresh_cap` on pooled).
    pub fresh_cap: usize,
    /// Run lengths with a delivery of their own (`s_k`, `k < run_cap`; the
    /// last pools the longer runs).
    pub run_cap: usize,
    /// Fresh states of the view of a loop among the others.
    pub others_fresh_cap: usize,
    /// Run states of the view of a loop among the others.
    pub others_run_cap: usize,
    /// Stop when no `s_k` moves by more than this.
    pub tol: f64,
    /// Iterations at most.
    pub max_iters: usize,
    /// The closure's chain.
    pub chain: CoupledParams,
}

impl Default for CoupledSettings {
    fn default() -> Self {
        Self {
            fresh_cap: 8,
            run_cap: 16,
            others_fresh_cap: 8,
            others_run_cap: 8,
            tol: crate::tolerances::COUPLED_TOL,
            max_iters: 200,
            chain: CoupledParams::default(),
        }
    }
}

/// One loop type in the coupled network.
#[derive(Debug, Clone, PartialEq)]
pub struct CoupledLoop {
    /// The delivery of an event by the loop's class (fresh by delay, runs
    /// by length): what the class-resolved evolution reads.
    pub law: DeliveryLaw,
    /// `s_k`, `k = 0..=K`: the delivery by run length alone (`k = 0`
    /// pooling the fresh classes, `K` the longer runs).
    pub by_run: Vec<f64>,
    /// `λ*`, the decay rate of long failure runs (`1 − lim s_k`).
    pub failure_run_rate: f64,
    /// The same law by the next lower closure (the others independent
    /// given the loop's state), at the same views: the model-error
    /// indicator.
    pub law_independent: DeliveryLaw,
    /// `s_k` by the lower closure.
    pub by_run_independent: Vec<f64>,
    /// `λ*` by the lower closure.
    pub failure_run_rate_independent: f64,
    /// `τ`, events per period.
    pub event_rate: f64,
    /// The mean delivery probability of an event, `π(I,0)/τ`.
    pub delivery: f64,
}

/// The coupled network's fixed point.
#[derive(Debug, Clone, PartialEq)]
pub struct CoupledNetwork {
    /// Per loop type.
    pub loops: Vec<CoupledLoop>,
    /// Iterations of the fixed point.
    pub iterations: usize,
    /// The last largest change of an `s_k`.
    pub residual: f64,
    /// Why it stopped.
    pub reason: StopReason,
}
