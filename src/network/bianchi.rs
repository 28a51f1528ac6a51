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
