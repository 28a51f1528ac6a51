//! Whether the grid engine can serve a horizon, judged before any lattice
//! exists: a frame that holds the Gaussian part `N(0, Q_{D+1})` of `φ_D`
//! (its box must hold at least that) within the lattice and memory limits
//! of the refined run.

use super::frame::{Frame, Hold};
use super::memory::Budget;
use super::params::GridParams;
use super::stencil::Stencil;
use crate::engine::vector::VectorPlant;
use nalgebra::DMatrix;

/// `true` when n = 2, 3, A is invertible and the refined run's frame for
/// `N(0, Q_{D+1})` fits `max_points` and `max_memory`.
pub fn serves(plant: &VectorPlant, params: &GridParams, horizon: usize) -> bool {
    let n = plant.n();
    if !(2..=3).contains(&n) {
        return false;
    }
    let det = plant.a().determinant();
    let scale = plant.a().abs().max().max(f64::MIN_POSITIVE).powi(n as i32);
    let Some(ainv) =
        plant.a().clone().try_inverse().filter(|_| det.abs() > crate::tolerances::GRID_SINGULAR_DET * scale)
    else {
        return false;
    };
    let mut q = DMatrix::zeros(n, n);
    let mut apow = DMatrix::identity(n, n);
    for _ in 0..=horizon {
        q += &apow * plant.noise_cov() * apow.transpose();
        apow = plant.a() * apow;
        if q.iter().any(|x| !x.is_finite()) {
            return false;
        }
    }
    let hold = Hold { cov: q.clone(), weight: 1.0, gauss: q };
    let fine = params.refined();
    let reach = Stencil::new(fine.gridding, fine.stencil).reach();
    let ratio = params.refine.powi(n as i32);
    match Frame::fit(plant, &ainv, &hold, &fine, reach, 1, &|v| v) {
        Ok(f) => Budget { others: 1.0 / ratio, ..Budget::alone(params.max_memory) }
            .check(f.shape(), 0, horizon)
            .is_ok(),
        Err(_) => false,
    }
}
