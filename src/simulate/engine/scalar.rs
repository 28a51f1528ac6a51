//! The replication of first-order loops (`n = m = 1`): one flat struct per
//! node, per-node tallies (delay histograms, failure-run counts) in one
//! flat array flushed at batch and segment ends.
//!
//! A period is one pass over the nodes that finishes the last period
//! (delivery, observer, controller, sums, the plant's step) and starts
//! this one (prediction, trigger, delay); then the contention. Periods
//! that start a batch, a segment or the counted run split the pass in two
//! so that the flush falls between them.

use super::branchless::{opaque, select};
use super::BatchStream;
use super::{
    resolve, segment_start, ReplicationOut, RunPlan, Tallies, TopK, Trigger, BLOCK, RUN_BINS, SEGMENTS,
};

/// Hot state of one scalar node (array of structs).
#[derive(Debug, Clone, Copy)]
struct Scalar<'a> {
    a: f64,
    b: f64,
    sig: f64,
    l: f64,
    /// `x_k`.
    x: f64,
    /// `x̂^c_{k−1}`.
    xc: f64,
    /// `u_{k−1}`.
    u: f64,
    /// `x̂^s_k`.
    xs: f64,
    /// `(x_k − x̂^s_k)²`.
    e2: f64,
    /// Index of the threshold of period `k`: `min(d − 1, th.len() − 1)`.
    age: usize,
    /// Delay bin of period `k`: `min(d − 1, bins − 1)`.
    bin: usize,
    /// Consecutive failed periods before `k` (an event, not delivered).
    fails: usize,
    /// Whether period `k` has an event.
    event: bool,
    /// `Δ_d`, `d = 1..` (the last holds for every larger `d`).
    th: &'a [f64],
    deliveries: u64,
    state2: f64,
    est2: f64,
    pred2: f64,
    bmax: f64,
}

impl Scalar<'_> {
    /// Zero the sums accumulated since the last flush.
    #[inline]
    fn clear_sums(&mut self) {
        (self.deliveries, self.state2, self.est2, self.pred2) = (0, 0.0, 0.0, 0.0);
    }
}

/// The nodes at period 0: `x_0 = chol · z`, one normal per node in order.
fn initial_nodes<'a>(plan: &RunPlan<'a>, rng: &mut BatchStream) -> Vec<Scalar<'a>> {
    plan.nodes
        .iter()
        .map(|n| Scalar {
            a: n.a[0],
            b: n.b[0],
            sig: n.chol[0],
            l: n.l[0],
            x: n.chol[0] * rng.normal(),
            xc: 0.0,
            xs: 0.0,
            u: 0.0,
            e2: 0.0,
            age: 0,
            bin: 0,
            fails: 0,
            event: false,
            th: n.thresholds.as_slice(),
            deliveries: 0,
            state2: 0.0,
            est2: 0.0,
            pred2: 0.0,
            bmax: 0.0,
        })
        .collect()
}

/// Per-node counts in one flat array, node-major: for each node
/// `[periods by delay bin | events by delay bin | events by (run,
/// delivered)]`, index `bin`, `bins + bin` and `2 · bins + 2 · run +
/// delivered`.
struct Counts {
    data: Vec<u64>,
    /// Delay bins.
    bins: usize,
}

impl Counts {
    fn new(nodes: usize, bins: usize) -> Self {
        Self { data: vec![0; nodes * Self::stride_of(bins)], bins }
    }

    fn stride_of(bins: usize) -> usize {
        2 * bins + 2 * RUN_BINS
    }

    fn stride(&self) -> usize {
        Self::stride_of(self.bins)
    }

    fn clear(&mut self) {
        self.data.iter_mut().for_each(|v| *v = 0);
    }
}

/// Where the current batch and time segment of the counted periods end.
struct Boundaries {
    batch: usize,
    segment: usize,
    next_batch_at: usize,
    next_segment_at: usize,
    warmup: usize,
    batches: usize,
    counted: usize,
}

impl Boundaries {
    fn new(plan: &RunPlan<'_>) -> Self {
        let counted = plan.periods - plan.warmup;
        Self {
            batch: 0,
            segment: 0,
            next_batch_at: plan.warmup + counted.div_ceil(plan.batches).max(1),
            next_segment_at: plan.warmup + segment_start(counted, 1).max(1),
            warmup: plan.warmup,
            batches: plan.batches,
            counted,
        }
    }

    /// Whether period `k` starts a new batch or segment.
    #[inline]
    fn due(&self, k: usize) -> bool {
        k >= self.next_batch_at.min(self.next_segment_at)
    }

    /// Move to the batch and segment of period `k` (after a flush).
    fn advance(&mut self, k: usize) {
        if k >= self.next_batch_at {
            self.batch += 1;
            self.next_batch_at = if self.batch + 1 < self.batches {
                self.warmup + ((self.batch + 1) * self.counted).div_ceil(self.batches)
            } else {
                usize::MAX
            };
        }
        if k >= self.next_segment_at {
            self.segment += 1;
            self.next_segment_at = if self.segment + 1 < SEGMENTS {
                self.warmup + segment_start(self.counted, self.segment + 1)
            } else {
                usize::MAX
            };
        }
    }
}

/// Add the nodes' sums and counts (over `periods` periods) to the batch's
/// statistics `unit`, run counts `runs` (by loop type) and the segment's
/// sums `segs`, then zero them.
fn flush(
    t: &mut Tallies,
    at: &Boundaries,
    periods: u64,
    nodes: &mut [Scalar<'_>],
    types: &[usize],
    counts: &mut Counts,
) {
    let m = nodes.len();
    let (bins, stride) = (counts.bins, counts.stride());
    let segs = &mut t.segments[at.segment * m..(at.segment + 1) * m];
    for (seg, nd) in segs.iter_mut().zip(nodes.iter()) {
        seg[0] += nd.state2;
        seg[1] += nd.est2;
        seg[2] += nd.pred2;
    }
    let unit = &mut t.units[at.batch];
    let runs = &mut t.runs[at.batch];
    for (((st, nd), c), &ty) in
        unit.iter_mut().zip(nodes.iter_mut()).zip(counts.data.chunks_exact(stride)).zip(types)
    {
        let (delay, rest) = c.split_at(bins);
        let (events, by_run) = rest.split_at(bins);
        st.count.iter_mut().zip(delay).for_each(|(s, v)| *s += v);
        st.events.iter_mut().zip(events).for_each(|(s, v)| *s += v);
        let r = &mut runs[ty];
        for (run, pair) in by_run.chunks_exact(2).enumerate() {
            r.attempts[run] += pair[0] + pair[1];
            r.delivered[run] += pair[1];
        }
        st.periods += periods;
        st.delivered += nd.deliveries;
        st.sum_state2 += nd.state2;
        st.sum_est2 += nd.est2;
        st.sum_pred2 += nd.pred2;
        nd.clear_sums();
    }
    counts.clear();
}

/// Drop what the warm-up accumulated.
fn drop_warmup(nodes: &mut [Scalar<'_>], counts: &mut Counts) {
    for nd in nodes.iter_mut() {
        nd.clear_sums();
        nd.bmax = 0.0;
    }
    counts.clear();
}

/// Finish node `nd`'s period `k − 1` (`got`: delivered): the observer
/// `x̂^c`, the controller, the sums, the failure-run count, the trace and
/// the plant's step to `x_k` with the normal `z`.
#[inline(always)]
fn finish(nd: &mut Scalar<'_>, got: bool, c: &mut [u64], bins: usize, trace: Option<&mut Vec<f64>>, z: f64) {
    // Branch-free: delivery is a coin flip for the predictor. `g` is 1 when
    // delivered, `m` its mask.
    let g = opaque(u64::from(got));
    let m = g.wrapping_neg();
    nd.xc = select(m, nd.x, nd.xs);
    nd.u = -nd.l * nd.xc;
    nd.deliveries += g;
    nd.state2 += nd.x * nd.x;
    // x − x̂^c is 0 when delivered and the prediction error otherwise.
    nd.est2 += select(m, 0.0, nd.e2);
    let run = nd.fails.min(RUN_BINS - 1);
    let event = u64::from(nd.event);
    c[2 * bins + 2 * run + g as usize] += event;
    // The run goes on after a failed event, else ends.
    nd.fails = (nd.fails + 1) & (event & (1 - g)).wrapping_neg() as usize;
    // Both restart at 0 on a delivery and stop at their last entry.
    nd.age = (nd.age + 1).min(nd.th.len() - 1) & !m as usize;
    nd.bin = (nd.bin + 1).min(bins - 1) & !m as usize;
    if let Some(tr) = trace {
        tr.push(nd.x);
    }
    nd.x = nd.a * nd.x + nd.b * nd.u + nd.sig * z;
}

/// Start node `nd`'s period: predict, test the trigger (`coin < p` when
/// `COIN`, else the threshold), count the delay and the predicted error;
/// returns whether it has an event.
#[inline(always)]
fn start<const COIN: bool>(nd: &mut Scalar<'_>, c: &mut [u64], bins: usize, coin: f64, p: f64) -> bool {
    nd.xs = nd.a * nd.xc + nd.b * nd.u;
    let e = nd.x - nd.xs;
    let event = if COIN { coin < p } else { e.abs() > nd.th[nd.age] };
    nd.event = event;
    // Addresses that do not wait for the trigger's compare.
    c[nd.bin] += 1;
    c[bins + nd.bin] += u64::from(event);
    let e2 = e * e;
    nd.e2 = e2;
    nd.pred2 += e2;
    nd.bmax = nd.bmax.max(e2);
    event
}

/// The period loop's buffers: pending list, delivered flags, counts.
struct Work {
    pending: Vec<usize>,
    delivered: Vec<bool>,
    counts: Counts,
}

/// The period's draws when they are copied out of the stream: normals
/// (also the stand-in when none are drawn) and the Bernoulli trigger's coins.
struct Draws {
    z: Vec<f64>,
    coins: Vec<f64>,
}

/// One pass over the nodes: finish the last period (when `FINISH`: the
/// nodes' normals drawn first, in node order) and start the next (when
/// `START`: with the Bernoulli trigger's coins drawn next); the nodes with
/// an event go to `pending`; returns its length and the nodes' event bits
/// (bit `i mod 64` for node `i`).
#[inline(always)]
fn pass<const FINISH: bool, const START: bool>(
    nodes: &mut [Scalar<'_>],
    w: &mut Work,
    draws: &mut Draws,
    traces: &mut [Vec<f64>],
    trigger: Trigger,
    rng: &mut BatchStream,
) -> (usize, u64) {
    match trigger {
        Trigger::Threshold => {
            // The normals read in place in the stream's buffer.
            let z = if FINISH { rng.normals(nodes.len()) } else { &draws.z };
            pass_with::<FINISH, START, false>(nodes, w, z, &draws.coins, traces, 0.0)
        }
        Trigger::Bernoulli(p) => {
            if FINISH {
                rng.fill_normals(&mut draws.z);
            }
            if START {
                rng.fill_uniforms(&mut draws.coins);
            }
            pass_with::<FINISH, START, true>(nodes, w, &draws.z, &draws.coins, traces, p)
        }
    }
}

/// [`pass`] with its draws made: normals `z`, coins `coins` (one per node).
#[inline(always)]
fn pass_with<const FINISH: bool, const START: bool, const COIN: bool>(
    nodes: &mut [Scalar<'_>],
    w: &mut Work,
    z: &[f64],
    coins: &[f64],
    traces: &mut [Vec<f64>],
    p: f64,
) -> (usize, u64) {
    let bins = w.counts.bins;
    let stride = w.counts.stride();
    let mut len = 0;
    let mut events = 0u64;
    let mut traces = traces.iter_mut();
    let per_node = nodes
        .iter_mut()
        .zip(w.counts.data.chunks_exact_mut(stride))
        .zip(w.delivered.iter_mut())
        .zip(z.iter().zip(coins));
    for (i, (((nd, c), got), (&z, &coin))) in per_node.enumerate() {
        if FINISH {
            finish(nd, *got, c, bins, traces.next(), z);
            *got = false;
        }
        if START {
            let event = start::<COIN>(nd, c, bins, coin, p);
            w.pending[len] = i;
            len += usize::from(event);
            events |= u64::from(event) << (i & 63);
        }
    }
    (len, events)
}

/// Offer each node's block maximum to its loop type's top values (when
/// `counted`) and start a new block.
#[inline]
fn push_block_maxima(nodes: &mut [Scalar<'_>], types: &[usize], tops: &mut [TopK], counted: bool) {
    for (nd, &ty) in nodes.iter_mut().zip(types) {
        let t = &mut tops[ty];
        if counted && nd.bmax > t.floor {
            t.push(nd.bmax);
        }
        nd.bmax = 0.0;
    }
}

/// Run one replication of first-order loops (compiled twice: for the
/// baseline CPU and, taken where the CPU has them, for AVX2, BMI1/2, LZCNT
/// and POPCNT — the same operations, so the same bits).
pub(super) fn run_scalar(plan: &RunPlan<'_>, rng: &mut BatchStream) -> ReplicationOut {
    #[cfg(target_arch = "x86_64")]
    if has_avx2_set() {
        // SAFETY: the CPU has every feature `run_scalar_avx2` enables.
        return unsafe { run_scalar_avx2(plan, rng) };
    }
    run_scalar_body(plan, rng)
}

/// Whether the CPU has every feature [`run_scalar_avx2`] is compiled for.
#[cfg(target_arch = "x86_64")]
fn has_avx2_set() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("bmi1")
        && std::arch::is_x86_feature_detected!("bmi2")
        && std::arch::is_x86_feature_detected!("lzcnt")
        && std::arch::is_x86_feature_detected!("popcnt")
}

/// [`run_scalar_body`] compiled for AVX2, BMI1/2, LZCNT and POPCNT.
///
/// # Safety
/// The CPU must have them ([`has_avx2_set`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
unsafe fn run_scalar_avx2(plan: &RunPlan<'_>, rng: &mut BatchStream) -> ReplicationOut {
    run_scalar_body(plan, rng)
}

/// [`run_scalar`]'s work.
#[inline(always)]
fn run_scalar_body(plan: &RunPlan<'_>, rng: &mut BatchStream) -> ReplicationOut {
    let m = plan.nodes.len();
    let mut nodes = initial_nodes(plan, rng);
    let mut w =
        Work { pending: vec![0; m], delivered: vec![false; m], counts: Counts::new(m, plan.max_delay) };
    let mut draws = Draws { z: vec![0.0; m], coins: vec![0.0; m] };
    let mut t = Tallies::new(plan);
    let types: Vec<usize> = plan.nodes.iter().map(|n| n.ty).collect();
    let mut at = Boundaries::new(plan);
    // Periods finished since the last flush (every node has the same).
    let mut since = 0u64;
    // Whether a period was started (and must be finished after the loop).
    let mut started = false;
    for k in 0..plan.periods {
        if plan.stopping(k) {
            break;
        }
        started = true;
        let counted = k >= plan.warmup;
        let split = k == plan.warmup || (counted && at.due(k));
        let (len, events) = if k > 0 && !split {
            since += 1;
            pass::<true, true>(&mut nodes, &mut w, &mut draws, &mut t.traces, plan.trigger, rng)
        } else {
            if k > 0 {
                since += 1;
                pass::<true, false>(&mut nodes, &mut w, &mut draws, &mut t.traces, plan.trigger, rng);
            }
            if k == plan.warmup {
                drop_warmup(&mut nodes, &mut w.counts);
                since = 0;
            }
            if counted && at.due(k) {
                flush(&mut t, &at, since, &mut nodes, &types, &mut w.counts);
                since = 0;
                at.advance(k);
            }
            pass::<false, true>(&mut nodes, &mut w, &mut draws, &mut t.traces, plan.trigger, rng)
        };
        if (k + 1 - plan.warmup.min(k + 1)).is_multiple_of(BLOCK) || k + 1 == plan.periods {
            push_block_maxima(&mut nodes, &types, &mut t.tops, counted);
        }
        let events = (m <= 64).then_some(events);
        resolve(&mut w.pending, len, events, &mut w.delivered, &plan.tables, plan.fixed_delivery, rng);
    }
    if started {
        since += 1;
        pass::<true, false>(&mut nodes, &mut w, &mut draws, &mut t.traces, plan.trigger, rng);
    }
    flush(&mut t, &at, since, &mut nodes, &types, &mut w.counts);
    t.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulate::engine::{AttemptTables, NodePlan};
    use etde_kernels::rng::BatchSeed;

    fn nodes(m: usize) -> Vec<NodePlan> {
        (0..m)
            .map(|i| NodePlan {
                ty: i % 2,
                n: 1,
                m: 1,
                a: vec![1.2 + 0.05 * (i % 3) as f64],
                b: vec![1.0],
                chol: vec![1.0],
                l: vec![1.1],
                thresholds: [0.4, 0.9, 1.3, 1.6, 1.8][..1 + i % 5].to_vec(),
            })
            .collect()
    }

    #[test]
    fn every_compiled_form_gives_the_same_bits() {
        // The two compiled forms of one source: the baseline body against
        // the dispatch (the AVX2 form on CPUs that have it), on networks
        // below and above 64 nodes (event masks or lists) and 12 (alias
        // tables or the count's table), with both triggers, the check mode
        // and threshold lists shorter and longer than the delay bins. (That
        // the source gives the previous engine's bits was checked on every
        // data/ example; that its statistics are right, by tests/stream.rs
        // and the simulate tests.)
        for (m, trigger, fixed) in [
            (5, Trigger::Threshold, None),
            (13, Trigger::Threshold, None),
            (70, Trigger::Threshold, None),
            (7, Trigger::Bernoulli(0.3), None),
            (6, Trigger::Threshold, Some(0.7)),
        ] {
            // About one sender per attempt.
            let persistence = [(1.0 / m as f64).min(0.4); 6];
            let nodes = nodes(m);
            let plan = RunPlan {
                nodes: &nodes,
                persistence: &persistence,
                periods: 3000,
                warmup: 100,
                batches: 3,
                max_delay: 3,
                trigger,
                traces: 2,
                tables: AttemptTables::new(&persistence, m),
                fixed_delivery: fixed,
                top_k: 4,
                stop: None,
            };
            let seed = BatchSeed::sequence(9, 1).remove(0);
            let a = run_scalar(&plan, &mut seed.stream());
            let b = run_scalar_body(&plan, &mut seed.stream());
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "{m} nodes, {trigger:?}, {fixed:?}");
            assert!(a.units[0].iter().all(|s| s.delivered > 0), "{m} nodes: nothing delivered");
        }
    }
}
