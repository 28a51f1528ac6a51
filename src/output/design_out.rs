//! HDF5 and stdout of `etde design`.

use super::H5Writer;
use crate::design::{DesignOutput, Verified};
use crate::error::EtdeError;
use crate::model::certificate::CertificateStatus;
use std::io::Write;

fn write_verified(w: &H5Writer, g: &str, v: &Verified) -> Result<(), EtdeError> {
    w.f64_scalar(
        &format!("{g}/total_variance"),
        v.total_variance.0,
        "state^2",
        "simulated Σ_j M_j E‖x − x̂^s‖²_j",
    )?;
    w.f64_scalar(
        &format!("{g}/total_variance_se"),
        v.total_variance.1,
        "state^2",
        "its standard error (types independent)",
    )?;
    w.u8_1d(
        &format!("{g}/settled"),
        &[u8::from(v.settled)],
        "1",
        "1 when every loop type's simulated predicted-error second moment settled (0: verification failed)",
    )?;
    if !v.settled {
        w.group_attr(g, "unsettled", &v.unsettled)?;
    }
    w.f64_scalar(&format!("{g}/worst_reliability"), v.worst_reliability.0, "1", "simulated min_j π_j(I,0)")?;
    w.f64_scalar(&format!("{g}/worst_reliability_se"), v.worst_reliability.1, "1", "its standard error")?;
    let t = &v.sim.result.types;
    w.f64_1d(
        &format!("{g}/variance"),
        &t.iter().map(|x| x.pred2.value).collect::<Vec<_>>(),
        "state^2",
        "simulated E‖x − x̂^s‖² per loop type",
    )?;
    w.f64_1d(
        &format!("{g}/variance_se"),
        &t.iter().map(|x| x.pred2.se).collect::<Vec<_>>(),
        "state^2",
        "standard error",
    )?;
    w.f64_1d(
        &format!("{g}/reliability"),
        &t.iter().map(|x| x.reliability.value).collect::<Vec<_>>(),
        "1",
        "simulated π(I,0) per loop type",
    )?;
    w.f64_1d(
        &format!("{g}/reliability_se"),
        &t.iter().map(|x| x.reliability.se).collect::<Vec<_>>(),
        "1",
        "standard error",
    )?;
    Ok(())
}

/// Write `/design/*` and the chosen design's thresholds as `etde thresholds` writes them.
pub(crate) fn write_design(w: &H5Writer, out: &DesignOutput) -> Result<(), EtdeError> {
    write_design_summary(w, out)?;
    write_design_reference(w, out)?;
    write_landscape(w, out)?;
    write_verify(w, out)?;
    write_calibration(w, out)?;
    super::write_thresholds(w, &out.thresholds)
}

/// `/design/*`: the variables, the chosen values, the objective and the
/// designed point's predictions and certificate.
fn write_design_summary(w: &H5Writer, out: &DesignOutput) -> Result<(), EtdeError> {
    let pb = &out.problem;
    let r = &out.result;
    let keys: Vec<&str> = pb.variables.iter().map(|v| v.key.as_str()).collect();
    w.group_attr("design", "variables", &keys.join(", "))?;
    w.group_attr("design", "objective", pb.objective.name())?;
    w.group_attr("design", "stop_reason", &r.stop.name())?;
    w.group_attr("design", "binding", &r.binding.join(", "))?;
    w.f64_1d(
        "design/values",
        &r.x,
        "1",
        "the chosen value of each decision variable (see the variables attribute)",
    )?;
    w.f64_1d("design/lower", &pb.variables.iter().map(|v| v.lower).collect::<Vec<_>>(), "1", "lower bounds")?;
    w.f64_1d("design/upper", &pb.variables.iter().map(|v| v.upper).collect::<Vec<_>>(), "1", "upper bounds")?;
    w.f64_scalar("design/objective", r.eval.value, "1", "the objective at the design (state^2 for variances, 1 for reliability, events/period for the event rate)")?;
    w.u64_1d("design/iterations", &[r.iterations], "1", "Nelder–Mead iterations of the best start")?;
    w.u64_1d("design/evaluations", &[r.evaluations as u64], "1", "objective evaluations in all")?;
    w.f64_1d(
        "design/sensitivity_minus",
        &r.sensitivity.iter().map(|s| s.0).collect::<Vec<_>>(),
        "1",
        "objective change for −1 % in each variable (−1 for integers)",
    )?;
    w.f64_1d(
        "design/sensitivity_plus",
        &r.sensitivity.iter().map(|s| s.1).collect::<Vec<_>>(),
        "1",
        "objective change for +1 % in each variable (+1 for integers)",
    )?;
    w.f64_1d(
        "design/variance",
        &r.eval.variance,
        "state^2",
        "predicted Σ_d π(I,d) tr Cov φ_d per loop type",
    )?;
    w.f64_1d("design/reliability", &r.eval.reliability, "1", "predicted π(I,0) per loop type")?;
    w.f64_1d("design/event_rate", &r.eval.event_rate, "1/period", "predicted τ per loop type")?;
    w.f64_1d("design/delivery", &r.eval.delivery, "1", "predicted s per loop type")?;
    write_certificate(w, "design", &r.eval)?;
    w.group_attr("design", "certified_required", if pb.certified { "true" } else { "false" })
}

/// `/design/reference/*`: the job's own (hand-picked) design, if any.
fn write_design_reference(w: &H5Writer, out: &DesignOutput) -> Result<(), EtdeError> {
    if let Some((x, e)) = &out.result.reference {
        write_certificate(w, "design/reference", e)?;
        w.f64_1d(
            "design/reference/values",
            x,
            "1",
            "the job's own values of the variables (the hand-picked design)",
        )?;
        w.f64_scalar("design/reference/objective", e.value, "1", "the objective there")?;
        w.f64_1d(
            "design/reference/variance",
            &e.variance,
            "state^2",
            "predicted expected variance per loop type",
        )?;
        w.f64_1d("design/reference/reliability", &e.reliability, "1", "predicted π(I,0) per loop type")?;
    }
    Ok(())
}

/// `/design/landscape/*`: the scanned points.
fn write_landscape(w: &H5Writer, out: &DesignOutput) -> Result<(), EtdeError> {
    let l = &out.result.landscape;
    let nc = l.points.first().map_or(0, |p| p.len());
    let flat: Vec<f64> = l.points.iter().flatten().copied().collect();
    w.f64_2d(
        "design/landscape/points",
        &flat,
        l.points.len(),
        nc,
        "1",
        "scanned values of the continuous variables, row per point",
    )?;
    w.f64_1d("design/landscape/objective", &l.value, "1", "objective per scanned point (NaN: infeasible)")?;
    w.u8_1d("design/landscape/feasible", &l.feasible, "1", "1 where every constraint holds")?;
    if let Some(g) = &l.grid {
        w.u64_1d(
            "design/landscape/grid",
            &g.iter().map(|&k| k as u64).collect::<Vec<_>>(),
            "1",
            "points per axis (row-major grid)",
        )?;
    }
    Ok(())
}

/// `/design/verify/*`: the Monte Carlo check of the designed (and reference) point.
fn write_verify(w: &H5Writer, out: &DesignOutput) -> Result<(), EtdeError> {
    if let Some((d, rf)) = &out.verify {
        write_verified(w, "design/verify/designed", d)?;
        if let Some(rf) = rf {
            write_verified(w, "design/verify/reference", rf)?;
        }
    }
    Ok(())
}

/// `/design/calibrate/*`: the simulation-calibrated thresholds, if any.
fn write_calibration(w: &H5Writer, out: &DesignOutput) -> Result<(), EtdeError> {
    if let Some((cal, v)) = &out.calibration {
        for (k, rows) in cal.delays.iter().enumerate() {
            let g = if cal.delays.len() > 1 {
                format!("design/calibrate/loop_{}", k + 1)
            } else {
                "design/calibrate".into()
            };
            let col =
                |f: &dyn Fn(&crate::design::CalibratedDelay) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
            w.f64_1d(&format!("{g}/target"), &col(&|r| r.target), "1", "target p_γ,d; d = 1..D")?;
            w.f64_1d(
                &format!("{g}/delta_designed"),
                &col(&|r| r.delta.0),
                "state",
                "designed Δ_d (exact model)",
            )?;
            w.f64_1d(&format!("{g}/delta"), &col(&|r| r.delta.1), "state", "calibrated Δ_d")?;
            w.f64_1d(
                &format!("{g}/p_event_designed"),
                &col(&|r| r.before.0),
                "1",
                "simulated p_γ,d with the designed Δ_d",
            )?;
            w.f64_1d(&format!("{g}/p_event_designed_se"), &col(&|r| r.before.1), "1", "its standard error")?;
            w.f64_1d(
                &format!("{g}/p_event"),
                &col(&|r| r.after.0),
                "1",
                "simulated p_γ,d with the calibrated Δ_d",
            )?;
            w.f64_1d(&format!("{g}/p_event_se"), &col(&|r| r.after.1), "1", "its standard error")?;
            w.u8_1d(
                &format!("{g}/steered"),
                &rows.iter().map(|r| u8::from(r.steered)).collect::<Vec<_>>(),
                "1",
                "1 where the delay had enough visits to be calibrated",
            )?;
        }
        w.u64_1d(
            "design/calibrate/rounds",
            &[cal.rounds as u64],
            "1",
            "simulations run (common random numbers)",
        )?;
        w.f64_1d(
            "design/calibrate/max_abs_z",
            &[cal.max_z.0, cal.max_z.1],
            "1",
            "largest |p̂_d − p_d| / SE over steered delays: designed, calibrated",
        )?;
        write_verified(w, "design/calibrate/simulated", v)?;
    }
    Ok(())
}

/// The table on stdout.
pub(crate) fn print_design(out: &DesignOutput, to: &mut dyn Write) -> std::io::Result<()> {
    print_design_summary(out, to)?;
    print_verify(out, to)?;
    print_calibration(out, to)
}

/// The header, the variables table and the designed (and reference) point.
fn print_design_summary(out: &DesignOutput, to: &mut dyn Write) -> std::io::Result<()> {
    let pb = &out.problem;
    let r = &out.result;
    writeln!(
        to,
        "design: objective {} ({}), stopped: {}, {} Nelder–Mead iterations, {} evaluations",
        pb.objective.name(),
        if pb.objective.maximise() { "maximised" } else { "minimised" },
        r.stop.name(),
        r.iterations,
        r.evaluations
    )?;
    writeln!(
        to,
        "{:<28} {:>12} {:>12} {:>12} {:>10} {:>12} {:>12}",
        "variable", "value", "lower", "upper", "bound", "Δobj −1%", "Δobj +1%"
    )?;
    for (i, v) in pb.variables.iter().enumerate() {
        writeln!(
            to,
            "{:<28} {:>12.6} {:>12} {:>12} {:>10} {:>12.3e} {:>12.3e}",
            v.key, r.x[i], v.lower, v.upper, r.binding[i], r.sensitivity[i].0, r.sensitivity[i].1
        )?;
    }
    let line = |to: &mut dyn Write, what: &str, e: &crate::design::Evaluation| -> std::io::Result<()> {
        writeln!(
            to,
            "{what:<10} objective {}; per loop type: variance {:?}, reliability {:?}",
            super::num(e.value, 6),
            e.variance.iter().map(|&v| super::num(v, 5)).collect::<Vec<_>>(),
            e.reliability.iter().map(|v| format!("{v:.5}")).collect::<Vec<_>>()
        )?;
        writeln!(to, "{:<10} real network: {}", "", certificate_words(e))
    };
    line(to, "designed", &r.eval)?;
    if let Some((x, e)) = &r.reference {
        writeln!(to, "reference: the job's own values {x:?}")?;
        line(to, "reference", e)?;
    }
    Ok(())
}

/// The Monte Carlo check of the designed (and reference) point.
fn print_verify(out: &DesignOutput, to: &mut dyn Write) -> std::io::Result<()> {
    if let Some((d, rf)) = &out.verify {
        writeln!(to, "verify (Monte Carlo of the real network, ± one SE):")?;
        let show = |to: &mut dyn Write, what: &str, v: &Verified| {
            if v.settled {
                writeln!(
                    to,
                    "  {what:<10} total variance {}, worst reliability {:.5} ± {:.5}",
                    super::simulate_out::pm_of(v.total_variance.0, v.total_variance.1),
                    v.worst_reliability.0,
                    v.worst_reliability.1
                )
            } else if v.too_short {
                writeln!(
                    to,
                    "  {what:<10} not verified: {}; worst reliability {:.5} ± {:.5}",
                    v.unsettled, v.worst_reliability.0, v.worst_reliability.1
                )
            } else {
                writeln!(
                    to,
                    "  {what:<10} verification FAILED: the variance does not settle ({}); worst reliability {:.5} ± {:.5}",
                    v.unsettled, v.worst_reliability.0, v.worst_reliability.1
                )
            }
        };
        show(to, "designed", d)?;
        if let Some(rf) = rf {
            show(to, "reference", rf)?;
        }
    }
    Ok(())
}

/// The calibration table.
fn print_calibration(out: &DesignOutput, to: &mut dyn Write) -> std::io::Result<()> {
    if let Some((cal, v)) = &out.calibration {
        writeln!(
            to,
            "calibrate: {} simulations, largest |z| over steered delays {:.2} → {:.2} ({})",
            cal.rounds,
            cal.max_z.0,
            cal.max_z.1,
            if cal.converged { "within 2 SE" } else { "NOT within 2 SE" }
        )?;
        for (k, rows) in cal.delays.iter().enumerate() {
            writeln!(
                to,
                "  loop type {}: {:>3} {:>9} {:>11} {:>11} {:>20} {:>20}",
                k + 1,
                "d",
                "target",
                "Δ designed",
                "Δ calibr.",
                "p̂ designed",
                "p̂ calibrated"
            )?;
            for (d, r) in rows.iter().enumerate().filter(|(_, r)| r.steered) {
                writeln!(
                    to,
                    "               {:>3} {:>9.5} {:>11.6} {:>11.6} {:>11.5} ± {:.5} {:>11.5} ± {:.5}",
                    d + 1,
                    r.target,
                    r.delta.0,
                    r.delta.1,
                    r.before.0,
                    r.before.1,
                    r.after.0,
                    r.after.1
                )?;
            }
        }
        if v.settled {
            writeln!(
                to,
                "  calibrated, simulated: total variance {}, worst reliability {:.5} ± {:.5}",
                super::simulate_out::pm_of(v.total_variance.0, v.total_variance.1),
                v.worst_reliability.0,
                v.worst_reliability.1
            )?;
        } else if v.too_short {
            writeln!(to, "  calibrated, simulated: not verified: {}", v.unsettled)?;
        } else {
            writeln!(
                to,
                "  calibrated, simulated: verification FAILED: the variance does not settle ({})",
                v.unsettled
            )?;
        }
    }
    Ok(())
}

/// The designed (or reference) point's certificate in words.
fn certificate_words(e: &crate::design::Evaluation) -> String {
    let all = e.certificate.iter().all(|c| *c == CertificateStatus::Certified);
    let r: Vec<String> = e.worst_contention_ratio.iter().map(|r| format!("{r:.6}")).collect();
    if all {
        format!("certified (worst-contention ratio r = {} < 1)", r.join(", "))
    } else {
        format!(
            "NOT certified (r = {}; stable in the paper's model only at best; verify with etde simulate)",
            r.join(", ")
        )
    }
}

fn write_certificate(w: &H5Writer, g: &str, e: &crate::design::Evaluation) -> Result<(), EtdeError> {
    w.f64_1d(
        &format!("{g}/worst_contention_ratio"),
        &e.worst_contention_ratio,
        "1",
        "r = (1 - s_worst) rho(A)^2 per loop type (r < 1: certified in the real network)",
    )?;
    w.u8_1d(
        &format!("{g}/certified"),
        &e.certificate.iter().map(|c| u8::from(*c == CertificateStatus::Certified)).collect::<Vec<_>>(),
        "1",
        "1 where the loop type is certified in the real network",
    )?;
    let codes: Vec<&str> = e.certificate.iter().map(|c| c.code()).collect();
    w.group_attr(g, "certificate", &codes.join(","))
}
