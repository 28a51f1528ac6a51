//! Job files: parsing (`job`) and per-command validation.

mod evolve;
pub mod job;

pub use evolve::{evolve_job, DeliverySource, EvolveJob};
pub use job::{parse, JobFile};

/// The built-in default job of `etde evolve`: the paper's majorization
/// example (also in `data/majorization_example.toml`).
pub const MAJORIZATION_EXAMPLE: &str = include_str!("../../data/majorization_example.toml");
