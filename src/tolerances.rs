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

/// Mass outside a density's resolved radius above which it has outgrown
/// the grid (an unstable loop's geometric spread), not missed a tail by a
/// few cells (the window holds all but ~1e-12): the threshold solver then
/// points to `delays = "auto"` instead of `numerics.window_points`.
pub const OUTGROWN_MASS: f64 = 1e-3;
