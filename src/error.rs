//! Errors of the engine. Every input error names the offending key and the
//! allowed range.

use thiserror::Error;

/// Errors from etde.
#[derive(Debug, Error)]
pub enum EtdeError {
    /// The job file could not be read.
    #[error("cannot read job file {path}: {source}")]
    ReadJob {
        /// Path of the job file.
        path: String,
        /// Underlying I/O error.
        source: std::io::Error,
    },
    /// The job file is not valid TOML or has unknown / mistyped keys.
    #[error("job file is not valid: {0}")]
    Parse(String),
    /// A key has a value outside its allowed range.
    #[error("`{key}` = {value}: {allowed}")]
    Invalid {
        /// Dotted key, e.g. `system.noise_cov`.
        key: String,
        /// The value as given.
        value: String,
        /// What is allowed, in words.
        allowed: String,
    },
    /// A key is missing.
    #[error("`{key}` is missing: {why}")]
    Missing {
        /// Dotted key.
        key: String,
        /// Why it is needed.
        why: String,
    },
    /// A feature that the job asks for is planned but not built yet.
    #[error("not yet supported: {0}")]
    Unsupported(String),
    /// A numerical limit was reached.
    #[error("numerical limit: {0}")]
    Numerics(String),
    /// A kernel failed (a bug if it happens: sizes are checked upstream).
    #[error("kernel: {0}")]
    Kernel(#[from] etde_kernels::KernelError),
    /// Writing the output failed.
    #[error("cannot write output {path}: {msg}")]
    Output {
        /// Output path.
        path: String,
        /// What went wrong.
        msg: String,
    },
}

/// Shorthand for an out-of-range value.
pub(crate) fn invalid(key: &str, value: impl std::fmt::Display, allowed: &str) -> EtdeError {
    EtdeError::Invalid { key: key.to_string(), value: value.to_string(), allowed: allowed.to_string() }
}
