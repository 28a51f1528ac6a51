//! `etde evolve`.

use crate::config::{DeliverySource, EvolveJob, NetworkChoice};
use crate::engine::markov::IdleDistribution;
use crate::engine::scalar::{
    distortion_after_update_with_error, solve, DensitySelection, ErrorEstimate, Estimate, EvolutionParams,
    EvolutionProblem, EvolutionRequest, EvolutionResult, HorizonEstimate, HorizonValue,
};
use crate::engine::{Horizon, Schedule};
use crate::error::EtdeError;
use crate::model::certificate::ThresholdBound;
use crate::model::fixed_point::{FixedPointParams, StopReason};
use crate::model::joint::{JointSolution, LoopType};
use crate::model::stability::{self, PlantBound, StabilityInput, StabilityReport};
use crate::par::Par;
use crate::progress::Progress;

/// One loop type's evolution.
#[derive(Debug, Clone)]
pub struct LoopEvolution {
    /// The problem, with the delivery probability that was used.
    pub problem: EvolutionProblem,
    /// The evolution.
    pub result: EvolutionResult,
    /// Its error estimate.
    pub estimate: ErrorEstimate,
    /// The refined run behind the estimate.
    pub refined: EvolutionResult,
    /// `π(I, d)`.
    pub idle: IdleDistribution,
    /// Stability conditions and the expected variance.
    pub stability: StabilityReport,
    /// The horizon: whether it was chosen (`delays = "auto"`), and the
    /// horizon error estimates at `D`.
    pub horizon: HorizonEstimate,
    /// Whether `delays = "auto"` chose `D`.
    pub auto: bool,
    /// Error estimate of `π(I,0)`: base vs refined run, plus the horizon
    /// error, plus the rounding floor.
    pub reliability_error: f64,
    /// The time-average squared error after the update, with its error
    /// estimate (`None` when its tail is not decided).
    pub distortion_after_update: Option<HorizonValue>,
    /// The coupled network model beside (see `LoopThresholds::coupled`).
    pub coupled: Option<super::coupled::CoupledFigures>,
    /// Why `coupled` is missing where it was asked for.
    pub coupled_missing: Option<String>,
}

/// One loop's evolution at its horizon: the base run, the refined run of
/// the same `D`, their difference, and the horizon estimate. With
/// `auto` the horizon is chosen first (`problem.thresholds` then grow to
/// the chosen `D`).
pub(crate) fn evolve_loop(
    problem: &mut EvolutionProblem,
    params: &EvolutionParams,
    auto: bool,
    keep: &DensitySelection,
    law: Option<&crate::engine::scalar::DeliveryLaw>,
    par: Par,
    progress: &Progress,
) -> Result<(EvolutionResult, EvolutionResult, ErrorEstimate, HorizonEstimate), EtdeError> {
    let req =
        EvolutionRequest::from(&*problem).params(*params).keep(keep.clone()).estimate(Estimate::Refined);
    let req = if auto { req.horizon(Horizon::Auto { limit: None }) } else { req };
    let req = req.law_if(law);
    let ev = solve(&req, par, progress)?;
    let (Some(fine), Some(est)) = (ev.refined, ev.estimate) else {
        return Err(EtdeError::Internal("the refined run is missing".into()));
    };
    let base = ev.result;
    if auto {
        // The thresholds grow to the chosen `D`.
        problem.thresholds = base.thresholds.clone();
    }
    let horizon = match ev.horizon {
        Some(h) => h,
        None => base.horizon_monitor(problem.delivery, None).estimate(),
    };
    Ok((base, fine, est, horizon))
}

/// `π(I,0)`'s error estimate: the grid part (`|base − refined|`), the
/// horizon part (the tail mass when the horizon estimate has not settled),
/// and the rounding floor.
pub(crate) fn reliability_error(
    base: &IdleDistribution,
    fine: &IdleDistribution,
    h: &HorizonEstimate,
) -> f64 {
    let grid = (base.pi_idle[0] - fine.pi_idle[0]).abs();
    let horizon = if h.reliability.error.is_finite() { h.reliability.error } else { base.tail_mass };
    grid + horizon + crate::tolerances::ROUNDING_FLOOR * base.pi_idle[0]
}

/// A loop whose events stop firing (`p_γ,D s = 0`) has no steady state:
/// its idle chain never returns, `π(I,·) = 0`. An error, not a result.
pub(crate) fn check_steady_state(idle: &IdleDistribution, k: usize) -> Result<(), EtdeError> {
    if !idle.returns() {
        return Err(EtdeError::Numerics(format!(
            "loop {} has no steady state: its event rate p_gamma,D s at the horizon is {:e}, so events stop firing \
             and the idle chain never returns (pi(I,0) = 0); lower the thresholds",
            k + 1,
            idle.tail_rate
        )));
    }
    Ok(())
}

/// Everything `etde evolve` produces.
#[derive(Debug, Clone)]
pub struct EvolveOutput {
    /// The validated job.
    pub job: EvolveJob,
    /// Per loop type, in job-file order.
    pub loops: Vec<LoopEvolution>,
    /// The network fixed point, when the job gave a CSMA network.
    pub joint: Option<JointSolution>,
}

/// Run a validated `evolve` job: with a CSMA network, first the joint
/// fixed point of the density evolutions and the network; `par` runs each
/// loop's base and refined evolutions (and the coupled model's closures)
/// side by side (the results do not depend on it).
pub fn run_evolve(job: EvolveJob, par: Par, progress: &Progress) -> Result<EvolveOutput, EtdeError> {
    let mut problems = job.loops.clone();
    let joint = match &job.network {
        NetworkChoice::Fixed { .. } => None,
        NetworkChoice::Csma { csma, nodes } => {
            let types: Vec<LoopType> = problems
                .iter()
                .map(|p| LoopType {
                    a: p.a,
                    noise_var: p.noise_var,
                    schedule: Schedule::Thresholds(p.thresholds.clone()),
                    count: 0,
                    auto: false,
                })
                .zip(&job.auto)
                .zip(job.counts(*nodes))
                .map(|((t, &auto), count)| LoopType { auto, count, ..t })
                .collect();
            let sol = crate::model::steady::solve(
                &types,
                csma,
                &job.params,
                &FixedPointParams::default(),
                par,
                progress,
            )?;
            check_network(&sol)?;
            for (p, &s) in problems.iter_mut().zip(&sol.delivery) {
                p.delivery = s;
            }
            Some(sol)
        }
    };
    let mut loops = Vec::with_capacity(problems.len());
    for (k, mut problem) in problems.into_iter().enumerate() {
        let auto = job.auto[k];
        let law = joint.as_ref().and_then(|j| j.law(k));
        let (result, refined, estimate, mut horizon) =
            evolve_loop(&mut problem, &job.params, auto, &job.densities, law, par, progress)?;
        let idle = result.idle(problem.delivery);
        check_steady_state(&idle, k)?;
        let fine_idle = refined.idle(problem.delivery);
        let deliveries = result.classes.as_ref().map_or(&[][..], |t| t.delivery.as_slice());
        let reliability_error = reliability_error(&idle, &fine_idle, &horizon);
        let busy = loop_busy(&job, joint.as_ref(), k);
        let stability = stability::report(&StabilityInput {
            rho: problem.a.abs(),
            noise_trace: problem.noise_var,
            p_event: &result.p_event,
            delivery: problem.delivery,
            deliveries,
            variance_predicted: &result.variance_predicted,
            variance_bound: &result.variance_bound,
            idle: &idle,
            constant_policy: None,
            busy,
            limit: Some(&horizon),
            worst: job.network.worst_contention(),
            bound: ThresholdBound::Bounded,
            plant: PlantBound::scalar(problem.a, problem.noise_var, &problem.thresholds),
        });
        if let Some((lo, hi)) = stability.variance_predicted.total() {
            horizon.clamp_expected_variance(lo, hi);
        }
        let distortion_after_update = distortion_after_update_with_error(&result, &refined, problem.delivery);
        loops.push(LoopEvolution {
            distortion_after_update,
            problem,
            result,
            estimate,
            refined,
            idle,
            stability,
            horizon,
            auto,
            reliability_error,
            coupled: None,
            coupled_missing: None,
        });
    }
    attach_verdicts(&job, &mut loops, joint.as_ref(), par, progress);
    Ok(EvolveOutput { job, loops, joint })
}

/// The real-network verdict of every loop (it needs all of them).
fn attach_verdicts(
    job: &EvolveJob,
    loops: &mut [LoopEvolution],
    joint: Option<&JointSolution>,
    par: Par,
    progress: &Progress,
) {
    let counts = super::verdict::verdict_counts(&job.network, loops.len(), |n| job.counts(n));
    let own: Vec<LoopType> = loops
        .iter()
        .zip(&counts)
        .zip(&job.auto)
        .map(|((l, &count), &auto)| LoopType {
            a: l.problem.a,
            noise_var: l.problem.noise_var,
            schedule: Schedule::Thresholds(l.result.thresholds.clone()),
            count,
            auto,
        })
        .collect();
    let limits = vec![None; loops.len()];
    let side = super::verdict::JobSide { network: &job.network, joint, params: &job.params, par, progress };
    super::verdict::attach_verdicts(&side, loops, (&own, &limits));
}

/// The busy probability of loop type `k`, when the job has a network.
pub(crate) fn loop_busy(job_net: &impl HasNetwork, joint: Option<&JointSolution>, k: usize) -> Option<f64> {
    match (job_net.network(), joint) {
        (NetworkChoice::Csma { .. }, Some(j)) => j.by_type.busy.get(k).copied(),
        (NetworkChoice::Fixed { source: DeliverySource::Busy { busy, .. }, .. }, _) => Some(*busy),
        _ => None,
    }
}

/// Jobs with a network (`evolve`, `thresholds`).
pub(crate) trait HasNetwork {
    fn network(&self) -> &NetworkChoice;
}

impl HasNetwork for EvolveJob {
    fn network(&self) -> &NetworkChoice {
        &self.network
    }
}

impl HasNetwork for crate::config::ThresholdsJob {
    fn network(&self) -> &NetworkChoice {
        &self.network
    }
}

/// Turn a failed network fixed point into an error that says why.
pub(crate) fn check_network(sol: &JointSolution) -> Result<(), EtdeError> {
    match sol.report.reason {
        StopReason::Converged => Ok(()),
        StopReason::MaxIters => {
            tracing::warn!(
                iterations = sol.report.iterations,
                residual = sol.report.residual,
                "network fixed point stopped at max iterations; results carry that residual"
            );
            Ok(())
        }
        StopReason::Saturated => Err(EtdeError::Numerics(format!(
            "the network has no steady state: delivery probabilities fell to {:.1e} (busy -> 1, nothing gets through)",
            crate::reduce::max_nan(sol.delivery.iter().copied())
        ))),
        StopReason::Diverged => Err(EtdeError::Numerics(format!(
            "the network fixed point diverged after {} iterations (residual {:e})",
            sol.report.iterations, sol.report.residual
        ))),
    }
}

super::verdict::real_loop!(LoopEvolution);
