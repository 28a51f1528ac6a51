//! Evolve an order-n plant along thresholds (or synthesize them) on the
//! grid engine: a base and a refined run (finer lattice and ball rule);
//! their difference plus the edge mass is the error estimate.

use super::density::GridDensity;
use super::memory::Budget;
use super::params::GridParams;
use crate::engine::vector::kept::KeptDensity;
use crate::engine::vector::quadrature::{finish, GridInfo, Run};
use crate::engine::vector::rule::rule_for;
use crate::engine::vector::threshold::solve_target;
use crate::engine::vector::{VectorEvolution, VectorPlant, VectorRequest};
use crate::engine::Schedule;
use crate::error::EtdeError;
use crate::par::Par;
use crate::progress::Progress;

/// A run's lattice: its settings, the ball rule's node scale, and the
/// memory the other run's lattice takes (relative).
struct Lattice<'a> {
    params: &'a GridParams,
    node_scale: f64,
    others: f64,
}

fn run(
    plant: &VectorPlant,
    schedule: &Schedule,
    s: f64,
    lattice: Lattice<'_>,
    keep: &[usize],
    progress: &Progress,
) -> Result<(Run, GridDensity), EtdeError> {
    let Lattice { params, node_scale, others } = lattice;
    let len = schedule.len();
    let budget = Budget { others, ..Budget::alone(params.max_memory) };
    let mut g = GridDensity::within(plant, params, len, budget)?;
    let (mean, cov) = g.moments();
    let (mut means, mut covs) = (vec![mean], vec![cov]);
    let mut kept = Vec::new();
    let mut edge = vec![g.edge_mass()];
    let mut noise = vec![g.trace_noise()];
    if keep.contains(&0) {
        kept.push((0, KeptDensity::Grid(Box::new(g.keep()))));
    }
    let (mut p, mut th) = (Vec::with_capacity(len), Vec::with_capacity(len));
    let mut eta = crate::engine::vector::eta::Eta::new(len as f64);
    for k in 0..len {
        let delta = match schedule {
            Schedule::Thresholds(t) => t[k],
            Schedule::Targets(t) => {
                let (mean, cov) = g.moments();
                solve_target(plant, &mean, &cov, t[k], |d| {
                    if d <= 0.0 {
                        return Ok(1.0);
                    }
                    let rule = rule_for(plant, d, &params.nodes, node_scale)?;
                    Ok((1.0 - g.inside(d, plant.weight(), &rule)).clamp(0.0, 1.0))
                })?
            }
        };
        th.push(delta);
        let rule = rule_for(plant, delta, &params.nodes, node_scale)?;
        p.push(g.step(delta, s, &rule)?);
        let (mean, cov) = g.moments();
        means.push(mean);
        covs.push(cov);
        edge.push(g.edge_mass());
        noise.push(g.trace_noise());
        if keep.contains(&(k + 1)) {
            kept.push((k + 1, KeptDensity::Grid(Box::new(g.keep()))));
        }
        eta.step(progress, "order-n grid evolution", 1.0, k + 1, len);
        progress.check()?;
    }
    Ok((Run { th, p, covs, means, kept, edge, trace_noise: noise }, g))
}

/// The grid engine: the request's thresholds (given, or synthesized for
/// its targets), a base and a refined run (finer lattice and ball rule).
pub fn evolve_grid(
    req: &VectorRequest<'_>,
    params: &GridParams,
    par: Par,
    progress: &Progress,
) -> Result<VectorEvolution, EtdeError> {
    let (plant, s) = (req.plant, req.delivery);
    let schedule = req.resolved()?;
    let fine = params.refined();
    // Kept densities come from the base run: |base − refined| estimates
    // its error, and its narrower stencil makes the density outputs (81²
    // grids, 3-D marginals) several times cheaper.
    // Both runs' lattices live at once: each counts the other's as its own
    // scaled by the refined run's points per base point.
    let ratio = params.refine.powi(plant.n() as i32);
    let (coarse, refined) = par.join(
        || run(plant, &schedule, s, Lattice { params, node_scale: 1.0, others: ratio }, &req.keep, progress),
        || {
            let lattice = Lattice { params: &fine, node_scale: params.nodes.refine, others: 1.0 / ratio };
            run(plant, &schedule, s, lattice, &[], progress)
        },
    );
    let ((mut coarse, gc), (mut refined, gf)) = (coarse?, refined?);
    refined.kept = std::mem::take(&mut coarse.kept);
    let max_delta = crate::reduce::max_nan(refined.th.iter().copied());
    let nodes = (
        rule_for(plant, max_delta, &params.nodes, params.nodes.refine)?.len(),
        rule_for(plant, max_delta, &params.nodes, 1.0)?.len(),
    );
    let info = GridInfo {
        points: (gf.frame().points(), gc.frame().points()),
        shape: gf.frame().shape().to_vec(),
        regrids: gf.regrids(),
        edge_mass: Vec::new(),
    };
    finish(plant, coarse, refined, nodes, Some(info))
}
