//! `etde rate`'s table with its optimal Lagrangian points: for each
//! communication cost `λ` listed, the threshold minimising
//! `distortion + λ·rate`, by the `thresholds.constant` design on the
//! table's own curve (its rows are the design's scan).

use super::threshold::{design_threshold_on, ThresholdDesignOutput};
use crate::config::{RateJob, ThresholdDesign, ThresholdObjective};
use crate::error::EtdeError;
use crate::model::rate::CurvePoint;
use crate::par::Par;
use crate::progress::Progress;
use crate::runs::{run_rate_then, RateOutput};

/// The table and its Lagrangian points.
#[derive(Debug, Clone)]
pub struct RateTable {
    /// One row per rate.
    pub table: RateOutput,
    /// Per `λ` of `rates.communication_cost`: the optimum of
    /// `distortion + λ·rate`.
    pub lagrangian: Vec<(f64, ThresholdDesignOutput)>,
}

/// Run a validated `rate` job: the table (`runs::run_rate_then`), and
/// its Lagrangian points once every root is found (beside the table's
/// refined runs). `par` runs them side by side; the results do not
/// depend on it.
pub(crate) fn run_rate_table(job: RateJob, par: Par, progress: &Progress) -> Result<RateTable, EtdeError> {
    let (table, lagrangian) =
        run_rate_then(job, par, progress, |job, points| lagrangian_points(job, points, par, progress))?;
    Ok(RateTable { table, lagrangian: lagrangian? })
}

/// The Lagrangian point of each `λ`, on the table's curve (its roots'
/// points, base settings, are the scan of the design).
fn lagrangian_points(
    job: &RateJob,
    mut points: Vec<CurvePoint>,
    par: Par,
    progress: &Progress,
) -> Result<Vec<(f64, ThresholdDesignOutput)>, EtdeError> {
    points.sort_by(|a, b| a.delta.total_cmp(&b.delta));
    points.dedup_by(|a, b| a.delta.to_bits() == b.delta.to_bits());
    let (Some(first), Some(last)) = (points.first(), points.last()) else { return Ok(Vec::new()) };
    let (lower, upper) = (first.delta, last.delta);
    if upper <= lower {
        return Ok(Vec::new());
    }
    let runs = par.map_indexed(job.costs.len(), |k| {
        let cost = job.costs[k];
        let problem = ThresholdDesign {
            plant: job.plant.clone(),
            lower,
            upper,
            objective: ThresholdObjective::DistortionPlusCost { cost },
            distortion: job.distortion,
            of: job.of,
            rate_cap: None,
            distortion_cap: None,
            scan: points.len(),
        };
        design_threshold_on(problem, points.clone(), progress).map(|o| (cost, o))
    });
    runs.into_iter().collect()
}
