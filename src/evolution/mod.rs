//! Density evolution through the non-event / event / idle states (scalar
//! plants). Design notes: `README.md` beside this file.

mod estimate;
mod params;
mod solve;
mod step;
mod threshold;

pub use estimate::{evolve_with_estimate, evolve_with_refined, ErrorEstimate};
pub use params::EvolutionParams;
pub use solve::{evolve, EvolutionProblem, EvolutionResult};
pub use step::{Density1, StepReport, StepSpec, Stepper};
pub use threshold::{central_mass, synthesize, upsample, ROOT_TOL};
