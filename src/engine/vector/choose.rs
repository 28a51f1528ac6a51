//! The engine for an order-n job that names none: the quadrature engine
//! (exact mixture, cost `D² × nodes²`) unless its estimated work is large
//! and the grid engine (cost per step independent of d and of the ball's
//! size) can serve the horizon.

use super::grid::{serves, GridParams};
use super::plant::VectorPlant;
use super::rule::{rule_for, QuadratureParams};

/// Quadrature work (node × mixture component evaluations, both runs)
/// above which the grid engine is preferred where it serves: about two
/// seconds on two cores.
pub(crate) const QUADRATURE_WORK_BUDGET: f64 = 2e8;

/// Density evaluations per delay of a threshold synthesis (the
/// root-find's steps plus the step itself).
const SYNTHESIS_EVALUATIONS: f64 = 8.0;

/// `W^{1/2} C W^{1/2}`'s largest eigenvalue: the variance of `C` along the
/// trigger's metric.
fn weighted_spread(plant: &VectorPlant, c: &nalgebra::DMatrix<f64>) -> f64 {
    let Some(l) = plant.weight().clone().cholesky().map(|ch| ch.l()) else { return f64::INFINITY };
    crate::reduce::max_nan((l.transpose() * c * l).symmetric_eigenvalues().iter().copied())
}

/// The quadrature engine's work along given thresholds, or (targets) for
/// thresholds estimated from the Gaussian part's spread.
pub(crate) fn quadrature_work(
    plant: &VectorPlant,
    thresholds: &[f64],
    targets: Option<&[f64]>,
    p: &QuadratureParams,
) -> f64 {
    let horizon = targets.map_or(thresholds.len(), <[f64]>::len);
    let (max_delta, evals) = match targets {
        None => (crate::reduce::max_nan(thresholds.iter().copied()), 1.0),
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
pub(crate) fn prefer_grid(
    plant: &VectorPlant,
    thresholds: &[f64],
    targets: Option<&[f64]>,
    qp: &QuadratureParams,
    gp: &GridParams,
) -> bool {
    let horizon = targets.map_or(thresholds.len(), <[f64]>::len);
    quadrature_work(plant, thresholds, targets, qp) > QUADRATURE_WORK_BUDGET && serves(plant, gp, horizon)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    fn order2(a: &[f64]) -> VectorPlant {
        let m = |v: &[f64]| DMatrix::from_row_slice(2, 2, v);
        VectorPlant::new(m(a), m(&[1.0, 0.4, 0.4, 0.6]), Some(m(&[1.0, 0.2, 0.2, 1.5])), "system").unwrap()
    }

    #[test]
    fn the_grid_takes_large_quadrature_work_where_it_serves() {
        let p = order2(&[1.1, 0.6, -0.3, 0.9]);
        let (qp, gp) = (QuadratureParams::default(), GridParams::for_order(2));
        // The example: small work, quadrature.
        let th = [1.2, 1.0, 1.4, 1.1, 1.6, 1.3];
        assert!(quadrature_work(&p, &th, None, &qp) < QUADRATURE_WORK_BUDGET);
        assert!(!prefer_grid(&p, &th, None, &qp, &gp));
        // A tiny target: the ball is ~15 σ wide, thousands of nodes; D = 3 fits a lattice.
        let t = [1e-10; 3];
        assert!(quadrature_work(&p, &[], Some(&t), &qp) > QUADRATURE_WORK_BUDGET);
        assert!(prefer_grid(&p, &[], Some(&t), &qp, &gp));
        // Singular A: the grid cannot move with it.
        let s = order2(&[1.0, 1.0, 1.0, 1.0]);
        assert!(!prefer_grid(&s, &[], Some(&t), &qp, &gp));
        // Within a 1 MiB budget no lattice fits.
        assert!(!prefer_grid(&p, &[], Some(&t), &qp, &GridParams { max_memory: 1 << 20, ..gp }));
    }
}
