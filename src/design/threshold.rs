//! `etde design` over one constant threshold (`design.variables =
//! { "thresholds.constant" = [lo, hi] }`): the remote-estimation design.
//!
//! The curve `(D(Δ), N(Δ))` is scanned on an even grid of the bounds
//! (`delays = "auto"` at every point). The objective is smooth in `Δ` at a
//! fixed horizon, so the optimum is not taken from function values (whose
//! minimiser is only good to `√ε`) but as the root of the derivative:
//! `f'(Δ)` by the fourth-order central difference
//! `[8(f(Δ+h) − f(Δ−h)) − (f(Δ+2h) − f(Δ−2h))]/(12h)` at the horizon of
//! the bracketing scan points (doubled), bracketed by the best scan
//! point's neighbours and found by Brent's method. The rate is decreasing
//! in `Δ`, so `rate_cap` is the lower bound `Δ ≥ Δ(rate_cap)` (the rate
//! policy's root), and the distortion cap of `objective = "rate"` ends the
//! feasible range at the root of `D(Δ) = cap`.

use crate::config::NetworkChoice;
use crate::config::{Distortion, ThresholdDesign, ThresholdObjective};
use crate::engine::scalar::EvolutionParams;
use crate::error::{invalid, EtdeError};
use crate::model::policy::RateOf;
use crate::model::rate::{evaluate, solve_rate, CurveErrors, CurvePoint, RatePlant};
use crate::par::Par;
use crate::progress::Progress;
use crate::tolerances as tol;

/// The scanned curve.
#[derive(Debug, Clone, Default)]
pub struct ThresholdCurve {
    /// The scanned points.
    pub points: Vec<CurvePoint>,
    /// The objective per point.
    pub objective: Vec<f64>,
    /// Whether each point meets the constraints.
    pub feasible: Vec<bool>,
}

/// The chosen threshold.
#[derive(Debug, Clone)]
pub struct ThresholdOptimum {
    /// The figures at `Δ*` (`delays = "auto"`, base settings).
    pub point: CurvePoint,
    /// Their error estimates (against a refined run).
    pub errors: CurveErrors,
    /// The objective at `Δ*`.
    pub objective: f64,
    /// Its error estimate.
    pub objective_error: f64,
    /// Error estimate of `Δ*`.
    pub delta_error: f64,
    /// `f''(Δ*)`.
    pub second_derivative: f64,
    /// `√(2 δf / f'')`: how far `Δ` may move before the objective changes
    /// by its own error estimate `δf`.
    pub curvature_uncertainty: f64,
    /// Objective change for −1 % and +1 % in `Δ`.
    pub sensitivity: (f64, f64),
    /// What holds the optimum: `"interior"`, `"lower"`, `"upper"`,
    /// `"rate_cap"`, `"variance_cap"`.
    pub binding: &'static str,
}

/// Everything a `thresholds.constant` design produces.
#[derive(Debug, Clone)]
pub struct ThresholdDesignOutput {
    /// The problem.
    pub problem: ThresholdDesign,
    /// The delivery probability.
    pub delivery: f64,
    /// The scanned curve.
    pub curve: ThresholdCurve,
    /// The optimum.
    pub optimum: ThresholdOptimum,
}

/// The loop at its fixed delivery probability (`delays` as given: `None`
/// is `delays = "auto"`).
pub(crate) fn plant_of(problem: &ThresholdDesign, delays: Option<usize>) -> Result<RatePlant, EtdeError> {
    match problem.plant.network {
        NetworkChoice::Fixed { delivery, .. } => {
            Ok(RatePlant { a: problem.plant.a, noise_var: problem.plant.noise_var, delivery, delays })
        }
        NetworkChoice::Csma { .. } => {
            Err(invalid("network", "a CSMA network", "a fixed delivery or busy probability"))
        }
    }
}

/// The objective's figures of a curve point.
fn figures(p: &CurvePoint, d: Distortion, of: RateOf) -> (f64, f64) {
    let dist = match d {
        Distortion::BeforeUpdate => p.distortion_before,
        Distortion::AfterUpdate => p.distortion_after,
    };
    let rate = match of {
        RateOf::Events => p.event_rate,
        RateOf::Deliveries => p.delivery_rate,
    };
    (dist, rate)
}

/// The objective at a curve point.
pub fn objective(problem: &ThresholdDesign, p: &CurvePoint) -> f64 {
    let (dist, rate) = figures(p, problem.distortion, problem.of);
    match problem.objective {
        ThresholdObjective::Distortion => dist,
        ThresholdObjective::Rate => rate,
        ThresholdObjective::DistortionPlusCost { cost } => dist + cost * rate,
    }
}

/// Evaluate `Δ` into its curve point.
fn point_at(
    plant: &RatePlant,
    delta: f64,
    params: &EvolutionParams,
    progress: &Progress,
) -> Result<CurvePoint, EtdeError> {
    Ok(CurvePoint::of(&evaluate(plant, delta, params, Par::Seq, progress)?, plant.delivery))
}

/// Run the design: scan the bounds, then find the optimum.
pub(crate) fn design_threshold(
    problem: ThresholdDesign,
    par: Par,
    progress: &Progress,
) -> Result<ThresholdDesignOutput, EtdeError> {
    let params = problem.plant.params;
    let auto = plant_of(&problem, None)?;
    let n = problem.scan;
    let (lo, hi) = (problem.lower, problem.upper);
    let xs: Vec<f64> = (0..n).map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64).collect();
    let points = par
        .map_indexed(n, |i| point_at(&auto, xs[i], &params, progress))
        .into_iter()
        .collect::<Result<Vec<_>, _>>()?;
    design_threshold_on(problem, points, progress)
}

/// The optimum over curve points already evaluated (`delays = "auto"`,
/// in increasing `Δ` within the bounds): the scan of [`design_threshold`],
/// or the rows of a rate table.
pub(crate) fn design_threshold_on(
    problem: ThresholdDesign,
    points: Vec<CurvePoint>,
    progress: &Progress,
) -> Result<ThresholdDesignOutput, EtdeError> {
    let params = problem.plant.params;
    let auto = plant_of(&problem, None)?;
    let (feasible_lo, cap_binding) = feasible_start(&problem, &auto, &params, progress)?;
    let objective_values: Vec<f64> = points.iter().map(|p| objective(&problem, p)).collect();
    let feasible: Vec<bool> = points
        .iter()
        .map(|p| {
            let (dist, rate) = figures(p, problem.distortion, problem.of);
            p.delta >= feasible_lo
                && problem.rate_cap.is_none_or(|c| rate <= c)
                && problem.distortion_cap.is_none_or(|c| dist <= c)
                && dist.is_finite()
        })
        .collect();
    let curve = ThresholdCurve { points, objective: objective_values, feasible };
    let (delta, binding, delta_error) =
        choose(&problem, &auto, &curve, (feasible_lo, cap_binding), &params, progress)?;
    let optimum = finish(&problem, &auto, delta, binding, delta_error, &params, progress)?;
    Ok(ThresholdDesignOutput { delivery: auto.delivery, problem, curve, optimum })
}

/// The smallest feasible `Δ`: the lower bound, or the rate policy's root
/// for `rate_cap` (with its error), whichever is larger.
fn feasible_start(
    problem: &ThresholdDesign,
    plant: &RatePlant,
    params: &EvolutionParams,
    progress: &Progress,
) -> Result<(f64, Option<f64>), EtdeError> {
    let Some(cap) = problem.rate_cap else { return Ok((problem.lower, None)) };
    let target = problem.of.event_rate(cap, plant.delivery);
    if target >= 1.0 {
        return Ok((problem.lower, None));
    }
    // The rate falls with Δ: above the cap at the upper bound, no threshold
    // within the bounds meets it (checked before the root-find).
    let at_upper = evaluate(plant, problem.upper, params, Par::Seq, progress)?.event_rate;
    if at_upper > target {
        return Err(invalid(
            "design.rate_cap",
            cap,
            &format!(
                "a cap reachable within the bounds: at the upper bound {} the rate is {:.6}",
                problem.upper,
                problem.of.event_rate(at_upper, 1.0 / plant.delivery)
            ),
        ));
    }
    let sol = solve_rate(plant, target, None, params, "design.rate_cap", Par::Seq, progress)?;
    let k = sol.point.delta;
    if k > problem.lower {
        Ok((k, Some(sol.delta_error)))
    } else {
        Ok((problem.lower, None))
    }
}

/// The optimum's `Δ`, what binds it, and its error estimate.
fn choose(
    problem: &ThresholdDesign,
    plant: &RatePlant,
    curve: &ThresholdCurve,
    (start, cap_error): (f64, Option<f64>),
    params: &EvolutionParams,
    progress: &Progress,
) -> Result<(f64, &'static str, f64), EtdeError> {
    let n = curve.points.len();
    let feasible: Vec<usize> =
        (0..n).filter(|&i| curve.feasible[i] && curve.objective[i].is_finite()).collect();
    if let ThresholdObjective::Rate = problem.objective {
        return rate_optimum(problem, plant, curve, &feasible, params, progress);
    }
    let Some(&best) = feasible.iter().min_by(|&&a, &&b| curve.objective[a].total_cmp(&curve.objective[b]))
    else {
        return Err(invalid(
            "design.variables.\"thresholds.constant\"",
            format!("[{}, {}]", problem.lower, problem.upper),
            "bounds with a feasible point (rate within rate_cap and a finite distortion)",
        ));
    };
    // The bracket of the derivative's root: the best point's neighbours,
    // clipped to the feasible range.
    let a = if best > 0 { curve.points[best - 1].delta.max(start) } else { start };
    let b = if best + 1 < n { curve.points[best + 1].delta } else { problem.upper };
    let delays = 2 * curve.points[best.saturating_sub(1)..(best + 2).min(n)]
        .iter()
        .map(|p| p.delays)
        .max()
        .unwrap_or(16)
        + 16;
    let fixed = RatePlant { delays: Some(delays), ..*plant };
    let h = 1e-4 * problem.upper.max(plant.noise_var.sqrt()).min(0.25 * (b - a).max(f64::MIN_POSITIVE));
    let g = |x: f64| derivative(problem, &fixed, x, h, params, progress);
    let ga = g(a)?;
    let gb = g(b)?;
    if ga >= 0.0 {
        // Increasing from the start of the feasible range: the start binds.
        let (binding, err) = match cap_error {
            Some(e) if a <= start => ("rate_cap", e),
            _ if a <= problem.lower => ("lower", 0.0),
            _ => ("interior", 0.0),
        };
        if binding != "interior" {
            return Ok((a, binding, err));
        }
    }
    if gb <= 0.0 && b >= problem.upper {
        return Ok((problem.upper, "upper", 0.0));
    }
    if ga >= 0.0 || gb <= 0.0 {
        return Err(EtdeError::Numerics(format!(
            "the objective's derivative does not change sign around the best scan point ({a:.6}..{b:.6}); raise design.scan"
        )));
    }
    let root = etde_kernels::root::brent((a, ga), (b, gb), g, 0.0, tol::RATE_ROOT_EVALS)?;
    // Error: the derivative's own (refined settings, finite-difference noise)
    // through f''.
    let refined = derivative(problem, &fixed, root.x, h, &params.refined(), progress)?;
    let f0 = objective(problem, &point_at(&fixed, root.x, params, progress)?);
    let noise = 3.0 * tol::ROUNDING_FLOOR * f0.abs() / h;
    let curvature = second_derivative(problem, &fixed, root.x, params, progress)?;
    let err = (refined.abs() + noise) / curvature.abs() + tol::ROUNDING_FLOOR * root.x;
    Ok((root.x, "interior", err))
}

/// `f'(x)` by the fourth-order central difference with step `h`.
fn derivative(
    problem: &ThresholdDesign,
    plant: &RatePlant,
    x: f64,
    h: f64,
    params: &EvolutionParams,
    progress: &Progress,
) -> Result<f64, EtdeError> {
    let f = |d: f64| -> Result<f64, EtdeError> {
        Ok(objective(problem, &point_at(plant, x + d, params, progress)?))
    };
    Ok((8.0 * (f(h)? - f(-h)?) - (f(2.0 * h)? - f(-2.0 * h)?)) / (12.0 * h))
}

/// `f''(x)` by the central second difference with step `10⁻³ x`.
fn second_derivative(
    problem: &ThresholdDesign,
    plant: &RatePlant,
    x: f64,
    params: &EvolutionParams,
    progress: &Progress,
) -> Result<f64, EtdeError> {
    let h = 1e-3 * x;
    let f = |d: f64| -> Result<f64, EtdeError> {
        Ok(objective(problem, &point_at(plant, x + d, params, progress)?))
    };
    Ok((f(h)? - 2.0 * f(0.0)? + f(-h)?) / (h * h))
}

/// `objective = "rate"` with the distortion cap: the rate falls with `Δ`,
/// so the optimum is the largest feasible `Δ` — the upper bound, or the
/// root of `D(Δ) = cap` after the last feasible scan point.
fn rate_optimum(
    problem: &ThresholdDesign,
    plant: &RatePlant,
    curve: &ThresholdCurve,
    feasible: &[usize],
    params: &EvolutionParams,
    progress: &Progress,
) -> Result<(f64, &'static str, f64), EtdeError> {
    let cap = problem.distortion_cap.unwrap_or(f64::INFINITY);
    let Some(&last) = feasible.last() else {
        return Err(invalid(
            "design.variance_cap",
            cap,
            "a distortion cap that some threshold within the bounds meets",
        ));
    };
    let n = curve.points.len();
    if last + 1 == n {
        return Ok((problem.upper, "upper", 0.0));
    }
    let dist = |x: f64| -> Result<f64, EtdeError> {
        Ok(figures(&point_at(plant, x, params, progress)?, problem.distortion, problem.of).0 - cap)
    };
    let (a, b) = (curve.points[last].delta, curve.points[last + 1].delta);
    let root = etde_kernels::root::brent(
        (a, dist(a)?),
        (b, dist(b)?),
        dist,
        tol::CAP_ROOT_TOL,
        tol::RATE_ROOT_EVALS,
    )?;
    Ok((root.x, "variance_cap", (b - a) * tol::CAP_ROOT_ERROR + tol::ROUNDING_FLOOR * root.x))
}

/// The figures at `Δ*` with their error estimates, the curvature and the
/// sensitivity.
fn finish(
    problem: &ThresholdDesign,
    plant: &RatePlant,
    delta: f64,
    binding: &'static str,
    delta_error: f64,
    params: &EvolutionParams,
    progress: &Progress,
) -> Result<ThresholdOptimum, EtdeError> {
    let base = evaluate(plant, delta, params, Par::Seq, progress)?;
    let refined = evaluate(plant, delta, &params.refined(), Par::Seq, progress)?;
    let point = CurvePoint::of(&base, plant.delivery);
    let errors = CurveErrors::between(&base, &refined, plant.delivery);
    let value = objective(problem, &point);
    let (de, re) = match (problem.distortion, problem.of) {
        (Distortion::BeforeUpdate, RateOf::Events) => (errors.distortion_before, errors.event_rate),
        (Distortion::BeforeUpdate, RateOf::Deliveries) => (errors.distortion_before, errors.delivery_rate),
        (Distortion::AfterUpdate, RateOf::Events) => (errors.distortion_after, errors.event_rate),
        (Distortion::AfterUpdate, RateOf::Deliveries) => (errors.distortion_after, errors.delivery_rate),
    };
    let objective_error = match problem.objective {
        ThresholdObjective::Distortion => de,
        ThresholdObjective::Rate => re,
        ThresholdObjective::DistortionPlusCost { cost } => de + cost * re,
    };
    let fixed = RatePlant { delays: Some(2 * point.delays + 16), ..*plant };
    let curvature = second_derivative(problem, &fixed, delta, params, progress)?;
    let at =
        |x: f64| -> Result<f64, EtdeError> { Ok(objective(problem, &point_at(plant, x, params, progress)?)) };
    let sensitivity = (at(0.99 * delta)? - value, at(1.01 * delta)? - value);
    Ok(ThresholdOptimum {
        point,
        errors,
        objective: value,
        objective_error,
        delta_error,
        second_derivative: curvature,
        curvature_uncertainty: (2.0 * objective_error / curvature.abs()).sqrt(),
        sensitivity,
        binding,
    })
}
