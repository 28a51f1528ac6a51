//! Validation of a job for `etde evolve`.

use super::job::{DelaysSpec, DensitiesSpec, JobFile, ScalarOrMatrix, SystemSpec, ThresholdSpec};
use super::network::{network_choice, NetworkChoice, MAX_NODES};
use super::numerics::numerics;
use super::range::{finite, int_in, positive};
use crate::engine::scalar::{DensitySelection, EvolutionParams, EvolutionProblem};
use crate::error::{invalid, EtdeError};
use crate::tolerances as tol;

/// Densities written when `[output] densities` is not given: `d = 0..=64`.
pub(crate) const DEFAULT_DENSITIES_UP_TO: usize = 64;

/// A validated `evolve` job.
#[derive(Debug, Clone, PartialEq)]
pub struct EvolveJob {
    /// One scalar problem per loop type: one for `[system]` (`M` identical
    /// loops), one per `[[systems]]` table. `delivery` is a placeholder `1`
    /// until the network is solved, when `network` is not fixed.
    pub loops: Vec<EvolutionProblem>,
    /// Whether the job used `[[systems]]` (outputs go under `/loop_k/`).
    pub heterogeneous: bool,
    /// The network.
    pub network: NetworkChoice,
    /// Numerics.
    pub params: EvolutionParams,
    /// Per loop: whether `delays = "auto"` (then `loops[k].thresholds` are
    /// the given values, the last one repeating, and the horizon is chosen
    /// by `numerics.horizon_tol`).
    pub auto: Vec<bool>,
    /// Which densities are kept and written (`[output] densities`).
    pub densities: DensitySelection,
    /// Per loop type: how many identical loops (`[[systems]] count`, default
    /// 1; unused with `[system]`, where `network.nodes` counts).
    pub type_counts: Vec<usize>,
}

impl EvolveJob {
    /// Loops per type on a network of `nodes` (`[system]`: all of them).
    pub fn counts(&self, nodes: usize) -> Vec<usize> {
        counts_of(self.heterogeneous, &self.type_counts, nodes)
    }
}

/// Loops per type: the `[[systems]]` counts, or `nodes` for `[system]`.
pub(crate) fn counts_of(heterogeneous: bool, type_counts: &[usize], nodes: usize) -> Vec<usize> {
    if heterogeneous {
        type_counts.to_vec()
    } else {
        vec![nodes; type_counts.len().max(1)]
    }
}

/// Most `[[systems]]` tables (loop types) a job may list.
pub(crate) const MAX_LOOP_TYPES: usize = 1000;

/// `[[systems]] count` of each table (1 when absent); an error for
/// `[system]`, where `network.nodes` says how many.
pub(crate) fn type_counts(
    specs: &[(&SystemSpec, String)],
    heterogeneous: bool,
) -> Result<Vec<usize>, EtdeError> {
    specs
        .iter()
        .map(|(s, table)| match (s.count, heterogeneous) {
            (None, _) => Ok(1),
            (Some(_), false) => Err(invalid(
                &format!("{table}.count"),
                crate::error::GIVEN,
                "only for [[systems]] tables; with [system] network.nodes counts the identical loops",
            )),
            (Some(c), true) => int_in(&format!("{table}.count"), c, 1, MAX_NODES),
        })
        .collect::<Result<Vec<usize>, EtdeError>>()
        .and_then(|counts| {
            let total: usize = counts.iter().sum();
            if total > MAX_NODES as usize {
                Err(invalid("systems.count", format!("{total} loops in all"), "at most 100000 loops (M)"))
            } else {
                Ok(counts)
            }
        })
}

/// A validated `delays` key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Delays {
    /// A fixed horizon `D`.
    Count(usize),
    /// `"auto"`.
    Auto,
}

impl std::fmt::Display for Delays {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Delays::Count(d) => write!(f, "{d}"),
            Delays::Auto => f.write_str("\"auto\""),
        }
    }
}

/// Validate a `delays` key.
pub(crate) fn delays_of(spec: &DelaysSpec, key: &str) -> Result<Delays, EtdeError> {
    match spec {
        DelaysSpec::Count(d) => int_in(key, *d, 1, tol::MAX_DELAYS_LIMIT as i64).map(Delays::Count),
        DelaysSpec::Word(w) if w == "auto" => Ok(Delays::Auto),
        DelaysSpec::Word(w) => Err(invalid(key, format!("{w:?}"), "an integer in 1..=100000, or \"auto\"")),
    }
}

/// `[output] densities`.
pub(crate) fn densities_of(job: &JobFile) -> Result<DensitySelection, EtdeError> {
    let key = "output.densities";
    match job.output.as_ref().and_then(|o| o.densities.as_ref()) {
        None => Ok(DensitySelection::UpTo(DEFAULT_DENSITIES_UP_TO)),
        Some(DensitiesSpec::Word(w)) if w == "all" => Ok(DensitySelection::All),
        Some(DensitiesSpec::Word(w)) if w == "none" => Ok(DensitySelection::None),
        Some(DensitiesSpec::Word(w)) => {
            Err(invalid(key, format!("{w:?}"), "\"all\", \"none\", or a list of delays [d, …]"))
        }
        Some(DensitiesSpec::List(l)) => {
            if l.len() > tol::MAX_DELAYS_LIMIT {
                return Err(invalid(key, format!("{} entries", l.len()), "at most 100000 delays"));
            }
            let mut v = Vec::with_capacity(l.len());
            for (i, &d) in l.iter().enumerate() {
                v.push(int_in(&format!("{key}.{}", i + 1), d, 0, tol::MAX_DELAYS_LIMIT as i64)?);
            }
            v.sort_unstable();
            v.dedup();
            Ok(DensitySelection::List(v))
        }
    }
}

/// Loop tables with their key prefixes, and whether they came from `[[systems]]`.
pub(crate) type SystemTables<'a> = (Vec<(&'a SystemSpec, String)>, bool);

/// The loop tables of a job: one `[system]` (`false`) or the `[[systems]]`
/// tables (`true`), each with its key prefix for error messages.
pub(crate) fn system_tables<'a>(job: &'a JobFile, command: &str) -> Result<SystemTables<'a>, EtdeError> {
    match (&job.system, &job.systems) {
        (Some(_), Some(_)) => Err(invalid(
            "systems",
            "given together with [system]",
            "either one [system] or [[systems]] tables",
        )),
        (Some(s), None) => Ok((vec![(s, "system".to_string())], false)),
        (None, Some(v)) if v.len() > MAX_LOOP_TYPES => Err(invalid(
            "systems",
            format!("{} tables", v.len()),
            "at most 1000 loop types (use count = n for identical loops)",
        )),
        (None, Some(v)) if !v.is_empty() => {
            Ok((v.iter().enumerate().map(|(i, s)| (s, format!("systems.{}", i + 1))).collect(), true))
        }
        _ => Err(EtdeError::Missing {
            key: "system".into(),
            why: format!("`{command}` needs the plant: [system] with A and noise_cov, or [[systems]] tables"),
        }),
    }
}

/// Validate a parsed job for `evolve`.
pub fn evolve_job(job: &JobFile) -> Result<EvolveJob, EtdeError> {
    evolve_job_for(job, "evolve")
}

/// Validate a parsed job for `command` (`evolve` or `majorize`, which
/// evolves the same job); errors name the command actually run.
pub(crate) fn evolve_job_for(job: &JobFile, command: &str) -> Result<EvolveJob, EtdeError> {
    if job.policy.is_some() {
        return Err(EtdeError::Unsupported(format!(
            "[policy] (target event probabilities) in `{command}`; use `etde thresholds`, `{command}` takes \
             [thresholds] values"
        )));
    }
    let (specs, heterogeneous) = system_tables(job, command)?;
    let type_counts = type_counts(&specs, heterogeneous)?;
    let network = network_choice(job.network.as_ref(), heterogeneous.then_some(type_counts.iter().sum()))?;
    let delivery = match &network {
        NetworkChoice::Fixed { delivery, .. } => *delivery,
        NetworkChoice::Csma { .. } => 1.0,
    };
    let mut loops = Vec::with_capacity(specs.len());
    let mut auto = Vec::with_capacity(specs.len());
    for (spec, table) in &specs {
        if spec.policy.is_some() {
            return Err(invalid(
                &format!("{table}.policy"),
                crate::error::GIVEN,
                &format!("not used by `{command}` (use `etde thresholds`)"),
            ));
        }
        let (a, noise_var) = scalar_plant(spec, table)?;
        let (thresholds, is_auto) = match (&spec.thresholds, &job.thresholds) {
            (Some(t), _) => thresholds(t, &format!("{table}.thresholds"))?,
            (None, Some(t)) => thresholds(t, "thresholds")?,
            (None, None) => {
                return Err(EtdeError::Missing {
                    key: "thresholds".into(),
                    why: format!("`{command}` needs [thresholds] with values = [Δ_1, …] (and delays = D)"),
                })
            }
        };
        let problem = EvolutionProblem { a, noise_var, thresholds, delivery };
        problem.validate()?;
        loops.push(problem);
        auto.push(is_auto);
    }
    let params = numerics(job)?;
    let densities = densities_of(job)?;
    Ok(EvolveJob { loops, heterogeneous, network, params, auto, densities, type_counts })
}

fn scalar_of(v: &ScalarOrMatrix, key: &str) -> Result<(f64, usize), EtdeError> {
    match v {
        ScalarOrMatrix::Scalar(x) => Ok((*x, 1)),
        ScalarOrMatrix::Matrix(rows) => {
            let n = rows.len();
            if n == 0 {
                return Err(invalid(key, "[]", "a number or a non-empty square matrix"));
            }
            for (i, row) in rows.iter().enumerate() {
                if row.len() != n {
                    return Err(invalid(
                        key,
                        format!("a {n}-row matrix whose row {} has {} entries", i + 1, row.len()),
                        "a square matrix (every row as long as the number of rows)",
                    ));
                }
                if let Some(x) = row.iter().find(|x| !x.is_finite()) {
                    return Err(invalid(key, x, "finite entries"));
                }
            }
            Ok((rows[0][0], n))
        }
    }
}

/// `(A, Σw)` of a scalar plant.
pub(crate) fn scalar_plant(system: &SystemSpec, table: &str) -> Result<(f64, f64), EtdeError> {
    let a_key = format!("{table}.A");
    let q_key = format!("{table}.noise_cov");
    let a = system
        .a
        .as_ref()
        .ok_or_else(|| EtdeError::Missing { key: a_key.clone(), why: "the plant matrix is needed".into() })?;
    let q = system.noise_cov.as_ref().ok_or_else(|| EtdeError::Missing {
        key: q_key.clone(),
        why: "the noise covariance Σw is needed".into(),
    })?;
    let (a, na) = scalar_of(a, &a_key)?;
    let (q, nq) = scalar_of(q, &q_key)?;
    if na != nq {
        return Err(invalid(&q_key, format!("a {nq}×{nq} matrix"), &format!("the size of A ({na}×{na})")));
    }
    if na > 1 {
        return Err(EtdeError::Unsupported(format!(
            "{table}.A is {na}×{na} here: this command takes scalar plants; plants of order n run in `evolve`, \
             `thresholds` and `majorize` (one [system]) and in `simulate`"
        )));
    }
    Ok((finite(&a_key, a)?, positive(&q_key, q, "a variance")?))
}

/// The thresholds `Δ_1..Δ_D` of a `[thresholds]` table, and whether
/// `delays = "auto"` (then only the given values, the last repeating).
pub(crate) fn thresholds(spec: &ThresholdSpec, key: &str) -> Result<(Vec<f64>, bool), EtdeError> {
    let values = spec.values.as_ref().ok_or_else(|| EtdeError::Missing {
        key: format!("{key}.values"),
        why: "give the thresholds Δ_1, Δ_2, … (the last value repeats up to delays)".into(),
    })?;
    if values.is_empty() {
        return Err(invalid(&format!("{key}.values"), "[]", "a non-empty list of numbers > 0"));
    }
    if values.len() > tol::MAX_DELAYS_LIMIT {
        return Err(invalid(
            &format!("{key}.values"),
            format!("{} values", values.len()),
            "at most 100000 values (the longest horizon)",
        ));
    }
    for (i, &t) in values.iter().enumerate() {
        positive(&format!("{key}.values.{}", i + 1), t, "")?;
    }
    let d = match spec.delays.as_ref().map(|d| delays_of(d, &format!("{key}.delays"))).transpose()? {
        None => values.len(),
        Some(Delays::Count(d)) => d,
        Some(Delays::Auto) => return Ok((values.clone(), true)),
    };
    if values.len() > d {
        return Err(invalid(
            &format!("{key}.values"),
            format!("{} values", values.len()),
            &format!("at most delays = {d} values (the last one repeats up to delays)"),
        ));
    }
    let last = values[values.len() - 1];
    let mut out = values.clone();
    out.resize(d, last);
    Ok((out, false))
}

/// `--plot` draws the kept densities `φ_d`: refuse, before anything runs, a
/// selection that keeps none of `d = 0..=D` (`horizon` = `D`, `None` when
/// `delays = "auto"` decides it).
pub(crate) fn plot_needs_densities(sel: &DensitySelection, horizon: Option<usize>) -> Result<(), EtdeError> {
    let shown = match sel {
        DensitySelection::None => Some("\"none\"".to_string()),
        DensitySelection::List(l) if l.is_empty() => Some("[]".to_string()),
        DensitySelection::List(l) => match horizon {
            Some(d) if l.iter().all(|&k| k > d) => Some(format!("{l:?} (all beyond delays = {d})")),
            _ => None,
        },
        _ => None,
    };
    match shown {
        Some(v) => Err(invalid(
            "output.densities",
            v,
            "densities to draw with --plot (its figure shows the kept φ_d): \"all\" or a list of delays \
             within the horizon, or run without --plot",
        )),
        None => Ok(()),
    }
}
