//! The verdict in the real network, in four levels, each saying what it
//! holds for (docs/certificate.md):
//!
//! 1. **certified** — the worst-contention certificate, a proof: every
//!    period a pending loop is delivered with probability `≥ s_worst`, and
//!    `(1 − s_worst) ρ(A)² < 1` with bounded thresholds;
//! 2. **unstable, proved** — the floor bound: whatever the network's state,
//!    every other loop has an event in a period with probability at least
//!    `q_min = inf_d P(‖w‖ > Δ_d)` (Anderson's inequality: a centred
//!    Gaussian puts the least mass outside a symmetric convex set when it
//!    is not shifted), and contenders never help, so a loop is delivered
//!    with probability at most `s_floor`, its delivery when the others
//!    contend independently with probability `q_min`; then
//!    `E‖e_{k+1}‖² ≥ (1 − s_floor) ρ(A)² E‖e_k‖²` along the slowest mode,
//!    and `(1 − s_floor) ρ(A)² ≥ 1` makes the variance grow without bound;
//! 3. and 4. **stable / unstable, computed** — between the bounds, the
//!    coupled network model's decay rate `λ*` of long failure runs:
//!    `λ* ρ(A)² < 1` is a finite variance, and the error's tail index is
//!    `κ = ln(1/λ*)/ln ρ(A)` (second moments finite for `κ > 2`).
//!
//! `s_worst ≤ 1 − λ* ≤ s_floor` always (tests/coupled.rs checks it).

use crate::model::certificate::{worst_contention_ratio, Certificate, CertificateStatus};

/// The levels of the real-network verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum RealLevel {
    /// Proved stable (the worst-contention certificate).
    Certified,
    /// Computed stable by the coupled model (`λ* ρ² < 1`).
    Stable,
    /// Computed unstable by the coupled model (`λ* ρ² ≥ 1`).
    Unstable,
    /// Proved unstable (the floor bound).
    UnstableProved,
    /// Neither bound decides and `λ*` could not be computed.
    Undecided,
}

impl RealLevel {
    /// The short code (`certified`, `stable`, `unstable`, `unstable_proved`, `undecided`).
    pub fn code(&self) -> &'static str {
        match self {
            RealLevel::Certified => "certified",
            RealLevel::Stable => "stable",
            RealLevel::Unstable => "unstable",
            RealLevel::UnstableProved => "unstable_proved",
            RealLevel::Undecided => "undecided",
        }
    }
}

/// The floor bound of a loop: the most a pending loop can be delivered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Floor {
    /// `q_min = inf_d P(‖w‖ > Δ_d)` of the loop's own type.
    pub q_min: f64,
    /// `s_floor`.
    pub delivery: f64,
    /// `(1 − s_floor) ρ(A)²`.
    pub ratio: f64,
}

/// Where `λ*` comes from.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum RateSource {
    /// The coupled network model.
    Coupled,
    /// A fixed delivery probability: deliveries independent by the job's
    /// assumption, `λ* = 1 − s`.
    Fixed,
    /// Not available, with the reason.
    Unavailable(String),
}

/// What the verdict needs beside the certificate, per loop type.
#[derive(Debug, Clone, PartialEq)]
pub struct RealEvidence {
    /// `q_min` of the loop's own type.
    pub q_min: f64,
    /// `s_floor`.
    pub floor_delivery: f64,
    /// `λ*` (ignored when the source is unavailable).
    pub failure_run_rate: f64,
    /// Where `λ*` comes from.
    pub source: RateSource,
}

/// The real-network verdict of one loop type.
#[derive(Debug, Clone, PartialEq)]
pub struct RealVerdict {
    /// The level.
    pub level: RealLevel,
    /// The floor bound.
    pub floor: Floor,
    /// `λ*` (NaN when unavailable).
    pub failure_run_rate: f64,
    /// `κ = ln(1/λ*)/ln ρ(A)` (`+∞` for `ρ ≤ 1` or `λ* = 0`; NaN when
    /// `λ*` is unavailable).
    pub tail_index: f64,
    /// Where `λ*` comes from.
    pub source: RateSource,
}

/// `κ = ln(1/λ)/ln ρ`: `+∞` where failure runs cannot grow the error.
pub fn tail_index(lambda: f64, rho: f64) -> f64 {
    if !lambda.is_finite() {
        return f64::NAN;
    }
    if rho <= 1.0 || lambda <= 0.0 {
        return f64::INFINITY;
    }
    (1.0 / lambda).ln() / rho.ln()
}

/// The verdict from the certificate, the floor and `λ*`.
pub(crate) fn decide(
    cert: &Certificate,
    rho: f64,
    q_min: f64,
    floor_delivery: f64,
    rate: (f64, RateSource),
) -> RealVerdict {
    let floor = Floor { q_min, delivery: floor_delivery, ratio: worst_contention_ratio(floor_delivery, rho) };
    let (lambda, source) = rate;
    let lambda = if matches!(source, RateSource::Unavailable(_)) { f64::NAN } else { lambda };
    let level = if cert.status == CertificateStatus::Certified {
        RealLevel::Certified
    } else if floor.ratio >= 1.0 {
        RealLevel::UnstableProved
    } else if lambda.is_nan() {
        RealLevel::Undecided
    } else if lambda * rho * rho < 1.0 {
        RealLevel::Stable
    } else {
        RealLevel::Unstable
    };
    RealVerdict { level, floor, failure_run_rate: lambda, tail_index: tail_index(lambda, rho), source }
}

/// `1 − x` in words with the digits that show which side of 1 a ratio
/// near 1 lies on (`1 − 5.9e-8`).
pub(crate) fn ratio_text(r: f64) -> String {
    if r.is_finite() && (r - 1.0).abs() < 1e-6 && (r - 1.0).abs() > 0.0 {
        if r < 1.0 {
            format!("1 - {:.2e}", 1.0 - r)
        } else {
            format!("1 + {:.2e}", r - 1.0)
        }
    } else {
        format!("{r:.6}")
    }
}

/// A probability with six decimals, or in `e` notation below 1e-4 (a
/// worst-contention delivery of 5.9e-8 is not "0.000000").
pub(crate) fn probability_text(p: f64) -> String {
    if p > 0.0 && p < 1e-4 {
        format!("{p:.3e}")
    } else {
        format!("{p:.6}")
    }
}

impl RealVerdict {
    /// The verdict in words, as printed first and stored in the `verdict`
    /// attribute.
    pub fn text(&self, cert: &Certificate, rho: f64) -> String {
        let by = match &self.source {
            RateSource::Coupled => "computed by the coupled model",
            RateSource::Fixed => {
                "computed with the job's fixed delivery, deliveries independent by assumption"
            }
            RateSource::Unavailable(_) => "",
        };
        match self.level {
            RealLevel::Certified => format!(
                "certified in the real network (proved: worst-contention ratio r = {} < 1)",
                ratio_text(cert.ratio)
            ),
            RealLevel::UnstableProved if self.source == RateSource::Fixed => format!(
                "unstable (proved for the job's channel, each event delivered independently with s = {:.6}: \
                 (1 - s) rho^2 = {} >= 1)",
                self.floor.delivery,
                ratio_text(self.floor.ratio)
            ),
            RealLevel::UnstableProved => format!(
                "unstable in the real network (proved: floor ratio (1 - s_floor) rho^2 = {} >= 1, s_floor = {})",
                ratio_text(self.floor.ratio),
                probability_text(self.floor.delivery)
            ),
            RealLevel::Stable => format!(
                "stable in the real network ({by}: tail index kappa = {}, lambda* rho^2 = {} < 1)",
                kappa_text(self.tail_index),
                ratio_text(self.failure_run_rate * rho * rho)
            ),
            RealLevel::Unstable => format!(
                "unstable in the real network ({by}: tail index kappa = {} <= 2, lambda* rho^2 = {} >= 1)",
                kappa_text(self.tail_index),
                ratio_text(self.failure_run_rate * rho * rho)
            ),
            RealLevel::Undecided => match &self.source {
                RateSource::Unavailable(why) => format!(
                    "not decided in the real network (neither bound decides: {}, floor ratio {} < 1; the coupled \
                     model could not be computed: {why}; verify with etde simulate)",
                    if cert.status == CertificateStatus::NotCovered {
                        "the certificate does not cover the policy".to_string()
                    } else {
                        format!("r = {} >= 1", ratio_text(cert.ratio))
                    },
                    ratio_text(self.floor.ratio)
                ),
                _ => "not decided in the real network (verify with etde simulate)".to_string(),
            },
        }
    }
}

fn kappa_text(k: f64) -> String {
    if k.is_infinite() {
        "inf".into()
    } else {
        format!("{k:.3}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::certificate::{certify, ThresholdBound, WorstContention};

    #[test]
    fn the_levels_follow_the_bounds_then_the_rate() {
        let rho = 1.5;
        let cert = |s: f64| certify(WorstContention::fixed(s), rho, ThresholdBound::Bounded);
        // Certified whatever λ*.
        let v = decide(&cert(0.7), rho, 0.1, 0.9, (0.9, RateSource::Coupled));
        assert_eq!(v.level, RealLevel::Certified);
        // Floor ratio ≥ 1: proved unstable.
        let v = decide(&cert(0.2), rho, 0.1, 0.5, (0.6, RateSource::Coupled));
        assert_eq!(v.level, RealLevel::UnstableProved);
        // Between: λ* decides.
        let v = decide(&cert(0.3), rho, 0.1, 0.8, (0.4, RateSource::Coupled));
        assert_eq!(v.level, RealLevel::Stable);
        assert!((v.tail_index - (2.5f64).ln() / (1.5f64).ln()).abs() < 1e-15);
        let v = decide(&cert(0.3), rho, 0.1, 0.8, (0.5, RateSource::Coupled));
        assert_eq!(v.level, RealLevel::Unstable);
        let v = decide(&cert(0.3), rho, 0.1, 0.8, (f64::NAN, RateSource::Unavailable("x".into())));
        assert_eq!(v.level, RealLevel::Undecided);
    }

    #[test]
    fn ratios_near_one_show_their_side() {
        assert_eq!(ratio_text(1.0 - 5.9e-8), "1 - 5.90e-8");
        assert_eq!(ratio_text(1.0 + 2e-9), "1 + 2.00e-9");
        assert_eq!(ratio_text(0.576), "0.576000");
        assert_eq!(probability_text(5.9e-8), "5.900e-8");
        assert_eq!(probability_text(0.744), "0.744000");
        assert_eq!(probability_text(0.0), "0.000000");
    }
}
