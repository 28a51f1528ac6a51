//! Threshold synthesis: root-find `Δ_d` so that `P_{φ_{d−1}}(|x| > Δ_d)`
//! hits a target, then step with it.
//!
//! The mass inside `[−Δ, Δ]` of the trigonometric interpolant of
//! `φ_{d−1}` is a closed-form sum over its modes,
//! `q(Δ) = (1/2L) [2Δ F_0 + 4 Σ_m Re F_m sin(ν_m Δ)/ν_m]`, with derivative
//! `q'(Δ) = φ(Δ) + φ(−Δ)`; a bracketed Newton iteration solves
//! `1 − q(Δ) = p`.

use super::evolve::{evolve_with_rule, DensitySelection, EvolutionProblem, EvolutionResult, Inputs};
use super::params::EvolutionParams;
use super::step::Density1;
use super::tail::SMALL_P;
use crate::error::{invalid, EtdeError};
use crate::par::Par;
use crate::progress::Progress;
use crate::tolerances::{
    GRID_RELATIVE_P, THRESHOLD_GUESS_MIN, THRESHOLD_ROOT_STEP, THRESHOLD_ROOT_TOL, TINY,
};
use etde_kernels::root::{self, NewtonStop, Termination};
use etde_kernels::{normal, Complex64, SpectralPlanner};

/// Iterations of the bracketed Newton root-find before it reports failure.
const ROOT_ITERS: usize = 200;

/// `q(Δ)` and `q'(Δ)` of one density, from its transform.
#[derive(Debug)]
struct CutMass {
    f: Vec<Complex64>,
    nu: Vec<f64>,
    half_width: f64,
    resolved: f64,
}

impl CutMass {
    fn new(den: &Density1, planner: &mut SpectralPlanner) -> Result<Self, EtdeError> {
        let grid = den.grid;
        let omega_cut = den.band;
        let mut work = den.values.clone();
        let mut f = vec![Complex64::new(0.0, 0.0); grid.spectrum_len()];
        planner.forward(grid).process(&mut work, &mut f)?;
        let modes =
            ((omega_cut * grid.half_width() / std::f64::consts::PI).ceil() as usize).min(grid.n() / 2 - 1);
        f.truncate(modes + 1);
        let nu = (0..=modes).map(|m| m as f64 * grid.frequency_step()).collect();
        Ok(Self { f, nu, half_width: grid.half_width(), resolved: den.resolved_radius() })
    }

    fn eval(&self, delta: f64) -> (f64, f64) {
        let mut q = 2.0 * delta * self.f[0].re;
        let mut dq = 2.0 * self.f[0].re;
        // e^{i m ν_1 Δ} by rotation, re-seeded exactly every RESYNC modes.
        let step = self.nu.get(1).copied().unwrap_or(0.0) * delta;
        let (s1, c1) = step.sin_cos();
        let (mut s, mut c) = (0.0, 1.0);
        for (m, (fm, &nu)) in self.f.iter().zip(&self.nu).enumerate().skip(1) {
            if (m - 1) % etde_kernels::spectral::RESYNC == 0 {
                (s, c) = (nu * delta).sin_cos();
            } else {
                (s, c) = (s * c1 + c * s1, c * c1 - s * s1);
            }
            q += 4.0 * fm.re * s / nu;
            dq += 4.0 * fm.re * c;
        }
        let scale = 0.5 / self.half_width;
        (q * scale, dq * scale)
    }

    /// Solve `1 − q(Δ) = p` for `Δ ∈ (0, X]`, `X` the resolved radius (the
    /// grid cell, or the long-horizon window).
    fn solve(&self, p: f64, guess: f64, d: usize) -> Result<f64, EtdeError> {
        let l = self.resolved;
        let outside_at_l = 1.0 - self.eval(l).0;
        if p <= outside_at_l {
            let advice = if outside_at_l > crate::tolerances::OUTGROWN_MASS {
                // Most of the mass is beyond the window: the density has
                // outgrown any grid (an unstable loop whose thresholds grow
                // geometrically), not missed it by a few cells.
                " (the density has spread far beyond any grid: this loop's thresholds grow geometrically \
                 with d, so no window reaches this horizon; use delays = \"auto\", which stops where the \
                 answer is decided and reports an unstable loop as such, or fewer delays)"
            } else if self.resolved < self.half_width {
                " (raise numerics.window_points)"
            } else {
                ""
            };
            return Err(EtdeError::Numerics(format!(
                "target p_event at d = {d} is {p:e}, below the mass outside the resolved radius {l:.4e} \
                 ({outside_at_l:e}): the threshold would lie beyond the grid{advice}"
            )));
        }
        let residual = |x: f64| {
            let (q, dq) = self.eval(x);
            let g = 1.0 - q - p; // decreasing in Δ
            (g, if dq > 0.0 { x + g / dq.max(TINY) } else { f64::NAN })
        };
        let stop = NewtonStop {
            residual: Some(THRESHOLD_ROOT_TOL),
            step: THRESHOLD_ROOT_STEP,
            step_floor: Some(TINY),
            width: 4.0 * f64::EPSILON,
            max_iters: ROOT_ITERS,
        };
        let root =
            root::newton_bisect(0.0, l, guess.clamp(THRESHOLD_GUESS_MIN * l, 0.999 * l), residual, stop);
        if root.termination == Termination::Converged {
            return Ok(root.x);
        }
        let x = root.x;
        let g = 1.0 - self.eval(x).0 - p;
        Err(EtdeError::Numerics(format!(
            "the threshold root-find at d = {d} did not converge in {ROOT_ITERS} iterations \
             (target {p:e}, residual {g:e} at Delta = {x:e})"
        )))
    }
}

/// `∫_{|x| ≤ r} φ` for each radius, from the trigonometric interpolant of
/// the density (spectrally accurate; modes beyond the density's own band
/// limit `den.band` are dropped); NaN beyond the resolved radius.
pub fn central_mass(den: &Density1, radii: &[f64]) -> Result<Vec<f64>, EtdeError> {
    let mut planner = SpectralPlanner::new();
    let cut = CutMass::new(den, &mut planner)?;
    let l = den.resolved_radius();
    Ok(radii.iter().map(|&r| if r > l { f64::NAN } else { cut.eval(r.max(0.0)).0 }).collect())
}

/// `φ` upsampled `factor` times on the same cell, by zero-padding its
/// transform (exact for the band-limited interpolant).
pub(crate) fn upsample(den: &Density1, factor: usize) -> Result<(etde_kernels::Grid1, Vec<f64>), EtdeError> {
    let grid = den.grid;
    let mut planner = SpectralPlanner::new();
    let mut work = den.values.clone();
    let mut f = vec![Complex64::new(0.0, 0.0); grid.spectrum_len()];
    planner.forward(grid).process(&mut work, &mut f)?;
    let fine = etde_kernels::Grid1::with_half_width(grid.n() * factor, grid.half_width())?;
    let mut spec = vec![Complex64::new(0.0, 0.0); fine.spectrum_len()];
    let keep = grid.n() / 2; // drop the coarse Nyquist sample
    spec[..keep].copy_from_slice(&f[..keep]);
    let mut out = vec![0.0; fine.n()];
    planner.inverse(fine).process(&mut spec, &mut out)?;
    Ok((fine, out))
}

/// The evolution along thresholds root-found for `targets[d − 1] ∈ (0, 1)`
/// (`D` = their count), stopped early when `stop` says so
/// (`delays = "auto"`). `plant` gives `A`, `Σw` and `s` (its thresholds
/// are not read); `keep` the densities to keep.
pub(crate) fn along_targets(
    plant: &EvolutionProblem,
    keep: &DensitySelection,
    targets: &[f64],
    params: &EvolutionParams,
    stop: &mut dyn FnMut(&EvolutionResult) -> bool,
    par: Par,
    progress: &Progress,
) -> Result<EvolutionResult, EtdeError> {
    let (a, noise_var, delivery) = (plant.a, plant.noise_var, plant.delivery);
    for (i, &p) in targets.iter().enumerate() {
        if !(p.is_finite() && p > 0.0 && p < 1.0) {
            return Err(invalid(&format!("policy target p_γ,{}", i + 1), p, "a probability in (0, 1)"));
        }
    }
    let problem = EvolutionProblem { a, noise_var, thresholds: vec![1.0; targets.len()], delivery };
    problem.validate()?;
    // Every threshold inside the grid cell: φ_{d−1} is majorized by
    // N(0, P̂_{d−1}), so Δ_d ≤ z(p) √P̂_{d−1} with z the two-sided Gaussian
    // quantile of the target, and the cell's half-width c √P̂ covers it once
    // c ≥ z(p_min) (+ a margin). Small targets (z = 11.4 at 1e-30, 37 at
    // 1e-300) widen the grid instead of clipping their thresholds.
    let params = &widened_for_targets(params, targets);
    let mut planner = SpectralPlanner::new();
    let res = evolve_with_rule(
        &problem,
        params,
        keep,
        Inputs { delta_hint: 0.0, constant_from: super::evolve::constant_from(targets), par },
        |d, prev, _stepper, mixture| {
            let p = targets[d - 1];
            // Gaussian guess from the variance: P(|x| > Δ) = p.
            let sd = prev.variance().max(TINY).sqrt();
            let guess = gaussian_two_sided_quantile(p) * sd;
            if p < SMALL_P && mixture.enabled() {
                // Small targets: the mixture's tail, relatively accurate.
                let hi = 2.0 * prev.resolved_radius().max(guess);
                return mixture.solve(p, guess, hi).ok_or_else(|| {
                    EtdeError::Numerics(format!(
                        "target p_event at d = {d} is {p:e}: its threshold lies beyond {hi:.4e}, outside what the \
                         grid resolves (raise numerics.window_points or numerics.domain_sigmas)"
                    ))
                });
            }
            if p < GRID_RELATIVE_P {
                // The grid alone holds p to ~1e-16 absolute: no relative
                // accuracy for such a target.
                return Err(EtdeError::Numerics(format!(
                    "target p_event at d = {d} is {p:e}: below {GRID_RELATIVE_P:e} only the Gaussian-mixture tail \
                     meets a target to relative accuracy, and it is off ({}); shorten the horizon \
                     (thresholds.delays <= {}) or use targets >= {GRID_RELATIVE_P:e}",
                    mixture.disabled_because().unwrap_or("not available"),
                    d.saturating_sub(1).max(1)
                )));
            }
            let cut = CutMass::new(prev, &mut planner)?;
            cut.solve(p, guess, d)
        },
        stop,
        progress,
    )?;
    check_targets_met(&res, targets)?;
    Ok(res)
}

/// The settings with the grid widened so that every target's threshold
/// lies inside the cell: `φ_{d−1}` is majorized by `N(0, P̂_{d−1})`, so
/// `Δ_d ≤ z(p) √P̂_{d−1}` with `z` the two-sided Gaussian quantile of the
/// target, and the cell's half-width `c √P̂` covers it once `c ≥ z(p_min)`
/// (+ a margin).
pub(crate) fn widened_for_targets(params: &EvolutionParams, targets: &[f64]) -> EvolutionParams {
    let p_min = targets.iter().copied().fold(1.0, f64::min);
    EvolutionParams {
        domain_sigmas: params.domain_sigmas.max(1.05 * gaussian_two_sided_quantile(p_min) + 0.5),
        ..*params
    }
}

/// `Δ` with `P_den(|x| > Δ) = p` from the grid alone (targets of at least
/// [`GRID_RELATIVE_P`]; the class-resolved evolution has no mixture tail).
pub(crate) fn threshold_for_target(
    den: &Density1,
    p: f64,
    d: usize,
    planner: &mut SpectralPlanner,
) -> Result<f64, EtdeError> {
    if !(p.is_finite() && p > 0.0 && p < 1.0) {
        return Err(invalid(&format!("policy target p_γ,{d}"), p, "a probability in (0, 1)"));
    }
    if p < GRID_RELATIVE_P {
        return Err(EtdeError::Numerics(format!(
            "target p_event at d = {d} is {p:e}: below {GRID_RELATIVE_P:e} the evolution by failure-run class \
             cannot meet a target to relative accuracy; use targets >= {GRID_RELATIVE_P:e} or network.model = \"exact\""
        )));
    }
    let guess = gaussian_two_sided_quantile(p) * den.variance().max(TINY).sqrt();
    CutMass::new(den, planner)?.solve(p, guess, d)
}

/// Relative distance between a computed `p_γ,d` and its target beyond which
/// the target counts as missed (a clipped threshold, a grid that lost the
/// tail); root-finds meet targets to [`THRESHOLD_ROOT_TOL`]-level accuracy.
const TARGET_MISS: f64 = 1e-6;

/// Every `d` must meet its target to relative accuracy: an error naming the
/// first that does not.
pub(crate) fn check_targets_met(res: &EvolutionResult, targets: &[f64]) -> Result<(), EtdeError> {
    for (k, (&p, &t)) in res.p_event.iter().zip(targets).enumerate() {
        if (p - t).is_nan() || (p - t).abs() > TARGET_MISS * t {
            return Err(EtdeError::Numerics(format!(
                "target p_event at d = {} is {t:e} but the threshold {:.6e} gives {p:e} (the threshold was clipped \
                 to the grid or the tail is unresolved); raise numerics.domain_sigmas or numerics.window_points, \
                 or shorten the horizon",
                k + 1,
                res.thresholds[k]
            )));
        }
    }
    Ok(())
}

/// `r` with `P(|Z| > r) = p` for standard normal `Z`, by bisection on erfc
/// (a starting point only).
fn gaussian_two_sided_quantile(p: f64) -> f64 {
    // erfc underflows near 38.5: the bisection stays in its range.
    let stop = root::Bisection { width: 0.0, max_iters: 80 };
    root::bisect(0.0, 40.0, |mid| normal::two_sided_tail(mid, 1.0) > p, stop).x
}
