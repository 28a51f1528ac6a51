//! `etde thresholds`: solve the network for the policy's targets, then
//! root-find each loop's thresholds `Δ_d`.

use super::evolve::{check_network, loop_busy};
use super::evolve::{check_steady_state, reliability_error};
use crate::config::{NetworkChoice, ThresholdsJob};
use crate::engine::markov::{idle_distribution, IdleDistribution};
use crate::engine::scalar::{
    distortion_after_update_with_error, solve, Estimate, EvolutionRequest, EvolutionResult, HorizonEstimate,
    HorizonMonitor, HorizonValue,
};
use crate::engine::{Horizon, Schedule};
use crate::error::EtdeError;
use crate::model::fixed_point::FixedPointParams;
use crate::model::joint::{self, JointSolution};
use crate::model::policy::{Policy, RateOf};
use crate::model::rate::{solve_rate, RatePlant};
use crate::model::stability::{self, PlantBound, StabilityInput, StabilityReport};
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
    /// The targets `p_γ,d`, `d = 1..=D` (NaN for `kind = "rate"`, which
    /// has one threshold instead of per-delay targets).
    pub targets: Vec<f64>,
    /// The time-average squared error after the update, with its error
    /// estimate (`None` when its tail is not decided).
    pub distortion_after_update: Option<HorizonValue>,
    /// `kind = "rate"`: the rate asked for and achieved.
    pub rate: Option<RateFigures>,
    /// The coupled network model beside: the model error of a coupled
    /// job's figures, or the real network's figures at a Bianchi or exact
    /// job's thresholds (`None` for a fixed delivery or a lone loop).
    pub coupled: Option<super::coupled::CoupledFigures>,
    /// Why `coupled` is missing where it was asked for.
    pub coupled_missing: Option<String>,
}

/// What a `kind = "rate"` loop achieved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateFigures {
    /// `policy.rate = α`.
    pub target: f64,
    /// `policy.rate_of`.
    pub of: RateOf,
    /// The achieved rate of that kind (events or deliveries per period).
    pub achieved: f64,
    /// Its error estimate.
    pub error: f64,
    /// The achieved event rate `τ`.
    pub event_rate: f64,
    /// The achieved delivery rate `π(I,0) = s τ`.
    pub delivery_rate: f64,
    /// `dτ/dΔ` at the threshold.
    pub slope: f64,
    /// Evolutions the root-find spent.
    pub evaluations: usize,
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
/// `par` runs each loop's base and refined evolutions (and the coupled
/// model's closures) side by side; the results do not depend on it.
pub fn run_thresholds(
    job: ThresholdsJob,
    par: Par,
    progress: &Progress,
) -> Result<ThresholdsOutput, EtdeError> {
    let (deliveries, joint) = network_of(&job, par, progress)?;
    let mut loops = Vec::with_capacity(job.loops.len());
    for (k, &s) in deliveries.iter().enumerate() {
        let at = LoopAt { job: &job, k, s, joint: joint.as_ref(), par, progress };
        let lt = match job.loops[k].policy {
            Policy::Rate { rate, of } => rate_loop(&at, rate, of)?,
            _ => targets_loop(&at)?,
        };
        loops.push(lt);
    }
    attach_verdicts(&job, &mut loops, joint.as_ref(), par, progress);
    Ok(ThresholdsOutput { job, loops, joint })
}

/// The real-network verdict of every loop (it needs all of them).
fn attach_verdicts(
    job: &ThresholdsJob,
    loops: &mut [LoopThresholds],
    joint: Option<&JointSolution>,
    par: Par,
    progress: &Progress,
) {
    let counts = super::verdict::verdict_counts(&job.network, loops.len(), |n| job.counts(n));
    let own = job.loop_types(&counts);
    let limits: Vec<Option<f64>> = job.loops.iter().map(|l| Some(l.policy.limit())).collect();
    let side = super::verdict::JobSide { network: &job.network, joint, params: &job.params, par, progress };
    super::verdict::attach_verdicts(&side, loops, (&own, &limits));
}

/// The delivery probability of each loop type, and the network fixed
/// point when the job gives a CSMA network. A `kind = "rate"` loop's event
/// rate is `α` (events) or `α/s` (deliveries) whatever its threshold, so
/// it enters the fixed point by that rate alone.
fn network_of(
    job: &ThresholdsJob,
    par: Par,
    progress: &Progress,
) -> Result<(Vec<f64>, Option<JointSolution>), EtdeError> {
    let (csma, nodes) = match &job.network {
        NetworkChoice::Fixed { delivery, .. } => return Ok((vec![*delivery; job.loops.len()], None)),
        NetworkChoice::Csma { csma, nodes } => (csma, *nodes),
    };
    let types = job.loop_types(&job.counts(nodes));
    let fp = FixedPointParams::default();
    let sol = if job.loops.iter().all(|l| !matches!(l.policy, Policy::Rate { .. })) {
        crate::model::steady::solve(&types, csma, &job.params, &fp, par, progress)?
    } else if csma.model == crate::model::network::NetworkModel::Coupled {
        return Err(EtdeError::Unsupported(
            "policy.kind = \"rate\" with network.model = \"coupled\" (the rate's threshold is root-found for a \
             fixed delivery probability); use network.model = \"exact\" or a fixed network.delivery"
                .into(),
        ));
    } else {
        let counts: Vec<usize> = types.iter().map(|t| t.count).collect();
        joint::solve_with(&counts, csma, &fp, |k, s| match job.loops[k].policy {
            Policy::Rate { rate, of } => {
                Ok((of.event_rate(rate, s).min(1.0), crate::tolerances::ROUNDING_FLOOR * rate))
            }
            _ => joint::event_rate_with_horizon(&types[k], s, &job.params, progress),
        })?
    };
    check_network(&sol)?;
    Ok((sol.delivery.clone(), Some(sol)))
}

/// Loop type `k` of a job, at delivery probability `s`, with what its
/// evolution runs with.
struct LoopAt<'a> {
    job: &'a ThresholdsJob,
    k: usize,
    s: f64,
    joint: Option<&'a JointSolution>,
    par: Par,
    progress: &'a Progress,
}

impl LoopAt<'_> {
    /// The evolution of `req` with its refined twin, and the horizon
    /// estimate at `D` (the solve's, or `monitor`'s replay of the run).
    fn solve_refined(
        &self,
        req: &EvolutionRequest,
        monitor: impl FnOnce(&EvolutionResult) -> HorizonEstimate,
    ) -> Result<(EvolutionResult, EvolutionResult, HorizonEstimate), EtdeError> {
        let ev = solve(req, self.par, self.progress)?;
        let (result, Some(fine)) = (ev.result, ev.refined) else {
            return Err(EtdeError::Internal("the refined run is missing".into()));
        };
        let horizon = match ev.horizon {
            Some(h) => h,
            None => monitor(&result),
        };
        Ok((result, fine, horizon))
    }
}

/// Loop type `k` of a policy of target event probabilities.
fn targets_loop(at: &LoopAt<'_>) -> Result<LoopThresholds, EtdeError> {
    let (job, s) = (at.job, at.s);
    let l = &job.loops[at.k];
    let keep = &job.densities;
    let limit = l.policy.limit();
    let req = EvolutionRequest::new(l.a, l.noise_var, s, Schedule::Targets(l.targets.clone()))
        .params(job.params)
        .keep(keep.clone())
        .estimate(Estimate::Refined);
    let req = if job.auto { req.horizon(Horizon::Auto { limit: Some(limit) }) } else { req };
    let req = req.law_if(at.joint.and_then(|j| j.law(at.k)));
    let (result, fine, horizon) = at.solve_refined(&req, |r| r.horizon_monitor(s, Some(limit)).estimate())?;
    let targets = l.targets[..result.delays()].to_vec();
    let delta_error = result
        .thresholds
        .iter()
        .zip(&fine.thresholds)
        .enumerate()
        .map(|(i, (a, b))| (a - b).abs() + crate::tolerances::ROUNDING_FLOOR * (1 + i) as f64 * a.abs())
        .collect();
    let constant_policy = match l.policy {
        Policy::Constant(p) => Some(p),
        _ => None,
    };
    finish_loop(at, (result, fine, horizon), delta_error, targets, constant_policy)
}

/// Loop type `k` of `kind = "rate"`: the threshold for the rate at this
/// delivery probability, then the evolution along it with its refined twin.
fn rate_loop(at: &LoopAt<'_>, rate: f64, of: RateOf) -> Result<LoopThresholds, EtdeError> {
    let (job, k, s) = (at.job, at.k, at.s);
    let l = &job.loops[k];
    let key = if job.heterogeneous { format!("systems[{k}].policy.rate") } else { "policy.rate".to_string() };
    let target = of.event_rate(rate, s);
    if of == RateOf::Deliveries && target >= 1.0 {
        return Err(crate::error::invalid(
            &key,
            rate,
            &format!(
                "a delivery rate below the delivery probability s = {s:.6} (rate_of = \"deliveries\": at most one \
                 event per period, each delivered with probability s)"
            ),
        ));
    }
    let delays = (!job.auto).then_some(job.delays);
    let plant = RatePlant { a: l.a, noise_var: l.noise_var, delivery: s, delays };
    let sol = solve_rate(&plant, target, None, &job.params, &key, Par::Seq, at.progress)?;
    let req = plant
        .request(sol.point.delta)
        .params(job.params)
        .keep(job.densities.clone())
        .estimate(Estimate::Refined);
    let (result, fine, horizon) = at.solve_refined(&req, |r| {
        HorizonMonitor::replay(s, &r.p_event, &r.variance_predicted, None).estimate()
    })?;
    let event_rate = idle_distribution(&result.p_event, s).pi_idle[0] / s;
    // The run that is written against the root-find's own evaluation (equal
    // unless a kept density changed the grid).
    let error = sol.event_rate_error + (event_rate - sol.point.event_rate).abs();
    let figures = RateFigures {
        target: rate,
        of,
        achieved: match of {
            RateOf::Events => event_rate,
            RateOf::Deliveries => event_rate * s,
        },
        error: match of {
            RateOf::Events => error,
            RateOf::Deliveries => error * s,
        },
        event_rate,
        delivery_rate: event_rate * s,
        slope: sol.slope,
        evaluations: sol.evaluations,
    };
    let delta_error = vec![sol.delta_error; result.delays()];
    let targets = vec![f64::NAN; result.delays()];
    let mut out = finish_loop(at, (result, fine, horizon), delta_error, targets, None)?;
    out.rate = Some(figures);
    Ok(out)
}

/// The idle chain, its errors, the stability report and the distortion of
/// an evolved loop.
fn finish_loop(
    at: &LoopAt<'_>,
    (result, fine, mut horizon): (EvolutionResult, EvolutionResult, HorizonEstimate),
    delta_error: Vec<f64>,
    targets: Vec<f64>,
    constant_policy: Option<f64>,
) -> Result<LoopThresholds, EtdeError> {
    let (job, k, s) = (at.job, at.k, at.s);
    let l = &job.loops[k];
    let idle = result.idle(s);
    check_steady_state(&idle, k)?;
    let fine_idle = fine.idle(s);
    let reliability_error = reliability_error(&idle, &fine_idle, &horizon);
    let deliveries = result.classes.as_ref().map_or(&[][..], |t| t.delivery.as_slice());
    let stability = stability::report(&StabilityInput {
        rho: l.a.abs(),
        noise_trace: l.noise_var,
        p_event: &result.p_event,
        delivery: s,
        deliveries,
        variance_predicted: &result.variance_predicted,
        variance_bound: &result.variance_bound,
        idle: &idle,
        constant_policy,
        busy: loop_busy(job, at.joint, k),
        limit: Some(&horizon),
        worst: job.network.worst_contention(),
        bound: l.policy.threshold_bound(),
        plant: PlantBound::scalar(l.a, l.noise_var, &result.thresholds),
    });
    if let Some((lo, hi)) = stability.variance_predicted.total() {
        horizon.clamp_expected_variance(lo, hi);
    }
    let distortion_after_update = distortion_after_update_with_error(&result, &fine, s);
    Ok(LoopThresholds {
        result,
        delta_error,
        idle,
        delivery: s,
        stability,
        horizon,
        reliability_error,
        targets,
        distortion_after_update,
        rate: None,
        coupled: None,
        coupled_missing: None,
    })
}

super::verdict::real_loop!(LoopThresholds);
