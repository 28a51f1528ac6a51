//! Validation of a job for `etde thresholds`.

use super::evolve::{delays_of, densities_of, scalar_plant, system_tables, type_counts, Delays};
use super::job::{JobFile, PolicySpec, ScalarOrList};
use super::network::{network_choice, NetworkChoice};
use super::numerics::numerics;
use crate::engine::scalar::{DensitySelection, EvolutionParams};
use crate::error::{invalid, EtdeError};
use crate::model::policy::{Policy, RateOf};

/// One loop type of a `thresholds` job.
#[derive(Debug, Clone, PartialEq)]
pub struct ThresholdLoop {
    /// `A`.
    pub a: f64,
    /// `Σw`.
    pub noise_var: f64,
    /// The policy.
    pub policy: Policy,
    /// Its targets `p_γ,d`, `d = 1..=D` (empty for `kind = "rate"`).
    pub targets: Vec<f64>,
    /// The job key of its policy table (`policy`, or `systems.K.policy`
    /// where the loop type gives its own), which errors name.
    pub policy_key: String,
}

/// A validated `thresholds` job.
#[derive(Debug, Clone, PartialEq)]
pub struct ThresholdsJob {
    /// Loop types: one for `[system]` (`M` identical loops), or one per
    /// `[[systems]]` table.
    pub loops: Vec<ThresholdLoop>,
    /// Whether the job used `[[systems]]` (outputs go under `/loop_k/`).
    pub heterogeneous: bool,
    /// The network.
    pub network: NetworkChoice,
    /// `D` (with `auto`: the longest horizon tried, `numerics.max_delays`).
    pub delays: usize,
    /// Whether `delays = "auto"`.
    pub auto: bool,
    /// Numerics.
    pub params: EvolutionParams,
    /// Which densities are kept and written (`[output] densities`).
    pub densities: DensitySelection,
    /// Per loop type: `[[systems]] count` (default 1).
    pub type_counts: Vec<usize>,
}

impl ThresholdsJob {
    /// Loops per type on a network of `nodes` (`[system]`: all of them).
    pub fn counts(&self, nodes: usize) -> Vec<usize> {
        super::evolve::counts_of(self.heterogeneous, &self.type_counts, nodes)
    }

    /// The loop types along their targets, `counts[k]` loops of type `k`.
    pub(crate) fn loop_types(&self, counts: &[usize]) -> Vec<crate::model::joint::LoopType> {
        self.loops
            .iter()
            .zip(counts)
            .map(|(l, &count)| crate::model::joint::LoopType {
                a: l.a,
                noise_var: l.noise_var,
                schedule: crate::engine::Schedule::Targets(l.targets.clone()),
                count,
                auto: self.auto,
            })
            .collect()
    }
}

pub(super) fn policy_of(spec: &PolicySpec, key: &str) -> Result<Policy, EtdeError> {
    let scalar = |k: &str| -> Result<f64, EtdeError> {
        match &spec.p_event {
            Some(ScalarOrList::Scalar(p)) => Ok(*p),
            Some(ScalarOrList::List(_)) => {
                Err(invalid(&format!("{key}.p_event"), "a list", &format!("one number for kind = \"{k}\"")))
            }
            None => Err(EtdeError::Missing {
                key: format!("{key}.p_event"),
                why: format!("kind = \"{k}\" needs p_event"),
            }),
        }
    };
    let unused = |name: &str, present: bool| -> Result<(), EtdeError> {
        if present {
            Err(invalid(
                &format!("{key}.{name}"),
                crate::error::GIVEN,
                &format!("not used by kind = \"{}\"; remove it", spec.kind),
            ))
        } else {
            Ok(())
        }
    };
    if spec.kind != "rate" {
        unused("rate", spec.rate.is_some())?;
        unused("rate_of", spec.rate_of.is_some())?;
    }
    match spec.kind.as_str() {
        "rate" => rate_policy(spec, key),
        "constant" => {
            unused("eta", spec.eta.is_some())?;
            unused("mu", spec.mu.is_some())?;
            Ok(Policy::Constant(scalar("constant")?))
        }
        "additive" => {
            unused("mu", spec.mu.is_some())?;
            let eta = spec.eta.ok_or_else(|| EtdeError::Missing {
                key: format!("{key}.eta"),
                why: "kind = \"additive\" needs eta".into(),
            })?;
            Ok(Policy::Additive { first: scalar("additive")?, eta })
        }
        "exponential" => {
            unused("eta", spec.eta.is_some())?;
            let mu = spec.mu.ok_or_else(|| EtdeError::Missing {
                key: format!("{key}.mu"),
                why: "kind = \"exponential\" needs mu".into(),
            })?;
            Ok(Policy::Exponential { first: scalar("exponential")?, mu })
        }
        "table" => {
            unused("eta", spec.eta.is_some())?;
            unused("mu", spec.mu.is_some())?;
            match &spec.p_event {
                Some(ScalarOrList::List(l)) => Ok(Policy::Table(l.clone())),
                Some(ScalarOrList::Scalar(p)) => Ok(Policy::Table(vec![*p])),
                None => Err(EtdeError::Missing {
                    key: format!("{key}.p_event"),
                    why: "kind = \"table\" needs p_event = [values]".into(),
                }),
            }
        }
        other => Err(invalid(
            &format!("{key}.kind"),
            format!("{other:?}"),
            "one of \"constant\", \"additive\", \"exponential\", \"table\", \"rate\"",
        )),
    }
}

/// `kind = "rate"`: `rate = α` in (0, 1), `rate_of = "events" |
/// "deliveries"`; the keys of the target policies are refused.
fn rate_policy(spec: &PolicySpec, key: &str) -> Result<Policy, EtdeError> {
    for (name, present) in
        [("p_event", spec.p_event.is_some()), ("eta", spec.eta.is_some()), ("mu", spec.mu.is_some())]
    {
        if present {
            return Err(invalid(
                &format!("{key}.{name}"),
                crate::error::GIVEN,
                "not used by kind = \"rate\", whose one threshold is root-found for the long-run rate; remove it",
            ));
        }
    }
    let alpha = spec.rate.ok_or_else(|| EtdeError::Missing {
        key: format!("{key}.rate"),
        why: "kind = \"rate\" needs rate = alpha in (0, 1), the long-run events (or deliveries) per period"
            .into(),
    })?;
    let rate = super::range::rate(&format!("{key}.rate"), alpha)?;
    let of = match spec.rate_of.as_deref() {
        None | Some("events") => RateOf::Events,
        Some("deliveries") => RateOf::Deliveries,
        Some(other) => {
            return Err(invalid(
                &format!("{key}.rate_of"),
                format!("{other:?}"),
                "\"events\" or \"deliveries\"",
            ))
        }
    };
    Ok(Policy::Rate { rate, of })
}

/// The targets of a loop's policy for the job's horizon (`delays`, or
/// with `auto` the longest tried; a table's values then repeat their last);
/// `key` names the policy table in errors.
pub(crate) fn policy_targets(
    policy: &Policy,
    delays: usize,
    auto: bool,
    key: &str,
) -> Result<Vec<f64>, EtdeError> {
    if auto && policy.limit() <= 0.0 {
        return Err(invalid(
            &format!("{key}.kind"),
            format!("{:?} with delays = \"auto\"", policy.kind()),
            "a policy whose event probabilities do not vanish: p_gamma,d -> 0 geometrically makes \
             them summable, so the idle chain has no steady state and no horizon is long enough; \
             give a fixed delays",
        ));
    }
    match (policy, auto) {
        (Policy::Rate { .. }, _) => Ok(Vec::new()),
        (Policy::Table(t), true) => {
            let mut v = policy.targets(t.len().max(1), key)?;
            let last = *v.last().unwrap_or(&0.5);
            v.resize(delays.max(v.len()), last);
            Ok(v)
        }
        _ => policy.targets(delays, key),
    }
}

/// Validate a parsed job for `thresholds`.
pub fn thresholds_job(job: &JobFile) -> Result<ThresholdsJob, EtdeError> {
    if job.thresholds.as_ref().is_some_and(|t| t.values.is_some()) {
        return Err(invalid(
            "thresholds.values",
            crate::error::GIVEN,
            "not used by `thresholds`, which computes them from [policy]; keep only thresholds.delays",
        ));
    }
    let params = numerics(job)?;
    let (delays, auto) = horizon_of(job, params.max_delays)?;
    let (specs, heterogeneous) = system_tables(job, "thresholds")?;
    let type_counts = type_counts(&specs, heterogeneous)?;
    let mut loops = Vec::new();
    for (spec, table) in &specs {
        let (a, noise_var) = scalar_plant(spec, table)?;
        if spec.thresholds.is_some() {
            return Err(invalid(
                &format!("{table}.thresholds"),
                crate::error::GIVEN,
                "`thresholds` computes thresholds from a policy; remove it",
            ));
        }
        let (pspec, key) = match (&spec.policy, &job.policy) {
            (Some(p), _) => (p, format!("{table}.policy")),
            (None, Some(p)) => (p, "policy".to_string()),
            (None, None) => {
                return Err(EtdeError::Missing {
                    key: format!("{table}.policy"),
                    why: "give [policy] (for all loops) or a policy per [[systems]] table".into(),
                })
            }
        };
        let policy = policy_of(pspec, &key)?;
        let targets = policy_targets(&policy, delays, auto, &key)?;
        loops.push(ThresholdLoop { a, noise_var, policy, targets, policy_key: key });
    }
    let network = network_choice(job.network.as_ref(), heterogeneous.then_some(type_counts.iter().sum()))?;
    let densities = densities_of(job)?;
    Ok(ThresholdsJob { loops, heterogeneous, network, delays, auto, params, densities, type_counts })
}

/// `D` and whether it is `"auto"` (then `D` is `max_delays`, the longest
/// horizon tried): `thresholds.delays`, `policy.delays`, a table's length,
/// or 12.
fn horizon_of(job: &JobFile, max_delays: usize) -> Result<(usize, bool), EtdeError> {
    let from_thr = job
        .thresholds
        .as_ref()
        .and_then(|t| t.delays.as_ref())
        .map(|d| delays_of(d, "thresholds.delays"))
        .transpose()?;
    let from_pol = job
        .policy
        .as_ref()
        .and_then(|p| p.delays.as_ref())
        .map(|d| delays_of(d, "policy.delays"))
        .transpose()?;
    let choice = match (from_thr, from_pol) {
        (Some(a), Some(b)) if a != b => {
            return Err(invalid(
                "policy.delays",
                b,
                &format!("equal to thresholds.delays = {a}, or leave one out"),
            ))
        }
        (Some(d), _) | (None, Some(d)) => d,
        (None, None) => match job.policy.as_ref().map(|p| (&p.kind, &p.p_event)) {
            Some((k, Some(ScalarOrList::List(l)))) if k == "table" => {
                if l.len() > crate::tolerances::MAX_DELAYS_LIMIT {
                    return Err(invalid(
                        "policy.p_event",
                        format!("{} values", l.len()),
                        "at most 100000 values (the longest horizon)",
                    ));
                }
                Delays::Count(l.len().max(1))
            }
            _ if rate_kind(job) => Delays::Auto,
            _ => Delays::Count(12),
        },
    };
    Ok(match choice {
        Delays::Count(d) => (d, false),
        Delays::Auto => (max_delays, true),
    })
}

/// Whether the job's policy (or one of its `[[systems]]` policies) is
/// `kind = "rate"`: its default horizon is `delays = "auto"`.
fn rate_kind(job: &JobFile) -> bool {
    let top = job.policy.as_ref().is_some_and(|p| p.kind == "rate");
    let per_loop = job
        .systems
        .as_ref()
        .is_some_and(|v| v.iter().any(|s| s.policy.as_ref().is_some_and(|p| p.kind == "rate")));
    top || per_loop
}
