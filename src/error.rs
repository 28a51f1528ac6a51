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
    /// A key has a value outside its allowed range (a key that may not be
    /// given at all has the value `GIVEN`: "`key` is given: why").
    #[error("{}", invalid_text(key, value, allowed))]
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
    /// A size limit that a job key sets was reached: the run needs
    /// `needed` where `key` allows `limit` (raising the key, or the advice
    /// in `msg`, lets it go on). Points of a grid for
    /// `numerics.max_points`, bytes for `numerics.max_memory`.
    #[error("numerical limit: {msg}")]
    Limit {
        /// The job key that sets the limit (`numerics.max_points`, …).
        key: String,
        /// What the run needs, in the key's units.
        needed: f64,
        /// The key's value.
        limit: f64,
        /// The message, with what to change.
        msg: String,
    },
    /// An internal invariant did not hold: a bug in etde, not bad input
    /// nor a numerical limit (the message says which invariant).
    #[error("internal error (a bug in etde, please report it): {0}")]
    Internal(String),
    /// A kernel failed (a bug if it happens: sizes are checked upstream).
    #[error("kernel: {0}")]
    Kernel(#[from] etde_kernels::KernelError),
    /// The run was asked to stop (Ctrl-C in Python: [`crate::progress::Progress::with_stop`]).
    #[error("interrupted: the run was asked to stop")]
    Interrupted,
    /// Reading a file other than the job (a result file, a batch folder's
    /// part files) failed, or the file is damaged.
    #[error("cannot read {path}: {msg}")]
    Input {
        /// Path read.
        path: String,
        /// What went wrong.
        msg: String,
    },
    /// Writing the output failed.
    #[error("cannot write output {path}: {msg}")]
    Output {
        /// Output path.
        path: String,
        /// What went wrong.
        msg: String,
    },
}

/// The value of an [`EtdeError::Invalid`] for a key that may not be given
/// at all ("`key` is given: why"); a user's own text never reads like it.
pub(crate) const GIVEN: &str = "(given)";

fn invalid_text(key: &str, value: &str, allowed: &str) -> String {
    if value == GIVEN {
        format!("`{key}` is given: {allowed}")
    } else {
        format!("`{key}` = {value}: {allowed}")
    }
}

/// Shorthand for an out-of-range value. A number is shown in its shortest
/// exact form, in `e` notation outside `[1e-4, 1e6)` (`1e300`, not 301
/// digits).
pub(crate) fn invalid(key: &str, value: impl std::fmt::Display, allowed: &str) -> EtdeError {
    EtdeError::Invalid {
        key: key.to_string(),
        value: shortest(&value.to_string()),
        allowed: allowed.to_string(),
    }
}

/// A number in its shortest exact form, in `e` notation outside
/// `[1e-4, 1e6)` (for tables: `1e290`, not 291 digits).
pub(crate) fn short(x: f64) -> String {
    shortest(&x.to_string())
}

/// `text` unchanged unless it is a plain decimal number that reads better in
/// `e` notation.
fn shortest(text: &str) -> String {
    let plain = !text.is_empty() && text.chars().all(|c| c.is_ascii_digit() || c == '.' || c == '-');
    match text.parse::<f64>() {
        Ok(x) if plain && x.is_finite() && x != 0.0 && !(1e-4..1e6).contains(&x.abs()) => format!("{x:e}"),
        _ => text.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::{shortest, EtdeError};

    #[test]
    fn an_internal_error_says_it_is_a_bug() {
        let e = EtdeError::Internal("the refined run is missing".into());
        assert_eq!(
            e.to_string(),
            "internal error (a bug in etde, please report it): the refined run is missing"
        );
    }

    #[test]
    fn numbers_read_in_their_shortest_form() {
        let big = format!("{}", 1e300);
        assert_eq!(shortest(&big), "1e300");
        assert_eq!(shortest(&format!("{}", -2.5e-7)), "-2.5e-7");
        assert_eq!(shortest("0.75"), "0.75");
        assert_eq!(shortest("12"), "12");
        assert_eq!(shortest("\"auto\""), "\"auto\"");
        assert_eq!(shortest("1e-320"), "1e-320");
    }
}
