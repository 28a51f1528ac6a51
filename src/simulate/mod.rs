//! Monte Carlo of the real networked control system (DESIGN.md §1–2,
//! the paper's section 2): plants, schedulers with the observer copy and
//! ACKs, observers, LQ controllers, and p-persistent CSMA with `R` attempts
//! per period and true collisions. No decoupling.
pub mod dare;
pub mod engine;
pub mod run;
pub mod settling;
