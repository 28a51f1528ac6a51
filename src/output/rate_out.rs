//! `etde rate`'s HDF5 datasets (`/rate/*`, `/rate/lagrangian/*`, from the
//! schema's `rate` entries), CSV, printed table and figure.

use super::plot::{Figure, LinePanel, Panel, Series};
use super::schema::{Entry, ENTRIES};
use super::H5Writer;
use crate::config;
use crate::design::{RateTable, ThresholdDesignOutput};
use crate::error::EtdeError;
use crate::runs::RateOutput;
use std::io::Write;

/// Write `/rate/*` and, with communication costs, `/rate/lagrangian/*`.
pub(crate) fn write_rate(w: &H5Writer, out: &RateTable) -> Result<(), EtdeError> {
    write_table(out, w)?;
    write_lagrangian(out, w)
}

fn column(t: &RateOutput, f: impl Fn(&crate::runs::RateRow) -> f64) -> Vec<f64> {
    t.rows.iter().map(f).collect()
}

/// The schema's `rate` datasets of the given shape.
fn rate_entries(shape: &'static str) -> impl Iterator<Item = &'static Entry> {
    ENTRIES.iter().filter(move |e| e.section == "rate" && e.shape == shape)
}

fn write_table(out: &RateTable, w: &H5Writer) -> Result<(), EtdeError> {
    let t = &out.table;
    w.group_attr("/rate", "rate_of", t.job.of.name())?;
    w.group_attr("/rate", "distortion", t.job.distortion.name())?;
    for d in rate_entries("(alpha)") {
        let v = match d.path.trim_start_matches("rate/") {
            "alpha" => column(t, |r| r.alpha),
            "delta" => column(t, |r| r.point.delta),
            "delta_error_estimate" => column(t, |r| r.delta_error),
            "event_rate" => column(t, |r| r.point.event_rate),
            "event_rate_error_estimate" => column(t, |r| r.errors.event_rate),
            "delivery_rate" => column(t, |r| r.point.delivery_rate),
            "distortion_before_update" => column(t, |r| r.point.distortion_before),
            "distortion_before_update_error_estimate" => column(t, |r| r.errors.distortion_before),
            "distortion_after_update" => column(t, |r| r.point.distortion_after),
            "distortion_after_update_error_estimate" => column(t, |r| r.errors.distortion_after),
            "delivery" => column(t, |r| r.delivery),
            _ => continue,
        };
        w.f64_1d(&format!("/{}", d.path), &v, d.units, d.description)?;
    }
    let delays: Vec<u64> = t.rows.iter().map(|r| r.point.delays as u64).collect();
    w.u64_1d("/rate/delays", &delays, "1", "horizon D chosen by delays = \"auto\" per row")
}

fn write_lagrangian(out: &RateTable, w: &H5Writer) -> Result<(), EtdeError> {
    if out.lagrangian.is_empty() {
        return Ok(());
    }
    let col = |f: &dyn Fn(&(f64, ThresholdDesignOutput)) -> f64| -> Vec<f64> {
        out.lagrangian.iter().map(f).collect()
    };
    for d in rate_entries("(communication_cost)") {
        let v = match d.path.trim_start_matches("rate/lagrangian/") {
            "communication_cost" => col(&|l| l.0),
            "delta" => col(&|l| l.1.optimum.point.delta),
            "delta_error_estimate" => col(&|l| lagrangian_delta_error(&out.table, &l.1)),
            "rate" => col(&|l| rate_of(&l.1)),
            "distortion" => col(&|l| distortion_of(&l.1)),
            "objective" => col(&|l| l.1.optimum.objective),
            "objective_second_derivative" => col(&|l| l.1.optimum.second_derivative),
            _ => continue,
        };
        w.f64_1d(&format!("/{}", d.path), &v, d.units, d.description)?;
    }
    let edge: Vec<u8> = out.lagrangian.iter().map(|l| u8::from(at_edge(&l.1))).collect();
    let d = rate_entries("(communication_cost) u8").next().expect("the schema has at_table_edge");
    w.u8_1d(&format!("/{}", d.path), &edge, d.units, d.description)
}

/// Error estimate of a Lagrangian point's threshold: the design's, or at an
/// end of the range (a bound, exact to the design) that row's `k(α)`'s.
fn lagrangian_delta_error(t: &RateOutput, o: &ThresholdDesignOutput) -> f64 {
    let row = t.rows.iter().find(|r| r.point.delta.to_bits() == o.optimum.point.delta.to_bits());
    match (at_edge(o), row) {
        (true, Some(r)) => o.optimum.delta_error.max(r.delta_error),
        _ => o.optimum.delta_error,
    }
}

/// Whether a Lagrangian point sits at an end of the table's range.
fn at_edge(o: &ThresholdDesignOutput) -> bool {
    o.optimum.binding != "interior"
}

fn rate_of(o: &ThresholdDesignOutput) -> f64 {
    match o.problem.of {
        crate::model::policy::RateOf::Events => o.optimum.point.event_rate,
        crate::model::policy::RateOf::Deliveries => o.optimum.point.delivery_rate,
    }
}

fn distortion_of(o: &ThresholdDesignOutput) -> f64 {
    match o.problem.distortion {
        config::Distortion::AfterUpdate => o.optimum.point.distortion_after,
        config::Distortion::BeforeUpdate => o.optimum.point.distortion_before,
    }
}

/// `<stem>.csv`: the table at full precision.
pub(crate) fn write_rate_csv(path: &std::path::Path, out: &RateTable) -> Result<(), EtdeError> {
    std::fs::write(path, csv(&out.table))
        .map_err(|e| EtdeError::Output { path: path.display().to_string(), msg: e.to_string() })
}

/// The table as CSV (full precision).
fn csv(t: &RateOutput) -> String {
    let mut s = String::from(
        "alpha,delta,delta_error_estimate,event_rate,event_rate_error_estimate,delivery_rate,\
         distortion_before_update,distortion_before_update_error_estimate,distortion_after_update,\
         distortion_after_update_error_estimate,delivery,delays\n",
    );
    for r in &t.rows {
        s.push_str(&format!(
            "{:.17e},{:.17e},{:.3e},{:.17e},{:.3e},{:.17e},{:.17e},{:.3e},{:.17e},{:.3e},{:.17e},{}\n",
            r.alpha,
            r.point.delta,
            r.delta_error,
            r.point.event_rate,
            r.errors.event_rate,
            r.point.delivery_rate,
            r.point.distortion_before,
            r.errors.distortion_before,
            r.point.distortion_after,
            r.errors.distortion_after,
            r.delivery,
            r.point.delays
        ));
    }
    s
}

/// `x` with `decimals` after the point below 1e6, else in `e` notation
/// with as many significant digits (far thresholds reach 1e11: no
/// 30-character columns).
fn digits(x: f64, decimals: usize) -> String {
    if x.abs() < 1e6 {
        format!("{x:.decimals$}")
    } else {
        format!("{x:.decimals$e}")
    }
}

/// The table and the Lagrangian points, as `etde rate` prints them.
pub(crate) fn print_rate(out: &RateTable, to: &mut dyn Write) -> std::io::Result<()> {
    let t = &out.table;
    let j = &t.job;
    writeln!(
        to,
        "remote estimation: A = {}, noise_cov = {}; rate of {}; {} rates",
        crate::error::short(j.plant.a),
        crate::error::short(j.plant.noise_var),
        j.of.name(),
        t.rows.len()
    )?;
    writeln!(
        to,
        "{:>8} {:>20} {:>8} {:>16} {:>16} {:>16} {:>16} {:>8} {:>5} {:>5}",
        "alpha", "k(alpha)", "+-", "N events", "deliveries", "D before", "D after", "+-", "D", "evols"
    )?;
    for r in &t.rows {
        writeln!(
            to,
            "{:>8.4} {:>20} {:>8.1e} {:>16.13} {:>16.13} {:>16} {:>16} {:>8.1e} {:>5} {:>5}",
            r.alpha,
            digits(r.point.delta, 15),
            r.delta_error,
            r.point.event_rate,
            r.point.delivery_rate,
            digits(r.point.distortion_before, 11),
            digits(r.point.distortion_after, 11),
            r.errors.distortion_after,
            r.point.delays,
            r.evaluations
        )?;
    }
    for (cost, l) in &out.lagrangian {
        let o = &l.optimum;
        writeln!(
            to,
            "lambda = {cost}: k* = {:.12} +- {:.1e} ({}), rate {:.12}, distortion {:.12}, objective {:.12}",
            o.point.delta,
            lagrangian_delta_error(&out.table, l),
            o.binding,
            rate_of(l),
            distortion_of(l),
            o.objective
        )?;
        if at_edge(l) {
            writeln!(
                to,
                "  at the {} end of the table's threshold range: the minimum may lie beyond the listed rates (widen them)",
                o.binding
            )?;
        }
    }
    Ok(())
}

/// The distortion–rate curve with the Lagrangian points and their
/// supporting lines `D = J − λ N`.
pub(crate) fn rate_figure(out: &RateTable) -> Figure {
    let t = &out.table;
    let j = &t.job;
    let d_of = |p: &crate::model::rate::CurvePoint| match j.distortion {
        config::Distortion::AfterUpdate => p.distortion_after,
        config::Distortion::BeforeUpdate => p.distortion_before,
    };
    let n_of = |p: &crate::model::rate::CurvePoint| match j.of {
        crate::model::policy::RateOf::Events => p.event_rate,
        crate::model::policy::RateOf::Deliveries => p.delivery_rate,
    };
    let mut pts: Vec<(f64, f64)> = t.rows.iter().map(|r| (n_of(&r.point), d_of(&r.point))).collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Rates (and distortions) across more than a decade: log axes, on which
    // the supporting lines are drawn as the curves they become, where D > 0.
    let span =
        |v: &mut dyn Iterator<Item = f64>| v.fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(x), b.max(x)));
    let (n_lo, n_hi) = span(&mut pts.iter().map(|p| p.0));
    let (d_lo, d_hi) = span(&mut pts.iter().map(|p| p.1));
    let (log_x, log_y) =
        (crate::output::plot::spans_decades(n_lo, n_hi), crate::output::plot::spans_decades(d_lo, d_hi));
    let mut series = vec![Series {
        label: format!("D {} along k(α)", j.distortion.name()),
        points: pts,
        color: 0,
        ..Default::default()
    }];
    for (i, (cost, l)) in out.lagrangian.iter().enumerate() {
        let (n, d) = (rate_of(l), distortion_of(l));
        let (lo, hi) = if log_x { (n / 1.6, n * 1.6) } else { (n - 0.15, n + 0.15) };
        let line: Vec<(f64, f64)> = (0..=24)
            .map(|k| lo + (hi - lo) * f64::from(k) / 24.0)
            .map(|x| (x, d - cost * (x - n)))
            .filter(|p| p.1 > 0.0 || !log_y)
            .collect();
        series.push(Series {
            label: format!("λ = {cost}: k* = {:.4}", l.optimum.point.delta),
            points: line,
            color: 1 + i,
            dashed: true,
            markers: false,
            ..Default::default()
        });
        series.push(Series {
            label: String::new(),
            points: vec![(n, d)],
            color: 1 + i,
            markers: true,
            ..Default::default()
        });
    }
    Figure {
        panels: vec![Panel::Lines(LinePanel {
            title: format!(
                "distortion–rate curve with its Lagrangian points, A = {}, noise_cov = {}",
                crate::error::short(j.plant.a),
                crate::error::short(j.plant.noise_var)
            ),
            x_label: format!("rate of {} N [1/period]", j.of.name()),
            y_label: format!("distortion D {} [state²]", j.distortion.name()),
            series,
            vlines: vec![],
            y_range: None,
            log_x,
            log_y,
            ..Default::default()
        })],
        cols: 1,
        panel_size: (720, 540),
    }
}
