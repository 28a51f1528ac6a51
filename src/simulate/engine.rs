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

use super::rng::Stream;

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
}

/// What one replication returns.
#[derive(Debug, Clone)]
pub struct ReplicationOut {
    /// `[batch][node]`.
    pub units: Vec<Vec<NodeStats>>,
    /// `[trace][period]`, first state component.
    pub traces: Vec<Vec<f64>>,
}

/// Per attempt `r` and pending count `k`: `P(no sender)` and
/// `P(at most one sender)`, so one uniform decides an attempt exactly
/// (nobody / which single sender, uniformly among the pending / collision).
#[derive(Debug, Clone, Default)]
pub struct AttemptTables {
    idle: Vec<Vec<f64>>,
    at_most_one: Vec<Vec<f64>>,
    /// `k / P(exactly one sender)`: maps the uniform to the sender's slot.
    scale: Vec<Vec<f64>>,
}

impl AttemptTables {
    /// Tables for up to `nodes` pending nodes.
    pub fn new(persistence: &[f64], nodes: usize) -> Self {
        let mut idle = Vec::with_capacity(persistence.len());
        let mut at_most_one = Vec::with_capacity(persistence.len());
        let mut scale = Vec::with_capacity(persistence.len());
        for &pa in persistence {
            let p0: Vec<f64> = (0..=nodes).map(|k| (1.0 - pa).powi(k as i32)).collect();
            let p1: Vec<f64> = (0..=nodes)
                .map(|k| if k == 0 { 0.0 } else { k as f64 * pa * (1.0 - pa).powi(k as i32 - 1) })
                .collect();
            at_most_one.push(p0.iter().zip(&p1).map(|(a, b)| a + b).collect());
            scale.push(
                p1.iter().enumerate().map(|(k, &p)| if p > 0.0 { k as f64 / p } else { 0.0 }).collect(),
            );
            idle.push(p0);
        }
        Self { idle, at_most_one, scale }
    }
}

#[inline]
fn resolve(pending: &mut Vec<usize>, delivered: &mut [bool], tables: &AttemptTables, rng: &mut Stream) {
    for ((p0, p01), sc) in tables.idle.iter().zip(&tables.at_most_one).zip(&tables.scale) {
        let k = pending.len();
        if k == 0 {
            break;
        }
        let u = rng.uniform();
        if u >= p0[k] && u < p01[k] {
            let which = ((u - p0[k]) * sc[k]) as usize;
            let node = pending.swap_remove(which.min(k - 1));
            delivered[node] = true;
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

fn run_scalar(plan: &RunPlan<'_>, rng: &mut Stream) -> ReplicationOut {
    let m = plan.nodes.len();
    let a: Vec<f64> = plan.nodes.iter().map(|n| n.a[0]).collect();
    let b: Vec<f64> = plan.nodes.iter().map(|n| n.b[0]).collect();
    let sig: Vec<f64> = plan.nodes.iter().map(|n| n.chol[0]).collect();
    let l: Vec<f64> = plan.nodes.iter().map(|n| n.l[0]).collect();
    let th: Vec<&[f64]> = plan.nodes.iter().map(|n| n.thresholds.as_slice()).collect();
    let mut x: Vec<f64> = sig.iter().map(|s| s * rng.normal()).collect();
    let mut xc = vec![0.0; m];
    let mut u = vec![0.0; m];
    let mut xs = vec![0.0; m];
    let mut last = vec![-1i64; m];
    let mut delivered = vec![false; m];
    let mut pending = Vec::with_capacity(m);
    let mut units = new_units(plan);
    let mut traces = vec![Vec::with_capacity(plan.periods); plan.traces];
    let top = plan.max_delay - 1;
    for k in 0..plan.periods {
        let counted = k >= plan.warmup;
        let batch = if counted { batch_of(plan, k) } else { 0 };
        pending.clear();
        for i in 0..m {
            xs[i] = a[i] * xc[i] + b[i] * u[i];
            let e = x[i] - xs[i];
            let d = (k as i64 - last[i]) as usize;
            let event = match plan.trigger {
                Trigger::Threshold => {
                    let t = th[i];
                    e.abs() > t[(d - 1).min(t.len() - 1)]
                }
                Trigger::Bernoulli(p) => rng.uniform() < p,
            };
            if event {
                pending.push(i);
            }
            if counted {
                let st = &mut units[batch][i];
                let bin = (d - 1).min(top);
                st.count[bin] += 1;
                st.events[bin] += u64::from(event);
                st.sum_pred2 += e * e;
            }
            delivered[i] = false;
        }
        resolve(&mut pending, &mut delivered, &plan.tables, rng);
        for i in 0..m {
            let got = delivered[i];
            // Branch-free selects: delivery is a coin flip for the predictor.
            xc[i] = if got { x[i] } else { xs[i] };
            last[i] = if got { k as i64 } else { last[i] };
            u[i] = -l[i] * xc[i];
            if counted {
                let st = &mut units[batch][i];
                st.periods += 1;
                st.delivered += u64::from(got);
                st.sum_state2 += x[i] * x[i];
                let est = x[i] - xc[i];
                st.sum_est2 += est * est;
            }
            if i < plan.traces {
                traces[i].push(x[i]);
            }
            x[i] = a[i] * x[i] + b[i] * u[i] + sig[i] * rng.normal();
        }
    }
    ReplicationOut { units, traces }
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
    let mut pending = Vec::with_capacity(m);
    let mut units = new_units(plan);
    let mut traces = vec![Vec::with_capacity(plan.periods); plan.traces];
    for k in 0..plan.periods {
        let counted = k >= plan.warmup;
        let batch = if counted { batch_of(plan, k) } else { 0 };
        pending.clear();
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
            if event {
                pending.push(i);
            }
            if counted {
                let st = &mut units[batch][i];
                let bin = (d - 1).min(plan.max_delay - 1);
                st.count[bin] += 1;
                st.events[bin] += u64::from(event);
                st.sum_pred2 += e2;
            }
            delivered[i] = false;
        }
        resolve(&mut pending, &mut delivered, &plan.tables, rng);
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
                st.sum_state2 += x[i].iter().map(|v| v * v).sum::<f64>();
                st.sum_est2 += x[i].iter().zip(&xc[i]).map(|(a, b)| (a - b) * (a - b)).sum::<f64>();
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
    ReplicationOut { units, traces }
}
