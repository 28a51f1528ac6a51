//! HDF5 datasets and the stdout summary of a stability report.

use super::H5Writer;
use crate::error::EtdeError;
use crate::model::certificate::{CertificateStatus, ThresholdBound, WorstSource};
use crate::model::stability::{SeriesSum, StabilityReport};
use crate::model::verdict::{probability_text, ratio_text, RateSource, RealLevel};
use std::io::Write;

fn b(v: bool) -> u8 {
    u8::from(v)
}

fn write_sum(w: &H5Writer, path: &str, sum: &SeriesSum, what: &str) -> Result<(), EtdeError> {
    let saturated =
        if sum.partial >= f64::MAX { " (saturated at f64::MAX: the sum exceeds f64)" } else { "" };
    w.f64_scalar(
        &format!("{path}_partial"),
        sum.partial,
        "state^2",
        &format!("{what}, terms d = 0..D{saturated}"),
    )?;
    match sum.total() {
        Some((lo, hi)) => w.f64_1d(
            &format!("{path}_interval"),
            &[lo, hi],
            "state^2",
            &format!("{what}, all d >= 0: [lower, upper] bound including the tail beyond D"),
        ),
        None if sum.diverges => w.u8_1d(
            &format!("{path}_diverges"),
            &[1],
            "1",
            &format!("{what}: the tail beyond D diverges (no finite value)"),
        ),
        None => w.u8_1d(
            &format!("{path}_diverges"),
            &[0],
            "1",
            &format!("{what}: 0, the tail beyond D is not bracketed (it may be finite; no value is claimed)"),
        ),
    }
}

/// Write `/stability/…` under `prefix`.
pub(crate) fn write_stability(w: &H5Writer, prefix: &str, r: &StabilityReport) -> Result<(), EtdeError> {
    let g = format!("{prefix}/stability");
    w.f64_1d(&format!("{g}/ratios"), &r.ratios, "1", "pi(I,d+1)/pi(I,d) = 1 - p_gamma,d+1 s; d = 0..D-1")?;
    w.f64_scalar(
        &format!("{g}/ratio_limit_estimate"),
        r.ratio_limit,
        "1",
        "estimate of lim of the ratios, 1 - p_inf s (see ratio_limit_source)",
    )?;
    w.f64_scalar(
        &format!("{g}/ratio_limit_error_estimate"),
        r.ratio_limit_error,
        "1",
        "uncertainty of ratio_limit_estimate (s times that of p_inf); counts against Theorem 1",
    )?;
    w.group_attr(&g, "ratio_limit_source", &r.ratio_limit_source)?;
    w.f64_scalar(&format!("{g}/theorem1_bound"), r.theorem1_bound, "1", "Theorem 1 bound 1/(1 + rho(A)^2)")?;
    w.u8_1d(
        &format!("{g}/theorem1_holds"),
        &[b(r.theorem1_holds)],
        "1",
        "ratio limit estimate < 1/(1+rho^2)",
    )?;
    w.u8_1d(
        &format!("{g}/theorem1_holds_for_all_d"),
        &[b(r.theorem1_holds_for_all_d)],
        "1",
        "every computed ratio < 1/(1+rho^2)",
    )?;
    if let Some((lhs, holds)) = r.theorem2 {
        w.f64_scalar(
            &format!("{g}/theorem2_lhs"),
            lhs,
            "1",
            "Theorem 2 (constant policy): (1 - p_gamma s) rho^2",
        )?;
        w.u8_1d(&format!("{g}/theorem2_holds"), &[b(holds)], "1", "(1 - p_gamma s) rho^2 < 1")?;
    }
    w.f64_scalar(&format!("{g}/reliability"), r.reliability, "1", "pi(I,0)")?;
    w.f64_scalar(&format!("{g}/reliability_bound"), r.reliability_bound, "1", "Remark: rho^2/(1+rho^2)")?;
    if let Some(ok) = r.network_steady_state {
        w.u8_1d(&format!("{g}/network_steady_state"), &[b(ok)], "1", "busy probability < 1 (Definition 2)")?;
    }
    write_sum(
        w,
        &format!("{g}/variance_predicted_sum"),
        &r.variance_predicted,
        "sum_d pi(I,d) tr Cov phi_d",
    )?;
    write_sum(w, &format!("{g}/variance_bound_sum"), &r.variance_bound, "sum_d pi(I,d) tr P_hat_d")?;
    write_certificate(w, &g, r)?;
    write_real(w, &g, r)?;
    w.group_attr(&g, "verdict", &r.answer_text())?;
    w.group_attr(&g, "model_verdict", r.verdict.text())?;
    w.group_attr(&g, "reason", &r.reason)
}

fn write_real(w: &H5Writer, g: &str, r: &StabilityReport) -> Result<(), EtdeError> {
    let v = &r.real;
    w.f64_1d(
        &format!("{g}/floor_delivery"),
        &[v.floor.delivery],
        "1",
        "s_floor: delivery probability of a pending loop when every other loop contends independently with \
         probability q_min = inf_d P(||w|| > Delta_d) (an upper bound on every period's delivery)",
    )?;
    w.f64_1d(
        &format!("{g}/floor_ratio"),
        &[v.floor.ratio],
        "1",
        "(1 - s_floor) rho(A)^2; >= 1 proves the variance grows without bound in the real network",
    )?;
    w.f64_1d(
        &format!("{g}/floor_event_probability"),
        &[v.floor.q_min],
        "1",
        "q_min = inf_d P(||w|| > Delta_d)",
    )?;
    if !matches!(v.source, RateSource::Unavailable(_)) {
        w.f64_1d(
            &format!("{g}/failure_run_rate"),
            &[v.failure_run_rate],
            "1",
            "lambda*: decay rate of long runs of consecutive failed periods of a pending loop (1 - lim s_k)",
        )?;
        w.f64_1d(
            &format!("{g}/tail_index"),
            &[v.tail_index],
            "1",
            "kappa = ln(1/lambda*) / ln rho(A): tail index of the error (second moments finite for kappa > 2; inf for rho <= 1)",
        )?;
    }
    w.group_attr(g, "verdict_level", v.level.code())?;
    w.group_attr(
        g,
        "failure_run_rate_source",
        match &v.source {
            RateSource::Coupled => "coupled model".to_string(),
            RateSource::Fixed => "fixed delivery (independent deliveries by assumption)".to_string(),
            RateSource::Unavailable(why) => format!("not computed: {why}"),
        }
        .as_str(),
    )
}

fn write_certificate(w: &H5Writer, g: &str, r: &StabilityReport) -> Result<(), EtdeError> {
    let c = &r.certificate;
    w.f64_1d(
        &format!("{g}/worst_contention_delivery"),
        &[c.worst.delivery],
        "1",
        "s_worst: delivery probability of a pending loop in a period in which every other loop contends \
         from the first attempt (a lower bound on every period's delivery in the real network)",
    )?;
    if let WorstSource::Csma { bianchi, .. } = c.worst.source {
        w.f64_1d(
            &format!("{g}/worst_contention_delivery_bianchi"),
            &[bianchi],
            "1",
            "Bianchi's analogue of s_worst (every other tau = 1 in the decoupled model); not used by the certificate",
        )?;
    }
    w.f64_1d(
        &format!("{g}/worst_contention_ratio"),
        &[c.ratio],
        "1",
        "r = (1 - s_worst) rho(A)^2; r < 1 with bounded thresholds certifies mean-square stability in the real network",
    )?;
    w.u8_1d(
        &format!("{g}/certified"),
        &[b(c.status == CertificateStatus::Certified)],
        "1",
        "1 when the real-network certificate holds (see the certificate attribute)",
    )?;
    if let Some(bound) = r.certified_variance {
        w.f64_1d(
            &format!("{g}/certified_variance_bound"),
            &[bound.value],
            "1",
            "B: bound on the expected variance E||e||^2 (long-run mean) in the real network where the certificate \
             holds, B = s_worst lambda_max(A'PA) Delta_e^2 m + tr(P Sigma_w) with P = (1 - s_worst) A'PA + I, \
             Delta_e = Delta_max / sqrt(lambda_min(W)), m = P(|N(0, lambda_max(Sigma_w))| <= Delta_e) \
             (docs/certificate.md); includes its rounding error",
        )?;
        w.f64_1d(
            &format!("{g}/certified_variance_bound_error_estimate"),
            &[bound.error],
            "1",
            "rounding error estimate of certified_variance_bound (the solved P's residual and the sums' rounding; already \
             added to it)",
        )?;
    }
    w.group_attr(g, "certificate", c.status.code())?;
    w.group_attr(g, "worst_contention_source", &c.worst.describe())?;
    if let ThresholdBound::Unbounded(why) = &c.bound {
        w.group_attr(g, "certificate_not_covered", why)?;
    }
    Ok(())
}

fn fmt_sum(s: &SeriesSum) -> String {
    match s.total() {
        Some((lo, hi)) if (hi - lo) <= crate::tolerances::SUM_EXACT_REL * hi.abs() => super::num(lo, 10),
        Some((lo, hi)) if (hi - lo) <= 1e-6 * hi.abs() => {
            format!("{} +- {:.1e}", super::num(0.5 * (lo + hi), 10), 0.5 * (hi - lo))
        }
        Some((lo, hi)) => format!("in [{}, {}]", super::num(lo, 10), super::num(hi, 10)),
        None if s.diverges => format!("diverges (terms d <= D sum to {})", super::num(s.partial, 6)),
        None => format!(
            "not bracketed (terms d <= D sum to {}; the tail beyond D has no bound)",
            super::num(s.partial, 6)
        ),
    }
}

/// The stdout summary.
pub(crate) fn print_stability(r: &StabilityReport, mut to: impl Write) -> std::io::Result<()> {
    writeln!(to, "stability: {}", r.answer_text())?;
    let c = &r.certificate;
    writeln!(
        to,
        "  real network: s_worst = {} ({}), r = (1 - s_worst) rho^2 = {}: {}",
        probability_text(c.worst.delivery),
        c.worst.describe(),
        ratio_text(c.ratio),
        match (&c.bound, c.status) {
            (ThresholdBound::Unbounded(why), _) => format!("not covered ({why})"),
            (_, CertificateStatus::Certified) => "certified".to_string(),
            _ => "not certified".to_string(),
        }
    )?;
    let v = &r.real;
    if v.source != RateSource::Fixed {
        writeln!(
            to,
            "  floor bound: q_min = {:.3e}, s_floor = {} (every other loop contends with probability >= q_min), \
             (1 - s_floor) rho^2 = {}{}",
            v.floor.q_min,
            probability_text(v.floor.delivery),
            ratio_text(v.floor.ratio),
            if v.floor.ratio >= 1.0 { ": unstable (proved)" } else { "" }
        )?;
    }
    match &v.source {
        RateSource::Unavailable(why) => writeln!(to, "  failure runs: not computed ({why})")?,
        RateSource::Fixed => {}
        src => writeln!(
            to,
            "  failure runs ({}): decay rate lambda* = {:.6}, lambda* rho^2 = {}, tail index kappa = {}",
            match src {
                RateSource::Fixed => "fixed delivery, independent by assumption",
                _ => "coupled model",
            },
            v.failure_run_rate,
            ratio_text(v.failure_run_rate * r.rho * r.rho),
            if v.tail_index.is_infinite() { "inf".to_string() } else { format!("{:.4}", v.tail_index) }
        )?,
    }
    writeln!(to, "  paper's model: {} ({})", r.verdict.text(), r.reason)?;
    writeln!(
        to,
        "  Theorem 1: ratio limit {:.6} +- {:.1e} vs 1/(1+rho^2) = {:.6} ({}; all d: {}); limit: {}",
        r.ratio_limit,
        r.ratio_limit_error,
        r.theorem1_bound,
        if r.theorem1_holds { "holds" } else { "fails" },
        if r.theorem1_holds_for_all_d { "holds" } else { "fails" },
        r.ratio_limit_source
    )?;
    if let Some((lhs, holds)) = r.theorem2 {
        writeln!(
            to,
            "  Theorem 2: (1 - p_gamma s) rho^2 = {lhs:.6} ({})",
            if holds { "< 1, holds" } else { ">= 1, fails" }
        )?;
    }
    writeln!(
        to,
        "  reliability pi(I,0) = {:.6} vs Remark bound rho^2/(1+rho^2) = {:.6}{}",
        r.reliability,
        r.reliability_bound,
        r.network_steady_state
            .map(|ok| if ok { "; network steady state: yes" } else { "; network steady state: NO" })
            .unwrap_or("")
    )?;
    writeln!(to, "  E variance (predicted) = {}", fmt_sum(&r.variance_predicted))?;
    writeln!(to, "  E variance (bound)     = {}", fmt_sum(&r.variance_bound))?;
    if matches!(r.real.level, RealLevel::Certified | RealLevel::Stable) && r.variance_predicted.diverges {
        writeln!(
            to,
            "  note: the real-network verdict holds for these thresholds, the last (Delta_D) repeating beyond D; \
             the model's sums continue the policy beyond D, where its thresholds keep growing"
        )?;
    }
    Ok(())
}
