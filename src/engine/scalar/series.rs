//! The expected variance's tail beyond the horizon, from the terms' own
//! asymptotics.
//!
//! The expected predicted-error variance is `Σ_d π(I,d) V_d` with
//! `V_d = Var φ_d`. Beyond `D` the idle chain continues geometrically,
//! `π(I,D+k) = π(I,D) r^k` with `r = 1 − p_γ s` (exact for target policies,
//! the limit for others), and `V_d` does one of two things:
//!
//! * **it settles**, `V_{D+k} = V_∞ − (V_∞ − V_D) λ^k` with `|λ| < 1` (every
//!   plant with `|A| < 1`, and unstable plants whose delivered loops reset
//!   the error, e.g. A = 2 with s = 0.9). `λ` is the ratio of successive
//!   changes of `V_d`, `V_∞ = V_D + δ_D λ/(1 − λ)` (Aitken), and the tail is
//!   `π(I,D) [V_∞ r/(1 − r) − (V_∞ − V_D) rλ/(1 − rλ)]`;
//! * **it grows geometrically**, `V_{d+1}/V_d → g > 1`: the terms have ratio
//!   `q = r g`, the tail is `t_D q/(1 − q)` when `q < 1`, and the sum
//!   diverges when `q ≥ 1` and the growth does not slow down.
//!
//! Anything else (growth that is slowing but has not settled) is
//! [`VarianceTail::Unsettled`]: a longer horizon decides. The error of a
//! settling tail is the spread over the observed `λ`s plus `r`'s own
//! uncertainty; the horizon monitor adds the settling of the whole estimate
//! over `D`.

use crate::engine::markov::geometric_tail as geometric_rate;
use crate::tolerances as tol;

/// What the terms `π(I,d) V_d` do beyond `D`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum VarianceTail {
    /// The tail converges: `Σ_{d>D} π(I,d) V_d / π(I,D)` and its error.
    Converges {
        /// The tail per unit `π(I,D)`.
        tail: f64,
        /// Its uncertainty (absolute, same units).
        error: f64,
        /// The terms' asymptotic ratio (`r` when `V_d` settles, `r g` when it grows).
        term_ratio: f64,
    },
    /// The terms do not decay: the expected variance is infinite.
    Diverges {
        /// The terms' asymptotic ratio (`≥ 1`).
        term_ratio: f64,
    },
    /// Not decided at this horizon (the growth of `V_d` is slowing down).
    Unsettled,
}

impl VarianceTail {
    /// The terms' asymptotic ratio, when decided.
    pub(crate) fn term_ratio(&self) -> Option<f64> {
        match *self {
            VarianceTail::Converges { term_ratio, .. } | VarianceTail::Diverges { term_ratio } => {
                Some(term_ratio)
            }
            VarianceTail::Unsettled => None,
        }
    }
}

/// `Σ_{k≥1} x^k` for `|x| < 1`.
fn geometric(x: f64) -> f64 {
    x / (1.0 - x)
}

/// The settling model's tail per unit `π(I,D)`.
fn settling_tail(v_d: f64, delta: f64, lambda: f64, rate: f64) -> f64 {
    let v_inf = v_d + delta * geometric(lambda);
    v_inf * geometric_rate(rate) - (v_inf - v_d) * geometric((1.0 - rate) * lambda)
}

/// The tail beyond `D` from the latest `V_d` (`v`, oldest first, at most a
/// few) and the idle chain's rate `ε = p_γ s` (its ratio is `r = 1 − ε`;
/// the rate is passed so that rates below `1e-16` keep their accuracy)
/// with its uncertainty `rate_error`.
pub fn variance_tail(v: &[f64], rate: f64, rate_error: f64) -> VarianceTail {
    let n = v.len();
    if n == 0 || !v.iter().all(|x| x.is_finite() && *x >= 0.0) || rate.is_nan() {
        return VarianceTail::Unsettled;
    }
    if rate <= 0.0 {
        return VarianceTail::Diverges { term_ratio: 1.0 - rate };
    }
    let rate = rate.min(1.0);
    let r = 1.0 - rate;
    let v_d = v[n - 1];
    let floor = tol::ROUNDING_FLOOR * v_d * 4.0;
    // Sensitivity of the leading part V_∞ (1−ε)/ε to ε.
    let r_part = |v_inf: f64| v_inf * rate_error / (rate * rate);
    if n < 3 {
        return VarianceTail::Unsettled;
    }
    let delta: Vec<f64> = v.windows(2).map(|w| w[1] - w[0]).collect();
    let k = delta.len();
    let (d1, d0) = (delta[k - 1], delta[k - 2]);
    if d1.abs() <= floor && d0.abs() <= floor {
        let tail = v_d * geometric_rate(rate);
        let error = (d1.abs() + floor) * geometric_rate(rate) + r_part(v_d);
        return VarianceTail::Converges { tail, error, term_ratio: r };
    }
    // The observed ratios of successive changes (the last two at most).
    let lambdas: Vec<f64> = (1..k)
        .rev()
        .take(2)
        .map(|i| if delta[i - 1] != 0.0 { delta[i] / delta[i - 1] } else { f64::INFINITY })
        .collect();
    if lambdas.iter().all(|l| l.abs() < 0.99) {
        let lambda = lambdas[0];
        let tail = settling_tail(v_d, d1, lambda, rate);
        // Spread over the observed λs; with one λ, the whole correction.
        let other = if lambdas.len() > 1 {
            settling_tail(v_d, d1, lambdas[1], rate)
        } else {
            v_d * geometric_rate(rate)
        };
        let v_inf = v_d + d1 * geometric(lambda);
        let error = (tail - other).abs() + floor * geometric_rate(rate) + r_part(v_inf.max(v_d));
        return VarianceTail::Converges { tail, error, term_ratio: r };
    }
    // Geometric growth: g from the last two values, and whether it slows.
    let g1 = v_d / v[n - 2];
    let g0 = v[n - 2] / v[n - 3];
    if !(g1.is_finite() && g0.is_finite()) || g1 <= 1.0 {
        return VarianceTail::Unsettled;
    }
    let q = r * g1;
    let slowing = (g1 - 1.0) < (g0 - 1.0) * (1.0 - 1e-3);
    if q >= 1.0 {
        return if slowing { VarianceTail::Unsettled } else { VarianceTail::Diverges { term_ratio: q } };
    }
    if slowing {
        // Growth that slows down ends below its current rate: the geometric
        // tail at the current ratio is an upper estimate, with itself as the error.
        let tail = v_d * geometric(q);
        return VarianceTail::Converges { tail, error: tail, term_ratio: q };
    }
    let tail = v_d * geometric(q);
    let q0 = r * g0;
    let other = if q0 < 1.0 { v_d * geometric(q0) } else { f64::INFINITY };
    VarianceTail::Converges { tail, error: (tail - other).abs() + r_part(v_d) * g1, term_ratio: q }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tail summed term by term from the model sequence.
    fn brute(v: impl Fn(usize) -> f64, d: usize, r: f64, terms: usize) -> f64 {
        let mut acc = 0.0;
        let mut rk = 1.0;
        for k in 1..terms {
            rk *= r;
            acc += rk * v(d + k);
        }
        acc
    }

    #[test]
    fn settling_variances_give_the_exact_tail() {
        for &(v_inf, c, lambda, r) in
            &[(4.0, 2.0, 0.7, 0.99), (13.8, 5.0, 0.45, 0.47), (1.0, -0.5, -0.6, 0.8)]
        {
            let v = |d: usize| v_inf - c * f64::powi(lambda, d as i32);
            let d = 9;
            let hist: Vec<f64> = (d - 3..=d).map(v).collect();
            let VarianceTail::Converges { tail, error, term_ratio } = variance_tail(&hist, 1.0 - r, 0.0)
            else {
                panic!("not converging for {v_inf} {lambda} {r}")
            };
            let want = brute(v, d, r, 20_000);
            assert!((tail - want).abs() <= 1e-12 * want, "{tail} vs {want}");
            assert!(error < 1e-9 * want + 1e-12, "error {error}");
            assert!((term_ratio - r).abs() < 1e-14);
        }
    }

    #[test]
    fn geometric_growth_is_classified_by_the_terms_ratio() {
        let grow = |g: f64| (0..4).map(|d| 3.0 * g.powi(d)).collect::<Vec<f64>>();
        match variance_tail(&grow(1.5), 0.5, 0.0) {
            // rate 0.5: r = 0.5
            VarianceTail::Converges { tail, term_ratio, .. } => {
                assert!((term_ratio - 0.75).abs() < 1e-12);
                let want = brute(|d| 3.0 * 1.5f64.powi(d as i32), 3, 0.5, 1_000);
                assert!((tail - want).abs() < 1e-9 * want, "{tail} vs {want}");
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(variance_tail(&grow(2.5), 0.5, 0.0), VarianceTail::Diverges { .. }));
        // Growth that slows down is not called divergent.
        assert_eq!(
            variance_tail(&[4.0, 4.4, 4.7, 4.95], 0.01, 0.0).term_ratio().map(|q| q < 1.0),
            Some(true)
        );
        assert_eq!(variance_tail(&[1.0, 2.0, 3.9, 7.5], 0.1, 0.0), VarianceTail::Unsettled);
    }

    #[test]
    fn idle_chain_that_does_not_decay_diverges() {
        assert!(matches!(variance_tail(&[1.0, 1.0, 1.0], 0.0, 0.0), VarianceTail::Diverges { .. }));
    }

    #[test]
    fn rates_below_rounding_keep_the_tail() {
        // ε = 1e-20: r rounds to 1, the tail V (1 − ε)/ε does not.
        let VarianceTail::Converges { tail, .. } = variance_tail(&[2.0, 2.0, 2.0, 2.0], 1e-20, 0.0) else {
            panic!("converges")
        };
        assert!((tail - 2e20).abs() < 1e6, "{tail:e}");
    }
}
