//! The schema of every HDF5 dataset and group attribute a command writes:
//! path, units, description and shape, in one table (`ENTRIES`). The
//! writers' strings are these strings (`tests/schema.rs` runs every
//! `data/` example through a memory writer and fails on a dataset that no
//! entry matches), and the user guide's HDF5 table
//! (`docs/guide/src/hdf5.md`) is rendered from it
//! ([`markdown`]; `ETDE_BLESS=1 cargo test --test schema` rewrites it).
//!
//! Templates: in a path, `[loop_{k}/]` is an optional part (with
//! `[[systems]]` the per-loop datasets go under `/loop_k/`) and `{name}`
//! stands for any non-empty text (a delay, a run's name); in a description
//! `{name}` stands for any text (a number, a list, a caveat). Other text
//! must match exactly. The merged file of `etde merge` holds these results
//! under `/results/` (see `docs/guide/src/batch.md`); the batch part files' internal
//! layout is described in `src/batch/store.rs`.

/// What an entry describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A dataset with `units` and `description` attributes.
    Dataset,
    /// A text attribute of a group (the path's last part is its name).
    Attribute,
}

/// One dataset (or group attribute) of the layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Entry {
    /// Which writer (`src/output/<section>_out.rs`) writes it.
    pub section: &'static str,
    /// Path template, without the leading `/`.
    pub path: &'static str,
    /// Shape and element type: `scalar`, `attribute`, or the names of
    /// the axes' dimensions in parentheses (`(d_event)`, `(loop, attempt)`;
    /// see `DIMS`), then `u8` or `u64` where the values are not float64.
    /// A name with a `{…}` part is the dataset's own name for a 1-D
    /// dataset (a coordinate) or named by its writer.
    pub shape: &'static str,
    /// The `units` attribute, exactly.
    pub units: &'static str,
    /// The `description` attribute (a template; empty for an attribute).
    pub description: &'static str,
}

impl Entry {
    /// Dataset or group attribute.
    pub fn kind(&self) -> Kind {
        if self.shape == "attribute" {
            Kind::Attribute
        } else {
            Kind::Dataset
        }
    }

    /// The dimension names of its axes (empty for a scalar or an
    /// attribute).
    pub fn dims(&self) -> Vec<&'static str> {
        let shape = self.shape;
        match (shape.find('('), shape.find(')')) {
            (Some(a), Some(b)) if a < b => shape[a + 1..b].split(',').map(str::trim).collect(),
            _ => Vec::new(),
        }
    }
}

/// A dimension of the layout: every file carries it as an HDF5 dimension
/// scale (what netCDF readers such as h5netcdf and xarray show as a named
/// dimension), shared by the datasets of a group that share the axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dim {
    /// The name (the scale dataset's name in its group).
    pub name: &'static str,
    /// The first value of its index coordinate (`first, first + 1, …`,
    /// stored as uint64), or `None` where a 1-D dataset of this name in
    /// the group (or a parent group) holds the coordinate's values.
    pub first: Option<u64>,
    /// The index coordinate's `units`.
    pub units: &'static str,
    /// The index coordinate's `description`.
    pub description: &'static str,
}

const fn dim(name: &'static str, first: u64, units: &'static str, description: &'static str) -> Dim {
    Dim { name, first: Some(first), units, description }
}

const fn coordinate(name: &'static str) -> Dim {
    Dim { name, first: None, units: "", description: "" }
}

/// Every dimension name the schema uses ([`Entry::dims`]).
pub(crate) static DIMS: &[Dim] = &[
    dim("d", 0, "delay", "delay d (periods since the last delivery), d = 0..D"),
    dim("d_event", 1, "delay", "delay d of a check, d = 1..D (the delay of p_gamma,d and Delta_d)"),
    dim("d_ratio", 0, "delay", "delay d of the ratio pi(I,d+1)/pi(I,d), d = 0..D-1"),
    dim("d_event_bianchi", 1, "delay", "delay d = 1..D of the evolution at the Bianchi delivery"),
    dim("d_event_exact", 1, "delay", "delay d = 1..D of the evolution at the exact model's delivery"),
    dim("d_event_coupled", 1, "delay", "delay d = 1..D of the coupled network model"),
    dim(
        "d_fresh",
        0,
        "delay",
        "delay d before the check of a fresh event, d = 0..F-1 (the last pools longer delays)",
    ),
    dim(
        "run",
        0,
        "period",
        "consecutive failed periods k before an event, k = 0..K (the last pools longer runs)",
    ),
    dim(
        "run_failed",
        1,
        "period",
        "consecutive failed periods k before an event, k = 1..K (the last pools longer runs)",
    ),
    dim(
        "loop",
        1,
        "1",
        "loop (network node) j, from 1, in job order (one per loop type where the job's loops are alike)",
    ),
    dim("loop_type", 1, "1", "loop type (entry of [[systems]]), from 1"),
    dim("attempt", 1, "1", "attempt r = 1..R within a period"),
    dim("one", 0, "1", "a single value, stored as a 1-element array"),
    dim("bound", 0, "1", "0: lower end, 1: upper end"),
    dim("share", 0, "1", "counted periods pooled: 0 the first 1/8, 1 the first 1/4, 2 the first 1/2, 3 all"),
    dim("trace", 1, "1", "traced loop, from 1 (the job's first loops)"),
    dim("period", 0, "period", "period k, warm-up included"),
    dim("i", 1, "1", "state component (row), from 1"),
    dim("j", 1, "1", "state component (column), from 1"),
    dim("rule", 0, "1", "0: the reported (refined) rule, 1: the base rule"),
    dim("run_kind", 0, "1", "0: the reported (refined) run, 1: the base run"),
    dim("setting", 0, "1", "0: particles per replication, 1: replications, 2: seed"),
    dim("stage", 0, "1", "0: designed thresholds, 1: calibrated thresholds"),
    dim("variable", 0, "1", "decision variable, in the order of the variables attribute of /design"),
    dim("point", 0, "1", "scanned point, row-major over the landscape grid"),
    dim("grid_point", 0, "1", "point of the row's radius grid (see radius)"),
    coordinate("x"),
    coordinate("x_cut"),
    coordinate("x{i}"),
    coordinate("p_event"),
    coordinate("persistence"),
    coordinate("rho"),
    coordinate("delays"),
    coordinate("alpha"),
    coordinate("communication_cost"),
];

/// The dimension `name` (`DIMS`; a name with a `{…}` part matches its
/// template).
pub fn dimension(name: &str) -> Option<&'static Dim> {
    DIMS.iter().find(|d| matches(d.name.as_bytes(), name.as_bytes(), true))
}

/// An entry (for the table below and for a command's own datasets).
pub const fn e(
    section: &'static str,
    path: &'static str,
    shape: &'static str,
    units: &'static str,
    description: &'static str,
) -> Entry {
    Entry { section, path, shape, units, description }
}

/// Every dataset and group attribute, grouped by writer.
pub(crate) static ENTRIES: &[Entry] = &[
    e("design", "design/{verified}/total_variance", "scalar", "state^2", "simulated Σ_j M_j E‖x − x̂^s‖²_j"),
    e("design", "design/{verified}/total_variance_se", "scalar", "state^2", "its standard error (types independent)"),
    e("design", "design/{verified}/settled", "(loop_type) u8", "1", "1 when every loop type's simulated predicted-error second moment settled (0: verification failed)"),
    e("design", "design/{verified}/unsettled", "attribute", "", ""),
    e("design", "design/{verified}/worst_reliability", "scalar", "1", "simulated min_j π_j(I,0)"),
    e("design", "design/{verified}/worst_reliability_se", "scalar", "1", "its standard error"),
    e("design", "design/{verified}/variance", "(loop_type)", "state^2", "simulated E‖x − x̂^s‖² per loop type"),
    e("design", "design/{verified}/variance_se", "(loop_type)", "state^2", "standard error"),
    e("design", "design/{verified}/reliability", "(loop_type)", "1", "simulated π(I,0) per loop type"),
    e("design", "design/{verified}/reliability_se", "(loop_type)", "1", "standard error"),
    e("design", "design/variables", "attribute", "", ""),
    e("design", "design/objective", "attribute", "", ""),
    e("design", "design/stop_reason", "attribute", "", ""),
    e("design", "design/binding", "attribute", "", ""),
    e("design", "design/values", "(variable)", "1", "the chosen value of each decision variable (see the variables attribute)"),
    e("design", "design/lower", "(variable)", "1", "lower bounds"),
    e("design", "design/upper", "(variable)", "1", "upper bounds"),
    e("design", "design/objective", "scalar", "1", "the objective at the design (state^2 for variances, 1 for reliability, events/period for the event rate)"),
    e("design", "design/iterations", "(one) u64", "1", "Nelder–Mead iterations of the best start"),
    e("design", "design/evaluations", "(one) u64", "1", "objective evaluations in all"),
    e("design", "design/sensitivity_minus", "(variable)", "1", "objective change for −1 % in each variable (−1 for integers)"),
    e("design", "design/sensitivity_plus", "(variable)", "1", "objective change for +1 % in each variable (+1 for integers)"),
    e("design", "design/variance", "(loop_type)", "state^2", "predicted Σ_d π(I,d) tr Cov φ_d per loop type"),
    e("design", "design/reliability", "(loop_type)", "1", "predicted π(I,0) per loop type"),
    e("design", "design/event_rate", "(loop_type)", "1/period", "predicted τ per loop type"),
    e("design", "design/delivery", "(loop_type)", "1", "predicted s per loop type"),
    e("design", "design/certified_required", "attribute", "", ""),
    e("design", "design/reference/values", "(variable)", "1", "the job's own values of the variables (the hand-picked design)"),
    e("design", "design/reference/objective", "scalar", "1", "the objective there"),
    e("design", "design/reference/variance", "(loop_type)", "state^2", "predicted expected variance per loop type"),
    e("design", "design/reference/reliability", "(loop_type)", "1", "predicted π(I,0) per loop type"),
    e("design", "design/landscape/points", "(point, variable)", "1", "scanned values of the continuous variables, row per point"),
    e("design", "design/landscape/objective", "(point)", "1", "objective per scanned point (NaN: infeasible)"),
    e("design", "design/landscape/feasible", "(point) u8", "1", "1 where every constraint holds"),
    e("design", "design/landscape/grid", "(variable) u64", "1", "points per axis (row-major grid)"),
    e("design", "design/calibrate/[loop_{k}/]target", "(d_event)", "1", "target p_γ,d; d = 1..D"),
    e("design", "design/calibrate/[loop_{k}/]delta_designed", "(d_event)", "state", "designed Δ_d (exact model)"),
    e("design", "design/calibrate/[loop_{k}/]delta", "(d_event)", "state", "calibrated Δ_d"),
    e("design", "design/calibrate/[loop_{k}/]p_event_designed", "(d_event)", "1", "simulated p_γ,d with the designed Δ_d"),
    e("design", "design/calibrate/[loop_{k}/]p_event_designed_se", "(d_event)", "1", "its standard error"),
    e("design", "design/calibrate/[loop_{k}/]p_event", "(d_event)", "1", "simulated p_γ,d with the calibrated Δ_d"),
    e("design", "design/calibrate/[loop_{k}/]p_event_se", "(d_event)", "1", "its standard error"),
    e("design", "design/calibrate/[loop_{k}/]steered", "(d_event) u8", "1", "1 where the delay had enough visits to be calibrated"),
    e("design", "design/calibrate/rounds", "(one) u64", "1", "simulations run (common random numbers)"),
    e("design", "design/calibrate/max_abs_z", "(stage)", "1", "largest |p̂_d − p_d| / SE over steered delays: designed, calibrated"),
    e("design", "design/[reference/]worst_contention_ratio", "(loop_type)", "1", "r = (1 - s_worst) rho(A)^2 per loop type (r < 1: certified in the real network)"),
    e("design", "design/[reference/]certified", "(loop_type) u8", "1", "1 where the loop type is certified in the real network"),
    e("design", "design/[reference/]certificate", "attribute", "", ""),
    e("evolve", "[loop_{k}/]evolution/p_event", "(d_event)", "1", "p_gamma,d = P(|x| > Delta_d) for x ~ phi_{d-1}; index i holds d = i + 1, d = 1..D"),
    e("evolve", "[loop_{k}/]evolution/p_event_error_estimate", "(d_event)", "1", "absolute error estimate of p_event: |base - refined run| + bound on mass outside the grid; d = 1..D"),
    e("evolve", "[loop_{k}/]evolution/variance_predicted", "(d)", "state^2", "tr Cov phi_d, the predicted-error variance; d = 0..D"),
    e("evolve", "[loop_{k}/]evolution/variance_predicted_error_estimate", "(d)", "state^2", "absolute error estimate of variance_predicted (|base - refined run|); d = 0..D"),
    e("evolve", "[loop_{k}/]evolution/mean", "(d)", "state", "mean of phi_d; d = 0..D"),
    e("evolve", "[loop_{k}/]evolution/mass_outside_grid_bound", "(d)", "1", "upper bound on the mass of phi_d outside its grid cell [-L_d, L_d): erfc(L_d / sqrt(2 P_hat_d)) by majorization; d = 0..D"),
    e("evolve", "[loop_{k}/]evolution/grid_points", "(d) u64", "1", "grid points of phi_d; d = 0..D"),
    e("evolve", "[loop_{k}/]evolution/resolved_radius", "(d)", "state", "radius up to which the stored samples are phi_d: the grid half-width, or the resolved window of long horizons with |A| > 1 (beyond it the samples are tapered; mean and variance stay exact); d = 0..D"),
    e("evolve", "[loop_{k}/]evolution/p_event_relative", "(d_event) u8", "1", "1 where p_event (below 1e-4) came from the Gaussian-mixture tail, accurate in relative terms; 0 where it came from the grid (absolute accuracy ~1e-16); d = 1..D"),
    e("evolve", "[loop_{k}/]evolution/threshold_clipped", "(d_event) u8", "1", "1 where Delta_d lay beyond the grid cell of phi_{d-1} and was clipped to it (p_event is then the mass outside the cell, exact to mass_outside_grid_bound; a warning is printed); d = 1..D"),
    e("evolve", "[loop_{k}/]thresholds/delta", "(d_event)", "state", "thresholds Delta_d used; d = 1..D"),
    e("evolve", "[loop_{k}/]markov/pi_idle", "(d)", "1", "pi(I,d), normalised over all d >= 0 with a geometric tail beyond D (see tail_mass); d = 0..D"),
    e("evolve", "[loop_{k}/]markov/tail_mass", "scalar", "1", "sum of pi(I,d) over d > D, geometric continuation with ratio 1 - p_gamma,D s"),
    e("evolve", "[loop_{k}/]markov/tail_ratio", "scalar", "1", "ratio 1 - p_gamma,D s of the geometric tail (rounds to 1 below 1e-16: see tail_rate)"),
    e("evolve", "[loop_{k}/]markov/tail_rate", "scalar", "1", "rate p_gamma,D s of the geometric tail (the exact complement of tail_ratio)"),
    e("evolve", "[loop_{k}/]density/d_{d}/x", "(x)", "state", "grid of phi_{d} (spacing {spacing})"),
    e("evolve", "[loop_{k}/]density/d_{d}/phi", "(x)", "1/state", "phi_{d}, the predicted-error density"),
    e("evolve", "[loop_{k}/]density/d_{d}/x_cut", "(x_cut)", "state", "grid of phi_{d-1} (where the cut at Delta_{d} acts)"),
    e("evolve", "[loop_{k}/]density/d_{d}/phi_nonevent", "(x_cut)", "1/state", "phi(N,{d}) = phi_{d-1} 1(|x| <= Delta_{d}) / q_gamma,{d}"),
    e("evolve", "[loop_{k}/]density/d_{d}/phi_event", "(x_cut)", "1/state", "phi(E,{d}) = phi_{d-1} 1(|x| > Delta_{d}) / p_gamma,{d}"),
    e("evolve", "[loop_{k}/]evolution/variance_bound", "(d)", "state^2", "tr P_hat_d of the majorizing Gaussian, P_hat_d = rho(A)^2 P_hat_{d-1} + Sigma_w, P_hat_0 = Sigma_w; d = 0..D{saturated}"),
    e("evolve", "[loop_{k}/]evolution/variance_bound_log10", "(d)", "log10(state^2)", "log10 tr P_hat_d (finite where P_hat_d exceeds f64); d = 0..D"),
    e("evolve", "[loop_{k}/]evolution/stationary_from", "(one) u64", "delay", "the evolution was stationary (inputs constant, grid fixed, p_event, variance and mean unchanged to 16 eps for 8 steps) and delays d >= this value repeat its last step"),
    e("horizon", "[loop_{k}/]markov/reliability_error_estimate", "scalar", "1", "error estimate of pi(I,0): |base - refined run| + horizon error + rounding floor"),
    e("horizon", "[loop_{k}/]markov/horizon_error_estimate", "scalar", "1", "estimated |pi(I,0) at D - pi(I,0) at D = infinity| from the settling of pi(I,0) with D (inf: not settled; then the tail mass is used in reliability_error_estimate)"),
    e("horizon", "[loop_{k}/]markov/expected_variance", "scalar", "state^2", "sum_d pi(I,d) tr Cov phi_d with the terms beyond D continued from their asymptotics (Var phi_d settling geometrically, or growing geometrically; see variance_tail attribute)"),
    e("horizon", "[loop_{k}/]markov/expected_variance_horizon_error_estimate", "scalar", "state^2", "estimated horizon error of expected_variance"),
    e("horizon", "[loop_{k}/]markov/p_event_limit", "scalar", "1", "asymptotic event probability lim p_gamma,d used by the tail and Theorem 1"),
    e("horizon", "[loop_{k}/]markov/p_event_limit_error_estimate", "scalar", "1", "uncertainty of p_event_limit"),
    e("horizon", "[loop_{k}/]markov/variance_tail", "attribute", "", ""),
    e("horizon", "[loop_{k}/]markov/delays_auto", "(one) u8", "1", "1 when delays = \"auto\" chose D"),
    e("horizon", "[loop_{k}/]markov/p_event_limit_source", "attribute", "", ""),
    e("horizon", "[loop_{k}/]markov/distortion_after_update", "scalar", "state^2", "time-average squared error after the update (0 in a period whose update is delivered): sum_d pi(I,d) [(1 - s) E_d x^2 + s (integral of x^2 phi_d over |x| <= Delta_(d+1))]; expected_variance = A^2 distortion_after_update + noise_cov"),
    e("horizon", "[loop_{k}/]markov/distortion_after_update_error_estimate", "scalar", "state^2", "error estimate of distortion_after_update: horizon error + |base - refined run| + rounding floor"),
    e("majorize", "[loop_{k}/]majorization/radius", "(d, grid_point)", "state", "radius grid per d (d = 0..D rows), 0..c sqrt(P_hat_d), stopping at evolution/resolved_radius for the windowed densities of long horizons"),
    e("majorize", "[loop_{k}/]majorization/cdf", "(d, grid_point)", "1", "F_d(r) = mass of the symmetric decreasing rearrangement of phi_d within |x| <= r; d = 0..D rows"),
    e("majorize", "[loop_{k}/]majorization/cdf_bound", "(d, grid_point)", "1", "F_hat_d(r) = P(|x| <= r), x ~ N(0, P_hat_d); d = 0..D rows"),
    e("majorize", "[loop_{k}/]majorization/holds", "(d) u8", "1", "1 if F_d >= F_hat_d - error estimate at every radius (phi_d majorizes phi_hat_d); d = 0..D"),
    e("majorize", "[loop_{k}/]majorization/margin", "(d)", "1", "min over r > 0 of F_d(r) - F_hat_d(r); d = 0..D"),
    e("majorize", "[loop_{k}/]majorization/margin_radius", "(d)", "state", "radius of the smallest margin; d = 0..D"),
    e("majorize", "[loop_{k}/]majorization/cdf_error_estimate", "(d)", "1", "max |F_d(base) - F_d(refined run)| over the radii; d = 0..D"),
    e("majorize", "[loop_{k}/]majorization/rearranged_numerically", "(d) u8", "1", "1 if phi_d was not symmetric non-increasing and was rearranged from level sets (second order); d = 0..D"),
    e("network", "network/delivery", "(loop)", "1", "delivery probability s_j per loop (network fixed point)"),
    e("network", "network/busy", "(loop)", "1", "the paper's aggregate busy probability p_j = 1 - s_j / p_alpha,1 per loop (negative when retransmissions make s_j > p_alpha; steady state needs p_j < 1)"),
    e("network", "network/busy_per_attempt", "(loop, attempt)", "1", "per-attempt busy probability p_{j,r}, loop x attempt r = 1..R"),
    e("network", "network/event_rate", "(loop)", "1", "event probability per period tau_j per loop"),
    e("network", "network/event_rate_horizon_error_estimate", "(loop)", "1", "horizon error estimate of tau_j (that of pi(I,0) divided by s_j) per loop type"),
    e("network", "network/delivery_horizon_error_estimate", "(loop)", "1", "change of s_j when every tau moves by its horizon error (both ways), per loop type"),
    e("network", "network/persistence", "(attempt)", "1", "persistence p_alpha,r, r = 1..R"),
    e("network", "network/fixed_point_residual", "scalar", "1", "max |s' - s| at the last iteration; stop reason: {reason}; iterations: {iterations}; model: {model}; nodes M = {nodes}"),
    e("network", "network/fixed_point_iterations", "(one) u64", "1", "network fixed-point iterations (stop reason: {reason})"),
    e("network", "[loop_{k}/]delivery", "(one)", "1", "delivery probability s of this loop"),
    e("network", "[loop_{k}/]reliability", "(one)", "1", "pi(I,0) of this loop"),
    e("network", "network/reliability", "(loop)", "1", "reliability Pr(delta = 1) = pi_j(I,0) per loop"),
    e("network", "network/delivery", "(loop)", "1", "delivery probability s per loop (given)"),
    e("network", "network/busy", "(loop)", "1", "busy probability p per loop (given); s = persistence (1 - p)"),
    e("network", "network/persistence", "(loop)", "1", "persistence p_alpha per loop (given)"),
    e("region", "region/p_event", "(p_event)", "1", "constant-policy event probability p_gamma (rows)"),
    e("region", "region/persistence", "(persistence)", "1", "persistence p_alpha (columns)"),
    e("region", "region/reliability", "(p_event, persistence)", "1", "pi(I,0) = p_gamma s; M = {nodes}, R = {attempts}, model {model}"),
    e("region", "region/loss", "(p_event, persistence)", "1", "p_l = 1 - pi(I,0)"),
    e("region", "region/busy", "(p_event, persistence)", "1", "aggregate busy probability 1 - s/p_alpha"),
    e("region", "region/delivery", "(p_event, persistence)", "1", "delivery probability s"),
    e("region", "region/stable", "(p_event, persistence) u8", "1", "1 where Theorem 2 holds, (1 - p_gamma s) rho^2 < 1 with rho = {rho}, and busy < 1"),
    e("region", "region/worst_contention_delivery", "(persistence)", "1", "s_worst per persistence (columns): delivery of a pending loop when every other loop contends from the first attempt (exact protocol)"),
    e("region", "region/worst_contention_ratio", "(persistence)", "1", "r = (1 - s_worst) rho^2 per persistence (columns), rho = {rho}"),
    e("region", "region/certified", "(p_event, persistence) u8", "1", "1 where the real-network certificate holds, (1 - s_worst) rho^2 < 1 with rho = {rho} (bounded thresholds)"),
    e("region", "region/compare/certified", "(rho, p_event, persistence)", "1", "real-network certified masks (1/0) per compared rho, p_gamma rows, p_alpha columns"),
    e("region", "region/compare/rho", "(rho)", "1", "spectral radii compared (region.compare_a)"),
    e("region", "region/compare/stable", "(rho, p_event, persistence)", "1", "Theorem-2 stable masks (1/0) per compared rho, p_gamma rows, p_alpha columns"),
    e("region", "region/stable", "(p_event, persistence) u8", "1", "1 where the coupled model computes finite variance, lambda* rho^2 < 1 with rho = {rho} (computed by the coupled model: thresholds for p_gamma at d = 1..{delays})"),
    e("region", "region/failure_run_rate", "(p_event, persistence)", "1", "lambda*, decay rate of runs of failed periods of a pending loop (coupled model, thresholds for p_gamma at d = 1..{delays}, rho = {rho})"),
    e("region", "region/failure_run_rate_model_error", "(p_event, persistence)", "1", "model error estimate of lambda* (twice its change under the next lower closure, plus 1 %)"),
    e("region", "region/tail_index", "(p_event, persistence)", "1", "tail index kappa = ln(1/lambda*) / ln rho of the error, rho = {rho} (coupled model)"),
    e("region", "region/reliability_model_error", "(p_event, persistence)", "1", "model error estimate of pi(I,0) (twice its change under the next lower closure, plus 1 %)"),
    e("region", "region/failed", "(p_event, persistence) u8", "1", "1 where the coupled model could not be computed (the point's values are NaN; stdout gives the first reason)"),
    e("region", "region/compare/stable", "(rho, p_event, persistence)", "1", "stable masks (1/0) per compared rho, computed by the coupled model (lambda* rho^2 < 1 with each plant's own thresholds), p_gamma rows, p_alpha columns"),
    e("region", "region/compare/failure_run_rate", "(rho, p_event, persistence)", "1", "lambda* per compared rho (coupled model, each plant's own thresholds), p_gamma rows, p_alpha columns"),
    e("region", "region/compare/failed", "(rho, p_event, persistence)", "1", "1 where the coupled model could not be computed for the compared rho (its mask reads 0 there)"),
    e("region", "region/reliability", "(p_event, persistence)", "1", "pi(I,0) = tau s_bar (coupled model: tau the event rate, s_bar the mean delivery of an event); M = {nodes}, R = {attempts}, model {model}"),
    e("region", "region/delivery", "(p_event, persistence)", "1", "mean delivery probability of an event s_bar = pi(I,0)/tau (coupled model)"),
    e("simulate", "simulation/reliability", "(loop)", "1", "simulated reliability Pr(delta = 1) per loop (node), in job order"),
    e("simulate", "simulation/reliability_se", "(loop)", "1", "standard error across {units} {unit_kind}"),
    e("simulate", "simulation/fixed_delivery", "scalar", "1", "check mode: each event delivered with this probability, independently (no CSMA contention)"),
    e("simulate", "[loop_{k}/]simulation/p_event", "(d_event)", "1", "simulated event frequency at delay d; {bins}; NaN where never visited"),
    e("simulate", "[loop_{k}/]simulation/p_event_se", "(d_event)", "1", "standard error across {units} {unit_kind}"),
    e("simulate", "[loop_{k}/]simulation/count", "(d_event) u64", "1", "periods counted at each delay; {bins}"),
    e("simulate", "[loop_{k}/]simulation/delay_distribution", "(d_event)", "1", "fraction of periods at each delay; {bins}"),
    e("simulate", "[loop_{k}/]simulation/state_second_moment", "scalar", "state^2", "E ||x||^2{caveat}"),
    e("simulate", "[loop_{k}/]simulation/estimation_error_second_moment", "scalar", "state^2", "E ||x - x_hat^c_{k|k}||^2{caveat}"),
    e("simulate", "[loop_{k}/]simulation/prediction_error_second_moment", "scalar", "state^2", "E ||x - x_hat^s_k||^2 (the predicted error the density evolution describes){caveat}"),
    e("simulate", "[loop_{k}/]simulation/{moment}_se", "scalar", "state^2", "standard error across {units} {unit_kind}{caveat}"),
    e("simulate", "[loop_{k}/]simulation/settling/tail_index", "scalar", "1", "Hill estimate of the tail index of ||x - x_hat^s|| (second moments finite when > 2)"),
    e("simulate", "[loop_{k}/]simulation/settling/tail_index_se", "scalar", "1", "its standard error (jackknife over replication groups; alpha/sqrt(k) with < 8 replications)"),
    e("simulate", "[loop_{k}/]simulation/settling/tail_k", "(one) u64", "1", "order statistics used by the Hill estimate"),
    e("simulate", "[loop_{k}/]simulation/reliability", "(one)", "1", "pooled simulated reliability of this loop"),
    e("simulate", "[loop_{k}/]simulation/reliability_se", "(one)", "1", "standard error across {units} {unit_kind}"),
    e("simulate", "[loop_{k}/]thresholds/delta", "(d_event)", "state", "thresholds Delta_d used; d = 1..D, the last repeats"),
    e("simulate", "[loop_{k}/]simulation/analytic/reliability_bianchi", "scalar", "1", "pi(I,0), Bianchi decoupling + density evolution"),
    e("simulate", "[loop_{k}/]simulation/analytic/reliability_exact", "scalar", "1", "pi(I,0), exact intra-period model + density evolution"),
    e("simulate", "[loop_{k}/]simulation/analytic/p_event_bianchi", "(d_event_bianchi)", "1", "p_gamma,d from the density evolution at the Bianchi delivery; d = 1..D"),
    e("simulate", "[loop_{k}/]simulation/analytic/p_event_exact", "(d_event_exact)", "1", "p_gamma,d from the density evolution at the exact intra-period model's delivery; d = 1..D"),
    e("simulate", "[loop_{k}/]simulation/analytic/variance_bianchi", "scalar", "state^2", "sum_d pi(I,d) Var phi_d at the Bianchi's delivery (the paper's model; compare prediction_error_second_moment)"),
    e("simulate", "[loop_{k}/]simulation/analytic/variance_exact", "scalar", "state^2", "sum_d pi(I,d) Var phi_d at the exact intra-period model's delivery (the paper's model; compare prediction_error_second_moment)"),
    e("simulate", "[loop_{k}/]simulation/analytic/model", "attribute", "", ""),
    e("simulate", "[loop_{k}/]simulation/analytic/reliability_coupled", "scalar", "1", "pi(I,0), coupled network model + class-resolved density evolution"),
    e("simulate", "[loop_{k}/]simulation/analytic/p_event_coupled", "(d_event_coupled)", "1", "p_gamma,d of the coupled network model; d = 1..D"),
    e("simulate", "[loop_{k}/]simulation/analytic/variance_coupled", "scalar", "state^2", "sum_d pi(I,d) Var phi_d of the coupled network model (compare prediction_error_second_moment)"),
    e("simulate", "[loop_{k}/]simulation/analytic/variance_coupled_model_error", "scalar", "state^2", "model error estimate of the coupled variance: twice its change under the next lower closure, plus 1 % of it"),
    e("simulate", "[loop_{k}/]simulation/analytic/delivery_by_run_coupled", "(run)", "1", "s_k of the coupled network model: delivery of an event after k consecutive failed periods; k = 0..K (the last pools longer runs)"),
    e("simulate", "[loop_{k}/]simulation/analytic/failure_run_rate_coupled", "scalar", "1", "lambda* of the coupled network model: decay rate of long failure runs (1 - lim s_k)"),
    e("simulate", "[loop_{k}/]simulation/delivery_by_run", "(run)", "1", "simulated delivery of an event after k consecutive failed periods; k = 0..{n} consecutive failed periods before the event (the last pools longer runs); NaN where none"),
    e("simulate", "[loop_{k}/]simulation/delivery_by_run_se", "(run)", "1", "standard error across {units} {unit_kind}"),
    e("simulate", "[loop_{k}/]simulation/events_by_run", "(run) u64", "1", "events counted; k = 0..{n} consecutive failed periods before the event (the last pools longer runs)"),
    e("simulate", "[loop_{k}/]simulation/failure_run_rate", "scalar", "1", "simulated decay rate of failure runs: 1 - pooled delivery of events after at least k0 failed periods"),
    e("simulate", "[loop_{k}/]simulation/failure_run_rate_interval", "(bound)", "1", "95 % interval (1.96 standard errors)"),
    e("simulate", "[loop_{k}/]simulation/failure_run_rate_from_run", "(one) u64", "1", "k0: the shortest run length pooled"),
    e("simulate", "[loop_{k}/]simulation/failure_run_tail_index", "scalar", "1", "ln(1/lambda) / ln rho(A): the tail index the simulated failure runs imply"),
    e("simulate", "[loop_{k}/]simulation/failure_run_tail_index_interval", "(bound)", "1", "from the 95 % interval of lambda"),
    e("simulate", "simulation/traces", "(trace, period)", "state", "first state component of the first loops, replication 0, every period (warm-up included)"),
    e("simulate", "simulation/node_periods", "(one) u64", "1", "node-periods simulated"),
    e("simulate", "simulation/seconds", "scalar", "s", "wall time of the simulation (not the design)"),
    e("simulate", "[loop_{k}/]simulation/{moment}_settled", "(one) u8", "1", "1 when the moment settled (no drift between halves, no dominant unit, tail index not below 2)"),
    e("simulate", "[loop_{k}/]simulation/settling/{moment}_running_mean", "(share)", "state^2", "pooled mean over the first 1/8, 1/4, 1/2 and all of the counted periods (doubling run lengths)"),
    e("simulate", "[loop_{k}/]simulation/settling/{moment}_half_ratio", "scalar", "1", "mean over the second half / first half of the counted periods"),
    e("simulate", "[loop_{k}/]simulation/settling/{moment}_half_ratio_se", "scalar", "1", "its standard error"),
    e("simulate", "[loop_{k}/]simulation/settling/{moment}_largest_share", "scalar", "1", "share of the largest unit (replication or batch) in the sum"),
    e("simulate", "[loop_{k}/]simulation/settling/{moment}_reason", "attribute", "", ""),
    e("stability", "[loop_{k}/][norm/]stability/variance_predicted_sum_partial", "scalar", "state^2", "sum_d pi(I,d) tr Cov phi_d, terms d = 0..D{saturated}"),
    e("stability", "[loop_{k}/][norm/]stability/variance_bound_sum_partial", "scalar", "state^2", "sum_d pi(I,d) tr P_hat_d, terms d = 0..D{saturated}"),
    e("stability", "[loop_{k}/][norm/]stability/variance_predicted_sum_interval", "(bound)", "state^2", "sum_d pi(I,d) tr Cov phi_d, all d >= 0: [lower, upper] bound including the tail beyond D"),
    e("stability", "[loop_{k}/][norm/]stability/variance_bound_sum_interval", "(bound)", "state^2", "sum_d pi(I,d) tr P_hat_d, all d >= 0: [lower, upper] bound including the tail beyond D"),
    e("stability", "[loop_{k}/][norm/]stability/variance_predicted_sum_diverges", "(one) u8", "1", "sum_d pi(I,d) tr Cov phi_d: the tail beyond D diverges (no finite value)"),
    e("stability", "[loop_{k}/][norm/]stability/variance_bound_sum_diverges", "(one) u8", "1", "sum_d pi(I,d) tr P_hat_d: the tail beyond D diverges (no finite value)"),
    e("stability", "[loop_{k}/][norm/]stability/ratios", "(d_ratio)", "1", "pi(I,d+1)/pi(I,d) = 1 - p_gamma,d+1 s; d = 0..D-1"),
    e("stability", "[loop_{k}/][norm/]stability/ratio_limit_estimate", "scalar", "1", "estimate of lim of the ratios, 1 - p_inf s (see ratio_limit_source)"),
    e("stability", "[loop_{k}/][norm/]stability/ratio_limit_error_estimate", "scalar", "1", "uncertainty of ratio_limit_estimate (s times that of p_inf); counts against Theorem 1"),
    e("stability", "[loop_{k}/][norm/]stability/ratio_limit_source", "attribute", "", ""),
    e("stability", "[loop_{k}/][norm/]stability/theorem1_bound", "scalar", "1", "Theorem 1 bound 1/(1 + rho(A)^2)"),
    e("stability", "[loop_{k}/][norm/]stability/theorem1_holds", "(one) u8", "1", "ratio limit estimate < 1/(1+rho^2)"),
    e("stability", "[loop_{k}/][norm/]stability/theorem1_holds_for_all_d", "(one) u8", "1", "every computed ratio < 1/(1+rho^2)"),
    e("stability", "[loop_{k}/][norm/]stability/theorem2_lhs", "scalar", "1", "Theorem 2 (constant policy): (1 - p_gamma s) rho^2"),
    e("stability", "[loop_{k}/][norm/]stability/theorem2_holds", "(one) u8", "1", "(1 - p_gamma s) rho^2 < 1"),
    e("stability", "[loop_{k}/][norm/]stability/reliability", "scalar", "1", "pi(I,0)"),
    e("stability", "[loop_{k}/][norm/]stability/reliability_bound", "scalar", "1", "Remark: rho^2/(1+rho^2)"),
    e("stability", "[loop_{k}/][norm/]stability/network_steady_state", "(one) u8", "1", "busy probability < 1 (Definition 2)"),
    e("stability", "[loop_{k}/][norm/]stability/verdict", "attribute", "", ""),
    e("stability", "[loop_{k}/][norm/]stability/model_verdict", "attribute", "", ""),
    e("stability", "[loop_{k}/][norm/]stability/reason", "attribute", "", ""),
    e("stability", "[loop_{k}/][norm/]stability/worst_contention_delivery", "(one)", "1", "s_worst: delivery probability of a pending loop in a period in which every other loop contends from the first attempt (a lower bound on every period's delivery in the real network)"),
    e("stability", "[loop_{k}/][norm/]stability/worst_contention_delivery_bianchi", "(one)", "1", "Bianchi's analogue of s_worst (every other tau = 1 in the decoupled model); not used by the certificate"),
    e("stability", "[loop_{k}/][norm/]stability/worst_contention_ratio", "(one)", "1", "r = (1 - s_worst) rho(A)^2; r < 1 with bounded thresholds certifies mean-square stability in the real network"),
    e("stability", "[loop_{k}/][norm/]stability/certified_variance_bound", "(one)", "1", "B: bound on the expected variance E||e||^2 (long-run mean) in the real network where the certificate holds, B = s_worst lambda_max(A'PA) Delta_e^2 m + tr(P Sigma_w) with P = (1 - s_worst) A'PA + I, Delta_e = Delta_max / sqrt(lambda_min(W)), m = P(|N(0, lambda_max(Sigma_w))| <= Delta_e) (docs/certificate.md); includes its rounding error"),
    e("stability", "[loop_{k}/][norm/]stability/certified_variance_bound_error_estimate", "(one)", "1", "rounding error estimate of certified_variance_bound (the solved P's residual and the sums' rounding; already added to it)"),
    e("stability", "[loop_{k}/][norm/]stability/certified", "(one) u8", "1", "1 when the real-network certificate holds (see the certificate attribute)"),
    e("stability", "[loop_{k}/][norm/]stability/certificate", "attribute", "", ""),
    e("stability", "[loop_{k}/][norm/]stability/worst_contention_source", "attribute", "", ""),
    e("stability", "[loop_{k}/][norm/]stability/certificate_not_covered", "attribute", "", ""),
    e("stability", "[loop_{k}/][norm/]stability/floor_delivery", "(one)", "1", "s_floor: delivery probability of a pending loop when every other loop contends independently with probability q_min = inf_d P(||w|| > Delta_d) (an upper bound on every period's delivery)"),
    e("stability", "[loop_{k}/][norm/]stability/floor_ratio", "(one)", "1", "(1 - s_floor) rho(A)^2; >= 1 proves the variance grows without bound in the real network"),
    e("stability", "[loop_{k}/][norm/]stability/floor_event_probability", "(one)", "1", "q_min = inf_d P(||w|| > Delta_d)"),
    e("stability", "[loop_{k}/][norm/]stability/failure_run_rate", "(one)", "1", "lambda*: decay rate of long runs of consecutive failed periods of a pending loop (1 - lim s_k)"),
    e("stability", "[loop_{k}/][norm/]stability/tail_index", "(one)", "1", "kappa = ln(1/lambda*) / ln rho(A): tail index of the error (second moments finite for kappa > 2; inf for rho <= 1)"),
    e("stability", "[loop_{k}/][norm/]stability/verdict_level", "attribute", "", ""),
    e("stability", "[loop_{k}/][norm/]stability/failure_run_rate_source", "attribute", "", ""),
    e("coupled", "[loop_{k}/]coupled/delivery_by_run", "(run)", "1", "s_k: delivery of an event after k consecutive failed periods; k = 0..K (k = 0 pools the fresh classes, K the longer runs)"),
    e("coupled", "[loop_{k}/]coupled/delivery_fresh", "(d_fresh)", "1", "delivery of an event with no failed attempt before it, by the delay before its check; d = 0..F-1 (the last pools longer delays)"),
    e("coupled", "[loop_{k}/]coupled/delivery_run", "(run_failed)", "1", "delivery of an event after k consecutive failed periods, by k; k = 1..K (the last pools longer runs)"),
    e("coupled", "[loop_{k}/]coupled/failure_run_rate", "scalar", "1", "lambda*: decay rate of long failure runs (1 - lim s_k)"),
    e("coupled", "[loop_{k}/]coupled/p_event", "(d_event)", "1", "p_gamma,d; d = 1..D"),
    e("coupled", "[loop_{k}/]coupled/p_event_model_error", "(d_event)", "1", "model error estimate of p_gamma,d: twice its change under the next lower closure, plus 0.005; d = 1..D"),
    e("coupled", "[loop_{k}/]coupled/delta_model_error", "(d_event)", "state", "model error estimate of Delta_d: twice its change under the next lower closure, plus 1 % of it; d = 1..D"),
    e("coupled", "[loop_{k}/]coupled/reliability", "scalar", "1", "pi(I,0)"),
    e("coupled", "[loop_{k}/]coupled/reliability_model_error", "scalar", "1", "model error estimate of pi(I,0): twice its change under the next lower closure, plus 1 % of it"),
    e("coupled", "[loop_{k}/]coupled/expected_variance", "scalar", "state^2", "sum_d pi(I,d) Var phi_d"),
    e("coupled", "[loop_{k}/]coupled/expected_variance_model_error", "scalar", "state^2", "model error estimate of the expected variance: twice its change under the next lower closure, plus 1 % of it"),
    e("coupled", "[loop_{k}/]coupled/role", "attribute", "", ""),
    e("coupled", "[loop_{k}/]coupled/missing", "attribute", "", ""),
    e("thresholds", "[loop_{k}/]thresholds/delta", "(d_event)", "state", "thresholds Delta_d; d = 1..D"),
    e("thresholds", "[loop_{k}/]thresholds/delta_error_estimate", "(d_event)", "state", "|Delta_d - Delta_d of a refined run|; d = 1..D"),
    e("thresholds", "[loop_{k}/]thresholds/p_event", "(d_event)", "1", "achieved p_gamma,d = P(|x| > Delta_d), x ~ phi_{d-1}; d = 1..D"),
    e("thresholds", "[loop_{k}/]thresholds/p_event_target", "(d_event)", "1", "policy targets p_gamma,d; d = 1..D"),
    e("thresholds", "[loop_{k}/]evolution/p_event", "(d_event)", "1", "p_gamma,d; d = 1..D"),
    e("thresholds", "[loop_{k}/]evolution/variance_predicted", "(d)", "state^2", "tr Cov phi_d; d = 0..D"),
    e("thresholds", "[loop_{k}/]markov/pi_idle", "(d)", "1", "pi(I,d), normalised over all d >= 0 with a geometric tail beyond D; d = 0..D"),
    e("thresholds", "[loop_{k}/]markov/tail_mass", "scalar", "1", "sum of pi(I,d) over d > D"),
    e("thresholds", "[loop_{k}/]thresholds/rate", "scalar", "1/period", "achieved long-run rate of policy.rate_of (events: sum_d pi(I,d) p_gamma,d+1 = pi(I,0)/s; deliveries: pi(I,0))"),
    e("thresholds", "[loop_{k}/]thresholds/rate_error_estimate", "scalar", "1/period", "error estimate of thresholds/rate: |base - refined run| + horizon error + |rate - target| + rounding floor"),
    e("thresholds", "[loop_{k}/]thresholds/rate_target", "scalar", "1/period", "policy.rate = alpha"),
    e("thresholds", "[loop_{k}/]thresholds/event_rate", "scalar", "1/period", "achieved event (transmission attempt) rate tau = pi(I,0)/s"),
    e("thresholds", "[loop_{k}/]thresholds/delivery_rate", "scalar", "1/period", "achieved delivery rate pi(I,0) = s tau"),
    e("thresholds", "[loop_{k}/]thresholds/rate_slope", "scalar", "1/(period state)", "d tau / d Delta at the threshold (a secant of the root-find; it turns rate errors into Delta errors)"),
    e("thresholds", "[loop_{k}/]thresholds/rate_of", "attribute", "", ""),
    e("vector", "system/A", "(i, j)", "1", "plant matrix A (rows)"),
    e("vector", "system/noise_cov", "(i, j)", "state^2", "noise covariance Σw"),
    e("vector", "system/trigger_weight", "(i, j)", "1/state^2·state^2", "trigger weight W: event when xᵀWx > Δ²"),
    e("vector", "system/spectral_radius", "scalar", "1", "ρ(A)"),
    e("vector", "evolution/method", "attribute", "", ""),
    e("vector", "evolution/thresholds", "(d_event)", "state", "Δ_d, d = 1..D"),
    e("vector", "thresholds/delta", "(d_event)", "state", "Δ_d for the targets, d = 1..D"),
    e("vector", "thresholds/p_event_target", "(d_event)", "1", "target p_γ,d of the policy, d = 1..D"),
    e("vector", "thresholds/p_event", "(d_event)", "1", "achieved p_γ,d, d = 1..D"),
    e("vector", "thresholds/delta_error_estimate", "(d_event)", "state", "|Δ_d(rule) − Δ_d(refined rule)| + rounding"),
    e("vector", "thresholds/delta_se", "(d_event)", "state", "standard error of Δ_d (replications' particle quantiles)"),
    e("vector", "evolution/delivery", "scalar", "1", "delivery probability s (given, or the joint fixed point's)"),
    e("vector", "evolution/p_event", "(d_event)", "1", "p_γ,d = P_{φ_{d−1}}(xᵀWx > Δ_d²), d = 1..D (refined rule)"),
    e("vector", "evolution/p_event_error_estimate", "(d_event)", "1", "|p_γ,d(rule) − p_γ,d(refined rule)| + rounding"),
    e("vector", "evolution/variance_predicted", "(d)", "state^2", "tr Cov φ_d, d = 0..D"),
    e("vector", "evolution/variance_predicted_error_estimate", "(d)", "state^2", "error estimate of tr Cov φ_d (refined rule)"),
    e("vector", "evolution/covariance", "(d, i, j)", "state^2", "Cov φ_d, d = 0..D"),
    e("vector", "evolution/mean", "(d, i)", "state", "E φ_d, d = 0..D"),
    e("vector", "evolution/nodes_per_ball", "(rule) u64", "1", "quadrature nodes per ball: reported (refined) rule, base rule"),
    e("vector", "evolution/grid_points", "(run_kind) u64", "1", "lattice points at D: reported (refined) run, base run"),
    e("vector", "evolution/grid_shape", "(i) u64", "1", "the refined run's lattice cells per axis at D"),
    e("vector", "evolution/grid_refits", "(one) u64", "1", "frames refitted along the way (refined run)"),
    e("vector", "evolution/mass_outside_grid_estimate", "(d)", "1", "largest mass in the lattice box's two-cell edge layer up to d (both runs): what the periodic lattice may have wrapped; included in the error estimates; d = 0..D"),
    e("vector", "evolution/p_event", "(d_event)", "1", "p_γ,d, d = 1..D (particles: mean over replications)"),
    e("vector", "evolution/p_event_se", "(d_event)", "1", "standard error of p_γ,d (replications)"),
    e("vector", "evolution/variance_predicted", "(d)", "state^2", "tr Cov φ_d, d = 0..D (particles)"),
    e("vector", "evolution/variance_predicted_se", "(d)", "state^2", "standard error of tr Cov φ_d"),
    e("vector", "evolution/particle_steps", "(one) u64", "1", "particle-steps done (all replications)"),
    e("vector", "evolution/particles", "(setting) u64", "1", "particles per replication, replications, seed"),
    e("vector", "evolution/variance_bound", "(d)", "state^2", "tr P̂_d, P̂_d = ρ(A)² P̂_{d−1} + Σw (Lemma 4; may fail for non-normal A)"),
    e("vector", "evolution/variance_bound_norm", "(d)", "state^2", "m_d = ‖A‖₂² m_{d−1} + tr Σw: a bound on E‖x‖² ≥ tr Cov φ_d for any A (W = I; for W ≠ I not proved)"),
    e("vector", "system/norm2", "scalar", "1", "‖A‖₂ (largest singular value)"),
    e("vector", "norm/stability/note", "attribute", "", ""),
    e("vector", "markov/pi_idle", "(d)", "1", "π(I,d), d = 0..D"),
    e("vector", "markov/tail_mass", "scalar", "1", "Σ_{d>D} π(I,d) (geometric continuation)"),
    e("vector", "density/d_{d}/x{i}", "(x{i})", "state", "grid along state axis {i}"),
    e("vector", "density/d_{d}/{plane}", "(x{a}, x{b})", "1/state^2", "φ_{d} on x1 × x2 (row-major, x1 first)"),
    e("vector", "density/d_{d}/{plane}", "(x{a}, x{b})", "1/state^2", "2-D marginal of φ_{d} on x{a} × x{b}"),
    e("vector", "majorization/delays", "(delays) u64", "1", "the delay d of each row"),
    e("vector", "majorization/radius", "(delays, grid_point)", "state", "radius grid per kept d (rows)"),
    e("vector", "majorization/cdf_ball", "(delays, grid_point)", "1", "P_{φ_d}(‖x‖ ≤ r), the mass in the Euclidean ball (not rearranged); rows as delays"),
    e("vector", "majorization/cdf_bound", "(delays, grid_point)", "1", "P(‖x‖ ≤ r), x ~ N(0, P̂_d); rows as delays"),
    e("vector", "majorization/cdf", "(delays, grid_point)", "1", "F_d(r): mass of the symmetric decreasing rearrangement of φ_d within ‖x‖ ≤ r (level set of area πr², 241² grid); rows as delays"),
    e("vector", "majorization/cdf_error_estimate", "(delays, grid_point)", "1", "|F_d(r) on 241² − on 121²| (grid-limited, first order)"),
    e("rate", "rate/alpha", "(alpha)", "1/period", "the rates alpha of the table (rates.values), per row"),
    e("rate", "rate/rate_of", "attribute", "", ""),
    e("rate", "rate/distortion", "attribute", "", ""),
    e("rate", "rate/delta", "(alpha)", "state", "k(alpha): the constant threshold whose long-run rate is alpha"),
    e("rate", "rate/delta_error_estimate", "(alpha)", "state", "error estimate of k(alpha) (the rate's error through d tau / d Delta)"),
    e("rate", "rate/event_rate", "(alpha)", "1/period", "N: events (transmission attempts) per period at k(alpha)"),
    e("rate", "rate/event_rate_error_estimate", "(alpha)", "1/period", "error estimate of event_rate: |base - refined run| + horizon error"),
    e("rate", "rate/delivery_rate", "(alpha)", "1/period", "delivered updates per period pi(I,0) = s N at k(alpha)"),
    e("rate", "rate/distortion_before_update", "(alpha)", "state^2", "sum_d pi(I,d) Var phi_d at k(alpha): the squared error before the update"),
    e("rate", "rate/distortion_before_update_error_estimate", "(alpha)", "state^2", "error estimate of distortion_before_update"),
    e("rate", "rate/distortion_after_update", "(alpha)", "state^2", "the time-average squared error after the update at k(alpha) (0 in a period whose update is delivered)"),
    e("rate", "rate/distortion_after_update_error_estimate", "(alpha)", "state^2", "error estimate of distortion_after_update"),
    e("rate", "rate/delivery", "(alpha)", "1", "delivery probability s per row (given, or the CSMA network's at that rate)"),
    e("rate", "rate/delays", "(alpha) u64", "1", "horizon D chosen by delays = \"auto\" per row"),
    e("rate", "rate/lagrangian/communication_cost", "(communication_cost)", "1", "lambda of each Lagrangian point (rates.communication_cost)"),
    e("rate", "rate/lagrangian/delta", "(communication_cost)", "state", "the threshold minimising distortion + lambda rate, per lambda"),
    e("rate", "rate/lagrangian/delta_error_estimate", "(communication_cost)", "state", "error estimate of lagrangian/delta"),
    e("rate", "rate/lagrangian/rate", "(communication_cost)", "1/period", "the rate (rates.rate_of) at the Lagrangian point"),
    e("rate", "rate/lagrangian/distortion", "(communication_cost)", "state^2", "the distortion (rates.distortion) at the Lagrangian point"),
    e("rate", "rate/lagrangian/objective", "(communication_cost)", "state^2", "distortion + lambda rate at the Lagrangian point"),
    e("rate", "rate/lagrangian/objective_second_derivative", "(communication_cost)", "1/state^2", "second derivative of the objective in the threshold at the Lagrangian point"),
    e("rate", "rate/lagrangian/at_table_edge", "(communication_cost) u8", "1", "1 where the Lagrangian point is held by an end of the table's threshold range (the optimum may lie beyond the listed rates; widen them), 0 for an interior minimum"),
];

/// The end of the `{…}` placeholder that opens `t` (nested braces
/// counted), or `None` when `t` does not open one.
fn placeholder_end(t: &[u8]) -> Option<usize> {
    if t.first() != Some(&b'{') {
        return None;
    }
    let mut depth = 0usize;
    for (i, &c) in t.iter().enumerate() {
        match c {
            b'{' => depth += 1,
            b'}' => {
                depth -= 1;
                if depth == 0 {
                    return Some(i + 1);
                }
            }
            _ => {}
        }
    }
    None
}

/// Whether `s` matches the template `t`: `{…}` stands for any text (in a
/// path: non-empty), `[…]` (paths only) for an optional part.
fn matches(t: &[u8], s: &[u8], path: bool) -> bool {
    if t.is_empty() {
        return s.is_empty();
    }
    if let Some(end) = placeholder_end(t) {
        let first = usize::from(path);
        return (first..=s.len()).any(|i| matches(&t[end..], &s[i..], path));
    }
    if path && t[0] == b'[' {
        if let Some(close) = t.iter().position(|&c| c == b']') {
            let (inner, rest) = (&t[1..close], &t[close + 1..]);
            let with: Vec<u8> = inner.iter().chain(rest).copied().collect();
            return matches(rest, s, path) || matches(&with, s, path);
        }
    }
    !s.is_empty() && t[0] == s[0] && matches(&t[1..], &s[1..], path)
}

/// Whether the written path `path` (leading `/` ignored) matches the
/// entry's path template.
pub(crate) fn path_matches(entry: &Entry, path: &str) -> bool {
    matches(entry.path.as_bytes(), path.trim_start_matches('/').as_bytes(), true)
}

/// The entry of a dataset written at `path` with these attributes.
pub fn find(path: &str, units: &str, description: &str) -> Option<&'static Entry> {
    find_in(ENTRIES, path, units, description)
}

/// As [`find`], among `entries` (the table and a command's own datasets).
pub fn find_in<'e>(entries: &'e [Entry], path: &str, units: &str, description: &str) -> Option<&'e Entry> {
    entries.iter().find(|e| {
        e.kind() == Kind::Dataset
            && e.units == units
            && path_matches(e, path)
            && matches(e.description.as_bytes(), description.as_bytes(), false)
    })
}

/// The entry of a group attribute written at `path` (`group/name`) among
/// `entries`.
pub fn find_attribute_in<'e>(entries: &'e [Entry], path: &str) -> Option<&'e Entry> {
    entries.iter().find(|e| e.kind() == Kind::Attribute && path_matches(e, path))
}

/// What a non-finite value (NaN, ±inf) means in the datasets that may hold
/// one: path template and meaning. A writer of a float dataset with a
/// non-finite value attaches the meaning as the dataset's `non_finite`
/// attribute (`non_finite_meaning`); a non-finite value in a dataset
/// with no entry here is stored without one, and the tests that scan every
/// output for unflagged non-finite values fail on it (tests/fuzz.rs,
/// tests/cli.rs).
pub const NON_FINITE: &[(&str, &str)] = &[
    ("region/reliability", "NaN: the coupled model could not be computed at this point (region/failed)"),
    ("region/loss", "NaN: the coupled model could not be computed at this point (region/failed)"),
    ("region/busy", "NaN: the coupled model could not be computed at this point (region/failed)"),
    ("region/delivery", "NaN: the coupled model could not be computed at this point (region/failed)"),
    ("region/failure_run_rate", "NaN: the coupled model could not be computed at this point (region/failed)"),
    ("region/failure_run_rate_model_error", "NaN: the coupled model could not be computed at this point (region/failed)"),
    ("region/reliability_model_error", "NaN: the coupled model could not be computed at this point (region/failed)"),
    ("region/tail_index", "inf: lambda* = 0 or rho <= 1 (no failure run grows the error); NaN: the point could not be computed (region/failed)"),
    ("region/compare/failure_run_rate", "NaN: the coupled model could not be computed at this point (region/compare/failed)"),
    ("design/landscape/objective", "NaN: an infeasible point (no steady state, or unstable by Theorem 2)"),
    ("[loop_{k}/]evolution/resolved_radius", "inf: the far-threshold regime at that delay holds the density exactly (no grid), every radius is resolved"),
    ("[loop_{k}/]markov/horizon_error_estimate", "inf: pi(I,0) has not settled at this horizon (too few delays to bracket the tail)"),
    ("[loop_{k}/]markov/expected_variance_horizon_error_estimate", "inf: the expected variance's tail beyond D is not bracketed at this horizon"),
    ("[loop_{k}/]markov/expected_variance", "NaN or inf: the expected variance diverges or its tail is not decided (see variance_tail)"),
    ("[loop_{k}/]markov/p_event_limit_error_estimate", "inf: too few delays to estimate the limit of p_gamma,d"),
    ("[loop_{k}/]markov/distortion_after_update", "NaN or inf: the expected variance it is made of diverges or is not decided"),
    ("[loop_{k}/]markov/distortion_after_update_error_estimate", "inf: no error bound (the expected variance's horizon error is not bounded)"),
    ("[loop_{k}/][norm/]stability/ratio_limit_error_estimate", "inf: too few delays to estimate the limit ratio (it counts against Theorem 1)"),
    ("[loop_{k}/][norm/]stability/tail_index", "inf: failure runs cannot grow the error (rho(A) <= 1 or lambda* = 0); NaN: lambda* was not computed"),
    ("[loop_{k}/][norm/]stability/failure_run_rate", "NaN: lambda* was not computed (see the attribute failure_run_rate_source)"),
    ("[loop_{k}/]thresholds/p_event_target", "NaN for kind = \"rate\": one threshold for a long-run rate, no target per delay"),
    ("thresholds/p_event_target", "NaN for kind = \"rate\": one threshold for a long-run rate, no target per delay"),
    ("[loop_{k}/]simulation/delivery_by_run", "NaN: no event was counted after that many failed periods"),
    ("[loop_{k}/]simulation/delivery_by_run_se", "NaN: too few events counted after that many failed periods for a standard error"),
    ("[loop_{k}/]simulation/p_event", "NaN: no period was counted at that delay"),
    ("[loop_{k}/]simulation/p_event_se", "NaN: too few periods counted at that delay for a standard error"),
    ("[loop_{k}/]simulation/failure_run_rate", "NaN: too few events after long failure runs to estimate the rate"),
    ("[loop_{k}/]simulation/failure_run_tail_index", "NaN: the failure-run rate was not estimated; inf: rho(A) <= 1"),
    ("[loop_{k}/]simulation/failure_run_tail_index_interval", "NaN: the failure-run rate was not estimated; inf: rho(A) <= 1 or an end of lambda's interval at 0"),
    ("[loop_{k}/]coupled/failure_run_rate", "NaN: lambda* was not computed"),
];

/// The meaning of a non-finite value in the dataset at `path` ([`NON_FINITE`]).
pub(crate) fn non_finite_meaning(path: &str) -> Option<&'static str> {
    let p = path.trim_start_matches('/').as_bytes();
    NON_FINITE.iter().find(|(t, _)| matches(t.as_bytes(), p, true)).map(|(_, m)| *m)
}

/// Section titles of the rendered table, in order.
const SECTIONS: &[(&str, &str)] = &[
    ("evolve", "`evolve` (scalar plants; also in `majorize`)"),
    ("horizon", "horizon and series (`evolve`, `thresholds`, `majorize`)"),
    ("stability", "stability verdicts (`evolve`, `thresholds`, `majorize`, order n)"),
    ("coupled", "The coupled network model beside a job (`[loop_k/]coupled/`)"),
    ("network", "network (`evolve`, `thresholds`, `majorize`)"),
    ("thresholds", "`thresholds`"),
    ("majorize", "`majorize`"),
    ("vector", "order-n plants (`evolve`, `thresholds`, `majorize` with a matrix `A`)"),
    ("region", "`region`"),
    ("simulate", "`simulate`"),
    ("design", "`design`"),
    ("rate", "`rate`"),
];

fn cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// The guide's HDF5 table (`docs/guide/src/hdf5.md`): one row per entry,
/// by section.
pub fn markdown() -> String {
    markdown_with(&[])
}

/// As [`markdown`], followed by `extra` sections (title, entries): the
/// datasets of commands registered beyond the built-in ones.
pub(crate) fn markdown_with(extra: &[(String, &[Entry])]) -> String {
    let mut out = String::new();
    for (section, title) in SECTIONS {
        let rows: Vec<&Entry> = ENTRIES.iter().filter(|e| e.section == *section).collect();
        out.push_str(&section_table(title, &rows));
    }
    for (title, entries) in extra {
        out.push_str(&section_table(title, &entries.iter().collect::<Vec<_>>()));
    }
    out.push_str(
        "\n**Dimensions** (each file carries them as HDF5 dimension scales, which netCDF readers such as \
         xarray show as named dimensions; an index dimension is a uint64 coordinate `first, first + 1, …` \
         in the dataset's group, a coordinate dimension is the 1-D dataset of that name)\n\n\
         | dimension | coordinate | meaning |\n|---|---|---|\n",
    );
    for d in DIMS {
        let (coord, meaning) = match d.first {
            Some(f) => (format!("index from {f}"), cell(d.description)),
            None => ("the dataset of this name".to_string(), String::new()),
        };
        out.push_str(&format!("| `{}` | {coord} | {meaning} |\n", d.name));
    }
    out.push_str(
        "\n**Non-finite values** (a dataset that holds one carries the meaning as its `non_finite` \
         attribute; no other dataset holds one)\n\n| path | meaning |\n|---|---|\n",
    );
    for (path, meaning) in NON_FINITE {
        out.push_str(&format!("| `{path}` | {} |\n", cell(meaning)));
    }
    out
}

fn section_table(title: &str, rows: &[&Entry]) -> String {
    let mut out = format!("\n**{title}**\n\n| path | shape | units | description |\n|---|---|---|---|\n");
    for e in rows {
        let description = if e.kind() == Kind::Attribute { "text attribute" } else { e.description };
        out.push_str(&format!(
            "| `{}` | {} | {} | {} |\n",
            e.path,
            e.shape,
            if e.units.is_empty() { String::new() } else { format!("`{}`", cell(e.units)) },
            cell(description)
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn templates_match_what_they_stand_for_and_nothing_else() {
        assert!(matches(b"[loop_{k}/]evolution/p_event", b"evolution/p_event", true));
        assert!(matches(b"[loop_{k}/]evolution/p_event", b"loop_2/evolution/p_event", true));
        assert!(!matches(b"[loop_{k}/]evolution/p_event", b"loop_2/evolution/p_event_se", true));
        assert!(!matches(b"density/d_{d}/x", b"density/d_/x", true));
        assert!(matches(b"grid of phi_{d} (spacing {h})", b"grid of phi_3 (spacing 1e-1)", false));
        assert!(!matches(b"grid of phi_{d} (spacing {h})", b"grid of phi_3 spacing", false));
        assert!(matches(b"{what}{caveat}", b"", false));
    }

    #[test]
    fn every_dimension_is_declared_once_and_used() {
        for e in ENTRIES {
            for d in e.dims() {
                assert!(dimension(d).is_some(), "{}: the dimension `{d}` is not in DIMS", e.path);
            }
        }
        for (i, d) in DIMS.iter().enumerate() {
            assert!(DIMS[i + 1..].iter().all(|o| o.name != d.name), "{} twice", d.name);
            assert!(ENTRIES.iter().any(|e| e.dims().contains(&d.name)), "{} unused", d.name);
        }
    }

    #[test]
    fn every_section_is_rendered_and_paths_are_unique_per_description() {
        for e in ENTRIES {
            assert!(SECTIONS.iter().any(|(s, _)| *s == e.section), "{e:?}");
        }
        for (i, a) in ENTRIES.iter().enumerate() {
            for b in &ENTRIES[i + 1..] {
                assert!(!(a.path == b.path && a.units == b.units && a.description == b.description), "{a:?}");
            }
        }
    }
}
