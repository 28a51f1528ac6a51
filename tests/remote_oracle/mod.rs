//! Independent oracle for the remote-estimation figures of a constant
//! threshold: renewal (Fredholm, second kind) equations solved by
//! Gauss–Legendre Nyström, for the ideal and the erasure channel.
//!
//! Provenance. Written from the model alone (README, "Worked example", and
//! the step of src/engine/scalar/README.md: the sensor compares the
//! *predicted* error, before the period's update, with the threshold; φ_0 =
//! N(0, σ²) is the error one period after a delivery; an event that is not
//! delivered, probability 1 − s, leaves the error to evolve and the sensor
//! tries again at the next period whose error is outside the ball). Nothing
//! of etde is imported: the Gauss–Legendre rule (Newton on the three-term
//! recurrence of P_n), the LU solve with partial pivoting, Brent's root
//! finder and the random numbers are written here; `libm::erfc` is the only
//! outside function (closed forms of Gaussian tails). A different method
//! from the engine's (which evolves error densities on FFT grids along the
//! delays d and sums the idle chain π(I,d)): here one integral equation in
//! the error after the update, renewal at each delivery, on a real-space
//! quadrature.
//!
//! Model. x⁺ = a x + w, w ~ N(0, σ²). With e the error after a period's
//! update, the next predicted error is y = a e + w; an event fires when
//! |y| ≥ k; it is delivered with probability s (then the error after the
//! update is 0), otherwise the error after the update is y. Renewal at each
//! delivery: with ρ(y) = 1 on |y| < k and ρ(y) = 1 − s on |y| ≥ k and the
//! operator (K f)(e) = ∫ φ_w(y − a e) ρ(y) f(y) dy,
//!
//! * M = 1 + K M: the expected number of periods from the error e after an
//!   update to the next delivery (including the delivering one);
//! * L = e² + K L: the expected sum of squared errors after the update over
//!   those periods (0 in the delivering period);
//! * P = (a² e² + σ²) + K P: the expected sum of squared predicted errors
//!   (before the update) over the periods after the current one, up to and
//!   including the delivering one; by linearity P = a² L + σ² M;
//! * C = P(|a e + w| ≥ k) + K C: expected events up to the delivery; C ≡ 1/s
//!   (Wald: each event is delivered independently).
//!
//! A cycle starts at a delivery (e = 0) and lasts M(0) periods, so the
//! delivery rate is 1/M(0), the event (transmission attempt) rate
//! 1/(s M(0)), the distortion after the update L(0)/M(0) and before the
//! update P(0)/M(0) = a² L(0)/M(0) + σ². With s = 1, ρ vanishes outside the
//! ball and these are the equations M(e) = 1 + ∫_{−k}^{k} φ_w(y −
//! a e) M(y) dy, L(e) = e² + ∫_{−k}^{k} φ_w(y − a e) L(y) dy, N = 1/M(0).
//!
//! Erasure channel, the unbounded domain: the equations are solved on
//! [−Y, Y] ⊃ [−k, k]; beyond Y the functions take their far-field forms
//! M = 1/s, L = α y² + β with α = 1/(1 − (1 − s) a²), β = (1 − s) α σ²/s
//! (exact for |a| > 1 as long as the error does not come back into the
//! ball: Y − k = 10 σ/√(a² − 1) makes that below 1e-23), and their Gaussian
//! integrals beyond Y are closed forms (erfc). For |a| ≤ 1 the error does
//! not reach Y (≥ 9.5 σ beyond k, wider when contraction or killing is
//! slow) but with probability below ~1e-17, so the far-field values there
//! only need to be bounded. Needs (1 − s) a² < 1 (finite distortion).
//!
//! |a| > 1 and large k (the error grows like |a|^t, so a small rate puts k
//! at 1e11 and beyond, out of reach of a σ-resolved quadrature): once
//! (|a| − 1) k ≥ 10 σ an error that left the ball never comes back, the
//! error inside the ball is the free y_t = a y_{t−1} + w_t, and M(0), L(0),
//! P(0) are series of Gaussian tail integrals ([`series`]); it agrees with
//! the Nyström solve to 1e-14 where both apply.
//!
//! Accuracy: successive Nyström rules agree to < 1e-13 (tests); rounding in
//! I − K, whose smallest eigenvalue is about 1/M(0), costs about ε M(0)
//! relative (2e-14 at rate 0.01).
//!
//! Symmetry: M, L, P, C are even, so the equations are folded onto [0, Y]
//! with the kernel φ(y − a e) + φ(y + a e) (an unfolded solve is kept for
//! the self-test). The derivatives in k (for the Lagrangian optimum) solve
//! the same equation with the source s [φ(k − a e) + φ(k + a e)] F(k) (the
//! jump of ρ at ±k moving), F(k) from the Nyström interpolant.
#![allow(dead_code, unreachable_pub, missing_docs)]

use std::f64::consts::PI;

// ───────────────────────────── quadrature ─────────────────────────────

/// `(P_n(z), P_n'(z))` by the three-term recurrence.
fn legendre(n: usize, z: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, z);
    for j in 2..=n {
        let p2 = ((2 * j - 1) as f64 * z * p1 - (j - 1) as f64 * p0) / j as f64;
        p0 = p1;
        p1 = p2;
    }
    let p = if n == 0 { 1.0 } else { p1 };
    let prev = if n == 0 { 0.0 } else { p0 };
    (p, n as f64 * (z * p - prev) / (z * z - 1.0))
}

/// Gauss–Legendre nodes and weights on [−1, 1]: Newton on P_n from
/// cos(π (i + 3/4)/(n + 1/2)), weights 2/((1 − z²) P_n'(z)²).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        let mut z = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        for _ in 0..100 {
            let (p, d) = legendre(n, z);
            let dz = p / d;
            z -= dz;
            if dz.abs() < 1e-17 {
                break;
            }
        }
        let (_, d) = legendre(n, z);
        let wi = 2.0 / ((1.0 - z * z) * d * d);
        x[i] = -z;
        x[n - 1 - i] = z;
        w[i] = wi;
        w[n - 1 - i] = wi;
    }
    if n % 2 == 1 {
        x[n / 2] = 0.0;
    }
    (x, w)
}

/// Composite rule: `panels` equal panels of an `n`-point rule on [lo, hi].
pub fn composite(lo: f64, hi: f64, panels: usize, rule: &(Vec<f64>, Vec<f64>)) -> (Vec<f64>, Vec<f64>) {
    let mut xs = Vec::with_capacity(panels * rule.0.len());
    let mut ws = Vec::with_capacity(panels * rule.0.len());
    let h = (hi - lo) / panels as f64;
    for p in 0..panels {
        let c = lo + (p as f64 + 0.5) * h;
        for (t, w) in rule.0.iter().zip(&rule.1) {
            xs.push(c + 0.5 * h * t);
            ws.push(0.5 * h * w);
        }
    }
    (xs, ws)
}

// ───────────────────────────── linear algebra ─────────────────────────────

/// LU factors (row-major, unit lower part implied) with the row pivots.
pub struct Lu {
    n: usize,
    a: Vec<f64>,
    piv: Vec<usize>,
}

impl Lu {
    /// Gaussian elimination with partial pivoting of the n×n row-major `a`.
    pub fn new(mut a: Vec<f64>, n: usize) -> Lu {
        let mut piv = Vec::with_capacity(n);
        for c in 0..n {
            let mut best = c;
            for r in c + 1..n {
                if a[r * n + c].abs() > a[best * n + c].abs() {
                    best = r;
                }
            }
            assert!(a[best * n + c].abs() > 0.0, "singular Nyström matrix");
            piv.push(best);
            if best != c {
                for j in 0..n {
                    a.swap(c * n + j, best * n + j);
                }
            }
            let (top, rest) = a.split_at_mut((c + 1) * n);
            let prow = &top[c * n..];
            let inv = 1.0 / prow[c];
            for r in 0..n - c - 1 {
                let row = &mut rest[r * n..(r + 1) * n];
                let f = row[c] * inv;
                row[c] = f;
                if f != 0.0 {
                    for j in c + 1..n {
                        row[j] -= f * prow[j];
                    }
                }
            }
        }
        Lu { n, a, piv }
    }

    /// Solve A x = b.
    pub fn solve(&self, b: &[f64]) -> Vec<f64> {
        let n = self.n;
        let mut x = b.to_vec();
        for (c, &p) in self.piv.iter().enumerate() {
            x.swap(c, p);
        }
        for r in 0..n {
            let s: f64 = (0..r).map(|j| self.a[r * n + j] * x[j]).sum();
            x[r] -= s;
        }
        for r in (0..n).rev() {
            let s: f64 = (r + 1..n).map(|j| self.a[r * n + j] * x[j]).sum();
            x[r] = (x[r] - s) / self.a[r * n + r];
        }
        x
    }
}

// ───────────────────────────── the source ─────────────────────────────

/// x⁺ = a x + w, w ~ N(0, var); events delivered with probability `delivery`.
#[derive(Debug, Clone, Copy)]
pub struct Source {
    pub a: f64,
    pub var: f64,
    pub delivery: f64,
}

/// Quadrature: `nodes` per panel, panels `width` σ/max(1, |a|) wide.
#[derive(Debug, Clone, Copy)]
pub struct Quad {
    pub nodes: usize,
    pub width: f64,
    /// Fold onto [0, Y] by symmetry (false: solve on [−Y, Y]).
    pub fold: bool,
}

/// The converged default (tests show successive refinements agree to < 1e-13).
pub const QUAD: Quad = Quad { nodes: 16, width: 1.0, fold: true };

/// The renewal quantities at e = 0 and their k-derivatives.
#[derive(Debug, Clone, Copy)]
pub struct Renewal {
    /// M(0): mean periods between deliveries.
    pub m0: f64,
    /// L(0): expected sum of squared errors after the update per cycle.
    pub l0: f64,
    /// P(0): the same before the update.
    pub p0: f64,
    /// C(0): expected events per cycle (1/s).
    pub c0: f64,
    /// dM(0)/dk and dL(0)/dk.
    pub dm0: f64,
    pub dl0: f64,
    /// Nyström unknowns.
    pub size: usize,
    /// max |M(y) − M(−y)| / M(0) over the nodes (unfolded solves; 0 folded).
    pub asymmetry: f64,
}

/// Which rate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RateOf {
    Events,
    Deliveries,
}

/// Which distortion.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Distortion {
    /// Before the update: the predicted error's time-average square.
    Pre,
    /// After the update: 0 in a delivering period.
    Post,
}

impl Renewal {
    pub fn delivery_rate(&self) -> f64 {
        1.0 / self.m0
    }
    pub fn event_rate(&self, src: &Source) -> f64 {
        1.0 / (src.delivery * self.m0)
    }
    pub fn rate(&self, src: &Source, of: RateOf) -> f64 {
        match of {
            RateOf::Events => self.event_rate(src),
            RateOf::Deliveries => self.delivery_rate(),
        }
    }
    pub fn d_post(&self) -> f64 {
        self.l0 / self.m0
    }
    pub fn d_pre(&self) -> f64 {
        self.p0 / self.m0
    }
    pub fn distortion(&self, which: Distortion) -> f64 {
        match which {
            Distortion::Pre => self.d_pre(),
            Distortion::Post => self.d_post(),
        }
    }
    /// d/dk of the distortion and of the rate.
    pub fn d_distortion_dk(&self, src: &Source, which: Distortion) -> f64 {
        let dpost = (self.dl0 * self.m0 - self.l0 * self.dm0) / (self.m0 * self.m0);
        match which {
            Distortion::Post => dpost,
            // D_pre = a² D_post + σ².
            Distortion::Pre => src.a * src.a * dpost,
        }
    }
    pub fn d_rate_dk(&self, src: &Source, of: RateOf) -> f64 {
        -self.rate(src, of) * self.dm0 / self.m0
    }
}

fn pdf(x: f64, var: f64) -> f64 {
    (-0.5 * x * x / var).exp() / (2.0 * PI * var).sqrt()
}

/// P(X > t), X ~ N(mu, var).
fn upper(t: f64, mu: f64, var: f64) -> f64 {
    0.5 * libm::erfc((t - mu) / (2.0 * var).sqrt())
}

/// ∫_t^∞ y² N(y; mu, var) dy = (mu² + var) Q(z) + σ φ(z) (mu + t), z = (t − mu)/σ.
fn upper2(t: f64, mu: f64, var: f64) -> f64 {
    let sd = var.sqrt();
    let z = (t - mu) / sd;
    (mu * mu + var) * upper(t, mu, var) + sd * pdf(z, 1.0) * (mu + t)
}

/// Outer edge Y − k of the solved domain (s < 1), in state units.
pub fn margin(src: &Source) -> f64 {
    let sd = src.var.sqrt();
    let a = src.a.abs();
    if a > 1.0 {
        return (10.0 * sd / (a * a - 1.0).sqrt()).clamp(9.5 * sd, 200.0 * sd);
    }
    let theta = (-2.0 * (1.0 - src.delivery).ln()).sqrt();
    let kill = 40.0 * sd / theta;
    let contract = if a < 1.0 { 9.5 * sd / (1.0 - a * a).sqrt() } else { f64::INFINITY };
    kill.min(contract).clamp(9.5 * sd, 200.0 * sd)
}

/// The discretised problem: nodes, weights·ρ, far-field coefficients.
struct Layout {
    ys: Vec<f64>,
    wr: Vec<f64>,
    y_max: f64,
}

fn layout(src: &Source, k: f64, q: Quad) -> Layout {
    let s = src.delivery;
    let h = q.width * src.var.sqrt() / src.a.abs().max(1.0);
    let rule = gauss_legendre(q.nodes);
    let y_max = if s < 1.0 { k + margin(src) } else { k };
    let mut pieces = vec![(0.0, k, 1.0)];
    if s < 1.0 {
        pieces.push((k, y_max, 1.0 - s));
    }
    if !q.fold {
        let mirrored: Vec<_> = pieces.iter().map(|&(lo, hi, r)| (-hi, -lo, r)).collect();
        pieces.extend(mirrored);
    }
    let (mut ys, mut wr) = (Vec::new(), Vec::new());
    for (lo, hi, r) in pieces {
        let panels = ((hi - lo) / h).ceil().max(1.0) as usize;
        let (x, w) = composite(lo, hi, panels, &rule);
        ys.extend(x);
        wr.extend(w.iter().map(|w| w * r));
    }
    Layout { ys, wr, y_max }
}

/// Far-field coefficients: M = 1/s, L = α y² + β beyond Y.
fn far_coefficients(src: &Source) -> (f64, f64) {
    let s = src.delivery;
    let alpha = 1.0 / (1.0 - (1.0 - s) * src.a * src.a);
    (alpha, (1.0 - s) * alpha * src.var / s)
}

/// Right-hand sides at the error e (after an update): the source terms plus
/// the far-field integrals beyond Y, for M, L, P, C.
fn sources(src: &Source, k: f64, y_max: f64, e: f64) -> [f64; 4] {
    let (a, var, s) = (src.a, src.var, src.delivery);
    let mu = a * e;
    let out_k = upper(k, mu, var) + upper(k, -mu, var);
    let mut r = [1.0, e * e, a * a * e * e + var, out_k];
    if s < 1.0 {
        let (alpha, beta) = far_coefficients(src);
        let t0 = upper(y_max, mu, var) + upper(y_max, -mu, var);
        let t2 = upper2(y_max, mu, var) + upper2(y_max, -mu, var);
        let g = 1.0 - s;
        let l_far = alpha * t2 + beta * t0;
        r[0] += g * t0 / s;
        r[1] += g * l_far;
        r[2] += g * (a * a * l_far + var * t0 / s);
        r[3] += g * t0 / s;
    }
    r
}

/// Kernel row at e: w_j ρ_j [φ(y_j − a e) (+ φ(y_j + a e) folded)].
fn kernel_row(src: &Source, lay: &Layout, fold: bool, e: f64) -> Vec<f64> {
    let mu = src.a * e;
    lay.ys
        .iter()
        .zip(&lay.wr)
        .map(|(&y, &w)| {
            let f = pdf(y - mu, src.var);
            w * if fold { f + pdf(y + mu, src.var) } else { f }
        })
        .collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Solve the renewal equations for threshold k at quadrature q.
pub fn renewal(src: &Source, k: f64, q: Quad) -> Renewal {
    assert!(k > 0.0 && src.var > 0.0 && src.delivery > 0.0 && src.delivery <= 1.0);
    assert!((1.0 - src.delivery) * src.a * src.a < 1.0, "(1 - s) a^2 >= 1: the distortion diverges");
    let lay = layout(src, k, q);
    let n = lay.ys.len();
    let mut mat = vec![0.0; n * n];
    let mut rhs = vec![vec![0.0; n]; 4];
    for (i, &e) in lay.ys.iter().enumerate() {
        let row = kernel_row(src, &lay, q.fold, e);
        for (j, v) in row.iter().enumerate() {
            mat[i * n + j] = -v;
        }
        mat[i * n + i] += 1.0;
        for (c, v) in sources(src, k, lay.y_max, e).iter().enumerate() {
            rhs[c][i] = *v;
        }
    }
    let lu = Lu::new(mat, n);
    let sol: Vec<Vec<f64>> = rhs.iter().map(|b| lu.solve(b)).collect();
    // The Nyström interpolant at e: F(e) = r(e) + Σ_j K(e, y_j) F_j.
    let at = |e: f64| -> [f64; 4] {
        let row = kernel_row(src, &lay, q.fold, e);
        let r = sources(src, k, lay.y_max, e);
        [0, 1, 2, 3].map(|c| r[c] + dot(&row, &sol[c]))
    };
    let f0 = at(0.0);
    let fk = at(k);
    // Derivative in k: source s [φ(k − a e) + φ(k + a e)] F(k).
    let s = src.delivery;
    let jump = |e: f64| s * (pdf(k - src.a * e, src.var) + pdf(k + src.a * e, src.var));
    let dm_rhs: Vec<f64> = lay.ys.iter().map(|&e| jump(e) * fk[0]).collect();
    let dl_rhs: Vec<f64> = lay.ys.iter().map(|&e| jump(e) * fk[1]).collect();
    let (dm, dl) = (lu.solve(&dm_rhs), lu.solve(&dl_rhs));
    let row0 = kernel_row(src, &lay, q.fold, 0.0);
    let asymmetry = if q.fold {
        0.0
    } else {
        // M at each node against M at its mirror image −y_j.
        let ys = &lay.ys;
        let mirror =
            |j: usize| (0..n).min_by(|&a, &b| (ys[a] + ys[j]).abs().total_cmp(&(ys[b] + ys[j]).abs()));
        (0..n).map(|j| (sol[0][j] - sol[0][mirror(j).unwrap_or(j)]).abs()).fold(0.0, f64::max) / f0[0]
    };
    Renewal {
        m0: f0[0],
        l0: f0[1],
        p0: f0[2],
        c0: f0[3],
        dm0: jump(0.0) * fk[0] + dot(&row0, &dm),
        dl0: jump(0.0) * fk[1] + dot(&row0, &dl),
        size: n,
        asymmetry,
    }
}

/// Successive refinements (nodes per panel 8, 12, … at width 1, then
/// narrower panels) until M(0), L(0), P(0) agree to `tol` relative.
/// Returns the last solve, the last change, and the history of changes.
pub fn converged(src: &Source, k: f64, tol: f64) -> (Renewal, f64, Vec<(usize, f64)>) {
    let mut prev = renewal(src, k, Quad { nodes: 8, width: 1.0, fold: true });
    let mut history = Vec::new();
    for nodes in (12..=48).step_by(4) {
        let cur = renewal(src, k, Quad { nodes, width: 1.0, fold: true });
        let change = rel(cur.m0, prev.m0).max(rel(cur.l0, prev.l0)).max(rel(cur.p0, prev.p0));
        history.push((nodes, change));
        if change < tol {
            return (cur, change, history);
        }
        prev = cur;
    }
    panic!("Nyström did not converge to {tol:e} for {src:?}, k = {k}: {history:?}");
}

pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

// ─────────────────── |a| > 1, large k: the free-evolution series ───────────────────

/// Whether the series applies: |a| > 1 and (|a| − 1) k ≥ 10 σ, so an error
/// that left the ball cannot come back (probability below 2Q(10) = 1.5e-23
/// per period).
pub fn series_applies(src: &Source, k: f64) -> bool {
    src.a.abs() > 1.0 && (src.a.abs() - 1.0) * k >= 10.0 * src.var.sqrt()
}

/// ∫_{−z}^{z} t² φ(t) dt for the standard normal, without cancellation.
fn inner2(z: f64) -> f64 {
    if z >= 1.0 {
        return libm::erf(z / 2f64.sqrt()) - 2.0 * z * pdf(z, 1.0);
    }
    // 2 φ(0) Σ_n (−1)^n z^{2n+3} / (2^n n! (2n + 3)).
    let (mut term, mut sum) = (z * z * z, 0.0);
    for n in 0..40 {
        sum += term / (2 * n + 3) as f64;
        term *= -z * z / (2.0 * (n + 1) as f64);
    }
    2.0 * sum / (2.0 * PI).sqrt()
}

/// The renewal figures for |a| > 1 and large k from the free evolution.
/// With no return into the ball the error inside it is the free
/// y_t = a y_{t−1} + w_t, y_0 = 0 (v_t = σ² (a^{2t} − 1)/(a² − 1)), the
/// first event τ has P(τ > t) = q_t = P(|y_t| < k), and after it every
/// period is an event until one is delivered (mean 1/s of them). So
/// M(0) = Σ_{t≥0} q_t + 1/s − 1, and with S_t = E[y_t² 1{|y_t| < k}] and
/// X = E[y_τ²] = (a² − 1) Σ_{t≥1} S_t + σ² Σ_{t≥0} q_t (Wald, from
/// y_{t+1}² − y_t²), L(0) = Σ_{t≥1} S_t + (1 − s)(α X + β) (the far field
/// after an undelivered first event), P(0) = a² L(0) + σ² M(0).
pub fn series(src: &Source, k: f64) -> Renewal {
    assert!(series_applies(src, k), "the series needs (|a| - 1) k >= 10 sigma: {src:?}, k = {k}");
    let (a2, var, s) = (src.a * src.a, src.var, src.delivery);
    let (mut sum_q, mut sum_s, mut dq, mut ds) = (1.0, 0.0, 0.0, 0.0);
    let mut v = 0.0;
    for t in 1..100_000 {
        v = a2 * v + var;
        let z = k / v.sqrt();
        let q = libm::erf(z / 2f64.sqrt());
        let st = v * inner2(z);
        sum_q += q;
        sum_s += st;
        // d/dk: dq_t = 2 N(k; 0, v_t), dS_t = k² dq_t.
        let dens = 2.0 * pdf(k, v);
        dq += dens;
        ds += k * k * dens;
        if t > 10 && q < 1e-18 * sum_q && st < 1e-18 * sum_s {
            break;
        }
    }
    let m0 = sum_q + 1.0 / s - 1.0;
    let (alpha, beta) = if s < 1.0 { far_coefficients(src) } else { (0.0, 0.0) };
    let x = (a2 - 1.0) * sum_s + var * sum_q;
    let dx = (a2 - 1.0) * ds + var * dq;
    let l0 = sum_s + (1.0 - s) * (alpha * x + beta);
    Renewal {
        m0,
        l0,
        p0: a2 * l0 + var * m0,
        c0: 1.0 / s,
        dm0: dq,
        dl0: ds + (1.0 - s) * alpha * dx,
        size: 0,
        asymmetry: 0.0,
    }
}

/// The oracle's figures at k: the series where it applies, else Nyström at [`QUAD`].
pub fn figures(src: &Source, k: f64) -> Renewal {
    if series_applies(src, k) {
        series(src, k)
    } else {
        renewal(src, k, QUAD)
    }
}

// ───────────────────────────── root finding ─────────────────────────────

/// Brent's method (zeroin) for f on [a, b] with f(a) f(b) ≤ 0, to `xtol`.
pub fn brent(mut f: impl FnMut(f64) -> f64, mut a: f64, mut b: f64, xtol: f64) -> f64 {
    let (mut fa, mut fb) = (f(a), f(b));
    assert!(fa * fb <= 0.0, "not a bracket: f({a}) = {fa}, f({b}) = {fb}");
    let (mut c, mut fc) = (a, fa);
    let (mut d, mut e) = (b - a, b - a);
    for _ in 0..200 {
        if fb.abs() > fc.abs() {
            (a, b, c) = (b, c, b);
            (fa, fb, fc) = (fb, fc, fb);
        }
        let tol = 2.0 * f64::EPSILON * b.abs() + 0.5 * xtol;
        let m = 0.5 * (c - b);
        if m.abs() <= tol || fb == 0.0 {
            return b;
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a.to_bits() == c.to_bits() {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let (qq, r) = (fa / fc, fb / fc);
                p = s * (2.0 * m * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol { d } else { tol.copysign(m) };
        fb = f(b);
        if (fb > 0.0) == (fc > 0.0) {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
    }
    b
}

/// The threshold k whose long-run rate equals `alpha`.
pub fn threshold_for_rate(src: &Source, alpha: f64, of: RateOf) -> f64 {
    let f = |k: f64| figures(src, k).rate(src, of).ln() - alpha.ln();
    let (mut lo, mut hi) = (1e-3 * src.var.sqrt(), src.var.sqrt());
    assert!(f(lo) > 0.0, "rate {alpha} is above the rate at k -> 0");
    while f(hi) > 0.0 {
        lo = hi;
        hi *= 2.0;
        assert!(hi < 1e200, "no threshold gives rate {alpha}");
    }
    brent(f, lo, hi, 1e-15 * hi)
}

/// The threshold minimising D(k) + λ N(k): Brent on the derivative, whose
/// sign change is bracketed by a scan of k.
pub fn lagrangian_optimum(src: &Source, lambda: f64, dist: Distortion, of: RateOf) -> f64 {
    let g = |k: f64| {
        let r = figures(src, k);
        r.d_distortion_dk(src, dist) + lambda * r.d_rate_dk(src, of)
    };
    let sd = src.var.sqrt();
    let mut lo = 0.02 * sd;
    assert!(g(lo) < 0.0, "the objective increases from k = {lo}");
    loop {
        let hi = lo * 1.25;
        if g(hi) > 0.0 {
            return brent(g, lo, hi, 1e-15 * hi);
        }
        assert!(hi < 1e3 * sd, "no minimum below k = {hi}");
        lo = hi;
    }
}

/// The objective's value, for golden-section cross-checks.
pub fn objective(src: &Source, k: f64, lambda: f64, dist: Distortion, of: RateOf) -> f64 {
    let r = figures(src, k);
    r.distortion(dist) + lambda * r.rate(src, of)
}

/// Golden-section minimisation of `f` on [a, b] to `tol` (value-based:
/// limited to ~√ε relative accuracy in the location).
pub fn golden(mut f: impl FnMut(f64) -> f64, mut a: f64, mut b: f64, tol: f64) -> f64 {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    while (b - a).abs() > tol {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

// ───────────────────────────── Monte Carlo ─────────────────────────────

/// splitmix64 + Box–Muller.
pub struct Rng {
    state: u64,
    spare: Option<f64>,
}

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng { state: seed, spare: None }
    }
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform on (0, 1).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let (u, v) = (self.uniform(), self.uniform());
        let r = (-2.0 * u.ln()).sqrt();
        self.spare = Some(r * (2.0 * PI * v).sin());
        r * (2.0 * PI * v).cos()
    }
}

/// A ratio estimate over i.i.d. renewal cycles with its standard error.
#[derive(Debug, Clone, Copy)]
pub struct Estimate {
    pub value: f64,
    pub se: f64,
}

/// Monte Carlo of the chain over `cycles` delivery cycles: event rate,
/// delivery rate, distortion after and before the update, each with the
/// delta-method standard error of a ratio of cycle sums.
pub fn monte_carlo(src: &Source, k: f64, cycles: usize, seed: u64) -> [Estimate; 4] {
    let mut rng = Rng::new(seed);
    let sd = src.var.sqrt();
    // Per cycle: T (periods), events, deliveries (1), Σ post², Σ pre².
    let mut sums = [[0.0f64; 5]; 5]; // sums[i][j] = Σ X_i X_j, with X_0 = T
    let mut tot = [0.0f64; 5];
    let mut e = 0.0;
    for _ in 0..cycles {
        let mut x = [0.0f64; 5];
        loop {
            let y = src.a * e + sd * rng.normal();
            x[0] += 1.0;
            x[4] += y * y;
            let event = y.abs() >= k;
            if event {
                x[1] += 1.0;
            }
            if event && rng.uniform() < src.delivery {
                x[2] += 1.0;
                e = 0.0;
                break;
            }
            e = y;
            x[3] += y * y;
        }
        for i in 0..5 {
            tot[i] += x[i];
            for j in 0..5 {
                sums[i][j] += x[i] * x[j];
            }
        }
    }
    let n = cycles as f64;
    [1, 2, 3, 4].map(|i| {
        let r = tot[i] / tot[0];
        // Var(X − R T) per cycle, over E[T]².
        let v = (sums[i][i] - 2.0 * r * sums[i][0] + r * r * sums[0][0]) / n
            - ((tot[i] - r * tot[0]) / n).powi(2);
        Estimate { value: r, se: (v / n).sqrt() / (tot[0] / n) }
    })
}
