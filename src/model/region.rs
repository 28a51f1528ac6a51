//! The constant-policy design region over `(p_γ, pα)` (the paper's
//! stability-region figure). With `p_γ,d = p_γ` the event rate is `τ = p_γ`
//! whatever `s`, so each grid point is a closed form: `s` from the network
//! model at `τ = p_γ`, reliability `π(I,0) = p_γ s`, loss `1 − π(I,0)`,
//! busy `1 − s/pα`, and Theorem 2's mask `(1 − p_γ s) ρ(A)² < 1`.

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

/// Sweep the grid; `progress` counts the rows as they complete.
pub fn sweep(pb: &RegionProblem, par: Par, progress: &crate::progress::Progress) -> RegionResult {
    let q = pb.persistence.len();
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
    let worst: Vec<f64> = pb
        .persistence
        .iter()
        .map(|&pa| {
            let csma = Csma { persistence: vec![pa; pb.attempts], model: pb.model };
            WorstContention::csma(&csma, pb.nodes).delivery
        })
        .collect();
    let mut out = RegionResult {
        worst_contention_delivery: worst.clone(),
        certified: vec![Vec::with_capacity(rows.len() * q); pb.rho.len()],
        delivery: Vec::with_capacity(rows.len() * q),
        reliability: Vec::with_capacity(rows.len() * q),
        loss: Vec::with_capacity(rows.len() * q),
        busy: Vec::with_capacity(rows.len() * q),
        stable: vec![Vec::with_capacity(rows.len() * q); pb.rho.len()],
    };
    for (i, row) in rows.iter().enumerate() {
        for (j, &(s, rel, busy)) in row.iter().enumerate() {
            out.delivery.push(s);
            out.reliability.push(rel);
            out.loss.push(1.0 - rel);
            out.busy.push(busy);
            for (k, rho) in pb.rho.iter().enumerate() {
                let lhs = (1.0 - pb.p_event[i] * s) * rho * rho;
                out.stable[k].push(u8::from(lhs < 1.0 && busy < 1.0));
                out.certified[k].push(u8::from(worst_contention_ratio(worst[j], *rho) < 1.0));
            }
        }
    }
    out
}
