//! HDF5, CSV and stdout of `etde thresholds`.

use super::network_out::write_network_summary;
use super::H5Writer;
use crate::config::NetworkChoice;
use crate::error::EtdeError;
use crate::runs::ThresholdsOutput;
use std::io::Write;
use std::path::Path;

fn prefix(out: &ThresholdsOutput, k: usize) -> String {
    if out.job.heterogeneous {
        format!("/loop_{}", k + 1)
    } else {
        String::new()
    }
}

/// Write the documented layout.
pub(crate) fn write_thresholds(w: &H5Writer, out: &ThresholdsOutput) -> Result<(), EtdeError> {
    for (k, lt) in out.loops.iter().enumerate() {
        let p = prefix(out, k);
        let r = &lt.result;
        let targets = &out.loops[k].targets;
        w.f64_1d(&format!("{p}/thresholds/delta"), &r.thresholds, "state", "thresholds Delta_d; d = 1..D")?;
        w.f64_1d(
            &format!("{p}/thresholds/delta_error_estimate"),
            &lt.delta_error,
            "state",
            "|Delta_d - Delta_d of a refined run|; d = 1..D",
        )?;
        w.f64_1d(
            &format!("{p}/thresholds/p_event"),
            &r.p_event,
            "1",
            "achieved p_gamma,d = P(|x| > Delta_d), x ~ phi_{d-1}; d = 1..D",
        )?;
        w.f64_1d(
            &format!("{p}/thresholds/p_event_target"),
            targets,
            "1",
            "policy targets p_gamma,d; d = 1..D",
        )?;
        w.f64_1d(&format!("{p}/evolution/p_event"), &r.p_event, "1", "p_gamma,d; d = 1..D")?;
        w.f64_1d(
            &format!("{p}/evolution/variance_predicted"),
            &r.variance_predicted,
            "state^2",
            "tr Cov phi_d; d = 0..D",
        )?;
        super::evolve_out::write_variance_bound(w, &p, r)?;
        w.f64_1d(
            &format!("{p}/markov/pi_idle"),
            &lt.idle.pi_idle,
            "1",
            "pi(I,d), normalised over all d >= 0 with a geometric tail beyond D; d = 0..D",
        )?;
        w.f64_scalar(&format!("{p}/markov/tail_mass"), lt.idle.tail_mass, "1", "sum of pi(I,d) over d > D")?;
        super::evolve_out::write_distortion_after_update(w, &p, lt.distortion_after_update.as_ref())?;
        super::coupled_out::write_coupled_of(w, &p, lt, out.job.network.model())?;
        if let Some(rate) = &lt.rate {
            write_rate(w, &p, rate)?;
        }
        super::write_horizon(w, &p, &lt.horizon, out.job.auto, lt.reliability_error)?;
        super::write_stability(w, &p, &lt.stability)?;
    }
    let per_loop: Vec<(f64, f64)> = out.loops.iter().map(|l| (l.delivery, l.idle.pi_idle[0])).collect();
    write_network_summary(w, &out.job.network, out.joint.as_ref(), out.job.heterogeneous, &per_loop)
}

/// `thresholds/rate*` of a `kind = "rate"` loop.
fn write_rate(w: &H5Writer, p: &str, r: &crate::runs::RateFigures) -> Result<(), EtdeError> {
    w.f64_scalar(
        &format!("{p}/thresholds/rate"),
        r.achieved,
        "1/period",
        "achieved long-run rate of policy.rate_of (events: sum_d pi(I,d) p_gamma,d+1 = pi(I,0)/s; deliveries: pi(I,0))",
    )?;
    w.f64_scalar(
        &format!("{p}/thresholds/rate_error_estimate"),
        r.error,
        "1/period",
        "error estimate of thresholds/rate: |base - refined run| + horizon error + |rate - target| + rounding floor",
    )?;
    w.f64_scalar(&format!("{p}/thresholds/rate_target"), r.target, "1/period", "policy.rate = alpha")?;
    w.f64_scalar(
        &format!("{p}/thresholds/event_rate"),
        r.event_rate,
        "1/period",
        "achieved event (transmission attempt) rate tau = pi(I,0)/s",
    )?;
    w.f64_scalar(
        &format!("{p}/thresholds/delivery_rate"),
        r.delivery_rate,
        "1/period",
        "achieved delivery rate pi(I,0) = s tau",
    )?;
    w.f64_scalar(
        &format!("{p}/thresholds/rate_slope"),
        r.slope,
        "1/(period state)",
        "d tau / d Delta at the threshold (a secant of the root-find; it turns rate errors into Delta errors)",
    )?;
    w.group_attr(&format!("{p}/thresholds"), "rate_of", r.of.name())
}

/// Write the Δ_d table as CSV to `path` (the run's [`super::OutputSet`]
/// gives a temporary name and renames it with the other outputs).
pub(crate) fn write_thresholds_csv(path: &Path, out: &ThresholdsOutput) -> Result<(), EtdeError> {
    let err = |e: std::io::Error| EtdeError::Output { path: path.display().to_string(), msg: e.to_string() };
    let mut text =
        String::from("loop,d,delta,delta_error_estimate,p_event_target,p_event_achieved,pi_idle\n");
    for (k, lt) in out.loops.iter().enumerate() {
        for d in 1..=lt.result.thresholds.len() {
            text.push_str(&format!(
                "{},{},{:.17e},{:.3e},{:.17e},{:.17e},{:.17e}\n",
                k + 1,
                d,
                lt.result.thresholds[d - 1],
                lt.delta_error[d - 1],
                out.loops[k].targets[d - 1],
                lt.result.p_event[d - 1],
                lt.idle.pi_idle[d]
            ));
        }
    }
    std::fs::write(path, text).map_err(err)
}

/// The table on stdout.
pub(crate) fn print_thresholds_table(out: &ThresholdsOutput, mut to: impl Write) -> std::io::Result<()> {
    match (&out.job.network, &out.joint) {
        (NetworkChoice::Csma { csma, nodes }, Some(j)) => writeln!(
            to,
            "network: M = {nodes}, R = {}, persistence {:?}, model {:?}; fixed point {} after {} iterations (residual {:.1e})",
            csma.attempts(),
            csma.persistence.first().copied().unwrap_or(f64::NAN),
            csma.model,
            j.report.reason,
            j.report.iterations,
            j.report.residual
        )?,
        _ => writeln!(to, "network: fixed delivery probability")?,
    }
    for (k, lt) in out.loops.iter().enumerate() {
        let l = &out.job.loops[k];
        writeln!(
            to,
            "loop {}: A = {}, noise_cov = {}, policy {:?}; delivery s = {:.12}{}, reliability pi(I,0) = {:.12}",
            k + 1,
            crate::error::short(l.a),
            crate::error::short(l.noise_var),
            l.policy,
            lt.delivery,
            busy_text(crate::runs::loop_busy(&out.job, out.joint.as_ref(), k)),
            lt.idle.pi_idle[0]
        )?;
        writeln!(to, "  reliability error estimate {:.1e}", lt.reliability_error)?;
        if let Some(r) = &lt.rate {
            writeln!(
                to,
                "  rate policy: Delta = {} +- {:.1e} for {} rate {} (achieved {} +- {:.1e}; events {}, deliveries {}; {} evolutions)",
                super::num(lt.result.thresholds.first().copied().unwrap_or(f64::NAN), 15),
                lt.delta_error.first().copied().unwrap_or(f64::NAN),
                r.of.name(),
                r.target,
                super::num(r.achieved, 15),
                r.error,
                super::num(r.event_rate, 12),
                super::num(r.delivery_rate, 12),
                r.evaluations
            )?;
            super::evolve_out::print_distortion(
                lt.horizon.expected_variance,
                lt.distortion_after_update,
                &mut to,
            )?;
        }
        super::print_horizon(&lt.horizon, out.job.auto, &mut to)?;
        writeln!(
            to,
            "{:>3} {:>20} {:>9} {:>18} {:>10} {:>13}",
            "d", "Delta_d", "+-", "p_event achieved", "|ach-tgt|", "pi_idle"
        )?;
        for d in super::table_rows(lt.result.thresholds.len()) {
            let d = match d {
                Some(0) => continue,
                Some(d) => d,
                None => {
                    writeln!(to, "{:>3}", "...")?;
                    continue;
                }
            };
            writeln!(
                to,
                "{:>3} {:>20} {:>9.1e} {:>18} {:>10} {:>13.6e}",
                d,
                super::num(lt.result.thresholds[d - 1], 15),
                lt.delta_error[d - 1],
                super::num(lt.result.p_event[d - 1], 15),
                match (lt.result.p_event[d - 1] - lt.targets[d - 1]).abs() {
                    gap if gap.is_finite() => format!("{gap:.1e}"),
                    // kind = "rate": one threshold, no target per delay.
                    _ => "-".to_string(),
                },
                lt.idle.pi_idle[d]
            )?;
        }
        super::coupled_out::print_verdicts(lt, out.job.network.model(), &mut to)?;
    }
    Ok(())
}

/// The busy probability in words: a probability where it is one, the
/// paper's aggregate named as such where it leaves `[0, 1]` (with more than
/// one attempt it is not a probability), nothing for a fixed delivery.
fn busy_text(busy: Option<f64>) -> String {
    match busy {
        Some(p) if (0.0..=1.0).contains(&p) => format!(", busy p = {p:.12}"),
        Some(p) if p.is_finite() => {
            format!(", the paper's busy aggregate = {p:.6} (not a probability with more than one attempt)")
        }
        _ => String::new(),
    }
}
