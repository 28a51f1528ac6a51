//! The job file as written (TOML), before validation. Unknown keys are
//! errors. Key names are the ones the user guide documents
//! (`docs/guide/src/job-file.md` and each command's chapter); extend them,
//! do not rename.

use serde::Deserialize;

/// A number or a matrix given as rows.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum ScalarOrMatrix {
    /// A number.
    Scalar(f64),
    /// Rows of a matrix.
    Matrix(Vec<Vec<f64>>),
}

/// A number or a list of numbers.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum ScalarOrList {
    /// One number.
    Scalar(f64),
    /// A list.
    List(Vec<f64>),
}

/// `delays`: a number of delays, or `"auto"`.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum DelaysSpec {
    /// `D`.
    Count(i64),
    /// `"auto"` (anything else is an error naming the key).
    Word(String),
}

/// `[output] densities`: `"all"`, `"none"`, or a list of delays.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum DensitiesSpec {
    /// `"all"` or `"none"`.
    Word(String),
    /// Delays `d` whose densities are written.
    List(Vec<i64>),
}

/// `[output]`.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Which densities `φ_d` are written (default: all up to d = 64).
    pub densities: Option<DensitiesSpec>,
}

/// The whole job file.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JobFile {
    /// One loop (or `network.nodes` identical loops).
    pub system: Option<SystemSpec>,
    /// Heterogeneous loops, one table each.
    pub systems: Option<Vec<SystemSpec>>,
    /// The network.
    pub network: Option<NetworkSpec>,
    /// Target event probabilities (for `thresholds`).
    pub policy: Option<PolicySpec>,
    /// Given thresholds.
    pub thresholds: Option<ThresholdSpec>,
    /// Monte Carlo settings (for `simulate`).
    pub simulate: Option<SimulateSpec>,
    /// Accuracy settings of the numerics.
    pub numerics: Option<NumericsSpec>,
    /// `majorize` settings.
    pub majorize: Option<MajorizeSpec>,
    /// `region` settings.
    pub region: Option<RegionSpec>,
    /// What is written.
    pub output: Option<OutputSpec>,
    /// `design` settings.
    pub design: Option<DesignSpec>,
    /// `rate` settings: the rates of the table.
    pub rates: Option<RatesSpec>,
}

/// `[rates]` (`etde rate`).
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RatesSpec {
    /// The rates `α`, each in (0, 1).
    pub values: Option<Vec<f64>>,
    /// Evenly spaced rates from `start` …
    pub start: Option<f64>,
    /// … to `stop` …
    pub stop: Option<f64>,
    /// … in `num` points.
    pub num: Option<i64>,
    /// `"events"` (default) or `"deliveries"`.
    pub rate_of: Option<String>,
    /// `λ` (a number or a list): the optimal Lagrangian points of
    /// distortion + λ·rate drawn on the curve.
    pub communication_cost: Option<ScalarOrList>,
    /// Which distortion the Lagrangian points minimise: `"after_update"`
    /// (default) or `"before_update"`.
    pub distortion: Option<String>,
}

/// `[design]` (`etde design`).
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DesignSpec {
    /// `total_variance` | `worst_variance` | `worst_reliability` | `event_rate`.
    pub objective: Option<String>,
    /// Decision variables: dotted job key → `[lower, upper]`.
    pub variables: Option<toml::Table>,
    /// Largest expected variance per loop (`event_rate`; optional otherwise).
    pub variance_cap: Option<f64>,
    /// Largest certified variance bound per loop (the real network's).
    pub certified_variance_cap: Option<f64>,
    /// Coarse scan points per variable (≤ 2 variables: a full grid).
    pub scan: Option<i64>,
    /// Nelder–Mead starts (the best scan points).
    pub starts: Option<i64>,
    /// Nelder–Mead iterations per start.
    pub max_iters: Option<i64>,
    /// Stay inside the real-network certified region (default true).
    pub certified: Option<bool>,
    /// Margin on the worst-contention ratio: require `r ≤ 1 − margin`
    /// (default 0, in `[0, 1)`).
    pub certified_margin: Option<f64>,
    /// `thresholds.constant` designs: `"after_update"` (default) or
    /// `"before_update"`, the distortion the objective counts.
    pub distortion: Option<String>,
    /// `distortion_plus_cost`: `λ ≥ 0`, the cost of one unit of rate.
    pub communication_cost: Option<f64>,
    /// `thresholds.constant` designs: the largest rate allowed.
    pub rate_cap: Option<f64>,
    /// `thresholds.constant` designs: `"events"` (default) or
    /// `"deliveries"`, the rate the objective and the cap count.
    pub rate_of: Option<String>,
}

/// `[majorize]`.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MajorizeSpec {
    /// Radius points per delay.
    pub radius_points: Option<i64>,
    /// Radius grid reach in standard deviations of the bound.
    pub radius_sigmas: Option<f64>,
}

/// `[region]`.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    /// Points along p_event.
    pub p_event_points: Option<i64>,
    /// Points along persistence.
    pub persistence_points: Option<i64>,
    /// `[min, max]` of p_event.
    pub p_event_range: Option<Vec<f64>>,
    /// `[min, max]` of persistence.
    pub persistence_range: Option<Vec<f64>>,
    /// Further plant coefficients whose stable regions are compared.
    pub compare_a: Option<Vec<f64>>,
    /// Delays the thresholds are designed for (coupled model only).
    pub delays: Option<i64>,
}

/// `[system]` or one `[[systems]]` table.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SystemSpec {
    /// Plant matrix `A`.
    #[serde(rename = "A")]
    pub a: Option<ScalarOrMatrix>,
    /// Noise covariance `Σw`.
    pub noise_cov: Option<ScalarOrMatrix>,
    /// Input matrix `B` (simulation only).
    #[serde(rename = "B")]
    pub b: Option<ScalarOrMatrix>,
    /// Per-loop policy (heterogeneous networks).
    pub policy: Option<PolicySpec>,
    /// Per-loop thresholds (heterogeneous networks).
    pub thresholds: Option<ThresholdSpec>,
    /// State cost of the LQ controller (simulate; default identity).
    #[serde(rename = "Q")]
    pub q_cost: Option<ScalarOrMatrix>,
    /// Input cost of the LQ controller (simulate; default identity).
    #[serde(rename = "R")]
    pub r_cost: Option<ScalarOrMatrix>,
    /// Controller gain `u = −L x̂` (simulate; default: the DARE's LQ gain).
    #[serde(rename = "L")]
    pub gain: Option<ScalarOrMatrix>,
    /// Identical loops of this type in a heterogeneous network (default 1).
    pub count: Option<i64>,
    /// Trigger weight `W` (order-n plants): the event fires when
    /// `xᵀWx > Δ²` (default I).
    pub trigger_weight: Option<ScalarOrMatrix>,
}

/// `[network]`.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NetworkSpec {
    /// `M`.
    pub nodes: Option<i64>,
    /// `pα` or one per attempt.
    pub persistence: Option<ScalarOrList>,
    /// `R`.
    pub attempts: Option<i64>,
    /// `"bianchi"` or `"exact"`.
    pub model: Option<String>,
    /// Fixed busy probability `p`.
    pub busy: Option<f64>,
    /// Fixed delivery probability `s`.
    pub delivery: Option<f64>,
}

/// `[policy]`.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PolicySpec {
    /// constant | additive | exponential | table | rate.
    pub kind: String,
    /// `p_γ` (constant), `p_γ,1` (additive, exponential) or the table.
    pub p_event: Option<ScalarOrList>,
    /// Additive increment ratio.
    pub eta: Option<f64>,
    /// Exponential factor.
    pub mu: Option<f64>,
    /// `kind = "rate"`: the long-run rate `α ∈ (0, 1)`.
    pub rate: Option<f64>,
    /// `kind = "rate"`: `"events"` (default) or `"deliveries"`.
    pub rate_of: Option<String>,
    /// `D` for the policy, or `"auto"`.
    pub delays: Option<DelaysSpec>,
}

/// `[thresholds]`.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ThresholdSpec {
    /// `Δ_1..`; the last value repeats up to `delays`.
    pub values: Option<Vec<f64>>,
    /// `D`, or `"auto"`.
    pub delays: Option<DelaysSpec>,
}

/// `[simulate]`.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SimulateSpec {
    /// Periods per replication.
    pub periods: Option<i64>,
    /// Periods discarded at the start.
    pub warmup: Option<i64>,
    /// Independent networks.
    pub replications: Option<i64>,
    /// Seed.
    pub seed: Option<i64>,
    /// State traces kept.
    pub traces: Option<i64>,
    /// `"threshold"` (default) or `"bernoulli"` (i.i.d. events with the
    /// constant policy's p_event; a test mode).
    pub trigger: Option<String>,
    /// Read the thresholds from a `thresholds` output file.
    pub thresholds_file: Option<String>,
    /// Largest delay with its own statistics bin (later delays are pooled).
    pub max_delay: Option<i64>,
}

/// `[numerics]`: accuracy settings (defaults in `etde::tolerances`).
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NumericsSpec {
    /// Gauss–Legendre nodes per panel.
    pub panel_nodes: Option<i64>,
    /// Phase per panel (radians).
    pub panel_phase: Option<f64>,
    /// Grid half-width in standard deviations of the bound.
    pub domain_sigmas: Option<f64>,
    /// Spectral cut.
    pub band_eps: Option<f64>,
    /// Grid oversampling.
    pub oversample: Option<f64>,
    /// Smallest grid.
    pub min_points: Option<i64>,
    /// Largest grid.
    pub max_points: Option<i64>,
    /// Points of the long-horizon window.
    pub window_points: Option<i64>,
    /// `delays = "auto"`: tolerance on the horizon's effect.
    pub horizon_tol: Option<f64>,
    /// `delays = "auto"`: longest horizon.
    pub max_delays: Option<i64>,
    /// Memory that kept densities may take (bytes).
    pub max_memory: Option<f64>,
    /// Engine: "grid" (n = 1), "quadrature" (n ≤ 3), "particles" (any n).
    pub method: Option<String>,
    /// Particles per replication (`method = "particles"`).
    pub particles: Option<i64>,
    /// Independent particle replications (standard errors).
    pub replications: Option<i64>,
    /// Seed of the particle streams.
    pub seed: Option<i64>,
}

/// Parse TOML text into a [`JobFile`]; errors keep the parser's line and key.
pub fn parse(text: &str) -> Result<JobFile, crate::EtdeError> {
    toml::from_str(text).map_err(|e| {
        let msg = readable(&e.to_string());
        match e.span().and_then(|s| key_at(text, s.start)) {
            Some(key) => crate::EtdeError::Parse(format!("`{key}`: {msg}")),
            None => crate::EtdeError::Parse(msg),
        }
    })
}

/// The dotted key whose value holds byte `at` of `text` (1-based indices
/// for list elements and `[[tables]]`, as overrides name them), from the
/// document's spans; `None` where the text does not parse as TOML or no
/// value holds `at`.
fn key_at(text: &str, at: usize) -> Option<String> {
    let doc = toml_edit::Document::parse(text).ok()?;
    in_table(doc.as_table(), at, "")
}

fn holds(span: Option<std::ops::Range<usize>>, at: usize) -> bool {
    span.is_some_and(|s| s.start <= at && at < s.end.max(s.start + 1))
}

fn dotted(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

fn in_table(t: &toml_edit::Table, at: usize, prefix: &str) -> Option<String> {
    t.iter().find_map(|(k, item)| {
        let path = dotted(prefix, k);
        match item {
            toml_edit::Item::Value(v) if holds(v.span(), at) => Some(in_value(v, at, path)),
            toml_edit::Item::Table(sub) => in_table(sub, at, &path),
            toml_edit::Item::ArrayOfTables(a) => {
                a.iter().enumerate().find_map(|(i, sub)| in_table(sub, at, &format!("{path}.{}", i + 1)))
            }
            _ => None,
        }
    })
}

fn in_value(v: &toml_edit::Value, at: usize, path: String) -> String {
    match v {
        toml_edit::Value::InlineTable(t) => t
            .iter()
            .find(|(_, x)| holds(x.span(), at))
            .map_or(path.clone(), |(k, x)| in_value(x, at, dotted(&path, k))),
        toml_edit::Value::Array(a) => a
            .iter()
            .enumerate()
            .find(|(_, x)| holds(x.span(), at))
            .map_or(path.clone(), |(i, x)| in_value(x, at, format!("{path}.{}", i + 1))),
        _ => path,
    }
}

/// The parser's words for our value shapes, in the job file's terms.
fn readable(msg: &str) -> String {
    let mut m = msg.to_string();
    for (raw, says) in [
        (
            "untagged enum ScalarOrMatrix",
            "the expected shape: a number, or a matrix as rows like [[1.0, 0.5], [0.0, 0.9]]",
        ),
        ("untagged enum ScalarOrList", "the expected shape: a number, or a list of numbers"),
        ("untagged enum DelaysSpec", "the expected shape: an integer number of delays, or \"auto\""),
        (
            "untagged enum DensitiesSpec",
            "the expected shape: \"all\", \"none\", or a list of delays [d, ...]",
        ),
    ] {
        m = m.replace(
            &format!("data did not match any variant of {raw}"),
            &format!("the value does not have {says}"),
        );
    }
    m
}

#[cfg(test)]
mod key_tests {
    use super::parse;

    fn key_of(text: &str) -> String {
        match parse(text) {
            Err(crate::EtdeError::Parse(m)) => m.split('`').nth(1).unwrap_or("").to_string(),
            other => panic!("expected a parse error, got {other:?}"),
        }
    }

    #[test]
    fn a_type_error_names_its_dotted_key() {
        assert_eq!(key_of("[simulate]\nperiods = 1e4\n"), "simulate.periods");
        // A matrix written one row per line is not a header.
        assert_eq!(key_of("[system]\nA = [\n  [1.0, 0.0],\n  [0.0, 1.0],\n]\ncount = 2.5\n"), "system.count");
        // An element of a multi-line array, 1-based.
        assert_eq!(key_of("[rates]\nvalues = [\n                    \"x\",\n]\nnum = 3\n"), "rates.values.1");
        // An inline table over several lines, and on one line.
        assert_eq!(
            key_of("[system]\npolicy = { kind = \"rate\",\n  rate = \"0.1\" }\n"),
            "system.policy.rate"
        );
        // [[systems]]: the element's 1-based index.
        assert_eq!(key_of("[[systems]]\ncount = 1\n[[systems]]\ncount = 2.5\n"), "systems.2.count");
        // A quoted header.
        assert_eq!(key_of("[\"simulate\"]\nperiods = 1e4\n"), "simulate.periods");
    }
}
