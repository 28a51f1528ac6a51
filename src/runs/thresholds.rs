//! `etde thresholds`: solve the network for the policy's targets, then
//! root-find each loop's thresholds `Δ_d`.

use super::evolve::{check_network, loop_busy};
use super::evolve::{check_steady_state, reliability_error};
use crate::config::{NetworkChoice, ThresholdsJob};
use crate::engine::markov::{idle_distribution, IdleDistribution};
use crate::engine::scalar::{
    solve, Estimate, EvolutionRequest, EvolutionResult, HorizonEstimate, HorizonMonitor,
};
use crate::engine::{Horizon, Schedule};
use crate::error::EtdeError;
use crate::model::fixed_point::FixedPointParams;
use crate::model::joint::{self, JointSolution, LoopType};
use crate::model::policy::Policy;
use crate::model::stability::{self, StabilityInput, StabilityReport};
use crate::par::Par;
use crate::progress::Progress;

/// One loop type's thresholds.
#[derive(Debug, Clone)]
pub struct LoopThresholds {
    /// The evolution along the synthesized thresholds (`result.thresholds`).
    pub result: EvolutionResult,
    /// `|Δ_d − Δ_d(refined run)|`, `d = 1..=D`.
    pub delta_error: Vec<f64>,
    /// `π(I, d)` at the achieved event probabilities.
    pub idle: IdleDistribution,
    /// `s_j`.
    pub delivery: f64,
    /// Stability conditions and the expected variance.
    pub stability: StabilityReport,
    /// The horizon estimate at `D`.
    pub horizon: HorizonEstimate,
    /// Error estimate of `π(I,0)` (grid, horizon, rounding).
    pub reliability_error: f64,
    /// The targets `p_γ,d`, `d = 1..=D`.
    pub targets: Vec<f64>,
}

/// Everything `etde thresholds` produces.
#[derive(Debug, Clone)]
pub struct ThresholdsOutput {
    /// The validated job.
    pub job: ThresholdsJob,
    /// Per loop type, in job-file order.
    pub loops: Vec<LoopThresholds>,
    /// The network fixed point (absent for a fixed delivery or busy).
    pub joint: Option<JointSolution>,
}

/// Run a validated `thresholds` job.
pub fn run_thresholds(job: ThresholdsJob, progress: &Progress) -> Result<ThresholdsOutput, EtdeError> {
    let (deliveries, joint) = match &job.network {
        NetworkChoice::Fixed { delivery, .. } => (vec![*delivery; job.loops.len()], None),
        NetworkChoice::Csma { csma, nodes } => {
            let types: Vec<LoopType> = job
                .loops
                .iter()
                .map(|l| LoopType {
                    a: l.a,
                    noise_var: l.noise_var,
                    schedule: Schedule::Targets(l.targets.clone()),
                    count: 0,
                    auto: job.auto,
                })
                .zip(job.counts(*nodes))
                .map(|(t, count)| LoopType { count, ..t })
                .collect();
            let sol = joint::solve(&types, csma, &job.params, &FixedPointParams::default(), progress)?;
            check_network(&sol)?;
            (sol.delivery.clone(), Some(sol))
        }
    };
    let mut loops = Vec::with_capacity(job.loops.len());
    for (k, (l, &s)) in job.loops.iter().zip(&deliveries).enumerate() {
        let keep = &job.densities;
        let limit = l.policy.limit();
        let req = EvolutionRequest::new(l.a, l.noise_var, s, Schedule::Targets(l.targets.clone()))
            .params(job.params)
            .keep(keep.clone())
            .estimate(Estimate::Refined);
        let req = if job.auto { req.horizon(Horizon::Auto { limit: Some(limit) }) } else { req };
        let ev = solve(&req, Par::default(), progress)?;
        let (result, Some(fine)) = (ev.result, ev.refined) else {
            return Err(EtdeError::Numerics("the refined run is missing".into()));
        };
        let mut horizon = match ev.horizon {
            Some(h) => h,
            None => {
                HorizonMonitor::replay(s, &result.p_event, &result.variance_predicted, Some(limit)).estimate()
            }
        };
        let targets = l.targets[..result.delays()].to_vec();
        let delta_error = result
            .thresholds
            .iter()
            .zip(&fine.thresholds)
            .enumerate()
            .map(|(i, (a, b))| (a - b).abs() + crate::tolerances::ROUNDING_FLOOR * (1 + i) as f64 * a.abs())
            .collect();
        let idle = idle_distribution(&result.p_event, s);
        check_steady_state(&idle, k)?;
        let fine_idle = idle_distribution(&fine.p_event, s);
        let reliability_error = reliability_error(&idle, &fine_idle, &horizon);
        let stability = stability::report(&StabilityInput {
            rho: l.a.abs(),
            noise_trace: l.noise_var,
            p_event: &result.p_event,
            delivery: s,
            variance_predicted: &result.variance_predicted,
            variance_bound: &result.variance_bound,
            idle: &idle,
            constant_policy: match l.policy {
                Policy::Constant(p) => Some(p),
                _ => None,
            },
            busy: loop_busy(&job, joint.as_ref(), k),
            limit: Some(&horizon),
            worst: job.network.worst_contention(),
            bound: l.policy.threshold_bound(),
        });
        if let Some((lo, hi)) = stability.variance_predicted.total() {
            horizon.clamp_expected_variance(lo, hi);
        }
        loops.push(LoopThresholds {
            result,
            delta_error,
            idle,
            delivery: s,
            stability,
            horizon,
            reliability_error,
            targets,
        });
    }
    Ok(ThresholdsOutput { job, loops, joint })
}
