//! `etde design`: choosing the loops' event-probability policies, the
//! persistence (and optionally the attempts R) together, the paper's
//! future work. A design point is a `thresholds` job on a CSMA network
//! (the coupled network model by default); its figures come from the joint
//! fixed point and the density evolution with `delays = "auto"`. See
//! `src/design/README.md`.

pub mod calibrate;
pub mod evaluate;
mod lagrangian;
pub mod optimize;
pub mod problem;
mod run;
pub mod threshold;

pub use calibrate::{calibrate, CalibratedDelay, Calibration};
pub use evaluate::{evaluate, evaluate_point, Evaluation, Point};
pub(crate) use lagrangian::run_rate_table;
pub use lagrangian::RateTable;
pub use optimize::{optimize, DesignResult, DesignStop, Landscape};
pub use problem::{DesignProblem, Objective, Variable};
pub(crate) use run::{check_verify, run_design};
pub use run::{DesignOutput, Verified};
pub(crate) use threshold::design_threshold;
pub use threshold::{ThresholdCurve, ThresholdDesignOutput, ThresholdOptimum};
