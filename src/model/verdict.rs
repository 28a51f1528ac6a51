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
    /// The asymptotic ratio of the terms `π(I,d) Var φ_d` under the same
    /// model (the coupled evolution's), when known: `≥ 1` is a diverging
    /// variance whatever `λ*` (events too rare for the plant).
    pub term_ratio: Option<f64>,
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
    /// `κ = ln(1/Λ)/ln ρ(A)` with `Λ` the slower of `λ*` and the terms'
    /// decay `term_ratio/ρ²` (`+∞` for `ρ ≤ 1` or `Λ = 0`; NaN when `λ*` is
    /// unavailable).
    pub tail_index: f64,
    /// Where `λ*` comes from.
    pub source: RateSource,
    /// The terms' asymptotic ratio the verdict used (see [`RealEvidence`]).
    pub term_ratio: Option<f64>,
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

/// The slower decay of the error's tail: `λ*` of the failure runs, or the
/// terms' `term_ratio/ρ²` where that is slower (events too rare for the
/// plant also leave the error undelivered for long).
fn effective_rate(lambda: f64, term_ratio: Option<f64>, rho: f64) -> f64 {
    match term_ratio {
        Some(r) if rho > 1.0 && r.is_finite() => lambda.max(r / (rho * rho)),
        _ => lambda,
    }
}

/// The verdict from the certificate, the floor, `λ*` and the terms'
/// asymptotic ratio (`evidence`).
pub fn decide(cert: &Certificate, rho: f64, evidence: &RealEvidence) -> RealVerdict {
    let floor_delivery = evidence.floor_delivery;
    let floor = Floor {
        q_min: evidence.q_min,
        delivery: floor_delivery,
        ratio: worst_contention_ratio(floor_delivery, rho),
    };
    let source = evidence.source.clone();
    let lambda =
        if matches!(source, RateSource::Unavailable(_)) { f64::NAN } else { evidence.failure_run_rate };
    let terms_grow = evidence.term_ratio.is_some_and(|r| r >= 1.0);
    let level = if cert.status == CertificateStatus::Certified {
        RealLevel::Certified
    } else if floor.ratio >= 1.0 {
        RealLevel::UnstableProved
    } else if lambda.is_nan() {
        RealLevel::Undecided
    } else if lambda * rho * rho < 1.0 && !terms_grow {
        RealLevel::Stable
    } else {
        RealLevel::Unstable
    };
    let tail = tail_index(effective_rate(lambda, evidence.term_ratio, rho), rho);
    RealVerdict {
        level,
        floor,
        failure_run_rate: lambda,
        tail_index: tail,
        source,
        term_ratio: evidence.term_ratio,
    }
}

/// `1 − x` in words with the digits that show which side of 1 a ratio
/// near 1 lies on (`1 − 5.9e-8`).
pub fn ratio_text(r: f64) -> String {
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
                "unstable in the real network (proved: floor ratio (1 - s_floor) rho^2 = {} >= 1, s_floor = {:.6})",
                ratio_text(self.floor.ratio),
                self.floor.delivery
            ),
            RealLevel::Stable => format!(
                "stable in the real network ({by}: tail index kappa = {}, lambda* rho^2 = {} < 1{})",
                kappa_text(self.tail_index),
                ratio_text(self.failure_run_rate * rho * rho),
                match self.term_ratio {
                    Some(r) if rho > 1.0 && r / (rho * rho) > self.failure_run_rate => {
                        format!(", the terms pi(I,d) Var phi_d decay slower: ratio {} < 1", ratio_text(r))
                    }
                    _ => String::new(),
                }
            ),
            RealLevel::Unstable if self.failure_run_rate * rho * rho < 1.0 => format!(
                "unstable in the real network ({by}: the terms pi(I,d) Var phi_d do not decay (ratio {} >= 1): \
                 events too rare for the plant, although failure runs alone give lambda* rho^2 = {} < 1)",
                ratio_text(self.term_ratio.unwrap_or(f64::NAN)),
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

    fn ev(
        q_min: f64,
        floor_delivery: f64,
        rate: f64,
        source: RateSource,
        term_ratio: Option<f64>,
    ) -> RealEvidence {
        RealEvidence { q_min, floor_delivery, failure_run_rate: rate, source, term_ratio }
    }

    #[test]
    fn terms_that_do_not_decay_are_unstable_whatever_the_runs() {
        let rho = 1.1;
        let cert = certify(WorstContention::fixed(0.0), rho, ThresholdBound::Unbounded("test".into()));
        // Failure runs decay fast (λ* ρ² = 0.2) but events are rare: the
        // terms grow by 1.19 a period.
        let v = decide(&cert, rho, &ev(0.0, 0.87, 0.165, RateSource::Coupled, Some(1.19)));
        assert_eq!(v.level, RealLevel::Unstable);
        assert!(v.tail_index < 2.0, "{}", v.tail_index);
        assert!(v.text(&cert, rho).contains("do not decay"), "{}", v.text(&cert, rho));
        // Terms decaying slower than the runs set the tail index.
        let v = decide(&cert, rho, &ev(0.0, 0.87, 0.165, RateSource::Coupled, Some(0.6)));
        assert_eq!(v.level, RealLevel::Stable);
        assert!((v.tail_index - (1.21f64 / 0.6).ln() / rho.ln()).abs() < 1e-12);
    }

    #[test]
    fn the_levels_follow_the_bounds_then_the_rate() {
        let rho = 1.5;
        let cert = |s: f64| certify(WorstContention::fixed(s), rho, ThresholdBound::Bounded);
        // Certified whatever λ*.
        let v = decide(&cert(0.7), rho, &ev(0.1, 0.9, 0.9, RateSource::Coupled, None));
        assert_eq!(v.level, RealLevel::Certified);
        // Floor ratio ≥ 1: proved unstable.
        let v = decide(&cert(0.2), rho, &ev(0.1, 0.5, 0.6, RateSource::Coupled, None));
        assert_eq!(v.level, RealLevel::UnstableProved);
        // Between: λ* decides.
        let v = decide(&cert(0.3), rho, &ev(0.1, 0.8, 0.4, RateSource::Coupled, None));
        assert_eq!(v.level, RealLevel::Stable);
        assert!((v.tail_index - (2.5f64).ln() / (1.5f64).ln()).abs() < 1e-15);
        let v = decide(&cert(0.3), rho, &ev(0.1, 0.8, 0.5, RateSource::Coupled, None));
        assert_eq!(v.level, RealLevel::Unstable);
        let v = decide(&cert(0.3), rho, &ev(0.1, 0.8, f64::NAN, RateSource::Unavailable("x".into()), None));
        assert_eq!(v.level, RealLevel::Undecided);
    }

    #[test]
    fn ratios_near_one_show_their_side() {
        assert_eq!(ratio_text(1.0 - 5.9e-8), "1 - 5.90e-8");
        assert_eq!(ratio_text(1.0 + 2e-9), "1 + 2.00e-9");
        assert_eq!(ratio_text(0.576), "0.576000");
    }
}
