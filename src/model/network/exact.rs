//! The exact intra-period model (given independent events across nodes).
//!
//! The tagged node `j` has an event. The number `K` of other nodes with an
//! event is Poisson-binomial in `τ_i, i ≠ j`. In attempt `r` every pending
//! node transmits with probability `pα,r`; an attempt succeeds only when
//! exactly one node transmits, and that node leaves the pending set. A
//! dynamic program over the number of other pending nodes, while the tagged
//! node is pending, gives `s_j` exactly.

use super::state::NetworkState;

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

/// `Binomial(n, p)` as `(offset, pmf)`: the probabilities of `offset..`,
/// walked out from the mode by the ratio recurrence and cut where they fall
/// below `1e-40` of the mode (the mass left out is below `1e-35`), then
/// normalised.
pub fn binomial(n: usize, p: f64) -> (usize, Vec<f64>) {
    if n == 0 || p <= 0.0 {
        return (0, vec![1.0]);
    }
    if p >= 1.0 {
        return (n, vec![1.0]);
    }
    let mode = (((n + 1) as f64 * p).floor() as usize).min(n);
    let odds = p / (1.0 - p);
    let cut = crate::tolerances::BINOMIAL_CUT;
    let mut up = vec![1.0];
    let mut v = 1.0;
    let mut k = mode;
    while k < n {
        v *= (n - k) as f64 / (k + 1) as f64 * odds;
        if v < cut {
            break;
        }
        up.push(v);
        k += 1;
    }
    let mut down = Vec::new();
    let (mut v, mut k) = (1.0, mode);
    while k > 0 {
        v *= k as f64 / (n - k + 1) as f64 / odds;
        if v < cut {
            break;
        }
        down.push(v);
        k -= 1;
    }
    let offset = mode - down.len();
    let mut pmf: Vec<f64> = down.into_iter().rev().chain(up).collect();
    let total: f64 = pmf.iter().sum();
    pmf.iter_mut().for_each(|x| *x /= total);
    (offset, pmf)
}

fn convolve(a: &(usize, Vec<f64>), b: &(usize, Vec<f64>)) -> (usize, Vec<f64>) {
    let mut out = vec![0.0; a.1.len() + b.1.len() - 1];
    for (i, &x) in a.1.iter().enumerate() {
        if x == 0.0 {
            continue;
        }
        for (j, &y) in b.1.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    (a.0 + b.0, out)
}

/// The model's state for groups of identical nodes, `(τ_k, n_k)`, one entry
/// per group. The other nodes' events are a sum of binomials (trimmed to
/// where they have mass), so the cost grows with `√M`, not `M²`.
pub fn state_types(persistence: &[f64], types: &[(f64, usize)]) -> NetworkState {
    let t_count = types.len();
    let r_max = persistence.len();
    let mut delivery = vec![0.0; t_count];
    let mut busy_per_attempt = vec![0.0; t_count * r_max];
    for j in 0..t_count {
        let mut others = (0usize, vec![1.0]);
        for (k, &(tau, n)) in types.iter().enumerate() {
            let n = if k == j { n.saturating_sub(1) } else { n };
            others = convolve(&others, &binomial(n, tau));
        }
        // dist[i] = P(tagged pending, start + i others pending) before attempt r;
        // a success of another node moves mass from k to k − 1.
        let (mut start, mut dist) = others;
        let mut s = 0.0;
        for (r, &pa) in persistence.iter().enumerate() {
            let new_start = start.saturating_sub(1);
            let mut next = vec![0.0; dist.len() + (start - new_start)];
            let (mut tried, mut won) = (0.0, 0.0);
            for (i, &w) in dist.iter().enumerate() {
                if w == 0.0 {
                    continue;
                }
                let k = start + i;
                let tagged_wins = pa * super::bianchi::pow_one_minus(pa, k);
                let other_wins = if k > 0 {
                    (1.0 - pa) * k as f64 * pa * super::bianchi::pow_one_minus(pa, k - 1)
                } else {
                    0.0
                };
                tried += w * pa;
                won += w * tagged_wins;
                s += w * tagged_wins;
                if k > 0 {
                    next[k - 1 - new_start] += w * other_wins;
                }
                next[k - new_start] += w * (1.0 - tagged_wins - other_wins);
            }
            busy_per_attempt[j * r_max + r] = if tried > 0.0 { 1.0 - won / tried } else { 0.0 };
            start = new_start;
            dist = next;
        }
        delivery[j] = s;
    }
    let busy = delivery.iter().map(|s| 1.0 - s / persistence[0]).collect();
    NetworkState { delivery, busy_per_attempt, busy }
}
