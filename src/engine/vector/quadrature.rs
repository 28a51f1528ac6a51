//! Evolve an order-n plant along given or synthesized thresholds on the
//! quadrature engine, with the error estimate of a refined rule.

use super::kept::KeptDensity;
use super::mixture::Mixture;
use super::plant::VectorPlant;
use super::request::VectorRequest;
use super::rule::{rule_for, QuadratureParams};
use crate::engine::Schedule;
use crate::error::EtdeError;
use crate::par::Par;
use crate::progress::Progress;
use nalgebra::DMatrix;

/// What the quadrature engine computes along the thresholds.
#[derive(Debug, Clone)]
pub struct VectorEvolution {
    /// `Δ_d`, `d = 1..=D` (given, or synthesized with the refined rule).
    pub thresholds: Vec<f64>,
    /// `|Δ_d(rule) − Δ_d(refined rule)|` plus rounding (rounding only when given).
    pub threshold_error: Vec<f64>,
    /// `p_γ,d`, `d = 1..=D` (refined rule).
    pub p_event: Vec<f64>,
    /// `|p_γ,d(rule) − p_γ,d(refined rule)|` plus rounding.
    pub p_event_error: Vec<f64>,
    /// `Cov φ_d`, `d = 0..=D`.
    pub covariance: Vec<DMatrix<f64>>,
    /// `E φ_d`, `d = 0..=D`.
    pub mean: Vec<Vec<f64>>,
    /// `tr Cov φ_d`, `d = 0..=D`.
    pub cov_trace: Vec<f64>,
    /// Its error estimate (as for `p_event`).
    pub cov_trace_error: Vec<f64>,
    /// `tr P̂_d`, `d = 0..=D` (Lemma 4's bound).
    pub bound_trace: Vec<f64>,
    /// Nodes per ball of the reported (refined) rule and of the base rule.
    pub nodes: (usize, usize),
    /// `φ_d` for the kept delays (`d`, density), for densities and CDFs.
    pub kept: Vec<(usize, KeptDensity)>,
    /// The grid engine's lattice facts (`None` on the quadrature engine).
    pub grid: Option<GridInfo>,
}

/// What the grid engine's lattices were.
#[derive(Debug, Clone, PartialEq)]
pub struct GridInfo {
    /// Lattice points of the refined and of the base run at the end.
    pub points: (usize, usize),
    /// The refined run's last lattice shape.
    pub shape: Vec<usize>,
    /// Frames refitted along the way (refined run).
    pub regrids: usize,
    /// The largest mass in the box's edge layer up to each d (both runs),
    /// `d = 0..=D`: what the periodic lattice may have wrapped.
    pub edge_mass: Vec<f64>,
}

/// One run: thresholds, event probabilities, covariances, means, kept
/// densities, and (grid) the edge mass up to each d.
pub(crate) struct Run {
    pub(crate) th: Vec<f64>,
    pub(crate) p: Vec<f64>,
    pub(crate) covs: Vec<DMatrix<f64>>,
    pub(crate) means: Vec<Vec<f64>>,
    pub(crate) kept: Vec<(usize, KeptDensity)>,
    pub(crate) edge: Vec<f64>,
    pub(crate) trace_noise: Vec<f64>,
}

fn run(
    plant: &VectorPlant,
    schedule: &Schedule,
    nodes: (&QuadratureParams, f64),
    s: f64,
    keep: &[usize],
    progress: &Progress,
) -> Result<Run, EtdeError> {
    let (params, scale) = nodes;
    let len = schedule.len();
    // Given thresholds: one rule for the largest.
    let given_rule = match schedule {
        Schedule::Thresholds(t) => {
            Some(rule_for(plant, crate::reduce::max_nan(t.iter().copied()), params, scale)?)
        }
        Schedule::Targets(_) => None,
    };
    let mut m = Mixture::new(plant)?;
    let (mean, cov) = m.moments();
    let (mut means, mut covs) = (vec![mean], vec![cov]);
    let mut kept = Vec::new();
    if keep.contains(&0) {
        kept.push((0, KeptDensity::Mixture(Box::new(m.clone()))));
    }
    let mut p = Vec::with_capacity(len);
    let mut th = Vec::with_capacity(len);
    let mut eta = super::eta::Eta::new(super::eta::mixture_work(len));
    for k in 0..len {
        let pk = match (schedule, &given_rule) {
            (Schedule::Thresholds(t), Some(rule)) => {
                th.push(t[k]);
                m.step(t[k], s, rule)?
            }
            (_, _) => {
                let delta = super::threshold::threshold_for(&m, schedule.values()[k], params, scale)?;
                th.push(delta);
                m.step(delta, s, &rule_for(plant, delta, params, scale)?)?
            }
        };
        p.push(pk);
        let (mean, cov) = m.moments();
        means.push(mean);
        covs.push(cov);
        if keep.contains(&(k + 1)) {
            kept.push((k + 1, KeptDensity::Mixture(Box::new(m.clone()))));
        }
        eta.step(progress, "order-n evolution", (k + 1) as f64, k + 1, len);
        progress.check()?;
    }
    Ok(Run { th, p, covs, means, kept, edge: vec![0.0; len + 1], trace_noise: vec![0.0; len + 1] })
}

/// The quadrature engine: the request's thresholds (given, or synthesized
/// for its targets with each run's rule), a base and a refined rule; the
/// refined run's figures with their difference as error estimates.
pub fn evolve_quadrature(
    req: &VectorRequest<'_>,
    params: &QuadratureParams,
    par: Par,
    progress: &Progress,
) -> Result<VectorEvolution, EtdeError> {
    let (plant, s) = (req.plant, req.delivery);
    let schedule = req.resolved()?;
    let (coarse, refined) = par.join(
        || run(plant, &schedule, (params, 1.0), s, &[], progress),
        || run(plant, &schedule, (params, params.refine), s, &req.keep, progress),
    );
    let (coarse, refined) = (coarse?, refined?);
    let max_delta = match &schedule {
        Schedule::Thresholds(t) => crate::reduce::max_nan(t.iter().copied()),
        Schedule::Targets(_) => crate::reduce::max_nan(refined.th.iter().copied()),
    };
    let nodes = (
        rule_for(plant, max_delta, params, params.refine)?.len(),
        rule_for(plant, max_delta, params, 1.0)?.len(),
    );
    finish(plant, coarse, refined, nodes, None)
}

/// The refined run's figures with `|base − refined|` (plus rounding, plus
/// the edge mass on grids) as their error estimates.
pub(crate) fn finish(
    plant: &VectorPlant,
    coarse: Run,
    refined: Run,
    nodes: (usize, usize),
    grid: Option<GridInfo>,
) -> Result<VectorEvolution, EtdeError> {
    let Run { th: tc, p: pc, covs: cc, edge: ec, trace_noise: nc, .. } = coarse;
    let Run { th, p, covs, means, kept, edge, trace_noise } = refined;
    let edge: Vec<f64> = edge.iter().zip(&ec).map(|(a, b)| a.max(*b)).collect();
    let threshold_error =
        th.iter().zip(&tc).map(|(a, b)| (a - b).abs() + 4.0 * f64::EPSILON * a.abs()).collect();
    let eps = f64::EPSILON;
    let p_event_error = p
        .iter()
        .zip(&pc)
        .enumerate()
        .map(|(d, (a, b))| (a - b).abs() + 8.0 * eps * (2.0 + d as f64) + edge[d])
        .collect();
    let cov_trace: Vec<f64> = covs.iter().map(|c| c.trace()).collect();
    let cov_trace_error = cov_trace
        .iter()
        .zip(&cc)
        .enumerate()
        .map(|(d, (a, b))| {
            (a - b.trace()).abs()
                + (8.0 * eps * (1.0 + d as f64) + 100.0 * edge[d]) * a.abs()
                + trace_noise[d].max(nc[d])
        })
        .collect();
    Ok(VectorEvolution {
        bound_trace: plant.bound_traces(th.len()),
        thresholds: th,
        threshold_error,
        p_event: p,
        p_event_error,
        covariance: covs,
        mean: means,
        cov_trace,
        cov_trace_error,
        nodes,
        kept,
        grid: grid.map(|g| GridInfo { edge_mass: edge, ..g }),
    })
}
