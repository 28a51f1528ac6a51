//! Idle-state probabilities of the Markov chain.

/// `π(I, d)`, `d = 0..=D`, normalised over all `d ≥ 0` with a geometric tail.
#[derive(Debug, Clone, PartialEq)]
pub struct IdleDistribution {
    /// `π(I, d)`, `d = 0..=D`.
    pub pi_idle: Vec<f64>,
    /// `Σ_{d > D} π(I, d)`, from the geometric continuation with ratio
    /// `1 − p_γ,D s` (exact if `p_γ,d = p_γ,D` beyond `D`, an upper bound if
    /// `p_γ,d` does not decrease beyond `D`).
    pub tail_mass: f64,
    /// The ratio of the continuation.
    pub tail_ratio: f64,
}

/// `π(I, d) = (1 − p_γ,d s) π(I, d−1)` with `Σ_d π(I, d) = 1`.
/// `p_event[d−1] = p_γ,d`, `d = 1..=D`; needs `D ≥ 1` and `s·p_γ,D > 0`
/// for the tail to be finite (otherwise the tail is infinite and the
/// returned masses are all zero but the tail, `1`).
pub fn idle_distribution(p_event: &[f64], delivery: f64) -> IdleDistribution {
    let mut u = Vec::with_capacity(p_event.len() + 1);
    u.push(1.0);
    for &p in p_event {
        let last = *u.last().unwrap_or(&1.0);
        u.push(last * (1.0 - p * delivery));
    }
    let ratio = 1.0 - p_event.last().copied().unwrap_or(0.0) * delivery;
    if ratio >= 1.0 {
        return IdleDistribution { pi_idle: vec![0.0; u.len()], tail_mass: 1.0, tail_ratio: ratio };
    }
    let last = *u.last().unwrap_or(&1.0);
    let tail = last * ratio / (1.0 - ratio);
    let total: f64 = u.iter().sum::<f64>() + tail;
    IdleDistribution {
        pi_idle: u.iter().map(|v| v / total).collect(),
        tail_mass: tail / total,
        tail_ratio: ratio,
    }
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
}
