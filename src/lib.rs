//! etde: event-triggered density evolution.
pub mod error;
pub mod evolution;
pub mod markov;
pub mod tolerances;
pub use error::EtdeError;
