//! One replication of the networked control system.
//!
//! Per period `k` and node `i`: the scheduler's prediction
//! `x̂^s = A x̂^c_{k−1} + B u_{k−1}` (its copy of the observer, kept exact by
//! ACKs), the error `e = x_k − x̂^s`, delay `d = k − τ_{k−1}`, an event when
//! `‖e‖ > Δ_d`; the CSMA period (attempts `r = 1..R`, every pending node
//! transmits with probability `pα,r`, an attempt succeeds only when exactly
//! one node transmits); the observer `x̂^c_k = x_k` if delivered, else
//! `x̂^s`; the controller `u_k = −L x̂^c_k`; the plant
//! `x_{k+1} = A x_k + B u_k + w_k`.

use etde_kernels::rng::BatchStream;

mod branchless;
mod contention;

use contention::resolve;
pub use contention::AttemptTables;
mod replicate;
mod scalar;
mod vector;

pub use replicate::run;

/// One node's plant, controller and thresholds (flattened, row-major).
#[derive(Debug, Clone)]
pub struct NodePlan {
    /// Loop type.
    pub ty: usize,
    /// State dimension `n`.
    pub n: usize,
    /// Input dimension `m`.
    pub m: usize,
    /// `A` (n × n).
    pub a: Vec<f64>,
    /// `B` (n × m).
    pub b: Vec<f64>,
    /// Cholesky factor of `Σw` (n × n, lower).
    pub chol: Vec<f64>,
    /// `L` (m × n).
    pub l: Vec<f64>,
    /// `Δ_d`, `d = 1..`; the last repeats.
    pub thresholds: Vec<f64>,
}

/// Event trigger of the replication.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Trigger {
    /// `‖e‖ > Δ_d`.
    Threshold,
    /// Bernoulli(`p`).
    Bernoulli(f64),
}

/// Statistics of one node over one unit (a replication or a batch).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NodeStats {
    /// Counted periods.
    pub periods: u64,
    /// Deliveries.
    pub delivered: u64,
    /// Periods at delay `d` (index `d − 1`, last bin pools `d ≥ max_delay`).
    pub count: Vec<u64>,
    /// Events at delay `d`.
    pub events: Vec<u64>,
    /// `Σ ‖x_k‖²`.
    pub sum_state2: f64,
    /// `Σ ‖x_k − x̂^c_{k|k}‖²`.
    pub sum_est2: f64,
    /// `Σ ‖x_k − x̂^s_k‖²` (the predicted error, whose density etde evolves).
    pub sum_pred2: f64,
}

/// Settings of one replication.
#[derive(Debug, Clone)]
pub struct RunPlan<'a> {
    /// Nodes.
    pub nodes: &'a [NodePlan],
    /// `pα,r`.
    pub persistence: &'a [f64],
    /// Periods.
    pub periods: usize,
    /// Discarded periods.
    pub warmup: usize,
    /// Units (batches) per replication.
    pub batches: usize,
    /// Delay bins.
    pub max_delay: usize,
    /// Trigger.
    pub trigger: Trigger,
    /// Nodes whose first state component is traced.
    pub traces: usize,
    /// Attempt outcome tables (filled by [`run`]).
    pub tables: AttemptTables,
    /// Check mode: each event delivered with this probability,
    /// independently (no contention).
    pub fixed_delivery: Option<f64>,
    /// How many of the largest `‖x − x̂^s‖²` per loop type the replication
    /// keeps (the tail-index estimate of the settling diagnostics).
    pub top_k: usize,
    /// Set when the run is asked to stop: a replication then ends early
    /// (checked every `STOP_CHECK` periods) and the caller discards it.
    pub stop: Option<&'a std::sync::atomic::AtomicBool>,
}

/// Periods between two looks at [`RunPlan::stop`].
pub(crate) const STOP_CHECK: usize = 4096;

impl RunPlan<'_> {
    /// Whether the run was asked to stop (looked at every `STOP_CHECK`
    /// periods: `k` is the period).
    pub fn stopping(&self, k: usize) -> bool {
        k.is_multiple_of(STOP_CHECK)
            && self.stop.is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed))
    }
}

/// Periods per block: the tail-index estimate keeps the largest *block
/// maxima* of `‖x − x̂^s‖²` per node (one running maximum per node, pushed
/// every `BLOCK` periods), which costs one `max` per node-period and
/// de-clusters the bursts Hill's estimator would otherwise count many times.
pub(crate) const BLOCK: usize = 16;

/// Equal time segments of the counted periods of every replication (the
/// settling diagnostics compare their means).
pub(crate) const SEGMENTS: usize = 8;

/// First counted period (offset from the warm-up) of segment `j` of
/// `counted` periods, `j = 0..=SEGMENTS`.
pub(crate) fn segment_start(counted: usize, j: usize) -> usize {
    (j * counted).div_ceil(SEGMENTS)
}

/// The `k` largest values seen: a buffer compacted to its `k` largest
/// (by selection) whenever it reaches `2k`, so each offered value costs
/// amortised O(1).
#[derive(Debug, Clone, Default)]
pub struct TopK {
    buf: Vec<f64>,
    k: usize,
    /// Values must exceed this to enter (−1 until the first compaction).
    pub floor: f64,
}

impl TopK {
    /// Keep the `k` largest.
    pub fn new(k: usize) -> Self {
        Self { buf: Vec::with_capacity(2 * k), k, floor: if k == 0 { f64::INFINITY } else { -1.0 } }
    }

    /// Offer a value `v ≥ 0` (call only when `v > self.floor`).
    #[inline(never)]
    pub fn push(&mut self, v: f64) {
        if v.is_nan() || v < 0.0 {
            return;
        }
        self.buf.push(v);
        if self.buf.len() >= 2 * self.k {
            self.compact();
            self.floor = self.buf[self.k - 1];
        }
    }

    fn compact(&mut self) {
        if self.buf.len() > self.k {
            self.buf.select_nth_unstable_by(self.k - 1, |a, b| b.total_cmp(a));
            self.buf.truncate(self.k);
            // The k-th largest last (select leaves it at index k − 1).
        }
    }

    /// The kept values (the `k` largest), unordered.
    pub fn values(&self) -> Vec<f64> {
        let mut t = self.clone();
        t.compact();
        t.buf
    }
}

/// Run-length bins of the failure-run statistics (the last pools longer
/// runs).
pub(crate) const RUN_BINS: usize = 64;

/// Per run length `k` (consecutive failed periods before this one), the
/// events and their deliveries of one loop type over one unit.
#[derive(Debug, Clone, PartialEq)]
pub struct RunCounts {
    /// Events after `k` consecutive failed periods, `k = 0..RUN_BINS`.
    pub attempts: Vec<u64>,
    /// Of those, delivered.
    pub delivered: Vec<u64>,
}

impl RunCounts {
    fn new() -> Self {
        Self { attempts: vec![0; RUN_BINS], delivered: vec![0; RUN_BINS] }
    }
}

/// Each node's current run of failed periods, updated after every period's
/// contention.
#[derive(Debug, Clone)]
struct RunTracker {
    /// Consecutive failed periods ending at the node's last event.
    run: Vec<u32>,
    /// `k + 1` of the node's last failed period (0: none).
    last_failed: Vec<usize>,
    types: Vec<usize>,
}

impl RunTracker {
    fn new(plan: &RunPlan<'_>) -> Self {
        let m = plan.nodes.len();
        Self { run: vec![0; m], last_failed: vec![0; m], types: plan.nodes.iter().map(|n| n.ty).collect() }
    }

    /// Period `k`'s events `pending` and their deliveries; counted into
    /// `out[type]` when given.
    #[inline]
    fn record(&mut self, k: usize, pending: &[usize], delivered: &[bool], out: Option<&mut [RunCounts]>) {
        let mut out = out;
        for &i in pending {
            // A run continues only if the node failed in the period before.
            let run = if self.last_failed[i] == k { self.run[i] } else { 0 };
            let bin = (run as usize).min(RUN_BINS - 1);
            if let Some(o) = out.as_deref_mut() {
                let c = &mut o[self.types[i]];
                c.attempts[bin] += 1;
                c.delivered[bin] += u64::from(delivered[i]);
            }
            if delivered[i] {
                self.last_failed[i] = 0;
            } else {
                self.run[i] = run.saturating_add(1);
                self.last_failed[i] = k + 1;
            }
        }
    }
}

/// Blank run counts, `[batch][type]`.
fn new_runs(plan: &RunPlan<'_>) -> Vec<Vec<RunCounts>> {
    let types = plan.nodes.iter().map(|n| n.ty + 1).max().unwrap_or(0);
    vec![vec![RunCounts::new(); types]; plan.batches]
}

/// What one replication returns.
#[derive(Debug, Clone)]
pub struct ReplicationOut {
    /// `[batch][node]`.
    pub units: Vec<Vec<NodeStats>>,
    /// `[trace][period]`, first state component.
    pub traces: Vec<Vec<f64>>,
    /// `[segment * M + node]`: `[Σ‖x‖², Σ‖x − x̂^c‖², Σ‖x − x̂^s‖²]` over
    /// each of the `SEGMENTS` time segments.
    pub segments: Vec<[f64; 3]>,
    /// Per loop type, the largest `‖x − x̂^s‖²` of the counted periods.
    pub tops: Vec<Vec<f64>>,
    /// `[batch][type]`: events and deliveries by failure-run length.
    pub runs: Vec<Vec<RunCounts>>,
}

/// What one replication fills as it runs: [`ReplicationOut`]'s tallies,
/// with the largest values still in their [`TopK`] trackers.
struct Tallies {
    units: Vec<Vec<NodeStats>>,
    traces: Vec<Vec<f64>>,
    segments: Vec<[f64; 3]>,
    tops: Vec<TopK>,
    runs: Vec<Vec<RunCounts>>,
}

impl Tallies {
    /// Empty tallies for `plan`.
    fn new(plan: &RunPlan<'_>) -> Self {
        Tallies {
            units: new_units(plan),
            traces: vec![Vec::with_capacity(plan.periods); plan.traces],
            segments: vec![[0.0; 3]; SEGMENTS * plan.nodes.len()],
            tops: new_tops(plan),
            runs: new_runs(plan),
        }
    }

    /// The replication's output.
    fn finish(self) -> ReplicationOut {
        let Tallies { units, traces, segments, tops, runs } = self;
        ReplicationOut { units, traces, segments, tops: tops.iter().map(TopK::values).collect(), runs }
    }
}

/// One [`TopK`] per loop type.
fn new_tops(plan: &RunPlan<'_>) -> Vec<TopK> {
    let types = plan.nodes.iter().map(|n| n.ty + 1).max().unwrap_or(0);
    (0..types).map(|_| TopK::new(plan.top_k)).collect()
}

/// Blank statistics, `[batch][node]`.
fn new_units(plan: &RunPlan<'_>) -> Vec<Vec<NodeStats>> {
    let blank =
        NodeStats { count: vec![0; plan.max_delay], events: vec![0; plan.max_delay], ..Default::default() };
    vec![vec![blank; plan.nodes.len()]; plan.batches]
}

/// The batch of counted period `k`.
fn batch_of(plan: &RunPlan<'_>, k: usize) -> usize {
    let counted = plan.periods - plan.warmup;
    ((k - plan.warmup) * plan.batches / counted).min(plan.batches - 1)
}
