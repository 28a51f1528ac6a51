//! Event-probability policies (the paper's §4; the user guide,
//! `docs/guide/src/thresholds.md`): the targets `p_γ,d`.

use crate::error::{invalid, EtdeError};
use crate::model::certificate::ThresholdBound;

/// A policy for the target event probabilities.
#[derive(Debug, Clone, PartialEq)]
pub enum Policy {
    /// `p_γ,d = p`.
    Constant(f64),
    /// `p_γ,d = p_γ,1 + η + … + η^{d−1}`, `|η| < 1`.
    Additive {
        /// `p_γ,1`.
        first: f64,
        /// `η`.
        eta: f64,
    },
    /// `p_γ,d = μ p_γ,d−1`, `0 < μ < 1`.
    Exponential {
        /// `p_γ,1`.
        first: f64,
        /// `μ`.
        mu: f64,
    },
    /// Explicit values; the last repeats.
    Table(Vec<f64>),
    /// `kind = "rate"`: one constant threshold `Δ` for every `d`, chosen so
    /// that the loop's long-run event rate (or delivery rate) is `rate`
    /// (`model::rate`). It has no per-delay targets.
    Rate {
        /// `α ∈ (0, 1)`.
        rate: f64,
        /// Which rate `α` is.
        of: RateOf,
    },
}

/// What the rate of a [`Policy::Rate`] counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RateOf {
    /// Events (transmission attempts) per period: `τ = Σ_d π(I,d) p_γ,d+1`.
    Events,
    /// Delivered updates per period: `π(I,0) = s τ`.
    Deliveries,
}

impl RateOf {
    /// The job-file spelling.
    pub fn name(self) -> &'static str {
        match self {
            RateOf::Events => "events",
            RateOf::Deliveries => "deliveries",
        }
    }

    /// The event rate `τ` this rate `α` asks for at delivery `s`.
    pub fn event_rate(self, rate: f64, delivery: f64) -> f64 {
        match self {
            RateOf::Events => rate,
            RateOf::Deliveries => rate / delivery,
        }
    }
}

impl Policy {
    /// The job file's `kind` word.
    pub fn kind(&self) -> &'static str {
        match self {
            Policy::Constant(_) => "constant",
            Policy::Additive { .. } => "additive",
            Policy::Exponential { .. } => "exponential",
            Policy::Table(_) => "table",
            Policy::Rate { .. } => "rate",
        }
    }

    /// `lim_{d→∞} p_γ,d`: the constant, `p_γ,1 + η/(1 − η)` (additive),
    /// `0` (exponential), the table's last value.
    pub fn limit(&self) -> f64 {
        match self {
            Policy::Constant(p) => *p,
            Policy::Additive { first, eta } => first + eta / (1.0 - eta),
            Policy::Exponential { .. } => 0.0,
            Policy::Table(t) => t.last().copied().unwrap_or(0.0),
            // A constant threshold's event probabilities settle at a value
            // the evolution finds; the rate itself is their average.
            Policy::Rate { rate, .. } => *rate,
        }
    }

    /// Whether the thresholds that meet these targets stay bounded (the
    /// real-network certificate's premise): targets tending to 0 need
    /// thresholds without bound.
    pub(crate) fn threshold_bound(&self) -> ThresholdBound {
        match self {
            Policy::Exponential { mu, .. } => ThresholdBound::Unbounded(format!(
                "the exponential policy's targets tend to 0 (mu = {mu}), so its thresholds grow without bound"
            )),
            _ if self.limit() <= 0.0 => ThresholdBound::Unbounded(
                "the policy's targets tend to 0, so its thresholds grow without bound".into(),
            ),
            _ => ThresholdBound::Bounded,
        }
    }

    /// Targets `p_γ,d`, `d = 1..=D`; each must lie in `(0, 1)`. `key`
    /// names the policy table in errors.
    pub fn targets(&self, d_max: usize, key: &str) -> Result<Vec<f64>, EtdeError> {
        let v: Vec<f64> = match self {
            Policy::Rate { .. } => {
                return Err(invalid(
                    &format!("{key}.kind"),
                    "\"rate\"",
                    "a policy of target event probabilities here: kind = \"rate\" (one threshold for a \
                     long-run rate) is solved for scalar plants by `etde thresholds`, `design` and `rate`",
                ))
            }
            Policy::Constant(p) => vec![*p; d_max],
            Policy::Additive { first, eta } => {
                if !(eta.is_finite() && eta.abs() < 1.0) {
                    return Err(invalid(&format!("{key}.eta"), eta, "a number with |eta| < 1"));
                }
                let mut out = Vec::with_capacity(d_max);
                let (mut acc, mut pow) = (*first, *eta);
                for _ in 0..d_max {
                    out.push(acc);
                    acc += pow;
                    pow *= eta;
                }
                out
            }
            Policy::Exponential { first, mu } => {
                if !(mu.is_finite() && *mu > 0.0 && *mu < 1.0) {
                    return Err(invalid(&format!("{key}.mu"), mu, "a number in (0, 1)"));
                }
                (0..d_max).map(|d| first * mu.powi(d as i32)).collect()
            }
            Policy::Table(t) => {
                if t.is_empty() {
                    return Err(invalid(&format!("{key}.p_event"), "[]", "a non-empty list"));
                }
                if t.len() > d_max {
                    return Err(invalid(
                        &format!("{key}.p_event"),
                        format!("{} values", t.len()),
                        &format!("at most delays = {d_max} values"),
                    ));
                }
                let mut v = t.clone();
                v.resize(d_max, *t.last().unwrap_or(&0.5));
                v
            }
        };
        for (i, p) in v.iter().enumerate() {
            if !(p.is_finite() && *p > 0.0 && *p < 1.0) {
                return Err(invalid(
                    &format!("{key}.p_event"),
                    p,
                    &format!(
                        "every target event probability must lie in (0, 1) (this one is at d = {})",
                        i + 1
                    ),
                ));
            }
        }
        Ok(v)
    }
}
