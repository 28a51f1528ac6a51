//! A validated design problem: parsed and checked in `config::design`
//! (all job validation lives in `config`), re-exported here for the
//! optimiser.

pub use crate::config::design::{DesignProblem, Objective, Variable};
