//! Evolve an order-n plant along thresholds (or synthesize them) on the
//! grid engine: a base and a refined run (finer lattice and ball rule);
//! their difference plus the edge mass is the error estimate.

use super::density::GridDensity;
use super::memory::Budget;
use super::params::GridParams;
use crate::engine::vector::kept::KeptDensity;
use crate::engine::vector::solve::{finish, rule_for, GridInfo, Run};
use crate::engine::vector::threshold::solve_target;
use crate::engine::vector::{VectorEvolution, VectorPlant};
use crate::error::EtdeError;
use crate::par::Par;

/// Where the thresholds come from.
#[derive(Clone, Copy)]
enum Source<'a> {
    Given(&'a [f64]),
    Targets(&'a [f64]),
}

fn run(
    plant: &VectorPlant,
    src: Source<'_>,
    s: f64,
    params: &GridParams,
    node_scale: f64,
    keep: &[usize],
    others: f64,
) -> Result<(Run, GridDensity), EtdeError> {
    let len = match src {
        Source::Given(t) | Source::Targets(t) => t.len(),
    };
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
        let delta = match src {
            Source::Given(t) => t[k],
            Source::Targets(t) => {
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
        eta.step("order-n grid evolution", 1.0, k + 1, len);
    }
    Ok((Run { th, p, covs, means, kept, edge, trace_noise: noise }, g))
}

fn both(
    plant: &VectorPlant,
    src: Source<'_>,
    s: f64,
    params: &GridParams,
    keep: &[usize],
    par: Par,
) -> Result<VectorEvolution, EtdeError> {
    let fine = params.refined();
    // Kept densities come from the base run: |base − refined| estimates
    // its error, and its narrower stencil makes the density outputs (81²
    // grids, 3-D marginals) several times cheaper.
    // Both runs' lattices live at once: each counts the other's as its own
    // scaled by the refined run's points per base point.
    let ratio = params.refine.powi(plant.n() as i32);
    let (coarse, refined) = par.join(
        || run(plant, src, s, params, 1.0, keep, ratio),
        || run(plant, src, s, &fine, params.nodes.refine, &[], 1.0 / ratio),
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

/// Evolve along `Δ_1..Δ_D` with delivery probability `s`; `keep`: the
/// delays whose densities are kept.
pub fn evolve_grid(
    plant: &VectorPlant,
    thresholds: &[f64],
    s: f64,
    params: &GridParams,
    keep: &[usize],
    par: Par,
) -> Result<VectorEvolution, EtdeError> {
    both(plant, Source::Given(thresholds), s, params, keep, par)
}

/// Synthesize `Δ_d` for the targets `p_γ,d`, `d = 1..=D`, and evolve.
pub fn synthesize_grid(
    plant: &VectorPlant,
    targets: &[f64],
    s: f64,
    params: &GridParams,
    keep: &[usize],
    par: Par,
) -> Result<VectorEvolution, EtdeError> {
    both(plant, Source::Targets(targets), s, params, keep, par)
}
