//! The search: a coarse scan of the box (a grid for one or two variables,
//! a Halton sample beyond), Nelder–Mead (argmin) from the best scan points
//! on a logistic parametrisation of the bounds, integer variables
//! enumerated; the result carries why it stopped, the sensitivity of the
//! optimum and the scanned landscape.

use super::evaluate::{evaluate, evaluate_point, Evaluation, Point};
use super::problem::{DesignProblem, Variable};
use crate::error::EtdeError;
use crate::par::Par;
use crate::progress::Progress;
use crate::tolerances::{DESIGN_DIVERGING_COST, DESIGN_INFEASIBLE_COST, DESIGN_SIMPLEX_SD_TOL};
use argmin::core::{
    CostFunction, Error as ArgminError, Executor, State, TerminationReason, TerminationStatus,
};
use argmin::solver::neldermead::NelderMead;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Why the search stopped.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum DesignStop {
    /// The simplex's cost spread fell below its tolerance.
    Converged,
    /// `design.max_iters` reached.
    MaxIters,
    /// Any other reason argmin gives (text).
    Other(String),
}

impl DesignStop {
    /// The stop reason of an argmin run, from its termination status.
    pub(crate) fn from_status(status: &TerminationStatus) -> Self {
        match status {
            TerminationStatus::Terminated(TerminationReason::MaxItersReached) => Self::MaxIters,
            TerminationStatus::Terminated(TerminationReason::SolverConverged) => Self::Converged,
            TerminationStatus::Terminated(TerminationReason::TargetCostReached) => {
                Self::Other("target_cost".into())
            }
            TerminationStatus::Terminated(TerminationReason::Interrupt) => Self::Other("interrupted".into()),
            TerminationStatus::Terminated(TerminationReason::Timeout) => Self::Other("timeout".into()),
            TerminationStatus::Terminated(TerminationReason::SolverExit(why)) => Self::Other(why.clone()),
            TerminationStatus::NotTerminated => Self::Other("not terminated".into()),
        }
    }
}

/// The centre of a variable's box: the midpoint, rounded to the nearest
/// integer (within the bounds) for an integer variable such as
/// `network.attempts`.
fn box_centre(v: &Variable) -> f64 {
    let mid = 0.5 * (v.lower + v.upper);
    if v.integer {
        mid.round().clamp(v.lower, v.upper)
    } else {
        mid
    }
}

impl DesignStop {
    /// A word for files and tables.
    pub fn name(&self) -> String {
        match self {
            Self::Converged => "converged".into(),
            Self::MaxIters => "max_iters".into(),
            Self::Other(s) => s.clone(),
        }
    }
}

/// The scanned landscape.
#[derive(Debug, Clone, PartialEq)]
pub struct Landscape {
    /// Points (values of the continuous variables), row per point.
    pub points: Vec<Vec<f64>>,
    /// The objective there (NaN where infeasible or failed).
    pub value: Vec<f64>,
    /// Feasible (1) or not (0).
    pub feasible: Vec<u8>,
    /// For one or two variables: points per axis (a grid, row-major).
    pub grid: Option<Vec<usize>>,
    /// The integer variables' values the scan ran at.
    pub integers: Vec<f64>,
}

/// The result of `design`.
#[derive(Debug, Clone)]
pub struct DesignResult {
    /// The chosen values, one per variable (job order).
    pub x: Vec<f64>,
    /// Its evaluation.
    pub eval: Evaluation,
    /// Why the best start's search stopped.
    pub stop: DesignStop,
    /// Nelder–Mead iterations of the best start.
    pub iterations: u64,
    /// Objective evaluations in all (scan and searches).
    pub evaluations: usize,
    /// Objective change for −1 % and +1 % in each variable (±1 for integers).
    pub sensitivity: Vec<(f64, f64)>,
    /// Per variable: "lower", "upper" or "interior".
    pub binding: Vec<&'static str>,
    /// The scan.
    pub landscape: Landscape,
    /// The job's own values (the hand-picked design) and their evaluation.
    pub reference: Option<(Vec<f64>, Evaluation)>,
}

fn halton(i: usize, base: usize) -> f64 {
    let (mut f, mut r, mut k) = (1.0, 0.0, i);
    while k > 0 {
        f /= base as f64;
        r += f * (k % base) as f64;
        k /= base;
    }
    r
}

/// A design point's evaluation as the search uses it (`None`: infeasible).
type PointEval<'a> = dyn Fn(&[f64]) -> Result<Option<Evaluation>, EtdeError> + 'a;

/// One Nelder–Mead start: values, cost, why it stopped, iterations.
type StartResult = (Vec<f64>, f64, DesignStop, u64);

const PRIMES: [usize; 12] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37];

/// The search's cost; an evaluation error stops the run and is kept (as
/// itself, not as argmin's text) for the caller.
struct Cost<'a> {
    f: &'a (dyn Fn(&[f64]) -> Result<f64, EtdeError> + Sync),
    failed: &'a Mutex<Option<EtdeError>>,
}

impl CostFunction for Cost<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, z: &Self::Param) -> Result<f64, ArgminError> {
        (self.f)(z).map_err(|e| {
            let text = e.to_string();
            if let Ok(mut slot) = self.failed.lock() {
                slot.get_or_insert(e);
            }
            ArgminError::msg(text)
        })
    }
}

/// Run the design. With no variables, the job's own design is evaluated
/// (stop reason "fixed"), e.g. to verify or calibrate it.
pub fn optimize(pb: &DesignProblem, par: Par, progress: &Progress) -> Result<DesignResult, EtdeError> {
    if pb.variables.is_empty() {
        return fixed_design(pb, progress);
    }
    search(pb, par, progress)
}

/// No variables: the job's own design, evaluated.
fn fixed_design(pb: &DesignProblem, progress: &Progress) -> Result<DesignResult, EtdeError> {
    {
        let e = evaluate(pb, &[], progress)?;
        if let Some(v) = &e.violation {
            return Err(EtdeError::Numerics(format!("the job's own design is infeasible: {v}")));
        }
        Ok(DesignResult {
            x: vec![],
            eval: e.clone(),
            stop: DesignStop::Other("fixed".into()),
            iterations: 0,
            evaluations: 1,
            sensitivity: vec![],
            binding: vec![],
            landscape: Landscape {
                points: vec![],
                value: vec![],
                feasible: vec![],
                grid: None,
                integers: vec![],
            },
            reference: Some((vec![], e)),
        })
    }
}

/// Every combination of the integer variables' values (one integer
/// variable at most is usual).
fn integer_combos(pb: &DesignProblem, ints: &[usize]) -> Vec<Vec<f64>> {
    let mut combos: Vec<Vec<f64>> = vec![vec![]];
    for &i in ints {
        let v = &pb.variables[i];
        combos = combos
            .into_iter()
            .flat_map(|c| {
                (v.lower as i64..=v.upper as i64).map(move |k| [c.clone(), vec![k as f64]].concat())
            })
            .collect();
    }
    combos
}

/// The scan points of the continuous variables `cont`: a grid of
/// `pb.scan` per axis for one or two (with its shape), a Halton sample
/// beyond.
fn scan_points(pb: &DesignProblem, cont: &[usize]) -> (Vec<Vec<f64>>, Option<Vec<usize>>) {
    let nc = cont.len();
    if nc <= 2 {
        let k = pb.scan;
        let axis = |i: usize| -> Vec<f64> {
            let v = &pb.variables[cont[i]];
            (0..k).map(|j| v.lower + (v.upper - v.lower) * j as f64 / (k - 1) as f64).collect()
        };
        let axes: Vec<Vec<f64>> = (0..nc).map(axis).collect();
        let pts = if nc == 1 {
            axes[0].iter().map(|&a| vec![a]).collect()
        } else {
            axes[0].iter().flat_map(|&a| axes[1].iter().map(move |&b| vec![a, b])).collect()
        };
        (pts, Some(vec![k; nc]))
    } else {
        let m = pb.scan * pb.scan * nc;
        let pts = (1..=m)
            .map(|i| {
                (0..nc)
                    .map(|d| {
                        let v = &pb.variables[cont[d]];
                        v.lower + (v.upper - v.lower) * halton(i, PRIMES[d % PRIMES.len()])
                    })
                    .collect()
            })
            .collect();
        (pts, None)
    }
}

/// One Nelder–Mead run from `z0` on the cost `f` (unconstrained `z`), with a
/// first simplex of steps ±0.6 towards the box's middle.
fn nelder_mead(
    z0: Vec<f64>,
    f: &(dyn Fn(&[f64]) -> Result<f64, EtdeError> + Sync),
    max_iters: u64,
) -> Result<(Vec<f64>, f64, DesignStop, u64), EtdeError> {
    let mut simplex = vec![z0.clone()];
    for k in 0..z0.len() {
        let mut z = z0.clone();
        z[k] += if z0[k] > 0.0 { -0.6 } else { 0.6 };
        simplex.push(z);
    }
    let failed = Mutex::new(None);
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(DESIGN_SIMPLEX_SD_TOL)
        .map_err(|e| EtdeError::Numerics(format!("Nelder–Mead: {e}")))?;
    let res = Executor::new(Cost { f, failed: &failed }, solver)
        .configure(|s| s.max_iters(max_iters))
        .run()
        .map_err(|e| match failed.lock().ok().and_then(|mut slot| slot.take()) {
            Some(err) => err,
            None => EtdeError::Numerics(format!("Nelder–Mead: {e}")),
        })?;
    let st = res.state();
    let z = st.get_best_param().cloned().unwrap_or(z0);
    Ok((z, st.get_best_cost(), DesignStop::from_status(st.get_termination_status()), st.get_iter()))
}

/// Which bound a variable's value binds: "lower", "upper" or "interior"
/// (within 0.5 for integers, 1e-3 of the span otherwise).
fn binding_of(v: &Variable, x: f64) -> &'static str {
    let span = v.upper - v.lower;
    if v.integer {
        if (x - v.lower).abs() < 0.5 {
            "lower"
        } else if (x - v.upper).abs() < 0.5 {
            "upper"
        } else {
            "interior"
        }
    } else if x - v.lower < 1e-3 * span {
        "lower"
    } else if v.upper - x < 1e-3 * span {
        "upper"
    } else {
        "interior"
    }
}

/// No scan point feasible: an error naming the constraint that fails at
/// the box's centre.
fn no_feasible_design(pb: &DesignProblem, progress: &Progress) -> EtdeError {
    let mid: Vec<f64> = pb.variables.iter().map(box_centre).collect();
    let why = match evaluate(pb, &mid, progress) {
        Ok(e) => e.violation.unwrap_or_else(|| "no scan point was feasible".into()),
        Err(err) => err.to_string(),
    };
    EtdeError::Numerics(format!(
        "no feasible design in the bounds (every scan point fails a constraint; at the box's centre: {why}); \
         widen design.variables or relax design.variance_cap"
    ))
}

/// The job's own values of the variables and their evaluation, unless
/// the job lacks one or it is infeasible (errors propagate).
fn reference_design(
    pb: &DesignProblem,
    progress: &Progress,
) -> Result<Option<(Vec<f64>, Evaluation)>, EtdeError> {
    Ok(match pb.own_values() {
        Some(r) => match evaluate_point(pb, r, progress)? {
            Point::Evaluated(e) => Some((r.to_vec(), e)),
            Point::Infeasible(_) => None,
        },
        None => None,
    })
}

/// The scanned landscape at the integer values `xi`.
fn landscape_of(
    scan_pts: &[Vec<f64>],
    evals: &[Option<Evaluation>],
    grid: &Option<Vec<usize>>,
    xi: &[f64],
) -> Landscape {
    Landscape {
        points: scan_pts.to_vec(),
        value: evals
            .iter()
            .map(|e| e.as_ref().filter(|e| e.violation.is_none()).map_or(f64::NAN, |e| e.value))
            .collect(),
        feasible: evals.iter().map(|e| u8::from(e.as_ref().is_some_and(|e| e.violation.is_none()))).collect(),
        grid: grid.clone(),
        integers: xi.to_vec(),
    }
}

/// Objective change for −1 % and +1 % in each variable (±1 for integers),
/// NaN where the moved point is infeasible.
fn sensitivity_of(
    pb: &DesignProblem,
    x: &[f64],
    e: &Evaluation,
    eval: &PointEval<'_>,
) -> Result<Vec<(f64, f64)>, EtdeError> {
    let mut sensitivity = Vec::new();
    for (i, v) in pb.variables.iter().enumerate() {
        let at = |t: f64| -> Result<f64, EtdeError> {
            let mut y = x.to_vec();
            y[i] = t.clamp(v.lower, v.upper);
            Ok(eval(&y)?.filter(|e| e.violation.is_none()).map_or(f64::NAN, |f| f.value - e.value))
        };
        sensitivity.push(if v.integer {
            (at(x[i] - 1.0)?, at(x[i] + 1.0)?)
        } else {
            (at(x[i] * 0.99)?, at(x[i] * 1.01)?)
        });
    }
    Ok(sensitivity)
}

/// The scan, the searches and the result, for at least one variable.
fn search(pb: &DesignProblem, par: Par, progress: &Progress) -> Result<DesignResult, EtdeError> {
    let count = AtomicUsize::new(0);
    let cont: Vec<usize> = (0..pb.variables.len()).filter(|&i| !pb.variables[i].integer).collect();
    let ints: Vec<usize> = (0..pb.variables.len()).filter(|&i| pb.variables[i].integer).collect();
    let combos = integer_combos(pb, &ints);
    let full = |xc: &[f64], xi: &[f64]| -> Vec<f64> {
        let mut x = vec![0.0; pb.variables.len()];
        for (k, &i) in cont.iter().enumerate() {
            x[i] = xc[k];
        }
        for (k, &i) in ints.iter().enumerate() {
            x[i] = xi[k];
        }
        x
    };
    // Infeasible points have no evaluation (None); errors propagate.
    let eval = |x: &[f64]| -> Result<Option<Evaluation>, EtdeError> {
        count.fetch_add(1, Ordering::Relaxed);
        Ok(match evaluate_point(pb, x, progress)? {
            Point::Evaluated(e) => Some(e),
            Point::Infeasible(_) => None,
        })
    };
    let obj = pb.objective;
    let cost_of = |e: &Option<Evaluation>| e.as_ref().map_or(DESIGN_INFEASIBLE_COST, |e| e.cost(obj));
    let (scan_pts, grid) = scan_points(pb, &cont);
    let mut best: Option<(f64, Vec<f64>, Evaluation, DesignStop, u64)> = None;
    let mut landscape = None;
    for xi in &combos {
        let evals: Vec<Option<Evaluation>> = par
            .map_indexed(scan_pts.len(), |j| eval(&full(&scan_pts[j], xi)))
            .into_iter()
            .collect::<Result<_, _>>()?;
        progress.report_or_stop("design: scan", scan_pts.len(), Some(scan_pts.len()))?;
        let mut order: Vec<usize> = (0..scan_pts.len()).collect();
        order.sort_by(|&a, &b| cost_of(&evals[a]).total_cmp(&cost_of(&evals[b])));
        // Nelder–Mead from the best feasible scan points, on z = logit of
        // the position within the bounds.
        let lo: Vec<f64> = cont.iter().map(|&i| pb.variables[i].lower).collect();
        let hi: Vec<f64> = cont.iter().map(|&i| pb.variables[i].upper).collect();
        let to_x = |z: &[f64]| -> Vec<f64> {
            z.iter().enumerate().map(|(k, &z)| lo[k] + (hi[k] - lo[k]) / (1.0 + (-z).exp())).collect()
        };
        let to_z = |x: &[f64]| -> Vec<f64> {
            x.iter()
                .enumerate()
                .map(|(k, &x)| {
                    let u = ((x - lo[k]) / (hi[k] - lo[k])).clamp(1e-4, 1.0 - 1e-4);
                    (u / (1.0 - u)).ln()
                })
                .collect()
        };
        let starts: Vec<usize> = order
            .iter()
            .copied()
            .filter(|&j| cost_of(&evals[j]) < DESIGN_DIVERGING_COST)
            .take(pb.starts)
            .collect();
        let runs: Vec<Result<StartResult, EtdeError>> = par.map_indexed(starts.len(), |s| {
            let f = |z: &[f64]| eval(&full(&to_x(z), xi)).map(|e| cost_of(&e));
            let (z, c, stop, it) = nelder_mead(to_z(&scan_pts[starts[s]]), &f, pb.max_iters)?;
            Ok((to_x(&z), c, stop, it))
        });
        for r in runs {
            let (xc, c, stop, it) = r?;
            let x = full(&xc, xi);
            if best.as_ref().is_none_or(|b| c < b.0) {
                if let Some(e) = eval(&x)? {
                    best = Some((c, x, e, stop, it));
                }
            }
        }
        let is_best = best
            .as_ref()
            .is_some_and(|b| ints.iter().enumerate().all(|(k, &i)| (b.1[i] - xi[k]).abs() < 0.5));
        if landscape.is_none() || is_best {
            landscape = Some(landscape_of(&scan_pts, &evals, &grid, xi));
        }
    }
    let Some((_, x, e, stop, iterations)) = best else {
        return Err(no_feasible_design(pb, progress));
    };
    if let Some(v) = &e.violation {
        return Err(EtdeError::Numerics(format!("the search ended at an infeasible design: {v}")));
    }
    let sensitivity = sensitivity_of(pb, &x, &e, &eval)?;
    let binding = pb.variables.iter().zip(&x).map(|(v, &xv)| binding_of(v, xv)).collect();
    let reference = reference_design(pb, progress)?;
    Ok(DesignResult {
        x,
        eval: e,
        stop,
        iterations,
        evaluations: count.load(Ordering::Relaxed),
        sensitivity,
        binding,
        landscape: landscape.ok_or_else(|| EtdeError::Internal("the design scanned no point".into()))?,
        reference,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn var(lower: f64, upper: f64, integer: bool) -> Variable {
        Variable { key: "policy.p_event".into(), lower, upper, integer }
    }

    #[test]
    fn the_box_centre_lies_in_the_box() {
        // Continuous: the midpoint, not rounded (it used to be 0.005 here).
        let c = box_centre(&var(0.01, 0.2, false));
        assert!((c - 0.105).abs() < 1e-15, "{c}");
        // Integer (attempts R): the midpoint rounded, within the bounds.
        assert_eq!(box_centre(&var(1.0, 4.0, true)).to_bits(), 3.0f64.to_bits());
        assert_eq!(box_centre(&var(2.0, 2.0, true)).to_bits(), 2.0f64.to_bits());
        assert_eq!(box_centre(&var(3.0, 8.0, true)).to_bits(), 6.0f64.to_bits());
    }

    #[test]
    fn the_stop_reason_is_argmins_reason_not_its_debug_text() {
        let t = |r: TerminationReason| DesignStop::from_status(&TerminationStatus::Terminated(r));
        assert_eq!(t(TerminationReason::MaxItersReached), DesignStop::MaxIters);
        assert_eq!(t(TerminationReason::SolverConverged), DesignStop::Converged);
        // A solver's own words are not searched for "MaxIters"/"Converged".
        let why = "inner MaxIters exceeded";
        assert_eq!(t(TerminationReason::SolverExit(why.into())), DesignStop::Other(why.into()));
        assert_eq!(t(TerminationReason::Interrupt).name(), "interrupted");
        assert_eq!(DesignStop::from_status(&TerminationStatus::NotTerminated).name(), "not terminated");
    }
}
