//! Jobs with a plant of order n (`A` and `noise_cov` as n×n rows, an
//! optional `trigger_weight`, `numerics.method`): validated into a
//! [`VectorJob`] for the order-n engines.

use super::evolve::{delays_of, densities_of, thresholds, Delays};
use super::job::{JobFile, ScalarOrMatrix, SystemSpec};
use super::matrix::{matrix, order_of};
use super::network::{network_choice, NetworkChoice};
use super::range::{int_or, seed};
use crate::engine::scalar::DensitySelection;
use crate::engine::vector::{GridParams, ParticleParams, QuadratureParams, VectorPlant};
use crate::error::{invalid, EtdeError};
use crate::model::certificate::ThresholdBound;

/// The order-n engine of a job.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum VectorMethod {
    /// Gaussian mixture + ball quadrature (n ≤ 3).
    Quadrature,
    /// Lattice in a frame that moves with A + ball quadrature (n = 2, 3).
    Grid,
    /// Weighted particles (any n).
    Particles,
}

impl VectorMethod {
    /// The `numerics.method` word.
    pub fn name(self) -> &'static str {
        match self {
            VectorMethod::Quadrature => "quadrature",
            VectorMethod::Grid => "grid",
            VectorMethod::Particles => "particles",
        }
    }
}

/// A validated order-n `evolve` job (one loop, a fixed delivery
/// probability).
#[derive(Debug, Clone)]
pub struct VectorJob {
    /// The plant.
    pub plant: VectorPlant,
    /// `Δ_1..Δ_D` (`evolve`; empty for `thresholds`).
    pub thresholds: Vec<f64>,
    /// Target event probabilities `p_γ,1..p_γ,D` (`thresholds`).
    pub targets: Option<Vec<f64>>,
    /// `s` for a fixed delivery or busy probability (NaN with a CSMA
    /// network: the fixed point gives it).
    pub delivery: f64,
    /// The network: fixed, or CSMA with M identical loops (joint fixed point).
    pub network: NetworkChoice,
    /// Whether the policy's thresholds are bounded (the real-network
    /// certificate's premise).
    pub threshold_bound: ThresholdBound,
    /// The engine.
    pub method: VectorMethod,
    /// Quadrature tuning.
    pub quadrature: QuadratureParams,
    /// Grid tuning.
    pub grid: GridParams,
    /// Particle tuning.
    pub particles: ParticleParams,
    /// Which densities to keep.
    pub densities: DensitySelection,
    /// Whether `[output] densities` was given (else the default, which
    /// order-n runs trim to what their output work allows).
    pub densities_given: bool,
    /// Also the rearranged (symmetric decreasing) radial CDFs of the kept
    /// densities (`majorize`; n = 2, costly: a fine grid per delay).
    pub rearranged: bool,
}

impl VectorJob {
    /// The engine `method` names, with its settings.
    pub fn engine(&self) -> crate::engine::vector::VectorEngine {
        use crate::engine::vector::VectorEngine;
        match self.method {
            VectorMethod::Quadrature => VectorEngine::Quadrature(self.quadrature),
            VectorMethod::Grid => VectorEngine::Grid(self.grid),
            VectorMethod::Particles => VectorEngine::Particles(self.particles),
        }
    }
}

/// Largest particle work (particles × replications × delays × n²).
pub(crate) const MAX_PARTICLE_WORK: f64 = 1e12;

fn is_matrix(m: &Option<ScalarOrMatrix>) -> bool {
    matches!(m, Some(ScalarOrMatrix::Matrix(r)) if r.len() >= 2)
}

/// `command` is "evolve", "thresholds" or "majorize". `Some` when the job is for the order-n path: an `A` of order n ≥ 2, a
/// `trigger_weight`, or `numerics.method = "quadrature" | "particles"`;
/// `None` for the scalar engine.
pub(crate) fn vector_job(job: &JobFile, command: &str) -> Result<Option<VectorJob>, EtdeError> {
    let method_word = method_word(job)?;
    let Some(sys) = order_n_system(job, method_word)? else { return Ok(None) };
    let (plant, n) = plant_of(sys)?;
    let mut method = method_of(method_word, n, &plant)?;
    if job.majorize.is_some() {
        return Err(EtdeError::Unsupported(
            "[majorize] options for plants of order n are planned; the radial CDFs (and, for n = 2, the rearranged ones) \
             are written for the kept densities ([output] densities)"
                .into(),
        ));
    }
    let (th, targets, threshold_bound) = if command == "thresholds" {
        let (targets, bound) = targets_of(job)?;
        (Vec::new(), Some(targets), bound)
    } else {
        (thresholds_of(job, command)?, None, ThresholdBound::Bounded)
    };
    let horizon = targets.as_ref().map_or(th.len(), |t| t.len());
    let grid = GridParams { max_memory: super::numerics::max_memory(job)?, ..GridParams::for_order(n) };
    let quadrature = QuadratureParams::default();
    if method_word.is_none()
        && method == VectorMethod::Quadrature
        && crate::engine::vector::choose::prefer_grid(&plant, &th, targets.as_deref(), &quadrature, &grid)
    {
        tracing::info!(
            "numerics.method not given: the grid engine runs this job (the quadrature engine's work grows as D² × nodes²; \
             numerics.method = \"quadrature\" asks for it)"
        );
        method = VectorMethod::Grid;
    }
    let network = network_choice(job.network.as_ref(), None)?;
    if network.model() == Some(crate::model::network::NetworkModel::Coupled) {
        return Err(crate::error::invalid(
            "network.model",
            "\"coupled\"",
            "\"bianchi\" or \"exact\" for plants of order n > 1 (the coupled model's class-resolved evolution is \
             scalar; etde simulate measures the real network for any order)",
        ));
    }
    let delivery = match &network {
        NetworkChoice::Fixed { delivery, .. } => *delivery,
        NetworkChoice::Csma { .. } => f64::NAN,
    };
    let particles = particles_of(job, method, horizon, n)?;
    Ok(Some(VectorJob {
        plant,
        thresholds: th,
        targets,
        delivery,
        network,
        threshold_bound,
        method,
        quadrature,
        grid,
        particles,
        densities: densities_of(job)?,
        densities_given: job.output.as_ref().is_some_and(|o| o.densities.is_some()),
        rearranged: command == "majorize",
    }))
}

/// `numerics.method`, if given: `grid`, `quadrature` or `particles`.
fn method_word(job: &JobFile) -> Result<Option<&str>, EtdeError> {
    let word = job.numerics.as_ref().and_then(|n| n.method.as_deref());
    match word {
        Some(w) if !["grid", "quadrature", "particles"].contains(&w) => {
            Err(invalid("numerics.method", format!("{w:?}"), "\"grid\", \"quadrature\" or \"particles\""))
        }
        _ => Ok(word),
    }
}

/// The `[system]` of a job for the order-n engines, `None` for the scalar
/// one; order-n `[[systems]]` are refused.
fn order_n_system<'a>(
    job: &'a JobFile,
    method_word: Option<&str>,
) -> Result<Option<&'a SystemSpec>, EtdeError> {
    let order_n_method = matches!(method_word, Some("quadrature" | "particles"));
    if let Some(list) = &job.systems {
        if list.iter().any(|s| is_matrix(&s.a) || s.trigger_weight.is_some()) || order_n_method {
            return Err(EtdeError::Unsupported(
                "[[systems]] with order-n plants (several loop types on a network) is planned; give one [system]".into(),
            ));
        }
        return Ok(None);
    }
    let Some(sys) = &job.system else { return Ok(None) };
    Ok((is_matrix(&sys.a) || sys.trigger_weight.is_some() || order_n_method).then_some(sys))
}

/// The plant `(A, Σw, W)` and its order.
fn plant_of(sys: &SystemSpec) -> Result<(VectorPlant, usize), EtdeError> {
    let a_spec = sys.a.as_ref().ok_or_else(|| EtdeError::Missing {
        key: "system.A".into(),
        why: "the plant matrix is needed".into(),
    })?;
    let n = order_of(a_spec, "system.A")?;
    let a = matrix(Some(a_spec), "system.A", n, n, false)?.unwrap_or_default();
    let q = matrix(sys.noise_cov.as_ref(), "system.noise_cov", n, n, false)?.ok_or_else(|| {
        EtdeError::Missing {
            key: "system.noise_cov".into(), why: "the noise covariance Σw is needed".into()
        }
    })?;
    let w = matrix(sys.trigger_weight.as_ref(), "system.trigger_weight", n, n, false)?;
    Ok((VectorPlant::new(a, q, w, "system")?, n))
}

/// The engine: `numerics.method`, else quadrature up to its largest order
/// and particles beyond.
fn method_of(word: Option<&str>, n: usize, plant: &VectorPlant) -> Result<VectorMethod, EtdeError> {
    let max_quadrature = crate::engine::vector::plant::MAX_QUADRATURE_ORDER;
    let method = match word {
        None if n <= max_quadrature => VectorMethod::Quadrature,
        None => VectorMethod::Particles,
        Some("quadrature") if n <= max_quadrature => VectorMethod::Quadrature,
        Some("quadrature") => {
            return Err(invalid(
                "numerics.method",
                "\"quadrature\"",
                &format!("\"particles\" for n = {n} (quadrature takes n ≤ 3)"),
            ))
        }
        Some("particles") => VectorMethod::Particles,
        Some("grid") if (2..=3).contains(&n) => VectorMethod::Grid,
        _ => {
            return Err(invalid(
                "numerics.method",
                "\"grid\"",
                &format!("\"quadrature\" or \"particles\" for n = {n} (order-n grids take n = 2, 3)"),
            ))
        }
    };
    if method == VectorMethod::Grid
        && plant.a().determinant().abs()
            <= crate::tolerances::GRID_SINGULAR_DET * plant.a().abs().max().powi(n as i32)
    {
        return Err(invalid(
            "system.A",
            format!("a singular matrix (det A = {:e})", plant.a().determinant()),
            "an invertible A for numerics.method = \"grid\" (its lattice moves with A); \"quadrature\" takes any A",
        ));
    }
    Ok(method)
}

/// `thresholds`: the targets `p_γ,1..p_γ,D` of `[policy]` (a fixed `D`),
/// and whether its thresholds are bounded.
fn targets_of(job: &JobFile) -> Result<(Vec<f64>, ThresholdBound), EtdeError> {
    let pspec = job.policy.as_ref().ok_or_else(|| EtdeError::Missing {
        key: "policy".into(),
        why: "`thresholds` computes Δ_d from a policy's target event probabilities".into(),
    })?;
    if job.thresholds.as_ref().is_some_and(|t| t.values.is_some()) {
        return Err(invalid(
            "thresholds.values",
            crate::error::GIVEN,
            "`thresholds` computes thresholds from a policy; remove it",
        ));
    }
    let mut delays = 12usize;
    for (given, key) in [
        (job.thresholds.as_ref().and_then(|t| t.delays.as_ref()), "thresholds.delays"),
        (pspec.delays.as_ref(), "policy.delays"),
    ] {
        if let Some(d) = given {
            match delays_of(d, key)? {
                Delays::Count(c) => delays = c,
                Delays::Auto => {
                    return Err(EtdeError::Unsupported(format!(
                        "{key} = \"auto\" for order-n plants is planned; give a number"
                    )))
                }
            }
        }
    }
    let policy = super::thresholds::policy_of(pspec, "policy")?;
    Ok((policy.targets(delays, "policy")?, policy.threshold_bound()))
}

/// `evolve`, `majorize`: the `[thresholds]` values over a fixed `D`.
fn thresholds_of(job: &JobFile, command: &str) -> Result<Vec<f64>, EtdeError> {
    if job.policy.is_some() {
        return Err(EtdeError::Unsupported(format!(
            "[policy] (target event probabilities) in `{command}`; `{command}` takes [thresholds] values"
        )));
    }
    let spec = job.thresholds.as_ref().ok_or_else(|| EtdeError::Missing {
        key: "thresholds".into(),
        why: format!("`{command}` needs [thresholds] with values = [Δ_1, …] (and delays = D)"),
    })?;
    let (th, auto) = thresholds(spec, "thresholds")?;
    if auto {
        return Err(EtdeError::Unsupported(
            "thresholds.delays = \"auto\" for order-n plants is planned; give delays = D".into(),
        ));
    }
    Ok(th)
}

/// The particle engine's settings, and its work checked against
/// [`MAX_PARTICLE_WORK`].
fn particles_of(
    job: &JobFile,
    method: VectorMethod,
    horizon: usize,
    n: usize,
) -> Result<ParticleParams, EtdeError> {
    let num = job.numerics.as_ref();
    let defaults = ParticleParams::default();
    let particles = ParticleParams {
        particles: int_or(
            num.and_then(|n| n.particles),
            "numerics.particles",
            100,
            100_000_000,
            defaults.particles,
        )?,
        replications: int_or(
            num.and_then(|n| n.replications),
            "numerics.replications",
            2,
            100_000,
            defaults.replications,
        )?,
        seed: num.and_then(|n| n.seed).map_or(Ok(defaults.seed), |s| seed("numerics.seed", s))?,
    };
    if method == VectorMethod::Particles {
        let work =
            particles.particles as f64 * particles.replications as f64 * horizon as f64 * (n * n) as f64;
        if work > MAX_PARTICLE_WORK {
            return Err(invalid(
                "numerics.particles",
                format!(
                    "{} × {} replications × {} delays at n = {n}",
                    particles.particles, particles.replications, horizon
                ),
                "at most 1e12 particle-steps × n² of work",
            ));
        }
    }
    Ok(particles)
}
