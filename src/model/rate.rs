//! `[policy] kind = "rate"`: one constant threshold `Δ` for every delay,
//! root-found so that the loop's long-run event rate (or delivery rate) is
//! a given `α` — the remote-estimation problem of a sensor that transmits
//! when `|e| ≥ Δ`.
//!
//! An *event* is a transmission attempt: in a period whose idle state is
//! `d` the error before the update is `x ~ φ_d`, and the sensor attempts
//! when `|x| > Δ` (`p_γ,d+1 = P_{φ_d}(|x| > Δ)`); the attempt is delivered
//! with probability `s`, which resets the error to 0. The long-run event
//! rate is `τ = Σ_{d≥0} π(I,d) p_γ,d+1 = π(I,0)/s` (flow balance of the
//! idle chain) and the delivery rate is `π(I,0) = s τ`. `τ` falls
//! continuously from 1 (`Δ → 0`) to 0 (`Δ → ∞`), so the root is bracketed
//! and found by Brent's method ([`etde_kernels::root::brent`]) to
//! [`crate::tolerances::RATE_ROOT_TOL`].

use crate::engine::markov::idle_distribution;
use crate::engine::scalar::{
    distortion_after_update, solve, DensitySelection, EvolutionParams, EvolutionRequest, EvolutionResult,
    HorizonEstimate, HorizonMonitor, HorizonValue,
};
use crate::engine::{Horizon, Schedule};
use crate::error::{invalid, EtdeError};
use crate::par::Par;
use crate::progress::Progress;
use crate::tolerances as tol;

/// A scalar loop at a fixed delivery probability.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RatePlant {
    /// `A`.
    pub a: f64,
    /// `Σw`.
    pub noise_var: f64,
    /// `s ∈ (0, 1]`.
    pub delivery: f64,
    /// `D`, or `None` for `delays = "auto"` (the default of `kind = "rate"`).
    pub delays: Option<usize>,
}

impl RatePlant {
    /// The evolution request along the constant threshold `delta`.
    pub fn request(&self, delta: f64) -> EvolutionRequest {
        let req =
            EvolutionRequest::new(self.a, self.noise_var, self.delivery, Schedule::Thresholds(vec![delta]));
        match self.delays {
            Some(d) => req.horizon(Horizon::Fixed(d)),
            None => req.horizon(Horizon::Auto { limit: None }),
        }
    }
}

/// One constant threshold evaluated over a chosen horizon.
#[derive(Debug, Clone)]
pub struct RatePoint {
    /// `Δ`.
    pub delta: f64,
    /// The event rate `τ = π(I,0)/s`.
    pub event_rate: f64,
    /// The horizon error of `τ`.
    pub event_rate_horizon_error: f64,
    /// The evolution along `Δ` (`delays = "auto"`).
    pub result: EvolutionResult,
    /// Its horizon estimate.
    pub horizon: HorizonEstimate,
}

impl RatePoint {
    /// The delivery rate `π(I,0) = s τ`.
    pub fn delivery_rate(&self, delivery: f64) -> f64 {
        self.event_rate * delivery
    }

    /// The pre-update distortion `Σ_d π(I,d) Var φ_d` (the expected
    /// predicted-error variance) with its horizon error.
    pub(crate) fn distortion_pre(&self) -> Option<HorizonValue> {
        self.horizon.expected_variance
    }

    /// The distortion after the update with its horizon error.
    pub fn distortion_after(&self, delivery: f64) -> Option<HorizonValue> {
        distortion_after_update(&self.result, delivery)
    }
}

/// Evaluate the constant threshold `delta` (no densities kept; the horizon
/// chosen as by `delays = "auto"`); `par`: threads its steps' kernels may
/// split over (the bits do not depend on it).
pub fn evaluate(
    plant: &RatePlant,
    delta: f64,
    params: &EvolutionParams,
    par: Par,
    progress: &Progress,
) -> Result<RatePoint, EtdeError> {
    let req = plant.request(delta).params(*params).keep(DensitySelection::None);
    let ev = solve(&req, par, progress)?;
    let result = ev.result;
    let horizon = match ev.horizon {
        Some(h) => h,
        None => HorizonMonitor::replay(plant.delivery, &result.p_event, &result.variance_predicted, None)
            .estimate(),
    };
    let idle = idle_distribution(&result.p_event, plant.delivery);
    let err = if horizon.reliability.error.is_finite() { horizon.reliability.error } else { idle.tail_mass };
    Ok(RatePoint {
        delta,
        event_rate: idle.pi_idle[0] / plant.delivery,
        event_rate_horizon_error: err / plant.delivery,
        result,
        horizon,
    })
}

/// A starting point of the root-find: a threshold near the root and the
/// slope `dτ/dΔ` near it (NaN when unknown).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guess {
    /// `Δ`.
    pub delta: f64,
    /// `dτ/dΔ` (negative), or NaN.
    pub slope: f64,
}

/// The threshold that meets an event rate, with its error estimates.
#[derive(Debug, Clone)]
pub struct RateSolution {
    /// The evaluation at the root (base settings).
    pub point: RatePoint,
    /// The same threshold at refined settings.
    pub refined: RatePoint,
    /// The event rate asked for.
    pub target: f64,
    /// Error estimate of `Δ`: the rate's error (below) through the slope
    /// `dτ/dΔ`, plus the rounding floor.
    pub delta_error: f64,
    /// Error estimate of the achieved event rate: `|base − refined|` +
    /// horizon error + `|τ − target|` + rounding floor.
    pub event_rate_error: f64,
    /// `dτ/dΔ` at the root (a secant of the root-find's evaluations).
    pub slope: f64,
    /// Evaluations spent.
    pub evaluations: usize,
}

/// The root of [`find_root`] before its refined evaluation.
#[derive(Debug, Clone)]
pub struct RateRoot {
    /// The evaluation at the root (base settings).
    pub point: RatePoint,
    /// The event rate asked for.
    pub target: f64,
    /// `dτ/dΔ` at the root (a secant of the root-find's evaluations).
    pub slope: f64,
    /// Evaluations spent.
    pub evaluations: usize,
}

/// Root-find `Δ` with `τ(Δ) = target` (`0 < target < 1`); `key` names the
/// job key in errors. `guess` (optional) is a threshold near the root (a
/// neighbouring rate's, with the slope `dτ/dΔ` there if known): the
/// bracket is grown from it. `par`: threads the evolutions' kernels may
/// split over (the bits do not depend on it).
pub fn solve_rate(
    plant: &RatePlant,
    target: f64,
    guess: Option<Guess>,
    params: &EvolutionParams,
    key: &str,
    par: Par,
    progress: &Progress,
) -> Result<RateSolution, EtdeError> {
    let root = find_root(plant, target, guess, params, key, par, progress)?;
    refine_root(plant, root, params, par, progress)
}

/// [`solve_rate`] up to the root: the evaluation there at the base
/// settings (a table evaluates its roots' refined runs afterwards, side
/// by side: [`refine_root`]).
pub fn find_root(
    plant: &RatePlant,
    target: f64,
    guess: Option<Guess>,
    params: &EvolutionParams,
    key: &str,
    par: Par,
    progress: &Progress,
) -> Result<RateRoot, EtdeError> {
    if !(target.is_finite() && target > 0.0 && target < 1.0) {
        return Err(invalid(key, target, "an event rate in (0, 1) (at most one event per period)"));
    }
    check_reach(plant, target, params, key, progress)?;
    let mut log: Vec<(f64, f64)> = Vec::new();
    let mut kept: Option<RatePoint> = None;
    let mut f = |delta: f64| -> Result<f64, EtdeError> {
        let p = evaluate(plant, delta, params, par, progress)?;
        let v = p.event_rate - target;
        log.push((delta, v));
        // Keep the evaluation closest to the target: Brent's answer.
        if kept.as_ref().is_none_or(|k| v.abs() <= (k.event_rate - target).abs()) {
            kept = Some(p);
        }
        Ok(v)
    };
    let ((lo, flo), (hi, fhi)) = bracket(plant, target, guess, &mut f, key)?;
    let root =
        etde_kernels::root::brent((lo, flo), (hi, fhi), &mut f, tol::RATE_ROOT_TOL, tol::RATE_ROOT_EVALS)?;
    let delta = root.x;
    let point = match kept {
        Some(p) if p.delta.to_bits() == delta.to_bits() => p,
        _ => evaluate(plant, delta, params, par, progress)?,
    };
    let slope = secant_slope(&log, delta, point.event_rate - target);
    Ok(RateRoot { point, target, slope, evaluations: log.len() })
}

/// The refined evaluation at a root of [`find_root`], and the error
/// estimates from it.
pub fn refine_root(
    plant: &RatePlant,
    root: RateRoot,
    params: &EvolutionParams,
    par: Par,
    progress: &Progress,
) -> Result<RateSolution, EtdeError> {
    let RateRoot { point, target, slope, evaluations } = root;
    let delta = point.delta;
    let refined = evaluate(plant, delta, &params.refined(), par, progress)?;
    let floor = tol::ROUNDING_FLOOR * target;
    let grid = (point.event_rate - refined.event_rate).abs() + point.event_rate_horizon_error;
    let miss = (point.event_rate - target).abs();
    Ok(RateSolution {
        delta_error: (grid + miss + floor) / slope.abs() + tol::ROUNDING_FLOOR * delta,
        event_rate_error: grid + miss + floor,
        point,
        refined,
        target,
        slope,
        evaluations: evaluations + 1,
    })
}

/// Refuse at once an event rate no horizon the engine may take can reach.
/// With `|A| ≥ 1` nothing pulls the error back between events, so the
/// idle chain's mean length — the mean time between deliveries, `1/(s τ)`
/// periods, since a delivery rate `π(I,0) = s τ` — is the horizon's own
/// scale: `p_γ,d` settles (and the geometric continuation beyond `D`
/// becomes exact) only after a few such times (for `A = 1`, a random walk
/// in `[−Δ, Δ]` with `E τ ≈ Δ²/Σw`, after about `2.3 Δ²/Σw` delays at
/// `horizon_tol = 1e-10`). A rate whose mean cycle is longer than the
/// horizon cap `numerics.max_delays` cannot be met with `delays = "auto"`:
/// refused naming the cap, instead of
/// evolving until it is reached (minutes, then an error). Stable plants
/// (`|A| < 1`) reach tiny rates through the far-threshold regime and are
/// not limited. A long but reachable cycle is announced on `progress`.
fn check_reach(
    plant: &RatePlant,
    target: f64,
    params: &EvolutionParams,
    key: &str,
    progress: &Progress,
) -> Result<(), EtdeError> {
    if plant.a.abs() < 1.0 {
        return Ok(());
    }
    let cycle = 1.0 / (plant.delivery * target);
    let (cap, what) = (params.max_delays, "numerics.max_delays");
    // A given horizon is the user's model (continued geometrically beyond
    // D, its horizon error reported): only `delays = "auto"` is capped.
    if plant.delays.is_none() && cycle > cap as f64 {
        let lowest = 1.0 / (plant.delivery * cap as f64);
        return Err(invalid(
            key,
            crate::error::GIVEN,
            &format!(
                "with |A| = {} >= 1 its event rate {target:.3e} means a mean time between deliveries of \
                 1/(s x rate) = {cycle:.3e} periods, longer than {what} = {cap}: the horizon must hold a few such \
                 times, so no event rate below 1/(s D) = {lowest:.3e} can be met here (raise {what}, up to {}, and \
                 expect a long run)",
                plant.a.abs(),
                tol::MAX_DELAYS_LIMIT
            ),
        ));
    }
    if cycle > SLOW_CYCLE {
        progress.note(&format!(
            "`{key}`: with |A| = {} >= 1 an event rate of {target:.3e} means {cycle:.0} periods between \
             deliveries on average; each of the root-find's evolutions runs a few such times on a grid as wide \
             as the threshold: expect minutes",
            plant.a.abs()
        ));
    }
    Ok(())
}

/// Mean periods between deliveries above which a rate's root-find says
/// in advance that it will take long (see [`check_reach`]).
const SLOW_CYCLE: f64 = 300.0;

/// A bracket `f(lo) > 0 > f(hi)`. Every `φ_d` is the law of `A x + w`, so
/// its density is at most that of `w`, `1/√(2πΣw)`: `P(|x| ≤ Δ) ≤
/// 2Δ/√(2πΣw)`, and `lo = (1 − τ*)√(2πΣw)/4` has `τ(lo) ≥ (1 + τ*)/2`.
/// `hi` doubles from a Gaussian guess until the rate falls below the target.
type Bracket = ((f64, f64), (f64, f64));

fn bracket(
    plant: &RatePlant,
    target: f64,
    guess: Option<Guess>,
    f: &mut impl FnMut(f64) -> Result<f64, EtdeError>,
    key: &str,
) -> Result<Bracket, EtdeError> {
    let sd = plant.noise_var.sqrt();
    let floor_lo = 0.25 * (1.0 - target) * (2.0 * std::f64::consts::PI * plant.noise_var).sqrt();
    let start = guess.map(|g| g.delta).filter(|g| g.is_finite() && *g > floor_lo).unwrap_or_else(|| {
        // For A = 0 every φ_d is N(0, Σw): P(|w| > Δ) = target at this Δ.
        sd * (-2.0 * (0.5 * target).ln()).sqrt().max(1e-3)
    });
    if let Some(g) = guess.filter(|g| g.delta.is_finite() && g.delta > floor_lo) {
        if let Some(b) = near_bracket(g, floor_lo, f)? {
            return Ok(b);
        }
    }
    let mut hi = start;
    let mut fhi = f(hi)?;
    let mut lo = floor_lo;
    let mut flo = f64::NAN;
    let mut step = 0;
    while fhi >= 0.0 {
        lo = hi;
        flo = fhi;
        hi *= 2.0;
        step += 1;
        if step > 60 {
            return Err(invalid(
                key,
                target,
                "a rate the threshold can reach (no threshold up to 2^60 σ gives it)",
            ));
        }
        fhi = f(hi)?;
    }
    if flo.is_nan() {
        // The start already lies above the root: shrink towards floor_lo.
        let mut down = hi * 0.5;
        loop {
            if down <= floor_lo {
                lo = floor_lo;
                flo = f(lo)?;
                break;
            }
            let v = f(down)?;
            if v > 0.0 {
                lo = down;
                flo = v;
                break;
            }
            hi = down;
            fhi = v;
            down *= 0.5;
        }
        if flo <= 0.0 {
            return Err(EtdeError::Numerics(format!(
                "no bracket for the rate {target}: the event rate at the smallest threshold {lo:e} is already \
                 below it"
            )));
        }
    }
    Ok(((lo, flo), (hi, fhi)))
}

/// A bracket near a good guess (a neighbouring rate's threshold): steps
/// towards the root, each at most twice the last (a fifth past the secant
/// root of the last two points when that is closer), at most 12 of them
/// (`None`: fall back to the coarse bracket). The first step is twice the Newton step with the
/// guess's slope (1 % of `Δ` without one), so the bracket is tight and
/// its ends are good secant points.
fn near_bracket(
    guess: Guess,
    floor_lo: f64,
    f: &mut impl FnMut(f64) -> Result<f64, EtdeError>,
) -> Result<Option<Bracket>, EtdeError> {
    let g = guess.delta;
    let fg = f(g)?;
    if fg == 0.0 {
        return Ok(Some(((g, fg), (g, fg))));
    }
    // τ falls with Δ: above the target (fg > 0) the root lies above g.
    let dir = if fg > 0.0 { 1.0 } else { -1.0 };
    let newton = (fg / guess.slope).abs();
    let mut step = if newton.is_finite() && newton > 0.0 {
        (2.0 * newton).clamp(tol::RATE_BRACKET_MIN_STEP * g, 0.05 * g)
    } else {
        0.01 * g
    };
    let (mut x0, mut f0) = (g, fg);
    for _ in 0..12 {
        let x1 = x0 + dir * step;
        if x1 <= floor_lo {
            return Ok(None);
        }
        let f1 = f(x1)?;
        if (f1 > 0.0) != (f0 > 0.0) || f1 == 0.0 {
            let b = if dir > 0.0 { ((x0, f0), (x1, f1)) } else { ((x1, f1), (x0, f0)) };
            return Ok(Some(b));
        }
        // Not yet across: the next step goes a fifth past the secant's
        // root when the secant points the same way (a neighbour's guess
        // puts it close), never beyond where doubling would go.
        let sec =
            (f1 - f0 != 0.0).then(|| f1 * (x1 - x0) / (f0 - f1)).filter(|d| d.is_finite() && d * dir > 0.0);
        let doubled = 2.0 * step;
        step = sec.map_or(doubled, |d| (1.2 * d.abs()).clamp(tol::RATE_BRACKET_MIN_STEP * g, doubled));
        (x0, f0) = (x1, f1);
    }
    Ok(None)
}

/// `dτ/dΔ` near `delta`: the secant through the closest evaluations on
/// either side at least `1e-6 Δ` away (so that rounding of the rate does
/// not swamp it), or through one of them and the root.
fn secant_slope(log: &[(f64, f64)], delta: f64, at_root: f64) -> f64 {
    let far = |p: &&(f64, f64)| (p.0 - delta).abs() >= 1e-6 * delta.abs();
    let closest = |side: bool| {
        log.iter()
            .filter(far)
            .filter(|p| (p.0 > delta) == side)
            .min_by(|a, b| (a.0 - delta).abs().total_cmp(&(b.0 - delta).abs()))
            .copied()
    };
    let pair = match (closest(false), closest(true)) {
        (Some(a), Some(b)) => Some((a, b)),
        (Some(a), None) | (None, Some(a)) => Some((a, (delta, at_root))),
        (None, None) => None,
    };
    pair.map_or(f64::NAN, |(a, b)| (b.1 - a.1) / (b.0 - a.0))
}

/// One point of the distortion–rate curve of a constant threshold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvePoint {
    /// `Δ`.
    pub delta: f64,
    /// `τ`: events (transmission attempts) per period.
    pub event_rate: f64,
    /// `π(I,0) = s τ`: delivered updates per period.
    pub delivery_rate: f64,
    /// `Σ_d π(I,d) Var φ_d` (NaN when its tail is not decided).
    pub distortion_before: f64,
    /// `Σ_d π(I,d) E_d[x²; not delivered]` (NaN when not decided).
    pub distortion_after: f64,
    /// The horizon `D` of the evaluation.
    pub delays: usize,
}

impl CurvePoint {
    /// The figures of an evaluation.
    pub fn of(p: &RatePoint, delivery: f64) -> Self {
        Self {
            delta: p.delta,
            event_rate: p.event_rate,
            delivery_rate: p.delivery_rate(delivery),
            distortion_before: p.distortion_pre().map_or(f64::NAN, |v| v.value),
            distortion_after: p.distortion_after(delivery).map_or(f64::NAN, |v| v.value),
            delays: p.result.delays(),
        }
    }
}

/// The error estimates of a [`CurvePoint`]: base against refined run plus
/// the horizon errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurveErrors {
    /// Of the event rate.
    pub event_rate: f64,
    /// Of the delivery rate.
    pub delivery_rate: f64,
    /// Of the distortion before the update.
    pub distortion_before: f64,
    /// Of the distortion after the update.
    pub distortion_after: f64,
}

impl CurveErrors {
    /// `|base − refined|` plus each base figure's horizon error plus the
    /// rounding floor.
    pub fn between(base: &RatePoint, refined: &RatePoint, delivery: f64) -> Self {
        let (b, f) = (CurvePoint::of(base, delivery), CurvePoint::of(refined, delivery));
        let floor = |v: f64| tol::ROUNDING_FLOOR * v.abs();
        let h_pre = base.distortion_pre().map_or(f64::INFINITY, |v| v.error);
        let h_after = base.distortion_after(delivery).map_or(f64::INFINITY, |v| v.error);
        let ev = (b.event_rate - f.event_rate).abs() + base.event_rate_horizon_error + floor(b.event_rate);
        Self {
            event_rate: ev,
            delivery_rate: ev * delivery,
            distortion_before: (b.distortion_before - f.distortion_before).abs()
                + h_pre
                + floor(b.distortion_before),
            distortion_after: (b.distortion_after - f.distortion_after).abs()
                + h_after
                + floor(b.distortion_after),
        }
    }
}

/// The delivery probability of a `kind = "rate"` loop among `nodes`
/// identical ones on a CSMA network: the network at `τ = α` (events), or
/// the fixed point `s = network(α/s)` (deliveries). Errors name `key`.
pub(crate) fn csma_delivery(
    csma: &crate::model::network::Csma,
    nodes: usize,
    rate: f64,
    of: crate::model::policy::RateOf,
    key: &str,
) -> Result<f64, EtdeError> {
    let fp = crate::model::fixed_point::FixedPointParams::default();
    let sol = crate::model::joint::solve_with(&[nodes], csma, &fp, |_, s| {
        Ok((of.event_rate(rate, s).min(1.0), tol::ROUNDING_FLOOR * rate))
    })?;
    let s = sol.delivery[0];
    if of.event_rate(rate, s) >= 1.0 || sol.report.reason != crate::model::fixed_point::StopReason::Converged
    {
        return Err(invalid(
            key,
            rate,
            &format!(
                "a rate this network can carry (at most one event per period: the network's delivery probability \
                 is {s:.6} at its fixed point, {})",
                sol.report.reason
            ),
        ));
    }
    Ok(s)
}
