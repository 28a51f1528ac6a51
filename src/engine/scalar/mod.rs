//! Density evolution through the non-event / event / idle states (scalar
//! plants). Design notes: `README.md` beside this file.

mod classes;
mod distortion;
mod estimate;
mod far;
mod horizon;
mod law;
mod params;
mod request;
mod series;
mod solve;
mod step;
mod tail;
mod threshold;
mod window;

/// The schedule and horizon types every engine request names.
pub use crate::engine::{Horizon, Schedule};
pub use distortion::{
    distortion_after_update, distortion_after_update_with_error, undelivered_second_moments,
};
pub use estimate::ErrorEstimate;
pub use far::FAR_SIGMAS;
pub use horizon::{HorizonEstimate, HorizonMonitor, HorizonValue, LimitSource, DIVERGING_STEPS};
pub use law::{ClassTable, DeliveryLaw};
pub use params::EvolutionParams;
pub use request::{solve, Estimate, Evolution, EvolutionRequest};
pub use series::{variance_tail, VarianceTail};
pub(crate) use solve::ln_bound_next;
pub use solve::{
    class_evolution_work, DensitySelection, EvolutionProblem, EvolutionResult, MIN_AUTO_DELAYS,
    STATIONARY_REL, STATIONARY_STEPS,
};
pub use step::{Density1, StepReport, StepSpec, Stepper};
pub use tail::{TailMixture, SMALL_P};
pub use threshold::{central_mass, upsample};
pub use window::Window;
