//! The search: a coarse scan of the box (a grid for one or two variables,
//! a Halton sample beyond), Nelder–Mead (argmin) from the best scan points
//! on a logistic parametrisation of the bounds, integer variables
//! enumerated; the result carries why it stopped, the sensitivity of the
//! optimum and the scanned landscape.

use super::evaluate::{evaluate, Evaluation};
use super::problem::DesignProblem;
use crate::error::EtdeError;
use crate::par::Par;
use crate::progress::Progress;
use argmin::core::{CostFunction, Error as ArgminError, Executor, State, TerminationStatus};
use argmin::solver::neldermead::NelderMead;
use std::sync::atomic::{AtomicUsize, Ordering};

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

/// One Nelder–Mead start: values, cost, why it stopped, iterations.
type StartResult = (Vec<f64>, f64, DesignStop, u64);

const PRIMES: [usize; 12] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37];

struct Cost<'a> {
    f: &'a (dyn Fn(&[f64]) -> f64 + Sync),
}

impl CostFunction for Cost<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, z: &Self::Param) -> Result<f64, ArgminError> {
        Ok((self.f)(z))
    }
}

/// The value at a dotted key of a table (the job's own design).
fn value_at(t: &toml::Table, key: &str) -> Option<f64> {
    let mut cur = toml::Value::Table(t.clone());
    for part in key.split('.') {
        cur = match cur {
            toml::Value::Table(t) => t.get(part)?.clone(),
            toml::Value::Array(a) => a.get(part.parse::<usize>().ok()?.checked_sub(1)?)?.clone(),
            _ => return None,
        };
    }
    cur.as_float().or(cur.as_integer().map(|i| i as f64)).or_else(|| cur.as_array()?.first()?.as_float())
}

/// Run the design. With no variables, the job's own design is evaluated
/// (stop reason "fixed"), e.g. to verify or calibrate it.
pub fn optimize(pb: &DesignProblem, par: Par, progress: &Progress) -> Result<DesignResult, EtdeError> {
    if pb.variables.is_empty() {
        let e = evaluate(pb, &[], progress)?;
        if let Some(v) = &e.violation {
            return Err(EtdeError::Numerics(format!("the job's own design is infeasible: {v}")));
        }
        return Ok(DesignResult {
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
        });
    }
    let count = AtomicUsize::new(0);
    let cont: Vec<usize> = (0..pb.variables.len()).filter(|&i| !pb.variables[i].integer).collect();
    let ints: Vec<usize> = (0..pb.variables.len()).filter(|&i| pb.variables[i].integer).collect();
    // Integer combinations (one integer variable at most is usual).
    let mut combos: Vec<Vec<f64>> = vec![vec![]];
    for &i in &ints {
        let v = &pb.variables[i];
        combos = combos
            .into_iter()
            .flat_map(|c| {
                (v.lower as i64..=v.upper as i64).map(move |k| [c.clone(), vec![k as f64]].concat())
            })
            .collect();
    }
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
    let eval = |x: &[f64]| -> Option<Evaluation> {
        count.fetch_add(1, Ordering::Relaxed);
        evaluate(pb, x, progress).ok()
    };
    let obj = pb.objective;
    let cost_of = |e: &Option<Evaluation>| e.as_ref().map_or(2e9, |e| e.cost(obj));
    // Scan points of the continuous variables.
    let nc = cont.len();
    let (scan_pts, grid): (Vec<Vec<f64>>, Option<Vec<usize>>) = if nc <= 2 {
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
    };
    let mut best: Option<(f64, Vec<f64>, Evaluation, DesignStop, u64)> = None;
    let mut landscape = None;
    for xi in &combos {
        let evals: Vec<Option<Evaluation>> =
            par.map_indexed(scan_pts.len(), |j| eval(&full(&scan_pts[j], xi)));
        progress.report("design: scan", scan_pts.len(), Some(scan_pts.len()));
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
        let starts: Vec<usize> =
            order.iter().copied().filter(|&j| cost_of(&evals[j]) < 1e9).take(pb.starts).collect();
        let runs: Vec<Result<StartResult, EtdeError>> = par.map_indexed(starts.len(), |s| {
            let z0 = to_z(&scan_pts[starts[s]]);
            let mut simplex = vec![z0.clone()];
            for k in 0..nc {
                let mut z = z0.clone();
                z[k] += if z0[k] > 0.0 { -0.6 } else { 0.6 };
                simplex.push(z);
            }
            let f = |z: &[f64]| cost_of(&eval(&full(&to_x(z), xi)));
            let solver = NelderMead::new(simplex)
                .with_sd_tolerance(1e-9)
                .map_err(|e| EtdeError::Numerics(format!("Nelder–Mead: {e}")))?;
            let res = Executor::new(Cost { f: &f }, solver)
                .configure(|s| s.max_iters(pb.max_iters))
                .run()
                .map_err(|e| EtdeError::Numerics(format!("Nelder–Mead: {e}")))?;
            let st = res.state();
            let z = st.get_best_param().cloned().unwrap_or(z0);
            let stop = match st.get_termination_status() {
                TerminationStatus::Terminated(r) => {
                    let w = format!("{r:?}");
                    if w.contains("MaxIters") {
                        DesignStop::MaxIters
                    } else if w.contains("Converged") {
                        DesignStop::Converged
                    } else {
                        DesignStop::Other(w)
                    }
                }
                TerminationStatus::NotTerminated => DesignStop::Other("not terminated".into()),
            };
            Ok((to_x(&z), st.get_best_cost(), stop, st.get_iter()))
        });
        for r in runs {
            let (xc, c, stop, it) = r?;
            let x = full(&xc, xi);
            if best.as_ref().is_none_or(|b| c < b.0) {
                if let Some(e) = eval(&x) {
                    best = Some((c, x, e, stop, it));
                }
            }
        }
        let is_best = best
            .as_ref()
            .is_some_and(|b| ints.iter().enumerate().all(|(k, &i)| (b.1[i] - xi[k]).abs() < 0.5));
        if landscape.is_none() || is_best {
            landscape = Some(Landscape {
                points: scan_pts.clone(),
                value: evals
                    .iter()
                    .map(|e| e.as_ref().filter(|e| e.violation.is_none()).map_or(f64::NAN, |e| e.value))
                    .collect(),
                feasible: evals
                    .iter()
                    .map(|e| u8::from(e.as_ref().is_some_and(|e| e.violation.is_none())))
                    .collect(),
                grid: grid.clone(),
                integers: xi.clone(),
            });
        }
    }
    let Some((_, x, e, stop, iterations)) = best else {
        // Infeasible everywhere: say which constraint binds at the least
        // bad scan point.
        let mid: Vec<f64> =
            pb.variables.iter().map(|v| 0.5 * (v.lower + v.upper).round().max(v.lower)).collect();
        let why = match evaluate(pb, &mid, progress) {
            Ok(e) => e.violation.unwrap_or_else(|| "no scan point was feasible".into()),
            Err(err) => err.to_string(),
        };
        return Err(EtdeError::Numerics(format!(
            "no feasible design in the bounds (every scan point fails a constraint; at the box's centre: {why}); \
             widen design.variables or relax design.variance_cap"
        )));
    };
    if let Some(v) = &e.violation {
        return Err(EtdeError::Numerics(format!("the search ended at an infeasible design: {v}")));
    }
    let mut sensitivity = Vec::new();
    let mut binding = Vec::new();
    for (i, v) in pb.variables.iter().enumerate() {
        let at = |t: f64| -> f64 {
            let mut y = x.clone();
            y[i] = t.clamp(v.lower, v.upper);
            eval(&y).filter(|e| e.violation.is_none()).map_or(f64::NAN, |f| f.value - e.value)
        };
        sensitivity.push(if v.integer {
            (at(x[i] - 1.0), at(x[i] + 1.0))
        } else {
            (at(x[i] * 0.99), at(x[i] * 1.01))
        });
        let span = v.upper - v.lower;
        binding.push(if v.integer {
            if (x[i] - v.lower).abs() < 0.5 {
                "lower"
            } else if (x[i] - v.upper).abs() < 0.5 {
                "upper"
            } else {
                "interior"
            }
        } else if x[i] - v.lower < 1e-3 * span {
            "lower"
        } else if v.upper - x[i] < 1e-3 * span {
            "upper"
        } else {
            "interior"
        });
    }
    let reference = pb
        .variables
        .iter()
        .map(|v| value_at(&pb.base, &v.key.replace("systems.*.", "systems.1.")))
        .collect::<Option<Vec<f64>>>()
        .and_then(|r| evaluate(pb, &r, progress).ok().map(|e| (r, e)));
    Ok(DesignResult {
        x,
        eval: e,
        stop,
        iterations,
        evaluations: count.load(Ordering::Relaxed),
        sensitivity,
        binding,
        landscape: landscape.expect("scanned"),
        reference,
    })
}
