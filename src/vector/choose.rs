//! The engine for an order-n job that names none: the quadrature engine
//! (exact mixture, cost `D² × nodes²`) unless its estimated work is large
//! and the grid engine (cost per step independent of d and of the ball's
//! size) can serve the horizon.

use super::grid::{serves, GridParams};
use super::plant::VectorPlant;
use super::solve::{rule_for, QuadratureParams};

/// Quadrature work (node × mixture component evaluations, both runs)
/// above which the grid engine is preferred where it serves: about two
/// seconds on two cores.
pub const QUADRATURE_WORK_BUDGET: f64 = 2e8;

/// Density evaluations per delay of a threshold synthesis (the
/// root-find's steps plus the step itself).
const SYNTHESIS_EVALUATIONS: f64 = 8.0;

/// `W^{1/2} C W^{1/2}`'s largest eigenvalue: the variance of `C` along the
/// trigger's metric.
fn weighted_spread(plant: &VectorPlant, c: &nalgebra::DMatrix<f64>) -> f64 {
    let Some(l) = plant.weight().clone().cholesky().map(|ch| ch.l()) else { return f64::INFINITY };
    (l.transpose() * c * l).symmetric_eigenvalues().iter().copied().fold(0.0, f64::max)
}

/// The quadrature engine's work along given thresholds, or (targets) for
/// thresholds estimated from the Gaussian part's spread.
pub fn quadrature_work(
    plant: &VectorPlant,
    thresholds: &[f64],
    targets: Option<&[f64]>,
    p: &QuadratureParams,
) -> f64 {
    let horizon = targets.map_or(thresholds.len(), <[f64]>::len);
    let (max_delta, evals) = match targets {
        None => (thresholds.iter().copied().fold(0.0, f64::max), 1.0),
        Some(t) => {
            let n = plant.n();
            let mut q = nalgebra::DMatrix::zeros(n, n);
            let mut apow = nalgebra::DMatrix::identity(n, n);
            for _ in 0..horizon {
                q += &apow * plant.noise_cov() * apow.transpose();
                apow = plant.a() * apow;
            }
            let tmin = t.iter().copied().fold(1.0, f64::min).max(f64::MIN_POSITIVE);
            let d2 = weighted_spread(plant, &q) * (2.0 * (1.0 / tmin).ln()).max(n as f64);
            (d2.sqrt(), SYNTHESIS_EVALUATIONS)
        }
    };
    let nodes = |scale: f64| rule_for(plant, max_delta, p, scale).map_or(f64::INFINITY, |r| r.len() as f64);
    let (nb, nf) = (nodes(1.0), nodes(p.refine));
    let h = horizon as f64;
    (nb * nb + nf * nf) * h * (h + 1.0) / 2.0 * evals
}

/// `true` when the grid engine should run a job that names no engine.
pub fn prefer_grid(
    plant: &VectorPlant,
    thresholds: &[f64],
    targets: Option<&[f64]>,
    qp: &QuadratureParams,
    gp: &GridParams,
) -> bool {
    let horizon = targets.map_or(thresholds.len(), <[f64]>::len);
    quadrature_work(plant, thresholds, targets, qp) > QUADRATURE_WORK_BUDGET && serves(plant, gp, horizon)
}
