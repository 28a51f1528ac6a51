//! The delivery law of the class-resolved evolution (`classes.rs`) and
//! the table it returns.

/// The probability that an event of class `(d, k)` is delivered: `fresh`
/// for `k = 0` by the delay `d` before the check (index `d`, the last
/// value repeats), `run` for `k ≥ 1` by the run length (index `k − 1`, the
/// last value pools the longer runs). The classes run to
/// `K = run.len()`, class `K` pooling `k ≥ K`.
#[derive(Debug, Clone, PartialEq)]
pub struct DeliveryLaw {
    /// `s(d, 0)`, `d = 0..` (the check of delay `d + 1` after no failed attempt).
    pub fresh: Vec<f64>,
    /// `s_k`, `k = 1..=K`.
    pub run: Vec<f64>,
}

impl DeliveryLaw {
    /// One delivery probability for every class (two classes: the plain
    /// evolution).
    pub fn constant(s: f64) -> Self {
        Self { fresh: vec![s], run: vec![s] }
    }

    /// `s_k` by run length alone, `k = 0..` (`law[0]` for every fresh
    /// class; the last value repeats).
    pub fn by_run(law: &[f64]) -> Self {
        let first = law.first().copied().unwrap_or(1.0);
        let run = if law.len() > 1 { law[1..].to_vec() } else { vec![first] };
        Self { fresh: vec![first], run }
    }

    /// The delivery of class `(d, k)`.
    pub fn at(&self, d: usize, k: usize) -> f64 {
        if k == 0 {
            self.fresh[d.min(self.fresh.len() - 1)]
        } else {
            self.run[(k - 1).min(self.run.len() - 1)]
        }
    }

    /// The last class `K` (pooling `k ≥ K`).
    pub fn classes(&self) -> usize {
        self.run.len()
    }

    /// Every value, fresh then run.
    pub fn values(&self) -> impl Iterator<Item = f64> + '_ {
        self.fresh.iter().chain(&self.run).copied()
    }

    /// Whether every value lies in `(0, 1]` and neither part is empty.
    pub(crate) fn is_valid(&self) -> bool {
        !self.fresh.is_empty()
            && !self.run.is_empty()
            && self.values().all(|s| s.is_finite() && s > 0.0 && s <= 1.0)
    }
}

/// What the class-resolved evolution adds to the aggregate result.
#[derive(Debug, Clone, PartialEq)]
pub struct ClassTable {
    /// The delivery law used.
    pub law: DeliveryLaw,
    /// `m_{d,k}`, `d = 0..=D`, `k = 0..=min(d, K)`: the unnormalised
    /// stationary law of the states (`m_{0,0} = 1`; `Σ_k m_{d,k}` is the
    /// probability of no delivery in `d` periods).
    pub mass: Vec<Vec<f64>>,
    /// `p_{d+1,k}`, `d = 0..D − 1`: the event probability of class
    /// `(d, k)` at the check of delay `d + 1`.
    pub p_next: Vec<Vec<f64>>,
    /// `s̄_d`, `d = 1..=D`: the delivery probability of the events at
    /// delay `d`.
    pub delivery: Vec<f64>,
    /// Mass of classes dropped because their share of their delay fell
    /// below `DROP_SHARE` (counted in `mass_outside_bound`).
    pub dropped: f64,
}
