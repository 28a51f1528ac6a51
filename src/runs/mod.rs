//! One run per command: a validated job in, the command's output type out
//! (no files, no printing). `crate::commands` registers each run with its
//! writer, table and figures; the CLI, batch points and the library's
//! `*_from_text` entry points all go through these functions.

mod coupled;
mod evolve;
mod majorize;
mod rate;
mod simulate;
mod thresholds;
mod verdict;

pub use coupled::{CoupledFigures, Figures};
pub(crate) use evolve::loop_busy;
pub use evolve::{run_evolve, EvolveOutput, LoopEvolution};
pub use majorize::{majorize_params, run_majorize, MajorizeOutput};
pub use rate::{run_rate, run_rate_then, RateOutput, RateRow};
pub(crate) use simulate::run_simulate;
pub use simulate::{CoupledPrediction, Prediction, SimulateOutput};
pub use thresholds::{run_thresholds, LoopThresholds, RateFigures, ThresholdsOutput};
pub(crate) use verdict::RealLoop;
mod vector;
pub(crate) use vector::run_vector_evolve;
pub use vector::{DelayOutput, Plane, VectorOutput};
