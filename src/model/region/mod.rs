//! The constant-policy design region over `(p_γ, pα)` (the paper's
//! stability-region figure). With `p_γ,d = p_γ` the event rate is `τ = p_γ`
//! whatever `s`, so each grid point is a closed form: `s` from the network
//! model at `τ = p_γ`, reliability `π(I,0) = p_γ s`, loss `1 − π(I,0)`,
//! busy `1 − s/pα`, and Theorem 2's mask `(1 − p_γ s) ρ(A)² < 1`.
//!
//! Under the coupled network model ([`coupled`]) there is no closed form:
//! each point is the coupled fixed point of `M` loops whose thresholds hit
//! `p_γ` at every delay, and the mask is the computed verdict
//! `λ* ρ(A)² < 1` for each compared plant.

pub mod coupled;

use crate::model::certificate::{worst_contention_ratio, WorstContention};
use crate::model::network::Csma;
use crate::model::network::NetworkModel;
use crate::par::Par;

/// A region sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionProblem {
    /// `p_γ` values (rows).
    pub p_event: Vec<f64>,
    /// `pα` values (columns).
    pub persistence: Vec<f64>,
    /// `M`.
    pub nodes: usize,
    /// `R`.
    pub attempts: usize,
    /// Network model.
    pub model: NetworkModel,
    /// Spectral radii `ρ(A)` whose Theorem-2 masks are computed; the first is
    /// the job's plant.
    pub rho: Vec<f64>,
    /// The coupled model's inputs (`Some` exactly when `model` is
    /// [`NetworkModel::Coupled`]).
    pub coupled: Option<coupled::CoupledRegion>,
}

/// The maps, row-major `P × Q`.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionResult {
    /// `s`.
    pub delivery: Vec<f64>,
    /// `π(I,0) = p_γ s`.
    pub reliability: Vec<f64>,
    /// `1 − π(I,0)`.
    pub loss: Vec<f64>,
    /// `1 − s/pα`.
    pub busy: Vec<f64>,
    /// Theorem 2's mask per `ρ` (`rho.len()` maps of `P × Q`), 1 = stable.
    pub stable: Vec<Vec<u8>>,
    /// `s_worst` per persistence (columns): the delivery of a pending loop
    /// when every other loop contends from the first attempt.
    pub worst_contention_delivery: Vec<f64>,
    /// The real-network certificate's mask per `ρ` (`P × Q`), 1 where
    /// `(1 − s_worst) ρ² < 1`.
    pub certified: Vec<Vec<u8>>,
    /// The coupled model's own maps (under `network.model = "coupled"`).
    pub coupled: Option<CoupledMaps>,
}

/// The maps only the coupled model has, per `ρ` where noted (`P × Q`).
#[derive(Debug, Clone, PartialEq)]
pub struct CoupledMaps {
    /// `λ*` per `ρ` (each compared plant has thresholds of its own).
    pub failure_run_rate: Vec<Vec<f64>>,
    /// Model error of `λ*` per `ρ`.
    pub failure_run_rate_model_error: Vec<Vec<f64>>,
    /// Model error of `π(I,0)` (the job's plant).
    pub reliability_model_error: Vec<f64>,
    /// 1 where the point could not be computed (its values are NaN), per `ρ`.
    pub failed: Vec<Vec<u8>>,
    /// The first failure's reason, if any.
    pub first_failure: Option<String>,
}

/// One grid point: `(s, reliability, busy)`.
pub fn point(
    p_event: f64,
    persistence: f64,
    nodes: usize,
    attempts: usize,
    model: NetworkModel,
) -> (f64, f64, f64) {
    let csma = Csma { persistence: vec![persistence; attempts], model };
    let s = csma.state(&vec![p_event; nodes]).delivery[0];
    (s, p_event * s, 1.0 - s / persistence)
}

/// Sweep the grid; `progress` counts the rows (the points under the
/// coupled model) as they complete. Under the coupled model a point that
/// cannot be computed is NaN and flagged; only a grid of which no point
/// can be computed is an error (the first point's).
pub fn sweep(
    pb: &RegionProblem,
    par: Par,
    progress: &crate::progress::Progress,
) -> Result<RegionResult, crate::error::EtdeError> {
    let worst: Vec<f64> = pb
        .persistence
        .iter()
        .map(|&pa| {
            let csma = Csma { persistence: vec![pa; pb.attempts], model: pb.model };
            WorstContention::csma(&csma, pb.nodes).delivery
        })
        .collect();
    let (cells, coupled) = match &pb.coupled {
        None => (closed_form(pb, par, progress), None),
        Some(cr) => {
            let (cells, maps) = coupled_cells(pb, cr, par, progress)?;
            (cells, Some(maps))
        }
    };
    let n = cells.len();
    let q = pb.persistence.len();
    let mut out = RegionResult {
        worst_contention_delivery: worst.clone(),
        certified: vec![Vec::with_capacity(n); pb.rho.len()],
        delivery: Vec::with_capacity(n),
        reliability: Vec::with_capacity(n),
        loss: Vec::with_capacity(n),
        busy: Vec::with_capacity(n),
        stable: vec![Vec::with_capacity(n); pb.rho.len()],
        coupled: None,
    };
    for (c, &(s, rel, busy)) in cells.iter().enumerate() {
        let (i, j) = (c / q, c % q);
        out.delivery.push(s);
        out.reliability.push(rel);
        out.loss.push(1.0 - rel);
        out.busy.push(busy);
        for (k, rho) in pb.rho.iter().enumerate() {
            let stable = match &coupled {
                None => (1.0 - pb.p_event[i] * s) * rho * rho < 1.0 && busy < 1.0,
                Some(m) => m.failure_run_rate[k][c] * rho * rho < 1.0,
            };
            out.stable[k].push(u8::from(stable));
            out.certified[k].push(u8::from(worst_contention_ratio(worst[j], *rho) < 1.0));
        }
    }
    out.coupled = coupled;
    Ok(out)
}

/// One cell's `(s, π(I,0), busy)`.
type Cell = (f64, f64, f64);

/// `(s, π(I,0), busy)` per cell, row-major, by the closed form.
fn closed_form(pb: &RegionProblem, par: Par, progress: &crate::progress::Progress) -> Vec<Cell> {
    let done = std::sync::atomic::AtomicUsize::new(0);
    let rows: Vec<Vec<(f64, f64, f64)>> = par.map_indexed(pb.p_event.len(), |i| {
        let row = pb
            .persistence
            .iter()
            .map(|&pa| point(pb.p_event[i], pa, pb.nodes, pb.attempts, pb.model))
            .collect();
        let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress.item("region", "rows", k, pb.p_event.len());
        row
    });
    rows.into_iter().flatten().collect()
}

/// `(s, π(I,0), busy)` per cell and the coupled maps: one coupled fixed
/// point per plant and cell, the cells dealt out in parallel.
fn coupled_cells(
    pb: &RegionProblem,
    cr: &coupled::CoupledRegion,
    par: Par,
    progress: &crate::progress::Progress,
) -> Result<(Vec<Cell>, CoupledMaps), crate::error::EtdeError> {
    let (p, q) = (pb.p_event.len(), pb.persistence.len());
    let total = pb.rho.len() * p * q;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let points = par.map_indexed(total, |t| {
        let (k, c) = (t / (p * q), t % (p * q));
        let input = coupled::PointInput {
            rho: pb.rho[k],
            p_event: pb.p_event[c / q],
            persistence: pb.persistence[c % q],
            nodes: pb.nodes,
            attempts: pb.attempts,
            settings: cr,
        };
        let r = coupled::point(input, progress);
        let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress.item("region (coupled model)", "points", n, total);
        r
    });
    progress.check()?;
    if points.iter().all(Result::is_err) {
        if let Some(Err(e)) = points.into_iter().next() {
            return Err(e);
        }
        unreachable!("a region has at least one point");
    }
    let first_failure = points.iter().find_map(|r| r.as_ref().err().map(ToString::to_string));
    let nan = coupled::CoupledPoint {
        delivery: f64::NAN,
        reliability: f64::NAN,
        reliability_model_error: f64::NAN,
        failure_run_rate: f64::NAN,
        failure_run_rate_model_error: f64::NAN,
    };
    let value: Vec<coupled::CoupledPoint> = points.iter().map(|r| *r.as_ref().unwrap_or(&nan)).collect();
    let per_rho = |f: fn(&coupled::CoupledPoint) -> f64| -> Vec<Vec<f64>> {
        value.chunks(p * q).map(|v| v.iter().map(f).collect()).collect()
    };
    let cells = value[..p * q]
        .iter()
        .enumerate()
        .map(|(c, v)| (v.delivery, v.reliability, 1.0 - v.delivery / pb.persistence[c % q]))
        .collect();
    let maps = CoupledMaps {
        failure_run_rate: per_rho(|v| v.failure_run_rate),
        failure_run_rate_model_error: per_rho(|v| v.failure_run_rate_model_error),
        reliability_model_error: value[..p * q].iter().map(|v| v.reliability_model_error).collect(),
        failed: points.chunks(p * q).map(|v| v.iter().map(|r| u8::from(r.is_err())).collect()).collect(),
        first_failure,
    };
    Ok((cells, maps))
}
