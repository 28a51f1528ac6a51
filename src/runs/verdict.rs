//! The evidence of the real-network verdict for every loop type of a job:
//! the floor bound (`q_min`, `s_floor`) and the coupled model's decay rate
//! `λ*` of failure runs at the loops' thresholds (`crate::model::verdict`).

use super::coupled::{coupled_figures, CoupledFigures};
use crate::config::NetworkChoice;
use crate::engine::scalar::EvolutionParams;
use crate::engine::Schedule;
use crate::error::EtdeError;
use crate::model::coupled::{self, CoupledNetwork, CoupledSettings};
use crate::model::joint::{JointSolution, LoopType};
use crate::model::network::{exact, NetworkModel};
use crate::model::stability::StabilityReport;
use crate::model::verdict::{RateSource, RealEvidence};
use crate::par::Par;
use crate::progress::Progress;
use etde_kernels::normal;

/// What a job's real-network side is computed with: its network and fixed
/// point, numerics, the threads of its coupled solves, progress.
pub(crate) struct JobSide<'a> {
    /// The job's network.
    pub(crate) network: &'a NetworkChoice,
    /// Its fixed point (absent for a fixed delivery).
    pub(crate) joint: Option<&'a JointSolution>,
    /// Its numerics.
    pub(crate) params: &'a EvolutionParams,
    /// Runs the coupled solves' closures.
    pub(crate) par: Par,
    /// Progress.
    pub(crate) progress: &'a Progress,
}

/// One loop type at its thresholds, as the verdict sees it.
#[derive(Debug, Clone)]
pub(crate) struct VerdictLoop<'a> {
    /// `A`.
    pub(crate) a: f64,
    /// `Σw`.
    pub(crate) noise_var: f64,
    /// `Δ_d` (the last repeats in the real network).
    pub(crate) thresholds: &'a [f64],
    /// Loops of the type.
    pub(crate) count: usize,
}

impl VerdictLoop<'_> {
    /// The loop type along these thresholds (the last repeating).
    pub(crate) fn loop_type(&self) -> LoopType {
        LoopType {
            a: self.a,
            noise_var: self.noise_var,
            schedule: Schedule::Thresholds(self.thresholds.to_vec()),
            count: self.count,
            auto: true,
        }
    }
}

/// `q_min = inf_d P(|w| > Δ_d)`: the least event probability of a check,
/// whatever the error before it (Anderson's inequality), at the largest
/// threshold.
fn q_min(l: &VerdictLoop<'_>) -> f64 {
    let largest = crate::reduce::max_nan(l.thresholds.iter().copied());
    if largest.is_finite() {
        normal::two_sided_tail(largest, l.noise_var)
    } else {
        0.0
    }
}

/// The evidence per loop type. With a CSMA network `λ*` comes from the
/// job's coupled solution (`network.model = "coupled"`) or from a coupled
/// solve at the loops' thresholds; a failure there leaves the verdict to
/// the bounds, with the reason. `λ*` is computed only when `needs(k, s_floor)` says
/// some loop type `k` needs it (its certificate and floor bound do not
/// decide).
fn real_evidence_where(
    job: &JobSide<'_>,
    loops: &[VerdictLoop<'_>],
    needs: &dyn Fn(usize, f64) -> bool,
    known: Option<&CoupledNetwork>,
) -> Vec<RealEvidence> {
    let (network, joint) = (job.network, job.joint);
    let q: Vec<f64> = loops.iter().map(q_min).collect();
    let (csma, _) = match network {
        NetworkChoice::Fixed { delivery, .. } => {
            return q
                .iter()
                .map(|&q_min| RealEvidence {
                    q_min,
                    floor_delivery: *delivery,
                    failure_run_rate: 1.0 - delivery,
                    source: RateSource::Fixed,
                })
                .collect();
        }
        NetworkChoice::Csma { csma, nodes } => (csma, *nodes),
    };
    let floor_types: Vec<(f64, usize)> = q.iter().copied().zip(loops.iter().map(|l| l.count)).collect();
    let floor = exact::state_types(&csma.persistence, &floor_types).delivery;
    let wanted = floor.iter().enumerate().any(|(k, &f)| needs(k, f));
    let own = joint.and_then(|j| j.coupled.as_ref()).filter(|_| csma.model == NetworkModel::Coupled);
    let rates: Result<Vec<f64>, String> = match own.or(known) {
        Some(c) => Ok(c.loops.iter().map(|l| l.failure_run_rate).collect()),
        _ if !wanted => Err("not needed: the bounds decide".into()),
        _ => {
            let types: Vec<LoopType> = loops.iter().map(VerdictLoop::loop_type).collect();
            coupled::solve(&types, csma, job.params, &CoupledSettings::default(), job.par, job.progress)
                .map(|c| c.loops.iter().map(|l| l.failure_run_rate).collect())
                .map_err(|e| e.to_string())
        }
    };
    q.iter()
        .zip(&floor)
        .enumerate()
        .map(|(k, (&q_min, &floor_delivery))| {
            let (failure_run_rate, source) = match &rates {
                Ok(r) => (r[k], RateSource::Coupled),
                Err(why) => (f64::NAN, RateSource::Unavailable(why.clone())),
            };
            RealEvidence { q_min, floor_delivery, failure_run_rate, source }
        })
        .collect()
}

/// What a job learns of the real network beside its own figures: the
/// verdict's evidence per loop type, and the coupled model's figures (the
/// model error of a coupled job's figures, or the real network's at a
/// Bianchi or exact job's thresholds), or why they are missing.
pub(crate) struct RealSide {
    /// Per loop type.
    pub(crate) evidence: Vec<RealEvidence>,
    /// Per loop type.
    pub(crate) figures: Vec<Option<CoupledFigures>>,
    /// Why the coupled figures are missing (`None`: not asked for).
    pub(crate) missing: Option<String>,
}

/// A run's loop that takes the real-network verdict: its stability report
/// and, beside it, the coupled model's figures.
pub(crate) trait RealLoop {
    /// Its stability report.
    fn stability(&mut self) -> &mut StabilityReport;
    /// Its stability report, to read.
    fn report(&self) -> &StabilityReport;
    /// `Δ_d` of its evolution.
    fn thresholds(&self) -> &[f64];
    /// Its coupled figures and why they are missing.
    fn coupled(&mut self) -> (&mut Option<CoupledFigures>, &mut Option<String>);
    /// Its coupled figures and why they are missing, to read.
    fn coupled_view(&self) -> (Option<&CoupledFigures>, Option<&str>);
    /// The expected variance its own model gives (with the tail beyond `D`).
    fn model_variance(&self) -> Option<f64>;
}

/// `RealLoop` for a run's loop struct with the fields `stability`,
/// `result` (an `EvolutionResult`), `horizon` (a `HorizonEstimate`),
/// `coupled` and `coupled_missing`.
macro_rules! real_loop {
    ($t:ty) => {
        impl $crate::runs::verdict::RealLoop for $t {
            fn stability(&mut self) -> &mut $crate::model::stability::StabilityReport {
                &mut self.stability
            }

            fn report(&self) -> &$crate::model::stability::StabilityReport {
                &self.stability
            }

            fn thresholds(&self) -> &[f64] {
                &self.result.thresholds
            }

            fn coupled(&mut self) -> (&mut Option<$crate::runs::CoupledFigures>, &mut Option<String>) {
                (&mut self.coupled, &mut self.coupled_missing)
            }

            fn coupled_view(&self) -> (Option<&$crate::runs::CoupledFigures>, Option<&str>) {
                (self.coupled.as_ref(), self.coupled_missing.as_deref())
            }

            fn model_variance(&self) -> Option<f64> {
                self.horizon.expected_variance.map(|v| v.value)
            }
        }
    };
}
pub(crate) use real_loop;

/// Whether a loop type whose stability report is `r` needs the real
/// network's evidence at the delivery floor `floor`: not yet certified,
/// and the floor would certify it.
pub(crate) fn needs_evidence(r: &StabilityReport, floor: f64) -> bool {
    r.certificate.status != crate::model::certificate::CertificateStatus::Certified
        && crate::model::certificate::worst_contention_ratio(floor, r.rho) < 1.0
}

/// Attach the real-network side to the loops it was computed for.
fn attach_side<L: RealLoop>(loops: &mut [L], side: RealSide) {
    for ((l, f), e) in loops.iter_mut().zip(side.figures).zip(&side.evidence) {
        let (figures, missing) = l.coupled();
        *figures = f;
        *missing = side.missing.clone();
        l.stability().attach_real(e);
    }
}

/// Loops per type as the verdict counts them: the job's counts under a CSMA
/// network (`counts(nodes)`), one each under a fixed delivery.
pub(crate) fn verdict_counts(
    network: &NetworkChoice,
    n: usize,
    counts: impl Fn(usize) -> Vec<usize>,
) -> Vec<usize> {
    match network {
        NetworkChoice::Csma { nodes, .. } => counts(*nodes),
        NetworkChoice::Fixed { .. } => vec![1; n],
    }
}

/// The real-network verdict of every loop of a job (it needs all of
/// them): `own` are the loop types along their own schedules (with the
/// counts of [`verdict_counts`]) and `limits` the policies' limits.
pub(crate) fn attach_verdicts<L: RealLoop>(
    job: &JobSide<'_>,
    loops: &mut [L],
    (own, limits): (&[LoopType], &[Option<f64>]),
) {
    let vl: Vec<VerdictLoop<'_>> = loops
        .iter()
        .zip(own)
        .map(|(l, t)| VerdictLoop {
            a: t.a,
            noise_var: t.noise_var,
            thresholds: l.thresholds(),
            count: t.count,
        })
        .collect();
    let needs = |k: usize, floor: f64| needs_evidence(loops[k].report(), floor);
    let side = real_side(job, &vl, (own, limits), &needs);
    drop(vl);
    attach_side(loops, side);
}

/// The real-network side of a job: `own` are the job's loop types along
/// their own schedules with the policies' limits (the coupled job's model
/// error is taken along them), `loops` the loops at their thresholds.
fn real_side(
    job: &JobSide<'_>,
    loops: &[VerdictLoop<'_>],
    own: (&[LoopType], &[Option<f64>]),
    needs: &dyn Fn(usize, f64) -> bool,
) -> RealSide {
    let (params, progress) = (job.params, job.progress);
    let own_net = job.joint.and_then(|j| j.coupled.as_ref());
    let (figures, missing, known) = match own_net {
        Some(net) => match coupled_figures(own.0, net, params, own.1, progress) {
            Ok(f) => (f.into_iter().map(Some).collect(), None, None),
            Err(e) => (vec![None; loops.len()], Some(e.to_string()), None),
        },
        None => match at_thresholds(job, loops) {
            None => (vec![None; loops.len()], None, None),
            Some(Ok((net, figs))) => (figs.into_iter().map(Some).collect(), None, Some(net)),
            Some(Err(why)) => (vec![None; loops.len()], Some(why), None),
        },
    };
    let evidence = real_evidence_where(job, loops, needs, known.as_ref());
    RealSide { evidence, figures, missing }
}

/// For a job on a CSMA network of more than one loop with Bianchi's or the
/// exact model: the coupled model's network at the loops' thresholds and
/// its figures there (`Err` with the reason when it cannot be computed).
fn at_thresholds(
    job: &JobSide<'_>,
    loops: &[VerdictLoop<'_>],
) -> Option<Result<(CoupledNetwork, Vec<CoupledFigures>), String>> {
    let (joint, params, progress) = (job.joint, job.params, job.progress);
    let NetworkChoice::Csma { csma, nodes } = job.network else { return None };
    if csma.model == NetworkModel::Coupled || *nodes < 2 || joint.is_none() {
        return None;
    }
    let types: Vec<LoopType> = loops.iter().map(VerdictLoop::loop_type).collect();
    let run = || -> Result<(CoupledNetwork, Vec<CoupledFigures>), EtdeError> {
        let net = coupled::solve(&types, csma, params, &CoupledSettings::default(), job.par, progress)?;
        let figs = coupled_figures(&types, &net, params, &vec![None; types.len()], progress)?;
        Ok((net, figs))
    };
    Some(run().map_err(|e| e.to_string()))
}
