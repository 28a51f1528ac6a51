//! The result of `etde evolve` as a value, its HDF5 layout and its table.

use super::H5Writer;
use crate::config::{DeliverySource, EvolveJob, NetworkChoice};
use crate::error::EtdeError;
use crate::evolution::{ErrorEstimate, EvolutionResult};
use crate::joint::JointSolution;
use crate::markov::IdleDistribution;
use std::io::Write;

/// Everything `etde evolve` produces.
#[derive(Debug, Clone)]
pub struct EvolveOutput {
    /// The validated job.
    pub job: EvolveJob,
    /// The evolution.
    pub result: EvolutionResult,
    /// Its error estimate.
    pub estimate: ErrorEstimate,
    /// `π(I, d)`.
    pub idle: IdleDistribution,
    /// The network fixed point, when the job gave a CSMA network.
    pub joint: Option<JointSolution>,
}

/// Write the documented layout (README "HDF5 layout").
pub fn write_evolve(w: &H5Writer, out: &EvolveOutput) -> Result<(), EtdeError> {
    let r = &out.result;
    let e = &out.estimate;
    let pb = &out.job.problem;
    w.f64_1d(
        "/evolution/p_event",
        &r.p_event,
        "1",
        "p_gamma,d = P(|x| > Delta_d) for x ~ phi_{d-1}; index i holds d = i + 1, d = 1..D",
    )?;
    w.f64_1d(
        "/evolution/p_event_error_estimate",
        &e.p_event,
        "1",
        "absolute error estimate of p_event: |base - refined run| + bound on mass outside the grid; d = 1..D",
    )?;
    w.f64_1d(
        "/evolution/variance_predicted",
        &r.variance_predicted,
        "state^2",
        "tr Cov phi_d, the predicted-error variance; d = 0..D",
    )?;
    let var_abs: Vec<f64> = e
        .variance_relative
        .iter()
        .zip(&r.variance_predicted)
        .map(|(rel, v)| rel * v)
        .collect();
    w.f64_1d(
        "/evolution/variance_predicted_error_estimate",
        &var_abs,
        "state^2",
        "absolute error estimate of variance_predicted (|base - refined run|); d = 0..D",
    )?;
    w.f64_1d(
        "/evolution/variance_bound",
        &r.variance_bound,
        "state^2",
        "tr P_hat_d of the majorizing Gaussian, P_hat_d = rho(A)^2 P_hat_{d-1} + Sigma_w, P_hat_0 = Sigma_w; d = 0..D",
    )?;
    w.f64_1d("/evolution/mean", &r.mean, "state", "mean of phi_d; d = 0..D")?;
    w.f64_1d(
        "/evolution/mass_outside_grid_bound",
        &r.mass_outside_bound,
        "1",
        "upper bound on the mass of phi_d outside its grid cell [-L_d, L_d): erfc(L_d / sqrt(2 P_hat_d)) by majorization; d = 0..D",
    )?;
    let pts: Vec<u64> = r.densities.iter().map(|d| d.grid.n() as u64).collect();
    w.u64_1d(
        "/evolution/grid_points",
        &pts,
        "1",
        "grid points of phi_d; d = 0..D",
    )?;
    w.f64_1d(
        "/thresholds/delta",
        &pb.thresholds,
        "state",
        "thresholds Delta_d used; d = 1..D",
    )?;
    w.f64_1d(
        "/markov/pi_idle",
        &out.idle.pi_idle,
        "1",
        "pi(I,d), normalised over all d >= 0 with a geometric tail beyond D (see tail_mass); d = 0..D",
    )?;
    w.f64_scalar(
        "/markov/tail_mass",
        out.idle.tail_mass,
        "1",
        "sum of pi(I,d) over d > D, geometric continuation with ratio 1 - p_gamma,D s",
    )?;
    w.f64_scalar(
        "/markov/tail_ratio",
        out.idle.tail_ratio,
        "1",
        "ratio 1 - p_gamma,D s of the geometric tail",
    )?;
    if out.joint.is_none() {
        w.f64_1d(
            "/network/delivery",
            &[pb.delivery],
            "1",
            "delivery probability s per loop (given)",
        )?;
    }
    write_network_extras(w, out)?;
    w.f64_1d(
        "/network/reliability",
        &[out.idle.pi_idle[0]],
        "1",
        "reliability Pr(delta = 1) = pi(I,0) per loop",
    )?;
    for (d, den) in r.densities.iter().enumerate() {
        let g = format!("/density/d_{d}");
        let x = den.grid.points();
        w.f64_1d(
            &format!("{g}/x"),
            &x,
            "state",
            &format!("grid of phi_{d} (spacing {:e})", den.grid.h()),
        )?;
        w.f64_1d(
            &format!("{g}/phi"),
            &den.values,
            "1/state",
            &format!("phi_{d}, the predicted-error density"),
        )?;
        if d >= 1 {
            let prev = &r.densities[d - 1];
            let delta = pb.thresholds[d - 1];
            let p = r.p_event[d - 1];
            let xp = prev.grid.points();
            let non: Vec<f64> = xp
                .iter()
                .zip(&prev.values)
                .map(|(x, v)| if x.abs() <= delta { v / (1.0 - p) } else { 0.0 })
                .collect();
            let ev: Vec<f64> = xp
                .iter()
                .zip(&prev.values)
                .map(|(x, v)| if x.abs() > delta && p > 0.0 { v / p } else { 0.0 })
                .collect();
            w.f64_1d(
                &format!("{g}/x_cut"),
                &xp,
                "state",
                &format!("grid of phi_{} (where the cut at Delta_{d} acts)", d - 1),
            )?;
            w.f64_1d(
                &format!("{g}/phi_nonevent"),
                &non,
                "1/state",
                &format!("phi(N,{d}) = phi_{} 1(|x| <= Delta_{d}) / q_gamma,{d}", d - 1),
            )?;
            w.f64_1d(
                &format!("{g}/phi_event"),
                &ev,
                "1/state",
                &format!("phi(E,{d}) = phi_{} 1(|x| > Delta_{d}) / p_gamma,{d}", d - 1),
            )?;
        }
    }
    Ok(())
}

/// The human-readable table on stdout.
pub fn print_evolve_table(out: &EvolveOutput, mut to: impl Write) -> std::io::Result<()> {
    let pb = &out.job.problem;
    let src = match &out.job.network {
        NetworkChoice::Csma { csma, nodes } => {
            let j = out
                .joint
                .as_ref()
                .map(|j| {
                    format!(
                        "{} after {} iterations, residual {:.1e}",
                        j.report.reason, j.report.iterations, j.report.residual
                    )
                })
                .unwrap_or_default();
            format!(
                "network fixed point, M = {nodes}, R = {}, model {:?}: {j}",
                csma.attempts(),
                csma.model
            )
        }
        NetworkChoice::Fixed { source, .. } => match *source {
            DeliverySource::Delivery => "given".to_string(),
            DeliverySource::Busy { busy, persistence } => {
                format!("persistence {persistence} x (1 - busy {busy})")
            }
        },
    };
    writeln!(
        to,
        "A = {}, noise_cov = {}, delivery s = {} ({src}), D = {}",
        pb.a,
        pb.noise_var,
        pb.delivery,
        pb.delays()
    )?;
    writeln!(
        to,
        "{:>3} {:>10} {:>19} {:>9} {:>19} {:>9} {:>14} {:>12}",
        "d", "Delta_d", "p_event", "+-", "variance_predicted", "rel +-", "variance_bound", "pi_idle"
    )?;
    let r = &out.result;
    for d in 0..=pb.delays() {
        let (delta, p, pe) = if d == 0 {
            ("-".to_string(), "-".to_string(), "-".to_string())
        } else {
            (
                format!("{:.6}", pb.thresholds[d - 1]),
                format!("{:.15}", r.p_event[d - 1]),
                format!("{:.1e}", out.estimate.p_event[d - 1]),
            )
        };
        writeln!(
            to,
            "{:>3} {:>10} {:>19} {:>9} {:>19.12} {:>9.1e} {:>14.6} {:>12.6e}",
            d,
            delta,
            p,
            pe,
            r.variance_predicted[d],
            out.estimate.variance_relative[d],
            r.variance_bound[d],
            out.idle.pi_idle[d]
        )?;
    }
    writeln!(
        to,
        "tail beyond D: sum pi(I,d>D) = {:.3e} (ratio {:.6}); reliability pi(I,0) = {:.12}",
        out.idle.tail_mass, out.idle.tail_ratio, out.idle.pi_idle[0]
    )?;
    writeln!(
        to,
        "largest error estimates: p_event {:.1e}, relative variance {:.1e}; mass outside grids <= {:.1e}",
        out.estimate.max_p_event(),
        out.estimate.max_variance_relative(),
        r.mass_outside_bound.iter().copied().fold(0.0, f64::max)
    )
}

fn write_network_extras(w: &H5Writer, out: &EvolveOutput) -> Result<(), EtdeError> {
    match (&out.job.network, &out.joint) {
        (
            NetworkChoice::Fixed {
                source: DeliverySource::Busy { busy, persistence },
                ..
            },
            _,
        ) => {
            w.f64_1d(
                "/network/busy",
                &[*busy],
                "1",
                "busy probability p per loop (given); s = persistence (1 - p)",
            )?;
            w.f64_1d(
                "/network/persistence",
                &[*persistence],
                "1",
                "persistence p_alpha per loop (given)",
            )?;
        }
        (NetworkChoice::Csma { csma, nodes }, Some(j)) => {
            super::write_joint(w, "/network", csma, *nodes, j)?;
        }
        _ => {}
    }
    Ok(())
}
