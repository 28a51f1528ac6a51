//! The network's view of a loop: a finite Markov chain on the states that
//! decide when the loop contends. A *fresh* state `F_j` (no failed attempt
//! pending: the next check is at delay `j`, `F_1` right after a delivery)
//! or a *run* state `R_k` (`k` consecutive periods with an event and no
//! delivery). In each state the loop has an event with probability `r`;
//! then a delivery sends it to `F_1`, a failed attempt to the next run
//! state, and no event to a fresh state. The loop side (the class-resolved
//! density evolution) supplies the numbers: the stationary class masses
//! `m_{d,k}` and event probabilities `p_{d+1,k}`.

use crate::error::EtdeError;

/// A loop as the network sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopView {
    r: Vec<f64>,
    run_len: Vec<usize>,
    fail: Vec<usize>,
    quiet: Vec<Vec<(usize, f64)>>,
    stationary: Vec<f64>,
    fresh: usize,
}

impl LoopView {
    /// From the class table of a loop's evolution: `mass[d][k]`, the
    /// (unnormalised) stationary probability of delay `d` after the
    /// period with `k` consecutive failed attempts (`k ≤ d`, the last
    /// class pooling the longer runs), and `p_next[d][k]`, that class's
    /// event probability at the check of delay `d + 1`. Rows `d` with no
    /// `p_next` are left out. Fresh states pool delays from
    /// `fresh_cap − 1` on, run states run lengths from `run_cap` on.
    pub(crate) fn from_classes(
        mass: &[Vec<f64>],
        p_next: &[Vec<f64>],
        fresh_cap: usize,
        run_cap: usize,
    ) -> Result<Self, EtdeError> {
        let rows = mass.len().min(p_next.len());
        if rows == 0 || fresh_cap == 0 || run_cap == 0 {
            return Err(EtdeError::Numerics(
                "a loop view needs at least one class and one state of each kind".into(),
            ));
        }
        let longest = (0..rows).map(|d| mass[d].len().min(p_next[d].len())).max().unwrap_or(1);
        let runs = run_cap.min(longest.saturating_sub(1)).max(1);
        let n = fresh_cap + runs;
        let fresh_of = |d: usize| (d + 1).min(fresh_cap) - 1; // class (d, 0) → F_{d+1}
        let run_of = |k: usize| fresh_cap + k.min(runs) - 1;
        let mut w = vec![0.0; n];
        let mut ev = vec![0.0; n];
        let mut quiet = vec![vec![0.0; fresh_cap]; n];
        for d in 0..rows {
            for (k, (&m, &p)) in mass[d].iter().zip(&p_next[d]).enumerate() {
                if !(m.is_finite() && p.is_finite()) || m <= 0.0 {
                    continue;
                }
                let x = if k == 0 { fresh_of(d) } else { run_of(k) };
                w[x] += m;
                ev[x] += m * p;
                quiet[x][fresh_of(d + 1)] += m * (1.0 - p);
            }
        }
        let r: Vec<f64> =
            (0..n).map(|x| if w[x] > 0.0 { (ev[x] / w[x]).clamp(0.0, 1.0) } else { 1.0 }).collect();
        let quiet = quiet
            .into_iter()
            .enumerate()
            .map(|(x, q)| {
                let tot: f64 = q.iter().sum();
                if tot > 0.0 {
                    q.iter().enumerate().filter(|(_, &v)| v > 0.0).map(|(j, &v)| (j, v / tot)).collect()
                } else if x < fresh_cap {
                    vec![((x + 1).min(fresh_cap - 1), 1.0)]
                } else {
                    vec![(fresh_cap - 1, 1.0)]
                }
            })
            .collect();
        let run_len = (0..n).map(|x| if x < fresh_cap { 0 } else { x - fresh_cap + 1 }).collect();
        let fail =
            (0..n).map(|x| if x < fresh_cap { run_of(1) } else { run_of(x - fresh_cap + 2) }).collect();
        let total: f64 = w.iter().sum();
        if !(total.is_finite() && total > 0.0) {
            return Err(EtdeError::Numerics("a loop view's class masses are not positive".into()));
        }
        let stationary = w.iter().map(|v| v / total).collect();
        Ok(Self { r, run_len, fail, quiet, stationary, fresh: 0 })
    }

    /// Number of states.
    pub fn len(&self) -> usize {
        self.r.len()
    }

    /// Whether the view has no state (never: constructors refuse it).
    pub fn is_empty(&self) -> bool {
        self.r.is_empty()
    }

    /// Event probability in state `x`.
    pub fn event(&self, x: usize) -> f64 {
        self.r[x]
    }

    /// Run length of state `x` (0: fresh).
    pub(crate) fn run_length(&self, x: usize) -> usize {
        self.run_len[x]
    }

    /// Whether `x` is a run state.
    pub(crate) fn in_run(&self, x: usize) -> bool {
        self.run_len[x] > 0
    }

    /// The state after a delivery (`F_1`).
    pub fn delivered(&self) -> usize {
        self.fresh
    }

    /// The state after a failed attempt from `x`.
    pub fn failed(&self, x: usize) -> usize {
        self.fail[x]
    }

    /// The states after a period without an event from `x`, with their
    /// probabilities.
    pub fn quiet(&self, x: usize) -> &[(usize, f64)] {
        &self.quiet[x]
    }

    /// The loop side's stationary distribution over the states.
    pub fn stationary(&self) -> &[f64] {
        &self.stationary
    }

    /// The longest run length with a state of its own (the last pools the
    /// longer runs).
    pub(crate) fn run_cap(&self) -> usize {
        self.run_len.iter().copied().max().unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_pool_into_fresh_and_run_states() {
        // Delays 0..3, classes k ≤ d.
        let mass = vec![vec![1.0], vec![0.5, 0.2], vec![0.3, 0.1, 0.05], vec![0.2, 0.05, 0.02, 0.01]];
        let p = vec![vec![0.5], vec![0.4, 0.8], vec![0.3, 0.7, 0.9], vec![0.3, 0.7, 0.9, 0.95]];
        let v = LoopView::from_classes(&mass, &p, 2, 2).unwrap();
        assert_eq!(v.len(), 4);
        // F_1 = class (0, 0); F_2 pools (1, 0), (2, 0), (3, 0).
        assert!((v.event(0) - 0.5).abs() < 1e-15);
        let f2 = (0.5 * 0.4 + 0.3 * 0.3 + 0.2 * 0.3) / 1.0;
        assert!((v.event(1) - f2).abs() < 1e-15);
        // R_2 pools k = 2 and k = 3.
        let r2 = (0.05 * 0.9 + 0.02 * 0.9 + 0.01 * 0.95) / 0.08;
        assert!((v.event(3) - r2).abs() < 1e-15);
        assert_eq!((v.failed(0), v.failed(2), v.failed(3)), (2, 3, 3));
        assert_eq!(v.quiet(0), &[(1, 1.0)]);
        assert!((v.stationary().iter().sum::<f64>() - 1.0).abs() < 1e-15);
    }
}
