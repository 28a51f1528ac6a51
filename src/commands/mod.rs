//! The commands, as library functions (the CLI is a thin layer over these).

mod evolve;

pub use evolve::{evolve_from_text, run_evolve};
