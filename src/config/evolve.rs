//! Validation of a job for `etde evolve`.

use super::job::{JobFile, ScalarOrMatrix, SystemSpec, ThresholdSpec};
use super::network::{network_choice, NetworkChoice};
use crate::error::{invalid, EtdeError};
use crate::evolution::{EvolutionParams, EvolutionProblem};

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
        (None, Some(v)) if !v.is_empty() => {
            Ok((v.iter().enumerate().map(|(i, s)| (s, format!("systems[{i}]"))).collect(), true))
        }
        _ => Err(EtdeError::Missing {
            key: "system".into(),
            why: format!("`{command}` needs the plant: [system] with A and noise_cov, or [[systems]] tables"),
        }),
    }
}

/// Validate a parsed job for `evolve`.
pub fn evolve_job(job: &JobFile) -> Result<EvolveJob, EtdeError> {
    if job.policy.is_some() {
        return Err(EtdeError::Unsupported(
            "[policy] (target event probabilities) in `evolve`; use `etde thresholds`, `evolve` takes [thresholds] values"
                .into(),
        ));
    }
    let (specs, heterogeneous) = system_tables(job, "evolve")?;
    let network = network_choice(job.network.as_ref(), heterogeneous.then_some(specs.len()))?;
    let delivery = match &network {
        NetworkChoice::Fixed { delivery, .. } => *delivery,
        NetworkChoice::Csma { .. } => 1.0,
    };
    let mut loops = Vec::with_capacity(specs.len());
    for (spec, table) in &specs {
        if spec.policy.is_some() {
            return Err(invalid(
                &format!("{table}.policy"),
                "given",
                "not used by `evolve` (use `etde thresholds`)",
            ));
        }
        let (a, noise_var) = scalar_plant(spec, table)?;
        let thresholds = match (&spec.thresholds, &job.thresholds) {
            (Some(t), _) => thresholds(t, &format!("{table}.thresholds"))?,
            (None, Some(t)) => thresholds(t, "thresholds")?,
            (None, None) => {
                return Err(EtdeError::Missing {
                    key: "thresholds".into(),
                    why: "`evolve` needs [thresholds] with values = [Δ_1, …] (and delays = D)".into(),
                })
            }
        };
        let problem = EvolutionProblem { a, noise_var, thresholds, delivery };
        problem.validate()?;
        loops.push(problem);
    }
    let params = numerics(job)?;
    Ok(EvolveJob { loops, heterogeneous, network, params })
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
            "{table}.A is {na}×{na}; density evolution on grids is built for scalar plants (n = 1) so far, n = 2 is planned"
        )));
    }
    if !a.is_finite() {
        return Err(invalid(&a_key, a, "a finite number"));
    }
    if !(q.is_finite() && q > 0.0) {
        return Err(invalid(&q_key, q, "a finite number > 0 (a variance)"));
    }
    Ok((a, q))
}

pub(crate) fn thresholds(spec: &ThresholdSpec, key: &str) -> Result<Vec<f64>, EtdeError> {
    let values = spec.values.as_ref().ok_or_else(|| EtdeError::Missing {
        key: format!("{key}.values"),
        why: "give the thresholds Δ_1, Δ_2, … (the last value repeats up to delays)".into(),
    })?;
    if values.is_empty() {
        return Err(invalid(&format!("{key}.values"), "[]", "a non-empty list of numbers > 0"));
    }
    for (i, &t) in values.iter().enumerate() {
        if !(t.is_finite() && t > 0.0) {
            return Err(invalid(&format!("{key}.values[{i}]"), t, "a finite number > 0"));
        }
    }
    let d = match spec.delays {
        None => values.len(),
        Some(d) if (1..=100_000).contains(&d) => d as usize,
        Some(d) => return Err(invalid(&format!("{key}.delays"), d, "an integer in 1..=100000")),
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
    Ok(out)
}

/// An integer key in `lo..=hi`, as `usize`.
pub fn int_in_range(key: &str, v: i64, lo: i64, hi: i64) -> Result<usize, EtdeError> {
    int_in(key, v, lo, hi)
}

pub(crate) fn int_in(key: &str, v: i64, lo: i64, hi: i64) -> Result<usize, EtdeError> {
    if (lo..=hi).contains(&v) {
        Ok(v as usize)
    } else {
        Err(invalid(key, v, &format!("an integer in {lo}..={hi}")))
    }
}

pub(crate) fn numerics(job: &JobFile) -> Result<EvolutionParams, EtdeError> {
    let mut p = EvolutionParams::default();
    if let Some(n) = &job.numerics {
        if let Some(v) = n.panel_nodes {
            p.panel_nodes = int_in("numerics.panel_nodes", v, 2, 64)?;
        }
        if let Some(v) = n.panel_phase {
            p.panel_phase = v;
        }
        if let Some(v) = n.domain_sigmas {
            p.domain_sigmas = v;
        }
        if let Some(v) = n.band_eps {
            p.band_eps = v;
        }
        if let Some(v) = n.oversample {
            p.oversample = v;
        }
        if let Some(v) = n.min_points {
            p.min_points = int_in("numerics.min_points", v, 8, 1 << 26)?;
        }
        if let Some(v) = n.max_points {
            p.max_points = int_in("numerics.max_points", v, 8, 1 << 27)?;
        }
    }
    p.validate()?;
    Ok(p)
}
