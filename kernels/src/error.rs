use thiserror::Error;

/// Errors of the kernels. Size errors carry both sizes.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum KernelError {
    /// A buffer has the wrong length.
    #[error("{what}: expected length {expected}, got {got}")]
    LengthMismatch {
        /// Which buffer.
        what: &'static str,
        /// The length that was expected.
        expected: usize,
        /// The length that was passed.
        got: usize,
    },
    /// An argument is outside its allowed range.
    #[error("{what} = {value} is outside its allowed range {range}")]
    OutOfRange {
        /// Which argument.
        what: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range, in words.
        range: &'static str,
    },
}

pub(crate) fn check_len(what: &'static str, expected: usize, got: usize) -> Result<(), KernelError> {
    if expected == got {
        Ok(())
    } else {
        Err(KernelError::LengthMismatch { what, expected, got })
    }
}
