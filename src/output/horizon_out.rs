//! The horizon estimate in HDF5 and on stdout (shared by the commands that
//! evolve densities).

use super::H5Writer;
use crate::engine::scalar::{HorizonEstimate, VarianceTail};
use crate::error::EtdeError;
use std::io::Write;

/// A number for a table: fixed with `prec` decimals inside `[1e-4, 1e6)`
/// (and for 0), else `e` notation with `prec` significant decimals.
pub(crate) fn num(x: f64, prec: usize) -> String {
    let a = x.abs();
    if x == 0.0 || (1e-4..1e6).contains(&a) {
        format!("{x:.prec$}")
    } else {
        format!("{x:.prec$e}")
    }
}

/// Rows of a per-delay table for `d = 0..=D`: all of them up to 40 delays,
/// else the first 20 and the last 10 with `None` marking the gap.
pub(crate) fn table_rows(delays: usize) -> Vec<Option<usize>> {
    if delays <= 40 {
        (0..=delays).map(Some).collect()
    } else {
        (0..=20).map(Some).chain(std::iter::once(None)).chain((delays - 9..=delays).map(Some)).collect()
    }
}

/// `/markov/horizon_*` and `/markov/reliability_error_estimate` under `prefix`.
pub(crate) fn write_horizon(
    w: &H5Writer,
    prefix: &str,
    h: &HorizonEstimate,
    auto: bool,
    reliability_error: f64,
) -> Result<(), EtdeError> {
    let g = format!("{prefix}/markov");
    w.f64_scalar(
        &format!("{g}/reliability_error_estimate"),
        reliability_error,
        "1",
        "error estimate of pi(I,0): |base - refined run| + horizon error + rounding floor",
    )?;
    w.f64_scalar(
        &format!("{g}/horizon_error_estimate"),
        h.reliability.error,
        "1",
        "estimated |pi(I,0) at D - pi(I,0) at D = infinity| from the settling of pi(I,0) with D \
         (inf: not settled; then the tail mass is used in reliability_error_estimate)",
    )?;
    if let Some(ev) = h.expected_variance {
        w.f64_scalar(
            &format!("{g}/expected_variance"),
            ev.value,
            "state^2",
            "sum_d pi(I,d) tr Cov phi_d with the terms beyond D continued from their asymptotics \
             (Var phi_d settling geometrically, or growing geometrically; see variance_tail attribute)",
        )?;
        w.f64_scalar(
            &format!("{g}/expected_variance_horizon_error_estimate"),
            ev.error,
            "state^2",
            "estimated horizon error of expected_variance",
        )?;
    }
    w.f64_scalar(
        &format!("{g}/p_event_limit"),
        h.p_event_limit.value,
        "1",
        "asymptotic event probability lim p_gamma,d used by the tail and Theorem 1",
    )?;
    w.f64_scalar(
        &format!("{g}/p_event_limit_error_estimate"),
        h.p_event_limit.error,
        "1",
        "uncertainty of p_event_limit",
    )?;
    w.group_attr(&g, "variance_tail", &tail_text(&h.variance_tail))?;
    w.u8_1d(&format!("{g}/delays_auto"), &[u8::from(auto)], "1", "1 when delays = \"auto\" chose D")?;
    w.group_attr(&g, "p_event_limit_source", h.limit_source.text())
}

/// The terms' asymptotics in words (the `variance_tail` attribute).
fn tail_text(t: &VarianceTail) -> String {
    match *t {
        VarianceTail::Converges { term_ratio, .. } => {
            format!("converges (terms' asymptotic ratio {term_ratio:.6})")
        }
        VarianceTail::Diverges { term_ratio } => {
            format!("diverges (terms' asymptotic ratio {term_ratio:.6} >= 1)")
        }
        _ => "not settled at this horizon".to_string(),
    }
}

/// One line about the horizon.
pub(crate) fn print_horizon(h: &HorizonEstimate, auto: bool, mut to: impl Write) -> std::io::Result<()> {
    let how = if auto { "chosen by delays = \"auto\"" } else { "given" };
    let ev = match h.expected_variance {
        Some(v) if v.error.is_finite() => {
            format!("expected variance {} +- {:.1e} (horizon)", num(v.value, 10), v.error)
        }
        Some(v) => format!(
            "expected variance estimated at {} with no error bound (its tail beyond D is not bracketed; a longer horizon may decide)",
            num(v.value, 10)
        ),
        None => match h.variance_tail {
            VarianceTail::Diverges { term_ratio } => {
                format!("expected variance diverges (terms' asymptotic ratio {term_ratio:.6} >= 1)")
            }
            _ => "expected variance not settled at this horizon (a longer horizon decides)".to_string(),
        },
    };
    writeln!(
        to,
        "horizon D = {} ({how}): pi(I,0) horizon error {:.1e}; {ev}; lim p_event = {} ({})",
        h.delays,
        h.reliability.error,
        num(h.p_event_limit.value, 9),
        h.limit_source.text()
    )
}
