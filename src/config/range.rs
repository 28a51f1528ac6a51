//! The range validators of job keys: every number a job gives is checked by
//! one of these, so that one kind of key has one rule and one message.
//! Each returns the value (as the type the job uses) or an error naming the
//! key, the value and the allowed range (exit 2).

use crate::error::{invalid, EtdeError};

/// Which ends of `[0, 1]` a probability may take.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    /// `[0, 1]`.
    Closed,
    /// `(0, 1]`: a persistence, a delivery probability.
    OpenLow,
    /// `[0, 1)`: a busy probability.
    OpenHigh,
    /// `(0, 1)`: an event probability of a constant policy.
    Open,
}

impl Unit {
    fn contains(self, v: f64) -> bool {
        let (open_low, open_high) = self.open_ends();
        let low = if open_low { v > 0.0 } else { v >= 0.0 };
        let high = if open_high { v < 1.0 } else { v <= 1.0 };
        v.is_finite() && low && high
    }

    fn open_ends(self) -> (bool, bool) {
        match self {
            Unit::Closed => (false, false),
            Unit::OpenLow => (true, false),
            Unit::OpenHigh => (false, true),
            Unit::Open => (true, true),
        }
    }

    /// `"a probability in (0, 1]"` and the like.
    fn words(self) -> String {
        let (open_low, open_high) = self.open_ends();
        format!(
            "a probability in {}0, 1{}",
            if open_low { "(" } else { "[" },
            if open_high { ")" } else { "]" }
        )
    }
}

/// A probability in `unit`.
pub fn probability(key: &str, v: f64, unit: Unit) -> Result<f64, EtdeError> {
    if unit.contains(v) {
        Ok(v)
    } else {
        Err(invalid(key, v, &unit.words()))
    }
}

/// A long-run rate `α` of `[policy] kind = "rate"`: events (or
/// deliveries) per period, in `(0, 1)`.
pub fn rate(key: &str, v: f64) -> Result<f64, EtdeError> {
    if v.is_finite() && v > 0.0 && v < 1.0 {
        Ok(v)
    } else {
        Err(invalid(key, v, "a rate in (0, 1): events (or deliveries) per period, at most one per period"))
    }
}

/// A persistence `pα`: a probability in `(0, 1]`.
pub fn persistence(key: &str, v: f64) -> Result<f64, EtdeError> {
    probability(key, v, Unit::OpenLow)
}

/// A finite number.
pub fn finite(key: &str, v: f64) -> Result<f64, EtdeError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(key, v, "a finite number"))
    }
}

/// A finite number `> 0`; `what` (if not empty) says what it is, e.g.
/// `"a variance"`.
pub fn positive(key: &str, v: f64, what: &str) -> Result<f64, EtdeError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else if what.is_empty() {
        Err(invalid(key, v, "a finite number > 0"))
    } else {
        Err(invalid(key, v, &format!("a finite number > 0 ({what})")))
    }
}

/// A number in `[lo, hi]` (`hi_open`: `[lo, hi)`).
pub(crate) fn number_in(key: &str, v: f64, lo: f64, hi: f64, hi_open: bool) -> Result<f64, EtdeError> {
    let high = if hi_open { v < hi } else { v <= hi };
    if v.is_finite() && v >= lo && high {
        Ok(v)
    } else {
        Err(invalid(key, v, &format!("a number in [{lo}, {hi}{}", if hi_open { ")" } else { "]" })))
    }
}

/// An integer in `lo..=hi`, as `usize` (`lo ≥ 0`).
pub(crate) fn int_in(key: &str, v: i64, lo: i64, hi: i64) -> Result<usize, EtdeError> {
    int_in_why(key, v, lo, hi, "")
}

/// [`int_in`] with what the bound means (`"R ≥ 1"`) after the range.
pub(crate) fn int_in_why(key: &str, v: i64, lo: i64, hi: i64, why: &str) -> Result<usize, EtdeError> {
    if (lo..=hi).contains(&v) {
        // lo ≥ 0 at every call, so the value is not negative.
        Ok(v as usize)
    } else if why.is_empty() {
        Err(invalid(key, v, &format!("an integer in {lo}..={hi}")))
    } else {
        Err(invalid(key, v, &format!("an integer in {lo}..={hi} ({why})")))
    }
}

/// An optional integer key in `lo..=hi`, `default` when absent.
pub(crate) fn int_or(
    v: Option<i64>,
    key: &str,
    lo: i64,
    hi: i64,
    default: usize,
) -> Result<usize, EtdeError> {
    v.map_or(Ok(default), |x| int_in(key, x, lo, hi))
}

/// A seed: an integer `≥ 0`.
pub fn seed(key: &str, v: i64) -> Result<u64, EtdeError> {
    if v >= 0 {
        Ok(v as u64)
    } else {
        Err(invalid(key, v, "an integer ≥ 0"))
    }
}

/// Smallest `numerics.max_memory` (bytes).
pub(crate) const MIN_MEMORY: f64 = (1u64 << 20) as f64;

/// Largest `numerics.max_memory` (bytes).
pub(crate) const MAX_MEMORY: f64 = 1152921504606846976.0; // 2^60

/// A memory limit in bytes, in `[2^20, 2^60]`.
pub fn bytes(key: &str, v: f64) -> Result<u64, EtdeError> {
    if v.is_finite() && (MIN_MEMORY..=MAX_MEMORY).contains(&v) {
        Ok(v as u64)
    } else {
        Err(invalid(key, v, "a number of bytes in [2^20, 2^60]"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn says(e: Result<impl std::fmt::Debug, EtdeError>) -> String {
        e.expect_err("an error").to_string()
    }

    #[test]
    fn probabilities_name_their_open_ends() {
        assert!(says(probability("k", 0.0, Unit::OpenLow)).contains("(0, 1]"));
        assert!(says(probability("k", 1.0, Unit::OpenHigh)).contains("[0, 1)"));
        assert!(says(probability("k", 1.0, Unit::Open)).contains("(0, 1)"));
        assert!(says(probability("k", f64::NAN, Unit::Closed)).contains("[0, 1]"));
        assert!(probability("k", 1.0, Unit::OpenLow).is_ok());
        assert!(probability("k", 0.0, Unit::OpenHigh).is_ok());
        assert!(persistence("network.persistence", 1.5).is_err());
    }

    #[test]
    fn integers_and_numbers_give_their_ranges() {
        assert_eq!(int_in("k", 3, 1, 5).ok(), Some(3));
        assert!(says(int_in("k", 0, 1, 5)).contains("an integer in 1..=5"));
        assert!(says(int_in_why("network.attempts", 0, 1, 10_000, "R ≥ 1")).contains("1..=10000 (R ≥ 1)"));
        assert_eq!(int_or(None, "k", 1, 5, 4).ok(), Some(4));
        assert!(says(number_in("k", 1.0, 0.0, 1.0, true)).contains("[0, 1)"));
        assert!(says(positive("k", 0.0, "a variance")).contains("> 0 (a variance)"));
        assert!(says(finite("k", f64::INFINITY)).contains("finite"));
        assert!(says(seed("k", -1)).contains("≥ 0"));
    }

    #[test]
    fn memory_is_between_a_mebibyte_and_an_exbibyte() {
        assert!((MAX_MEMORY - 2f64.powi(60)).abs() < 0.5);
        assert_eq!(bytes("m", MIN_MEMORY).ok(), Some(1 << 20));
        assert!(says(bytes("numerics.max_memory", 1000.0)).contains("[2^20, 2^60]"));
        assert!(bytes("m", 2f64.powi(61)).is_err());
        assert!(bytes("m", f64::NAN).is_err());
    }
}
