//! HDF5 and stdout of `etde simulate`.

use super::H5Writer;
use crate::error::EtdeError;
use crate::model::network::NetworkModel;
use crate::runs::{CoupledPrediction, Prediction, SimulateOutput};
use crate::simulate::run::{Estimate, TypeStats};
use crate::simulate::settling::MomentSettling;
use std::io::Write;

fn split(v: &[Estimate]) -> (Vec<f64>, Vec<f64>) {
    (v.iter().map(|e| e.value).collect(), v.iter().map(|e| e.se).collect())
}

/// Write `/simulation/…` (per-type statistics under `/loop_k/` for `[[systems]]`).
pub(crate) fn write_simulate(w: &H5Writer, out: &SimulateOutput) -> Result<(), EtdeError> {
    let r = &out.result;
    let se_note = format!("standard error across {} {}", r.units, r.unit_kind);
    write_simulation_summary(w, out, &se_note)?;
    for (k, ty) in r.types.iter().enumerate() {
        let p = if out.job.heterogeneous { format!("/loop_{}", k + 1) } else { String::new() };
        let g = format!("{p}/simulation");
        write_type_frequencies(w, &g, ty, &se_note)?;
        write_type_moments(w, &g, ty, &se_note)?;
        write_runs(w, &g, ty, &se_note)?;
        if out.job.heterogeneous {
            w.f64_1d(
                &format!("{g}/reliability"),
                &[ty.reliability.value],
                "1",
                "pooled simulated reliability of this loop",
            )?;
            w.f64_1d(&format!("{g}/reliability_se"), &[ty.reliability.se], "1", &se_note)?;
        }
        if let Some(th) = out.thresholds.get(k) {
            w.f64_1d(
                &format!("{p}/thresholds/delta"),
                th,
                "state",
                "thresholds Delta_d used; d = 1..D, the last repeats",
            )?;
        }
        if let Some(pr) = out.predictions.as_ref().and_then(|v| v.get(k)) {
            write_analytic(w, &g, pr, out.job.model)?;
        }
    }
    write_traces(w, out)
}

/// `/simulation/reliability*` and the check mode's fixed delivery.
fn write_simulation_summary(w: &H5Writer, out: &SimulateOutput, se_note: &str) -> Result<(), EtdeError> {
    let r = &out.result;
    let (rel, rel_se) = split(&r.node_reliability);
    w.f64_1d(
        "/simulation/reliability",
        &rel,
        "1",
        "simulated reliability Pr(delta = 1) per loop (node), in job order",
    )?;
    w.f64_1d("/simulation/reliability_se", &rel_se, "1", se_note)?;
    if let Some(sd) = out.job.fixed_delivery {
        w.f64_scalar(
            "/simulation/fixed_delivery",
            sd,
            "1",
            "check mode: each event delivered with this probability, independently (no CSMA contention)",
        )?;
    }
    Ok(())
}

/// A loop type's event frequencies, counts and delay distribution.
fn write_type_frequencies(w: &H5Writer, g: &str, ty: &TypeStats, se_note: &str) -> Result<(), EtdeError> {
    let (pe, pe_se) = split(&ty.p_event);
    let bins = format!(
        "delay d = 1..{} (index d - 1; the last bin pools d >= {})",
        ty.p_event.len(),
        ty.p_event.len()
    );
    w.f64_1d(
        &format!("{g}/p_event"),
        &pe,
        "1",
        &format!("simulated event frequency at delay d; {bins}; NaN where never visited"),
    )?;
    w.f64_1d(&format!("{g}/p_event_se"), &pe_se, "1", se_note)?;
    w.u64_1d(&format!("{g}/count"), &ty.count, "1", &format!("periods counted at each delay; {bins}"))?;
    w.f64_1d(
        &format!("{g}/delay_distribution"),
        &ty.delay_distribution,
        "1",
        &format!("fraction of periods at each delay; {bins}"),
    )
}

/// A loop type's second moments, their settling diagnostics and the tail index.
fn write_type_moments(w: &H5Writer, g: &str, ty: &TypeStats, se_note: &str) -> Result<(), EtdeError> {
    let st = &ty.settling;
    for (name, e, what, settle) in [
        ("state_second_moment", ty.state2, "E ||x||^2", &st.state2),
        ("estimation_error_second_moment", ty.est2, "E ||x - x_hat^c_{k|k}||^2", &st.est2),
        (
            "prediction_error_second_moment",
            ty.pred2,
            "E ||x - x_hat^s_k||^2 (the predicted error the density evolution describes)",
            &st.pred2,
        ),
    ] {
        let caveat = if settle.settled {
            ""
        } else if settle.too_short {
            "; TOO SHORT TO JUDGE: the sample mean of this run (see _settled)"
        } else {
            "; DOES NOT SETTLE: the sample mean of this run, not a moment (see _settled)"
        };
        w.f64_scalar(&format!("{g}/{name}"), e.value, "state^2", &format!("{what}{caveat}"))?;
        w.f64_scalar(&format!("{g}/{name}_se"), e.se, "state^2", &format!("{se_note}{caveat}"))?;
        write_settling(w, g, name, settle)?;
    }
    if let Some(t) = &st.tail {
        w.f64_scalar(
            &format!("{g}/settling/tail_index"),
            t.value,
            "1",
            "Hill estimate of the tail index of ||x - x_hat^s|| (second moments finite when > 2)",
        )?;
        w.f64_scalar(
            &format!("{g}/settling/tail_index_se"),
            t.se,
            "1",
            "its standard error (jackknife over replication groups; alpha/sqrt(k) with < 8 replications)",
        )?;
        w.u64_1d(
            &format!("{g}/settling/tail_k"),
            &[t.k as u64],
            "1",
            "order statistics used by the Hill estimate",
        )?;
    }
    Ok(())
}

/// `{g}/analytic/*`: the density-evolution predictions for a loop type.
fn write_analytic(w: &H5Writer, g: &str, pr: &Prediction, model: NetworkModel) -> Result<(), EtdeError> {
    w.f64_scalar(
        &format!("{g}/analytic/reliability_bianchi"),
        pr.reliability_bianchi,
        "1",
        "pi(I,0), Bianchi decoupling + density evolution",
    )?;
    w.f64_scalar(
        &format!("{g}/analytic/reliability_exact"),
        pr.reliability_exact,
        "1",
        "pi(I,0), exact intra-period model + density evolution",
    )?;
    w.f64_1d(
        &format!("{g}/analytic/p_event_bianchi"),
        &pr.p_event_bianchi,
        "1",
        "p_gamma,d from the density evolution at the Bianchi delivery; d = 1..D",
    )?;
    w.f64_1d(
        &format!("{g}/analytic/p_event_exact"),
        &pr.p_event_exact,
        "1",
        "p_gamma,d from the density evolution at the exact intra-period model's delivery; d = 1..D",
    )?;
    for (name, v, what) in [
        ("variance_bianchi", pr.variance_bianchi, "Bianchi"),
        ("variance_exact", pr.variance_exact, "exact intra-period model"),
    ] {
        if let Some(v) = v {
            w.f64_scalar(
                        &format!("{g}/analytic/{name}"),
                        v,
                        "state^2",
                        &format!("sum_d pi(I,d) Var phi_d at the {what}'s delivery (the paper's model; compare prediction_error_second_moment)"),
                    )?;
        }
    }
    if let Some(c) = &pr.coupled {
        write_coupled(w, g, c)?;
    }
    w.group_attr(&format!("{g}/analytic"), "model", model_name(model))
}

/// `{g}/analytic/*_coupled`: the coupled network model at the simulated thresholds.
fn write_coupled(w: &H5Writer, g: &str, c: &CoupledPrediction) -> Result<(), EtdeError> {
    w.f64_scalar(
        &format!("{g}/analytic/reliability_coupled"),
        c.reliability,
        "1",
        "pi(I,0), coupled network model + class-resolved density evolution",
    )?;
    w.f64_1d(
        &format!("{g}/analytic/p_event_coupled"),
        &c.p_event,
        "1",
        "p_gamma,d of the coupled network model; d = 1..D",
    )?;
    if let Some(v) = c.variance {
        w.f64_scalar(
            &format!("{g}/analytic/variance_coupled"),
            v,
            "state^2",
            "sum_d pi(I,d) Var phi_d of the coupled network model (compare prediction_error_second_moment)",
        )?;
    }
    if let Some(e) = c.variance_model_error {
        w.f64_scalar(
            &format!("{g}/analytic/variance_coupled_model_error"),
            e,
            "state^2",
            "model error estimate of the coupled variance: twice its change under the next lower closure, plus 1 % of it",
        )?;
    }
    w.f64_1d(
        &format!("{g}/analytic/delivery_by_run_coupled"),
        &c.by_run,
        "1",
        "s_k of the coupled network model: delivery of an event after k consecutive failed periods; k = 0..K (the last pools longer runs)",
    )?;
    w.f64_scalar(
        &format!("{g}/analytic/failure_run_rate_coupled"),
        c.failure_run_rate,
        "1",
        "lambda* of the coupled network model: decay rate of long failure runs (1 - lim s_k)",
    )
}

/// `{g}/delivery_by_run*`, `{g}/failure_run_rate*`: failure runs as simulated.
fn write_runs(w: &H5Writer, g: &str, ty: &TypeStats, se_note: &str) -> Result<(), EtdeError> {
    let (s, s_se) = split(&ty.delivery_by_run);
    let bins = format!(
        "k = 0..{} consecutive failed periods before the event (the last pools longer runs)",
        s.len() - 1
    );
    w.f64_1d(
        &format!("{g}/delivery_by_run"),
        &s,
        "1",
        &format!("simulated delivery of an event after k consecutive failed periods; {bins}; NaN where none"),
    )?;
    w.f64_1d(&format!("{g}/delivery_by_run_se"), &s_se, "1", se_note)?;
    w.u64_1d(&format!("{g}/events_by_run"), &ty.events_by_run, "1", &format!("events counted; {bins}"))?;
    let Some(r) = &ty.failure_run_rate else { return Ok(()) };
    w.f64_scalar(
        &format!("{g}/failure_run_rate"),
        r.value,
        "1",
        "simulated decay rate of failure runs: 1 - pooled delivery of events after at least k0 failed periods",
    )?;
    w.f64_1d(
        &format!("{g}/failure_run_rate_interval"),
        &[r.interval.0, r.interval.1],
        "1",
        "95 % interval (1.96 standard errors)",
    )?;
    w.u64_1d(
        &format!("{g}/failure_run_rate_from_run"),
        &[r.from_run as u64],
        "1",
        "k0: the shortest run length pooled",
    )?;
    if let Some((k, (lo, hi))) = r.tail_index {
        w.f64_scalar(
            &format!("{g}/failure_run_tail_index"),
            k,
            "1",
            "ln(1/lambda) / ln rho(A): the tail index the simulated failure runs imply",
        )?;
        w.f64_1d(
            &format!("{g}/failure_run_tail_index_interval"),
            &[lo, hi],
            "1",
            "from the 95 % interval of lambda",
        )?;
    }
    Ok(())
}

/// `/simulation/traces`, the node-periods and the wall time.
fn write_traces(w: &H5Writer, out: &SimulateOutput) -> Result<(), EtdeError> {
    let r = &out.result;
    if !r.traces.is_empty() {
        let n = r.traces[0].len();
        let flat: Vec<f64> = r.traces.iter().flatten().copied().collect();
        w.f64_2d(
            "/simulation/traces",
            &flat,
            r.traces.len(),
            n,
            "state",
            "first state component of the first loops, replication 0, every period (warm-up included)",
        )?;
    }
    w.u64_1d("/simulation/node_periods", &[r.node_periods], "1", "node-periods simulated")?;
    w.f64_scalar("/simulation/seconds", out.seconds, "s", "wall time of the simulation (not the design)")?;
    Ok(())
}

fn model_name(m: NetworkModel) -> &'static str {
    match m {
        NetworkModel::Bianchi => "Bianchi",
        NetworkModel::Exact => "exact intra-period",
        NetworkModel::Coupled => "coupled",
    }
}

fn write_settling(w: &H5Writer, g: &str, name: &str, m: &MomentSettling) -> Result<(), EtdeError> {
    w.u8_1d(
        &format!("{g}/{name}_settled"),
        &[u8::from(m.settled)],
        "1",
        "1 when the moment settled (no drift between halves, no dominant unit, tail index not below 2)",
    )?;
    let s = format!("{g}/settling/{name}");
    w.f64_1d(
        &format!("{s}_running_mean"),
        &m.running_mean,
        "state^2",
        "pooled mean over the first 1/8, 1/4, 1/2 and all of the counted periods (doubling run lengths)",
    )?;
    w.f64_scalar(
        &format!("{s}_half_ratio"),
        m.half_ratio,
        "1",
        "mean over the second half / first half of the counted periods",
    )?;
    w.f64_scalar(&format!("{s}_half_ratio_se"), m.half_ratio_se, "1", "its standard error")?;
    w.f64_scalar(
        &format!("{s}_largest_share"),
        m.largest_share,
        "1",
        "share of the largest unit (replication or batch) in the sum",
    )?;
    if !m.settled {
        w.group_attr(&format!("{g}/settling"), &format!("{name}_reason"), &m.reason)?;
    }
    Ok(())
}

/// `value ± se`, or "does not settle: why" in words.
fn moment_text(e: &Estimate, m: &MomentSettling) -> String {
    if m.settled {
        pm(e)
    } else if m.too_short {
        format!("{} (sample mean of this run {})", m.reason, super::num(e.value, 4))
    } else {
        format!("does not settle: {} (sample mean of this run {})", m.reason, super::num(e.value, 4))
    }
}

fn pm(e: &Estimate) -> String {
    pm_of(e.value, e.se)
}

/// `value ± se` with five decimals, or in `e` notation (significant digits)
/// beyond `[1e-4, 1e6)`: never 300 digits, never `0.00000` for a tiny value.
pub(crate) fn pm_of(value: f64, se: f64) -> String {
    let plain = value == 0.0 || (1e-4..1e6).contains(&value.abs());
    let v = super::num(value, 5);
    match (se.is_finite(), plain) {
        (false, _) => v,
        (true, true) => format!("{v} ± {se:.5}"),
        (true, false) => format!("{v} ± {se:.1e}"),
    }
}

/// The stdout summary with the analytic predictions beside.
pub(crate) fn print_simulate(out: &SimulateOutput, mut to: impl Write) -> std::io::Result<()> {
    let j = &out.job;
    let r = &out.result;
    writeln!(
        to,
        "simulated M = {} loops, R = {} attempts, {} replications x {} periods (warm-up {}), seed {}: {:.3e} node-periods in {:.2} s on {} thread{} ({:.3e}/s); ± is one standard error across {} {}",
        j.nodes(), j.persistence.len(), j.replications, j.periods, j.warmup, j.seed, r.node_periods as f64, out.seconds,
        out.threads, if out.threads == 1 { "" } else { "s" }, r.node_periods as f64 / out.seconds.max(1e-12), r.units, r.unit_kind
    )?;
    for (k, ty) in r.types.iter().enumerate() {
        if r.types.len() > 1 {
            writeln!(to, "loop type {}:", k + 1)?;
        }
        let model = out.job.model;
        let pred = out.predictions.as_ref().and_then(|p| p.get(k));
        match pred {
            Some(p) => writeln!(
                to,
                "  reliability: simulated {}; models (the job's: {}): Bianchi {:.5}, exact intra-period {:.5}, coupled {}",
                pm(&ty.reliability),
                model_name(model),
                p.reliability_bianchi,
                p.reliability_exact,
                p.coupled.as_ref().map_or("-".to_string(), |c| format!("{:.5}", c.reliability))
            )?,
            None => writeln!(
                to,
                "  reliability: simulated {} (no analytic model for this job: {})",
                pm(&ty.reliability),
                no_model_reason(&out.job)
            )?,
        }
        print_moments(ty, &mut to)?;
        if let Some(p) = pred {
            let v = |x: Option<f64>| x.map_or("diverges".to_string(), |v| super::num(v, 5));
            let coupled = match &p.coupled {
                Some(c) => format!(
                    "coupled {}{}",
                    v(c.variance),
                    c.variance_model_error.map_or(String::new(), |e| format!(" (model error {e:.1e})"))
                ),
                None => "coupled -".to_string(),
            };
            writeln!(
                to,
                "  analytic sum_d pi(I,d) Var phi_d: Bianchi {}, exact intra-period {} (their model error is not \
                 included: deliveries independent across periods), {coupled}; compare E||x - x_hat^s||^2",
                v(p.variance_bianchi),
                v(p.variance_exact)
            )?;
        }
        print_runs(ty, pred.and_then(|p| p.coupled.as_ref()), &mut to)?;
        let job_model = if model == NetworkModel::Coupled { NetworkModel::Exact } else { model };
        writeln!(
            to,
            "  {:>3} {:>20} {:>10} {:>10} {:>12}",
            "d",
            "p_event simulated",
            if job_model == NetworkModel::Bianchi { "Bianchi" } else { "exact" },
            "coupled",
            "count"
        )?;
        let analytic = pred.map(|p| p.of(job_model).1.to_vec()).unwrap_or_default();
        let coupled = pred.and_then(|p| p.coupled.as_ref()).map(|c| c.p_event.clone()).unwrap_or_default();
        let cell = |v: &[f64], d: usize| v.get(d).map(|v| format!("{v:.5}")).unwrap_or_else(|| "-".into());
        for d in 0..ty.p_event.len().min(12) {
            if ty.count[d] == 0 {
                break;
            }
            writeln!(
                to,
                "  {:>3} {:>20} {:>10} {:>10} {:>12}",
                d + 1,
                pm(&ty.p_event[d]),
                cell(&analytic, d),
                cell(&coupled, d),
                ty.count[d]
            )?;
        }
    }
    Ok(())
}

/// The smallest tail index the run measured (Hill's, or the failure runs').
fn measured_tail_index(ty: &TypeStats) -> Option<f64> {
    let hill = ty.settling.tail.as_ref().map(|t| t.value);
    let runs = ty.failure_run_rate.as_ref().and_then(|r| r.tail_index).map(|(k, _)| k);
    match (hill, runs) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// A second moment is trusted to its ± only when its own variance is
/// finite: a tail index above 4.
pub(crate) const RELIABLE_SE_TAIL_INDEX: f64 = 4.0;

/// The three second moments, settled or not, with the tail-index caveat.
fn print_moments(ty: &TypeStats, to: &mut impl Write) -> std::io::Result<()> {
    let st = &ty.settling;
    if st.all_settled() {
        writeln!(
            to,
            "  E||x||^2 = {}, E||x - x_hat||^2 = {}, E||x - x_hat^s||^2 = {}",
            pm(&ty.state2),
            pm(&ty.est2),
            pm(&ty.pred2)
        )?;
        if let Some(k) = measured_tail_index(ty).filter(|&k| k < RELIABLE_SE_TAIL_INDEX) {
            writeln!(
                to,
                "  (tail index {k:.2} < {RELIABLE_SE_TAIL_INDEX}: these second moments' own variance is infinite, \
                 so their ± are not reliable)"
            )?;
        }
    } else {
        writeln!(to, "  E||x||^2: {}", moment_text(&ty.state2, &st.state2))?;
        writeln!(to, "  E||x - x_hat||^2: {}", moment_text(&ty.est2, &st.est2))?;
        writeln!(to, "  E||x - x_hat^s||^2: {}", moment_text(&ty.pred2, &st.pred2))?;
    }
    if let Some(t) = &st.tail {
        writeln!(
            to,
            "  settling: tail index of ||x - x_hat^s|| {:.2} ± {:.2} (Hill, k = {}; second moments need > 2), second/first half of E||x - x_hat^s||^2 {:.3} ± {:.3}",
            t.value, t.se, t.k, st.pred2.half_ratio, st.pred2.half_ratio_se
        )?;
    }
    Ok(())
}

/// The simulated failure runs beside the coupled model's.
fn print_runs(
    ty: &TypeStats,
    coupled: Option<&CoupledPrediction>,
    to: &mut impl Write,
) -> std::io::Result<()> {
    let Some(r) = &ty.failure_run_rate else { return Ok(()) };
    let index = match r.tail_index {
        Some((k, (lo, hi))) => format!(", tail index {k:.2} [{lo:.2}, {hi:.2}]"),
        None => String::new(),
    };
    let model =
        coupled.map_or(String::new(), |c| format!("; coupled model lambda* = {:.4}", c.failure_run_rate));
    writeln!(
        to,
        "  failure runs: simulated decay rate lambda = {:.4} [{:.4}, {:.4}] (events after >= {} failed periods, {} of them){index}{model}",
        r.value, r.interval.0, r.interval.1, r.from_run, r.events
    )
}

/// Why a simulation has no analytic columns, in words.
fn no_model_reason(job: &crate::simulate::spec::SimulateSpec) -> &'static str {
    use crate::simulate::spec::SimTrigger;
    if job.fixed_delivery.is_some() {
        "check mode: network.delivery delivers each event independently; `etde evolve` on this job gives the model at that delivery"
    } else if matches!(job.trigger, SimTrigger::Bernoulli(_)) {
        "Bernoulli events (test mode), not thresholds"
    } else if job.loops.iter().any(|l| l.a.nrows() > 1) {
        "plants of order n > 1"
    } else {
        "the models could not be computed at these thresholds"
    }
}
