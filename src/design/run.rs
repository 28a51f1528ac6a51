//! `etde design`: the search (`crate::design`), the chosen design rerun by
//! `etde thresholds` (its table, with error estimates), and `--verify`:
//! the designed and the reference (the job's own) design simulated the
//! same way.

use crate::config;
use crate::design::{optimize, Calibration, DesignProblem, DesignResult};
use crate::error::EtdeError;
use crate::par::Par;
use crate::progress::Progress;
use crate::runs::{run_simulate, run_thresholds, SimulateOutput, ThresholdsOutput};
use toml::{Table, Value};

/// One design simulated: per loop type, and the objective's figures.
#[derive(Debug, Clone)]
pub struct Verified {
    /// The simulation.
    pub sim: SimulateOutput,
    /// Simulated total predicted-error variance (Σ_j M_j v_j) and its SE.
    pub total_variance: (f64, f64),
    /// Simulated worst reliability (min_j) and its SE.
    pub worst_reliability: (f64, f64),
    /// Whether every loop type's predicted-error second moment settled
    /// (a moment that does not settle fails the verification).
    pub settled: bool,
    /// Why not, per loop type that did not settle.
    pub unsettled: String,
    /// The run was too short to judge its settling (not a failure of the
    /// design: lengthen `[simulate] periods`).
    pub too_short: bool,
}

/// Everything `design` produces.
#[derive(Debug, Clone)]
pub struct DesignOutput {
    /// The problem.
    pub problem: DesignProblem,
    /// The search's result.
    pub result: DesignResult,
    /// `etde thresholds` on the chosen design.
    pub thresholds: ThresholdsOutput,
    /// `--verify`: (designed, reference).
    pub verify: Option<(Verified, Option<Verified>)>,
    /// `--calibrate`: the thresholds corrected by the Monte Carlo, and the
    /// calibrated design simulated.
    pub calibration: Option<(Calibration, Verified)>,
}

/// The `simulate` job of a design: its thresholds (from `etde thresholds`
/// at the design) given as values, the policy removed, `[simulate]` from
/// the job (or defaults).
fn simulate_job(table: &Table, th: &[Vec<f64>]) -> Result<Table, EtdeError> {
    let mut t = table.clone();
    t.remove("policy");
    t.remove("output");
    t.remove("numerics");
    let values = |k: usize| Value::Array(th[k].iter().map(|&d| Value::Float(d)).collect());
    if let Some(list) = t.get_mut("systems").and_then(|s| s.as_array_mut()) {
        for (k, s) in list.iter_mut().enumerate() {
            if let Some(s) = s.as_table_mut() {
                s.remove("policy");
                let mut th_t = Table::new();
                th_t.insert("values".into(), values(k));
                s.insert("thresholds".into(), Value::Table(th_t));
            }
        }
        t.remove("thresholds");
    } else {
        let mut th_t = Table::new();
        th_t.insert("values".into(), values(0));
        t.insert("thresholds".into(), Value::Table(th_t));
    }
    if !t.contains_key("simulate") {
        let s: Table = toml::from_str("periods = 20000\nwarmup = 200\nreplications = 40\nseed = 11\n")
            .map_err(|e| EtdeError::Internal(format!("a design job as TOML: {e}")))?;
        t.insert("simulate".into(), Value::Table(s));
    }
    Ok(t)
}

/// The simulation of `table` at thresholds `th` (its replications are not
/// counted on `progress`, only its evolutions).
fn simulate_at(
    table: &Table,
    th: &[Vec<f64>],
    par: Par,
    progress: &Progress,
) -> Result<SimulateOutput, EtdeError> {
    let t = simulate_job(table, th)?;
    let text = toml::to_string(&t).map_err(|e| EtdeError::Internal(format!("a design job as TOML: {e}")))?;
    let parsed = config::parse(&text)?;
    let job = config::simulate_job(&parsed)?;
    run_simulate(&parsed, job, par, &progress.without_items())
}

fn thresholds_of(th: &ThresholdsOutput) -> Vec<Vec<f64>> {
    th.loops.iter().map(|l| l.result.thresholds.clone()).collect()
}

fn verified(sim: SimulateOutput) -> Verified {
    let counts: Vec<f64> = sim.job.loops.iter().map(|l| l.count as f64).collect();
    let types = &sim.result.types;
    let tv = types.iter().zip(&counts).map(|(ty, c)| c * ty.pred2.value).sum();
    let tse = types.iter().zip(&counts).map(|(ty, c)| (c * ty.pred2.se).powi(2)).sum::<f64>().sqrt();
    let worst = types
        .iter()
        .map(|ty| (ty.reliability.value, ty.reliability.se))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap_or((f64::NAN, f64::NAN));
    let unsettled: Vec<String> = types
        .iter()
        .enumerate()
        .filter(|(_, ty)| !ty.settling.pred2.settled)
        .map(|(k, ty)| format!("loop type {}: {}", k + 1, ty.settling.pred2.reason))
        .collect();
    let too_short = types.iter().any(|ty| ty.settling.pred2.too_short);
    Verified {
        sim,
        total_variance: (tv, tse),
        worst_reliability: worst,
        settled: unsettled.is_empty(),
        unsettled: unsettled.join("; "),
        too_short,
    }
}

/// Validate what `--verify` and `--calibrate` simulate (the job's
/// `[simulate]` and plant, at the job's own design) before any search, so
/// that bad input there is reported in the job's keys up front.
pub(crate) fn check_verify(problem: &DesignProblem) -> Result<(), EtdeError> {
    let t = problem.reference_job()?;
    let loops = t.get("systems").and_then(|s| s.as_array()).map_or(1, |a| a.len().max(1));
    let job = simulate_job(&t, &vec![vec![1.0]; loops])?;
    let text =
        toml::to_string(&job).map_err(|e| EtdeError::Internal(format!("a design job as TOML: {e}")))?;
    config::simulate_job(&config::parse(&text)?).map(drop)
}

/// Parse, validate and run a design job given as TOML text.
pub(crate) fn run_design(
    text: &str,
    verify: bool,
    calibrate: bool,
    par: Par,
    progress: &Progress,
) -> Result<DesignOutput, EtdeError> {
    config::parse(text)?; // unknown keys and types, with the usual messages
    let table: Table =
        text.parse().map_err(|e| EtdeError::Internal(format!("a parsed job file read again: {e}")))?;
    let problem = DesignProblem::new(&table)?;
    if verify || calibrate {
        check_verify(&problem)?;
    }
    let result = optimize(&problem, par, progress)?;
    let chosen = problem.job_at(&result.x)?;
    let thresholds = run_thresholds(problem.point(&result.x)?, par, progress)?;
    let verify = if verify {
        let designed = verified(simulate_at(&chosen, &thresholds_of(&thresholds), par, progress)?);
        let reference = match &result.reference {
            Some((x, _)) => {
                let t = problem.job_at(x)?;
                let th = run_thresholds(problem.point(x)?, par, progress)?;
                Some(verified(simulate_at(&t, &thresholds_of(&th), par, progress)?))
            }
            None => None,
        };
        Some((designed, reference))
    } else {
        None
    };
    let calibration = if calibrate {
        let targets: Vec<Vec<f64>> = thresholds.loops.iter().map(|l| l.targets.clone()).collect();
        let variance: Vec<Vec<f64>> =
            thresholds.loops.iter().map(|l| l.result.variance_predicted.clone()).collect();
        let (cal, last) = crate::design::calibrate(
            &thresholds_of(&thresholds),
            &targets,
            &variance,
            &|th| simulate_at(&chosen, th, par, progress),
            progress,
        )?;
        let last = verified(last);
        let cal = crate::design::Calibration { converged: cal.converged && last.settled, ..cal };
        Some((cal, last))
    } else {
        None
    };
    Ok(DesignOutput { problem, result, thresholds, verify, calibration })
}
