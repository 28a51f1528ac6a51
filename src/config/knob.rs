//! What a design variable changes in a validated `thresholds` job: a
//! typed edit of the job (`ThresholdsJob`), so that a design point is the
//! validated reference job with its variables set, checked as the job's
//! own validation would check those values (no job text per point).

use super::thresholds::{policy_targets, ThresholdsJob};
use super::NetworkChoice;
use crate::error::{invalid, EtdeError};
use crate::model::policy::Policy;

/// The policy parameter a [`Knob::Policy`] sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum PolicyParam {
    /// `p_event` (`p_γ,1` of the additive and exponential kinds; a table's
    /// one value).
    PEvent,
    /// `eta` (additive).
    Eta,
    /// `mu` (exponential).
    Mu,
}

/// What one design variable sets.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum Knob {
    /// `network.persistence`: `pα` of every attempt (`R` kept).
    Persistence,
    /// `network.attempts`: `R`, every attempt at the job's persistence.
    Attempts,
    /// A policy parameter of the loop types `loops` (0-based, job order).
    Policy {
        /// The loop types whose policy it sets.
        loops: Vec<usize>,
        /// The parameter.
        param: PolicyParam,
    },
}

impl Knob {
    /// The knob of the dotted key `key` (a key `design.variables` allows)
    /// in the validated job `job`; `field` names the variable in errors.
    pub(crate) fn of(key: &str, job: &ThresholdsJob, field: &str) -> Result<Knob, EtdeError> {
        let parts: Vec<&str> = key.split('.').collect();
        let param = |leaf: &str| match leaf {
            "eta" => PolicyParam::Eta,
            "mu" => PolicyParam::Mu,
            _ => PolicyParam::PEvent,
        };
        let knob = match parts.as_slice() {
            ["network", "persistence"] => Knob::Persistence,
            ["network", "attempts"] => Knob::Attempts,
            ["policy", leaf] => Knob::Policy {
                loops: (0..job.loops.len()).filter(|&k| job.loops[k].policy_key == "policy").collect(),
                param: param(leaf),
            },
            ["systems", "*", "policy", leaf] => {
                Knob::Policy { loops: (0..job.loops.len()).collect(), param: param(leaf) }
            }
            ["systems", k, "policy", leaf] => {
                let k = k.parse::<usize>().ok().filter(|&k| k >= 1 && k <= job.loops.len());
                let k = k.ok_or_else(|| invalid(field, "this key", "a loop table systems.K of the job"))?;
                Knob::Policy { loops: vec![k - 1], param: param(leaf) }
            }
            _ => return Err(invalid(field, "this key", "a key design.variables takes")),
        };
        if let Knob::Policy { loops, .. } = &knob {
            if loops.is_empty() {
                return Err(invalid(
                    field,
                    "this key",
                    "a key that sets some loop's policy: every [[systems]] table gives its own policy, so [policy] \
                     is not used (set systems.K.policy.* or systems.*.policy.*)",
                ));
            }
        }
        Ok(knob)
    }

    /// The job's value of the knob (the first loop type's, for a policy
    /// parameter of several).
    pub(crate) fn value(&self, job: &ThresholdsJob) -> Option<f64> {
        match self {
            Knob::Persistence => csma_of(job).and_then(|p| p.first().copied()),
            Knob::Attempts => csma_of(job).map(|p| p.len() as f64),
            Knob::Policy { loops, param } => match (&job.loops.get(*loops.first()?)?.policy, param) {
                (Policy::Constant(p), PolicyParam::PEvent) => Some(*p),
                (Policy::Additive { first, .. } | Policy::Exponential { first, .. }, PolicyParam::PEvent) => {
                    Some(*first)
                }
                (Policy::Table(t), PolicyParam::PEvent) => t.first().copied(),
                (Policy::Additive { eta, .. }, PolicyParam::Eta) => Some(*eta),
                (Policy::Exponential { mu, .. }, PolicyParam::Mu) => Some(*mu),
                _ => None,
            },
        }
    }

    /// Set the knob of `job` to `x` (rounded for `Attempts`). The policy's
    /// targets are not derived here: [`finish`] does it once every knob
    /// of a point is set.
    pub(crate) fn set(&self, job: &mut ThresholdsJob, x: f64) -> Result<(), EtdeError> {
        match self {
            Knob::Persistence | Knob::Attempts => {
                let NetworkChoice::Csma { csma, .. } = &mut job.network else {
                    return Err(EtdeError::Internal("a design job without a CSMA network".into()));
                };
                let p = &mut csma.persistence;
                *p = match self {
                    Knob::Persistence => vec![x; p.len()],
                    _ => vec![p.first().copied().unwrap_or(1.0); x.round() as usize],
                };
            }
            Knob::Policy { loops, param } => {
                for &k in loops {
                    let l = &mut job.loops[k];
                    l.policy = with_param(&l.policy, *param, x, &l.policy_key)?;
                }
            }
        }
        Ok(())
    }
}

/// Check a job whose `knobs` were set as the job's validation checks it:
/// the targets of every policy a knob set derived again (each in `(0, 1)`),
/// the persistence in `(0, 1]`.
pub(crate) fn finish(job: &mut ThresholdsJob, knobs: &[Knob]) -> Result<(), EtdeError> {
    let mut touched = vec![false; job.loops.len()];
    for knob in knobs {
        match knob {
            Knob::Policy { loops, .. } => loops.iter().for_each(|&k| touched[k] = true),
            _ => {
                if let NetworkChoice::Csma { csma, .. } = &job.network {
                    csma.validate()?;
                }
            }
        }
    }
    for (l, _) in job.loops.iter_mut().zip(&touched).filter(|(_, &t)| t) {
        l.targets = policy_targets(&l.policy, job.delays, job.auto, &l.policy_key)?;
    }
    Ok(())
}

/// `pα,r` of the job's CSMA network.
fn csma_of(job: &ThresholdsJob) -> Option<&[f64]> {
    match &job.network {
        NetworkChoice::Csma { csma, .. } => Some(&csma.persistence),
        NetworkChoice::Fixed { .. } => None,
    }
}

/// `policy` with `param` set to `x` (a table's `p_event`: the one value).
fn with_param(policy: &Policy, param: PolicyParam, x: f64, key: &str) -> Result<Policy, EtdeError> {
    Ok(match (policy, param) {
        (Policy::Constant(_), PolicyParam::PEvent) => Policy::Constant(x),
        (Policy::Table(_), PolicyParam::PEvent) => Policy::Table(vec![x]),
        (Policy::Additive { eta, .. }, PolicyParam::PEvent) => Policy::Additive { first: x, eta: *eta },
        (Policy::Additive { first, .. }, PolicyParam::Eta) => Policy::Additive { first: *first, eta: x },
        (Policy::Exponential { mu, .. }, PolicyParam::PEvent) => Policy::Exponential { first: x, mu: *mu },
        (Policy::Exponential { first, .. }, PolicyParam::Mu) => Policy::Exponential { first: *first, mu: x },
        (p, _) => {
            return Err(invalid(
                &format!("{key}.kind"),
                format!("{:?}", p.kind()),
                "a kind that takes the design variable's parameter",
            ))
        }
    })
}
