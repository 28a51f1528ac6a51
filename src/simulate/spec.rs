//! What the simulation runs: the validated `simulate` job (the loop types,
//! the network, the run settings, the trigger). `config` builds it from a
//! job file; the engine reads it.

use nalgebra::DMatrix;

/// How events are triggered in the simulation.
#[derive(Debug, Clone, PartialEq)]
pub enum SimTrigger {
    /// `‖x − x̂^s‖ > Δ_d` (the real scheduler).
    Threshold,
    /// Independent Bernoulli(`p`) events every period (test mode).
    Bernoulli(f64),
}

/// Where the thresholds come from.
#[derive(Debug, Clone, PartialEq)]
pub enum ThresholdSource {
    /// Given in the job (per loop type).
    Given(Vec<Vec<f64>>),
    /// Designed from `[policy]` with the network model (like `etde thresholds`).
    Policy,
    /// Read from a `thresholds` output file.
    File(String),
    /// Not needed (Bernoulli trigger).
    None,
}

/// One loop type of a simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct SimLoop {
    /// `A` (n × n).
    pub a: DMatrix<f64>,
    /// `B` (n × m).
    pub b: DMatrix<f64>,
    /// `Σw` (n × n).
    pub noise_cov: DMatrix<f64>,
    /// `Q` (n × n).
    pub q: DMatrix<f64>,
    /// `R` (m × m).
    pub r: DMatrix<f64>,
    /// `L` (m × n) when given.
    pub gain: Option<DMatrix<f64>>,
    /// Identical loops of this type.
    pub count: usize,
}

/// A validated `simulate` job: what the simulation engine runs (built by
/// `config::simulate_job`).
#[derive(Debug, Clone, PartialEq)]
pub struct SimulateSpec {
    /// Loop types in job-file order.
    pub loops: Vec<SimLoop>,
    /// Check mode (`network.delivery = s`): events delivered with
    /// probability `s` independently, no contention.
    pub fixed_delivery: Option<f64>,
    /// Whether `[[systems]]` was used.
    pub heterogeneous: bool,
    /// `pα,r`, `r = 1..=R`.
    pub persistence: Vec<f64>,
    /// Periods per replication.
    pub periods: usize,
    /// Periods discarded at the start.
    pub warmup: usize,
    /// Independent networks.
    pub replications: usize,
    /// Seed.
    pub seed: u64,
    /// State traces kept (first nodes of replication 0).
    pub traces: usize,
    /// Trigger.
    pub trigger: SimTrigger,
    /// Thresholds.
    pub thresholds: ThresholdSource,
    /// Largest delay with its own bin.
    pub max_delay: usize,
    /// `network.model`: the model of the analytic columns beside the
    /// simulation (both are computed and stored).
    pub model: crate::model::network::NetworkModel,
}

impl SimulateSpec {
    /// Total number of nodes `M`.
    pub fn nodes(&self) -> usize {
        self.loops.iter().map(|l| l.count).sum()
    }
}
