//! Density evolution through the non-event / event / idle states (scalar
//! plants). Design notes: `README.md` beside this file.

mod estimate;
mod horizon;
mod params;
mod series;
mod solve;
mod step;
mod tail;
mod threshold;
mod window;

pub use estimate::{evolve_with_estimate, evolve_with_refined, evolve_with_refined_keeping, ErrorEstimate};
pub use horizon::{HorizonEstimate, HorizonMonitor, HorizonValue, LimitSource, DIVERGING_STEPS};
pub use params::EvolutionParams;
pub use series::{variance_tail, VarianceTail};
pub(crate) use solve::ln_bound_next;
pub use solve::{
    evolve, evolve_auto, evolve_keeping, DensitySelection, EvolutionProblem, EvolutionResult,
    MIN_AUTO_DELAYS, STATIONARY_REL, STATIONARY_STEPS,
};
pub use step::{Density1, StepReport, StepSpec, Stepper};
pub use tail::{TailMixture, SMALL_P};
pub use threshold::{central_mass, synthesize, synthesize_auto, synthesize_keeping, upsample, ROOT_TOL};
pub use window::Window;
