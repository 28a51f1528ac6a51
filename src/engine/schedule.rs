//! What every engine request names besides the plant: where the thresholds
//! come from ([`Schedule`]) and how many delays to evolve ([`Horizon`]).

/// Where `Δ_d` comes from, `d = 1, 2, …` (index `d − 1`); beyond its list
/// the last value repeats.
#[derive(Debug, Clone, PartialEq)]
pub enum Schedule {
    /// Given thresholds `Δ_d > 0` (the event probabilities follow from the
    /// evolution).
    Thresholds(Vec<f64>),
    /// Target event probabilities `p_γ,d ∈ (0, 1)` (a policy): each `Δ_d`
    /// is root-found so that `φ_{d−1}` puts `p_γ,d` outside it.
    Targets(Vec<f64>),
}

impl Schedule {
    /// The listed values (thresholds or targets).
    pub fn values(&self) -> &[f64] {
        match self {
            Self::Thresholds(v) | Self::Targets(v) => v,
        }
    }

    /// Length of the list.
    pub fn len(&self) -> usize {
        self.values().len()
    }

    /// Whether the list is empty.
    pub fn is_empty(&self) -> bool {
        self.values().is_empty()
    }

    /// Whether the values are targets.
    pub(crate) fn is_targets(&self) -> bool {
        matches!(self, Self::Targets(_))
    }

    /// The first `d_max` values: the list cut, or continued by its last
    /// value (empty for an empty list).
    pub(crate) fn values_to(&self, d_max: usize) -> Vec<f64> {
        let v = self.values();
        match v.last() {
            Some(&last) => (0..d_max).map(|i| v.get(i).copied().unwrap_or(last)).collect(),
            None => Vec::new(),
        }
    }
}

/// How many delays an evolution runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Horizon {
    /// `D` delays.
    Fixed(usize),
    /// `delays = "auto"` (scalar engine only): the horizon grows until its
    /// error estimates of `π(I,0)` and of the expected variance are below
    /// `numerics.horizon_tol`, at most `numerics.max_delays` (a warning
    /// when it is reached first). Thresholds: the list is the start of a
    /// sequence whose last value repeats, and `D` is at least its length.
    /// Targets: the list runs to the longest horizon, and `limit` is the
    /// policy's limit `lim p_γ,d` (it sets the horizon monitor's tail).
    Auto {
        /// The targets' limit (`None` for thresholds).
        limit: Option<f64>,
    },
}

impl Horizon {
    /// `Fixed(schedule.len())`: the horizon of a schedule's own list.
    pub fn of(schedule: &Schedule) -> Self {
        Self::Fixed(schedule.len())
    }
}
