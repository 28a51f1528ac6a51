//! The evidence of the real-network verdict for every loop type of a job:
//! the floor bound (`q_min`, `s_floor`) and the coupled model's decay rate
//! `λ*` of failure runs at the loops' thresholds (`crate::model::verdict`).

use crate::config::NetworkChoice;
use crate::engine::scalar::EvolutionParams;
use crate::engine::Schedule;
use crate::model::coupled::{self, CoupledNetwork, CoupledSettings};
use crate::model::joint::{JointSolution, LoopType};
use crate::model::network::{exact, NetworkModel};
use crate::model::verdict::{RateSource, RealEvidence};
use crate::progress::Progress;
use etde_kernels::normal;

/// One loop type as the verdict sees it.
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
pub(crate) fn real_evidence_where(
    network: &NetworkChoice,
    loops: &[VerdictLoop<'_>],
    joint: Option<&JointSolution>,
    params: &EvolutionParams,
    needs: &dyn Fn(usize, f64) -> bool,
    known: Option<&CoupledNetwork>,
    progress: &Progress,
) -> Vec<RealEvidence> {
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
            let types: Vec<LoopType> = loops
                .iter()
                .map(|l| LoopType {
                    a: l.a,
                    noise_var: l.noise_var,
                    schedule: Schedule::Thresholds(l.thresholds.to_vec()),
                    count: l.count,
                    auto: true,
                })
                .collect();
            coupled::solve(
                &types,
                csma,
                params,
                &CoupledSettings::default(),
                crate::par::Par::default(),
                progress,
            )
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
    pub(crate) figures: Vec<Option<super::coupled::CoupledFigures>>,
    /// Why the coupled figures are missing (`None`: not asked for).
    pub(crate) missing: Option<String>,
}

/// A run's loop that takes the real-network verdict: its stability report
/// and, beside it, the coupled model's figures.
pub(crate) trait RealLoop {
    /// Its stability report.
    fn stability(&mut self) -> &mut crate::model::stability::StabilityReport;
    /// Its coupled figures and why they are missing.
    fn coupled(&mut self) -> (&mut Option<super::coupled::CoupledFigures>, &mut Option<String>);
}

/// Whether a loop type whose stability report is `r` needs the real
/// network's evidence at the delivery floor `floor`: not yet certified,
/// and the floor would certify it.
pub(crate) fn needs_evidence(r: &crate::model::stability::StabilityReport, floor: f64) -> bool {
    r.certificate.status != crate::model::certificate::CertificateStatus::Certified
        && crate::model::certificate::worst_contention_ratio(floor, r.rho) < 1.0
}

/// Attach the real-network side to the loops it was computed for.
pub(crate) fn attach_side<L: RealLoop>(loops: &mut [L], side: RealSide) {
    for ((l, f), e) in loops.iter_mut().zip(side.figures).zip(&side.evidence) {
        let (figures, missing) = l.coupled();
        *figures = f;
        *missing = side.missing.clone();
        l.stability().attach_real(e);
    }
}

/// The real-network side of a job: `own` are the job's loop types along
/// their own schedules with the policies' limits (the coupled job's model
/// error is taken along them), `loops` the loops at their thresholds.
pub(crate) fn real_side(
    network: &NetworkChoice,
    loops: &[VerdictLoop<'_>],
    own: (&[LoopType], &[Option<f64>]),
    joint: Option<&JointSolution>,
    params: &EvolutionParams,
    needs: &dyn Fn(usize, f64) -> bool,
    progress: &Progress,
) -> RealSide {
    let own_net = joint.and_then(|j| j.coupled.as_ref());
    let (figures, missing, known) = match own_net {
        Some(net) => match super::coupled::coupled_figures(own.0, net, params, own.1, progress) {
            Ok(f) => (f.into_iter().map(Some).collect(), None, None),
            Err(e) => (vec![None; loops.len()], Some(e.to_string()), None),
        },
        None => {
            let at: Vec<(f64, f64, &[f64], usize)> =
                loops.iter().map(|l| (l.a, l.noise_var, l.thresholds, l.count)).collect();
            match super::coupled::at_thresholds(network, &at, joint, params, progress) {
                None => (vec![None; loops.len()], None, None),
                Some(Ok((net, figs))) => (figs.into_iter().map(Some).collect(), None, Some(net)),
                Some(Err(why)) => (vec![None; loops.len()], Some(why), None),
            }
        }
    };
    let evidence = real_evidence_where(network, loops, joint, params, needs, known.as_ref(), progress);
    RealSide { evidence, figures, missing }
}
