//! The HDF5 layout and the stdout table of `etde evolve`.

use super::network_out::write_network_summary;
use super::H5Writer;
use crate::config::{DeliverySource, NetworkChoice};
use crate::engine::scalar::EvolutionResult;
use crate::error::EtdeError;
use crate::runs::{EvolveOutput, LoopEvolution};
use std::io::Write;

/// Write the documented layout (`docs/guide/src/hdf5.md`). With `[[systems]]`
/// the per-loop datasets go under `/loop_k/`.
pub(crate) fn write_evolve(w: &H5Writer, out: &EvolveOutput) -> Result<(), EtdeError> {
    for (k, lp) in out.loops.iter().enumerate() {
        let p = if out.job.heterogeneous { format!("/loop_{}", k + 1) } else { String::new() };
        write_loop(w, &p, lp)?;
        super::write_stability(w, &p, &lp.stability)?;
        let model = out.job.network.model();
        super::coupled_out::write_coupled_of(w, &p, lp, model)?;
    }
    let per_loop: Vec<(f64, f64)> =
        out.loops.iter().map(|l| (l.problem.delivery, l.idle.pi_idle[0])).collect();
    write_network_summary(w, &out.job.network, out.joint.as_ref(), out.job.heterogeneous, &per_loop)
}

fn write_loop(w: &H5Writer, p: &str, lp: &LoopEvolution) -> Result<(), EtdeError> {
    write_evolution_moments(w, p, lp)?;
    super::write_horizon(w, p, &lp.horizon, lp.auto, lp.reliability_error)?;
    write_evolution_flags(w, p, &lp.result)?;
    write_markov(w, p, lp)?;
    write_densities(w, p, lp)
}

/// `evolution/*`: event probabilities, moments, their error estimates and the grids.
fn write_evolution_moments(w: &H5Writer, p: &str, lp: &LoopEvolution) -> Result<(), EtdeError> {
    let (r, e) = (&lp.result, &lp.estimate);
    w.f64_1d(
        &format!("{p}/evolution/p_event"),
        &r.p_event,
        "1",
        "p_gamma,d = P(|x| > Delta_d) for x ~ phi_{d-1}; index i holds d = i + 1, d = 1..D",
    )?;
    w.f64_1d(
        &format!("{p}/evolution/p_event_error_estimate"),
        &e.p_event,
        "1",
        "absolute error estimate of p_event: |base - refined run| + bound on mass outside the grid; d = 1..D",
    )?;
    w.f64_1d(
        &format!("{p}/evolution/variance_predicted"),
        &r.variance_predicted,
        "state^2",
        "tr Cov phi_d, the predicted-error variance; d = 0..D",
    )?;
    let var_abs: Vec<f64> =
        e.variance_relative.iter().zip(&r.variance_predicted).map(|(rel, v)| rel * v).collect();
    w.f64_1d(
        &format!("{p}/evolution/variance_predicted_error_estimate"),
        &var_abs,
        "state^2",
        "absolute error estimate of variance_predicted (|base - refined run|); d = 0..D",
    )?;
    write_variance_bound(w, p, r)?;
    w.f64_1d(&format!("{p}/evolution/mean"), &r.mean, "state", "mean of phi_d; d = 0..D")?;
    w.f64_1d(
        &format!("{p}/evolution/mass_outside_grid_bound"),
        &r.mass_outside_bound,
        "1",
        "upper bound on the mass of phi_d outside its grid cell [-L_d, L_d): erfc(L_d / sqrt(2 P_hat_d)) by majorization; d = 0..D",
    )?;
    let pts: Vec<u64> = r.grid_points.iter().map(|&n| n as u64).collect();
    w.u64_1d(&format!("{p}/evolution/grid_points"), &pts, "1", "grid points of phi_d; d = 0..D")?;
    w.f64_1d(
        &format!("{p}/evolution/resolved_radius"),
        &r.resolved_radius,
        "state",
        "radius up to which the stored samples are phi_d: the grid half-width, or the resolved window of \
         long horizons with |A| > 1 (beyond it the samples are tapered; mean and variance stay exact); d = 0..D",
    )
}

/// `evolution/p_event_relative` and `evolution/threshold_clipped`.
fn write_evolution_flags(w: &H5Writer, p: &str, r: &EvolutionResult) -> Result<(), EtdeError> {
    let relative: Vec<u8> = r.p_event_relative.iter().map(|&b| u8::from(b)).collect();
    w.u8_1d(
        &format!("{p}/evolution/p_event_relative"),
        &relative,
        "1",
        "1 where p_event (below 1e-4) came from the Gaussian-mixture tail, accurate in relative terms; \
         0 where it came from the grid (absolute accuracy ~1e-16); d = 1..D",
    )?;
    let clipped: Vec<u8> = r.steps.iter().map(|st| u8::from(st.clipped)).collect();
    w.u8_1d(
        &format!("{p}/evolution/threshold_clipped"),
        &clipped,
        "1",
        "1 where Delta_d lay beyond the grid cell of phi_{d-1} and was clipped to it (p_event is then the mass \
         outside the cell, exact to mass_outside_grid_bound; a warning is printed); d = 1..D",
    )
}

/// `thresholds/delta` and `markov/*`: the idle chain.
fn write_markov(w: &H5Writer, p: &str, lp: &LoopEvolution) -> Result<(), EtdeError> {
    w.f64_1d(
        &format!("{p}/thresholds/delta"),
        &lp.problem.thresholds,
        "state",
        "thresholds Delta_d used; d = 1..D",
    )?;
    w.f64_1d(
        &format!("{p}/markov/pi_idle"),
        &lp.idle.pi_idle,
        "1",
        "pi(I,d), normalised over all d >= 0 with a geometric tail beyond D (see tail_mass); d = 0..D",
    )?;
    w.f64_scalar(
        &format!("{p}/markov/tail_mass"),
        lp.idle.tail_mass,
        "1",
        "sum of pi(I,d) over d > D, geometric continuation with ratio 1 - p_gamma,D s",
    )?;
    w.f64_scalar(
        &format!("{p}/markov/tail_ratio"),
        lp.idle.tail_ratio,
        "1",
        "ratio 1 - p_gamma,D s of the geometric tail (rounds to 1 below 1e-16: see tail_rate)",
    )?;
    w.f64_scalar(
        &format!("{p}/markov/tail_rate"),
        lp.idle.tail_rate,
        "1",
        "rate p_gamma,D s of the geometric tail (the exact complement of tail_ratio)",
    )?;
    write_distortion_after_update(w, p, lp.distortion_after_update.as_ref())
}

/// `markov/distortion_after_update` and its error estimate (absent when
/// the tail beyond the horizon is not decided).
pub(crate) fn write_distortion_after_update(
    w: &H5Writer,
    p: &str,
    d: Option<&crate::engine::scalar::HorizonValue>,
) -> Result<(), EtdeError> {
    let Some(d) = d else { return Ok(()) };
    w.f64_scalar(
        &format!("{p}/markov/distortion_after_update"),
        d.value,
        "state^2",
        "time-average squared error after the update (0 in a period whose update is delivered): \
         sum_d pi(I,d) [(1 - s) E_d x^2 + s (integral of x^2 phi_d over |x| <= Delta_(d+1))]; expected_variance = A^2 distortion_after_update + noise_cov",
    )?;
    w.f64_scalar(
        &format!("{p}/markov/distortion_after_update_error_estimate"),
        d.error,
        "state^2",
        "error estimate of distortion_after_update: horizon error + |base - refined run| + rounding floor",
    )
}

/// One line with both distortions (before and after the update).
pub(crate) fn print_distortion(
    pre: Option<crate::engine::scalar::HorizonValue>,
    after: Option<crate::engine::scalar::HorizonValue>,
    mut to: impl Write,
) -> std::io::Result<()> {
    let text = |v: Option<crate::engine::scalar::HorizonValue>| match v {
        Some(v) => format!("{} +- {:.1e}", super::num(v.value, 10), v.error),
        None => "not settled".to_string(),
    };
    writeln!(to, "  distortion: before the update {}, after the update {}", text(pre), text(after))
}

/// `density/d_*`: the stored densities and, after a cut, their event and non-event pieces.
fn write_densities(w: &H5Writer, p: &str, lp: &LoopEvolution) -> Result<(), EtdeError> {
    let (r, pb) = (&lp.result, &lp.problem);
    for (&d, den) in r.density_delays.iter().zip(&r.densities) {
        let g = format!("{p}/density/d_{d}");
        w.f64_1d(
            &format!("{g}/x"),
            &den.grid.points(),
            "state",
            &format!("grid of phi_{d} (spacing {:e})", den.grid.h()),
        )?;
        w.f64_1d(
            &format!("{g}/phi"),
            &den.values,
            "1/state",
            &format!("phi_{d}, the predicted-error density"),
        )?;
        if let Some(prev) = d.checked_sub(1).and_then(|k| r.density(k)) {
            let delta = pb.thresholds[d - 1];
            let pe = r.p_event[d - 1];
            let xp = prev.grid.points();
            let piece = |inside: bool, mass: f64| -> Vec<f64> {
                xp.iter()
                    .zip(&prev.values)
                    .map(|(x, v)| if (x.abs() <= delta) == inside && mass > 0.0 { v / mass } else { 0.0 })
                    .collect()
            };
            w.f64_1d(
                &format!("{g}/x_cut"),
                &xp,
                "state",
                &format!("grid of phi_{} (where the cut at Delta_{d} acts)", d - 1),
            )?;
            w.f64_1d(
                &format!("{g}/phi_nonevent"),
                &piece(true, 1.0 - pe),
                "1/state",
                &format!("phi(N,{d}) = phi_{} 1(|x| <= Delta_{d}) / q_gamma,{d}", d - 1),
            )?;
            w.f64_1d(
                &format!("{g}/phi_event"),
                &piece(false, pe),
                "1/state",
                &format!("phi(E,{d}) = phi_{} 1(|x| > Delta_{d}) / p_gamma,{d}", d - 1),
            )?;
        }
    }
    Ok(())
}

/// The human-readable table on stdout.
pub(crate) fn print_evolve_table(out: &EvolveOutput, mut to: impl Write) -> std::io::Result<()> {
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
            format!("network fixed point, M = {nodes}, R = {}, model {:?}: {j}", csma.attempts(), csma.model)
        }
        NetworkChoice::Fixed { source: DeliverySource::Delivery, .. } => "given".to_string(),
        NetworkChoice::Fixed { source: DeliverySource::Busy { busy, persistence }, .. } => {
            format!("persistence {persistence} x (1 - busy {busy})")
        }
    };
    for (k, lp) in out.loops.iter().enumerate() {
        let (pb, r, est) = (&lp.problem, &lp.result, &lp.estimate);
        if out.job.heterogeneous {
            write!(to, "loop {}: ", k + 1)?;
        }
        writeln!(
            to,
            "A = {}, noise_cov = {}, delivery s = {} ({src}), D = {}",
            crate::error::short(pb.a),
            crate::error::short(pb.noise_var),
            pb.delivery,
            pb.delays()
        )?;
        writeln!(
            to,
            "{:>3} {:>10} {:>19} {:>9} {:>19} {:>9} {:>14} {:>12}",
            "d", "Delta_d", "p_event", "+-", "variance_predicted", "rel +-", "variance_bound", "pi_idle"
        )?;
        for d in super::table_rows(pb.delays()) {
            let Some(d) = d else {
                writeln!(to, "{:>3}", "...")?;
                continue;
            };
            let (delta, p, pe) = if d == 0 {
                ("-".to_string(), "-".to_string(), "-".to_string())
            } else {
                (
                    super::num(pb.thresholds[d - 1], 6),
                    super::num(r.p_event[d - 1], 15),
                    format!("{:.1e}", est.p_event[d - 1]),
                )
            };
            writeln!(
                to,
                "{:>3} {:>10} {:>19} {:>9} {:>19} {:>9.1e} {:>14} {:>12.6e}",
                d,
                delta,
                p,
                pe,
                super::num(r.variance_predicted[d], 12),
                est.variance_relative[d],
                super::num(r.variance_bound[d], 6),
                lp.idle.pi_idle[d]
            )?;
        }
        writeln!(
            to,
            "tail beyond D: sum pi(I,d>D) = {:.3e} (ratio {:.6}); reliability pi(I,0) = {:.12} +- {:.1e}",
            lp.idle.tail_mass, lp.idle.tail_ratio, lp.idle.pi_idle[0], lp.reliability_error
        )?;
        super::print_horizon(&lp.horizon, lp.auto, &mut to)?;
        writeln!(
            to,
            "largest error estimates: p_event {:.1e}, relative variance {:.1e}; mass outside grids <= {:.1e}",
            est.max_p_event(),
            est.max_variance_relative(),
            crate::reduce::max_nan(r.mass_outside_bound.iter().copied())
        )?;
        super::coupled_out::print_verdicts(lp, out.job.network.model(), &mut to)?;
    }
    Ok(())
}

/// `/evolution/variance_bound` (saturated at f64::MAX where P̂_d exceeds
/// f64, as its description then says) and `/evolution/variance_bound_log10`
/// (always finite); `evolve` and `thresholds` both write them.
pub(crate) fn write_variance_bound(w: &H5Writer, p: &str, r: &EvolutionResult) -> Result<(), EtdeError> {
    let saturated = match r.variance_bound.iter().position(|v| *v >= f64::MAX) {
        Some(d) => format!(
            "; entries d >= {d} exceed f64 and are stored saturated as f64::MAX = 1.7976931348623157e308 \
             (exact values in variance_bound_log10)"
        ),
        None => String::new(),
    };
    w.f64_1d(
        &format!("{p}/evolution/variance_bound"),
        &r.variance_bound,
        "state^2",
        &format!(
            "tr P_hat_d of the majorizing Gaussian, P_hat_d = rho(A)^2 P_hat_{{d-1}} + Sigma_w, P_hat_0 = Sigma_w; \
             d = 0..D{saturated}"
        ),
    )?;
    w.f64_1d(
        &format!("{p}/evolution/variance_bound_log10"),
        &r.variance_bound_log10,
        "log10(state^2)",
        "log10 tr P_hat_d (finite where P_hat_d exceeds f64); d = 0..D",
    )?;
    if let Some(d) = r.stationary_from {
        w.u64_1d(
            &format!("{p}/evolution/stationary_from"),
            &[d as u64],
            "delay",
            "the evolution was stationary (inputs constant, grid fixed, p_event, variance and mean unchanged to \
             16 eps for 8 steps) and delays d >= this value repeat its last step",
        )?;
    }
    Ok(())
}
