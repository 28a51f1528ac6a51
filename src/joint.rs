//! The joint fixed point of the loops and the network: each loop's event
//! rate `τ_j` depends on its delivery probability `s_j` (through `π(I,d)`,
//! and through the density evolution when thresholds are given), and the
//! network maps all `τ` to all `s`.

use crate::error::EtdeError;
use crate::evolution::{evolve, EvolutionParams, EvolutionProblem};
use crate::fixed_point::{self, FixedPointParams, FixedPointReport};
use crate::markov::idle_distribution;
use crate::network::{Csma, NetworkState};

/// How a loop decides its events.
#[derive(Debug, Clone, PartialEq)]
pub enum Trigger {
    /// Target event probabilities `p_γ,d` (a policy).
    Targets(Vec<f64>),
    /// Thresholds `Δ_d` (the event probabilities follow from the evolution).
    Thresholds(Vec<f64>),
}

/// One loop type, present `count` times in the network.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopType {
    /// Plant `A`.
    pub a: f64,
    /// `Σw`.
    pub noise_var: f64,
    /// Trigger.
    pub trigger: Trigger,
    /// Identical loops of this type.
    pub count: usize,
}

/// The network's steady state with the loops.
#[derive(Debug, Clone)]
pub struct JointSolution {
    /// `s_j` per loop type.
    pub delivery: Vec<f64>,
    /// `τ_j` per loop type.
    pub event_rate: Vec<f64>,
    /// The network model's state, one entry per node (types expanded).
    pub network: NetworkState,
    /// How the fixed point ended.
    pub report: FixedPointReport,
}

/// `τ = π(I,0)/s` for a loop at delivery `s` (flow balance:
/// `π(I,0) = s Σ_d p_γ,d π(I,d−1) = s τ`).
pub fn event_rate(lt: &LoopType, s: f64, params: &EvolutionParams) -> Result<f64, EtdeError> {
    // Constant policy: π(I,d) = p s (1 − p s)^d, so τ = Σ_d p π(I,d−1) = p
    // whatever s (the closed form; tests cross-check it with the general path).
    if let Trigger::Targets(t) = &lt.trigger {
        if let Some(&p) = t.first() {
            if t.iter().all(|&v| v.to_bits() == p.to_bits()) {
                return Ok(p);
            }
        }
    }
    let p_event = match &lt.trigger {
        Trigger::Targets(t) => t.clone(),
        Trigger::Thresholds(th) => {
            let pb =
                EvolutionProblem { a: lt.a, noise_var: lt.noise_var, thresholds: th.clone(), delivery: s };
            evolve(&pb, params)?.p_event
        }
    };
    let idle = idle_distribution(&p_event, s);
    Ok(idle.pi_idle[0] / s)
}

fn expand(types: &[LoopType], per_type: &[f64]) -> Vec<f64> {
    types.iter().zip(per_type).flat_map(|(t, &v)| std::iter::repeat_n(v, t.count)).collect()
}

/// Solve `s = network(τ(s))` for all loop types.
pub fn solve(
    types: &[LoopType],
    csma: &Csma,
    evo: &EvolutionParams,
    fp: &FixedPointParams,
) -> Result<JointSolution, EtdeError> {
    let first_node: Vec<usize> = types
        .iter()
        .scan(0usize, |acc, t| {
            let i = *acc;
            *acc += t.count;
            Some(i)
        })
        .collect();
    let map = |s: &[f64]| -> Result<Vec<f64>, EtdeError> {
        let tau = types
            .iter()
            .zip(s)
            .map(|(t, &sj)| event_rate(t, sj.max(1e-300), evo))
            .collect::<Result<Vec<_>, _>>()?;
        let st = csma.state(&expand(types, &tau));
        Ok(first_node.iter().map(|&i| st.delivery[i]).collect())
    };
    let (delivery, report) = fixed_point::solve(vec![1.0; types.len()], fp, map)?;
    let event_rate = types
        .iter()
        .zip(&delivery)
        .map(|(t, &sj)| event_rate(t, sj.max(1e-300), evo))
        .collect::<Result<Vec<_>, _>>()?;
    let network = csma.state(&expand(types, &event_rate));
    Ok(JointSolution { delivery, event_rate, network, report })
}
