//! HDF5 datasets of a solved network.

use super::H5Writer;
use crate::config::{DeliverySource, NetworkChoice};
use crate::error::EtdeError;
use crate::model::joint::JointSolution;
use crate::model::network::Csma;

/// Write the network datasets of `j` under `group` (per loop type arrays;
/// the per-attempt busy probabilities as loop types × R).
pub(crate) fn write_joint(
    w: &H5Writer,
    group: &str,
    csma: &Csma,
    nodes: usize,
    j: &JointSolution,
) -> Result<(), EtdeError> {
    let r = csma.attempts();
    let n_types = j.delivery.len();
    let busy = j.by_type.busy.clone();
    let bpa = j.by_type.busy_per_attempt.clone();
    debug_assert_eq!(bpa.len(), n_types * r);
    w.f64_1d(
        &format!("{group}/delivery"),
        &j.delivery,
        "1",
        "delivery probability s_j per loop (network fixed point)",
    )?;
    w.f64_1d(
        &format!("{group}/busy"),
        &busy,
        "1",
        "the paper's aggregate busy probability p_j = 1 - s_j / p_alpha,1 per loop (negative when retransmissions make s_j > p_alpha; steady state needs p_j < 1)",
    )?;
    w.f64_2d(
        &format!("{group}/busy_per_attempt"),
        &bpa,
        n_types,
        r,
        "1",
        "per-attempt busy probability p_{j,r}, loop x attempt r = 1..R",
    )?;
    w.f64_1d(
        &format!("{group}/event_rate"),
        &j.event_rate,
        "1",
        "event probability per period tau_j per loop",
    )?;
    w.f64_1d(
        &format!("{group}/event_rate_horizon_error_estimate"),
        &j.event_rate_horizon_error,
        "1",
        "horizon error estimate of tau_j (that of pi(I,0) divided by s_j) per loop type",
    )?;
    w.f64_1d(
        &format!("{group}/delivery_horizon_error_estimate"),
        &j.delivery_horizon_error,
        "1",
        "change of s_j when every tau moves by its horizon error (both ways), per loop type",
    )?;
    w.f64_1d(&format!("{group}/persistence"), &csma.persistence, "1", "persistence p_alpha,r, r = 1..R")?;
    w.f64_scalar(
        &format!("{group}/fixed_point_residual"),
        j.report.residual,
        "1",
        &format!(
            "max |s' - s| at the last iteration; stop reason: {}; iterations: {}; model: {:?}; nodes M = {nodes}",
            j.report.reason, j.report.iterations, csma.model
        ),
    )?;
    w.u64_1d(
        &format!("{group}/fixed_point_iterations"),
        &[j.report.iterations as u64],
        "1",
        &format!("network fixed-point iterations (stop reason: {})", j.report.reason),
    )
}

/// The network datasets of a command's output: per loop (under `/loop_k/`
/// when `heterogeneous`) and `/network/…` with one entry per loop type;
/// `per_loop` holds each loop type's delivery probability and reliability.
pub(crate) fn write_network_summary(
    w: &H5Writer,
    network: &NetworkChoice,
    joint: Option<&JointSolution>,
    heterogeneous: bool,
    per_loop: &[(f64, f64)],
) -> Result<(), EtdeError> {
    let (delivery, reliability): (Vec<f64>, Vec<f64>) = per_loop.iter().copied().unzip();
    let (delivery, reliability) = (&delivery[..], &reliability[..]);
    if heterogeneous {
        for (k, (s, r)) in delivery.iter().zip(reliability).enumerate() {
            let p = format!("/loop_{}/network", k + 1);
            w.f64_1d(&format!("{p}/delivery"), &[*s], "1", "delivery probability s of this loop")?;
            w.f64_1d(&format!("{p}/reliability"), &[*r], "1", "pi(I,0) of this loop")?;
        }
    }
    w.f64_1d("/network/reliability", reliability, "1", "reliability Pr(delta = 1) = pi_j(I,0) per loop")?;
    match (network, joint) {
        (NetworkChoice::Csma { csma, nodes }, Some(j)) => write_joint(w, "/network", csma, *nodes, j),
        (NetworkChoice::Fixed { source, .. }, _) => {
            w.f64_1d("/network/delivery", delivery, "1", "delivery probability s per loop (given)")?;
            if let DeliverySource::Busy { busy, persistence } = source {
                let n = delivery.len();
                w.f64_1d(
                    "/network/busy",
                    &vec![*busy; n],
                    "1",
                    "busy probability p per loop (given); s = persistence (1 - p)",
                )?;
                w.f64_1d(
                    "/network/persistence",
                    &vec![*persistence; n],
                    "1",
                    "persistence p_alpha per loop (given)",
                )?;
            }
            Ok(())
        }
        (NetworkChoice::Csma { .. }, None) => Ok(()),
    }
}
