//! Job files: reading (`read`), parsing (`job`) and per-command
//! validation. All job validation lives here: one `[network]` parser
//! (`network`, with each command's rules), one set of range validators
//! (`range`), `[numerics]` and the one rule of `numerics.max_memory`
//! (`numerics`), `[majorize]`, `[design]`, and dotted-key editing of job
//! tables (`dotted`).

pub mod design;
pub mod dotted;
mod evolve;
pub mod job;
mod knob;
pub mod majorize;
mod matrix;
mod network;
mod numerics;
pub mod range;
mod rate;
mod read;
mod region;
mod sections;
mod simulate;
mod thresholds;
mod vector;

/// The validated `simulate` job: the engine's [`SimulateSpec`] (its types
/// live in `simulate::spec`, below `config`).
pub use crate::simulate::spec::SimulateSpec as SimulateJob;
pub use crate::simulate::spec::{SimLoop, SimTrigger, SimulateSpec, ThresholdSource};
pub use design::{DesignProblem, Objective, Variable};
pub use evolve::{evolve_job, Delays, EvolveJob};
pub(crate) use evolve::{evolve_job_for, plot_needs_densities};
pub use job::{parse, JobFile};
pub use knob::{Knob, PolicyParam};
pub use majorize::majorize_params;
pub use network::{DeliverySource, NetworkChoice};
pub use numerics::max_memory;
pub(crate) use rate::{is_threshold_design, threshold_design, CONSTANT_THRESHOLD};
pub use rate::{rate_job, Distortion, RateJob, RateLoop, ThresholdDesign, ThresholdObjective};
pub use read::read_job;
pub(crate) use read::MAX_JOB_BYTES;
pub use region::region_job;
pub use sections::{check_sections, CommandSections};
pub use simulate::simulate_job;
pub use thresholds::{thresholds_job, ThresholdLoop, ThresholdsJob};
pub(crate) use vector::vector_job;
pub use vector::{VectorJob, VectorMethod};

/// The built-in default job of `etde evolve`: the paper's majorization
/// example (also in `data/majorization_example.toml`).
pub const MAJORIZATION_EXAMPLE: &str = include_str!("../../data/majorization_example.toml");

/// The built-in default job of `etde majorize`: the paper's CDF example
/// (also in `data/majorize_example.toml`).
pub const MAJORIZE_EXAMPLE: &str = include_str!("../../data/majorize_example.toml");

/// The built-in default job of `etde region`: the paper's region example
/// (also in `data/region_example.toml`).
pub const REGION_EXAMPLE: &str = include_str!("../../data/region_example.toml");

/// The built-in default job of `etde simulate`: the paper's constant-policy
/// design on the real network (also in `data/simulate_example.toml`).
pub const SIMULATE_EXAMPLE: &str = include_str!("../../data/simulate_example.toml");

/// The built-in default job of `etde thresholds`: the paper's threshold
/// example (also in `data/threshold_example.toml`).
pub const THRESHOLD_EXAMPLE: &str = include_str!("../../data/threshold_example.toml");
/// `etde design` with no job file.
pub(crate) const DESIGN_EXAMPLE: &str = include_str!("../../data/design_example.toml");

/// The built-in default job of `etde rate`: the ideal channel of the
/// remote-estimation literature (A = 1, noise_cov = 1, delivery 1), 99 rates.
pub(crate) const RATE_EXAMPLE: &str = include_str!("../../data/rate_example.toml");
