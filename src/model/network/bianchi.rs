//! Bianchi's decoupled model with per-attempt busy probabilities.
//!
//! Node `i` transmits in attempt `r` with
//! `t_{i,r} = τ_i pα,r Π_{u<r} (1 − pα,u q_{i,u})`; the channel is free for
//! `j` in attempt `r` with `q_{j,r} = Π_{i≠j} (1 − t_{i,r})`; the delivery
//! probability is `s_j = 1 − Π_r (1 − pα,r q_{j,r})`. Given `τ` this is an
//! explicit recursion over the attempts.

use super::state::NetworkState;

/// The model's state for event probabilities `tau`.
pub fn state(persistence: &[f64], tau: &[f64]) -> NetworkState {
    attempt_recursion(persistence, tau, |t, j| {
        t.iter().enumerate().filter(|(i, _)| *i != j).map(|(_, ti)| 1.0 - ti).product()
    })
}

/// The model's state for groups of identical nodes, `(τ_k, n_k)`, one
/// entry per group: `O(T² R)` for `T` groups, whatever the number of nodes
/// (a node of group `j` sees `n_k` others of group `k ≠ j` and `n_j − 1` of
/// its own).
pub fn state_types(persistence: &[f64], types: &[(f64, usize)]) -> NetworkState {
    let tau: Vec<f64> = types.iter().map(|&(tau, _)| tau).collect();
    attempt_recursion(persistence, &tau, |t, j| {
        let mut free = 1.0;
        for (k, (&tk, &(_, n))) in t.iter().zip(types).enumerate() {
            let others = if k == j { n.saturating_sub(1) } else { n };
            free *= pow_one_minus(tk, others);
        }
        free
    })
}

/// The recursion over the attempts for senders (nodes or groups) with
/// event probabilities `tau`: `free(t, j)` is `q_{j,r}`, the probability
/// that the channel is free for `j` given the attempt's transmission
/// probabilities `t`.
fn attempt_recursion(persistence: &[f64], tau: &[f64], free: impl Fn(&[f64], usize) -> f64) -> NetworkState {
    let m = tau.len();
    let r_max = persistence.len();
    // Π_{u<r} (1 − pα,u q_{i,u}) for each sender, updated attempt by attempt.
    let mut still = vec![1.0; m];
    let mut q = vec![0.0; m * r_max];
    let mut t = vec![0.0; m];
    for (r, &pa) in persistence.iter().enumerate() {
        for ((ti, &taui), &st) in t.iter_mut().zip(tau).zip(&still) {
            *ti = taui * pa * st;
        }
        for j in 0..m {
            q[j * r_max + r] = free(&t, j);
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
