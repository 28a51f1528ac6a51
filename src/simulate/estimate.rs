//! Ratio estimates over units (replications or batches) with standard errors.

/// A ratio `Σ num / Σ den` over units with its standard error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The pooled ratio.
    pub value: f64,
    /// Its standard error across units (NaN with one unit).
    pub se: f64,
}

/// Pooled ratio over units with the delta-method standard error.
pub fn ratio(num: &[f64], den: &[f64]) -> Estimate {
    let (sn, sd): (f64, f64) = (num.iter().sum(), den.iter().sum());
    if sd <= 0.0 {
        return Estimate { value: f64::NAN, se: f64::NAN };
    }
    let p = sn / sd;
    let u = num.len() as f64;
    if num.len() < 2 {
        return Estimate { value: p, se: f64::NAN };
    }
    let mean_d = sd / u;
    let ss: f64 = num.iter().zip(den).map(|(n, d)| (n - p * d).powi(2)).sum();
    Estimate { value: p, se: (ss / (u * (u - 1.0))).sqrt() / mean_d }
}
