//! The evolution `φ_0 → φ_1 → … → φ_D` for a scalar plant.

use super::horizon::{HorizonEstimate, HorizonMonitor};
use super::params::EvolutionParams;
use super::step::{Density1, StepReport, StepSpec, Stepper};
use super::tail::{TailMixture, SMALL_P};
use super::window::Window;
use crate::error::{invalid, EtdeError};
use crate::par::Par;
use crate::progress::Progress;
use etde_kernels::normal;

/// A scalar evolution problem: plant `x⁺ = A x + w`, `w ~ N(0, Σw)`,
/// thresholds `Δ_1..Δ_D` and a fixed delivery probability `s`.
#[derive(Debug, Clone, PartialEq)]
pub struct EvolutionProblem {
    /// `A` (any finite real; `0` allowed).
    pub a: f64,
    /// `Σw > 0`.
    pub noise_var: f64,
    /// `Δ_d`, `d = 1..=D` (index `d − 1`).
    pub thresholds: Vec<f64>,
    /// `s ∈ (0, 1]`.
    pub delivery: f64,
}

impl EvolutionProblem {
    /// Check every field; errors name the job key.
    pub fn validate(&self) -> Result<(), EtdeError> {
        if !self.a.is_finite() {
            return Err(invalid("system.A", self.a, "a finite number"));
        }
        if !(self.noise_var.is_finite() && self.noise_var > 0.0) {
            return Err(invalid("system.noise_cov", self.noise_var, "a finite number > 0"));
        }
        if self.thresholds.is_empty() {
            return Err(invalid("thresholds.delays", 0, "an integer ≥ 1"));
        }
        for (i, &t) in self.thresholds.iter().enumerate() {
            if !(t.is_finite() && t > 0.0) {
                return Err(invalid(
                    &format!("thresholds.values[{i}] (Δ_{})", i + 1),
                    t,
                    "a finite number > 0",
                ));
            }
        }
        if !(self.delivery.is_finite() && self.delivery > 0.0 && self.delivery <= 1.0) {
            return Err(invalid("delivery probability s", self.delivery, "a number in (0, 1]"));
        }
        Ok(())
    }

    /// Number of delays `D`.
    pub fn delays(&self) -> usize {
        self.thresholds.len()
    }
}

/// Which densities `φ_d` an evolution keeps (the others are stepped
/// through and dropped, so long horizons stay within memory).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum DensitySelection {
    /// Every `d = 0..=D`.
    #[default]
    All,
    /// None.
    None,
    /// `d = 0..=k`.
    UpTo(usize),
    /// The listed delays.
    List(Vec<usize>),
}

impl DensitySelection {
    /// Whether `φ_d` is kept.
    pub fn keeps(&self, d: usize) -> bool {
        match self {
            Self::All => true,
            Self::None => false,
            Self::UpTo(k) => d <= *k,
            Self::List(l) => l.contains(&d),
        }
    }
}

/// Everything the evolution computes, index `d` as documented per field.
#[derive(Debug, Clone)]
pub struct EvolutionResult {
    /// `p_γ,d`, `d = 1..=D` (index `d − 1`).
    pub p_event: Vec<f64>,
    /// `Δ_d` used, `d = 1..=D` (index `d − 1`).
    pub thresholds: Vec<f64>,
    /// `Var φ_d`, `d = 0..=D`.
    pub variance_predicted: Vec<f64>,
    /// `P̂_d`, `d = 0..=D`, saturated at `f64::MAX` where it exceeds the
    /// range of f64 (`variance_bound_log10` holds the exact values).
    pub variance_bound: Vec<f64>,
    /// `log10 tr P̂_d`, `d = 0..=D`: finite where `P̂_d` exceeds f64 (there
    /// `variance_bound` holds `f64::MAX`, saturated).
    pub variance_bound_log10: Vec<f64>,
    /// `∫ x φ_d`, `d = 0..=D`.
    pub mean: Vec<f64>,
    /// The kept densities `φ_d` on their grids, in increasing `d`
    /// ([`Self::density_delays`] says which; all `d = 0..=D` by default).
    pub densities: Vec<Density1>,
    /// The delay `d` of each entry of `densities`.
    pub density_delays: Vec<usize>,
    /// Grid points of `φ_d`, `d = 0..=D`.
    pub grid_points: Vec<usize>,
    /// Radius up to which `φ_d`'s samples are the density, `d = 0..=D` (the
    /// grid half-width, or the resolved window for long horizons).
    pub resolved_radius: Vec<f64>,
    /// Error bound from what the grid does not hold, `d = 0..=D`: on a full
    /// grid the mass of `φ_d` outside its cell (`erfc(L_d / √(2 P̂_d))`, by
    /// majorization, Lemma 3); on a windowed grid the accumulated bound on
    /// what the far part leaks back into the window (`erfc(c/√2)` per step).
    pub mass_outside_bound: Vec<f64>,
    /// Per-step diagnostics, `d = 1..=D`.
    pub steps: Vec<StepReport>,
    /// Whether `p_event[d − 1]` came from the Gaussian-mixture tail (relative
    /// accuracy; used below [`super::tail::SMALL_P`]), `d = 1..=D`.
    pub p_event_relative: Vec<bool>,
    /// The delay from which the evolution was stationary and the remaining
    /// delays were filled with its last step (`None`: every step computed).
    /// Stationary: the inputs (thresholds or targets) constant from there
    /// on, and the grid size, `p_γ,d`, `Var φ_d` and the mean equal to
    /// `STATIONARY_REL` to their values one step (or two, for windowed
    /// grids alternating between two sizes) before, over
    /// `STATIONARY_STEPS` steps in a row.
    pub stationary_from: Option<usize>,
    /// The class table of an evolution by failure-run class (a delivery
    /// law `s_k`, `classes.rs`); `None` for one delivery probability.
    pub classes: Option<Box<super::law::ClassTable>>,
}

/// Steps in a row without change after which an evolution counts as
/// stationary.
pub(crate) const STATIONARY_STEPS: usize = 8;

/// Relative change per step below which a quantity counts as unchanged
/// (16 ε: rounding of one FFT step).
pub(crate) const STATIONARY_REL: f64 = 16.0 * f64::EPSILON;

/// The first delay `d` (1-based) from which `inputs[d − 1..]` are all equal,
/// bit for bit (the last value repeats beyond the list).
pub(crate) fn constant_from(inputs: &[f64]) -> usize {
    let Some(&last) = inputs.last() else { return 1 };
    let same = inputs.iter().rev().take_while(|v| v.to_bits() == last.to_bits()).count();
    inputs.len() - same + 1
}

/// Whether the last [`STATIONARY_STEPS`] steps of `res` repeat with period
/// `period` (1: a fixed point; 2: windowed grids that alternate between two
/// sizes): every quantity equal, to rounding, to its value `period` steps
/// before, on the same grid size with the same threshold.
fn is_stationary(res: &EvolutionResult, period: usize) -> bool {
    let d = res.p_event.len();
    if d < STATIONARY_STEPS + period {
        return false;
    }
    let same = |x: f64, y: f64, scale: f64| (x - y).abs() <= STATIONARY_REL * scale;
    (d - STATIONARY_STEPS..d).all(|k| {
        let (v, j) = (res.variance_predicted[k + 1], k - period);
        res.thresholds[k].to_bits() == res.thresholds[j].to_bits()
            && res.grid_points[k + 1] == res.grid_points[j + 1]
            && same(res.p_event[k], res.p_event[j], res.p_event[k])
            && same(v, res.variance_predicted[j + 1], v)
            && same(res.mean[k + 1], res.mean[j + 1], v.sqrt())
            && res.steps[k].windowed == res.steps[j].windowed
            && res.p_event_relative[k] == res.p_event_relative[j]
    })
}

impl EvolutionResult {
    /// Number of delays `D`.
    pub fn delays(&self) -> usize {
        self.p_event.len()
    }

    /// `s̄_d`, `d = 1..=D`: the delivery probability of the events at each
    /// delay (`s` for every `d` without a class table).
    pub fn deliveries(&self, s: f64) -> Vec<f64> {
        match &self.classes {
            Some(t) => t.delivery.clone(),
            None => vec![s; self.delays()],
        }
    }

    /// `π(I,d)` of the evolution: the events at delay `d` delivered with
    /// probability `s` (or the class table's `s̄_d`).
    pub fn idle(&self, s: f64) -> crate::engine::markov::IdleDistribution {
        match &self.classes {
            Some(t) => crate::engine::markov::idle_distribution_by_delay(&self.p_event, &t.delivery),
            None => crate::engine::markov::idle_distribution(&self.p_event, s),
        }
    }

    /// The horizon monitor replayed over the evolution (delivery `s`, or the
    /// class table's `s̄_d`).
    pub(crate) fn horizon_monitor(
        &self,
        s: f64,
        policy_limit: Option<f64>,
    ) -> super::horizon::HorizonMonitor {
        match &self.classes {
            Some(t) => super::horizon::HorizonMonitor::replay_by_delay(
                &t.delivery,
                &self.p_event,
                &self.variance_predicted,
                policy_limit,
            ),
            None => super::horizon::HorizonMonitor::replay(
                s,
                &self.p_event,
                &self.variance_predicted,
                policy_limit,
            ),
        }
    }

    /// `φ_d`, when kept.
    pub fn density(&self, d: usize) -> Option<&Density1> {
        self.density_delays.iter().position(|&k| k == d).map(|i| &self.densities[i])
    }
}

/// The evolution along `problem.thresholds` (`D` = their count), stopped
/// early when `stop` says so (`delays = "auto"`).
pub(crate) fn on_grids(
    problem: &EvolutionProblem,
    params: &EvolutionParams,
    keep: &DensitySelection,
    stop: &mut dyn FnMut(&EvolutionResult) -> bool,
    par: Par,
    progress: &Progress,
) -> Result<EvolutionResult, EtdeError> {
    problem.validate()?;
    let given = &problem.thresholds;
    let hint = crate::reduce::max_nan(given.iter().copied());
    let rule = |d: usize, _: &Density1, _: &mut Stepper, _: &TailMixture| Ok(given[d - 1]);
    let inputs = Inputs { delta_hint: hint, constant_from: constant_from(given), par };
    evolve_with_rule(problem, params, keep, inputs, rule, stop, progress)
}

/// Shortest horizon `delays = "auto"` picks (the successive-change
/// estimate needs a few values).
pub(crate) const MIN_AUTO_DELAYS: usize = 4;

/// The stop rule of `delays = "auto"`: feed each step to a horizon monitor
/// and stop once the horizon error is below `numerics.horizon_tol`, after
/// at least `min_delays` steps.
pub(crate) fn auto_stop(
    delivery: f64,
    noise_var: f64,
    policy_limit: Option<f64>,
    min_delays: usize,
    tol: f64,
) -> (HorizonMonitor, impl FnMut(&mut HorizonMonitor, &EvolutionResult) -> bool) {
    let mon = HorizonMonitor::new(delivery, noise_var, policy_limit);
    let rule = move |m: &mut HorizonMonitor, r: &EvolutionResult| {
        let d = r.delays();
        m.push(r.p_event[d - 1], r.variance_predicted[d]);
        if d < min_delays {
            return false;
        }
        // Once the evolution repeats its last step nothing will change: a
        // zero event rate stays zero (the caller reports the chain's lack
        // of a steady state), and the rules below would wait for nothing.
        if r.stationary_from.is_some() {
            return r.p_event[d - 1] < f64::MIN_POSITIVE || m.settled(tol);
        }
        // Not right after a step clipped to the grid cell (p_γ,d known only
        // to the bound on the mass outside it). Where p_γ,d is resolved
        // (relatively accurate, or above the grid's absolute rounding level)
        // neither while the events have not started (a far threshold's
        // first p_γ,d underflow: π(I,0) is 0 only until they do) nor while
        // most of the idle chain lies beyond the horizon and p_γ,d is still
        // rising steeply (by orders of magnitude per delay before a far
        // threshold's events). An unresolved p_γ,d (a stable plant whose
        // events are rarer than rounding) decides as before.
        let p = r.p_event[d - 1];
        let relative = r.p_event_relative.get(d - 1).copied().unwrap_or(false);
        let clipped = r.steps.last().is_some_and(|s| s.clipped);
        // A subnormal p_γ,d (1.5e-323 before a far threshold's events) is
        // zero for the idle chain: its geometric tail overflows.
        let waiting = (relative && p < f64::MIN_POSITIVE)
            || ((relative || p > crate::tolerances::AUTO_P_RESOLVED) && m.transient());
        if clipped || waiting {
            return false;
        }
        m.settled(tol)
    };
    (mon, rule)
}

/// Warn when `delays = "auto"` stopped at `numerics.max_delays` before the
/// horizon tolerance was met.
pub(crate) fn warn_unsettled(est: &HorizonEstimate, params: &EvolutionParams) {
    let ev_err = est.expected_variance.map_or(0.0, |v| v.error / v.value.abs());
    if est.reliability.error > params.horizon_tol || ev_err > params.horizon_tol {
        tracing::warn!(
            delays = est.delays,
            reliability_error = est.reliability.error,
            expected_variance_relative_error = ev_err,
            "delays = \"auto\" reached numerics.max_delays = {} before numerics.horizon_tol = {:e}; \
             the horizon error estimates say how far off the results are",
            params.max_delays,
            params.horizon_tol
        );
    }
}

/// `ln P̂_d` from `ln P̂_{d−1}` for `P̂_d = A² P̂_{d−1} + Σw`, in logs so
/// that it stays finite where `P̂_d` itself exceeds f64 (`|A| = 2` beyond
/// `d = 511`, windowed horizons of 10⁴ delays).
pub(crate) fn ln_bound_next(ln_prev: f64, a2: f64, noise_var: f64) -> f64 {
    if a2 == 0.0 {
        return noise_var.ln();
    }
    // ln(A² e^L + q) = ln A² + L + ln(1 + q e^{−L}/A²).
    let rest = (noise_var.ln() - ln_prev - a2.ln()).exp();
    if rest.is_finite() {
        a2.ln() + ln_prev + rest.ln_1p()
    } else {
        noise_var.ln() + (a2.ln() + ln_prev - noise_var.ln()).exp().ln_1p()
    }
}

/// Estimated multiply-adds of the costliest cut transform over `d = 1..=D` (each
/// step evaluates `Ψ` at every retained mode from every Gauss–Legendre node
/// on `[−Δ, Δ]`, whose count grows like `(1 + |A|) Δ ω_cut`; the modes grow
/// like `L_d ω_cut` with `L_d ∝ |A|^d`): the cost that makes large `|A|`
/// slow. `delta_hint` is the largest given threshold (0 for targets: then a
/// Gaussian-quantile guess of 8σ of the bound).
fn cut_work(
    problem: &EvolutionProblem,
    params: &EvolutionParams,
    omega_cut: f64,
    cap: f64,
    delta_hint: f64,
) -> f64 {
    let (a2, abs_a) = (problem.a * problem.a, problem.a.abs());
    // One step's work from the predicted variances before and after it.
    let step_work = |p_before: f64, p_after: f64| {
        let half_width = (params.domain_sigmas * p_before.sqrt()).min(cap);
        let delta = if delta_hint > 0.0 { delta_hint } else { 8.0 * p_before.sqrt() }.min(half_width);
        let next_half_width =
            (params.domain_sigmas * p_after.sqrt()).min(cap).max(abs_a * half_width.min(cap));
        let nodes =
            (2.0 * delta * (1.0 + abs_a) * omega_cut / params.panel_phase).ceil() * params.panel_nodes as f64;
        let modes = omega_cut * next_half_width / std::f64::consts::PI;
        nodes * modes
    };
    if a2 >= 1.0 {
        // The variances never fall, and the step's work is nondecreasing in
        // both: the last step's is the largest (auto horizons run this over
        // `numerics.max_delays` steps per evolution, so only the variances
        // are iterated). A huge estimate takes the loop below, which stops
        // at the first step beyond 1e30 and prints that one.
        let (mut before, mut after) = (problem.noise_var, problem.noise_var);
        for _ in 1..=problem.delays() {
            before = after;
            after = a2 * after + problem.noise_var;
        }
        let work = step_work(before, after);
        if work.is_finite() && work <= 1e30 {
            return work;
        }
    }
    let mut p_hat = problem.noise_var;
    let mut work = 0.0;
    for _ in 1..=problem.delays() {
        let before = p_hat;
        p_hat = a2 * p_hat + problem.noise_var;
        work = f64::max(work, step_work(before, p_hat));
        if !work.is_finite() || work > 1e30 {
            break;
        }
    }
    work
}

/// Estimated multiply-adds of the cut transforms of a class-resolved
/// evolution with `classes` classes along `problem.thresholds` (their
/// largest value for every step; the costliest step times the steps).
pub(crate) fn class_evolution_work(
    problem: &EvolutionProblem,
    params: &EvolutionParams,
    classes: usize,
) -> f64 {
    let Ok(stepper) = Stepper::new(*params, problem.noise_var) else { return f64::INFINITY };
    let hint = crate::reduce::max_nan(problem.thresholds.iter().copied());
    let window = Window::new(problem.a.abs(), problem.noise_var, hint, stepper.omega_cut(), params);
    let cap = window.map_or(f64::INFINITY, |w| w.half_width());
    cut_work(problem, params, stepper.omega_cut(), cap, hint) * problem.delays() as f64 * classes as f64
}

/// Whether the grids can start along `problem.thresholds`: the window they
/// need and the cut work of the costliest step within bounds (the checks
/// of the evolution's start, without the evolution).
pub(crate) fn grid_admits(problem: &EvolutionProblem, params: &EvolutionParams) -> bool {
    let Ok(stepper) = Stepper::new(*params, problem.noise_var) else { return false };
    let hint = crate::reduce::max_nan(problem.thresholds.iter().copied());
    let window = Window::new(problem.a.abs(), problem.noise_var, hint, stepper.omega_cut(), params);
    let cap = window.map_or(f64::INFINITY, |w| w.half_width());
    check_cut_work(problem, params, stepper.omega_cut(), cap, hint).is_ok()
}

/// Refuse, before the first step, an evolution whose cut transforms (with
/// the refined twin run's) would take more than about ten seconds
/// ([`crate::tolerances::MAX_CUT_WORK`] multiply-adds): `|A| ≳ 250` with
/// `D = 2`, `|A| ≳ 40` with `D = 3`.
pub(crate) fn check_cut_work(
    problem: &EvolutionProblem,
    params: &EvolutionParams,
    omega_cut: f64,
    cap: f64,
    delta_hint: f64,
) -> Result<(), EtdeError> {
    let work = cut_work(problem, params, omega_cut, cap, delta_hint);
    tracing::debug!(work, "estimated cut-transform work");
    // An infinite estimate is a grid beyond numerics.max_points: refused there.
    if work.is_finite() && work > crate::tolerances::MAX_CUT_WORK {
        let a = crate::error::short(problem.a.abs());
        return Err(invalid(
            "system.A",
            problem.a,
            &format!(
                "with thresholds.delays = {} the grid engine needs about {work:.1e} operations for one step's cut \
                 transforms (the work grows like |A|^(D+1); at most {:.0e}, about ten seconds): |A| = {a} per \
                 period spreads the error {a}-fold per step. Sample faster (a smaller |A| per period), or shorten \
                 thresholds.delays",
                problem.delays(),
                crate::tolerances::MAX_CUT_WORK,
            ),
        ));
    }
    Ok(())
}

/// Bytes of one kept density of `n` points (values, plus the grid it
/// implies when written).
fn density_bytes(n: usize) -> u64 {
    16 * n as u64
}

/// What the evolution loop knows of its rule's inputs in advance.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Inputs {
    /// The largest threshold (it sizes the long-horizon window; 0 when
    /// unknown).
    pub(crate) delta_hint: f64,
    /// The delay from which the inputs no longer change.
    pub(crate) constant_from: usize,
    /// Threads a step's kernels may split over ([`Stepper::with_par`]).
    pub(crate) par: Par,
}

/// The evolution loop, with `rule(d, φ_{d−1}, stepper, mixture)` choosing `Δ_d`
/// (given values, or a root-find for a target event probability), for
/// `d = 1..=D` with `D = problem.delays()`, or fewer when `stop` (called
/// after each step with the result so far, densities excepted) says so.
/// `delta_hint` is the largest threshold known in advance (it sizes the
/// long-horizon window; 0 when unknown). From delay `constant_from` on the
/// rule's inputs do not change: once the evolution is stationary there
/// ([`is_stationary`]) the remaining delays repeat its last step (recorded
/// in `stationary_from`), so long horizons of settled loops cost what their
/// transient costs.
pub(crate) fn evolve_with_rule(
    problem: &EvolutionProblem,
    params: &EvolutionParams,
    keep: &DensitySelection,
    inputs: Inputs,
    mut rule: impl FnMut(usize, &Density1, &mut Stepper, &TailMixture) -> Result<f64, EtdeError>,
    stop: &mut dyn FnMut(&EvolutionResult) -> bool,
    progress: &Progress,
) -> Result<EvolutionResult, EtdeError> {
    let Inputs { delta_hint, constant_from, par } = inputs;
    let d_max = problem.delays();
    let mut run = GridRun::start(problem, params, keep, delta_hint, par)?;
    for d in 1..=d_max {
        run.step(d, &mut rule)?;
        progress.report_or_stop("evolution (base and refined runs side by side): delay", d, Some(d_max))?;
        if stop(&run.res) {
            break;
        }
        let period = run.stationary_period();
        if let (true, Some(period)) = (d < d_max && d >= constant_from, period) {
            run.repeat(d, period, stop, progress)?;
            break;
        }
    }
    Ok(run.finish())
}

/// The first grid's half-width: `c √Σw`, or with `|A| > 1` wide enough
/// that the grid's growth by `|A|` per step never needs padding (up to the
/// window's half-width `cap`, which stops the growth).
pub(crate) fn initial_half_width(problem: &EvolutionProblem, params: &EvolutionParams, cap: f64) -> f64 {
    let a2 = problem.a * problem.a;
    let abs_a = problem.a.abs();
    let need_of = |p_hat: f64| (params.domain_sigmas * p_hat.sqrt()).min(cap);
    let mut l0 = need_of(problem.noise_var);
    if abs_a > 1.0 {
        let (mut p_hat, mut scale) = (problem.noise_var, 1.0);
        for _ in 1..=problem.delays() {
            p_hat = a2 * p_hat + problem.noise_var;
            scale *= abs_a;
            let need = need_of(p_hat);
            l0 = l0.max(need / scale);
            if need >= cap || !scale.is_finite() {
                break;
            }
        }
    }
    l0
}

/// The result at `d = 0` (`φ_0 = first`), with room for `delays` more.
pub(crate) fn empty_result(first: &Density1, noise_var: f64, delays: usize) -> EvolutionResult {
    EvolutionResult {
        p_event: Vec::with_capacity(delays.min(1 << 16)),
        thresholds: Vec::new(),
        variance_predicted: vec![first.variance()],
        variance_bound: vec![noise_var],
        variance_bound_log10: vec![noise_var.log10()],
        mean: vec![first.mean],
        densities: Vec::new(),
        density_delays: Vec::new(),
        grid_points: vec![first.grid.n()],
        resolved_radius: vec![first.resolved_radius()],
        mass_outside_bound: vec![normal::two_sided_tail(first.grid.half_width(), noise_var)],
        steps: Vec::new(),
        p_event_relative: Vec::new(),
        stationary_from: None,
        classes: None,
    }
}

/// The densities kept so far and their memory.
#[derive(Debug)]
struct Keeper<'a> {
    keep: &'a DensitySelection,
    max_memory: u64,
    bytes: u64,
}

impl Keeper<'_> {
    /// Keep `φ_d` in `res` when the selection asks for it, within
    /// `numerics.max_memory`.
    fn keep(&mut self, d: usize, den: &Density1, res: &mut EvolutionResult) -> Result<(), EtdeError> {
        if self.keep.keeps(d) {
            self.bytes += density_bytes(den.grid.n());
            if self.bytes > self.max_memory {
                return Err(EtdeError::Limit {
                    key: "numerics.max_memory".into(),
                    needed: self.bytes as f64,
                    limit: self.max_memory as f64,
                    msg: format!(
                        "keeping the densities phi_0..phi_{d} needs more than numerics.max_memory = {} bytes; \
                         choose fewer with [output] densities (e.g. \"none\" or [0, 1, 2]) or raise numerics.max_memory",
                        self.max_memory
                    ),
                });
            }
            res.densities.push(den.clone());
            res.density_delays.push(d);
        }
        Ok(())
    }
}

/// The evolution loop's state after delay `d`: the result so far, `φ_d`
/// (and `φ_{d−1}`), the bound `P̂_d` and the error-bound bookkeeping.
struct GridRun<'a> {
    problem: &'a EvolutionProblem,
    a2: f64,
    /// `c` of the grid's half-width `c √P̂_d`.
    sigmas: f64,
    window: Option<Window>,
    /// The window's half-width (infinite without one).
    cap: f64,
    stepper: Stepper,
    mixture: TailMixture,
    keeper: Keeper<'a>,
    res: EvolutionResult,
    current: Density1,
    previous: Option<Density1>,
    p_hat: f64,
    ln_p_hat: f64,
    leak_acc: f64,
    full_bound: f64,
    clipped: usize,
}

impl<'a> GridRun<'a> {
    /// The state at `d = 0`: `φ_0` on a grid wide enough for the horizon.
    fn start(
        problem: &'a EvolutionProblem,
        params: &EvolutionParams,
        keep: &'a DensitySelection,
        delta_hint: f64,
        par: Par,
    ) -> Result<Self, EtdeError> {
        let a2 = problem.a * problem.a;
        let abs_a = problem.a.abs();
        let stepper = Stepper::new(*params, problem.noise_var)?.with_par(par);
        let window = Window::new(abs_a, problem.noise_var, delta_hint, stepper.omega_cut(), params);
        let cap = window.map_or(f64::INFINITY, |w| w.half_width());
        check_cut_work(problem, params, stepper.omega_cut(), cap, delta_hint)?;
        let first = stepper.initial(initial_half_width(problem, params, cap))?;
        let mut res = empty_result(&first, problem.noise_var, problem.delays());
        let mixture = TailMixture::new(problem.a, problem.noise_var);
        let mut keeper = Keeper { keep, max_memory: params.max_memory, bytes: 0 };
        keeper.keep(0, &first, &mut res)?;
        Ok(Self {
            problem,
            a2,
            sigmas: params.domain_sigmas,
            window,
            cap,
            stepper,
            mixture,
            keeper,
            res,
            current: first,
            previous: None,
            p_hat: problem.noise_var,
            ln_p_hat: problem.noise_var.ln(),
            leak_acc: 0.0,
            full_bound: 0.0,
            clipped: 0,
        })
    }

    /// `P̂_d` and `ln P̂_d` from their values at `d − 1`.
    fn advance_bound(&mut self) {
        self.p_hat = self.a2 * self.p_hat + self.problem.noise_var;
        self.ln_p_hat = ln_bound_next(self.ln_p_hat, self.a2, self.problem.noise_var);
    }

    /// Delay `d`: `Δ_d` from the rule, the step `φ_{d−1} → φ_d`, the
    /// mixture's step and the bound, recorded in the result.
    fn step(
        &mut self,
        d: usize,
        rule: &mut impl FnMut(usize, &Density1, &mut Stepper, &TailMixture) -> Result<f64, EtdeError>,
    ) -> Result<(), EtdeError> {
        let problem = self.problem;
        let delta = rule(d, &self.current, &mut self.stepper, &self.mixture)?;
        self.advance_bound();
        let spec = StepSpec {
            a: problem.a,
            delta,
            delivery: problem.delivery,
            min_half_width: (self.sigmas * self.p_hat.sqrt()).min(self.cap),
            window: self.window,
        };
        let (next, report) = self.stepper.step(&self.current, &spec)?;
        tracing::debug!(d, n = next.grid.n(), modes = report.modes, nodes = report.nodes, "step");
        if !report.p_event.is_finite() || !next.second_moment.is_finite() {
            return Err(EtdeError::Numerics(format!("non-finite p_event or moment at d = {d}")));
        }
        self.clipped += usize::from(report.clipped);
        // Small event probabilities from the mixture (relative accuracy),
        // then the mixture moves on to φ_d.
        let relative = report.p_event < SMALL_P && self.mixture.enabled();
        let p_event = if relative { self.mixture.tail(delta) } else { report.p_event };
        if report.clipped {
            self.mixture.disable("a threshold beyond the grid was clipped");
        }
        {
            let (nodes, weights, phi) = self.stepper.last_cut();
            let coefficients = self.mixture.cut_coefficients(nodes, weights, phi);
            let c_in = 1.0 / (1.0 - report.p_event * problem.delivery);
            let c_out = (1.0 - problem.delivery) * c_in;
            self.mixture.advance(c_out, problem.delivery * c_in, nodes, coefficients);
        }
        let bound = match (next.resolved, self.window) {
            (Some(_), Some(w)) => {
                // The aliasing bound of the last full grid, plus what the far
                // part can leak back in each windowed step.
                self.leak_acc += w.leak_per_step();
                self.full_bound + self.leak_acc
            }
            _ => {
                self.full_bound = normal::two_sided_tail(next.grid.half_width(), self.p_hat);
                self.full_bound
            }
        };
        let res = &mut self.res;
        res.p_event.push(p_event);
        res.p_event_relative.push(relative);
        res.thresholds.push(delta);
        res.variance_predicted.push(next.variance());
        res.variance_bound.push(self.p_hat.min(f64::MAX));
        res.variance_bound_log10.push(self.ln_p_hat * std::f64::consts::LOG10_E);
        res.mean.push(next.mean);
        res.grid_points.push(next.grid.n());
        res.resolved_radius.push(next.resolved_radius());
        res.mass_outside_bound.push(bound);
        res.steps.push(report);
        self.keeper.keep(d, &next, res)?;
        self.previous.replace(std::mem::replace(&mut self.current, next));
        Ok(())
    }

    /// The period (1 or 2) over which the evolution is stationary, if it is.
    fn stationary_period(&self) -> Option<usize> {
        if is_stationary(&self.res, 1) {
            Some(1)
        } else if is_stationary(&self.res, 2) {
            Some(2)
        } else {
            None
        }
    }

    /// Stationary after delay `d`: repeat the last `period` steps for
    /// `d + 1..=D` (the bound and the leak bookkeeping go on by their
    /// recursions), until `stop` says so.
    fn repeat(
        &mut self,
        d: usize,
        period: usize,
        stop: &mut dyn FnMut(&EvolutionResult) -> bool,
        progress: &Progress,
    ) -> Result<(), EtdeError> {
        let d_max = self.problem.delays();
        self.res.stationary_from = Some(d + 1);
        let radius = self.res.resolved_radius[d + 1 - period..].iter().copied().fold(f64::INFINITY, f64::min);
        for dd in d + 1..=d_max {
            let (k, j) = (dd - period, dd - period - 1);
            self.advance_bound();
            let bound = match (self.current.resolved, self.window) {
                (Some(_), Some(w)) => {
                    self.leak_acc += w.leak_per_step();
                    self.full_bound + self.leak_acc
                }
                // The smaller cell of the cycle: the larger (safe) bound.
                _ => normal::two_sided_tail(radius, self.p_hat),
            };
            let res = &mut self.res;
            res.p_event.push(res.p_event[j]);
            res.p_event_relative.push(res.p_event_relative[j]);
            res.thresholds.push(res.thresholds[j]);
            res.variance_predicted.push(res.variance_predicted[k]);
            res.variance_bound.push(self.p_hat.min(f64::MAX));
            res.variance_bound_log10.push(self.ln_p_hat * std::f64::consts::LOG10_E);
            res.mean.push(res.mean[k]);
            res.grid_points.push(res.grid_points[k]);
            res.resolved_radius.push(res.resolved_radius[k]);
            res.mass_outside_bound.push(bound);
            res.steps.push(res.steps[j]);
            let density =
                if (dd - d).is_multiple_of(period) { Some(&self.current) } else { self.previous.as_ref() };
            if let Some(den) = density {
                self.keeper.keep(dd, den, res)?;
            }
            if dd.is_multiple_of(4096) {
                progress.report_or_stop(
                    "evolution (stationary: repeating the last step): delay",
                    dd,
                    Some(d_max),
                )?;
            }
            if stop(res) {
                break;
            }
        }
        Ok(())
    }

    /// The result, with a warning when thresholds were clipped.
    fn finish(self) -> EvolutionResult {
        if self.clipped > 0 {
            tracing::warn!(
                steps = self.clipped,
                "thresholds beyond the grid cell were clipped to it (p_event is then the mass outside the cell, \
                 within mass_outside_grid_bound)"
            );
        }
        self.res
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The estimate as first written: every step's work, the largest kept
    /// (stopping past 1e30).
    fn cut_work_every_step(
        p: &EvolutionProblem,
        params: &EvolutionParams,
        omega: f64,
        cap: f64,
        hint: f64,
    ) -> f64 {
        let (a2, abs_a) = (p.a * p.a, p.a.abs());
        let mut p_hat = p.noise_var;
        let mut work = 0.0;
        for _ in 1..=p.delays() {
            let half_width = (params.domain_sigmas * p_hat.sqrt()).min(cap);
            let delta = if hint > 0.0 { hint } else { 8.0 * p_hat.sqrt() }.min(half_width);
            p_hat = a2 * p_hat + p.noise_var;
            let next = (params.domain_sigmas * p_hat.sqrt()).min(cap).max(abs_a * half_width.min(cap));
            let nodes =
                (2.0 * delta * (1.0 + abs_a) * omega / params.panel_phase).ceil() * params.panel_nodes as f64;
            work = f64::max(work, nodes * (omega * next / std::f64::consts::PI));
            if !work.is_finite() || work > 1e30 {
                break;
            }
        }
        work
    }

    #[test]
    fn the_cut_work_shortcut_is_the_step_by_step_estimate() {
        let params = EvolutionParams::default();
        for a in [0.0, 0.5, -0.99, 1.0, -1.0, 1.0001, 1.5, -3.0, 250.0] {
            for (delays, hint) in [(1, 0.0), (6, 0.0), (12, 1.3), (10_000, 2.0), (10_000, 0.0), (300, 40.0)] {
                for cap in [f64::INFINITY, 55.0] {
                    let p =
                        EvolutionProblem { a, noise_var: 0.7, thresholds: vec![1.0; delays], delivery: 0.5 };
                    let (got, want) = (
                        cut_work(&p, &params, 9.0, cap, hint),
                        cut_work_every_step(&p, &params, 9.0, cap, hint),
                    );
                    assert_eq!(
                        got.to_bits(),
                        want.to_bits(),
                        "A = {a}, D = {delays}, hint = {hint}, cap = {cap}: {got} vs {want}"
                    );
                }
            }
        }
    }
}
