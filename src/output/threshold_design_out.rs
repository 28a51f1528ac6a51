//! HDF5, stdout and figure of `etde design` over one constant threshold.

use super::plot::{Figure, LinePanel, Panel, Series};
use super::H5Writer;
use crate::design::ThresholdDesignOutput;
use crate::error::EtdeError;
use std::io::Write;

/// `design/*` of a `thresholds.constant` design.
pub(crate) fn write_threshold_design(w: &H5Writer, out: &ThresholdDesignOutput) -> Result<(), EtdeError> {
    let pb = &out.problem;
    let o = &out.optimum;
    w.group_attr("/design", "variables", crate::config::CONSTANT_THRESHOLD)?;
    w.group_attr("/design", "objective", pb.objective.name())?;
    w.group_attr("/design", "stop_reason", "converged")?;
    w.group_attr("/design", "binding", o.binding)?;
    w.group_attr("/design", "distortion", pb.distortion.name())?;
    w.group_attr("/design", "rate_of", pb.of.name())?;
    w.f64_1d(
        "/design/values",
        &[o.point.delta],
        "1",
        "the chosen value of each decision variable (see the variables attribute)",
    )?;
    w.f64_1d("/design/lower", &[pb.lower], "1", "lower bounds")?;
    w.f64_1d("/design/upper", &[pb.upper], "1", "upper bounds")?;
    w.f64_scalar(
        "/design/objective",
        o.objective,
        "1",
        "the objective at the design (state^2 for variances, 1 for reliability, events/period for the event rate)",
    )?;
    w.f64_scalar(
        "/design/objective_error_estimate",
        o.objective_error,
        "1",
        "error estimate of the objective at the design: |base - refined run| + horizon errors",
    )?;
    w.f64_scalar("/design/delta_error_estimate", o.delta_error, "state", "error estimate of the designed constant threshold (the derivative's root: refined-run derivative and finite-difference noise over f'')")?;
    w.f64_scalar(
        "/design/objective_second_derivative",
        o.second_derivative,
        "1/state^2",
        "f''(Delta) at the design (central second difference)",
    )?;
    w.f64_scalar("/design/curvature_uncertainty", o.curvature_uncertainty, "state", "sqrt(2 objective_error_estimate / |f''|): the threshold range over which the objective stays within its error")?;
    w.f64_1d(
        "/design/sensitivity_minus",
        &[o.sensitivity.0],
        "1",
        "objective change for −1 % in each variable (−1 for integers)",
    )?;
    w.f64_1d(
        "/design/sensitivity_plus",
        &[o.sensitivity.1],
        "1",
        "objective change for +1 % in each variable (+1 for integers)",
    )?;
    let p = &o.point;
    let e = &o.errors;
    w.f64_1d(
        "/design/variance",
        &[p.distortion_before],
        "state^2",
        "predicted Σ_d π(I,d) tr Cov φ_d per loop type",
    )?;
    w.f64_1d(
        "/design/variance_error_estimate",
        &[e.distortion_before],
        "state^2",
        "error estimate of design/variance (|base - refined run| + horizon error)",
    )?;
    w.f64_1d(
        "/design/distortion_after_update",
        &[p.distortion_after],
        "state^2",
        "predicted time-average squared error after the update per loop type",
    )?;
    w.f64_1d(
        "/design/distortion_after_update_error_estimate",
        &[e.distortion_after],
        "state^2",
        "error estimate of design/distortion_after_update (|base - refined run| + horizon error)",
    )?;
    w.f64_1d("/design/reliability", &[p.delivery_rate], "1", "predicted π(I,0) per loop type")?;
    w.f64_1d("/design/event_rate", &[p.event_rate], "1/period", "predicted τ per loop type")?;
    w.f64_1d(
        "/design/event_rate_error_estimate",
        &[e.event_rate],
        "1/period",
        "error estimate of design/event_rate (|base - refined run| + horizon error)",
    )?;
    w.f64_1d("/design/delivery", &[out.delivery], "1", "predicted s per loop type")?;
    write_curve(w, out)
}

/// `design/curve/*`: the scanned `(Δ, N, D)`.
fn write_curve(w: &H5Writer, out: &ThresholdDesignOutput) -> Result<(), EtdeError> {
    let c = &out.curve;
    let col =
        |f: fn(&crate::model::rate::CurvePoint) -> f64| -> Vec<f64> { c.points.iter().map(f).collect() };
    w.f64_1d("/design/curve/delta", &col(|p| p.delta), "state", "scanned constant thresholds Delta")?;
    w.f64_1d(
        "/design/curve/event_rate",
        &col(|p| p.event_rate),
        "1/period",
        "event (transmission attempt) rate N(Delta) per scanned threshold",
    )?;
    w.f64_1d(
        "/design/curve/delivery_rate",
        &col(|p| p.delivery_rate),
        "1/period",
        "delivery rate pi(I,0) per scanned threshold",
    )?;
    w.f64_1d(
        "/design/curve/distortion_before_update",
        &col(|p| p.distortion_before),
        "state^2",
        "distortion before the update sum_d pi(I,d) Var phi_d per scanned threshold",
    )?;
    w.f64_1d(
        "/design/curve/distortion_after_update",
        &col(|p| p.distortion_after),
        "state^2",
        "distortion after the update D(Delta) per scanned threshold",
    )?;
    w.f64_1d("/design/curve/objective", &c.objective, "1", "objective per scanned threshold")?;
    let feasible: Vec<u8> = c.feasible.iter().map(|&b| u8::from(b)).collect();
    w.u8_1d("/design/curve/feasible", &feasible, "1", "1 where the scanned threshold meets the constraints")
}

/// The summary on stdout.
pub(crate) fn print_threshold_design(out: &ThresholdDesignOutput, to: &mut dyn Write) -> std::io::Result<()> {
    let pb = &out.problem;
    let o = &out.optimum;
    let p = &o.point;
    let e = &o.errors;
    let cost = match pb.objective {
        crate::config::ThresholdObjective::DistortionPlusCost { cost } => format!(" (lambda = {cost})"),
        _ => String::new(),
    };
    writeln!(
        to,
        "design over thresholds.constant in [{}, {}]: objective {}{cost}, distortion {}, rate of {}; A = {}, noise_cov = {}, delivery s = {}",
        pb.lower,
        pb.upper,
        pb.objective.name(),
        pb.distortion.name(),
        pb.of.name(),
        crate::error::short(pb.plant.a),
        crate::error::short(pb.plant.noise_var),
        out.delivery
    )?;
    writeln!(
        to,
        "  Delta* = {} +- {:.1e} ({}); objective {} +- {:.1e}",
        super::num(p.delta, 12),
        o.delta_error,
        o.binding,
        super::num(o.objective, 12),
        o.objective_error
    )?;
    writeln!(
        to,
        "  f''(Delta*) = {:.6e}, curvature uncertainty {:.1e}; objective change for -1 % / +1 %: {:.3e} / {:.3e}",
        o.second_derivative, o.curvature_uncertainty, o.sensitivity.0, o.sensitivity.1
    )?;
    writeln!(
        to,
        "  events {} +- {:.1e}, deliveries {} per period; distortion before the update {} +- {:.1e}, after {} +- {:.1e} (D = {})",
        super::num(p.event_rate, 12),
        e.event_rate,
        super::num(p.delivery_rate, 12),
        super::num(p.distortion_before, 10),
        e.distortion_before,
        super::num(p.distortion_after, 10),
        e.distortion_after,
        p.delays
    )?;
    writeln!(
        to,
        "{:>14} {:>14} {:>14} {:>14} {:>14}",
        "Delta", "N (events)", "D before", "D after", "objective"
    )?;
    let n = out.curve.points.len();
    let step = n.div_ceil(20).max(1);
    for (i, c) in out.curve.points.iter().enumerate().filter(|(i, _)| i % step == 0 || *i + 1 == n) {
        writeln!(
            to,
            "{:>14.8} {:>14.10} {:>14.8} {:>14.8} {:>14.8}{}",
            c.delta,
            c.event_rate,
            c.distortion_before,
            c.distortion_after,
            out.curve.objective[i],
            if out.curve.feasible[i] { "" } else { "  (infeasible)" }
        )?;
    }
    Ok(())
}

/// The objective, `D(Δ)` and `N(Δ)` over the scanned thresholds.
pub(crate) fn threshold_design_figure(out: &ThresholdDesignOutput) -> Figure {
    let c = &out.curve;
    let line = |label: &str, f: &dyn Fn(usize) -> f64, color: usize| Series {
        label: label.into(),
        points: (0..c.points.len()).map(|i| (c.points[i].delta, f(i))).filter(|p| p.1.is_finite()).collect(),
        color,
        dashed: false,
        ..Default::default()
    };
    let delta = out.optimum.point.delta;
    let objective = Panel::Lines(LinePanel {
        title: format!("{} at Δ* = {:.6}: {:.6}", out.problem.objective.name(), delta, out.optimum.objective),
        x_label: "constant threshold Δ [state units]".into(),
        y_label: "objective".into(),
        series: vec![line("objective", &|i| c.objective[i], 0)],
        vlines: vec![delta],
        y_range: None,
        ..Default::default()
    });
    let curve = Panel::Lines(LinePanel {
        title: "distortion and rate".into(),
        x_label: "constant threshold Δ [state units]".into(),
        y_label: "D [state²], N [1/period]".into(),
        series: vec![
            line("D after the update", &|i| c.points[i].distortion_after, 1),
            line("D before the update", &|i| c.points[i].distortion_before, 2),
            line("N events per period", &|i| c.points[i].event_rate, 3),
        ],
        vlines: vec![delta],
        y_range: None,
        ..Default::default()
    });
    Figure { panels: vec![objective, curve], cols: 2, panel_size: (640, 480) }
}
