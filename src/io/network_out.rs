//! HDF5 datasets of a solved network.

use super::H5Writer;
use crate::error::EtdeError;
use crate::joint::JointSolution;
use crate::network::Csma;

/// Write the network datasets of `j` under `group` (per loop type arrays;
/// the per-attempt busy probabilities as loop types × R).
pub fn write_joint(
    w: &H5Writer,
    group: &str,
    csma: &Csma,
    nodes: usize,
    j: &JointSolution,
) -> Result<(), EtdeError> {
    let r = csma.attempts();
    // First node of each loop type.
    let n_types = j.delivery.len();
    let per_type = nodes / n_types.max(1);
    let firsts: Vec<usize> = (0..n_types).map(|t| if n_types == nodes { t } else { t * per_type }).collect();
    let busy: Vec<f64> = firsts.iter().map(|&i| j.network.busy[i]).collect();
    let mut bpa = Vec::with_capacity(n_types * r);
    for &i in &firsts {
        bpa.extend_from_slice(&j.network.busy_per_attempt[i * r..(i + 1) * r]);
    }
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
