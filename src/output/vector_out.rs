//! The HDF5 layout and the table of an order-n `evolve` run.

use super::H5Writer;
use crate::error::EtdeError;
use crate::runs::VectorOutput;
use nalgebra::DMatrix;

fn rows(m: &DMatrix<f64>) -> Vec<f64> {
    (0..m.nrows()).flat_map(|i| (0..m.ncols()).map(move |j| m[(i, j)])).collect()
}

/// Write an order-n `evolve` result.
pub(crate) fn write_vector(w: &H5Writer, out: &VectorOutput) -> Result<(), EtdeError> {
    write_system(w, out)?;
    write_vector_thresholds(w, out)?;
    write_quadrature(w, out)?;
    write_particles(w, out)?;
    write_bounds_and_markov(w, out)?;
    write_vector_densities(w, out)?;
    write_cdfs(w, out)?;
    Ok(())
}

/// `system/*`: the plant.
fn write_system(w: &H5Writer, out: &VectorOutput) -> Result<(), EtdeError> {
    let job = &out.job;
    let n = job.plant.n();
    w.f64_2d("system/A", &rows(job.plant.a()), n, n, "1", "plant matrix A (rows)")?;
    w.f64_2d("system/noise_cov", &rows(job.plant.noise_cov()), n, n, "state^2", "noise covariance Σw")?;
    w.f64_2d(
        "system/trigger_weight",
        &rows(job.plant.weight()),
        n,
        n,
        "1/state^2·state^2",
        "trigger weight W: event when xᵀWx > Δ²",
    )?;
    w.f64_scalar("system/spectral_radius", job.plant.spectral_radius(), "1", "ρ(A)")
}

/// The method, the thresholds (and their targets), the delivery and the joint network.
fn write_vector_thresholds(w: &H5Writer, out: &VectorOutput) -> Result<(), EtdeError> {
    let job = &out.job;
    w.group_attr("evolution", "method", job.method.name())?;
    w.f64_1d("evolution/thresholds", out.thresholds(), "state", "Δ_d, d = 1..D")?;
    if let Some(t) = &job.targets {
        w.f64_1d("thresholds/delta", out.thresholds(), "state", "Δ_d for the targets, d = 1..D")?;
        w.f64_1d("thresholds/p_event_target", t, "1", "target p_γ,d of the policy, d = 1..D")?;
        w.f64_1d("thresholds/p_event", out.p_event(), "1", "achieved p_γ,d, d = 1..D")?;
        if let Some(q) = &out.quadrature {
            w.f64_1d(
                "thresholds/delta_error_estimate",
                &q.threshold_error,
                "state",
                "|Δ_d(rule) − Δ_d(refined rule)| + rounding",
            )?;
        }
        if let Some(p) = &out.particles {
            w.f64_1d(
                "thresholds/delta_se",
                &p.thresholds_se,
                "state",
                "standard error of Δ_d (replications' particle quantiles)",
            )?;
        }
    }
    w.f64_scalar(
        "evolution/delivery",
        out.delivery,
        "1",
        "delivery probability s (given, or the joint fixed point's)",
    )?;
    if let (Some(j), crate::config::NetworkChoice::Csma { csma, nodes }) = (&out.joint, &job.network) {
        super::write_joint(w, "network", csma, *nodes, j)?;
    }
    Ok(())
}

/// `evolution/*` of the quadrature (and lattice) methods.
fn write_quadrature(w: &H5Writer, out: &VectorOutput) -> Result<(), EtdeError> {
    let n = out.job.plant.n();
    let d = out.thresholds().len();
    if let Some(q) = &out.quadrature {
        w.f64_1d(
            "evolution/p_event",
            &q.p_event,
            "1",
            "p_γ,d = P_{φ_{d−1}}(xᵀWx > Δ_d²), d = 1..D (refined rule)",
        )?;
        w.f64_1d(
            "evolution/p_event_error_estimate",
            &q.p_event_error,
            "1",
            "|p_γ,d(rule) − p_γ,d(refined rule)| + rounding",
        )?;
        w.f64_1d("evolution/variance_predicted", &q.cov_trace, "state^2", "tr Cov φ_d, d = 0..D")?;
        w.f64_1d(
            "evolution/variance_predicted_error_estimate",
            &q.cov_trace_error,
            "state^2",
            "error estimate of tr Cov φ_d (refined rule)",
        )?;
        let cov: Vec<f64> = q.covariance.iter().flat_map(rows).collect();
        w.f64_nd("evolution/covariance", &cov, &[d + 1, n, n], "state^2", "Cov φ_d, d = 0..D")?;
        let mean: Vec<f64> = q.mean.iter().flatten().copied().collect();
        w.f64_2d("evolution/mean", &mean, d + 1, n, "state", "E φ_d, d = 0..D")?;
        w.u64_1d(
            "evolution/nodes_per_ball",
            &[q.nodes.0 as u64, q.nodes.1 as u64],
            "1",
            "quadrature nodes per ball: reported (refined) rule, base rule",
        )?;
        if let Some(g) = &q.grid {
            w.u64_1d(
                "evolution/grid_points",
                &[g.points.0 as u64, g.points.1 as u64],
                "1",
                "lattice points at D: reported (refined) run, base run",
            )?;
            let shape: Vec<u64> = g.shape.iter().map(|&k| k as u64).collect();
            w.u64_1d("evolution/grid_shape", &shape, "1", "the refined run's lattice cells per axis at D")?;
            w.u64_1d(
                "evolution/grid_refits",
                &[g.regrids as u64],
                "1",
                "frames refitted along the way (refined run)",
            )?;
            w.f64_1d(
                "evolution/mass_outside_grid_estimate",
                &g.edge_mass,
                "1",
                "largest mass in the lattice box's two-cell edge layer up to d (both runs): what the periodic lattice \
                 may have wrapped; included in the error estimates; d = 0..D",
            )?;
        }
    }
    Ok(())
}

/// `evolution/*` of the particle method.
fn write_particles(w: &H5Writer, out: &VectorOutput) -> Result<(), EtdeError> {
    let job = &out.job;
    if let Some(p) = &out.particles {
        w.f64_1d(
            "evolution/p_event",
            &p.p_event,
            "1",
            "p_γ,d, d = 1..D (particles: mean over replications)",
        )?;
        w.f64_1d("evolution/p_event_se", &p.p_event_se, "1", "standard error of p_γ,d (replications)")?;
        w.f64_1d(
            "evolution/variance_predicted",
            &p.cov_trace,
            "state^2",
            "tr Cov φ_d, d = 0..D (particles)",
        )?;
        w.f64_1d(
            "evolution/variance_predicted_se",
            &p.cov_trace_se,
            "state^2",
            "standard error of tr Cov φ_d",
        )?;
        w.u64_1d(
            "evolution/particle_steps",
            &[p.particle_steps],
            "1",
            "particle-steps done (all replications)",
        )?;
        w.u64_1d(
            "evolution/particles",
            &[job.particles.particles as u64, job.particles.replications as u64, job.particles.seed],
            "1",
            "particles per replication, replications, seed",
        )?;
    }
    Ok(())
}

/// The variance bounds, `‖A‖₂`, the stability conditions and `markov/*`.
fn write_bounds_and_markov(w: &H5Writer, out: &VectorOutput) -> Result<(), EtdeError> {
    let job = &out.job;
    let d = out.thresholds().len();
    w.f64_1d(
        "evolution/variance_bound",
        &job.plant.bound_traces(d),
        "state^2",
        "tr P̂_d, P̂_d = ρ(A)² P̂_{d−1} + Σw (Lemma 4; may fail for non-normal A)",
    )?;
    w.f64_1d(
        "evolution/variance_bound_norm",
        &job.plant.norm_bound_traces(d),
        "state^2",
        "m_d = ‖A‖₂² m_{d−1} + tr Σw: a bound on E‖x‖² ≥ tr Cov φ_d for any A (W = I; for W ≠ I not proved)",
    )?;
    w.f64_scalar("system/norm2", job.plant.norm2(), "1", "‖A‖₂ (largest singular value)")?;
    super::write_stability(w, "", &out.stability)?;
    if let Some(r) = &out.stability_norm {
        super::write_stability(w, "norm", r)?;
        w.group_attr(
            "norm/stability",
            "note",
            "the conditions with ‖A‖₂ in place of ρ(A) and the norm bound on E‖x‖² (A is not normal)",
        )?;
    }
    w.f64_1d("markov/pi_idle", &out.idle.pi_idle, "1", "π(I,d), d = 0..D")?;
    w.f64_scalar("markov/tail_mass", out.idle.tail_mass, "1", "Σ_{d>D} π(I,d) (geometric continuation)")
}

/// `density/d_*`: the stored grids and 2-D planes.
fn write_vector_densities(w: &H5Writer, out: &VectorOutput) -> Result<(), EtdeError> {
    let n = out.job.plant.n();
    for k in &out.delays {
        let g = format!("density/d_{}", k.d);
        for (i, c) in k.coords.iter().enumerate() {
            w.f64_1d(&format!("{g}/x{}", i + 1), c, "state", &format!("grid along state axis {}", i + 1))?;
        }
        for p in &k.planes {
            let (a, b) = p.axes;
            let what = if n == 2 {
                format!("φ_{} on x1 × x2 (row-major, x1 first)", k.d)
            } else {
                format!("2-D marginal of φ_{} on x{} × x{}", k.d, a + 1, b + 1)
            };
            let path = format!("{g}/{}", p.name);
            w.f64_2d(&path, &p.values, k.coords[a].len(), k.coords[b].len(), "1/state^2", &what)?;
            w.set_dims(&path, &[&format!("x{}", a + 1), &format!("x{}", b + 1)]);
        }
    }
    Ok(())
}

fn t_of(out: &VectorOutput, d: usize) -> f64 {
    match (&out.quadrature, &out.particles) {
        (Some(q), _) => q.cov_trace[d],
        (_, Some(p)) => p.cov_trace[d] - 4.0 * p.cov_trace_se[d],
        _ => f64::NAN,
    }
}

/// Radial CDFs as in 1-D (`/majorization/radius`, `cdf`, `cdf_bound`, one
/// row per kept delay, listed in `delays`): `cdf` is the rearranged CDF
/// (n = 2), `cdf_ball` the plain `P(‖x‖ ≤ r)`.
fn write_cdfs(w: &H5Writer, out: &VectorOutput) -> Result<(), EtdeError> {
    let rows = &out.delays;
    let Some(first) = rows.first() else { return Ok(()) };
    let (nd, nr) = (rows.len(), first.radius.len());
    let flat = |f: &dyn Fn(&crate::runs::DelayOutput) -> &[f64]| -> Vec<f64> {
        rows.iter().flat_map(|r| f(r).iter().copied()).collect()
    };
    let delays: Vec<u64> = rows.iter().map(|r| r.d as u64).collect();
    w.u64_1d("majorization/delays", &delays, "1", "the delay d of each row")?;
    w.f64_2d("majorization/radius", &flat(&|r| &r.radius), nd, nr, "state", "radius grid per kept d (rows)")?;
    w.f64_2d(
        "majorization/cdf_ball",
        &flat(&|r| &r.cdf),
        nd,
        nr,
        "1",
        "P_{φ_d}(‖x‖ ≤ r), the mass in the Euclidean ball (not rearranged); rows as delays",
    )?;
    w.f64_2d(
        "majorization/cdf_bound",
        &flat(&|r| &r.cdf_bound),
        nd,
        nr,
        "1",
        "P(‖x‖ ≤ r), x ~ N(0, P̂_d); rows as delays",
    )?;
    if rows.iter().all(|r| r.cdf_rearranged.is_some()) {
        let empty: &[f64] = &[];
        w.f64_2d(
            "majorization/cdf",
            &flat(&|r| r.cdf_rearranged.as_deref().unwrap_or(empty)),
            nd,
            nr,
            "1",
            "F_d(r): mass of the symmetric decreasing rearrangement of φ_d within ‖x‖ ≤ r (level set of area πr², 241² grid); rows as delays",
        )?;
        w.f64_2d(
            "majorization/cdf_error_estimate",
            &flat(&|r| r.cdf_rearranged_error.as_deref().unwrap_or(empty)),
            nd,
            nr,
            "1",
            "|F_d(r) on 241² − on 121²| (grid-limited, first order)",
        )?;
    }
    Ok(())
}

/// The table of an order-n run.
pub(crate) fn print_vector(out: &VectorOutput, to: &mut dyn std::io::Write) -> std::io::Result<()> {
    let job = &out.job;
    let th = out.thresholds();
    let bound = job.plant.bound_traces(th.len());
    let over: Vec<usize> = (0..=th.len()).filter(|&d| t_of(out, d) > bound[d]).collect();
    writeln!(
        to,
        "order-n plant: n = {}, ρ(A) = {:.6}, ‖A‖₂ = {:.6}, s = {}, method {}",
        job.plant.n(),
        job.plant.spectral_radius(),
        job.plant.norm2(),
        out.delivery,
        job.method.name()
    )?;
    let (p, pe, t, te, what) = match (&out.quadrature, &out.particles) {
        (Some(q), _) => {
            writeln!(to, "quadrature nodes per ball: {} (error estimate from {})", q.nodes.0, q.nodes.1)?;
            if let Some(g) = &q.grid {
                writeln!(
                    to,
                    "grid: {:?} = {} points at D (error estimate from {}), {} frame refits, edge-layer mass <= {:.1e}",
                    g.shape,
                    g.points.0,
                    g.points.1,
                    g.regrids,
                    crate::reduce::max_nan(g.edge_mass.iter().copied())
                )?;
            }
            (&q.p_event, &q.p_event_error, &q.cov_trace, &q.cov_trace_error, "±")
        }
        (_, Some(pp)) => {
            writeln!(
                to,
                "particles: {} × {} replications (seed {}); ± is one standard error",
                job.particles.particles, job.particles.replications, job.particles.seed
            )?;
            (&pp.p_event, &pp.p_event_se, &pp.cov_trace, &pp.cov_trace_se, "± SE")
        }
        _ => return Ok(()),
    };
    writeln!(
        to,
        "{:>4} {:>10} {:>20} {:>10} {:>18} {:>10} {:>14} {:>12}",
        "d", "Δ_d", "p_event", what, "tr Cov φ_d", what, "tr P̂_d", "π(I,d)"
    )?;
    for d in 0..=th.len() {
        let (delta, pd, ped) = if d == 0 {
            ("-".to_string(), "-".to_string(), "-".to_string())
        } else {
            (format!("{:.6}", th[d - 1]), format!("{:.15}", p[d - 1]), format!("{:.1e}", pe[d - 1]))
        };
        writeln!(
            to,
            "{d:>4} {delta:>10} {pd:>20} {ped:>10} {:>18.12} {:>10.1e} {:>14.6} {:>12.9}",
            t[d], te[d], bound[d], out.idle.pi_idle[d]
        )?;
    }
    super::print_stability(&out.stability, &mut *to)?;
    if let Some(r) = &out.stability_norm {
        writeln!(to, "with ‖A‖₂ = {:.6} in place of ρ(A) (A is not normal):", job.plant.norm2())?;
        super::print_stability(r, &mut *to)?;
    }
    if !over.is_empty() {
        writeln!(
            to,
            "note: tr Cov φ_d exceeds Lemma 4's tr P̂_d (ρ(A)) at d = {:?}: A is not normal (‖A‖₂ = {:.6} > ρ(A)); \
             /evolution/variance_bound_norm (‖A‖₂) is a bound for any A with W = I",
            over,
            job.plant.norm2()
        )?;
    }
    Ok(())
}
