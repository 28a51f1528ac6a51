//! The replication of first-order loops (`n = m = 1`): one flat struct per
//! node, delay histograms in flat arrays flushed at batch and segment ends.

use super::Stream;
use super::{
    resolve, segment_start, NodeStats, ReplicationOut, RunPlan, RunTracker, Tallies, TopK, Trigger, BLOCK,
    SEGMENTS,
};

/// Hot state of one scalar node (array of structs: one cache line, no
/// bounds checks in the period loop).
#[derive(Debug, Clone, Copy)]
struct Scalar<'a> {
    a: f64,
    b: f64,
    sig: f64,
    l: f64,
    x: f64,
    xc: f64,
    xs: f64,
    u: f64,
    last: i64,
    delivered: bool,
    th: &'a [f64],
    periods: u64,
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
        (self.periods, self.deliveries, self.state2, self.est2, self.pred2) = (0, 0, 0.0, 0.0, 0.0);
    }
}

/// The nodes at period 0: `x_0 = chol · z`, one normal per node in order.
fn initial_nodes<'a>(plan: &RunPlan<'a>, rng: &mut Stream) -> Vec<Scalar<'a>> {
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
            last: -1,
            delivered: false,
            th: n.thresholds.as_slice(),
            periods: 0,
            deliveries: 0,
            state2: 0.0,
            est2: 0.0,
            pred2: 0.0,
            bmax: 0.0,
        })
        .collect()
}

/// Delay histograms in flat arrays (node-major), flushed per batch.
struct Histograms {
    /// Periods per node and delay bin.
    count: Vec<u64>,
    /// Events per node and delay bin.
    events: Vec<u64>,
    /// Delay bins per node.
    bins: usize,
}

impl Histograms {
    fn new(nodes: usize, bins: usize) -> Self {
        Self { count: vec![0; nodes * bins], events: vec![0; nodes * bins], bins }
    }

    fn clear(&mut self) {
        self.count.iter_mut().for_each(|v| *v = 0);
        self.events.iter_mut().for_each(|v| *v = 0);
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

/// Add the nodes' sums and histograms to the batch's statistics `unit` and
/// the segment's sums `segs`, then zero them.
fn flush(unit: &mut [NodeStats], segs: &mut [[f64; 3]], nodes: &mut [Scalar<'_>], hist: &mut Histograms) {
    let bins = hist.bins;
    for (seg, nd) in segs.iter_mut().zip(nodes.iter()) {
        seg[0] += nd.state2;
        seg[1] += nd.est2;
        seg[2] += nd.pred2;
    }
    for (i, (st, nd)) in unit.iter_mut().zip(nodes.iter_mut()).enumerate() {
        for d in 0..bins {
            st.count[d] += hist.count[i * bins + d];
            st.events[d] += hist.events[i * bins + d];
        }
        st.periods += nd.periods;
        st.delivered += nd.deliveries;
        st.sum_state2 += nd.state2;
        st.sum_est2 += nd.est2;
        st.sum_pred2 += nd.pred2;
        nd.clear_sums();
    }
    hist.clear();
}

/// Drop what the warm-up accumulated.
fn drop_warmup(nodes: &mut [Scalar<'_>], hist: &mut Histograms) {
    for nd in nodes.iter_mut() {
        nd.clear_sums();
        nd.bmax = 0.0;
    }
    hist.clear();
}

/// Predict, test the trigger and count the delay of every node in period
/// `k`; the nodes with an event go to `pending`, whose length is returned.
#[inline]
fn detect_events(
    nodes: &mut [Scalar<'_>],
    hist: &mut Histograms,
    pending: &mut [usize],
    k: usize,
    trigger: Trigger,
    rng: &mut Stream,
) -> usize {
    let bins = hist.bins;
    let top = bins - 1;
    let mut len = 0;
    for (i, ((nd, c), e_)) in nodes
        .iter_mut()
        .zip(hist.count.chunks_exact_mut(bins))
        .zip(hist.events.chunks_exact_mut(bins))
        .enumerate()
    {
        nd.xs = nd.a * nd.xc + nd.b * nd.u;
        let e = nd.x - nd.xs;
        let d = (k as i64 - nd.last) as usize;
        let event = match trigger {
            Trigger::Threshold => e.abs() > nd.th[(d - 1).min(nd.th.len() - 1)],
            Trigger::Bernoulli(p) => rng.uniform() < p,
        };
        pending[len] = i;
        len += usize::from(event);
        let bin = (d - 1).min(top);
        c[bin] += 1;
        e_[bin] += u64::from(event);
        let e2 = e * e;
        nd.pred2 += e2;
        nd.bmax = nd.bmax.max(e2);
    }
    len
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

/// Apply the period's deliveries: observer, controller, sums, traces, and
/// the plant's step to `x_{k+1}` (one normal per node in order).
#[inline]
fn step(nodes: &mut [Scalar<'_>], delivered: &[bool], traces: &mut [Vec<f64>], k: usize, rng: &mut Stream) {
    for (i, (nd, &got)) in nodes.iter_mut().zip(delivered).enumerate() {
        nd.delivered = got;
        // Branch-free selects: delivery is a coin flip for the predictor.
        nd.xc = if got { nd.x } else { nd.xs };
        nd.last = if got { k as i64 } else { nd.last };
        nd.u = -nd.l * nd.xc;
        nd.periods += 1;
        nd.deliveries += u64::from(got);
        nd.state2 += nd.x * nd.x;
        let est = nd.x - nd.xc;
        nd.est2 += est * est;
        if i < traces.len() {
            traces[i].push(nd.x);
        }
        nd.x = nd.a * nd.x + nd.b * nd.u + nd.sig * rng.normal();
    }
}

/// Run one replication of first-order loops.
pub(super) fn run_scalar(plan: &RunPlan<'_>, rng: &mut Stream) -> ReplicationOut {
    let m = plan.nodes.len();
    let mut nodes = initial_nodes(plan, rng);
    let mut pending = vec![0usize; m];
    let mut delivered = vec![false; m];
    let mut tracker = RunTracker::new(plan);
    let mut t = Tallies::new(plan);
    let types: Vec<usize> = plan.nodes.iter().map(|n| n.ty).collect();
    let mut at = Boundaries::new(plan);
    let mut hist = Histograms::new(m, plan.max_delay);
    for k in 0..plan.periods {
        if plan.stopping(k) {
            break;
        }
        let counted = k >= plan.warmup;
        if k == plan.warmup {
            drop_warmup(&mut nodes, &mut hist);
        }
        if counted && at.due(k) {
            let segs = &mut t.segments[at.segment * m..(at.segment + 1) * m];
            flush(&mut t.units[at.batch], segs, &mut nodes, &mut hist);
            at.advance(k);
        }
        let len = detect_events(&mut nodes, &mut hist, &mut pending, k, plan.trigger, rng);
        if (k + 1 - plan.warmup.min(k + 1)).is_multiple_of(BLOCK) || k + 1 == plan.periods {
            push_block_maxima(&mut nodes, &types, &mut t.tops, counted);
        }
        delivered.iter_mut().for_each(|v| *v = false);
        resolve(&mut pending, len, &mut delivered, &plan.tables, plan.fixed_delivery, rng);
        tracker.record(k, &pending[..len], &delivered, counted.then(|| t.runs[at.batch].as_mut_slice()));
        step(&mut nodes, &delivered, &mut t.traces, k, rng);
    }
    let segs = &mut t.segments[at.segment * m..(at.segment + 1) * m];
    flush(&mut t.units[at.batch], segs, &mut nodes, &mut hist);
    t.finish()
}
