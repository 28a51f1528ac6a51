//! The network's steady state with its loops, by the job's network model:
//! the busy-channel fixed point of [`joint`] for Bianchi's and the exact
//! intra-period model, the coupled fixed point of [`coupled`] for
//! `network.model = "coupled"`. Every command solves its network here.

use crate::engine::scalar::EvolutionParams;
use crate::error::EtdeError;
use crate::model::coupled::{self, CoupledSettings};
use crate::model::fixed_point::{FixedPointParams, FixedPointReport};
use crate::model::joint::{self, JointSolution, LoopType};
use crate::model::network::{Csma, NetworkModel};
use crate::par::Par;
use crate::progress::Progress;

/// Solve the network of loop types `types` on `csma` by its model.
pub fn solve(
    types: &[LoopType],
    csma: &Csma,
    evo: &EvolutionParams,
    fp: &FixedPointParams,
    par: Par,
    progress: &Progress,
) -> Result<JointSolution, EtdeError> {
    if csma.model != NetworkModel::Coupled {
        return joint::solve(types, csma, evo, fp, progress);
    }
    let net = coupled::solve(types, csma, evo, &CoupledSettings::default(), par, progress)?;
    Ok(wrap(types, csma, net))
}

/// The coupled solution as a [`JointSolution`]: the mean delivery and
/// event rate per type, and the exact intra-period model's state at those
/// event rates for the per-attempt figures.
fn wrap(types: &[LoopType], csma: &Csma, net: coupled::CoupledNetwork) -> JointSolution {
    let counts: Vec<usize> = types.iter().map(|t| t.count).collect();
    let delivery: Vec<f64> = net.loops.iter().map(|l| l.delivery).collect();
    let event_rate: Vec<f64> = net.loops.iter().map(|l| l.event_rate).collect();
    let groups: Vec<(f64, usize)> = event_rate.iter().copied().zip(counts.iter().copied()).collect();
    let by_type = csma.state_types(&groups);
    let group: Vec<usize> = counts.iter().enumerate().flat_map(|(k, &c)| std::iter::repeat_n(k, c)).collect();
    let network = by_type.expand(&group, csma.attempts());
    let report = FixedPointReport { iterations: net.iterations, residual: net.residual, reason: net.reason };
    let n = types.len();
    JointSolution {
        delivery,
        event_rate,
        network,
        by_type,
        report,
        delivery_horizon_error: vec![0.0; n],
        event_rate_horizon_error: vec![0.0; n],
        coupled: Some(net),
    }
}
