//! One period of contention among a fixed number of pending loops, exactly
//! (common persistence `pα,r` per attempt, so the protocol is symmetric in
//! the loops: an attempt with `c` pending succeeds with `c pα (1 − pα)^{c−1}`,
//! its winner is uniform among them and leaves).

/// Per number `c` of *other* pending loops, the period's outcome
/// distributions over the number `S` of others delivered:
/// `alone[c][S]` when the tagged loop does not contend, `won[c][S]` and
/// `lost[c][S]` jointly with the tagged loop's delivery when it does.
#[derive(Debug, Clone, PartialEq)]
pub struct ContentionTables {
    alone: Vec<Vec<f64>>,
    won: Vec<Vec<f64>>,
    lost: Vec<Vec<f64>>,
    delivery: Vec<f64>,
}

/// `c pα (1 − pα)^{c−1}`: an attempt among `c` pending succeeds.
pub(crate) fn attempt_success(c: usize, pa: f64) -> f64 {
    if c == 0 {
        0.0
    } else {
        c as f64 * pa * (1.0 - pa).powi(c as i32 - 1)
    }
}

/// `P(S = j)`, `j = 0..=c`, for `c` pending loops contending through the
/// attempts `persistence` (no tagged loop): the dynamic program over the
/// number still pending. The simulator's contention tables
/// (`simulate::engine::AttemptTables`) are built on it; their test checks
/// it against the exact intra-period model.
pub(crate) fn delivered_count(c: usize, persistence: &[f64]) -> Vec<f64> {
    let mut pending = vec![0.0; c + 1];
    pending[c] = 1.0;
    for &pa in persistence {
        let mut next = vec![0.0; c + 1];
        for (n, &w) in pending.iter().enumerate() {
            if w == 0.0 {
                continue;
            }
            let win = attempt_success(n, pa);
            next[n] += w * (1.0 - win);
            if n > 0 {
                next[n - 1] += w * win;
            }
        }
        pending = next;
    }
    (0..=c).map(|j| pending[c - j]).collect()
}

impl ContentionTables {
    /// Tables for `0..=others` other pending loops.
    pub fn new(others: usize, persistence: &[f64]) -> Self {
        let mut alone = Vec::with_capacity(others + 1);
        let mut won = Vec::with_capacity(others + 1);
        let mut lost = Vec::with_capacity(others + 1);
        // At most one delivery per attempt: entries beyond R are zero.
        let cut = |mut v: Vec<f64>| {
            v.truncate(persistence.len() + 1);
            v
        };
        for c in 0..=others {
            alone.push(cut(delivered_count(c, persistence)));
            let (w, l) = with_tagged(c, persistence);
            won.push(cut(w));
            lost.push(cut(l));
        }
        let delivery = won.iter().map(|w| w.iter().sum()).collect();
        Self { alone, won, lost, delivery }
    }

    /// Largest number of other pending loops covered.
    pub fn others(&self) -> usize {
        self.alone.len() - 1
    }

    /// `P(S = j)` with `c` others pending and the tagged loop silent
    /// (`j ≤ R`: at most one delivery per attempt).
    pub fn alone(&self, c: usize) -> &[f64] {
        &self.alone[c]
    }

    /// `P(tagged delivered, S = j)` with the tagged loop and `c` others pending.
    pub(crate) fn won(&self, c: usize) -> &[f64] {
        &self.won[c]
    }

    /// `P(tagged not delivered, S = j)` with the tagged loop and `c` others pending.
    pub fn lost(&self, c: usize) -> &[f64] {
        &self.lost[c]
    }

    /// `σ(c)`: the tagged loop's delivery probability with `c` others pending.
    pub fn delivery(&self, c: usize) -> f64 {
        self.delivery[c]
    }
}

/// The tagged loop and `c` others pending: `(P(won, S = j), P(lost, S = j))`.
/// State: whether the tagged loop is still pending, and how many others are.
fn with_tagged(c: usize, persistence: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut pending = vec![0.0; c + 1]; // tagged still pending, n others pending
    pending[c] = 1.0;
    let mut done = vec![0.0; c + 1]; // tagged delivered, n others pending
    for &pa in persistence {
        let mut next_pending = vec![0.0; c + 1];
        let mut next_done = vec![0.0; c + 1];
        for n in 0..=c {
            let d = done[n];
            if d != 0.0 {
                let win = attempt_success(n, pa);
                next_done[n] += d * (1.0 - win);
                if n > 0 {
                    next_done[n - 1] += d * win;
                }
            }
            let w = pending[n];
            if w != 0.0 {
                let quiet = (1.0 - pa).powi(n as i32);
                let tagged = pa * quiet;
                let other = n as f64 * pa * quiet;
                next_pending[n] += w * (1.0 - tagged - other);
                if n > 0 {
                    next_pending[n - 1] += w * other;
                }
                next_done[n] += w * tagged;
            }
        }
        pending = next_pending;
        done = next_done;
    }
    let flip = |v: &[f64]| (0..=c).map(|j| v[c - j]).collect();
    (flip(&done), flip(&pending))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::network::exact;

    #[test]
    fn tagged_delivery_matches_the_exact_model_with_everyone_pending() {
        let pa = [0.4, 0.55, 0.3];
        let t = ContentionTables::new(6, &pa);
        for c in 0..=6 {
            let s = exact::state(&pa, &vec![1.0; c + 1]).delivery[0];
            assert!((t.delivery(c) - s).abs() < 1e-15, "c = {c}: {} vs {s}", t.delivery(c));
            let total: f64 = t.won(c).iter().chain(t.lost(c)).sum();
            assert!((total - 1.0).abs() < 1e-14);
            assert!((t.alone(c).iter().sum::<f64>() - 1.0).abs() < 1e-14);
        }
    }

    #[test]
    fn symmetry_of_the_winners() {
        // With the tagged loop among c + 1 pending, E[deliveries] / (c + 1) is
        // each loop's delivery: the tagged loop's σ(c).
        let pa = [0.35; 5];
        let t = ContentionTables::new(5, &pa);
        for c in 1..=5 {
            let all = delivered_count(c + 1, &pa);
            let e: f64 = all.iter().enumerate().map(|(j, p)| j as f64 * p).sum();
            assert!((e / (c + 1) as f64 - t.delivery(c)).abs() < 1e-14);
        }
    }
}
