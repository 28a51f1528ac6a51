//! The exact intra-period model (given independent events across nodes).
//!
//! The tagged node `j` has an event. The number `K` of other nodes with an
//! event is Poisson-binomial in `τ_i, i ≠ j`. In attempt `r` every pending
//! node transmits with probability `pα,r`; an attempt succeeds only when
//! exactly one node transmits, and that node leaves the pending set. A
//! dynamic program over the number of other pending nodes, while the tagged
//! node is pending, gives `s_j` exactly.

use super::NetworkState;

/// Distribution of the number of successes of independent Bernoulli(`p_i`).
pub fn poisson_binomial(p: &[f64]) -> Vec<f64> {
    let mut dist = vec![0.0; p.len() + 1];
    dist[0] = 1.0;
    for (n, &pi) in p.iter().enumerate() {
        for k in (0..=n + 1).rev() {
            let stay = dist[k] * (1.0 - pi);
            let up = if k > 0 { dist[k - 1] * pi } else { 0.0 };
            dist[k] = stay + up;
        }
    }
    dist
}

/// The model's state for event probabilities `tau`.
pub fn state(persistence: &[f64], tau: &[f64]) -> NetworkState {
    let m = tau.len();
    let r_max = persistence.len();
    let mut delivery = vec![0.0; m];
    let mut busy_per_attempt = vec![0.0; m * r_max];
    for j in 0..m {
        let others: Vec<f64> = tau.iter().enumerate().filter(|(i, _)| *i != j).map(|(_, &t)| t).collect();
        // dist[k] = P(tagged still pending, k others pending) before attempt r.
        let mut dist = poisson_binomial(&others);
        let mut s = 0.0;
        for (r, &pa) in persistence.iter().enumerate() {
            let mut next = vec![0.0; dist.len()];
            let (mut tried, mut won) = (0.0, 0.0);
            for (k, &w) in dist.iter().enumerate() {
                if w == 0.0 {
                    continue;
                }
                let idle_k = (1.0 - pa).powi(k as i32);
                let tagged_wins = pa * idle_k;
                let other_wins =
                    if k > 0 { (1.0 - pa) * k as f64 * pa * (1.0 - pa).powi(k as i32 - 1) } else { 0.0 };
                tried += w * pa;
                won += w * tagged_wins;
                s += w * tagged_wins;
                if k > 0 {
                    next[k - 1] += w * other_wins;
                }
                next[k] += w * (1.0 - tagged_wins - other_wins);
            }
            busy_per_attempt[j * r_max + r] = if tried > 0.0 { 1.0 - won / tried } else { 0.0 };
            dist = next;
        }
        delivery[j] = s;
    }
    let busy = delivery.iter().map(|s| 1.0 - s / persistence[0]).collect();
    NetworkState { delivery, busy_per_attempt, busy }
}
