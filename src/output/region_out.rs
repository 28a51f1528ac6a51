//! HDF5 and stdout of `etde region`.

use super::H5Writer;
use crate::error::EtdeError;
use crate::model::region::{RegionProblem, RegionResult};
use std::io::Write;

/// Write `/region/…`.
pub(crate) fn write_region(w: &H5Writer, pb: &RegionProblem, r: &RegionResult) -> Result<(), EtdeError> {
    let shape = (pb.p_event.len(), pb.persistence.len());
    w.f64_1d("/region/p_event", &pb.p_event, "1", "constant-policy event probability p_gamma (rows)")?;
    w.f64_1d("/region/persistence", &pb.persistence, "1", "persistence p_alpha (columns)")?;
    let m = format!("M = {}, R = {}, model {:?}", pb.nodes, pb.attempts, pb.model);
    let (rel, delivery) = if pb.coupled.is_some() {
        (
            format!("pi(I,0) = tau s_bar (coupled model: tau the event rate, s_bar the mean delivery of an event); {m}"),
            "mean delivery probability of an event s_bar = pi(I,0)/tau (coupled model)",
        )
    } else {
        (format!("pi(I,0) = p_gamma s; {m}"), "delivery probability s")
    };
    w.f64_2d("/region/reliability", &r.reliability, shape.0, shape.1, "1", &rel)?;
    w.f64_2d("/region/loss", &r.loss, shape.0, shape.1, "1", "p_l = 1 - pi(I,0)")?;
    w.f64_2d("/region/busy", &r.busy, shape.0, shape.1, "1", "aggregate busy probability 1 - s/p_alpha")?;
    w.f64_2d("/region/delivery", &r.delivery, shape.0, shape.1, "1", delivery)?;
    w.u8_2d("/region/stable", &r.stable[0], shape, "1", &stable_text(pb, pb.rho[0]))?;
    if let (Some(m), Some(cr)) = (&r.coupled, &pb.coupled) {
        write_coupled(w, pb, cr, m)?;
    }
    w.f64_1d(
        "/region/worst_contention_delivery",
        &r.worst_contention_delivery,
        "1",
        "s_worst per persistence (columns): delivery of a pending loop when every other loop contends from the \
         first attempt (exact protocol)",
    )?;
    let ratio: Vec<f64> = r
        .worst_contention_delivery
        .iter()
        .map(|&s| crate::model::certificate::worst_contention_ratio(s, pb.rho[0]))
        .collect();
    w.f64_1d(
        "/region/worst_contention_ratio",
        &ratio,
        "1",
        &format!("r = (1 - s_worst) rho^2 per persistence (columns), rho = {}", pb.rho[0]),
    )?;
    w.u8_2d(
        "/region/certified",
        &r.certified[0],
        shape,
        "1",
        &format!(
            "1 where the real-network certificate holds, (1 - s_worst) rho^2 < 1 with rho = {} (bounded thresholds)",
            pb.rho[0]
        ),
    )?;
    if pb.rho.len() > 1 {
        let dims = [pb.rho.len() - 1, shape.0, shape.1];
        w.f64_nd(
            "/region/compare/certified",
            &stacked(&r.certified),
            &dims,
            "1",
            "real-network certified masks (1/0) per compared rho, p_gamma rows, p_alpha columns",
        )?;
        w.f64_1d("/region/compare/rho", &pb.rho[1..], "1", "spectral radii compared (region.compare_a)")?;
        w.f64_nd(
            "/region/compare/stable",
            &stacked(&r.stable),
            &dims,
            "1",
            if pb.coupled.is_some() {
                "stable masks (1/0) per compared rho, computed by the coupled model (lambda* rho^2 < 1 with each \
                 plant's own thresholds), p_gamma rows, p_alpha columns"
            } else {
                "Theorem-2 stable masks (1/0) per compared rho, p_gamma rows, p_alpha columns"
            },
        )?;
        if let Some(m) = &r.coupled {
            w.f64_nd(
                "/region/compare/failed",
                &stacked(&m.failed),
                &dims,
                "1",
                "1 where the coupled model could not be computed for the compared rho (its mask reads 0 there)",
            )?;
            w.f64_nd(
                "/region/compare/failure_run_rate",
                &stacked(&m.failure_run_rate),
                &dims,
                "1",
                "lambda* per compared rho (coupled model, each plant's own thresholds), p_gamma rows, p_alpha columns",
            )?;
        }
    }
    Ok(())
}

/// The compared plants' maps (`rho[1..]`) stacked as one `n × P × Q`
/// float array.
fn stacked<T: Copy + Into<f64>>(maps: &[Vec<T>]) -> Vec<f64> {
    maps[1..].iter().flatten().map(|&v| v.into()).collect()
}

/// The `stable` mask's description: Theorem 2, or the coupled model's
/// computed verdict.
fn stable_text(pb: &RegionProblem, rho: f64) -> String {
    match &pb.coupled {
        None => format!("1 where Theorem 2 holds, (1 - p_gamma s) rho^2 < 1 with rho = {rho}, and busy < 1"),
        Some(cr) => format!(
            "1 where the coupled model computes finite variance, lambda* rho^2 < 1 with rho = {rho} (computed by \
             the coupled model: thresholds for p_gamma at d = 1..{})",
            cr.delays
        ),
    }
}

/// The coupled model's own maps.
fn write_coupled(
    w: &H5Writer,
    pb: &RegionProblem,
    cr: &crate::model::region::coupled::CoupledRegion,
    m: &crate::model::region::CoupledMaps,
) -> Result<(), EtdeError> {
    let (p, q) = (pb.p_event.len(), pb.persistence.len());
    let rho = pb.rho[0];
    w.f64_2d(
        "/region/failure_run_rate",
        &m.failure_run_rate[0],
        p,
        q,
        "1",
        &format!(
            "lambda*, decay rate of runs of failed periods of a pending loop (coupled model, thresholds for p_gamma \
             at d = 1..{}, rho = {rho})",
            cr.delays
        ),
    )?;
    w.f64_2d(
        "/region/failure_run_rate_model_error",
        &m.failure_run_rate_model_error[0],
        p,
        q,
        "1",
        "model error estimate of lambda* (twice its change under the next lower closure, plus 1 %)",
    )?;
    let kappa: Vec<f64> =
        m.failure_run_rate[0].iter().map(|&l| crate::model::verdict::tail_index(l, rho)).collect();
    w.f64_2d(
        "/region/tail_index",
        &kappa,
        p,
        q,
        "1",
        &format!("tail index kappa = ln(1/lambda*) / ln rho of the error, rho = {rho} (coupled model)"),
    )?;
    w.f64_2d(
        "/region/reliability_model_error",
        &m.reliability_model_error,
        p,
        q,
        "1",
        "model error estimate of pi(I,0) (twice its change under the next lower closure, plus 1 %)",
    )?;
    w.u8_2d(
        "/region/failed",
        &m.failed[0],
        (p, q),
        "1",
        "1 where the coupled model could not be computed (the point's values are NaN; stdout gives the first reason)",
    )?;
    Ok(())
}

/// The stdout summary.
pub(crate) fn print_region(pb: &RegionProblem, r: &RegionResult, mut to: impl Write) -> std::io::Result<()> {
    writeln!(
        to,
        "constant-policy region: M = {}, R = {}, model {:?}, {} x {} grid (p_event {:.3}..{:.3}, persistence {:.3}..{:.3})",
        pb.nodes,
        pb.attempts,
        pb.model,
        pb.p_event.len(),
        pb.persistence.len(),
        pb.p_event[0],
        pb.p_event[pb.p_event.len() - 1],
        pb.persistence[0],
        pb.persistence[pb.persistence.len() - 1]
    )?;
    let q = pb.persistence.len();
    let basis =
        if pb.coupled.is_some() { "computed by the coupled model: lambda* rho^2 < 1" } else { "Theorem 2" };
    if let (Some(m), Some(cr)) = (&r.coupled, &pb.coupled) {
        writeln!(
            to,
            "  coupled network model: thresholds for p_event at d = 1..{} per point and plant; pi(I,0) model error \
             at most {:.1e}",
            cr.delays,
            m.reliability_model_error.iter().copied().filter(|v| v.is_finite()).fold(0.0, f64::max)
        )?;
        let failed: usize = m.failed.iter().flatten().map(|&v| usize::from(v)).sum();
        if let Some(why) = &m.first_failure {
            writeln!(
                to,
                "  {failed} of {} points could not be computed (NaN, /region/failed); first: {why}",
                m.failed.len() * r.delivery.len()
            )?;
        }
    }
    for (k, rho) in pb.rho.iter().enumerate() {
        let n_stable = r.stable[k].iter().filter(|&&v| v == 1).count();
        let best = r.stable[k]
            .iter()
            .enumerate()
            .filter(|(i, &v)| v == 1 && r.reliability[*i].is_finite())
            .max_by(|a, b| r.reliability[a.0].total_cmp(&r.reliability[b.0]));
        // Under the coupled model a compared plant has thresholds, and so a
        // reliability, of its own: only its mask is kept.
        let best = best.filter(|_| k == 0 || pb.coupled.is_none());
        match best {
            Some((i, _)) => writeln!(
                to,
                "  rho = {rho}: {n_stable} of {} points stable ({basis}); best reliability {:.6} at p_event = {:.4}, persistence = {:.4}",
                r.stable[k].len(),
                r.reliability[i],
                pb.p_event[i / q],
                pb.persistence[i % q]
            )?,
            None if n_stable > 0 => {
                writeln!(to, "  rho = {rho}: {n_stable} of {} points stable ({basis})", r.stable[k].len())?
            }
            None => writeln!(to, "  rho = {rho}: no stable point on the grid")?,
        }
        let cols: Vec<f64> = (0..q)
            .filter(|&j| r.certified[k].get(j).copied() == Some(1))
            .map(|j| pb.persistence[j])
            .collect();
        let exact = crate::model::certificate::certified_persistence_range(pb.nodes, pb.attempts, *rho)
            .map(|v| format!("; exactly {}", crate::model::certificate::describe_ranges(&v)))
            .unwrap_or_default();
        writeln!(
            to,
            "  rho = {rho}: certified in the real network at {} of {q} persistence columns{}{exact}",
            cols.len(),
            match (cols.first(), cols.last()) {
                (Some(a), Some(b)) => format!(" ({a:.4}..{b:.4} on the grid)"),
                _ => String::new(),
            }
        )?;
    }
    Ok(())
}
