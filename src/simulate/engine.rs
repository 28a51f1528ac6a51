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

use etde_kernels::rng::Stream;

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
}

/// Periods per block: the tail-index estimate keeps the largest *block
/// maxima* of `‖x − x̂^s‖²` per node (one running maximum per node, pushed
/// every `BLOCK` periods), which costs one `max` per node-period and
/// de-clusters the bursts Hill's estimator would otherwise count many times.
pub const BLOCK: usize = 16;

/// Equal time segments of the counted periods of every replication (the
/// settling diagnostics compare their means).
pub const SEGMENTS: usize = 8;

/// First counted period (offset from the warm-up) of segment `j` of
/// `counted` periods, `j = 0..=SEGMENTS`.
pub fn segment_start(counted: usize, j: usize) -> usize {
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

/// What one replication returns.
#[derive(Debug, Clone)]
pub struct ReplicationOut {
    /// `[batch][node]`.
    pub units: Vec<Vec<NodeStats>>,
    /// `[trace][period]`, first state component.
    pub traces: Vec<Vec<f64>>,
    /// `[segment * M + node]`: `[Σ‖x‖², Σ‖x − x̂^c‖², Σ‖x − x̂^s‖²]` over
    /// each of the [`SEGMENTS`] time segments.
    pub segments: Vec<[f64; 3]>,
    /// Per loop type, the largest `‖x − x̂^s‖²` of the counted periods.
    pub tops: Vec<Vec<f64>>,
}

fn type_count(plan: &RunPlan<'_>) -> usize {
    plan.nodes.iter().map(|n| n.ty + 1).max().unwrap_or(0)
}

/// The outcome of one CSMA period for `k` pending nodes. The persistence is
/// common to all nodes, so the winner of each successful attempt is uniform
/// among the pending nodes and the delivered set, given its size `S`, is a
/// uniformly random subset of the pending ones. `P(S = j | k)` follows from
/// a dynamic program over the attempts (an attempt with `c` pending succeeds
/// with `c pα (1 − pα)^{c−1}` and removes one). One uniform then draws `S`
/// and `S` more pick the subset: exactly the protocol's distribution.
///
/// The tables take `O(M²)` memory; above [`SUBSET_TABLE_MAX_NODES`] nodes
/// each attempt is drawn on its own instead (one uniform decides nobody /
/// which single sender / collision), which is the same distribution.
#[derive(Debug, Clone, Default)]
pub struct AttemptTables {
    /// `cdf[k][j] = P(S ≤ j | k pending)` (empty when per-attempt).
    cdf: Vec<Vec<f64>>,
    /// Per attempt `r` and `k`: `[P(no sender), P(≤ 1 sender), k / P(one sender)]`.
    attempts: Vec<Vec<[f64; 3]>>,
}

/// Largest network that uses the subset tables.
pub const SUBSET_TABLE_MAX_NODES: usize = 1024;

impl AttemptTables {
    /// Tables for up to `nodes` pending nodes.
    pub fn new(persistence: &[f64], nodes: usize) -> Self {
        if nodes > SUBSET_TABLE_MAX_NODES {
            let attempts = persistence
                .iter()
                .map(|&pa| {
                    (0..=nodes)
                        .map(|k| {
                            let p0 = (1.0 - pa).powi(k as i32);
                            let p1 = if k == 0 { 0.0 } else { k as f64 * pa * (1.0 - pa).powi(k as i32 - 1) };
                            [p0, p0 + p1, if p1 > 0.0 { k as f64 / p1 } else { 0.0 }]
                        })
                        .collect()
                })
                .collect();
            return Self { cdf: Vec::new(), attempts };
        }
        let cdf = (0..=nodes)
            .map(|k| {
                // dist[c] = P(c still pending) after the attempts so far.
                let mut dist = vec![0.0; k + 1];
                dist[k] = 1.0;
                for &pa in persistence {
                    let mut next = vec![0.0; k + 1];
                    for (c, &w) in dist.iter().enumerate() {
                        if w == 0.0 {
                            continue;
                        }
                        let win = if c == 0 { 0.0 } else { c as f64 * pa * (1.0 - pa).powi(c as i32 - 1) };
                        next[c] += w * (1.0 - win);
                        if c > 0 {
                            next[c - 1] += w * win;
                        }
                    }
                    dist = next;
                }
                // S = k − c.
                let mut acc = 0.0;
                let mut out: Vec<f64> = (0..=k)
                    .map(|j| {
                        acc += dist[k - j];
                        acc
                    })
                    .collect();
                if let Some(last) = out.last_mut() {
                    *last = f64::INFINITY; // guard against rounding
                }
                out
            })
            .collect();
        Self { cdf, attempts: Vec::new() }
    }

    /// `P(S = j | k pending)`, `j = 0..=k` (subset tables only).
    pub fn delivered_count_distribution(&self, k: usize) -> Option<Vec<f64>> {
        let c = self.cdf.get(k)?;
        let mut prev = 0.0;
        Some(
            c.iter()
                .map(|&v| {
                    let v = if v.is_finite() { v } else { 1.0 };
                    let p = v - prev;
                    prev = v;
                    p
                })
                .collect(),
        )
    }
}

/// Resolve one period: `pending[..len]` are the nodes with an event.
#[inline]
fn resolve(
    pending: &mut [usize],
    len: usize,
    delivered: &mut [bool],
    tables: &AttemptTables,
    fixed: Option<f64>,
    rng: &mut Stream,
) {
    if len == 0 {
        return;
    }
    if let Some(s) = fixed {
        for &i in &pending[..len] {
            if rng.uniform() < s {
                delivered[i] = true;
            }
        }
        return;
    }
    if tables.cdf.is_empty() {
        resolve_attempts(pending, len, delivered, tables, rng);
        return;
    }
    let cdf = &tables.cdf[len];
    let u = rng.uniform();
    let mut count = 0;
    while u >= cdf[count] {
        count += 1;
    }
    for t in 0..count {
        let pick = t + ((rng.uniform() * (len - t) as f64) as usize).min(len - t - 1);
        pending.swap(t, pick);
        delivered[pending[t]] = true;
    }
}

fn resolve_attempts(
    pending: &mut [usize],
    mut len: usize,
    delivered: &mut [bool],
    tables: &AttemptTables,
    rng: &mut Stream,
) {
    for row in &tables.attempts {
        if len == 0 {
            break;
        }
        let [p0, p01, scale] = row[len];
        let u = rng.uniform();
        if u >= p0 && u < p01 {
            let which = (((u - p0) * scale) as usize).min(len - 1);
            delivered[pending[which]] = true;
            pending[which] = pending[len - 1];
            len -= 1;
        }
    }
}

/// Run one replication with its own stream.
pub fn run(plan: &RunPlan<'_>, rng: &mut Stream) -> ReplicationOut {
    let tables = AttemptTables::new(plan.persistence, plan.nodes.len());
    let plan = &RunPlan { tables, ..plan.clone() };
    if plan.nodes.iter().all(|n| n.n == 1 && n.m == 1) {
        run_scalar(plan, rng)
    } else {
        run_vector(plan, rng)
    }
}

fn new_units(plan: &RunPlan<'_>) -> Vec<Vec<NodeStats>> {
    let blank =
        NodeStats { count: vec![0; plan.max_delay], events: vec![0; plan.max_delay], ..Default::default() };
    vec![vec![blank; plan.nodes.len()]; plan.batches]
}

fn batch_of(plan: &RunPlan<'_>, k: usize) -> usize {
    let counted = plan.periods - plan.warmup;
    ((k - plan.warmup) * plan.batches / counted).min(plan.batches - 1)
}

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

fn run_scalar(plan: &RunPlan<'_>, rng: &mut Stream) -> ReplicationOut {
    let m = plan.nodes.len();
    let mut nodes: Vec<Scalar<'_>> = plan
        .nodes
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
        .collect();
    let mut pending = vec![0usize; m];
    let mut delivered = vec![false; m];
    let mut units = new_units(plan);
    let mut traces = vec![Vec::with_capacity(plan.periods); plan.traces];
    let bins = plan.max_delay;
    let top = bins - 1;
    let counted_total = plan.periods - plan.warmup;
    let types: Vec<usize> = plan.nodes.iter().map(|n| n.ty).collect();
    let mut tops: Vec<TopK> = (0..type_count(plan)).map(|_| TopK::new(plan.top_k)).collect();
    let mut segments = vec![[0.0; 3]; SEGMENTS * m];
    let mut batch = 0usize;
    let mut segment = 0usize;
    let mut next_batch_at = plan.warmup + counted_total.div_ceil(plan.batches).max(1);
    let mut next_segment_at = plan.warmup + segment_start(counted_total, 1).max(1);
    // Delay histograms in flat arrays (node-major), flushed per batch.
    let mut cnt = vec![0u64; m * bins];
    let mut evt = vec![0u64; m * bins];
    let flush = |units: &mut [Vec<NodeStats>],
                 batch: usize,
                 segs: &mut [[f64; 3]],
                 nodes: &mut [Scalar<'_>],
                 cnt: &mut [u64],
                 evt: &mut [u64]| {
        for (seg, nd) in segs.iter_mut().zip(nodes.iter()) {
            seg[0] += nd.state2;
            seg[1] += nd.est2;
            seg[2] += nd.pred2;
        }
        for (i, (st, nd)) in units[batch].iter_mut().zip(nodes.iter_mut()).enumerate() {
            for d in 0..bins {
                st.count[d] += cnt[i * bins + d];
                st.events[d] += evt[i * bins + d];
            }
            st.periods += nd.periods;
            st.delivered += nd.deliveries;
            st.sum_state2 += nd.state2;
            st.sum_est2 += nd.est2;
            st.sum_pred2 += nd.pred2;
            (nd.periods, nd.deliveries, nd.state2, nd.est2, nd.pred2) = (0, 0, 0.0, 0.0, 0.0);
        }
        cnt.iter_mut().for_each(|v| *v = 0);
        evt.iter_mut().for_each(|v| *v = 0);
    };
    for k in 0..plan.periods {
        let counted = k >= plan.warmup;
        if k == plan.warmup {
            // Drop what the warm-up accumulated.
            for nd in nodes.iter_mut() {
                (nd.periods, nd.deliveries, nd.state2, nd.est2, nd.pred2, nd.bmax) =
                    (0, 0, 0.0, 0.0, 0.0, 0.0);
            }
            cnt.iter_mut().for_each(|v| *v = 0);
            evt.iter_mut().for_each(|v| *v = 0);
        }
        if counted && k >= next_batch_at.min(next_segment_at) {
            let segs = &mut segments[segment * m..(segment + 1) * m];
            flush(&mut units, batch, segs, &mut nodes, &mut cnt, &mut evt);
            if k >= next_batch_at {
                batch += 1;
                next_batch_at = if batch + 1 < plan.batches {
                    plan.warmup + ((batch + 1) * counted_total).div_ceil(plan.batches)
                } else {
                    usize::MAX
                };
            }
            if k >= next_segment_at {
                segment += 1;
                next_segment_at = if segment + 1 < SEGMENTS {
                    plan.warmup + segment_start(counted_total, segment + 1)
                } else {
                    usize::MAX
                };
            }
        }
        let mut len = 0;
        for (i, ((nd, c), e_)) in
            nodes.iter_mut().zip(cnt.chunks_exact_mut(bins)).zip(evt.chunks_exact_mut(bins)).enumerate()
        {
            nd.xs = nd.a * nd.xc + nd.b * nd.u;
            let e = nd.x - nd.xs;
            let d = (k as i64 - nd.last) as usize;
            let event = match plan.trigger {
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
        if (k + 1 - plan.warmup.min(k + 1)).is_multiple_of(BLOCK) || k + 1 == plan.periods {
            for (nd, &ty) in nodes.iter_mut().zip(&types) {
                let t = &mut tops[ty];
                if counted && nd.bmax > t.floor {
                    t.push(nd.bmax);
                }
                nd.bmax = 0.0;
            }
        }
        delivered.iter_mut().for_each(|v| *v = false);
        resolve(&mut pending, len, &mut delivered, &plan.tables, plan.fixed_delivery, rng);
        for (i, (nd, &got)) in nodes.iter_mut().zip(&delivered).enumerate() {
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
            if i < plan.traces {
                traces[i].push(nd.x);
            }
            nd.x = nd.a * nd.x + nd.b * nd.u + nd.sig * rng.normal();
        }
    }
    let segs = &mut segments[segment * m..(segment + 1) * m];
    flush(&mut units, batch, segs, &mut nodes, &mut cnt, &mut evt);
    ReplicationOut { units, traces, segments, tops: tops.iter().map(TopK::values).collect() }
}

fn matvec(mat: &[f64], rows: usize, cols: usize, v: &[f64], out: &mut [f64]) {
    for r in 0..rows {
        out[r] = mat[r * cols..(r + 1) * cols].iter().zip(v).map(|(a, b)| a * b).sum();
    }
}

fn run_vector(plan: &RunPlan<'_>, rng: &mut Stream) -> ReplicationOut {
    let nodes = plan.nodes;
    let m = nodes.len();
    let mut x: Vec<Vec<f64>> = nodes
        .iter()
        .map(|nd| {
            let z: Vec<f64> = (0..nd.n).map(|_| rng.normal()).collect();
            let mut w = vec![0.0; nd.n];
            matvec(&nd.chol, nd.n, nd.n, &z, &mut w);
            w
        })
        .collect();
    let mut xc: Vec<Vec<f64>> = nodes.iter().map(|nd| vec![0.0; nd.n]).collect();
    let mut u: Vec<Vec<f64>> = nodes.iter().map(|nd| vec![0.0; nd.m]).collect();
    let mut xs: Vec<Vec<f64>> = nodes.iter().map(|nd| vec![0.0; nd.n]).collect();
    let mut tmp: Vec<Vec<f64>> = nodes.iter().map(|nd| vec![0.0; nd.n.max(nd.m)]).collect();
    let mut tmp2: Vec<Vec<f64>> = nodes.iter().map(|nd| vec![0.0; nd.n]).collect();
    let mut last = vec![-1i64; m];
    let mut delivered = vec![false; m];
    let mut pending = vec![0usize; m];
    let mut units = new_units(plan);
    let mut traces = vec![Vec::with_capacity(plan.periods); plan.traces];
    let mut tops: Vec<TopK> = (0..type_count(plan)).map(|_| TopK::new(plan.top_k)).collect();
    let mut segments = vec![[0.0; 3]; SEGMENTS * m];
    let counted_total = plan.periods - plan.warmup;
    let mut segment = 0usize;
    let mut bmax = vec![0.0f64; m];
    for k in 0..plan.periods {
        let counted = k >= plan.warmup;
        let batch = if counted { batch_of(plan, k) } else { 0 };
        if counted && (k - plan.warmup).is_multiple_of(BLOCK) && k > plan.warmup {
            for (i, b) in bmax.iter_mut().enumerate() {
                let t = &mut tops[nodes[i].ty];
                if *b > t.floor {
                    t.push(*b);
                }
                *b = 0.0;
            }
        }
        while counted
            && segment + 1 < SEGMENTS
            && k - plan.warmup >= segment_start(counted_total, segment + 1)
        {
            segment += 1;
        }
        let mut len = 0;
        for i in 0..m {
            let nd = &nodes[i];
            matvec(&nd.a, nd.n, nd.n, &xc[i], &mut tmp2[i]);
            matvec(&nd.b, nd.n, nd.m, &u[i], &mut tmp[i][..nd.n]);
            for r in 0..nd.n {
                xs[i][r] = tmp2[i][r] + tmp[i][r];
            }
            let e2: f64 = x[i].iter().zip(&xs[i]).map(|(a, b)| (a - b) * (a - b)).sum();
            let d = (k as i64 - last[i]) as usize;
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
            if counted {
                let st = &mut units[batch][i];
                let bin = (d - 1).min(plan.max_delay - 1);
                st.count[bin] += 1;
                st.events[bin] += u64::from(event);
                st.sum_pred2 += e2;
                segments[segment * m + i][2] += e2;
                bmax[i] = bmax[i].max(e2);
            }
            delivered[i] = false;
        }
        resolve(&mut pending, len, &mut delivered, &plan.tables, plan.fixed_delivery, rng);
        for i in 0..m {
            let nd = &nodes[i];
            if delivered[i] {
                xc[i].copy_from_slice(&x[i]);
                last[i] = k as i64;
            } else {
                let (src, dst) = (&xs[i], &mut xc[i]);
                dst.copy_from_slice(src);
            }
            matvec(&nd.l, nd.m, nd.n, &xc[i], &mut u[i]);
            u[i].iter_mut().for_each(|v| *v = -*v);
            if counted {
                let st = &mut units[batch][i];
                st.periods += 1;
                st.delivered += u64::from(delivered[i]);
                let s2 = x[i].iter().map(|v| v * v).sum::<f64>();
                let e2 = x[i].iter().zip(&xc[i]).map(|(a, b)| (a - b) * (a - b)).sum::<f64>();
                st.sum_state2 += s2;
                st.sum_est2 += e2;
                segments[segment * m + i][0] += s2;
                segments[segment * m + i][1] += e2;
            }
            if i < plan.traces {
                traces[i].push(x[i][0]);
            }
            // x ← A x + B u + chol z
            matvec(&nd.a, nd.n, nd.n, &x[i], &mut tmp2[i]);
            let mut bu = vec![0.0; nd.n];
            matvec(&nd.b, nd.n, nd.m, &u[i], &mut bu);
            let z: Vec<f64> = (0..nd.n).map(|_| rng.normal()).collect();
            let mut w = vec![0.0; nd.n];
            matvec(&nd.chol, nd.n, nd.n, &z, &mut w);
            for r in 0..nd.n {
                x[i][r] = tmp2[i][r] + bu[r] + w[r];
            }
        }
    }
    for (i, b) in bmax.iter().enumerate() {
        let t = &mut tops[nodes[i].ty];
        if *b > t.floor {
            t.push(*b);
        }
    }
    ReplicationOut { units, traces, segments, tops: tops.iter().map(TopK::values).collect() }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::network::exact;

    #[test]
    fn subset_tables_match_the_exact_intra_period_model() {
        // With k pending nodes (all others certain to have an event), the
        // tagged node's delivery probability is E[S]/k; the exact model's DP
        // with τ = 1 for every node gives the same number.
        let pa = [0.4, 0.55, 0.3, 0.4];
        let t = AttemptTables::new(&pa, 8);
        for k in 1..=8 {
            let dist = t.delivered_count_distribution(k).unwrap();
            assert!((dist.iter().sum::<f64>() - 1.0).abs() < 1e-14);
            let es: f64 = dist.iter().enumerate().map(|(j, p)| j as f64 * p).sum();
            let s = exact::state(&pa, &vec![1.0; k]).delivery[0];
            assert!((es / k as f64 - s).abs() < 1e-14, "k = {k}: {} vs {s}", es / k as f64);
        }
    }
}
