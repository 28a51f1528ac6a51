//! The evolution `φ_0 → φ_1 → … → φ_D` for a scalar plant.

use super::params::EvolutionParams;
use super::step::{Density1, StepReport, StepSpec, Stepper};
use crate::error::{invalid, EtdeError};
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

    /// The majorizing variances `P̂_d = A² P̂_{d−1} + Σw`, `P̂_0 = Σw`,
    /// `d = 0..=D`.
    pub fn variance_bound(&self) -> Vec<f64> {
        let mut p = vec![self.noise_var; self.delays() + 1];
        for d in 1..p.len() {
            p[d] = self.a * self.a * p[d - 1] + self.noise_var;
        }
        p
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
    /// `P̂_d`, `d = 0..=D`.
    pub variance_bound: Vec<f64>,
    /// `∫ x φ_d`, `d = 0..=D`.
    pub mean: Vec<f64>,
    /// `φ_d` on its grid, `d = 0..=D`.
    pub densities: Vec<Density1>,
    /// Bound on the mass of `φ_d` outside its grid cell, `d = 0..=D`
    /// (`erfc(L_d / √(2 P̂_d))`, by majorization, Lemma 3).
    pub mass_outside_bound: Vec<f64>,
    /// Per-step diagnostics, `d = 1..=D`.
    pub steps: Vec<StepReport>,
}

/// Run the evolution with the given thresholds.
pub fn evolve(problem: &EvolutionProblem, params: &EvolutionParams) -> Result<EvolutionResult, EtdeError> {
    problem.validate()?;
    let given = problem.thresholds.clone();
    evolve_with_rule(problem, params, |d, _, _| Ok(given[d - 1]))
}

/// The evolution loop, with `rule(d, φ_{d−1}, stepper)` choosing `Δ_d`
/// (given values, or a root-find for a target event probability). The
/// thresholds in `problem` only fix `D` here.
pub(crate) fn evolve_with_rule(
    problem: &EvolutionProblem,
    params: &EvolutionParams,
    mut rule: impl FnMut(usize, &Density1, &mut Stepper) -> Result<f64, EtdeError>,
) -> Result<EvolutionResult, EtdeError> {
    let d_max = problem.delays();
    let bound = problem.variance_bound();
    let need: Vec<f64> = bound.iter().map(|p| params.domain_sigmas * p.sqrt()).collect();
    let abs_a = problem.a.abs();
    // With |A| > 1 the grid grows by |A| per step; start wide enough that
    // no padding is needed later.
    let l0 = if abs_a > 1.0 {
        need.iter().enumerate().map(|(d, l)| l / abs_a.powi(d as i32)).fold(need[0], f64::max)
    } else {
        need[0]
    };
    let mut stepper = Stepper::new(*params, problem.noise_var)?;
    let mut densities = Vec::with_capacity(d_max + 1);
    densities.push(stepper.initial(l0)?);
    let mut p_event = Vec::with_capacity(d_max);
    let mut thresholds = Vec::with_capacity(d_max);
    let mut steps = Vec::with_capacity(d_max);
    for d in 1..=d_max {
        let delta = rule(d, &densities[d - 1], &mut stepper)?;
        let spec = StepSpec { a: problem.a, delta, delivery: problem.delivery, min_half_width: need[d] };
        let (next, report) = stepper.step(&densities[d - 1], &spec)?;
        tracing::debug!(d, n = next.grid.n(), modes = report.modes, nodes = report.nodes, "step");
        p_event.push(report.p_event);
        thresholds.push(delta);
        steps.push(report);
        densities.push(next);
    }
    let mass_outside_bound = densities
        .iter()
        .zip(&bound)
        .map(|(den, &p)| normal::two_sided_tail(den.grid.half_width(), p))
        .collect();
    Ok(EvolutionResult {
        p_event,
        thresholds,
        variance_predicted: densities.iter().map(Density1::variance).collect(),
        variance_bound: bound,
        mean: densities.iter().map(|d| d.mean).collect(),
        densities,
        mass_outside_bound,
        steps,
    })
}
