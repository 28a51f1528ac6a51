//! Small event probabilities with relative accuracy.
//!
//! The grid holds `φ_d` to an absolute accuracy of about `1e-16` of its
//! peak, so `p_γ,d = 1 − q` (or any sum over the grid) is accurate in
//! absolute terms only: a probability of `1e-9` keeps seven digits, one of
//! `1e-15` none. But the evolution is a positive mixture of Gaussians. With
//! `T` the push by `A` plus `N(0, Σw)`, `c_out = (1 − s)/(1 − p s)` and
//! `c_in = 1/(1 − p s)`,
//!
//! `φ_d = c_out Tφ_{d−1} + s c_in T(1_{|x|≤Δ_d} φ_{d−1})`,
//!
//! and the cut piece is the engine's own Gauss–Legendre measure
//! `Σ_q w_q φ_{d−1}(x_q) δ_{x_q}`, which `T^m` maps to Gaussians
//! `N(A^m x_q, Q_m)`, `Q_m = Σ_{i<m} A^{2i} Σw`. Unrolled,
//!
//! `φ_d = α_d N(0, P̂_d) + Σ_k W_k Σ_q c_{k,q} N(A^{d−k+1} x_{k,q}, Q_{d−k+1})`
//!
//! with positive weights. Every tail `P(|x| > Δ)` of it is a sum of
//! positive terms, each a closed-form Gaussian tail (erfc, accurate in
//! relative terms), so it keeps its relative accuracy down to the smallest
//! normal numbers. The node values `φ_{k−1}(x_{k,q})` come from the grid
//! where they are large and from the mixture itself where they are small
//! (below [`SMALL_VALUE`] of the peak), so they are relatively accurate too.
//!
//! The history costs `O(Σ_k nodes_k)` memory and each tail evaluation as
//! many erfc calls; it is used only for probabilities below [`SMALL_P`]
//! and kept only up to [`MAX_ENTRIES`] nodes (beyond, the results say that
//! small probabilities are accurate in absolute terms only).

use crate::tolerances::{TAIL_QUANTILE_TOL, TINY};
use etde_kernels::normal;
use etde_kernels::root::NewtonStop;

/// Event probabilities below this are recomputed from the mixture.
pub const SMALL_P: f64 = 1e-4;

/// Node values below this fraction of the density's peak are recomputed
/// from the mixture.
pub(crate) const SMALL_VALUE: f64 = 1e-6;

/// Largest number of history nodes kept.
pub(crate) const MAX_ENTRIES: usize = 1 << 20;

/// Gaussian terms the mixture may evaluate in one evolution (about a
/// second); beyond, it is switched off with a warning and small
/// probabilities are accurate in absolute terms only (flagged).
pub(crate) const WORK_BUDGET: u64 = 300_000_000;

#[derive(Debug, Clone)]
struct Component {
    weight: f64,
    age: usize,
    xs: Vec<f64>,
    cs: Vec<f64>,
}

/// The Gaussian-mixture form of the current `φ_d`.
#[derive(Debug, Clone)]
pub struct TailMixture {
    a: f64,
    noise_var: f64,
    alpha: f64,
    p_hat: f64,
    comps: Vec<Component>,
    entries: usize,
    enabled: bool,
    why_disabled: Option<String>,
    /// `A^m` and `Q_m` by age `m` (index `m`).
    pow_a: Vec<f64>,
    q: Vec<f64>,
    work: std::cell::Cell<u64>,
}

/// `P(|X| > Δ)` for `X ~ N(μ, v)`, relatively accurate in the far tail.
fn gaussian_tail(mu: f64, v: f64, delta: f64) -> f64 {
    if !(mu.is_finite() && v.is_finite()) {
        return 1.0;
    }
    let s = (2.0 * v).sqrt();
    0.5 * (normal::erfc((delta - mu) / s) + normal::erfc((delta + mu) / s))
}

impl TailMixture {
    /// `φ_0 = N(0, Σw)`.
    pub fn new(a: f64, noise_var: f64) -> Self {
        Self {
            a,
            noise_var,
            alpha: 1.0,
            p_hat: noise_var,
            comps: Vec::new(),
            entries: 0,
            enabled: true,
            why_disabled: None,
            pow_a: vec![1.0],
            q: vec![0.0],
            work: std::cell::Cell::new(0),
        }
    }

    /// Stop keeping the history (too large, over budget, or a cut that the
    /// grid clipped); small probabilities are then absolute only.
    pub(crate) fn disable(&mut self, why: &str) {
        if self.enabled {
            tracing::warn!(
                "small event probabilities are accurate in absolute terms only from here on: {why}"
            );
            self.enabled = false;
            self.why_disabled = Some(why.to_string());
            self.comps.clear();
        }
    }

    fn charge(&self) {
        self.work.set(self.work.get() + self.entries as u64 + 1);
    }

    /// Whether the evaluation budget is spent.
    fn over_budget(&self) -> bool {
        self.work.get() > WORK_BUDGET
    }

    /// Whether the history is complete (not dropped for size).
    pub(crate) fn enabled(&self) -> bool {
        self.enabled
    }

    /// Why the history was dropped, once it was.
    pub(crate) fn disabled_because(&self) -> Option<&str> {
        self.why_disabled.as_deref()
    }

    fn grow_ages(&mut self, m: usize) {
        while self.pow_a.len() <= m {
            let k = self.pow_a.len();
            let pa = self.pow_a[k - 1] * self.a;
            let q = self.a * self.a * self.q[k - 1] + self.noise_var;
            self.pow_a.push(pa);
            self.q.push(q);
        }
    }

    /// `P(|x| > Δ)` under the current density.
    pub fn tail(&self, delta: f64) -> f64 {
        self.charge();
        let mut acc = self.alpha * gaussian_tail(0.0, self.p_hat, delta);
        for c in &self.comps {
            let (pa, q) = (self.pow_a[c.age], self.q[c.age]);
            let mut part = 0.0;
            for (&x, &w) in c.xs.iter().zip(&c.cs) {
                part += w * gaussian_tail(pa * x, q, delta);
            }
            acc += c.weight * part;
        }
        acc
    }

    /// The density at `x` (`+∞`-safe: spread components count as 0).
    pub fn pdf(&self, x: f64) -> f64 {
        self.charge();
        let mut acc = if self.p_hat.is_finite() { self.alpha * normal::pdf(x, self.p_hat) } else { 0.0 };
        for c in &self.comps {
            let (pa, q) = (self.pow_a[c.age], self.q[c.age]);
            if !(pa.is_finite() && q.is_finite()) {
                continue;
            }
            let mut part = 0.0;
            for (&xq, &w) in c.xs.iter().zip(&c.cs) {
                part += w * normal::pdf(x - pa * xq, q);
            }
            acc += c.weight * part;
        }
        acc
    }

    /// Total mass (1 up to the quadrature error of the cut pieces).
    pub fn mass(&self) -> f64 {
        self.alpha + self.comps.iter().map(|c| c.weight * c.cs.iter().sum::<f64>()).sum::<f64>()
    }

    /// The cut measure `w_q φ(x_q)` with relatively accurate small values:
    /// `phi_nodes` from the grid are replaced by the mixture's where they are
    /// below [`SMALL_VALUE`] of their largest.
    pub(crate) fn cut_coefficients(&self, nodes: &[f64], weights: &[f64], phi_nodes: &[f64]) -> Vec<f64> {
        let peak = crate::reduce::max_nan(phi_nodes.iter().copied());
        nodes
            .iter()
            .zip(weights)
            .zip(phi_nodes)
            .map(
                |((&x, &w), &f)| if f < SMALL_VALUE * peak && self.enabled { w * self.pdf(x) } else { w * f },
            )
            .collect()
    }

    /// Advance to the next density: everything is pushed and scaled by
    /// `c_out`, and the cut piece `(nodes, coefficients)` enters with weight
    /// `s c_in`.
    pub(crate) fn advance(&mut self, c_out: f64, s_c_in: f64, nodes: &[f64], coefficients: Vec<f64>) {
        if self.enabled && self.over_budget() {
            self.disable("the Gaussian-mixture history exceeded its evaluation budget");
        }
        if !self.enabled {
            return;
        }
        self.alpha *= c_out;
        self.p_hat = self.a * self.a * self.p_hat + self.noise_var;
        self.comps.retain(|c| c.weight > 0.0);
        for c in &mut self.comps {
            c.weight *= c_out;
            c.age += 1;
        }
        self.entries += nodes.len();
        if self.entries > MAX_ENTRIES {
            self.disable("the Gaussian-mixture history exceeded 2^20 nodes");
            return;
        }
        self.comps.push(Component { weight: s_c_in, age: 1, xs: nodes.to_vec(), cs: coefficients });
        let oldest = self.comps.first().map_or(1, |c| c.age);
        self.grow_ages(oldest);
    }

    /// Solve `P(|x| > Δ) = p` for `Δ ∈ (0, hi]` (relative tolerance 1e-14 on
    /// `Δ`), starting from `guess`; `None` if the tail at `hi` is still
    /// above `p`.
    pub fn solve(&self, p: f64, guess: f64, hi: f64) -> Option<f64> {
        if self.tail(hi) > p {
            return None;
        }
        let residual = |x: f64| {
            let t = self.tail(x);
            // Newton on ln T: (ln T)' = −(φ(x) + φ(−x))/T.
            let dens = self.pdf(x) + self.pdf(-x);
            let newton = if dens > 0.0 && t > 0.0 { x + (t.ln() - p.ln()) * t / dens } else { f64::NAN };
            (t - p, newton)
        };
        let stop = NewtonStop {
            residual: None,
            step: TAIL_QUANTILE_TOL,
            step_floor: None,
            width: TAIL_QUANTILE_TOL,
            max_iters: 200,
        };
        Some(etde_kernels::root::newton_bisect(0.0, hi, guess.clamp(TINY, hi), residual, stop).x)
    }
}
