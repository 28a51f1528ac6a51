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
    /// A real inverse transform was given a spectrum whose first or last
    /// sample has a non-zero imaginary part (realfft still transformed it).
    #[error(
        "{what}: the spectrum's end samples must be real (m = 0 not real: {first}, m = n/2 not real: {last})"
    )]
    ImaginaryPart {
        /// Which transform.
        what: &'static str,
        /// The `m = 0` sample is not real.
        first: bool,
        /// The `m = n/2` sample is not real.
        last: bool,
    },
}

/// `Ok` when a buffer `what` has the `expected` length, else the
/// [`KernelError::LengthMismatch`] naming it with both sizes.
pub fn check_len(what: &'static str, expected: usize, got: usize) -> Result<(), KernelError> {
    if expected == got {
        Ok(())
    } else {
        Err(KernelError::LengthMismatch { what, expected, got })
    }
}

/// The names of one transform's three buffers, for [`from_realfft`].
pub(crate) struct Buffers {
    pub(crate) input: &'static str,
    pub(crate) output: &'static str,
    pub(crate) scratch: &'static str,
}

/// A realfft error as a kernel error, with the sizes realfft reports
/// (expected first, then the length passed).
pub(crate) fn from_realfft(names: &Buffers, e: realfft::FftError) -> KernelError {
    use realfft::FftError as F;
    match e {
        F::InputBuffer(expected, got) => KernelError::LengthMismatch { what: names.input, expected, got },
        F::OutputBuffer(expected, got) => KernelError::LengthMismatch { what: names.output, expected, got },
        F::ScratchBuffer(expected, got) => KernelError::LengthMismatch { what: names.scratch, expected, got },
        F::InputValues(first, last) => KernelError::ImaginaryPart { what: names.input, first, last },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NAMES: Buffers = Buffers {
        input: "realfft forward input",
        output: "realfft forward output",
        scratch: "realfft forward scratch",
    };

    #[test]
    fn realfft_errors_keep_their_sizes() {
        use realfft::FftError as F;
        assert_eq!(
            from_realfft(&NAMES, F::InputBuffer(16, 15)),
            KernelError::LengthMismatch { what: "realfft forward input", expected: 16, got: 15 }
        );
        assert_eq!(
            from_realfft(&NAMES, F::OutputBuffer(9, 8)),
            KernelError::LengthMismatch { what: "realfft forward output", expected: 9, got: 8 }
        );
        assert_eq!(
            from_realfft(&NAMES, F::ScratchBuffer(32, 3)),
            KernelError::LengthMismatch { what: "realfft forward scratch", expected: 32, got: 3 }
        );
        assert_eq!(
            from_realfft(&NAMES, F::InputValues(true, false)),
            KernelError::ImaginaryPart { what: "realfft forward input", first: true, last: false }
        );
    }
}
