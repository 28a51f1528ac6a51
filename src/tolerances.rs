//! Every numerical tolerance and default accuracy setting of etde, in one
//! place.

/// Default Gauss–Legendre nodes per panel on the cut interval `[−Δ, Δ]`.
pub const PANEL_NODES: usize = 16;

/// Default phase (radians) that the fastest integrand oscillation may turn
/// through on one panel. Sixteen nodes integrate `e^{iθ}` over `4π` of phase
/// to about machine precision (tests/refinement.rs: twelve nodes over `12π`
/// already reach 3e-16 on the majorization example).
pub const PANEL_PHASE: f64 = 4.0 * std::f64::consts::PI;

/// Default half-width of each grid in standard deviations of the majorizing
/// Gaussian `N(0, P̂_d)`: in 1-D the mass of `φ_d` beyond `c·√P̂_d` is at
/// most `erfc(c/√2)` (Lemma 3), `2.3e-19` for `c = 9`.
pub const DOMAIN_SIGMAS: f64 = 9.0;

/// Default spectral cut: modes where the noise characteristic function
/// `exp(−Σw ν²/2)` is below this are dropped.
pub const BAND_EPS: f64 = 1e-18;

/// Default oversampling of grid points over the retained modes (≥ 1). The
/// evolution is exact at 1; more points only make the stored densities
/// nicer to plot.
pub const OVERSAMPLE: f64 = 2.0;

/// Default smallest grid.
pub const MIN_POINTS: usize = 64;

/// Default largest grid; a step that would need more stops with an error.
pub const MAX_POINTS: usize = 1 << 22;

/// Accuracy the default settings are designed for (and tested at) on
/// `p_event` and on the relative variance.
pub const TARGET_ACCURACY: f64 = 1e-10;

/// The coupled network model refuses a network whose loops' class-resolved
/// evolutions would take more than this many multiply-adds of cut
/// transforms each (about two seconds; far thresholds on unstable plants
/// need grids that long horizons make costly). Its verdict then says why.
pub const COUPLED_MAX_WORK: f64 = 2e9;

/// The coupled network model's error estimate of a figure: this times
/// the figure's change under the next lower closure (the other loops
/// independent given the loop's state), plus a floor for what no closure
/// change shows (the loops' states pooled into the network's view:
/// [`COUPLED_MODEL_ERROR_FLOOR`] of the value, [`COUPLED_P_EVENT_FLOOR`]
/// absolute for an event probability). Calibrated on the validation set
/// (`data/validation/coupled_networks.toml`, `docs/validation.md`): the change alone
/// covered the distance to the simulated network on all but one settled
/// network (0.50 % against 0.56 %), and vanishes for two loops, where the
/// closure is exact but the pooling is not; the floors cover the largest
/// distances seen (0.56 % in a variance, 0.52 % in a reliability, 0.0046 in
/// an event probability at 13 standard errors).
pub const COUPLED_MODEL_ERROR_FACTOR: f64 = 2.0;

/// See [`COUPLED_MODEL_ERROR_FACTOR`].
pub const COUPLED_MODEL_ERROR_FLOOR: f64 = 1e-2;

/// See [`COUPLED_MODEL_ERROR_FACTOR`].
pub const COUPLED_P_EVENT_FLOOR: f64 = 5e-3;

/// [`crate::engine::scalar::EvolutionParams::coarse`]: nodes per panel,
/// panel phase, spectral cut and horizon tolerance of inner iterations
/// (the coupled network model's fixed point) whose accuracy need not
/// exceed about 1e-8.
pub const COARSE_PANEL_NODES: usize = 10;
/// See [`COARSE_PANEL_NODES`].
pub const COARSE_PANEL_PHASE: f64 = 6.0 * std::f64::consts::PI;
/// See [`COARSE_PANEL_NODES`].
pub const COARSE_BAND_EPS: f64 = 1e-12;
/// See [`COARSE_PANEL_NODES`].
pub const COARSE_HORIZON_TOL: f64 = 1e-9;

/// Default points of the resolved window for long horizons with `|A| > 1`
/// (`evolution/window.rs`): grids stop growing there.
pub const WINDOW_POINTS: usize = 8192;

/// Default `numerics.horizon_tol`: `delays = "auto"` stops when the
/// horizon's estimated effect on `π(I,0)`, `s` and the expected variance
/// (relative) is below this.
pub const HORIZON_TOL: f64 = 1e-12;

/// Smallest `numerics.horizon_tol` accepted, and the floor of the horizon
/// tolerance a loop's evolution gets once `model/joint.rs` has scaled it
/// by the delivery probability `s` (a few ulps of 1).
pub const MIN_HORIZON_TOL: f64 = 1e-15;

/// `delays = "auto"`: event probabilities from the grid (accurate in
/// absolute terms only) above which the horizon rule takes their movement
/// as real.
pub const AUTO_P_RESOLVED: f64 = 1e-13;

/// `kind = "rate"`: Brent's tolerance on the threshold root-find (on the
/// event rate's miss and on the bracket's half-width, absolute; the rate
/// lies in (0, 1) and the threshold is of the order of the noise's σ).
pub const RATE_ROOT_TOL: f64 = 1e-15;

/// The largest relative miss of a rate table's row (`etde rate`) before
/// the row is refused as not solved (solved rows hit their target to
/// ~1e-12; a failed root-find misses by orders of magnitude).
pub const RATE_ROW_TOL: f64 = 1e-6;

/// `kind = "rate"`: most evaluations of Brent's method (it needs about a
/// dozen; bisection alone would need about 60).
pub const RATE_ROOT_EVALS: usize = 200;

/// `kind = "rate"`: smallest first step of the bracket searched near a
/// guess, relative to the guessed threshold (the step is otherwise twice
/// the Newton step).
pub const RATE_BRACKET_MIN_STEP: f64 = 1e-12;

/// Default longest horizon `delays = "auto"` tries.
pub const MAX_DELAYS: usize = 10_000;

/// Largest `delays` / `numerics.max_delays` accepted.
pub const MAX_DELAYS_LIMIT: usize = 100_000;

/// Most multiply-adds one step's cut transforms may need in one run (the
/// refined twin run needs about twice the base's), estimated before the
/// first step: beyond, `system.A` is refused (|A| in the hundreds with
/// D ≥ 2). On the 2-core development machine the whole `evolve` (both runs)
/// of A = 200, D = 2 took 6.3 s, A = 300 12–25 s, A = 1000 more than 100 s.
pub const MAX_CUT_WORK: f64 = 5e9;

/// Safety factor on geometric settling estimates of the horizon error
/// (`δ_D ρ/(1 − ρ)` underestimates when the ratio `ρ` still creeps up, as
/// it does while a second, slower mode takes over; ×2 covers the examples
/// in tests/horizon.rs against long horizons).
pub const HORIZON_SAFETY: f64 = 2.0;

/// Relative rounding floor of every computed estimate: an estimate is never
/// below this times the value (two runs that agree bit for bit still carry
/// their rounding error).
pub const ROUNDING_FLOOR: f64 = 4.0 * f64::EPSILON;

/// `etde design`: the cost of a point whose expected variance diverges
/// (above every feasible cost; the Nelder–Mead starts are the scan points
/// below it).
pub const DESIGN_DIVERGING_COST: f64 = 1e9;

/// `etde design`: the cost of a point that has no evaluation because the
/// design is infeasible there (`design::Point::Infeasible`: no network
/// steady state, or a loop failing Theorem 2's condition whose thresholds
/// cannot be synthesised), above a diverging one.
pub const DESIGN_INFEASIBLE_COST: f64 = 2e9;

/// `etde design`: `numerics.horizon_tol` during the search (at least).
pub const SEARCH_HORIZON_TOL: f64 = 1e-10;

/// `etde design`: `numerics.window_points` during the search (at most).
/// The search keeps no densities, so the windowed grids (|A| > 1) need
/// only the radius the leak bound asks for, not the configured width
/// (which keeps more of each stored density): at 64 every window is that
/// smallest one. Windowed grids of either width agree to about 1e-15
/// (docs: horizons); the chosen design is rerun at the job's own window.
pub const SEARCH_WINDOW_POINTS: usize = 64;

/// `etde design`: largest value a design variable `policy.p_event` may
/// take (its range is `[1e-6, 1 − 1e-9]`: a probability below 1).
pub const DESIGN_P_EVENT_MAX: f64 = 1.0 - 1e-9;

/// `etde design`: Nelder–Mead stops once the standard deviation of the
/// costs at the simplex's vertices is below this.
pub const DESIGN_SIMPLEX_SD_TOL: f64 = 1e-9;

/// `etde design` over one constant threshold with a distortion cap:
/// Brent's tolerance on the root of `D(Δ) = cap` (absolute; the residual
/// and the bracket's half-width).
pub const CAP_ROOT_TOL: f64 = 1e-14;

/// `etde design` over one constant threshold with a distortion cap: the
/// error estimate of the root of `D(Δ) = cap` is this times the width of
/// the scan interval it lies in (plus [`ROUNDING_FLOOR`] of the root).
pub const CAP_ROOT_ERROR: f64 = 1e-12;

/// `--calibrate`: floor of the model's variance in the Gaussian that gives
/// each threshold's first slope `∂p/∂Δ` (keeps the density finite).
pub const CALIBRATE_VARIANCE_FLOOR: f64 = 1e-12;

/// `--calibrate`: a threshold must move by more than this (relative to
/// itself) between two rounds for their secant to replace its slope.
pub const CALIBRATE_MIN_MOVE: f64 = 1e-9;

/// Default `numerics.max_memory`: half the machine's memory (from
/// `/proc/meminfo`), or 4 GiB where that cannot be read.
pub fn default_max_memory() -> u64 {
    static CACHE: std::sync::OnceLock<u64> = std::sync::OnceLock::new();
    *CACHE.get_or_init(|| {
        std::fs::read_to_string("/proc/meminfo")
            .ok()
            .and_then(|t| {
                t.lines().find(|l| l.starts_with("MemTotal:")).and_then(|l| {
                    l.split_whitespace().nth(1).and_then(|kb| kb.parse::<u64>().ok()).map(|kb| kb * 512)
                })
            })
            .unwrap_or(4 << 30)
    })
}

/// Order-n threshold synthesis: `p(Δ) = 1 − ∫_ball φ` carries an absolute
/// rounding error of a few dozen ulps of 1 (the rule's weights sum the
/// inside mass), so the root-find for `p(Δ) = p_γ` stops once
/// `|p(Δ) − p_γ|` is at this floor (for tiny targets it never reaches
/// `1e-16 · p_γ`; before, it ran all its iterations).
pub const ORDER_N_P_FLOOR: f64 = 64.0 * f64::EPSILON;

/// Order-n threshold synthesis: the relative part of the root-find's stop,
/// `|p(Δ) − p_γ| ≤ max(ORDER_N_P_FLOOR, ORDER_N_P_REL_TOL · p_γ)`.
pub const ORDER_N_P_REL_TOL: f64 = 1e-16;

/// Mass outside a density's resolved radius above which it has outgrown
/// the grid (an unstable loop's geometric spread), not missed a tail by a
/// few cells (the window holds all but ~1e-12): the threshold solver then
/// points to `delays = "auto"` instead of `numerics.window_points`.
pub const OUTGROWN_MASS: f64 = 1e-3;

/// Scalar threshold synthesis: tolerance on `|1 − q(Δ) − p|` of the
/// bracketed Newton root-find.
pub const THRESHOLD_ROOT_TOL: f64 = 1e-15;

/// Scalar threshold synthesis: the root-find also stops once a Newton
/// step moves `Δ` by at most this times `max(Δ, TINY)`.
pub const THRESHOLD_ROOT_STEP: f64 = 1e-16;

/// Scalar threshold synthesis: the root-find on `(0, l)` starts at least
/// this times `l` (a Gaussian guess of 0 would start on the bracket's end).
pub const THRESHOLD_GUESS_MIN: f64 = 1e-12;

/// Smallest target the grid alone meets to a relative accuracy of about
/// 1e-4 (its absolute accuracy is ~1e-16); smaller ones need the
/// Gaussian-mixture tail.
pub const GRID_RELATIVE_P: f64 = 1e-12;

/// The Gaussian-mixture tail's quantile: its Newton root-find on `ln T`
/// stops once a step moves `x` by at most this times `x`, or once the
/// bracket is at most this times its upper end wide.
pub const TAIL_QUANTILE_TOL: f64 = 1e-15;

/// Failure-run classes whose share of their delay's mass falls below this
/// are dropped (their mass is counted as outside the grid).
pub const DROP_SHARE: f64 = 1e-22;

/// Far thresholds in closed form (`engine/scalar/far.rs`): `|f_d|` below
/// which the stored masses are multiplied by `1/FAR_RESCALE` (they would
/// underflow otherwise).
pub const FAR_RESCALE: f64 = 1e-200;

/// A positive floor far below any value of interest: keeps a quotient, a
/// square root, a logarithm or a relative step test finite where a
/// quantity may round to 0 (a variance, a derivative, a delivery
/// probability, a spectral cut, a root-find's start or its step scale).
pub const TINY: f64 = 1e-300;

/// Largest asymmetry `max|M − Mᵀ|`, relative to the matrix's scale
/// (`max|M|`), of a matrix given as symmetric (a noise covariance, a
/// weight, the LQ costs): rounding in the input, not asymmetry.
pub const SYMMETRY_TOL: f64 = 1e-12;

/// Most negative eigenvalue, relative to `max(max|Q|, 1)`, that an LQ cost
/// `Q` given as positive semidefinite may have (the rounding of a singular
/// `Q`).
pub const SEMIDEFINITE_TOL: f64 = 1e-12;

/// A matrix given as positive definite (a noise covariance, a weight) is
/// refused when its smallest eigenvalue is at most this times its largest
/// (a condition number beyond 1e14: singular to working precision).
pub const DEFINITE_MIN_RATIO: f64 = 1e-14;

/// The order-n grid engine needs an invertible `A`: `|det A|` at most this
/// times `(max|a_ij|)^n` counts as singular.
pub const GRID_SINGULAR_DET: f64 = 1e-10;

/// Debug check of the order-n grid's frame change: the entries below the
/// diagonal of `L⁻¹ L̃` (upper triangular in exact arithmetic) are at most
/// this times `1 + max|L⁻¹ L̃|` before they are set to 0.
pub const TRIANGULAR_TOL: f64 = 1e-9;

/// `A` counts as normal when `‖A‖₂ ≤ ρ(A) (1 + NORMAL_MATRIX_TOL)`: its
/// norm-based stability bound is then its spectral one and is not reported
/// apart.
pub const NORMAL_MATRIX_TOL: f64 = 1e-12;

/// `simulate`'s Riccati iteration (`simulate/dare.rs`) has converged once
/// an iterate moves by at most this times `max(max|P|, 1)`.
pub const DARE_TOL: f64 = 1e-14;

/// Default tolerance of the network fixed point (`FixedPointParams::tol`):
/// stop when no delivery probability moves by more than this.
pub const FIXED_POINT_TOL: f64 = 1e-14;

/// Lower end of the bracket of the network fixed point: a delivery below
/// this counts as none (the network is saturated).
pub const SATURATED_DELIVERY: f64 = 1e-12;

/// Anderson acceleration: ridge added to the diagonal of its normal
/// equations, relative to their largest diagonal entry (keeps nearly
/// dependent residual differences solvable).
pub const ANDERSON_RIDGE: f64 = 1e-10;

/// Default tolerance of the coupled fixed point (`CoupledSettings::tol`):
/// stop when no run-resolved delivery `s_k` moves by more than this.
pub const COUPLED_TOL: f64 = 1e-9;

/// The coupled fixed point keeps an Anderson-accelerated delivery
/// probability in `[COUPLED_DELIVERY_FLOOR, 1]` (the extrapolation may
/// leave `(0, 1]`).
pub const COUPLED_DELIVERY_FLOOR: f64 = 1e-12;

/// Default tolerance of the coupled model's chain (`CoupledParams::tol`):
/// stop when no weight of the joint law moves by more than this in a
/// period.
pub const CHAIN_TOL: f64 = 1e-11;

/// Default tolerance of the coupled model's failure-run rate
/// (`CoupledParams::tail_tol`): stop its iteration when it moves by less
/// than this.
pub const CHAIN_TAIL_TOL: f64 = 1e-11;

/// Weight, relative to the chain's total, below which a source of a
/// period's transition is skipped (its effect is below the chain's
/// tolerance by orders).
pub const CLOSURE_NEGLIGIBLE: f64 = 1e-17;

/// Weight of a state of the coupled model's chain at or below which it is
/// skipped when the deliveries are summed (it adds nothing).
pub const CLOSURE_ZERO_WEIGHT: f64 = 1e-300;

/// `Binomial(n, p)` of the exact network model: the probabilities are cut
/// where they fall below this times the mode's (the mass left out is below
/// `1e-35`).
pub const BINOMIAL_CUT: f64 = 1e-40;

/// The real-network certificate's persistence range: its edges are refined
/// by bisection to this width.
pub const CERTIFICATE_EDGE_WIDTH: f64 = 1e-12;

/// The real-network certificate's persistence range: the scan starts at
/// this persistence instead of 0 (where nothing is delivered).
pub const CERTIFICATE_MIN_PERSISTENCE: f64 = 1e-9;

/// The stability bound's tail (`model/stability.rs`): `|ρ² − 1|` below
/// which the closed form for `ρ = 1` is taken (`q/(1 − ρ²)` would cancel).
pub const UNIT_RHO2_TOL: f64 = 1e-12;

/// The coupled region model: `p_γ` from which every threshold is 0 (the
/// target is met by `Δ = 0`).
pub const REGION_P_ALWAYS: f64 = 1.0 - 1e-12;

/// Majorization: tolerance, relative to the peak, of the test that a
/// density's grid samples are symmetric and non-increasing in `|x|`.
pub const MAJORIZE_SHAPE_TOL: f64 = 1e-12;

/// Majorization: absolute floor added to the difference of the coarse and
/// refined CDFs to give the comparison's tolerance (the rounding left when
/// both agree).
pub const MAJORIZE_CDF_FLOOR: f64 = 1e-14;

/// Printed series sums: bounds `[lo, hi]` that agree to this (relative to
/// `hi`) print as one number.
pub const SUM_EXACT_REL: f64 = 1e-12;
