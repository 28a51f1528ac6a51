//! Monte Carlo of the real networked control system (the paper's §2; the
//! user guide, `docs/guide/src/simulate.md`): plants, schedulers with the observer copy and
//! ACKs, observers, LQ controllers, and p-persistent CSMA with `R` attempts
//! per period and true collisions. No decoupling.
pub mod dare;
pub mod engine;
pub mod estimate;
pub mod run;
pub mod runs;
pub mod settling;
pub mod spec;
