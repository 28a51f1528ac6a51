//! HDF5 and stdout of the coupled network model beside a job's figures
//! (`crate::runs::CoupledFigures`): `{prefix}/coupled/*`.

use super::H5Writer;
use crate::error::EtdeError;
use crate::runs::{CoupledFigures, RealLoop};
use std::io::Write;

/// What the coupled figures are to the job.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The job's own model is the coupled one: these are its figures and
    /// their model error.
    Own,
    /// The job's model is Bianchi's or the exact one: these are the real
    /// network's figures at the job's thresholds.
    Beside,
}

impl Role {
    fn text(&self) -> &'static str {
        match self {
            Role::Own => "the coupled network model's figures of this job, with their model error",
            Role::Beside => {
                "the real network at this job's thresholds by the coupled network model, beside the job's model \
                 (which leaves out the correlation of contention across periods)"
            }
        }
    }
}

/// Write `{prefix}/coupled/*`.
pub(crate) fn write_coupled(
    w: &H5Writer,
    prefix: &str,
    c: &CoupledFigures,
    role: Role,
) -> Result<(), EtdeError> {
    let g = format!("{prefix}/coupled");
    let f = &c.figures;
    let e = &c.model_error;
    w.f64_1d(&format!("{g}/delivery_by_run"), &c.by_run, "1", "s_k: delivery of an event after k consecutive failed periods; k = 0..K (k = 0 pools the fresh classes, K the longer runs)")?;
    w.f64_1d(&format!("{g}/delivery_fresh"), &c.law.fresh, "1", "delivery of an event with no failed attempt before it, by the delay before its check; d = 0..F-1 (the last pools longer delays)")?;
    w.f64_1d(&format!("{g}/delivery_run"), &c.law.run, "1", "delivery of an event after k consecutive failed periods, by k; k = 1..K (the last pools longer runs)")?;
    w.f64_scalar(
        &format!("{g}/failure_run_rate"),
        c.failure_run_rate,
        "1",
        "lambda*: decay rate of long failure runs (1 - lim s_k)",
    )?;
    w.f64_1d(&format!("{g}/p_event"), &f.p_event, "1", "p_gamma,d; d = 1..D")?;
    w.f64_1d(
        &format!("{g}/p_event_model_error"),
        &e.p_event,
        "1",
        "model error estimate of p_gamma,d: twice its change under the next lower closure, plus 0.005; d = 1..D",
    )?;
    w.f64_1d(
        &format!("{g}/delta_model_error"),
        &e.thresholds,
        "state",
        "model error estimate of Delta_d: twice its change under the next lower closure, plus 1 % of it; d = 1..D",
    )?;
    w.f64_scalar(&format!("{g}/reliability"), f.reliability, "1", "pi(I,0)")?;
    w.f64_scalar(
        &format!("{g}/reliability_model_error"),
        e.reliability,
        "1",
        "model error estimate of pi(I,0): twice its change under the next lower closure, plus 1 % of it",
    )?;
    if let Some(v) = f.expected_variance {
        w.f64_scalar(&format!("{g}/expected_variance"), v, "state^2", "sum_d pi(I,d) Var phi_d")?;
    }
    if let Some(v) = e.expected_variance {
        w.f64_scalar(
            &format!("{g}/expected_variance_model_error"),
            v,
            "state^2",
            "model error estimate of the expected variance: twice its change under the next lower closure, plus 1 % of it",
        )?;
    }
    w.group_attr(&g, "role", role.text())
}

/// Note why the coupled figures are missing.
pub(crate) fn write_missing(w: &H5Writer, prefix: &str, why: &str) -> Result<(), EtdeError> {
    w.group_attr(&format!("{prefix}/coupled"), "missing", why)
}

/// The printed lines: the model error of a coupled job's figures, or the
/// real network's figures beside a Bianchi or exact job's
/// (`model_variance` the job's own expected variance).
pub(crate) fn print_coupled(
    c: &CoupledFigures,
    role: Role,
    model_variance: Option<f64>,
    to: &mut dyn Write,
) -> std::io::Result<()> {
    let f = &c.figures;
    let e = &c.model_error;
    let var = |v: Option<f64>, err: Option<f64>| match (v, err) {
        (Some(v), Some(err)) => format!("{} +- {err:.1e}", super::num(v, 6)),
        (Some(v), None) => super::num(v, 6),
        _ => "diverges".to_string(),
    };
    let max = |v: &[f64]| crate::reduce::max_nan(v.iter().copied());
    match role {
        Role::Own => writeln!(
            to,
            "  coupled model error (twice the change under the next lower closure, plus 1 %; p_event plus 0.005): E variance {}, reliability +- {:.1e}, Delta_d +- {:.1e}, p_event +- {:.1e} (at most); failure-run rate lambda* = {}",
            var(f.expected_variance, e.expected_variance),
            e.reliability,
            max(&e.thresholds),
            max(&e.p_event),
            if c.failure_run_rate.is_finite() {
                format!("{:.6}", c.failure_run_rate)
            } else {
                "not computed".to_string()
            }
        ),
        Role::Beside => {
            let (lo, hi) = f.p_event.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &p| (a.min(p), b.max(p)));
            let differ = match (model_variance, f.expected_variance, e.expected_variance) {
                (Some(m), Some(v), Some(err)) if (m - v).abs() > err => {
                    format!("; the job's model gives {} ({:+.1} %), outside the coupled model's error", super::num(m, 6), 100.0 * (m / v - 1.0))
                }
                _ => String::new(),
            };
            writeln!(
                to,
                "  real network at these thresholds (coupled model; the job's model leaves out the correlation of contention across periods): E variance {}, reliability {:.6} +- {:.1e}, p_event from {lo:.4} to {hi:.4}{differ}",
                var(f.expected_variance, e.expected_variance),
                f.reliability,
                e.reliability
            )
        }
    }
}

/// A loop's verdicts below its table: the stability report, then the
/// coupled model's figures (`model`: the job's network model) or why they
/// are missing; `evolve` and `thresholds` both print them.
pub(crate) fn print_verdicts(
    l: &impl RealLoop,
    model: Option<crate::model::network::NetworkModel>,
    to: &mut dyn Write,
) -> std::io::Result<()> {
    super::print_stability(l.report(), &mut *to)?;
    match l.coupled_view() {
        (Some(c), _) => print_coupled(c, role_of(model), l.model_variance(), to),
        (None, Some(why)) => writeln!(to, "  coupled model: not computed ({why})"),
        (None, None) => Ok(()),
    }
}

/// Whose figures the coupled group holds.
pub(crate) fn role_of(model: Option<crate::model::network::NetworkModel>) -> Role {
    if model == Some(crate::model::network::NetworkModel::Coupled) {
        Role::Own
    } else {
        Role::Beside
    }
}

/// `{p}/coupled/*`, or the reason it is missing.
pub(crate) fn write_coupled_of(
    w: &H5Writer,
    p: &str,
    l: &impl RealLoop,
    model: Option<crate::model::network::NetworkModel>,
) -> Result<(), EtdeError> {
    match l.coupled_view() {
        (Some(c), _) => write_coupled(w, p, c, role_of(model)),
        (None, Some(why)) => write_missing(w, p, why),
        (None, None) => Ok(()),
    }
}
