//! `[design]`: a validated design problem — the base job (a `thresholds`
//! job on a CSMA network), the decision variables as dotted job keys with
//! bounds, the objective and the search settings (`etde design`).

use super::dotted::{has_dotted, set_dotted};
use super::job::DesignSpec;
use super::knob::Knob;
use super::range::{int_or, number_in, positive};
use super::thresholds::ThresholdsJob;
use crate::error::{invalid, EtdeError};
use toml::{Table, Value};

/// What is minimised (or, for reliability, maximised).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Objective {
    /// `Σ_j M_j Σ_d π_j(I,d) tr Cov φ_{j,d}` over all loops.
    TotalVariance,
    /// The largest loop's expected variance.
    WorstVariance,
    /// The smallest loop's reliability `π_j(I,0)` (maximised).
    WorstReliability,
    /// The total event rate `Σ_j M_j τ_j` (energy), with a variance cap.
    EventRate,
}

impl Objective {
    /// The `[design] objective` word.
    pub fn name(self) -> &'static str {
        match self {
            Self::TotalVariance => "total_variance",
            Self::WorstVariance => "worst_variance",
            Self::WorstReliability => "worst_reliability",
            Self::EventRate => "event_rate",
        }
    }

    /// Whether larger is better.
    pub(crate) fn maximise(self) -> bool {
        matches!(self, Self::WorstReliability)
    }
}

/// One decision variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Dotted job key (`policy.p_event`, `systems.2.policy.eta`,
    /// `network.persistence`, `network.attempts`); `systems.*.` sets every
    /// `[[systems]]` table.
    pub key: String,
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
    /// Integer-valued (`network.attempts`): enumerated, not searched.
    pub integer: bool,
}

/// A validated design problem.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignProblem {
    /// The job without `[design]`, with the coupled network model unless the
    /// job names one and `delays = "auto"`.
    pub base: Table,
    /// The decision variables.
    pub variables: Vec<Variable>,
    /// The objective.
    pub objective: Objective,
    /// Per-loop expected-variance cap (`event_rate`: required).
    pub variance_cap: Option<f64>,
    /// Per-loop cap on the certified variance bound (a design over it, or
    /// not certified, is infeasible).
    pub certified_variance_cap: Option<f64>,
    /// Scan points per variable.
    pub scan: usize,
    /// Nelder–Mead starts.
    pub starts: usize,
    /// Nelder–Mead iterations per start.
    pub max_iters: u64,
    /// `design.certified`: every loop must be certified in the real network
    /// (`r ≤ 1 − certified_margin`, bounded thresholds).
    pub certified: bool,
    /// `design.certified_margin`.
    pub certified_margin: f64,
    /// The job's own design, validated as `etde thresholds` validates it
    /// (a variable the job does not give at its bounds' midpoint).
    reference: ThresholdsJob,
    /// What each variable sets in it.
    knobs: Vec<Knob>,
    /// The job's own values of the variables, when it gives every one.
    own: Option<Vec<f64>>,
}

/// The keys `design.variables` takes, in words.
const VARIABLE_KEYS: &str = "policy.p_event | policy.eta | policy.mu | systems.K.policy.(p_event|eta|mu) \
                             (K = 1.. or *) | network.persistence | network.attempts";

/// Bounds a key may take (the key's shape only; see [`check_variable`]).
fn allowed(key: &str) -> Option<(f64, f64, bool)> {
    let policy_leaf = |leaf: &str| match leaf {
        "p_event" => Some((1e-6, crate::tolerances::DESIGN_P_EVENT_MAX, false)),
        "eta" | "mu" => Some((-1e6, 1e6, false)),
        _ => None,
    };
    let parts: Vec<&str> = key.split('.').collect();
    match parts.as_slice() {
        ["network", "persistence"] => Some((1e-6, 1.0, false)),
        ["network", "attempts"] => Some((1.0, 64.0, true)),
        ["policy", leaf] => policy_leaf(leaf),
        ["systems", k, "policy", leaf] if *k == "*" || k.parse::<usize>().is_ok() => policy_leaf(leaf),
        _ => None,
    }
}

/// A variable's key against the job: `systems.K` within the job's
/// `[[systems]]` tables, the policy it sets present, and its parameter one
/// of that policy's kind.
fn check_variable(job: &Table, key: &str) -> Result<(), EtdeError> {
    let field = format!("design.variables.\"{key}\"");
    let parts: Vec<&str> = key.split('.').collect();
    let systems = job.get("systems").and_then(|s| s.as_array());
    let n_sys = systems.map_or(0, |a| a.len());
    // The policy tables the key sets, with their names in the job.
    let policies: Vec<(Option<&Table>, String)> = match parts.as_slice() {
        ["policy", _] => vec![(job.get("policy").and_then(|p| p.as_table()), "[policy]".into())],
        ["systems", k, "policy", _] => {
            let ks: Vec<usize> =
                if *k == "*" { (1..=n_sys).collect() } else { vec![k.parse::<usize>().unwrap_or(0)] };
            if n_sys == 0 {
                return Err(invalid(
                    &field,
                    format!("systems.{k}"),
                    "a job with [[systems]] tables (this job has none)",
                ));
            }
            let mut v = Vec::new();
            for i in ks {
                if i == 0 || i > n_sys {
                    return Err(invalid(
                        &field,
                        format!("systems.{k}"),
                        &format!(
                            "a loop table systems.K with K in 1..={n_sys} (the job has {n_sys} [[systems]] tables), or systems.*"
                        ),
                    ));
                }
                let t = systems
                    .and_then(|a| a[i - 1].as_table())
                    .and_then(|s| s.get("policy"))
                    .and_then(|p| p.as_table());
                v.push((t, format!("systems.{i}.policy (the [[systems]] table {i})")));
            }
            v
        }
        _ => return Ok(()),
    };
    let leaf = parts.last().copied().unwrap_or_default();
    for (table, name) in policies {
        let Some(t) = table else {
            return Err(invalid(
                &field,
                "this key",
                &format!("a key of a policy the job gives: {name} is not in the job (give its kind)"),
            ));
        };
        let kind = t.get("kind").and_then(|k| k.as_str()).unwrap_or("");
        let takes: &[&str] = match kind {
            "constant" | "table" => &["p_event"],
            "additive" => &["p_event", "eta"],
            "exponential" => &["p_event", "mu"],
            // An unknown kind is reported by the job's own validation.
            _ => continue,
        };
        if !takes.contains(&leaf) {
            return Err(invalid(
                &field,
                "this key",
                &format!("a parameter of {name}'s kind = {kind:?}, which takes {}", takes.join(", ")),
            ));
        }
    }
    Ok(())
}

impl DesignProblem {
    /// Validate `[design]` against the job table `job` (the whole file).
    pub fn new(job: &Table) -> Result<Self, EtdeError> {
        let spec = design_spec(job)?;
        for (k, given) in [
            ("distortion", spec.distortion.is_some()),
            ("communication_cost", spec.communication_cost.is_some()),
            ("rate_cap", spec.rate_cap.is_some()),
            ("rate_of", spec.rate_of.is_some()),
        ] {
            if given {
                return Err(invalid(
                    &format!("design.{k}"),
                    crate::error::GIVEN,
                    "only with design.variables = { \"thresholds.constant\" = [lo, hi] } (the remote-estimation design)",
                ));
            }
        }
        let base = base_job(job)?;
        let objective = objective_of(&spec)?;
        let variables = variables_of(&spec, &base)?;
        let n = variables.iter().filter(|v| !v.integer).count();
        let scan = int_or(spec.scan, "design.scan", 2, 200, if n <= 2 { 7 } else { 3 })?;
        let starts = int_or(spec.starts, "design.starts", 1, 64, 2)?;
        let max_iters = int_or(spec.max_iters, "design.max_iters", 1, 100_000, 200)? as u64;
        let variance_cap = spec.variance_cap.map(|c| positive("design.variance_cap", c, "")).transpose()?;
        if objective == Objective::EventRate && variance_cap.is_none() {
            return Err(EtdeError::Missing {
                key: "design.variance_cap".into(),
                why: "the event-rate objective minimises energy subject to a cap on each loop's expected variance".into(),
            });
        }
        let (certified, certified_margin) = certification(&spec)?;
        let certified_variance_cap = spec
            .certified_variance_cap
            .map(|c| positive("design.certified_variance_cap", c, ""))
            .transpose()?;
        // The user's job, as `etde thresholds` validates it (its own values:
        // the reference design; a variable it does not give at the bounds'
        // midpoint), so that bad input is reported in the job's own keys
        // before any search.
        let text = toml::to_string(&reference_table(&base, &variables)?)
            .map_err(|e| EtdeError::Internal(format!("the design's reference job as TOML: {e}")))?;
        let reference = super::thresholds_job(&super::parse(&text)?)?;
        if reference.loops.iter().any(|l| matches!(l.policy, crate::model::policy::Policy::Rate { .. })) {
            return Err(invalid(
                "policy.kind",
                "\"rate\"",
                "a policy of target event probabilities in the joint design; for one constant threshold use \
                 design.variables = { \"thresholds.constant\" = [lo, hi] } (or kind = \"rate\" in `etde thresholds`)",
            ));
        }
        let knobs = knobs_of(&variables, &reference)?;
        let gives = |v: &Variable| has_dotted(&base, &v.key.replace("systems.*.", "systems.1."));
        let own = if variables.iter().all(gives) {
            knobs.iter().map(|k| k.value(&reference)).collect()
        } else {
            None
        };
        let me = Self {
            base,
            variables,
            objective,
            variance_cap,
            certified_variance_cap,
            scan,
            starts,
            max_iters,
            certified,
            certified_margin,
            reference,
            knobs,
            own,
        };
        // Every variable must land on the job: try the bounds' midpoint.
        me.job_at(&me.midpoint())?;
        me.point(&me.midpoint())?;
        Ok(me)
    }

    /// The validated job of the design point `x` (one value per variable):
    /// the reference job with each variable set, checked as the job's own
    /// validation checks those values.
    pub fn point(&self, x: &[f64]) -> Result<ThresholdsJob, EtdeError> {
        let mut job = self.reference.clone();
        for (knob, &v) in self.knobs.iter().zip(x) {
            knob.set(&mut job, v)?;
        }
        super::knob::finish(&mut job, &self.knobs)?;
        Ok(job)
    }

    /// The job's own design, validated (see [`DesignProblem::point`]).
    pub fn reference(&self) -> &ThresholdsJob {
        &self.reference
    }

    /// The job's own values of the variables, when it gives every one.
    pub(crate) fn own_values(&self) -> Option<&[f64]> {
        self.own.as_deref()
    }

    /// The bounds' midpoint (integers: the lower bound).
    fn midpoint(&self) -> Vec<f64> {
        midpoint(&self.variables)
    }

    /// The job's own design: the base job with each variable the job does
    /// not give set to its bounds' midpoint.
    pub(crate) fn reference_job(&self) -> Result<Table, EtdeError> {
        reference_table(&self.base, &self.variables)
    }

    /// The job table at the variable values `x` (one per variable).
    pub fn job_at(&self, x: &[f64]) -> Result<Table, EtdeError> {
        let mut t = self.base.clone();
        let systems = t.get("systems").and_then(|s| s.as_array()).map_or(0, |a| a.len());
        for (v, &val) in self.variables.iter().zip(x) {
            let value = if v.integer { Value::Integer(val.round() as i64) } else { Value::Float(val) };
            if let Some(rest) = v.key.strip_prefix("systems.*.") {
                if systems == 0 {
                    return Err(invalid(
                        &format!("design.variables.\"{}\"", v.key),
                        "systems.*",
                        "a job with [[systems]] tables",
                    ));
                }
                for k in 1..=systems {
                    set_dotted(&mut t, &format!("systems.{k}.{rest}"), value.clone())?;
                }
            } else {
                set_dotted(&mut t, &v.key, value)?;
            }
        }
        // The knobs' meaning (`Knob::set`): a persistence keeps `R`, the
        // attempts keep the persistence.
        let (r, p) = match &self.reference.network {
            super::NetworkChoice::Csma { csma, .. } => (csma.attempts(), csma.persistence.first().copied()),
            super::NetworkChoice::Fixed { .. } => (1, None),
        };
        for (knob, &val) in self.knobs.iter().zip(x) {
            match knob {
                Knob::Persistence if !self.knobs.contains(&Knob::Attempts) => {
                    set_dotted(&mut t, "network.attempts", Value::Integer(r as i64))?;
                }
                Knob::Attempts if !self.knobs.contains(&Knob::Persistence) => {
                    set_dotted(&mut t, "network.persistence", Value::Float(p.unwrap_or(val)))?;
                }
                _ => {}
            }
        }
        Ok(t)
    }
}

/// The bounds' midpoint (integers: the lower bound).
fn midpoint(variables: &[Variable]) -> Vec<f64> {
    variables.iter().map(|v| if v.integer { v.lower } else { 0.5 * (v.lower + v.upper) }).collect()
}

/// The base job with each variable it does not give at its bounds' midpoint.
fn reference_table(base: &Table, variables: &[Variable]) -> Result<Table, EtdeError> {
    let mut t = base.clone();
    for (v, m) in variables.iter().zip(midpoint(variables)) {
        let keys: Vec<String> = match v.key.strip_prefix("systems.*.") {
            Some(rest) => {
                let n = t.get("systems").and_then(|s| s.as_array()).map_or(0, |a| a.len());
                (1..=n).map(|k| format!("systems.{k}.{rest}")).collect()
            }
            None => vec![v.key.clone()],
        };
        for key in keys {
            if !has_dotted(&t, &key) {
                let value = if v.integer { Value::Integer(m as i64) } else { Value::Float(m) };
                set_dotted(&mut t, &key, value)?;
            }
        }
    }
    Ok(t)
}

/// What each variable sets in the validated reference job. `R` as a
/// variable needs one persistence for every attempt (or the persistence a
/// variable too).
fn knobs_of(variables: &[Variable], reference: &ThresholdsJob) -> Result<Vec<Knob>, EtdeError> {
    let knobs = variables
        .iter()
        .map(|v| Knob::of(&v.key, reference, &format!("design.variables.\"{}\"", v.key)))
        .collect::<Result<Vec<_>, _>>()?;
    if let super::NetworkChoice::Csma { csma, .. } = &reference.network {
        let uniform = csma.persistence.windows(2).all(|w| w[0].to_bits() == w[1].to_bits());
        if knobs.contains(&Knob::Attempts) && !knobs.contains(&Knob::Persistence) && !uniform {
            return Err(invalid(
                "design.variables.\"network.attempts\"",
                "with one network.persistence per attempt",
                "one network.persistence for every attempt (a number), or network.persistence a variable too",
            ));
        }
    }
    Ok(knobs)
}

/// `[design]` of the job table (defaults when absent).
fn design_spec(job: &Table) -> Result<DesignSpec, EtdeError> {
    match job.get("design") {
        Some(v) => {
            v.clone().try_into().map_err(|e| invalid("design", "the table", &format!("valid keys ({e})")))
        }
        None => Ok(DesignSpec::default()),
    }
}

/// The job without `[design]`, on the coupled network model unless it names
/// one, with `delays = "auto"` (the horizon follows `numerics.horizon_tol`)
/// and no densities kept.
fn base_job(job: &Table) -> Result<Table, EtdeError> {
    let mut base = job.clone();
    base.remove("design");
    if !base.contains_key("network") || base["network"].get("nodes").is_none() {
        return Err(EtdeError::Missing {
            key: "network.nodes".into(),
            why: "`design` chooses parameters of loops on a CSMA network ([network] nodes, persistence, attempts)".into(),
        });
    }
    if let Some(net) = base.get_mut("network").and_then(|n| n.as_table_mut()) {
        if net.contains_key("busy") || net.contains_key("delivery") {
            return Err(invalid(
                "network",
                "a fixed busy or delivery probability",
                "a CSMA network (nodes, persistence, attempts)",
            ));
        }
        net.entry("model").or_insert(Value::String("coupled".into()));
    }
    let thr = base.entry("thresholds").or_insert(Value::Table(Table::new()));
    if let Some(t) = thr.as_table_mut() {
        t.insert("delays".into(), Value::String("auto".into()));
    }
    if let Some(p) = base.get_mut("policy").and_then(|p| p.as_table_mut()) {
        p.remove("delays");
    }
    if let Some(list) = base.get_mut("systems").and_then(|s| s.as_array_mut()) {
        for s in list.iter_mut() {
            if let Some(p) = s.get_mut("policy").and_then(|p| p.as_table_mut()) {
                p.remove("delays");
            }
        }
    }
    let out = base.entry("output").or_insert(Value::Table(Table::new()));
    if let Some(o) = out.as_table_mut() {
        o.insert("densities".into(), Value::String("none".into()));
    }
    Ok(base)
}

/// `design.objective` (default `total_variance`).
fn objective_of(spec: &DesignSpec) -> Result<Objective, EtdeError> {
    match spec.objective.as_deref().unwrap_or("total_variance") {
        "total_variance" => Ok(Objective::TotalVariance),
        "worst_variance" => Ok(Objective::WorstVariance),
        "worst_reliability" => Ok(Objective::WorstReliability),
        "event_rate" => Ok(Objective::EventRate),
        w => Err(invalid(
            "design.objective",
            format!("{w:?}"),
            "\"total_variance\", \"worst_variance\", \"worst_reliability\" or \"event_rate\"",
        )),
    }
}

/// `design.variables` (default: `policy.p_event` and `network.persistence`).
fn variables_of(spec: &DesignSpec, base: &Table) -> Result<Vec<Variable>, EtdeError> {
    let given = spec.variables.clone().unwrap_or_else(|| {
        let mut t = Table::new();
        t.insert("policy.p_event".into(), Value::Array(vec![Value::Float(0.45), Value::Float(0.99)]));
        t.insert("network.persistence".into(), Value::Array(vec![Value::Float(0.05), Value::Float(1.0)]));
        t
    });
    let variables = given.iter().map(|(key, v)| variable(base, key, v)).collect::<Result<Vec<_>, _>>()?;
    if !variables.is_empty() && variables.iter().all(|v| v.integer) {
        return Err(invalid(
            "design.variables",
            "no continuous variable",
            "at least one of p_event, eta, mu, persistence (or an empty table: the job's own design, e.g. to \
             --calibrate it)",
        ));
    }
    Ok(variables)
}

/// One decision variable: its key against the job, its bounds.
fn variable(base: &Table, key: &str, v: &Value) -> Result<Variable, EtdeError> {
    let field = format!("design.variables.\"{key}\"");
    let (lo_ok, hi_ok, integer) = allowed(key).ok_or_else(|| invalid(&field, "this key", VARIABLE_KEYS))?;
    check_variable(base, key)?;
    let pair: Vec<f64> = v
        .as_array()
        .filter(|a| a.len() == 2)
        .and_then(|a| a.iter().map(|x| x.as_float().or(x.as_integer().map(|i| i as f64))).collect())
        .ok_or_else(|| invalid(&field, v, "[lower, upper]"))?;
    let (lower, upper) = (pair[0], pair[1]);
    if !(lower.is_finite() && upper.is_finite() && lower < upper && lower >= lo_ok && upper <= hi_ok) {
        return Err(invalid(
            &field,
            format!("[{lower}, {upper}]"),
            &format!("lower < upper within [{lo_ok}, {hi_ok}]"),
        ));
    }
    if integer && (lower.fract() != 0.0 || upper.fract() != 0.0 || upper - lower > 32.0) {
        return Err(invalid(&field, format!("[{lower}, {upper}]"), "integer bounds at most 32 apart"));
    }
    Ok(Variable { key: key.to_string(), lower, upper, integer })
}

/// `design.certified` (default true) and its margin in `[0, 1)`.
fn certification(spec: &DesignSpec) -> Result<(bool, f64), EtdeError> {
    let certified = spec.certified.unwrap_or(true);
    let margin = number_in("design.certified_margin", spec.certified_margin.unwrap_or(0.0), 0.0, 1.0, true)?;
    if spec.certified_margin.is_some() && !certified {
        return Err(invalid(
            "design.certified_margin",
            margin,
            "only with design.certified = true (remove it, or certify)",
        ));
    }
    Ok((certified, margin))
}
