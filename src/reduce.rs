//! Reductions that do not hide NaN (`f64::max` drops it silently).

/// The largest value, `0` for none, and NaN if any value is NaN.
pub fn max_nan(values: impl IntoIterator<Item = f64>) -> f64 {
    let mut m = 0.0f64;
    for v in values {
        if v.is_nan() {
            return f64::NAN;
        }
        m = m.max(v);
    }
    m
}

/// The smallest value, `+∞` for none, and NaN if any value is NaN.
pub fn min_nan(values: impl IntoIterator<Item = f64>) -> f64 {
    let mut m = f64::INFINITY;
    for v in values {
        if v.is_nan() {
            return f64::NAN;
        }
        m = m.min(v);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::{max_nan, min_nan};

    #[test]
    fn min_does_not_drop_nan_either() {
        assert!(min_nan([1.0, f64::NAN, 3.0]).is_nan());
        assert!(min_nan([f64::NAN]).is_nan());
        assert_eq!(min_nan([2.0, 0.5, 3.0]).to_bits(), 0.5f64.to_bits());
        assert_eq!(min_nan(std::iter::empty()).to_bits(), f64::INFINITY.to_bits());
    }

    #[test]
    fn nan_is_not_dropped() {
        assert!(max_nan([1.0, f64::NAN, 3.0]).is_nan());
        assert!(max_nan([f64::NAN, 1.0]).is_nan());
        assert!(max_nan([1.0, f64::NAN]).is_nan());
        assert_eq!(max_nan([1.0, 3.0, 2.0]).to_bits(), 3.0f64.to_bits());
        assert_eq!(max_nan(std::iter::empty()).to_bits(), 0.0f64.to_bits());
    }
}
