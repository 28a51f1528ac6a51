//! The replication of order-n loops: one vector per node and quantity,
//! statistics added to the batch's units period by period.

use super::BatchStream;
use super::{
    batch_of, resolve, segment_start, NodePlan, NodeStats, ReplicationOut, RunPlan, RunTracker, Tallies,
    TopK, Trigger, BLOCK, SEGMENTS,
};

/// `out = mat · v` for a row-major `rows × cols` matrix.
fn matvec(mat: &[f64], rows: usize, cols: usize, v: &[f64], out: &mut [f64]) {
    for r in 0..rows {
        out[r] = mat[r * cols..(r + 1) * cols].iter().zip(v).map(|(a, b)| a * b).sum();
    }
}

/// The nodes' vectors, `[node][component]`.
struct Nodes {
    /// The plant state `x_k`.
    x: Vec<Vec<f64>>,
    /// The observer's estimate `x̂^c`.
    xc: Vec<Vec<f64>>,
    /// The input `u`.
    u: Vec<Vec<f64>>,
    /// The scheduler's prediction `x̂^s`.
    xs: Vec<Vec<f64>>,
    /// Scratch of length `max(n, m)` (`B u`).
    tmp: Vec<Vec<f64>>,
    /// Scratch of length `n` (`A x`).
    tmp2: Vec<Vec<f64>>,
    /// The last delivery's period (−1 before the first).
    last: Vec<i64>,
    /// The running maximum of `‖x − x̂^s‖²` over the current block.
    bmax: Vec<f64>,
}

/// `chol · z` for `n` fresh normals `z` (drawn in order).
fn noise(nd: &NodePlan, rng: &mut BatchStream) -> Vec<f64> {
    let z: Vec<f64> = (0..nd.n).map(|_| rng.normal()).collect();
    let mut w = vec![0.0; nd.n];
    matvec(&nd.chol, nd.n, nd.n, &z, &mut w);
    w
}

impl Nodes {
    /// The nodes at period 0: `x_0 = chol · z`, node by node.
    fn new(nodes: &[NodePlan], rng: &mut BatchStream) -> Self {
        let zeros = |len: &dyn Fn(&NodePlan) -> usize| -> Vec<Vec<f64>> {
            nodes.iter().map(|nd| vec![0.0; len(nd)]).collect()
        };
        Self {
            x: nodes.iter().map(|nd| noise(nd, rng)).collect(),
            xc: zeros(&|nd| nd.n),
            u: zeros(&|nd| nd.m),
            xs: zeros(&|nd| nd.n),
            tmp: zeros(&|nd| nd.n.max(nd.m)),
            tmp2: zeros(&|nd| nd.n),
            last: vec![-1; nodes.len()],
            bmax: vec![0.0; nodes.len()],
        }
    }
}

/// Where a counted period's statistics go: the batch's units and the
/// segment's sums, one entry per node.
struct Record<'r> {
    unit: &'r mut [NodeStats],
    segments: &'r mut [[f64; 3]],
}

/// Predict, test the trigger and count the delay of every node in period
/// `k` (into `rec` when counted); the nodes with an event go to `pending`,
/// whose length is returned, and `delivered` is cleared.
#[inline]
fn detect_events(
    plan: &RunPlan<'_>,
    st: &mut Nodes,
    k: usize,
    pending: &mut [usize],
    delivered: &mut [bool],
    mut rec: Option<Record<'_>>,
    rng: &mut BatchStream,
) -> usize {
    let mut len = 0;
    for (i, nd) in plan.nodes.iter().enumerate() {
        matvec(&nd.a, nd.n, nd.n, &st.xc[i], &mut st.tmp2[i]);
        matvec(&nd.b, nd.n, nd.m, &st.u[i], &mut st.tmp[i][..nd.n]);
        for r in 0..nd.n {
            st.xs[i][r] = st.tmp2[i][r] + st.tmp[i][r];
        }
        let e2: f64 = st.x[i].iter().zip(&st.xs[i]).map(|(a, b)| (a - b) * (a - b)).sum();
        let d = (k as i64 - st.last[i]) as usize;
        let event = match plan.trigger {
            Trigger::Threshold => {
                let th = &nd.thresholds;
                let t = th[(d - 1).min(th.len() - 1)];
                e2 > t * t
            }
            Trigger::Bernoulli(p) => rng.uniform() < p,
        };
        pending[len] = i;
        len += usize::from(event);
        if let Some(rec) = rec.as_mut() {
            let s = &mut rec.unit[i];
            let bin = (d - 1).min(plan.max_delay - 1);
            s.count[bin] += 1;
            s.events[bin] += u64::from(event);
            s.sum_pred2 += e2;
            rec.segments[i][2] += e2;
            st.bmax[i] = st.bmax[i].max(e2);
        }
        delivered[i] = false;
    }
    len
}

/// Apply the period's deliveries: observer, controller, sums (into `rec`
/// when counted), traces, and the plant's step `x ← A x + B u + chol z`
/// (node by node, `n` normals each).
#[inline]
fn step(
    plan: &RunPlan<'_>,
    st: &mut Nodes,
    k: usize,
    delivered: &[bool],
    mut rec: Option<Record<'_>>,
    traces: &mut [Vec<f64>],
    rng: &mut BatchStream,
) {
    for (i, nd) in plan.nodes.iter().enumerate() {
        if delivered[i] {
            st.xc[i].copy_from_slice(&st.x[i]);
            st.last[i] = k as i64;
        } else {
            let (src, dst) = (&st.xs[i], &mut st.xc[i]);
            dst.copy_from_slice(src);
        }
        matvec(&nd.l, nd.m, nd.n, &st.xc[i], &mut st.u[i]);
        st.u[i].iter_mut().for_each(|v| *v = -*v);
        if let Some(rec) = rec.as_mut() {
            let s = &mut rec.unit[i];
            s.periods += 1;
            s.delivered += u64::from(delivered[i]);
            let s2 = st.x[i].iter().map(|v| v * v).sum::<f64>();
            let e2 = st.x[i].iter().zip(&st.xc[i]).map(|(a, b)| (a - b) * (a - b)).sum::<f64>();
            s.sum_state2 += s2;
            s.sum_est2 += e2;
            rec.segments[i][0] += s2;
            rec.segments[i][1] += e2;
        }
        if i < traces.len() {
            traces[i].push(st.x[i][0]);
        }
        matvec(&nd.a, nd.n, nd.n, &st.x[i], &mut st.tmp2[i]);
        let bu = &mut st.tmp[i][..nd.n];
        matvec(&nd.b, nd.n, nd.m, &st.u[i], bu);
        let w = noise(nd, rng);
        for r in 0..nd.n {
            st.x[i][r] = st.tmp2[i][r] + bu[r] + w[r];
        }
    }
}

/// Offer each node's block maximum to its loop type's top values; with
/// `reset`, start a new block.
fn push_block_maxima(nodes: &[NodePlan], bmax: &mut [f64], tops: &mut [TopK], reset: bool) {
    for (i, b) in bmax.iter_mut().enumerate() {
        let t = &mut tops[nodes[i].ty];
        if *b > t.floor {
            t.push(*b);
        }
        if reset {
            *b = 0.0;
        }
    }
}

/// Run one replication of order-n loops.
pub(super) fn run_vector(plan: &RunPlan<'_>, rng: &mut BatchStream) -> ReplicationOut {
    let m = plan.nodes.len();
    let mut st = Nodes::new(plan.nodes, rng);
    let mut delivered = vec![false; m];
    let mut pending = vec![0usize; m];
    let counted_total = plan.periods - plan.warmup;
    let mut segment = 0usize;
    let mut tracker = RunTracker::new(plan);
    let mut t = Tallies::new(plan);
    for k in 0..plan.periods {
        if plan.stopping(k) {
            break;
        }
        let counted = k >= plan.warmup;
        let batch = if counted { batch_of(plan, k) } else { 0 };
        if counted && (k - plan.warmup).is_multiple_of(BLOCK) && k > plan.warmup {
            push_block_maxima(plan.nodes, &mut st.bmax, &mut t.tops, true);
        }
        while counted
            && segment + 1 < SEGMENTS
            && k - plan.warmup >= segment_start(counted_total, segment + 1)
        {
            segment += 1;
        }
        let (unit, segs) = (&mut t.units[batch], &mut t.segments[segment * m..(segment + 1) * m]);
        let rec = counted.then_some(Record { unit, segments: segs });
        let len = detect_events(plan, &mut st, k, &mut pending, &mut delivered, rec, rng);
        resolve(&mut pending, len, None, &mut delivered, &plan.tables, plan.fixed_delivery, rng);
        tracker.record(k, &pending[..len], &delivered, counted.then(|| t.runs[batch].as_mut_slice()));
        let (unit, segs) = (&mut t.units[batch], &mut t.segments[segment * m..(segment + 1) * m]);
        let rec = counted.then_some(Record { unit, segments: segs });
        step(plan, &mut st, k, &delivered, rec, &mut t.traces, rng);
    }
    push_block_maxima(plan.nodes, &mut st.bmax, &mut t.tops, false);
    t.finish()
}
