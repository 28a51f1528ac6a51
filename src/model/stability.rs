//! The paper's stability conditions and the expected estimation-error
//! variance, with explicit tails (the paper's Theorems 1 and 2, §3.1 and
//! §4.1; the user guide, `docs/guide/src/stability.md` and `horizons.md`).
//!
//! Beyond `D` the idle probabilities are continued geometrically with the
//! ratio `r = 1 − p_γ,D s` (exact when `p_γ,d = p_γ,D` beyond `D`); every
//! infinite sum below is split into the computed part `d ≤ D` and that tail.

use crate::engine::markov::{geometric_tail, IdleDistribution};
use crate::engine::scalar::{HorizonEstimate, VarianceTail};
use crate::model::certificate::{certify, Certificate, CertificateStatus, ThresholdBound, WorstContention};
use crate::model::certified_variance::{certified_variance, BoundInputs};
use crate::model::verdict::{decide, ratio_text, RateSource, RealEvidence, RealLevel, RealVerdict};

/// The paper's model's verdict (its theorems and the variance sum).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// A sufficient condition for Lyapunov mean-square stability holds.
    Stable,
    /// No sufficient condition holds; stability is not guaranteed.
    NotGuaranteed,
    /// The expected variance diverges (terms `π(I,d) Var φ_d` do not decay).
    Unstable,
}

impl Verdict {
    /// The words used on stdout and in HDF5.
    pub fn text(&self) -> &'static str {
        match self {
            Verdict::Stable => "stable: sufficient condition holds",
            Verdict::NotGuaranteed => "not guaranteed",
            Verdict::Unstable => "unstable: variance diverges",
        }
    }
}

/// The report's answer: the real-network certificate first, then the
/// paper's model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Answer {
    /// Certified in the real network (`r < 1`, bounded thresholds).
    Certified,
    /// Stable in the paper's model, not certified for the real network.
    ModelOnly,
    /// No sufficient condition holds (or the network has no steady state).
    NotGuaranteed,
    /// The expected variance diverges in the model.
    Unstable,
}

impl Answer {
    /// The short code (`certified`, `model_only`, `not_guaranteed`, `unstable`).
    pub fn code(&self) -> &'static str {
        match self {
            Answer::Certified => "certified",
            Answer::ModelOnly => "model_only",
            Answer::NotGuaranteed => "not_guaranteed",
            Answer::Unstable => "unstable",
        }
    }
}

/// What a stability report needs about one loop.
#[derive(Debug, Clone)]
pub struct StabilityInput<'a> {
    /// Spectral radius `ρ(A)`.
    pub rho: f64,
    /// `tr Σw`.
    pub noise_trace: f64,
    /// `p_γ,d`, `d = 1..=D`.
    pub p_event: &'a [f64],
    /// `s` (for the coupled model: the mean delivery of an event).
    pub delivery: f64,
    /// `s̄_d`, `d = 1..=D`, the delivery of the events at each delay (the
    /// coupled model's class-resolved evolution); empty: `s` at every `d`.
    pub deliveries: &'a [f64],
    /// `tr Cov φ_d`, `d = 0..=D`.
    pub variance_predicted: &'a [f64],
    /// `tr P̂_d`, `d = 0..=D`.
    pub variance_bound: &'a [f64],
    /// `π(I,d)`.
    pub idle: &'a IdleDistribution,
    /// `Some(p)` for a constant policy `p_γ,d = p` (Theorem 2).
    pub constant_policy: Option<f64>,
    /// The network's busy probability, when there is one.
    pub busy: Option<f64>,
    /// The horizon estimate, whose asymptotic `lim p_γ,d` gives Theorem 1's
    /// limit ratio `1 − p_∞ s` (without it: the last ratio).
    pub limit: Option<&'a HorizonEstimate>,
    /// The loop's worst-contention delivery (real-network certificate).
    pub worst: WorstContention,
    /// Whether the policy's thresholds are bounded (the certificate's premise).
    pub bound: ThresholdBound,
    /// The plant and the largest threshold, for the certified variance bound.
    pub plant: PlantBound,
}

/// What the certified variance bound reads of a loop
/// ([`crate::model::certified_variance`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PlantBound {
    /// `A` (n × n).
    pub a: nalgebra::DMatrix<f64>,
    /// `Σw` (n × n).
    pub noise_cov: nalgebra::DMatrix<f64>,
    /// `λ_min(W)` of the trigger weight (1: the ball).
    pub weight_min: f64,
    /// `Δ_max`: the largest threshold the loop runs (computed thresholds
    /// repeat their last value beyond `D`; the bound is for the thresholds
    /// as run, so their own error in meeting a target does not enter).
    pub delta_max: f64,
}

impl PlantBound {
    /// A scalar loop running `thresholds`.
    pub fn scalar(a: f64, noise_var: f64, thresholds: &[f64]) -> Self {
        Self {
            a: nalgebra::DMatrix::from_element(1, 1, a),
            noise_cov: nalgebra::DMatrix::from_element(1, 1, noise_var),
            weight_min: 1.0,
            delta_max: delta_max(thresholds),
        }
    }
}

/// A bound in words: 4 decimals, e notation from 1e6 (it reaches `1/s_worst`).
pub(crate) fn bound_text(v: f64) -> String {
    if v.abs() >= 1e6 {
        format!("{v:.4e}")
    } else {
        format!("{v:.4}")
    }
}

/// The largest threshold (NaN where one is not finite).
pub(crate) fn delta_max(thresholds: &[f64]) -> f64 {
    thresholds.iter().fold(0.0, |m: f64, &v| if v.is_nan() || m.is_nan() { f64::NAN } else { m.max(v) })
}

impl StabilityInput<'_> {
    /// The delivery of the events at delay `i + 1`.
    fn delivery_at(&self, i: usize) -> f64 {
        self.deliveries.get(i).copied().unwrap_or(self.delivery)
    }

    /// The delivery that continues the chain beyond `D` (the last delay's).
    fn limit_delivery(&self) -> f64 {
        self.deliveries.last().copied().unwrap_or(self.delivery)
    }
}

/// An infinite sum: the part up to `D` and a tail.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeriesSum {
    /// `Σ_{d ≤ D}`.
    pub partial: f64,
    /// Lower and upper bound on the tail `Σ_{d > D}`; `None` when the
    /// tail diverges or is not bracketed (see `diverges`).
    pub tail: Option<(f64, f64)>,
    /// With no tail: whether it is known to diverge (else it is only not
    /// bracketed: it may be finite).
    pub diverges: bool,
}

impl SeriesSum {
    /// Lower and upper bound on the whole sum; `None` when it diverges.
    pub fn total(&self) -> Option<(f64, f64)> {
        self.tail.map(|(lo, hi)| (self.partial + lo, self.partial + hi))
    }
}

/// The stability report of one loop.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilityReport {
    /// `π(I,d+1)/π(I,d) = 1 − p_γ,d+1 s`, `d = 0..D−1`.
    pub ratios: Vec<f64>,
    /// Estimate of `lim` of the ratios, `1 − p_∞ s` with `p_∞` the
    /// asymptotic event probability (policy limit, or extrapolated from the
    /// computed `p_γ,d`); the last ratio when no horizon estimate is given.
    pub ratio_limit: f64,
    /// Uncertainty of `ratio_limit` (`s` times that of `p_∞`).
    pub ratio_limit_error: f64,
    /// Where `ratio_limit` comes from, in words.
    pub ratio_limit_source: String,
    /// Theorem 1's bound `1/(1 + ρ²)`.
    pub theorem1_bound: f64,
    /// Theorem 1 with the limit estimate: `ratio_limit + ratio_limit_error
    /// < 1/(1+ρ²)` (the uncertainty counts against it).
    pub theorem1_holds: bool,
    /// Whether every computed ratio is below the bound (the Remark's premise).
    pub theorem1_holds_for_all_d: bool,
    /// Theorem 2 (constant policy): `(1 − p_γ s) ρ²` and whether it is `< 1`.
    pub theorem2: Option<(f64, bool)>,
    /// `π(I,0)`.
    pub reliability: f64,
    /// The Remark's bound `ρ²/(1 + ρ²)` (reliability must exceed it when
    /// Theorem 1 holds for all d).
    pub reliability_bound: f64,
    /// Network steady state (`busy < 1`), when there is a network.
    pub network_steady_state: Option<bool>,
    /// `Σ_d π(I,d) tr Cov φ_d`; its tail is bracketed by `tail_mass·tr Σw`
    /// (every `φ_d` has variance `≥ tr Σw`) and the bound's tail.
    pub variance_predicted: SeriesSum,
    /// `Σ_d π(I,d) tr P̂_d` with its exact geometric tail.
    pub variance_bound: SeriesSum,
    /// Ratio of the last two terms `π(I,d) tr Cov φ_d` (divergence test).
    pub predicted_term_ratio: f64,
    /// The paper's model's verdict and the condition that gave it.
    pub verdict: Verdict,
    /// Why.
    pub reason: String,
    /// The real-network certificate.
    pub certificate: Certificate,
    /// The answer (certificate first, then the model's verdict).
    pub answer: Answer,
    /// `ρ(A)`.
    pub rho: f64,
    /// The verdict in the real network (certificate, floor bound and the
    /// coupled model's `λ*`; `Self::attach_real`).
    pub real: RealVerdict,
    /// The certified variance bound `B` (where the certificate holds).
    pub certified_variance: Option<crate::model::certified_variance::CertifiedVariance>,
}

impl StabilityReport {
    /// Decide the real-network verdict from `evidence` (the floor bound
    /// and `λ*`, which need every loop of the network).
    pub(crate) fn attach_real(&mut self, evidence: &RealEvidence) {
        self.real = decide(
            &self.certificate,
            self.rho,
            evidence.q_min,
            evidence.floor_delivery,
            (evidence.failure_run_rate, evidence.source.clone()),
        );
    }

    /// The verdict in words, as printed first and stored in the `verdict`
    /// attribute: the real network's ([`RealVerdict::text`]), or where
    /// nothing decides it, the certificate and the paper's model.
    pub(crate) fn answer_text(&self) -> String {
        match self.real.level {
            RealLevel::Certified => match self.certified_variance {
                Some(b) => format!(
                    "certified in the real network (worst-contention ratio r < 1): E variance <= {} (certified bound)",
                    bound_text(b.value)
                ),
                None => "certified in the real network (worst-contention ratio r < 1)".to_string(),
            },
            RealLevel::Undecided => {
                format!("{}; {}", self.real.text(&self.certificate, self.rho), self.model_text())
            }
            _ => self.real.text(&self.certificate, self.rho),
        }
    }

    /// The certificate and the paper's model in words.
    pub(crate) fn model_text(&self) -> String {
        let r = self.certificate.ratio;
        match (self.answer, &self.certificate.bound) {
            (Answer::Certified, _) => {
                "certified in the real network (worst-contention ratio r < 1)".to_string()
            }
            (Answer::ModelOnly, ThresholdBound::Unbounded(why)) => {
                format!("stable in the paper's model (not covered by the real-network certificate: {why})")
            }
            (Answer::ModelOnly, _) => "stable in the paper's model (not certified: r ≥ 1)".to_string(),
            (Answer::NotGuaranteed, ThresholdBound::Unbounded(_))
            | (Answer::Unstable, ThresholdBound::Unbounded(_)) => {
                format!("{} (not covered by the real-network certificate)", self.verdict.text())
            }
            (Answer::NotGuaranteed, _) | (Answer::Unstable, _) => {
                format!(
                    "{} (not certified in the real network: r = {} ≥ 1)",
                    self.verdict.text(),
                    ratio_text(r)
                )
            }
        }
    }
}

/// `Σ_{k≥1} r^k P̂_{D+k}` with `P̂_{d+1} = ρ² P̂_d + q` and `r = 1 − rate`,
/// or `None` if infinite. The rate is passed, not `r`, so that rates below
/// `1e-16` (where `r` rounds to 1) keep their accuracy.
fn bound_tail_factor(rate: f64, rho2: f64, p_d: f64, q: f64) -> Option<f64> {
    let r = 1.0 - rate;
    if !(rate > 0.0 && r * rho2 < 1.0) {
        return None;
    }
    if r <= 0.0 {
        return Some(0.0);
    }
    // P̂_{D+k} = ρ^{2k} (P̂_D − c) + c with c = q/(1 − ρ²) (ρ ≠ 1); for ρ = 1,
    // P̂_{D+k} = P̂_D + k q. Σ r^k = r/rate.
    if (rho2 - 1.0).abs() < crate::tolerances::UNIT_RHO2_TOL {
        return Some(p_d * geometric_tail(rate) + q * geometric_tail(rate) / rate);
    }
    let c = q / (1.0 - rho2);
    Some((p_d - c) * (r * rho2) / (1.0 - r * rho2) + c * geometric_tail(rate))
}

/// `Σ_{d ≤ D} π(I,d) tr P̂_d`, saturated at `f64::MAX`. Entries of
/// `variance_bound` saturated at `f64::MAX` (beyond f64) are recomputed in
/// logs from the scalar recursion, so that tiny `π(I,d)` times huge `P̂_d`
/// still counts.
fn bound_partial(pi: &[f64], bound: &[f64], rho2: f64, noise_trace: f64) -> f64 {
    let mut ln_p = noise_trace.ln();
    let mut sum = 0.0;
    for (d, (&p, &v)) in pi.iter().zip(bound).enumerate() {
        if d > 0 {
            ln_p = crate::engine::scalar::ln_bound_next(ln_p, rho2, noise_trace);
        }
        sum += if v >= f64::MAX { (p.ln() + ln_p).exp() } else { p * v };
    }
    sum.min(f64::MAX)
}

/// The predicted sum `Σ_d π(I,d) tr Cov φ_d`: the tail beyond `D` is
/// bracketed rigorously below by `tail_mass · tr Σw` (every `φ_d` has
/// variance `≥ tr Σw`) and above by the bound's tail (1-D majorization,
/// when it converges), and estimated from the terms' own asymptotics (the
/// horizon estimate, value ± error). The estimate narrows the bracket; where
/// it falls outside, the rigorous bracket stands. `tail = None` only when
/// the bound's tail diverges and the terms' asymptotics do not give a
/// converging tail.
fn predicted_sum(inp: &StabilityInput<'_>, partial: f64, bound_tail: Option<f64>) -> SeriesSum {
    let lo_rigorous = inp.idle.tail_mass * inp.noise_trace;
    let estimate = inp.limit.and_then(|h| h.expected_variance).filter(|v| v.error.is_finite());
    let tail = match (estimate, bound_tail) {
        (Some(v), hi) => {
            let hi_rigorous = hi.unwrap_or(f64::INFINITY);
            let (lo, up) = (
                (v.value - v.error - partial).max(lo_rigorous),
                (v.value + v.error - partial).min(hi_rigorous),
            );
            if lo <= up {
                Some((lo, up))
            } else {
                // The estimate falls outside the rigorous bracket: the bracket stands.
                Some((lo_rigorous, hi.unwrap_or(lo_rigorous.max(v.value + v.error - partial))))
            }
        }
        (None, Some(h)) => Some((lo_rigorous, h)),
        (None, None) => None,
    };
    let diverges = tail.is_none()
        && match inp.limit {
            Some(h) => matches!(h.variance_tail, VarianceTail::Diverges { .. }),
            None => predicted_term_ratio(inp) >= 1.0,
        };
    SeriesSum { partial, tail, diverges }
}

/// Theorem 1's limit ratio `1 − p_∞ s`: its value, its uncertainty and
/// where it comes from (the horizon estimate, or the last ratio).
fn ratio_limit(inp: &StabilityInput<'_>, ratios: &[f64]) -> (f64, f64, String) {
    let s = inp.limit_delivery();
    match inp.limit {
        Some(h) => (
            1.0 - h.p_event_limit.value * s,
            h.p_event_limit.error * s,
            format!("1 - p_inf s with p_inf = {:.9} from {}", h.p_event_limit.value, h.limit_source.text()),
        ),
        None => (*ratios.last().unwrap_or(&1.0), 0.0, "the last ratio".to_string()),
    }
}

/// The two variance sums and the ratio their tails were bracketed with.
struct VarianceSums {
    /// `Σ_d π(I,d) tr P̂_d`.
    bound: SeriesSum,
    /// `Σ_d π(I,d) tr Cov φ_d`.
    predicted: SeriesSum,
    /// The tail's ratio `r` (the larger of the last and the limit ratio).
    tail_ratio: f64,
    /// The limit ratio `1 − p_∞ s` (NaN when unknown).
    limit_ratio: f64,
}

/// Sum both variance series, each with its tail beyond `D`.
fn variance_sums(inp: &StabilityInput<'_>, rho2: f64) -> VarianceSums {
    let pi = &inp.idle.pi_idle;
    let d_max = pi.len() - 1;
    let partial_pred: f64 = pi.iter().zip(inp.variance_predicted).map(|(p, v)| p * v).sum();
    let partial_bound = bound_partial(pi, inp.variance_bound, rho2, inp.noise_trace);
    // The tail's ratios tend to the limit: the bound's tail converges only if
    // the limit ratio does; the tail is bracketed with the larger of the last
    // and the limit ratio.
    let rate_lim = match inp.limit {
        Some(h) => h.p_event_limit.value * inp.limit_delivery(),
        None => inp.idle.tail_rate,
    };
    let (r_lim, rate) = (1.0 - rate_lim, inp.idle.tail_rate.min(rate_lim));
    let bound_tail = if r_lim * rho2 < 1.0 {
        bound_tail_factor(rate, rho2, inp.variance_bound[d_max], inp.noise_trace).map(|f| pi[d_max] * f)
    } else {
        None
    };
    VarianceSums {
        bound: SeriesSum {
            partial: partial_bound,
            tail: bound_tail.map(|t| (t, t)),
            diverges: bound_tail.is_none() && r_lim * rho2 >= 1.0,
        },
        predicted: predicted_sum(inp, partial_pred, bound_tail),
        tail_ratio: 1.0 - rate,
        limit_ratio: r_lim,
    }
}

/// Ratio of the last two terms `π(I,d) tr Cov φ_d` (from the horizon
/// estimate's tail when there is one); NaN when undetermined.
fn predicted_term_ratio(inp: &StabilityInput<'_>) -> f64 {
    let (pi, var) = (&inp.idle.pi_idle, inp.variance_predicted);
    let d_max = pi.len() - 1;
    match inp.limit.and_then(|h| h.variance_tail.term_ratio()) {
        Some(q) => q,
        None if d_max >= 1 && pi[d_max - 1] * var[d_max - 1] > 0.0 => {
            (pi[d_max] * var[d_max]) / (pi[d_max - 1] * var[d_max - 1])
        }
        None => f64::NAN,
    }
}

/// What the paper's model's verdict is decided from.
struct Evidence {
    network_ok: bool,
    theorem1_holds: bool,
    ratio_limit: f64,
    theorem1_bound: f64,
    theorem2: Option<(f64, bool)>,
    bound_converges: bool,
    tail_ratio: f64,
    limit_ratio: f64,
    rho2: f64,
    predicted_diverges: bool,
    predicted_term_ratio: f64,
    predicted_converges: bool,
}

/// The paper's model's verdict and why, the first condition that decides.
fn verdict(ev: &Evidence) -> (Verdict, String) {
    let (r, rho2, q) = (ev.tail_ratio, ev.rho2, ev.predicted_term_ratio);
    if !ev.network_ok {
        (Verdict::NotGuaranteed, "the network has no steady state (busy probability ≥ 1)".to_string())
    } else if ev.theorem1_holds {
        (
            Verdict::Stable,
            format!("Theorem 1: ratio limit {:.6} < 1/(1+rho^2) = {:.6}", ev.ratio_limit, ev.theorem1_bound),
        )
    } else if let Some((lhs, true)) = ev.theorem2 {
        (Verdict::Stable, format!("Theorem 2: (1 - p_gamma s) rho^2 = {lhs:.6} < 1"))
    } else if ev.bound_converges {
        (
            Verdict::Stable,
            format!("the majorizing variance sum converges: ratio {r:.6} x rho^2 = {:.6} < 1", r * rho2),
        )
    } else if ev.predicted_diverges {
        (
            Verdict::Unstable,
            format!(
                "terms pi(I,d) Var phi_d do not decay (asymptotic ratio {q:.4} >= 1); \
                 the expected variance diverges (from the terms' asymptotics)"
            ),
        )
    } else if ev.predicted_converges {
        (
            Verdict::NotGuaranteed,
            format!(
                "{} and no sufficient condition holds; \
                 the terms pi(I,d) Var phi_d decay (asymptotic ratio {q:.6}), so the model's \
                 expected variance is finite",
                bound_why(r, ev.limit_ratio, rho2)
            ),
        )
    } else {
        (
            Verdict::NotGuaranteed,
            format!("{} and no sufficient condition holds", bound_why(r, ev.limit_ratio, rho2)),
        )
    }
}

/// Why the bound's sum has no tail: it diverges (the limit ratio
/// `r_lim ρ² ≥ 1`), or its tail is not bracketed: the limit is unknown, the
/// event rate tends to 0 (the policy's events become rare, and `π(I,d)`
/// need not decay geometrically), or the ratio at `D` (`r`) is still above
/// the limit's.
fn bound_why(r: f64, r_lim: f64, rho2: f64) -> String {
    if r_lim * rho2 >= 1.0 {
        format!("the bound's sum diverges (limit ratio {r_lim:.6} x rho^2 = {:.6} >= 1)", r_lim * rho2)
    } else if r_lim.is_nan() {
        "the bound's tail is not bracketed (the limit of the event rate is not known at this horizon)"
            .to_string()
    } else if 1.0 - r_lim <= 0.0 || 1.0 - r <= 0.0 {
        format!(
            "the bound's tail is not bracketed (the event rate tends to {:.1e}: the policy's events become rare, \
             so pi(I,d) need not decay geometrically; ratio {r:.6} x rho^2 = {:.6})",
            1.0 - r,
            r * rho2
        )
    } else {
        format!(
            "the bound's tail is not bracketed (ratio {r:.6} x rho^2 = {:.6} at D, limit ratio {r_lim:.6} x rho^2 = \
             {:.6}: the tail is still settling; a longer horizon may decide)",
            r * rho2,
            r_lim * rho2
        )
    }
}

/// The answer: the real-network certificate first, then the model's verdict.
fn answer(status: CertificateStatus, verdict: Verdict) -> Answer {
    match (status, verdict) {
        (CertificateStatus::Certified, _) => Answer::Certified,
        (_, Verdict::Stable) => Answer::ModelOnly,
        (_, Verdict::NotGuaranteed) => Answer::NotGuaranteed,
        (_, Verdict::Unstable) => Answer::Unstable,
    }
}

/// Build the report.
pub fn report(inp: &StabilityInput<'_>) -> StabilityReport {
    let s = inp.limit_delivery();
    let rho2 = inp.rho * inp.rho;
    let ratios: Vec<f64> =
        inp.p_event.iter().enumerate().map(|(i, p)| 1.0 - p * inp.delivery_at(i)).collect();
    let (ratio_limit, ratio_limit_error, ratio_limit_source) = ratio_limit(inp, &ratios);
    let theorem1_bound = 1.0 / (1.0 + rho2);
    let theorem1_holds = ratio_limit + ratio_limit_error.min(1.0) < theorem1_bound;
    let theorem2 = inp.constant_policy.map(|p| {
        let lhs = (1.0 - p * s) * rho2;
        (lhs, lhs < 1.0)
    });
    let sums = variance_sums(inp, rho2);
    let predicted_term_ratio = predicted_term_ratio(inp);
    let predicted_diverges = match inp.limit {
        Some(h) => matches!(h.variance_tail, VarianceTail::Diverges { .. }),
        None => predicted_term_ratio >= 1.0,
    };
    let network_steady_state = inp.busy.map(|p| p < 1.0);
    let (verdict, reason) = verdict(&Evidence {
        network_ok: network_steady_state.unwrap_or(true),
        theorem1_holds,
        ratio_limit,
        theorem1_bound,
        theorem2,
        bound_converges: sums.bound.tail.is_some(),
        tail_ratio: sums.tail_ratio,
        limit_ratio: sums.limit_ratio,
        rho2,
        predicted_diverges,
        predicted_term_ratio,
        predicted_converges: sums.predicted.tail.is_some(),
    });
    let certificate = certify(inp.worst.clone(), inp.rho, inp.bound.clone());
    let certified_variance = (certificate.status == CertificateStatus::Certified)
        .then(|| {
            certified_variance(&BoundInputs {
                a: &inp.plant.a,
                noise_cov: &inp.plant.noise_cov,
                delta_max: inp.plant.delta_max,
                weight_min: inp.plant.weight_min,
                worst: certificate.worst.delivery,
            })
        })
        .flatten();
    let real = decide(
        &certificate,
        inp.rho,
        0.0,
        1.0,
        (f64::NAN, RateSource::Unavailable("the real-network evidence was not attached".into())),
    );
    StabilityReport {
        rho: inp.rho,
        real,
        theorem1_holds_for_all_d: ratios.iter().all(|&r| r < theorem1_bound),
        ratios,
        ratio_limit,
        ratio_limit_error,
        ratio_limit_source,
        theorem1_bound,
        theorem1_holds,
        theorem2,
        reliability: inp.idle.pi_idle[0],
        reliability_bound: rho2 / (1.0 + rho2),
        network_steady_state,
        variance_predicted: sums.predicted,
        variance_bound: sums.bound,
        predicted_term_ratio,
        verdict,
        reason,
        answer: answer(certificate.status, verdict),
        certificate,
        certified_variance,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bound_tail_matches_brute_force_sum() {
        for &(r, rho2, p, q) in &[(0.3, 2.25, 5.0, 1.0), (0.5, 1.0, 3.0, 0.5), (0.2, 0.49, 1.0, 1.0)] {
            let mut acc = 0.0;
            let mut ph = p;
            let mut rk = 1.0;
            for _ in 0..400 {
                ph = rho2 * ph + q;
                rk *= r;
                acc += rk * ph;
            }
            let f = bound_tail_factor(1.0 - r, rho2, p, q).unwrap();
            assert!((f - acc).abs() < 1e-12 * acc, "r={r} rho2={rho2}: {f} vs {acc}");
        }
        assert!(bound_tail_factor(0.5, 2.0, 1.0, 1.0).is_none());
        // A rate below rounding: the tail ≈ c r/ε for ρ < 1, not infinite.
        let f = bound_tail_factor(1e-20, 0.25, 1.0, 1.0).unwrap();
        assert!((f - (1.0 / 0.75) * 1e20).abs() < 1e-12 * f, "{f:e}");
    }
}
