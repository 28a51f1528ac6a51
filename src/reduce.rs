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

#[cfg(test)]
mod tests {
    use super::max_nan;

    #[test]
    fn nan_is_not_dropped() {
        assert!(max_nan([1.0, f64::NAN, 3.0]).is_nan());
        assert_eq!(max_nan([1.0, 3.0, 2.0]).to_bits(), 3.0f64.to_bits());
        assert_eq!(max_nan(std::iter::empty()).to_bits(), 0.0f64.to_bits());
    }
}
