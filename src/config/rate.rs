//! Validation of the remote-estimation jobs: `etde rate` (`[rates]`, a
//! table over rates) and `etde design` over one constant threshold
//! (`design.variables = { "thresholds.constant" = [lo, hi] }`).

use super::evolve::{scalar_plant, system_tables};
use super::job::{DesignSpec, JobFile, RatesSpec, ScalarOrList};
use super::network::{network_choice, NetworkChoice};
use super::numerics::numerics;
use super::range::{int_in, number_in, positive, rate};
use crate::engine::scalar::EvolutionParams;
use crate::error::{invalid, EtdeError};
use crate::model::policy::RateOf;

/// Which distortion a remote-estimation figure counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Distortion {
    /// `Σ_d π(I,d) Var φ_d`: the error before the period's update.
    BeforeUpdate,
    /// `Σ_d π(I,d) E_d[x²; not delivered]`: the error after it.
    AfterUpdate,
}

impl Distortion {
    /// The job-file spelling.
    pub fn name(self) -> &'static str {
        match self {
            Distortion::BeforeUpdate => "before_update",
            Distortion::AfterUpdate => "after_update",
        }
    }
}

/// One scalar loop of a remote-estimation job.
#[derive(Debug, Clone, PartialEq)]
pub struct RateLoop {
    /// `A`.
    pub a: f64,
    /// `Σw`.
    pub noise_var: f64,
    /// The network (a fixed delivery or busy probability, or CSMA with
    /// `nodes` identical loops).
    pub network: NetworkChoice,
    /// Numerics.
    pub params: EvolutionParams,
}

/// A validated `etde rate` job.
#[derive(Debug, Clone, PartialEq)]
pub struct RateJob {
    /// The loop.
    pub plant: RateLoop,
    /// The rates `α` of the table, in the job's order.
    pub rates: Vec<f64>,
    /// What the rates count.
    pub of: RateOf,
    /// `λ` values of the Lagrangian points.
    pub costs: Vec<f64>,
    /// The distortion the Lagrangian points minimise.
    pub distortion: Distortion,
}

/// Most rates in one table.
pub(crate) const MAX_RATES: i64 = 100_000;

/// The one scalar loop (`[system]`) and its network.
fn rate_loop(job: &JobFile, command: &str) -> Result<RateLoop, EtdeError> {
    let (specs, heterogeneous) = system_tables(job, command)?;
    if heterogeneous {
        return Err(invalid(
            "systems",
            "[[systems]] tables",
            &format!(
                "one [system] for `{command}` (a loop on a CSMA network of `nodes` identical loops, or at a fixed \
                 delivery); for heterogeneous networks use [[systems]] policy = {{ kind = \"rate\", .. }} in \
                 `etde thresholds`"
            ),
        ));
    }
    let (spec, table) = &specs[0];
    let (a, noise_var) = scalar_plant(spec, table)?;
    let network = network_choice(job.network.as_ref(), None)?;
    Ok(RateLoop { a, noise_var, network, params: numerics(job)? })
}

/// `rate_of` (`key`): `"events"` (default) or `"deliveries"`.
pub(crate) fn rate_of(v: Option<&str>, key: &str) -> Result<RateOf, EtdeError> {
    match v {
        None | Some("events") => Ok(RateOf::Events),
        Some("deliveries") => Ok(RateOf::Deliveries),
        Some(other) => Err(invalid(key, format!("{other:?}"), "\"events\" or \"deliveries\"")),
    }
}

/// `distortion` (`key`): `"after_update"` (default) or `"before_update"`.
fn distortion_of(v: Option<&str>, key: &str) -> Result<Distortion, EtdeError> {
    match v {
        None | Some("after_update") => Ok(Distortion::AfterUpdate),
        Some("before_update") => Ok(Distortion::BeforeUpdate),
        Some(other) => Err(invalid(key, format!("{other:?}"), "\"after_update\" or \"before_update\"")),
    }
}

/// Validate a parsed job for `etde rate`.
pub fn rate_job(job: &JobFile) -> Result<RateJob, EtdeError> {
    let plant = rate_loop(job, "rate")?;
    let spec = job.rates.clone().ok_or_else(|| EtdeError::Missing {
        key: "rates".into(),
        why: "`rate` needs [rates] with values = [...] or start, stop and num".into(),
    })?;
    let rates = rates_of(&spec)?;
    let of = rate_of(spec.rate_of.as_deref(), "rates.rate_of")?;
    let costs = match &spec.communication_cost {
        None => Vec::new(),
        Some(ScalarOrList::Scalar(c)) => vec![*c],
        Some(ScalarOrList::List(l)) => l.clone(),
    };
    for (i, &c) in costs.iter().enumerate() {
        if !(c.is_finite() && c > 0.0) {
            return Err(invalid(
                &format!("rates.communication_cost.{}", i + 1),
                c,
                "a finite number > 0 (lambda)",
            ));
        }
    }
    if !costs.is_empty() && !matches!(plant.network, NetworkChoice::Fixed { .. }) {
        return Err(invalid(
            "rates.communication_cost",
            "given with a CSMA network",
            "a fixed network.delivery = s or busy = p for the Lagrangian points (on a CSMA network the delivery \
             probability changes with the threshold); remove it",
        ));
    }
    let distortion = distortion_of(spec.distortion.as_deref(), "rates.distortion")?;
    Ok(RateJob { plant, rates, of, costs, distortion })
}

/// `[rates] values`, or `start`, `stop`, `num` (evenly spaced, both ends
/// included).
fn rates_of(spec: &RatesSpec) -> Result<Vec<f64>, EtdeError> {
    let range_given = spec.start.is_some() || spec.stop.is_some() || spec.num.is_some();
    let v = match (&spec.values, range_given) {
        (Some(_), true) => {
            return Err(invalid(
                "rates.values",
                "given together with start/stop/num",
                "either values = [...] or start, stop and num",
            ))
        }
        (Some(v), false) => {
            if v.is_empty() || v.len() as i64 > MAX_RATES {
                return Err(invalid("rates.values", format!("{} values", v.len()), "1 to 100000 rates"));
            }
            v.clone()
        }
        (None, _) => {
            let missing = |k: &str| EtdeError::Missing {
                key: format!("rates.{k}"),
                why: "give values = [...] or start, stop and num".into(),
            };
            let start = spec.start.ok_or_else(|| missing("start"))?;
            let stop = spec.stop.ok_or_else(|| missing("stop"))?;
            let num = int_in("rates.num", spec.num.ok_or_else(|| missing("num"))?, 1, MAX_RATES)?;
            rate("rates.start", start)?;
            rate("rates.stop", stop)?;
            if num == 1 {
                vec![start]
            } else {
                (0..num).map(|i| start + (stop - start) * i as f64 / (num - 1) as f64).collect()
            }
        }
    };
    for (i, &a) in v.iter().enumerate() {
        rate(&format!("rates.values.{}", i + 1), a)?;
    }
    Ok(v)
}

/// What a `thresholds.constant` design minimises.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ThresholdObjective {
    /// The distortion (with an optional `rate_cap`).
    Distortion,
    /// The rate (with a distortion cap, `design.variance_cap`).
    Rate,
    /// `distortion + λ·rate` (with an optional `rate_cap`).
    DistortionPlusCost {
        /// `λ`.
        cost: f64,
    },
}

impl ThresholdObjective {
    /// The `[design] objective` word.
    pub fn name(self) -> &'static str {
        match self {
            Self::Distortion => "distortion",
            Self::Rate => "rate",
            Self::DistortionPlusCost { .. } => "distortion_plus_cost",
        }
    }
}

/// A validated `etde design` over one constant threshold.
#[derive(Debug, Clone, PartialEq)]
pub struct ThresholdDesign {
    /// The loop (a fixed delivery or busy probability).
    pub plant: RateLoop,
    /// Bounds of `Δ`.
    pub lower: f64,
    /// Upper bound of `Δ`.
    pub upper: f64,
    /// The objective.
    pub objective: ThresholdObjective,
    /// Which distortion counts.
    pub distortion: Distortion,
    /// Which rate counts.
    pub of: RateOf,
    /// `design.rate_cap`.
    pub rate_cap: Option<f64>,
    /// `design.variance_cap`: the distortion cap of `objective = "rate"`.
    pub distortion_cap: Option<f64>,
    /// Scan points of the curve (`design.scan`, default 41).
    pub scan: usize,
}

/// The design variable of a constant threshold.
pub(crate) const CONSTANT_THRESHOLD: &str = "thresholds.constant";

/// Whether a `[design]` table asks for a constant-threshold design.
pub(crate) fn is_threshold_design(spec: &DesignSpec) -> bool {
    spec.variables.as_ref().is_some_and(|v| v.contains_key(CONSTANT_THRESHOLD))
}

/// Validate a parsed `etde design` job over `thresholds.constant`.
pub(crate) fn threshold_design(job: &JobFile) -> Result<ThresholdDesign, EtdeError> {
    let spec = job.design.clone().unwrap_or_default();
    let vars = spec.variables.clone().unwrap_or_default();
    if vars.len() != 1 {
        return Err(invalid(
            "design.variables",
            format!("{} variables", vars.len()),
            "\"thresholds.constant\" alone (one threshold for every delay)",
        ));
    }
    if job.policy.is_some() {
        return Err(invalid("policy", crate::error::GIVEN, "no [policy] with design.variables \"thresholds.constant\": the design chooses the one threshold; remove it"));
    }
    for (k, given) in [
        ("starts", spec.starts.is_some()),
        ("max_iters", spec.max_iters.is_some()),
        ("certified", spec.certified.is_some()),
        ("certified_margin", spec.certified_margin.is_some()),
    ] {
        if given {
            return Err(invalid(
                &format!("design.{k}"),
                crate::error::GIVEN,
                "not used by a \"thresholds.constant\" design (a bracketed 1-D search); remove it",
            ));
        }
    }
    let plant = rate_loop(job, "design")?;
    if !matches!(plant.network, NetworkChoice::Fixed { .. }) {
        return Err(invalid(
            "network",
            "a CSMA network",
            "a fixed network.delivery = s or busy = p for a \"thresholds.constant\" design (on a CSMA network use \
             [policy] kind = \"rate\" in `etde thresholds` or the `etde rate` table)",
        ));
    }
    let (lower, upper) = bounds_of(vars.get(CONSTANT_THRESHOLD))?;
    let objective = threshold_objective(&spec)?;
    let distortion = distortion_of(spec.distortion.as_deref(), "design.distortion")?;
    let of = rate_of(spec.rate_of.as_deref(), "design.rate_of")?;
    let rate_cap = spec.rate_cap.map(|c| rate("design.rate_cap", c)).transpose()?;
    let distortion_cap =
        spec.variance_cap.map(|c| positive("design.variance_cap", c, "a distortion cap")).transpose()?;
    match objective {
        ThresholdObjective::Rate if distortion_cap.is_none() => {
            return Err(EtdeError::Missing {
                key: "design.variance_cap".into(),
                why: "objective = \"rate\" minimises the rate subject to a cap on the distortion".into(),
            })
        }
        ThresholdObjective::Rate if rate_cap.is_some() => {
            return Err(invalid(
                "design.rate_cap",
                crate::error::GIVEN,
                "not with objective = \"rate\" (cap the distortion with variance_cap)",
            ))
        }
        ThresholdObjective::Distortion if rate_cap.is_none() => {
            // Without a cap the distortion falls as the threshold does: the
            // optimum is the box's lower end, whatever the plant.
            return Err(EtdeError::Missing {
                key: "design.rate_cap".into(),
                why: "objective = \"distortion\" minimises the distortion subject to a cap on the rate \
                      (without one the smallest threshold always wins)"
                    .into(),
            });
        }
        ThresholdObjective::Distortion | ThresholdObjective::DistortionPlusCost { .. }
            if distortion_cap.is_some() =>
        {
            return Err(invalid(
                "design.variance_cap",
                crate::error::GIVEN,
                "only with objective = \"rate\" (cap the rate with rate_cap)",
            ))
        }
        _ => {}
    }
    let scan = int_in("design.scan", spec.scan.unwrap_or(41), 5, 2000)?;
    Ok(ThresholdDesign { plant, lower, upper, objective, distortion, of, rate_cap, distortion_cap, scan })
}

fn bounds_of(v: Option<&toml::Value>) -> Result<(f64, f64), EtdeError> {
    let field = "design.variables.\"thresholds.constant\"";
    let pair: Vec<f64> = v
        .and_then(|v| v.as_array())
        .filter(|a| a.len() == 2)
        .and_then(|a| a.iter().map(|x| x.as_float().or(x.as_integer().map(|i| i as f64))).collect())
        .ok_or_else(|| invalid(field, "this value", "[lower, upper], thresholds in units of the state"))?;
    let (lo, hi) = (pair[0], pair[1]);
    if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo < hi) {
        return Err(invalid(field, format!("[{lo}, {hi}]"), "0 < lower < upper, finite"));
    }
    Ok((lo, hi))
}

fn threshold_objective(spec: &DesignSpec) -> Result<ThresholdObjective, EtdeError> {
    let cost = spec.communication_cost;
    let objective = match spec.objective.as_deref().unwrap_or("distortion_plus_cost") {
        "distortion" => ThresholdObjective::Distortion,
        "rate" => ThresholdObjective::Rate,
        "distortion_plus_cost" => {
            let c = cost.ok_or_else(|| EtdeError::Missing {
                key: "design.communication_cost".into(),
                why: "objective = \"distortion_plus_cost\" minimises distortion + lambda * rate: give lambda".into(),
            })?;
            return Ok(ThresholdObjective::DistortionPlusCost {
                cost: number_in("design.communication_cost", c, 0.0, f64::MAX, false)?,
            });
        }
        w => {
            return Err(invalid(
                "design.objective",
                format!("{w:?}"),
                "\"distortion\", \"rate\" or \"distortion_plus_cost\" with design.variables \"thresholds.constant\"",
            ))
        }
    };
    if cost.is_some() {
        return Err(invalid(
            "design.communication_cost",
            crate::error::GIVEN,
            "only with objective = \"distortion_plus_cost\"",
        ));
    }
    Ok(objective)
}
