//! `etde majorize`: the evolution, then each `φ_d` against its Gaussian bound.

use super::evolve::{run_evolve, EvolveOutput};
use crate::config;
use crate::error::EtdeError;
use crate::model::majorization::{majorize_density_at, radius_grid, MajorizationRow, MajorizeParams};
use crate::par::Par;

/// Everything `etde majorize` produces.
#[derive(Debug, Clone)]
pub struct MajorizeOutput {
    /// The evolution (as `etde evolve`).
    pub evolve: EvolveOutput,
    /// Per loop type, per `d = 0..=D`.
    pub rows: Vec<Vec<MajorizationRow>>,
    /// Per loop type, per `d`: the CDF error estimate (max |F(base) − F(refined)|).
    pub cdf_error: Vec<Vec<f64>>,
    /// Settings used.
    pub params: MajorizeParams,
}

/// `[majorize]` is validated in `config` (re-exported for `runs::majorize_params`).
pub use crate::config::majorize_params;

/// Run a validated job.
pub fn run_majorize(
    job: config::EvolveJob,
    params: MajorizeParams,
    par: Par,
    progress: &crate::progress::Progress,
) -> Result<MajorizeOutput, EtdeError> {
    // Every d is compared, so every density is kept.
    let job = config::EvolveJob { densities: crate::engine::scalar::DensitySelection::All, ..job };
    let out = run_evolve(job, par, progress)?;
    let mut rows = Vec::new();
    let mut cdf_error = Vec::new();
    for lp in &out.loops {
        let fine = &lp.refined;
        if lp.result.densities.len() != lp.result.delays() + 1
            || fine.densities.len() != lp.result.densities.len()
        {
            return Err(EtdeError::Numerics(
                "majorization compares every density, and these thresholds lie in the far-threshold regime, \
                 computed in closed form without densities (the grids cannot hold them)"
                    .into(),
            ));
        }
        let per_d: Vec<Result<(MajorizationRow, f64), EtdeError>> =
            par.map_indexed(lp.result.densities.len(), |d| {
                let p_hat = lp.result.variance_bound[d];
                let (base_den, fine_den) = (&lp.result.densities[d], &fine.densities[d]);
                let cap = base_den
                    .resolved
                    .unwrap_or(f64::INFINITY)
                    .min(fine_den.resolved.unwrap_or(f64::INFINITY));
                let radius = radius_grid(p_hat, cap, &params)?;
                let coarse = majorize_density_at(base_den, p_hat, &params, 0.0, radius.clone())?;
                let finer = majorize_density_at(fine_den, p_hat, &params, 0.0, radius)?;
                let err =
                    crate::reduce::max_nan(coarse.cdf.iter().zip(&finer.cdf).map(|(a, b)| (a - b).abs()));
                let tol = err + crate::tolerances::MAJORIZE_CDF_FLOOR;
                let (margin, at, holds) =
                    crate::model::majorization::compare(&coarse.radius, &coarse.cdf, &coarse.cdf_bound, tol);
                Ok((MajorizationRow { margin, margin_radius: at, holds, ..coarse }, err))
            });
        let mut r = Vec::new();
        let mut e = Vec::new();
        for item in per_d {
            let (row, err) = item?;
            r.push(row);
            e.push(err);
        }
        rows.push(r);
        cdf_error.push(e);
    }
    Ok(MajorizeOutput { evolve: out, rows, cdf_error, params })
}
