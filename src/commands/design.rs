//! `etde design`: the search (`crate::design`), the chosen design rerun by
//! `etde thresholds` (its table, with error estimates), and `--verify`:
//! the designed and the reference (the job's own) design simulated the
//! same way.

use crate::commands::{run_simulate, run_thresholds, SimulateOutput, ThresholdsOutput};
use crate::config;
use crate::design::{optimize, DesignProblem, DesignResult};
use crate::error::EtdeError;
use crate::par::Par;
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
}

/// The `simulate` job of a design: its thresholds (from `etde thresholds`
/// at the design) given as values, the policy removed, `[simulate]` from
/// the job (or defaults).
fn simulate_job(problem: &DesignProblem, table: &Table, th: &ThresholdsOutput) -> Result<Table, EtdeError> {
    let mut t = table.clone();
    t.remove("policy");
    t.remove("output");
    t.remove("numerics");
    let values =
        |k: usize| Value::Array(th.loops[k].result.thresholds.iter().map(|&d| Value::Float(d)).collect());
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
        let _ = problem;
        let s: Table = toml::from_str("periods = 20000\nwarmup = 200\nreplications = 40\nseed = 11\n")
            .map_err(|e| EtdeError::Numerics(e.to_string()))?;
        t.insert("simulate".into(), Value::Table(s));
    }
    Ok(t)
}

fn thresholds_at(table: &Table) -> Result<ThresholdsOutput, EtdeError> {
    let text = toml::to_string(table).map_err(|e| EtdeError::Numerics(e.to_string()))?;
    run_thresholds(config::thresholds_job(&config::parse(&text)?)?)
}

fn verify_one(
    problem: &DesignProblem,
    table: &Table,
    th: &ThresholdsOutput,
    par: Par,
) -> Result<Verified, EtdeError> {
    let t = simulate_job(problem, table, th)?;
    let text = toml::to_string(&t).map_err(|e| EtdeError::Numerics(e.to_string()))?;
    let parsed = config::parse(&text)?;
    let job = config::simulate_job(&parsed)?;
    let sim = run_simulate(&parsed, job, par, &|_| {})?;
    let counts: Vec<f64> = sim.job.loops.iter().map(|l| l.count as f64).collect();
    let types = &sim.result.types;
    let tv = types.iter().zip(&counts).map(|(ty, c)| c * ty.pred2.value).sum();
    let tse = types.iter().zip(&counts).map(|(ty, c)| (c * ty.pred2.se).powi(2)).sum::<f64>().sqrt();
    let worst = types
        .iter()
        .map(|ty| (ty.reliability.value, ty.reliability.se))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap_or((f64::NAN, f64::NAN));
    Ok(Verified { sim, total_variance: (tv, tse), worst_reliability: worst })
}

/// Parse, validate and run a design job given as TOML text.
pub fn run_design(text: &str, verify: bool, par: Par) -> Result<DesignOutput, EtdeError> {
    config::parse(text)?; // unknown keys and types, with the usual messages
    let table: Table = text.parse().map_err(|e| EtdeError::Numerics(format!("job file: {e}")))?;
    let problem = DesignProblem::new(&table)?;
    let result = optimize(&problem, par)?;
    let chosen = problem.job_at(&result.x)?;
    let thresholds = thresholds_at(&chosen)?;
    let verify = if verify {
        let designed = verify_one(&problem, &chosen, &thresholds, par)?;
        let reference = match &result.reference {
            Some((x, _)) => {
                let t = problem.job_at(x)?;
                let th = thresholds_at(&t)?;
                Some(verify_one(&problem, &t, &th, par)?)
            }
            None => None,
        };
        Some((designed, reference))
    } else {
        None
    };
    Ok(DesignOutput { problem, result, thresholds, verify })
}
