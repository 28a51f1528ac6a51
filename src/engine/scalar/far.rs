//! The far-threshold regime: the evolution in closed form when errors that
//! leave the ball cannot come back.
//!
//! With `|A| > 1` an error beyond the threshold grows: from `|x| > Δ_d` the
//! next error `A x + w` returns inside `|y| ≤ Δ_{d+1}` only if
//! `|w| ≥ m_d = |A| Δ_d − Δ_{d+1}`. When every margin `m_d` is at least
//! [`FAR_SIGMAS`] noise standard deviations (probability below `1.5e-23`
//! per step) the paths that have never triggered an event are exactly the
//! free Gaussian `N(0, V_d)`, `V_d = A² V_{d−1} + Σw`, `V_0 = Σw`, on the
//! ball, and everything the chain needs is a Gaussian integral. Write
//! `f_d` for the density of the error on "no delivery in periods 1..d"
//! (unnormalised, `φ_d = f_d/|f_d|`), `n_d` for its never-triggered part
//! and `x_d` for the rest (triggered and not delivered, all outside the
//! ball):
//!
//! ```text
//! |n_d| = P(|G_{d−1}| ≤ Δ_d)              (G_d ~ N(0, V_d); |n_0| = 1)
//! O_d   = |x_{d−1}| + |n_{d−1}| − |n_d|   (mass of f_{d−1} beyond Δ_d)
//! p_γ,d = O_d / |f_{d−1}|,  |x_d| = (1 − s) O_d,  |f_d| = |n_d| + |x_d|
//! ∫x² f_d = A² [(1 − s) ∫x² f_{d−1} + s ∫_{|x|≤Δ_d} x² G_{d−1}] + Σw |f_d|
//! ```
//!
//! Every term is a sum of positive parts (the difference `|n_{d−1}| −
//! |n_d|` is taken between the two tails or the two central masses,
//! whichever are the smaller numbers), so `p_γ,d` keeps its relative
//! accuracy at any size, and no grid is needed however far the threshold
//! lies: this is what lets the rate policy reach the thresholds of small
//! rates on unstable plants (`A = 1.2`, rate 0.01: `Δ ≈ 1.4·10¹¹ √Σw`,
//! where a grid would need `10¹¹` points). The neglected return mass is
//! accumulated in `mass_outside_bound` (`Σ_d P(|w| ≥ m_d)`).
//!
//! The regime holds ([`applies`]) for every threshold beyond [`FAR_SIGMAS`]
//! `√Σw` (so the first cut of `φ_0 = N(0, Σw)` removes less than
//! `1.5e-23`: the grids clip it) and every margin as above; `request.rs`
//! uses it there when no densities are kept or the grids cannot start
//! (decided once for the base and the refined run). It keeps no densities on
//! grids (the triggered part's fine structure lies at the ball's edge,
//! `Δ/√Σw` noise widths out); `grid_points` are 0 and `resolved_radius`
//! is the radius `|A| Δ_d − FAR_SIGMAS √Σw` within which `φ_d` is the
//! scaled free Gaussian.

use super::evolve::{DensitySelection, EvolutionProblem, EvolutionResult};
use super::step::StepReport;
use crate::error::EtdeError;
use crate::progress::Progress;
use crate::tolerances::FAR_RESCALE;
use etde_kernels::normal;

/// Noise standard deviations of the smallest margin `|A| Δ_d − Δ_{d+1}` and
/// of the smallest threshold for the closed form to hold (a return
/// probability below `erfc(10/√2) = 1.5e-23` per step).
pub(crate) const FAR_SIGMAS: f64 = 10.0;

/// Whether the closed form holds along `problem.thresholds` (the last value
/// repeating beyond the list).
pub(crate) fn applies(problem: &EvolutionProblem) -> bool {
    let abs_a = problem.a.abs();
    let sd = problem.noise_var.sqrt();
    let t = &problem.thresholds;
    if !(abs_a > 1.0 && sd.is_finite() && !t.is_empty()) {
        return false;
    }
    let far = t.iter().all(|&x| x >= FAR_SIGMAS * sd);
    let margins = t.windows(2).all(|w| abs_a * w[0] - w[1] >= FAR_SIGMAS * sd);
    let last = t[t.len() - 1];
    far && margins && (abs_a - 1.0) * last >= FAR_SIGMAS * sd
}

/// `|n_{d−1}| − |n_d|`: the never-triggered mass that crosses at step `d`,
/// from `z_{d−1} = Δ_{d−1}/√V_{d−2}` (`None` at `d = 1`: `|n_0| = 1`) and
/// `z = Δ_d/√V_{d−1}` — from the tails `P(|Z| > z)` when they are the small
/// numbers, else from the central masses.
fn crossing(z_prev: Option<f64>, z: f64) -> f64 {
    let tail = tail(z);
    let diff = match z_prev {
        None => tail,
        Some(zp) if tail <= 0.5 => tail - self::tail(zp),
        Some(zp) => mass(zp) - mass(z),
    };
    diff.max(0.0)
}

/// `P(|Z| > z)`, `Z ~ N(0, 1)`.
fn tail(z: f64) -> f64 {
    normal::two_sided_tail(z, 1.0)
}

/// `P(|Z| ≤ z)`.
fn mass(z: f64) -> f64 {
    normal::central_mass(z, 1.0)
}

/// The state after delay `d`, unnormalised. The normalised recursion
/// (`|x_d|/|f_d| = (1 − s) p_γ,d/(1 − s p_γ,d)`) multiplies rounding errors
/// by `(1 − s)/(1 − s p)²` per step, 2.7 for `A = 3`, `s = 0.7`; the
/// unnormalised one only adds positive terms. The masses are stored times
/// `e^{scale}`: when `|f_d|` falls below [`FAR_RESCALE`] everything is
/// multiplied by `1/FAR_RESCALE` (the same factor for every part, so the
/// ratios are untouched). By then `z = Δ/√V` is tiny and the Gaussian is
/// flat on the ball, so the closed forms are linear in `z` and are
/// evaluated at `z e^{scale}` directly (`|n_d| = √(2/π) z` to 1e-17 below
/// `z = 1e-8`).
struct Far {
    /// `V_d` (`+∞` beyond f64; `ln_var` carries it).
    var: f64,
    /// `ln V_d`.
    ln_var: f64,
    /// `(z_d, ln z_d)` with `z_d = Δ_d/√V_{d−1}` of the last step (`None` at `d = 0`).
    prev: Option<(f64, f64)>,
    /// `|n_d| e^{scale}`.
    never: f64,
    /// `|x_d| e^{scale}`.
    triggered: f64,
    /// `∫x² f_d · e^{scale}`.
    second: f64,
    /// The masses' scale (0 until `|f_d|` falls below [`FAR_RESCALE`]).
    scale: f64,
    /// Accumulated return-mass bound.
    bound: f64,
}

/// `z` below which the closed forms are taken linear in `z` (relative
/// error `z²/6`): every rescaled step (`|n_d| < 1e-200` needs `z < 1e-199`).
const LINEAR_Z: f64 = 1e-8;

/// The never-triggered mass, its crossing and the ball's second moment of
/// `G_{d−1}`, times `e^{scale}`: `(|n_d|, |n_{d−1}| − |n_d|, ∫_ball x² G)`.
fn closed_forms(st: &Far, delta: f64, z: f64, ln_z: f64) -> (f64, f64, f64) {
    if st.scale == 0.0 {
        let z_prev = st.prev.map(|p| p.0);
        return (mass(z), crossing(z_prev, z), normal::central_second_moment_z(delta, z));
    }
    debug_assert!(z < LINEAR_Z);
    let k = (2.0 / std::f64::consts::PI).sqrt();
    let zs = (ln_z + st.scale).exp();
    let zs_prev = st.prev.map_or(zs, |p| (p.1 + st.scale).exp());
    (k * zs, (k * (zs_prev - zs)).max(0.0), k * delta * delta * zs / 3.0)
}

/// The evolution along `problem.thresholds` in the far-threshold regime
/// (the caller checked [`applies`]); stopped early when `stop` says so.
pub(crate) fn in_closed_form(
    problem: &EvolutionProblem,
    keep: &DensitySelection,
    stop: &mut dyn FnMut(&EvolutionResult) -> bool,
    progress: &Progress,
) -> Result<EvolutionResult, EtdeError> {
    let (a, q, s) = (problem.a, problem.noise_var, problem.delivery);
    if *keep != DensitySelection::None {
        return Err(EtdeError::Numerics(
            "the far-threshold regime keeps no densities (ask for [output] densities = \"none\")".into(),
        ));
    }
    let d_max = problem.delays();
    let mut res = EvolutionResult {
        p_event: Vec::with_capacity(d_max.min(1 << 16)),
        thresholds: Vec::new(),
        variance_predicted: vec![q],
        variance_bound: vec![q],
        variance_bound_log10: vec![q.log10()],
        mean: vec![0.0],
        densities: Vec::new(),
        density_delays: Vec::new(),
        grid_points: vec![0],
        resolved_radius: vec![f64::INFINITY],
        mass_outside_bound: vec![0.0],
        steps: Vec::new(),
        p_event_relative: Vec::new(),
        stationary_from: None,
        classes: None,
    };
    let mut st = Far {
        var: q,
        ln_var: q.ln(),
        prev: None,
        never: 1.0,
        triggered: 0.0,
        second: q,
        scale: 0.0,
        bound: 0.0,
    };
    for d in 1..=d_max {
        let delta = problem.thresholds[d - 1];
        let next = problem.thresholds.get(d).copied().unwrap_or(delta);
        step(&mut st, &mut res, a, q, s, delta, next, d)?;
        progress.report_or_stop("evolution (closed form, far thresholds): delay", d, Some(d_max))?;
        if stop(&res) {
            break;
        }
    }
    Ok(res)
}

/// Delay `d`: `φ_{d−1} → φ_d` along `Δ_d = delta` (`next` = `Δ_{d+1}`, for
/// the margin), recorded in `res`.
#[allow(clippy::too_many_arguments)]
fn step(
    st: &mut Far,
    res: &mut EvolutionResult,
    a: f64,
    q: f64,
    s: f64,
    delta: f64,
    next: f64,
    d: usize,
) -> Result<(), EtdeError> {
    // Mass and second moment of f_{d−1} beyond and within the ball.
    let mass = st.never + st.triggered;
    // z = Δ_d/√V_{d−1}, through ln V once V exceeds f64 (φ_d itself may
    // be stationary long after: A = 1.2, s = 0.7 keeps Var φ_d ≈ 2298).
    let ln_z = delta.ln() - 0.5 * st.ln_var;
    let z = if st.var.is_finite() { delta / st.var.sqrt() } else { ln_z.exp() };
    let (never, crossing, inside_second) = closed_forms(st, delta, z, ln_z);
    let outside = st.triggered + crossing;
    let p = (outside / mass).min(1.0);
    let undelivered = (1.0 - s) * st.second + s * inside_second;
    // f_d.
    st.never = never;
    st.triggered = (1.0 - s) * outside;
    st.second = a * a * undelivered + q * (st.never + st.triggered);
    st.prev = Some((z, ln_z));
    st.ln_var = super::evolve::ln_bound_next(st.ln_var, a * a, q);
    st.var = a * a * st.var + q;
    st.bound += normal::two_sided_tail(a.abs() * delta - next, q);
    let second = st.second / (st.never + st.triggered);
    let undelivered = undelivered / mass;
    if st.never + st.triggered < FAR_RESCALE {
        st.never /= FAR_RESCALE;
        st.triggered /= FAR_RESCALE;
        st.second /= FAR_RESCALE;
        st.scale -= FAR_RESCALE.ln();
    }
    if !(p.is_finite() && second.is_finite() && undelivered.is_finite()) {
        return Err(EtdeError::Numerics(format!(
            "the closed-form evolution of far thresholds overflowed at d = {d} (Var phi_d = {second:e}); \
             the horizon is too long for this unstable plant"
        )));
    }
    res.p_event.push(p);
    res.p_event_relative.push(true);
    res.thresholds.push(delta);
    res.variance_predicted.push(second);
    res.variance_bound.push(st.var.min(f64::MAX));
    res.variance_bound_log10.push(st.ln_var * std::f64::consts::LOG10_E);
    res.mean.push(0.0);
    res.grid_points.push(0);
    res.resolved_radius.push(a.abs() * delta - FAR_SIGMAS * q.sqrt());
    res.mass_outside_bound.push(st.bound);
    res.steps.push(StepReport {
        p_event: p,
        nodes: 0,
        modes: 0,
        padding: 1,
        clipped: false,
        windowed: false,
        undelivered_second_moment: undelivered,
    });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::scalar::EvolutionParams;

    fn problem(a: f64, delta: f64, s: f64, d: usize) -> EvolutionProblem {
        EvolutionProblem { a, noise_var: 1.0, thresholds: vec![delta; d], delivery: s }
    }

    /// The closed form against the grid engine (FFT steps with the cut by
    /// Gauss–Legendre panels: an independent method) where both hold,
    /// `s = 0.7`, 40 delays through the event probabilities' rise from
    /// below 1e-30 to their limit: `A = 1.5`, `Δ = 25` (margin 12.5 σ) and
    /// `A = 3`, `Δ = 12` (windowed grids; there the normalised recursion
    /// `|x_d|/|f_d|` had amplified rounding to 4e-5 by d = 30).
    #[test]
    fn closed_form_matches_the_grid_engine() {
        for (a, delta, tol) in [(1.5, 25.0, 1e-12), (3.0, 12.0, 1e-11)] {
            let pr = problem(a, delta, 0.7, 40);
            assert!(applies(&pr));
            let mut never = |_: &EvolutionResult| false;
            let off = Progress::off();
            let far = in_closed_form(&pr, &DensitySelection::None, &mut never, &off).unwrap();
            let grid = crate::engine::scalar::evolve::on_grids(
                &pr,
                &EvolutionParams::default(),
                &DensitySelection::None,
                &mut never,
                crate::par::Par::Seq,
                &off,
            )
            .unwrap();
            let (mut dp, mut dv, mut du) = (0.0f64, 0.0f64, 0.0f64);
            for d in 0..40 {
                dp = dp.max((far.p_event[d] - grid.p_event[d]).abs());
                let v = far.variance_predicted[d + 1];
                dv = dv.max((v / grid.variance_predicted[d + 1] - 1.0).abs());
                let u = far.steps[d].undelivered_second_moment;
                du = du.max((u / grid.steps[d].undelivered_second_moment - 1.0).abs());
            }
            assert!(far.p_event[39] > 0.1 && far.p_event[0] < 1e-30, "{:?}", far.p_event);
            assert!(
                dp < tol && dv < tol && du < tol,
                "A = {a}: p {dp:e}, variance {dv:e}, undelivered {du:e}"
            );
        }
    }

    /// Against the slow, obvious formula: with no returns, the first event
    /// comes at `T = t` with `P(T > t) = S_t = P(|G_{t−1}| ≤ Δ)`, and every
    /// later period attempts, so `p_γ,d = Σ_{t≤d} P(T=t)(1−s)^{d−t} /
    /// [S_{d−1} + Σ_{t<d} P(T=t)(1−s)^{d−t}]`. Values: that sum in mpmath at
    /// 50 digits, `A = 3`, `Δ = 12`, `s = 0.7`.
    #[test]
    fn closed_form_matches_the_direct_sum() {
        let pr = problem(3.0, 12.0, 0.7, 30);
        let mut never = |_: &EvolutionResult| false;
        let r = in_closed_form(&pr, &DensitySelection::None, &mut never, &Progress::off()).unwrap();
        for (d, want) in [
            (6, 0.833_356_112_106_948_2),
            (11, 0.917_636_440_644_598),
            (21, 0.944_168_884_947_946_4),
            (30, 0.949_503_416_231_996_2),
        ] {
            let got = r.p_event[d - 1];
            assert!((got / want - 1.0).abs() < 1e-14, "d = {d}: {got:.17e} vs {want:.17e}");
        }
    }

    /// Horizons beyond the range of f64: `V_d` overflows (A = 1.2 at
    /// d ≈ 1946, A = 3 at d ≈ 323) and the masses fall below 1e-308 (A = 3
    /// at d ≈ 646) while `φ_d` is stationary. Limits in closed form: with
    /// `s = 1`, `Var φ_∞ = A² Δ²/3 + Σw` (the ball's flat Gaussian pushed)
    /// and `p_∞ = 1 − 1/|A|`; `A = 1.2`, `s = 0.7`: `p_∞ = 5/21` (the fixed
    /// point of the never-triggered and the triggered shares).
    #[test]
    fn long_horizons_pass_the_limits_of_f64() {
        let mut never = |_: &EvolutionResult| false;
        let off = Progress::off();
        let r = in_closed_form(&problem(3.0, 12.0, 1.0, 1500), &DensitySelection::None, &mut never, &off)
            .unwrap();
        let v = r.variance_predicted[1500];
        assert!((v / (9.0 * 144.0 / 3.0 + 1.0) - 1.0).abs() < 1e-12, "Var = {v}");
        assert!((r.p_event[1499] * 1.5 - 1.0).abs() < 1e-12, "p = {}", r.p_event[1499]);
        let r = in_closed_form(&problem(1.2, 60.0, 0.7, 2500), &DensitySelection::None, &mut never, &off)
            .unwrap();
        assert!((r.p_event[2499] * 21.0 / 5.0 - 1.0).abs() < 1e-12, "p = {}", r.p_event[2499]);
        let (early, late) = (r.variance_predicted[400], r.variance_predicted[2500]);
        assert!((late / early - 1.0).abs() < 1e-12 && late > 2298.0 && late < 2299.0, "{early} {late}");
        let u = r.steps[2499].undelivered_second_moment;
        assert!((u / r.steps[399].undelivered_second_moment - 1.0).abs() < 1e-12, "{u}");
    }

    /// Below the margins the grid keeps the job: `A = 1.2` needs `Δ ≥ 50`
    /// (50 itself rounds below),
    /// stable plants never enter, and a threshold list whose next value
    /// jumps beyond `|A| Δ_d − 10σ` stays on grids.
    #[test]
    fn applies_only_where_paths_cannot_return() {
        assert!(applies(&problem(1.2, 50.001, 0.7, 3)));
        assert!(!applies(&problem(1.2, 49.9, 0.7, 3)));
        assert!(!applies(&problem(0.9, 1e6, 0.7, 3)));
        assert!(!applies(&problem(-1.0, 1e6, 1.0, 3)));
        assert!(applies(&problem(-3.0, 10.0, 1.0, 3)));
        assert!(!applies(&problem(3.0, 9.9, 1.0, 3)));
        let mut jump = problem(2.0, 20.0, 1.0, 3);
        jump.thresholds[1] = 31.0;
        assert!(!applies(&jump));
    }

    /// Exact at `s = 1`, `A = 2`, `Δ = 10`: the first event probability is
    /// the free tail `P(|N(0,1)| > 10) = 1.5239706e-23` (the kernels' check
    /// value), and with every attempt delivered `φ_d` is the free Gaussian
    /// on the ball, so `p_γ,2 = P(|N(0,5)| > 10 | |N(0,1)| ≤ 10)`.
    #[test]
    fn first_probabilities_are_the_free_tails() {
        let pr = problem(2.0, 10.0, 1.0, 3);
        let mut never = |_: &EvolutionResult| false;
        let r = in_closed_form(&pr, &DensitySelection::None, &mut never, &Progress::off()).unwrap();
        assert!((r.p_event[0] / 1.523_970_604_832_105e-23 - 1.0).abs() < 1e-12, "{}", r.p_event[0]);
        let t1 = libm::erfc(10.0 / 2f64.sqrt());
        let t2 = libm::erfc(10.0 / 10f64.sqrt());
        let want = (t2 - t1) / (1.0 - t1);
        assert!((r.p_event[1] / want - 1.0).abs() < 1e-13, "{} vs {want}", r.p_event[1]);
    }
}
