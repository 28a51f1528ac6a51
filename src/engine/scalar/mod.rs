//! Density evolution through the non-event / event / idle states (scalar
//! plants). Design notes: `README.md` beside this file.

mod classes;
mod distortion;
mod estimate;
mod evolve;
mod far;
mod horizon;
mod law;
mod params;
mod parts;
mod request;
mod series;
mod solve;
mod step;
mod tail;
mod threshold;
mod window;

/// The schedule and horizon types every engine request names.
pub use crate::engine::{Horizon, Schedule};
pub use distortion::distortion_after_update;
pub(crate) use distortion::distortion_after_update_with_error;
pub use estimate::ErrorEstimate;
pub(crate) use evolve::ln_bound_next;
pub(crate) use evolve::{class_evolution_work, MIN_AUTO_DELAYS};
pub use evolve::{DensitySelection, EvolutionProblem, EvolutionResult};
pub use horizon::{HorizonEstimate, HorizonMonitor, HorizonValue, LimitSource};
pub use law::{ClassTable, DeliveryLaw};
pub use params::EvolutionParams;
pub use request::{Estimate, EvolutionRequest};
pub use series::{variance_tail, VarianceTail};
pub use solve::{solve, Evolution};
pub use step::{Density1, StepReport, StepSpec, Stepper};
pub use tail::{TailMixture, SMALL_P};
pub use threshold::central_mass;
pub(crate) use threshold::upsample;
pub use window::Window;
