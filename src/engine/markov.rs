//! Idle-state probabilities of the Markov chain.

/// `π(I, d)`, `d = 0..=D`, normalised over all `d ≥ 0` with a geometric tail.
///
/// The chain is carried by its rates `ε_d = p_γ,d s` (the complement of the
/// ratio `1 − ε_d`), never by the ratio alone: for `ε` below `1e-16` the
/// ratio rounds to 1 while `ε` itself, and every quantity made from it
/// (`π(I,0) ≈ ε`, the tail `(1 − ε)/ε`), keeps its relative accuracy down
/// to the smallest normal numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct IdleDistribution {
    /// `π(I, d)`, `d = 0..=D`.
    pub pi_idle: Vec<f64>,
    /// `Σ_{d > D} π(I, d)`, from the geometric continuation with ratio
    /// `1 − p_γ,D s` (exact if `p_γ,d = p_γ,D` beyond `D`, an upper bound if
    /// `p_γ,d` does not decrease beyond `D`).
    pub tail_mass: f64,
    /// The ratio of the continuation, `1 − tail_rate` (rounded: it is 1 for
    /// rates below `1e-16`; use `tail_rate`).
    pub tail_ratio: f64,
    /// The continuation's rate `p_γ,D s` (exact complement of the ratio).
    pub tail_rate: f64,
}

impl IdleDistribution {
    /// Whether the chain has a steady state (events still fire at `D`).
    pub fn returns(&self) -> bool {
        self.tail_rate > 0.0 && self.pi_idle.first().is_some_and(|p| p.is_finite() && *p > 0.0)
    }
}

/// `Σ_{k≥1} (1 − ε)^k = (1 − ε)/ε` from the rate `ε` itself (the ratio
/// `1 − ε` rounds to 1 below 1e-16; `ε` does not). `ε > 0`.
pub(crate) fn geometric_tail(rate: f64) -> f64 {
    (1.0 - rate) / rate
}

/// `π(I, d) = (1 − p_γ,d s) π(I, d−1)` with `Σ_d π(I, d) = 1`.
/// `p_event[d−1] = p_γ,d`, `d = 1..=D`; needs `D ≥ 1` and `s·p_γ,D > 0`
/// for the tail to be finite (otherwise the tail is infinite and the
/// returned masses are all zero but the tail, `1`).
pub fn idle_distribution(p_event: &[f64], delivery: f64) -> IdleDistribution {
    idle_chain(p_event, |_| delivery)
}

/// As [`idle_distribution`], with the events at delay `d` delivered with
/// probability `deliveries[d − 1]` (the class-resolved evolution's `s̄_d`;
/// the last continues the chain beyond `D`).
pub(crate) fn idle_distribution_by_delay(p_event: &[f64], deliveries: &[f64]) -> IdleDistribution {
    idle_chain(p_event, |i| deliveries.get(i).or(deliveries.last()).copied().unwrap_or(1.0))
}

/// The chain with delivery `delivery(d − 1)` at delay `d`.
fn idle_chain(p_event: &[f64], delivery: impl Fn(usize) -> f64) -> IdleDistribution {
    let mut u = Vec::with_capacity(p_event.len() + 1);
    u.push(1.0);
    for (i, &p) in p_event.iter().enumerate() {
        let last = *u.last().unwrap_or(&1.0);
        u.push(last * (1.0 - p * delivery(i)));
    }
    let rate = p_event.last().copied().unwrap_or(0.0) * delivery(p_event.len().saturating_sub(1));
    let ratio = 1.0 - rate;
    if rate.is_nan() || rate <= 0.0 {
        return IdleDistribution {
            pi_idle: vec![0.0; u.len()],
            tail_mass: 1.0,
            tail_ratio: ratio,
            tail_rate: rate,
        };
    }
    let last = *u.last().unwrap_or(&1.0);
    // Σ_{k≥1} (1 − ε)^k = (1 − ε)/ε, from ε itself.
    let tail = last * geometric_tail(rate);
    let total: f64 = u.iter().sum::<f64>() + tail;
    IdleDistribution {
        pi_idle: u.iter().map(|v| v / total).collect(),
        tail_mass: tail / total,
        tail_ratio: ratio,
        tail_rate: rate,
    }
}

/// The event rate `τ = Σ_{d≥1} p_γ,d π(I,d−1)` of a chain (the tail beyond
/// `D` at `p_γ,D`).
pub fn event_rate(idle: &IdleDistribution, p_event: &[f64]) -> f64 {
    let within: f64 = p_event.iter().zip(&idle.pi_idle).map(|(p, pi)| p * pi).sum();
    let beyond = idle.pi_idle.get(p_event.len()).copied().unwrap_or(0.0) + idle.tail_mass;
    within + p_event.last().copied().unwrap_or(0.0) * beyond
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_policy_closed_form() {
        // Constant p: π(I,d) = p s (1 − p s)^d exactly, for every D.
        let (p, s) = (0.8, 0.88);
        let dist = idle_distribution(&[p; 7], s);
        for (d, v) in dist.pi_idle.iter().enumerate() {
            let exact = p * s * (1.0 - p * s).powi(d as i32);
            assert!((v - exact).abs() < 1e-15, "d = {d}");
        }
        let sum: f64 = dist.pi_idle.iter().sum::<f64>() + dist.tail_mass;
        assert!((sum - 1.0).abs() < 1e-15);
    }

    #[test]
    fn tiny_rates_keep_their_relative_accuracy() {
        // Constant p: π(I,0) = p s exactly, whatever the size of p s.
        for p in [1e-10, 1e-17, 1e-18, 1e-30, 1e-300] {
            let s = 0.9;
            let dist = idle_distribution(&[p; 4], s);
            assert!(dist.returns());
            let rel = (dist.pi_idle[0] - p * s).abs() / (p * s);
            assert!(rel < 1e-14, "p = {p:e}: pi(I,0) = {:e}, rel {rel:e}", dist.pi_idle[0]);
        }
        assert!(!idle_distribution(&[0.5, 0.0], 0.9).returns());
    }
}
