//! The commands, as library functions (the CLI is a thin layer over these).

mod design;
mod evolve;
mod majorize;
mod simulate;
mod thresholds;

pub use design::{check_verify, run_design, DesignOutput, Verified};
pub(crate) use evolve::loop_busy;
pub use evolve::{evolve_from_text, run_evolve, EvolveOutput, LoopEvolution};
pub use majorize::{majorize_from_text, majorize_params, run_majorize, MajorizeOutput};
pub use simulate::{run_simulate, simulate_from_text, Prediction, SimulateOutput};
pub use thresholds::{run_thresholds, thresholds_from_text, LoopThresholds, ThresholdsOutput};
mod batch;
pub use batch::{batch_cli, batch_point_cli, merge_cli};
mod vector;
pub use vector::{run_vector_evolve, DelayOutput, Plane, VectorOutput, CDF_RADII, DENSITY_GRID_POINTS};
