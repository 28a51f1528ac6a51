//! Horizon-aware estimates: how much the truncation at `D` moves the
//! reliability `π(I,0)` and the expected variance, and the asymptotic
//! event probability that the tail and Theorem 1 use.
//!
//! Beyond `D` the idle chain is continued geometrically with the last ratio
//! `1 − p_γ,D s` (and the variance terms with their last ratio). Writing
//! `Q_D` for a quantity computed that way at horizon `D`, the horizon error
//! is `Q_∞ − Q_D`. When the `Q_D` settle geometrically (their successive
//! changes `δ_D = Q_D − Q_{D−1}` shrink by a ratio `ρ < 1`, as they do when
//! `p_γ,d` converges and `π(I,d)` decays), `Q_∞ − Q_D ≈ δ_D ρ/(1 − ρ)`; the
//! estimate takes the largest of the last two observed ratios. Changes at
//! the rounding level count as converged, and every estimate carries the
//! rounding floor [`tol::ROUNDING_FLOOR`] so it is never zero.

use super::series::{variance_tail, VarianceTail};
use crate::tolerances as tol;

/// A value with its horizon error estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HorizonValue {
    /// The value at the horizon `D` (geometric continuation beyond).
    pub value: f64,
    /// Estimated `|Q_∞ − Q_D|` (absolute); `+∞` while not settled.
    pub error: f64,
}

/// The horizon estimate after `D` delays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HorizonEstimate {
    /// `D`.
    pub delays: usize,
    /// `π(I,0)` and its horizon error.
    pub reliability: HorizonValue,
    /// The expected predicted-error variance `Σ_d π(I,d) Var φ_d` and its
    /// horizon error; `None` when its tail is not decided or diverges (see
    /// `variance_tail`).
    pub expected_variance: Option<HorizonValue>,
    /// What the terms `π(I,d) Var φ_d` do beyond `D` (their asymptotics).
    pub variance_tail: VarianceTail,
    /// The asymptotic event probability `lim p_γ,d` and its uncertainty.
    pub p_event_limit: HorizonValue,
    /// How that limit was obtained.
    pub limit_source: LimitSource,
}

impl HorizonEstimate {
    /// Keep the expected variance inside a rigorous bracket `[lo, hi]` of
    /// the same sum (the stability report's): an estimate outside it is
    /// moved to the nearest end with the bracket's width as its error.
    /// Ends that rounding has swapped (a bracket of zero width, e.g. A = 0,
    /// where every Var φ_d = Σw) are put back in order.
    pub(crate) fn clamp_expected_variance(&mut self, lo: f64, hi: f64) {
        let (lo, hi) = (lo.min(hi), lo.max(hi));
        if let Some(v) = self.expected_variance.as_mut() {
            if v.value < lo || v.value > hi {
                v.value = v.value.clamp(lo, hi);
                v.error = v.error.max(hi - lo);
            }
        }
    }
}

/// Where the asymptotic event probability comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum LimitSource {
    /// The policy's own limit (target event probabilities).
    Policy,
    /// Aitken's Δ² extrapolation of the last computed `p_γ,d` (they settle
    /// geometrically).
    Extrapolated,
    /// The last computed `p_γ,d` (its changes are at the rounding level).
    Settled,
    /// The last computed `p_γ,d`; the sequence has not settled, so the
    /// uncertainty is the spread of the last values.
    LastValue,
}

impl LimitSource {
    /// In words, for reports.
    pub fn text(&self) -> &'static str {
        match self {
            LimitSource::Policy => "the policy's limit",
            LimitSource::Extrapolated => "Aitken extrapolation of p_gamma,d",
            LimitSource::Settled => "p_gamma,d settled to rounding",
            LimitSource::LastValue => "last p_gamma,d (not settled)",
        }
    }
}

/// Incremental horizon bookkeeping along an evolution.
#[derive(Debug, Clone)]
pub struct HorizonMonitor {
    delivery: f64,
    u: f64,
    sum_u: f64,
    sum_uv: f64,
    pi0: Vec<f64>,
    ev: Vec<f64>,
    ev_model_error: f64,
    v: Vec<f64>,
    tail: VarianceTail,
    p: Vec<f64>,
    policy_limit: Option<f64>,
    pushed: usize,
    diverging: usize,
    last_rate: f64,
    /// `Σ_{d>D} π(I,d)`: the share of the idle chain beyond the horizon.
    tail_share: f64,
}

/// Consecutive steps classified [`VarianceTail::Diverges`] after which the
/// expected variance counts as diverging for the horizon choice.
pub(crate) const DIVERGING_STEPS: usize = 8;

/// Keep this many of the latest values.
const HISTORY: usize = 4;

fn push_hist(v: &mut Vec<f64>, x: f64) {
    if v.len() == HISTORY {
        v.remove(0);
    }
    v.push(x);
}

/// Estimated `|Q_∞ − Q_D|` from the latest values (oldest first), with
/// `floor` the rounding level; `+∞` when they have not settled.
fn settle_error(hist: &[f64], floor: f64) -> f64 {
    let n = hist.len();
    if n < 3 {
        return f64::INFINITY;
    }
    let d: Vec<f64> = hist.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    let k = d.len();
    if d[k - 1] <= floor && d[k - 2] <= floor {
        return floor + d[k - 1];
    }
    let mut rho: f64 = 0.0;
    for i in (1..k).rev().take(2) {
        if d[i - 1] > 0.0 {
            rho = rho.max(d[i] / d[i - 1]);
        } else if d[i] > floor {
            return f64::INFINITY;
        }
    }
    if rho < 0.99 {
        tol::HORIZON_SAFETY * d[k - 1] * rho / (1.0 - rho) + floor
    } else {
        f64::INFINITY
    }
}

impl HorizonMonitor {
    /// Start at `d = 0` with `Var φ_0 = v0`, delivery `s`; `policy_limit`
    /// is the limit of the targets when they come from a policy.
    pub fn new(delivery: f64, v0: f64, policy_limit: Option<f64>) -> Self {
        Self {
            delivery,
            u: 1.0,
            sum_u: 1.0,
            sum_uv: v0,
            pi0: Vec::new(),
            ev: Vec::new(),
            ev_model_error: f64::INFINITY,
            v: vec![v0],
            tail: VarianceTail::Unsettled,
            p: Vec::new(),
            policy_limit,
            pushed: 0,
            diverging: 0,
            last_rate: 1.0,
            tail_share: 0.0,
        }
    }

    /// Replay a finished evolution (`p_event` for `d = 1..=D`,
    /// `variance[d]` for `d = 0..=D`).
    pub fn replay(delivery: f64, p_event: &[f64], variance: &[f64], policy_limit: Option<f64>) -> Self {
        let mut m = Self::new(delivery, variance[0], policy_limit);
        for (p, v) in p_event.iter().zip(&variance[1..]) {
            m.push(*p, *v);
        }
        m
    }

    /// Replay a finished evolution whose events at delay `d` are
    /// delivered with probability `deliveries[d − 1]` (the class-resolved
    /// evolution's `s̄_d`).
    pub(crate) fn replay_by_delay(
        deliveries: &[f64],
        p_event: &[f64],
        variance: &[f64],
        policy_limit: Option<f64>,
    ) -> Self {
        let mut m = Self::new(deliveries.first().copied().unwrap_or(1.0), variance[0], policy_limit);
        for ((p, v), s) in p_event.iter().zip(&variance[1..]).zip(deliveries) {
            m.push_delivered(*p, *v, *s);
        }
        m
    }

    /// Add delay `d` with `p_γ,d`, `Var φ_d` and the delivery probability
    /// `s̄_d` of its events (which then continues the chain beyond).
    pub(crate) fn push_delivered(&mut self, p_event: f64, variance: f64, delivery: f64) {
        self.delivery = delivery;
        self.push(p_event, variance);
    }

    /// Add delay `d` with `p_γ,d` and `Var φ_d`.
    pub fn push(&mut self, p_event: f64, variance: f64) {
        let r = 1.0 - p_event * self.delivery;
        self.last_rate = p_event * self.delivery;
        self.u *= r;
        self.sum_u += self.u;
        self.pushed += 1;
        self.sum_uv += self.u * variance;
        push_hist(&mut self.p, p_event);
        push_hist(&mut self.v, variance);
        // Σ_{k≥1} r^k = (1 − ε)/ε from the rate ε = p s itself (r rounds to
        // 1 for ε < 1e-16).
        let rate = self.last_rate;
        let tail_u =
            if rate > 0.0 { self.u * crate::engine::markov::geometric_tail(rate) } else { f64::INFINITY };
        let total = self.sum_u + tail_u;
        self.tail_share = if tail_u.is_finite() { tail_u / total } else { 1.0 };
        push_hist(&mut self.pi0, 1.0 / total);
        // The variance terms continue with the same ratio as the idle chain
        // (the stored π(I,·) tail); the limit's uncertainty counts.
        let (limit, _) = self.limit();
        let rate_error =
            if limit.error.is_finite() { (limit.value * self.delivery - self.last_rate).abs() } else { 0.0 };
        self.tail = variance_tail(&self.v, rate, rate_error);
        self.diverging =
            if matches!(self.tail, VarianceTail::Diverges { .. }) { self.diverging + 1 } else { 0 };
        let (ev, model_error) = match self.tail {
            VarianceTail::Converges { tail, error, .. } => {
                ((self.sum_uv + self.u * tail) / total, self.u * error / total)
            }
            _ => (f64::INFINITY, f64::INFINITY),
        };
        self.ev_model_error = model_error;
        push_hist(&mut self.ev, ev);
    }

    /// Delays pushed so far (`D`).
    pub fn delays(&self) -> usize {
        self.pushed
    }

    /// The estimate at the current horizon.
    pub fn estimate(&self) -> HorizonEstimate {
        let delays = self.pushed;
        let pi0 = self.pi0.last().copied().unwrap_or(1.0);
        // Rounding: the sums grow like √D, and the geometric tail divides by
        // its rate p_γ,D s (small rates magnify rounding).
        let conditioning = (delays.max(1) as f64).sqrt() + 1.0 / self.last_rate.max(f64::EPSILON);
        let floor = tol::ROUNDING_FLOOR * pi0.abs() * conditioning;
        let reliability = HorizonValue { value: pi0, error: settle_error(&self.pi0, floor) };
        let ev = self.ev.last().copied().unwrap_or(f64::INFINITY);
        let expected_variance = ev.is_finite().then(|| HorizonValue {
            value: ev,
            error: settle_error(&self.ev, tol::ROUNDING_FLOOR * ev * conditioning).max(self.ev_model_error),
        });
        let (p_event_limit, limit_source) = self.limit();
        HorizonEstimate {
            delays,
            reliability,
            expected_variance,
            variance_tail: self.tail,
            p_event_limit,
            limit_source,
        }
    }

    fn limit(&self) -> (HorizonValue, LimitSource) {
        if let Some(p) = self.policy_limit {
            return (HorizonValue { value: p, error: tol::ROUNDING_FLOOR * p }, LimitSource::Policy);
        }
        let n = self.p.len();
        let last = self.p.last().copied().unwrap_or(0.0);
        let floor = tol::ROUNDING_FLOOR * last.max(f64::MIN_POSITIVE);
        if n < 3 {
            return (HorizonValue { value: last, error: f64::INFINITY }, LimitSource::LastValue);
        }
        let (p0, p1, p2) = (self.p[n - 3], self.p[n - 2], self.p[n - 1]);
        let (d1, d2) = (p1 - p0, p2 - p1);
        if d2.abs() <= floor && d1.abs() <= floor {
            return (HorizonValue { value: p2, error: floor + d2.abs() }, LimitSource::Settled);
        }
        let ratio = if d1 != 0.0 { d2 / d1 } else { f64::INFINITY };
        if ratio.abs() < 0.99 {
            let lim = (p2 + d2 * ratio / (1.0 - ratio)).clamp(0.0, 1.0);
            // Uncertainty: the size of the extrapolation itself (Aitken's
            // error is of higher order when the ratio settles).
            let err = (lim - p2).abs() + floor;
            return (HorizonValue { value: lim, error: err }, LimitSource::Extrapolated);
        }
        let spread = crate::reduce::max_nan(self.p.iter().map(|p| (p - p2).abs()));
        (HorizonValue { value: p2, error: spread + floor }, LimitSource::LastValue)
    }

    /// Whether more than half the idle chain lies beyond the horizon while
    /// `p_γ,d` is still rising steeply (at least doubling in the last step,
    /// and not settled: its limit is only the last value), as before a far
    /// threshold's first events: the geometric continuation at `p_γ,D` is
    /// then no model of the tail. (A stable plant whose `p_γ,d` sits at the
    /// rounding level, 1e-16, with a settled variance is not held back.)
    pub fn transient(&self) -> bool {
        let rising = match self.p.as_slice() {
            [.., a, b] => *b >= 2.0 * *a,
            _ => false,
        };
        rising && self.tail_share > 0.5 && matches!(self.limit().1, LimitSource::LastValue)
    }

    /// Whether the horizon's effect on `π(I,0)` (absolute) and on the
    /// expected variance (relative) is below `tol`. A diverging expected
    /// variance (classified diverging for `DIVERGING_STEPS` steps in a
    /// row) does not hold the horizon back; an undecided one does.
    pub fn settled(&self, tol: f64) -> bool {
        let e = self.estimate();
        let rel_ok = e.reliability.error <= tol;
        let ev_ok = match e.expected_variance {
            Some(v) => v.error <= tol * v.value.abs(),
            None => self.diverging >= DIVERGING_STEPS,
        };
        rel_ok && ev_ok
    }
}
