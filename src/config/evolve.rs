//! Validation of a job for `etde evolve`.

use super::job::{JobFile, NetworkSpec, ScalarOrList, ScalarOrMatrix, SystemSpec};
use crate::error::{invalid, EtdeError};
use crate::evolution::{EvolutionParams, EvolutionProblem};

/// How the delivery probability was given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DeliverySource {
    /// `network.delivery = s`.
    Delivery,
    /// `network.busy = p` and `network.persistence = pα`: `s = pα (1 − p)`.
    Busy {
        /// `p`.
        busy: f64,
        /// `pα`.
        persistence: f64,
    },
}

/// A validated `evolve` job.
#[derive(Debug, Clone, PartialEq)]
pub struct EvolveJob {
    /// The scalar problem.
    pub problem: EvolutionProblem,
    /// Where `s` came from.
    pub delivery_source: DeliverySource,
    /// Numerics.
    pub params: EvolutionParams,
}

/// Validate a parsed job for `evolve`.
pub fn evolve_job(job: &JobFile) -> Result<EvolveJob, EtdeError> {
    if job.systems.is_some() {
        return Err(EtdeError::Unsupported(
            "[[systems]] (heterogeneous networks) need the network fixed point, which `evolve` does not have yet; \
             use one [system] with a fixed network.delivery or network.busy"
                .into(),
        ));
    }
    if job.policy.is_some() {
        return Err(EtdeError::Unsupported(
            "[policy] (target event probabilities) is for `etde thresholds`, which is not built yet; \
             `evolve` takes [thresholds] values"
                .into(),
        ));
    }
    let system = job.system.as_ref().ok_or_else(|| EtdeError::Missing {
        key: "system".into(),
        why: "`evolve` needs the plant: [system] with A and noise_cov".into(),
    })?;
    let (a, noise_var) = scalar_plant(system, "system")?;
    let thresholds = thresholds(job)?;
    let (delivery, delivery_source) = delivery(job.network.as_ref())?;
    let params = numerics(job)?;
    let problem = EvolutionProblem {
        a,
        noise_var,
        thresholds,
        delivery,
    };
    problem.validate()?;
    Ok(EvolveJob {
        problem,
        delivery_source,
        params,
    })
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
    let a = system.a.as_ref().ok_or_else(|| EtdeError::Missing {
        key: a_key.clone(),
        why: "the plant matrix is needed".into(),
    })?;
    let q = system.noise_cov.as_ref().ok_or_else(|| EtdeError::Missing {
        key: q_key.clone(),
        why: "the noise covariance Σw is needed".into(),
    })?;
    let (a, na) = scalar_of(a, &a_key)?;
    let (q, nq) = scalar_of(q, &q_key)?;
    if na != nq {
        return Err(invalid(
            &q_key,
            format!("a {nq}×{nq} matrix"),
            &format!("the size of A ({na}×{na})"),
        ));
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

fn thresholds(job: &JobFile) -> Result<Vec<f64>, EtdeError> {
    let spec = job.thresholds.as_ref().ok_or_else(|| EtdeError::Missing {
        key: "thresholds".into(),
        why: "`evolve` needs [thresholds] with values = [Δ_1, …] (and delays = D)".into(),
    })?;
    let values = spec.values.as_ref().ok_or_else(|| EtdeError::Missing {
        key: "thresholds.values".into(),
        why: "give the thresholds Δ_1, Δ_2, … (the last value repeats up to delays)".into(),
    })?;
    if values.is_empty() {
        return Err(invalid(
            "thresholds.values",
            "[]",
            "a non-empty list of numbers > 0",
        ));
    }
    for (i, &t) in values.iter().enumerate() {
        if !(t.is_finite() && t > 0.0) {
            return Err(invalid(
                &format!("thresholds.values[{i}]"),
                t,
                "a finite number > 0",
            ));
        }
    }
    let d = match spec.delays {
        None => values.len(),
        Some(d) if (1..=100_000).contains(&d) => d as usize,
        Some(d) => return Err(invalid("thresholds.delays", d, "an integer in 1..=100000")),
    };
    if values.len() > d {
        return Err(invalid(
            "thresholds.values",
            format!("{} values", values.len()),
            &format!("at most delays = {d} values (the last one repeats up to delays)"),
        ));
    }
    let last = values[values.len() - 1];
    let mut out = values.clone();
    out.resize(d, last);
    Ok(out)
}

fn unit_interval(key: &str, v: f64, open_low: bool, open_high: bool) -> Result<f64, EtdeError> {
    let ok_low = if open_low { v > 0.0 } else { v >= 0.0 };
    let ok_high = if open_high { v < 1.0 } else { v <= 1.0 };
    if v.is_finite() && ok_low && ok_high {
        Ok(v)
    } else {
        let range = format!(
            "a probability in {}0, 1{}",
            if open_low { "(" } else { "[" },
            if open_high { ")" } else { "]" }
        );
        Err(invalid(key, v, &range))
    }
}

fn delivery(net: Option<&NetworkSpec>) -> Result<(f64, DeliverySource), EtdeError> {
    let net = net.ok_or_else(|| EtdeError::Missing {
        key: "network".into(),
        why: "give [network] with delivery = s, or busy = p and persistence = pα".into(),
    })?;
    let fixed = |what: &str| -> Result<(), EtdeError> {
        for (k, present) in [
            ("nodes", net.nodes.is_some()),
            ("attempts", net.attempts.is_some()),
            ("model", net.model.is_some()),
        ] {
            if present {
                return Err(invalid(
                    &format!("network.{k}"),
                    "given",
                    &format!("not used when network.{what} is fixed (no network fixed point); remove it"),
                ));
            }
        }
        Ok(())
    };
    match (net.busy, net.delivery) {
        (Some(_), Some(_)) => Err(invalid(
            "network.busy",
            "given together with network.delivery",
            "one of busy or delivery, not both",
        )),
        (None, Some(s)) => {
            fixed("delivery")?;
            if net.persistence.is_some() {
                return Err(invalid(
                    "network.persistence",
                    "given",
                    "not used with a fixed network.delivery (s already includes it); remove it",
                ));
            }
            Ok((
                unit_interval("network.delivery", s, true, false)?,
                DeliverySource::Delivery,
            ))
        }
        (Some(p), None) => {
            fixed("busy")?;
            let p = unit_interval("network.busy", p, false, true)?;
            let pa = match &net.persistence {
                None => {
                    return Err(EtdeError::Missing {
                        key: "network.persistence".into(),
                        why: "a fixed busy probability needs the persistence pα (s = pα (1 − p))".into(),
                    })
                }
                Some(ScalarOrList::Scalar(x)) => unit_interval("network.persistence", *x, true, false)?,
                Some(ScalarOrList::List(_)) => {
                    return Err(invalid(
                        "network.persistence",
                        "a list",
                        "a single number with a fixed busy probability (per-attempt values need the network model)",
                    ))
                }
            };
            Ok((
                pa * (1.0 - p),
                DeliverySource::Busy {
                    busy: p,
                    persistence: pa,
                },
            ))
        }
        (None, None) => {
            if net.nodes.is_some() || net.attempts.is_some() || net.persistence.is_some() {
                Err(EtdeError::Unsupported(
                    "the network fixed point (nodes / attempts / persistence without a fixed delivery or busy) \
                     is planned but not built yet; give network.delivery = s or network.busy = p with persistence"
                        .into(),
                ))
            } else {
                Err(EtdeError::Missing {
                    key: "network.delivery".into(),
                    why: "give network.delivery = s, or network.busy = p and network.persistence = pα".into(),
                })
            }
        }
    }
}

fn int_in(key: &str, v: i64, lo: i64, hi: i64) -> Result<usize, EtdeError> {
    if (lo..=hi).contains(&v) {
        Ok(v as usize)
    } else {
        Err(invalid(key, v, &format!("an integer in {lo}..={hi}")))
    }
}

fn numerics(job: &JobFile) -> Result<EvolutionParams, EtdeError> {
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
