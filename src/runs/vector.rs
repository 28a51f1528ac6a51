//! `etde evolve` for a plant of order n: the quadrature or particle
//! engine, π(I,d), densities on grids (2-D marginals for n = 3) and radial
//! CDFs against the Gaussian bound.

use crate::config::{NetworkChoice, VectorJob};
use crate::engine::markov::{idle_distribution, IdleDistribution};
use crate::engine::scalar::EvolutionParams;
use crate::engine::vector::{
    ball, solve, KeptDensity, ParticleEvolution, VectorEvolution, VectorRequest, VectorSolution,
};
use crate::engine::Schedule;
use crate::error::EtdeError;
use crate::model::fixed_point::{self, FixedPointParams};
use crate::model::joint::{self, JointSolution, LoopType};
use crate::model::network::Csma;
use crate::model::stability::{self, PlantBound, StabilityInput, StabilityReport};
use crate::par::Par;
use crate::progress::Progress;
use nalgebra::DMatrix;

/// Points per axis of the density grids.
pub(crate) const DENSITY_GRID_POINTS: usize = 81;
/// Radii of the radial CDFs (half as many for n = 3).
pub(crate) const CDF_RADII: usize = 32;

/// A density on a grid (or its 2-D marginal on axes `a`, `b`).
#[derive(Debug, Clone)]
pub struct Plane {
    /// Dataset name (`phi`, or `phi_x1x2` … for n = 3).
    pub name: String,
    /// The axes (0-based).
    pub axes: (usize, usize),
    /// Values, row-major over (axis a, axis b).
    pub values: Vec<f64>,
}

/// The kept outputs of one delay.
#[derive(Debug, Clone)]
pub struct DelayOutput {
    /// `d`.
    pub d: usize,
    /// Grid coordinates per state axis.
    pub coords: Vec<Vec<f64>>,
    /// Densities / marginals.
    pub planes: Vec<Plane>,
    /// Radii of the CDF.
    pub radius: Vec<f64>,
    /// `F_d(r) = P_{φ_d}(‖x‖ ≤ r)`.
    pub cdf: Vec<f64>,
    /// The same for the bound `N(0, P̂_d)`.
    pub cdf_bound: Vec<f64>,
    /// n = 2: `F*_d(r)`, the CDF of the symmetric decreasing rearrangement
    /// (the mass of the level set of φ_d whose area is πr²), from a grid.
    pub cdf_rearranged: Option<Vec<f64>>,
    /// Its error estimate: the change from a grid of half the resolution.
    pub cdf_rearranged_error: Option<Vec<f64>>,
}

/// Everything `evolve` produces for an order-n plant.
#[derive(Debug, Clone)]
pub struct VectorOutput {
    /// The job.
    pub job: VectorJob,
    /// The quadrature or grid engine's results.
    pub quadrature: Option<VectorEvolution>,
    /// The particle engine's results.
    pub particles: Option<ParticleEvolution>,
    /// `π(I, d)` at the computed event probabilities.
    pub idle: IdleDistribution,
    /// Kept densities and CDFs (quadrature).
    pub delays: Vec<DelayOutput>,
    /// The delivery probability used (given, or the fixed point's).
    pub delivery: f64,
    /// The joint fixed point with the CSMA network, when the job gave one.
    pub joint: Option<crate::model::joint::JointSolution>,
    /// The paper's stability conditions with ρ(A) and Lemma 4's bound.
    pub stability: StabilityReport,
    /// The same with ‖A‖₂ and the norm bound (only for non-normal A,
    /// where ρ(A) < ‖A‖₂ and Lemma 4 can fail).
    pub stability_norm: Option<StabilityReport>,
}

impl VectorOutput {
    /// `Δ_d`, `d = 1..=D` (given or synthesized).
    pub fn thresholds(&self) -> &[f64] {
        match (&self.quadrature, &self.particles) {
            (Some(q), _) => &q.thresholds,
            (None, Some(p)) => &p.thresholds,
            _ => &[],
        }
    }

    /// `p_γ,d`, `d = 1..=D`.
    pub fn p_event(&self) -> &[f64] {
        match (&self.quadrature, &self.particles) {
            (Some(q), _) => &q.p_event,
            (None, Some(p)) => &p.p_event,
            _ => &[],
        }
    }
}

fn gaussian_at(points: &[f64], cov: &DMatrix<f64>) -> Vec<f64> {
    let n = cov.nrows();
    let Some(l) = cov.clone().cholesky().map(|c| c.l()) else { return vec![f64::NAN; points.len() / n] };
    let det: f64 = (0..n).map(|i| l[(i, i)]).product();
    let norm = 1.0 / (std::f64::consts::TAU.powf(n as f64 / 2.0) * det);
    let linv = l.try_inverse().unwrap_or_else(|| DMatrix::identity(n, n));
    points
        .chunks_exact(n)
        .map(|x| {
            let mut r2 = 0.0;
            for i in 0..n {
                let z: f64 = (0..n).map(|j| linv[(i, j)] * x[j]).sum();
                r2 += z * z;
            }
            norm * (-0.5 * r2).exp()
        })
        .collect()
}

fn delay_output(
    m: &KeptDensity,
    d: usize,
    bound: &DMatrix<f64>,
    rearranged: bool,
) -> Result<DelayOutput, EtdeError> {
    let n = m.plant().n();
    let (mean, cov) = m.moments();
    let coords: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let half = 6.0 * cov[(i, i)].sqrt();
            let k = DENSITY_GRID_POINTS;
            (0..k).map(|j| mean[i] - half + 2.0 * half * j as f64 / (k - 1) as f64).collect()
        })
        .collect();
    let mut planes = Vec::new();
    match n {
        1 => {}
        2 => planes.push(Plane {
            name: "phi".into(),
            axes: (0, 1),
            values: m.marginal2(0, 1, &coords[0], &coords[1]),
        }),
        _ => {
            for (a, b) in [(0, 1), (0, 2), (1, 2)] {
                planes.push(Plane {
                    name: format!("phi_x{}x{}", a + 1, b + 1),
                    axes: (a, b),
                    values: m.marginal2(a, b, &coords[a], &coords[b]),
                });
            }
        }
    }
    // Radial CDFs out to 6 standard deviations of the wider of φ_d and
    // its bound.
    let spread = (cov.trace() + mean.iter().map(|x| x * x).sum::<f64>()).max(bound.trace()).sqrt();
    let rmax = 6.0 * spread;
    // 3-D shells are costly (directions² × radii × mixture components):
    // fewer radii and directions there.
    let (radii, per_panel, angular) = match n {
        1 => (CDF_RADII, 4, 2),
        2 => (CDF_RADII, 4, 64),
        _ => (CDF_RADII / 2, 3, 24),
    };
    let radius: Vec<f64> = (1..=radii).map(|k| rmax * k as f64 / radii as f64).collect();
    let (pts, w, panel) = ball::shells(n, &radius, per_panel, angular)?;
    let f = m.density(&pts);
    let g = gaussian_at(&pts, bound);
    let mut cdf = vec![0.0; radii];
    let mut cdf_bound = vec![0.0; radii];
    for ((fi, gi), (wi, &k)) in f.iter().zip(&g).zip(w.iter().zip(&panel)) {
        cdf[k] += fi * wi;
        cdf_bound[k] += gi * wi;
    }
    for k in 1..radii {
        cdf[k] += cdf[k - 1];
        cdf_bound[k] += cdf_bound[k - 1];
    }
    let (cdf_rearranged, cdf_rearranged_error) =
        match rearranged.then(|| m.rearranged_cdf(&radius)).transpose()? {
            Some(Some((f, e))) => (Some(f), Some(e)),
            _ => (None, None),
        };
    let out = DelayOutput { d, coords, planes, radius, cdf, cdf_bound, cdf_rearranged, cdf_rearranged_error };
    finite_outputs(&out)?;
    Ok(out)
}

/// Refuse to store a kept density, marginal or CDF that is not finite
/// (an overflow in its evaluation): a numerical failure, exit 1.
fn finite_outputs(o: &DelayOutput) -> Result<(), EtdeError> {
    let mut named: Vec<(&str, &[f64])> =
        vec![("the radial CDF", &o.cdf), ("the bound's radial CDF", &o.cdf_bound)];
    named.extend(o.coords.iter().map(|c| ("the density grid's coordinates", c.as_slice())));
    named.extend(o.planes.iter().map(|p| (p.name.as_str(), p.values.as_slice())));
    if let Some(c) = &o.cdf_rearranged {
        named.push(("the rearranged CDF", c));
    }
    for (what, v) in named {
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            return Err(EtdeError::Numerics(format!(
                "{what} of φ_{} came out as {x} (overflow in its evaluation); nothing was written. \
                 Rescale the state (smaller noise_cov and thresholds), or keep fewer densities with [output] densities",
                o.d
            )));
        }
    }
    Ok(())
}

/// Evaluation work (density evaluations × mixture components) that the
/// default `[output] densities` may spend on the kept densities' grids and
/// CDFs of an order-n run: about two seconds on two cores. The mixture of
/// `φ_d` has `d × nodes` components, so at long horizons the default
/// grids would otherwise cost far more than the evolution.
pub(crate) const DEFAULT_OUTPUT_WORK: f64 = 2e8;

/// Points at which a kept density is evaluated (grids and CDF shells).
fn output_points(n: usize) -> usize {
    let grid = DENSITY_GRID_POINTS * DENSITY_GRID_POINTS;
    match n {
        1 => CDF_RADII * 8,
        2 => grid + CDF_RADII * 4 * 64,
        _ => 3 * grid + CDF_RADII / 2 * 3 * 12 * 24,
    }
}

/// The kept densities whose outputs are written: all when `[output]
/// densities` was given or the engine is the grid; by default those of the
/// first delays whose evaluation work fits [`DEFAULT_OUTPUT_WORK`] (always
/// `d = 0`), with a note naming the key when some are left out.
fn outputs_kept(kept: &[(usize, KeptDensity)], given: bool, n: usize) -> &[(usize, KeptDensity)] {
    // A lattice's outputs cost the same at every d: only mixtures grow.
    if given || kept.iter().all(|(_, m)| !matches!(m, KeptDensity::Mixture(_))) {
        return kept;
    }
    let points = output_points(n);
    let mut work = 0.0;
    let take = kept
        .iter()
        .position(|(_, m)| {
            work += m.evaluation_work(points);
            work > DEFAULT_OUTPUT_WORK
        })
        .unwrap_or(kept.len())
        .max(1)
        .min(kept.len());
    if take < kept.len() {
        tracing::warn!(
            "densities written for d = 0..={} of the {} kept by default (each later one costs more: its mixture has \
             d × nodes components); [output] densities = \"all\" or a list of delays writes others",
            kept[take - 1].0,
            kept.len()
        );
    }
    &kept[..take]
}

/// `τ(s) = π(I,0)/s` of the job's loop along its thresholds at delivery `s`.
fn event_rate(job: &VectorJob, s: f64, par: Par, progress: &Progress) -> Result<f64, EtdeError> {
    let req =
        VectorRequest::new(&job.plant, Schedule::Thresholds(job.thresholds.clone()), s).engine(job.engine());
    let p = solve(&req, par, progress)?;
    Ok(idle_distribution(p.p_event(), s).pi_idle[0] / s)
}

/// The joint fixed point of M identical order-n loops and the network:
/// with targets the event rate follows from them alone (the 1-D solver's
/// path); with thresholds a bracketed root-find on `s = network(τ(s))`,
/// each evaluation a full order-n evolution.
fn joint_solution(
    job: &VectorJob,
    csma: &Csma,
    nodes: usize,
    par: Par,
    progress: &Progress,
) -> Result<JointSolution, EtdeError> {
    let fp = FixedPointParams::default();
    if csma.model == crate::model::network::NetworkModel::Coupled {
        return Err(crate::error::invalid(
            "network.model",
            "\"coupled\"",
            "\"bianchi\" or \"exact\" for plants of order n > 1 (the coupled model's class-resolved evolution is \
             scalar; etde simulate measures the real network for any order)",
        ));
    }
    if let Some(t) = &job.targets {
        let lt = LoopType {
            a: 0.0,
            noise_var: 1.0,
            schedule: Schedule::Targets(t.clone()),
            count: nodes,
            auto: false,
        };
        return joint::solve(&[lt], csma, &EvolutionParams::default(), &fp, progress);
    }
    let (s, report) = fixed_point::solve_bracketed(&fp, |s| {
        Ok(csma.state_types(&[(event_rate(job, s, par, progress)?, nodes)]).delivery[0])
    })?;
    let tau = event_rate(job, s, par, progress)?;
    let by_type = csma.state_types(&[(tau, nodes)]);
    let network = by_type.expand(&vec![0; nodes], csma.attempts());
    Ok(JointSolution {
        delivery: vec![s],
        event_rate: vec![tau],
        network,
        by_type,
        report,
        delivery_horizon_error: vec![0.0],
        event_rate_horizon_error: vec![0.0],
        coupled: None,
    })
}

/// The majorizing covariances `P̂_d = ρ² P̂_{d−1} + Σw`, `d = 0..=D`.
fn bound_covariances(job: &VectorJob, d_max: usize) -> Vec<DMatrix<f64>> {
    let r2 = job.plant.spectral_radius().powi(2);
    let mut v = vec![job.plant.noise_cov().clone()];
    for _ in 0..d_max {
        let next = v[v.len() - 1].clone() * r2 + job.plant.noise_cov();
        v.push(next);
    }
    v
}

/// Run a validated order-n job: `evolve` along given thresholds, or
/// `thresholds` (synthesis for the policy's targets, then the evolution).
pub(crate) fn run_vector_evolve(
    job: VectorJob,
    par: Par,
    progress: &Progress,
) -> Result<VectorOutput, EtdeError> {
    let d_max = job.targets.as_ref().map_or(job.thresholds.len(), |t| t.len());
    let keep: Vec<usize> = (0..=d_max).filter(|&d| job.densities.keeps(d)).collect();
    let (s, joint) = match &job.network {
        NetworkChoice::Fixed { delivery, .. } => (*delivery, None),
        NetworkChoice::Csma { csma, nodes } => {
            let j = joint_solution(&job, csma, *nodes, par, progress)?;
            (j.delivery[0], Some(j))
        }
    };
    let plant = &job.plant;
    let schedule = match &job.targets {
        None => Schedule::Thresholds(job.thresholds.clone()),
        Some(t) => Schedule::Targets(t.clone()),
    };
    let req = VectorRequest::new(plant, schedule, s).keep(keep).engine(job.engine());
    let solution = solve(&req, par, progress)?;
    let p = solution.p_event().to_vec();
    let idle = idle_distribution(&p, s);
    let (quadrature, particles) = match solution {
        VectorSolution::Densities(e) => (Some(e), None),
        VectorSolution::Particles(p) => (None, Some(p)),
    };
    let bounds = bound_covariances(&job, d_max);
    let delays = match &quadrature {
        Some(q) => {
            let kept = outputs_kept(&q.kept, job.densities_given, job.plant.n());
            kept.iter()
                .enumerate()
                .map(|(i, (d, m))| {
                    progress.report("order-n outputs: kept density", i + 1, Some(kept.len()));
                    delay_output(m, *d, &bounds[*d], job.rearranged)
                })
                .collect::<Result<Vec<_>, _>>()?
        }
        None => vec![],
    };
    let trace: Vec<f64> = match (&quadrature, &particles) {
        (Some(q), _) => q.cov_trace.clone(),
        (_, Some(p)) => p.cov_trace.clone(),
        _ => vec![],
    };
    let constant = job.targets.as_ref().and_then(|t| {
        let first = *t.first()?;
        t.iter().all(|v| v.to_bits() == first.to_bits()).then_some(first)
    });
    let busy = joint.as_ref().map(|j| j.by_type.busy[0]);
    let thresholds: &[f64] = match (&quadrature, &particles) {
        (Some(q), _) => &q.thresholds,
        (_, Some(p)) => &p.thresholds,
        _ => &job.thresholds,
    };
    let report_with = |rho: f64, bound: &[f64]| {
        stability::report(&StabilityInput {
            deliveries: &[],
            rho,
            noise_trace: job.plant.noise_cov().trace(),
            p_event: &p,
            delivery: s,
            variance_predicted: &trace,
            variance_bound: bound,
            idle: &idle,
            constant_policy: constant,
            busy,
            limit: None,
            worst: job.network.worst_contention(),
            bound: job.threshold_bound.clone(),
            plant: PlantBound {
                a: job.plant.a().clone(),
                noise_cov: job.plant.noise_cov().clone(),
                weight_min: job.plant.weight().clone().symmetric_eigenvalues().min(),
                delta_max: stability::delta_max(thresholds),
            },
        })
    };
    let stability = report_with(job.plant.spectral_radius(), &job.plant.bound_traces(d_max));
    let normal =
        job.plant.norm2() <= job.plant.spectral_radius() * (1.0 + crate::tolerances::NORMAL_MATRIX_TOL);
    let stability_norm =
        (!normal).then(|| report_with(job.plant.norm2(), &job.plant.norm_bound_traces(d_max)));
    Ok(VectorOutput {
        job,
        quadrature,
        particles,
        idle,
        delays,
        delivery: s,
        joint,
        stability,
        stability_norm,
    })
}
