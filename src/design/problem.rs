//! A validated design problem: the base job (a `thresholds` job on a CSMA
//! network), the decision variables as dotted job keys with bounds, the
//! objective and the search settings.

use crate::config::job::DesignSpec;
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
    pub fn maximise(self) -> bool {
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
    /// The job without `[design]`, with the exact network model unless the
    /// job names one and `delays = "auto"`.
    pub base: Table,
    /// The decision variables.
    pub variables: Vec<Variable>,
    /// The objective.
    pub objective: Objective,
    /// Per-loop expected-variance cap (`event_rate`: required).
    pub variance_cap: Option<f64>,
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
}

/// Bounds a key may take.
fn allowed(key: &str) -> Option<(f64, f64, bool)> {
    let leaf = key.rsplit('.').next().unwrap_or(key);
    match (key.starts_with("network.") || !key.contains("network"), leaf) {
        (_, "persistence") if key == "network.persistence" => Some((1e-6, 1.0, false)),
        (_, "attempts") if key == "network.attempts" => Some((1.0, 64.0, true)),
        (_, "p_event") => Some((1e-6, 1.0 - 1e-9, false)),
        (_, "eta") | (_, "mu") => Some((-1e6, 1e6, false)),
        _ => None,
    }
}

impl DesignProblem {
    /// Validate `[design]` against the job table `job` (the whole file).
    pub fn new(job: &Table) -> Result<Self, EtdeError> {
        let spec: DesignSpec = match job.get("design") {
            Some(v) => v
                .clone()
                .try_into()
                .map_err(|e| invalid("design", "the table", &format!("valid keys ({e})")))?,
            None => DesignSpec::default(),
        };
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
            net.entry("model").or_insert(Value::String("exact".into()));
        }
        // The horizon follows numerics.horizon_tol.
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
        let objective = match spec.objective.as_deref().unwrap_or("total_variance") {
            "total_variance" => Objective::TotalVariance,
            "worst_variance" => Objective::WorstVariance,
            "worst_reliability" => Objective::WorstReliability,
            "event_rate" => Objective::EventRate,
            w => {
                return Err(invalid(
                    "design.objective",
                    format!("{w:?}"),
                    "\"total_variance\", \"worst_variance\", \"worst_reliability\" or \"event_rate\"",
                ))
            }
        };
        let mut variables = Vec::new();
        let given = spec.variables.clone().unwrap_or_else(|| {
            let mut t = Table::new();
            t.insert("policy.p_event".into(), Value::Array(vec![Value::Float(0.45), Value::Float(0.99)]));
            t.insert("network.persistence".into(), Value::Array(vec![Value::Float(0.05), Value::Float(1.0)]));
            t
        });
        for (key, v) in &given {
            let field = format!("design.variables.\"{key}\"");
            let (lo_ok, hi_ok, integer) = allowed(key).ok_or_else(|| {
                invalid(
                    &field,
                    "this key",
                    "policy.p_event | policy.eta | policy.mu | systems.K.policy.(p_event|eta|mu) (K = 1.. or *) | \
                     network.persistence | network.attempts",
                )
            })?;
            let pair: Vec<f64> = v
                .as_array()
                .filter(|a| a.len() == 2)
                .and_then(|a| a.iter().map(|x| x.as_float().or(x.as_integer().map(|i| i as f64))).collect())
                .ok_or_else(|| invalid(&field, v, "[lower, upper]"))?;
            let (lower, upper) = (pair[0], pair[1]);
            if !(lower.is_finite() && upper.is_finite() && lower < upper && lower >= lo_ok && upper <= hi_ok)
            {
                return Err(invalid(
                    &field,
                    format!("[{lower}, {upper}]"),
                    &format!("lower < upper within [{lo_ok}, {hi_ok}]"),
                ));
            }
            if integer && (lower.fract() != 0.0 || upper.fract() != 0.0 || upper - lower > 32.0) {
                return Err(invalid(
                    &field,
                    format!("[{lower}, {upper}]"),
                    "integer bounds at most 32 apart",
                ));
            }
            variables.push(Variable { key: key.clone(), lower, upper, integer });
        }
        if !variables.is_empty() && variables.iter().all(|v| v.integer) {
            return Err(invalid(
                "design.variables",
                "no continuous variable",
                "at least one of p_event, eta, mu, persistence (or an empty table: the job's own design, e.g. to \
                 --calibrate it)",
            ));
        }
        let int = |v: Option<i64>, key: &str, lo: i64, hi: i64, def: i64| -> Result<usize, EtdeError> {
            let x = v.unwrap_or(def);
            if x < lo || x > hi {
                return Err(invalid(key, x, &format!("an integer in [{lo}, {hi}]")));
            }
            Ok(x as usize)
        };
        let n = variables.iter().filter(|v| !v.integer).count();
        let scan = int(spec.scan, "design.scan", 2, 200, if n <= 2 { 7 } else { 3 })?;
        let starts = int(spec.starts, "design.starts", 1, 64, 2)?;
        let max_iters = int(spec.max_iters, "design.max_iters", 1, 100_000, 200)? as u64;
        let variance_cap = spec.variance_cap;
        if let Some(c) = variance_cap {
            if !(c.is_finite() && c > 0.0) {
                return Err(invalid("design.variance_cap", c, "a positive number"));
            }
        }
        if objective == Objective::EventRate && variance_cap.is_none() {
            return Err(EtdeError::Missing {
                key: "design.variance_cap".into(),
                why: "the event-rate objective minimises energy subject to a cap on each loop's expected variance".into(),
            });
        }
        let certified = spec.certified.unwrap_or(true);
        let certified_margin = spec.certified_margin.unwrap_or(0.0);
        if !(certified_margin.is_finite() && (0.0..1.0).contains(&certified_margin)) {
            return Err(invalid("design.certified_margin", certified_margin, "a number in [0, 1)"));
        }
        if spec.certified_margin.is_some() && !certified {
            return Err(invalid(
                "design.certified_margin",
                certified_margin,
                "only with design.certified = true (remove it, or certify)",
            ));
        }
        let me = Self {
            base,
            variables,
            objective,
            variance_cap,
            scan,
            starts,
            max_iters,
            certified,
            certified_margin,
        };
        // Every variable must land on the job: try the bounds' midpoint.
        let mid: Vec<f64> = me
            .variables
            .iter()
            .map(|v| if v.integer { v.lower } else { 0.5 * (v.lower + v.upper) })
            .collect();
        me.job_at(&mid)?;
        Ok(me)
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
                    crate::batch::sweep::set_dotted(&mut t, &format!("systems.{k}.{rest}"), value.clone())?;
                }
            } else {
                crate::batch::sweep::set_dotted(&mut t, &v.key, value)?;
            }
        }
        Ok(t)
    }
}
