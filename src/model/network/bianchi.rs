//! Bianchi's decoupled model with per-attempt busy probabilities.
//!
//! Node `i` transmits in attempt `r` with
//! `t_{i,r} = τ_i pα,r Π_{u<r} (1 − pα,u q_{i,u})`; the channel is free for
//! `j` in attempt `r` with `q_{j,r} = Π_{i≠j} (1 − t_{i,r})`; the delivery
//! probability is `s_j = 1 − Π_r (1 − pα,r q_{j,r})`. Given `τ` this is an
//! explicit recursion over the attempts.

use super::NetworkState;

/// The model's state for event probabilities `tau`.
pub fn state(persistence: &[f64], tau: &[f64]) -> NetworkState {
    let m = tau.len();
    let r_max = persistence.len();
    // Π_{u<r} (1 − pα,u q_{i,u}) for each node, updated attempt by attempt.
    let mut still = vec![1.0; m];
    let mut q = vec![0.0; m * r_max];
    let mut t = vec![0.0; m];
    for (r, &pa) in persistence.iter().enumerate() {
        for ((ti, &taui), &st) in t.iter_mut().zip(tau).zip(&still) {
            *ti = taui * pa * st;
        }
        for j in 0..m {
            let free: f64 = t.iter().enumerate().filter(|(i, _)| *i != j).map(|(_, ti)| 1.0 - ti).product();
            q[j * r_max + r] = free;
        }
        for (i, st) in still.iter_mut().enumerate() {
            *st *= 1.0 - pa * q[i * r_max + r];
        }
    }
    let delivery: Vec<f64> = still.iter().map(|f| 1.0 - f).collect();
    let busy_per_attempt = q.iter().map(|v| 1.0 - v).collect();
    let busy = delivery.iter().map(|s| 1.0 - s / persistence[0]).collect();
    NetworkState { delivery, busy_per_attempt, busy }
}

/// The model's state for groups of identical nodes, `(τ_k, n_k)`, one
/// entry per group: `O(T² R)` for `T` groups, whatever the number of nodes
/// (a node of group `j` sees `n_k` others of group `k ≠ j` and `n_j − 1` of
/// its own).
pub fn state_types(persistence: &[f64], types: &[(f64, usize)]) -> NetworkState {
    let t_count = types.len();
    let r_max = persistence.len();
    let mut still = vec![1.0; t_count];
    let mut q = vec![0.0; t_count * r_max];
    let mut t = vec![0.0; t_count];
    for (r, &pa) in persistence.iter().enumerate() {
        for ((ti, &(taui, _)), &st) in t.iter_mut().zip(types).zip(&still) {
            *ti = taui * pa * st;
        }
        for j in 0..t_count {
            let mut free = 1.0;
            for (k, (&tk, &(_, n))) in t.iter().zip(types).enumerate() {
                let others = if k == j { n.saturating_sub(1) } else { n };
                free *= pow_one_minus(tk, others);
            }
            q[j * r_max + r] = free;
        }
        for (i, st) in still.iter_mut().enumerate() {
            *st *= 1.0 - pa * q[i * r_max + r];
        }
    }
    let delivery: Vec<f64> = still.iter().map(|f| 1.0 - f).collect();
    let busy_per_attempt = q.iter().map(|v| 1.0 - v).collect();
    let busy = delivery.iter().map(|s| 1.0 - s / persistence[0]).collect();
    NetworkState { delivery, busy_per_attempt, busy }
}

/// `(1 − t)^n` for a node count, as `exp(n · ln(1 − t))` with `ln_1p`:
/// rounding `1 − t` first would put a relative error `n·ε` on the result.
pub(crate) fn pow_one_minus(t: f64, n: usize) -> f64 {
    if n == 0 {
        1.0
    } else if t >= 1.0 {
        0.0
    } else {
        (n as f64 * (-t).ln_1p()).exp()
    }
}
