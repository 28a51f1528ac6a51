//! The simulation driver: plans, replications in parallel (one jump stream
//! each, so results do not depend on the thread count), and statistics with
//! standard errors.

use super::dare::lq_gain;
use super::engine::{run, NodePlan, NodeStats, RunPlan, Trigger, SEGMENTS};
use super::settling::{self, MomentSettling, TailIndex};
use super::spec::{SimTrigger, SimulateSpec};
use crate::error::EtdeError;
use crate::par::Par;
use crate::progress::Progress;
use etde_kernels::rng::BatchSeed;

pub use super::estimate::{ratio, Estimate};

/// Per loop type statistics.
#[derive(Debug, Clone)]
pub struct TypeStats {
    /// Reliability (deliveries per period) pooled over the type's nodes.
    pub reliability: Estimate,
    /// `p_γ,d` per delay bin `d = 1..=max_delay` (last bin pools larger d).
    pub p_event: Vec<Estimate>,
    /// Periods counted at each delay.
    pub count: Vec<u64>,
    /// Fraction of periods at each delay.
    pub delay_distribution: Vec<f64>,
    /// `E‖x‖²`.
    pub state2: Estimate,
    /// `E‖x − x̂^c‖²`.
    pub est2: Estimate,
    /// `E‖x − x̂^s‖²`.
    pub pred2: Estimate,
    /// Whether the three moments settled, with the diagnostics.
    pub settling: TypeSettling,
    /// `ŝ_k`: the delivery of an event after `k` consecutive failed
    /// periods, `k = 0..RUN_BINS` (the last pools longer runs).
    pub delivery_by_run: Vec<Estimate>,
    /// Events counted at each run length.
    pub events_by_run: Vec<u64>,
    /// The decay rate of failure runs and the tail index it implies.
    pub failure_run_rate: Option<super::runs::RunRate>,
}

/// The settling diagnostics of a loop type's moments.
#[derive(Debug, Clone, PartialEq)]
pub struct TypeSettling {
    /// Tail index of `‖x − x̂^s‖` (shared by the three moments: the state
    /// and the estimation error inherit the predicted error's tail).
    pub tail: Option<TailIndex>,
    /// `E‖x‖²`.
    pub state2: MomentSettling,
    /// `E‖x − x̂^c‖²`.
    pub est2: MomentSettling,
    /// `E‖x − x̂^s‖²`.
    pub pred2: MomentSettling,
}

impl TypeSettling {
    /// Whether all three moments settled.
    pub fn all_settled(&self) -> bool {
        self.state2.settled && self.est2.settled && self.pred2.settled
    }
}

/// Everything `simulate` measures.
#[derive(Debug, Clone)]
pub struct SimResult {
    /// Node plans (thresholds and gains used).
    pub nodes: Vec<NodePlan>,
    /// Per node reliability.
    pub node_reliability: Vec<Estimate>,
    /// Per loop type.
    pub types: Vec<TypeStats>,
    /// `[trace][period]` of replication 0.
    pub traces: Vec<Vec<f64>>,
    /// Node-periods simulated (all replications, warm-up included).
    pub node_periods: u64,
    /// Units used for standard errors and their kind.
    pub units: usize,
    /// `"replications"` or `"batches"`.
    pub unit_kind: &'static str,
}

/// The moments, their standard errors, the settling figures and the traces
/// must be numbers: a state (or a sum of its squares) beyond the f64 range
/// is an error, not an `inf` or a `NaN` stored with exit 0. (Run after the
/// caller's check of the moments' values, which says "diverges".)
pub(crate) fn check_finite(result: &SimResult) -> Result<(), EtdeError> {
    let (types, traces, units) = (&result.types, &result.traces, result.units);
    let fail = |what: String| {
        EtdeError::Numerics(format!(
            "the simulation overflowed: {what} is not a finite number (the state or the sums of its squares \
             exceed the f64 range, about 1.8e308); rescale the job's units (a smaller noise_cov, e.g. 1), \
             or check that the closed loop is stable"
        ))
    };
    for (k, ty) in types.iter().enumerate() {
        for (name, e) in
            [("E||x||^2", &ty.state2), ("E||x - x_hat||^2", &ty.est2), ("E||x - x_hat^s||^2", &ty.pred2)]
        {
            if !e.value.is_finite() {
                return Err(fail(format!("{name} of loop type {}", k + 1)));
            }
            if units >= 2 && !e.se.is_finite() {
                return Err(fail(format!("the standard error of {name} of loop type {}", k + 1)));
            }
        }
        for (name, m) in [
            ("E||x||^2", &ty.settling.state2),
            ("E||x - x_hat||^2", &ty.settling.est2),
            ("E||x - x_hat^s||^2", &ty.settling.pred2),
        ] {
            if m.running_mean.iter().chain([&m.half_ratio_se]).any(|x| x.is_infinite()) {
                return Err(fail(format!("the settling check of {name} of loop type {}", k + 1)));
            }
        }
    }
    if traces.iter().flatten().any(|x| !x.is_finite()) {
        return Err(fail("a stored state trace".into()));
    }
    Ok(())
}

/// Build the node plans: gains from the DARE unless given.
pub fn plans(job: &SimulateSpec, thresholds: &[Vec<f64>]) -> Result<Vec<NodePlan>, EtdeError> {
    let mut out = Vec::new();
    for (ty, lp) in job.loops.iter().enumerate() {
        let l = match &lp.gain {
            Some(l) => l.clone(),
            None => lq_gain(&lp.a, &lp.b, &lp.q, &lp.r)?.1,
        };
        let chol = lp
            .noise_cov
            .clone()
            .cholesky()
            .ok_or_else(|| EtdeError::Numerics("noise_cov not positive definite".into()))?
            .l();
        let flat = |m: &nalgebra::DMatrix<f64>| -> Vec<f64> {
            (0..m.nrows()).flat_map(|i| (0..m.ncols()).map(move |j| m[(i, j)])).collect()
        };
        let th = match job.trigger {
            SimTrigger::Threshold => thresholds.get(ty).cloned().ok_or_else(|| EtdeError::Missing {
                key: "thresholds".into(),
                why: format!("no thresholds for loop type {}", ty + 1),
            })?,
            SimTrigger::Bernoulli(_) => vec![f64::INFINITY],
        };
        if th.is_empty() {
            return Err(EtdeError::Missing { key: "thresholds".into(), why: "empty threshold list".into() });
        }
        for _ in 0..lp.count {
            out.push(NodePlan {
                ty,
                n: lp.a.nrows(),
                m: lp.b.ncols(),
                a: flat(&lp.a),
                b: flat(&lp.b),
                chol: flat(&chol),
                l: flat(&l),
                thresholds: th.clone(),
            });
        }
    }
    Ok(out)
}

/// Run all replications and reduce, with the settling diagnostics.
pub fn simulate(
    job: &SimulateSpec,
    thresholds: &[Vec<f64>],
    par: Par,
    progress: &Progress,
) -> Result<SimResult, EtdeError> {
    simulate_with_diagnostics(job, thresholds, par, progress, true)
}

/// [`simulate`], with the settling diagnostics switched off when
/// `diagnostics` is false (no top values kept, no tail index: every moment
/// is then reported as settled). For measuring the diagnostics' cost;
/// every command runs them.
pub fn simulate_with_diagnostics(
    job: &SimulateSpec,
    thresholds: &[Vec<f64>],
    par: Par,
    progress: &Progress,
    diagnostics: bool,
) -> Result<SimResult, EtdeError> {
    let nodes = plans(job, thresholds)?;
    let batches = if job.replications >= 8 { 1 } else { 16.min(job.periods - job.warmup).max(1) };
    let plan = RunPlan {
        nodes: &nodes,
        persistence: &job.persistence,
        periods: job.periods,
        warmup: job.warmup,
        batches,
        max_delay: job.max_delay,
        trigger: match job.trigger {
            SimTrigger::Threshold => Trigger::Threshold,
            SimTrigger::Bernoulli(p) => Trigger::Bernoulli(p),
        },
        traces: job.traces,
        tables: Default::default(),
        fixed_delivery: job.fixed_delivery,
        top_k: if diagnostics { settling::TOP_K } else { 0 },
        stop: progress.stop_flag(),
    };
    let reps = replicate(&plan, &BatchSeed::sequence(job.seed, job.replications), par, progress);
    progress.check()?;
    let pooled = pool(reps);
    let m = nodes.len();
    let sizes =
        Sizes { max_delay: job.max_delay, counted: job.periods - job.warmup, replications: job.replications };
    let types = (0..job.loops.len())
        .map(|ty| {
            let members: Vec<usize> = (0..m).filter(|&i| nodes[i].ty == ty).collect();
            let rho = crate::engine::vector::spectral_radius(&job.loops[ty].a);
            type_stats(&TypeView { pooled: &pooled, members, nodes: m, ty, rho }, sizes, diagnostics)
        })
        .collect();
    Ok(SimResult {
        node_reliability: node_reliability(&pooled.units, m),
        nodes,
        types,
        traces: pooled.traces,
        node_periods: (m * job.periods * job.replications) as u64,
        units: pooled.units.len(),
        unit_kind: if batches == 1 { "replications" } else { "batches" },
    })
}

/// Run one replication per stream, in parallel; replication 0 keeps the
/// plan's traces, the others none.
fn replicate(
    plan: &RunPlan<'_>,
    streams: &[BatchSeed],
    par: Par,
    progress: &Progress,
) -> Vec<super::engine::ReplicationOut> {
    let done = std::sync::atomic::AtomicUsize::new(0);
    let n = streams.len();
    par.map_indexed(streams.len(), |rep| {
        let plan = RunPlan { traces: if rep == 0 { plan.traces } else { 0 }, ..plan.clone() };
        let mut rng = streams[rep].stream();
        let out = run(&plan, &mut rng);
        progress.item(
            "simulate",
            "replications",
            done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
            n,
        );
        out
    })
}

/// The replications' outputs, pooled.
struct Pooled {
    /// Replication 0's traces.
    traces: Vec<Vec<f64>>,
    /// Every replication's units, `[unit][node]`.
    units: Vec<Vec<NodeStats>>,
    /// `[replication][segment * M + node]`.
    segments: Vec<Vec<[f64; 3]>>,
    /// `[replication][type]`: the largest block maxima.
    tops: Vec<Vec<Vec<f64>>>,
    /// `[unit][type]`: events and deliveries by failure-run length.
    runs: Vec<Vec<super::engine::RunCounts>>,
}

/// Pool the replications' outputs in replication order.
fn pool(reps: Vec<super::engine::ReplicationOut>) -> Pooled {
    let mut pooled = Pooled {
        traces: Vec::new(),
        units: Vec::new(),
        segments: Vec::with_capacity(reps.len()),
        tops: Vec::with_capacity(reps.len()),
        runs: Vec::new(),
    };
    for (i, r) in reps.into_iter().enumerate() {
        if i == 0 {
            pooled.traces = r.traces;
        }
        pooled.units.extend(r.units);
        pooled.segments.push(r.segments);
        pooled.tops.push(r.tops);
        pooled.runs.extend(r.runs);
    }
    pooled
}

/// Each node's reliability over the units.
fn node_reliability(units: &[Vec<NodeStats>], nodes: usize) -> Vec<Estimate> {
    (0..nodes)
        .map(|i| {
            let num: Vec<f64> = units.iter().map(|u| u[i].delivered as f64).collect();
            let den: Vec<f64> = units.iter().map(|u| u[i].periods as f64).collect();
            ratio(&num, &den)
        })
        .collect()
}

/// The run's sizes the reduction needs.
#[derive(Debug, Clone, Copy)]
struct Sizes {
    /// Delay bins.
    max_delay: usize,
    /// Counted periods per replication.
    counted: usize,
    /// Replications.
    replications: usize,
}

/// The pooled outputs seen from one loop type.
struct TypeView<'a> {
    pooled: &'a Pooled,
    /// The type's nodes.
    members: Vec<usize>,
    /// All nodes, `M`.
    nodes: usize,
    /// The type.
    ty: usize,
    /// `ρ(A)` of the type.
    rho: f64,
}

impl TypeView<'_> {
    /// `Σ_{members} f` per unit.
    fn per_unit(&self, f: &dyn Fn(&NodeStats) -> f64) -> Vec<f64> {
        self.pooled.units.iter().map(|u| self.members.iter().map(|&i| f(&u[i])).sum()).collect()
    }

    /// Moment `q` summed over the members, per replication and segment.
    fn segments(&self, q: usize) -> Vec<[f64; SEGMENTS]> {
        let m = self.nodes;
        self.pooled
            .segments
            .iter()
            .map(|seg| std::array::from_fn(|j| self.members.iter().map(|&i| seg[j * m + i][q]).sum()))
            .collect()
    }
}

/// One loop type's statistics.
fn type_stats(view: &TypeView<'_>, sizes: Sizes, diagnostics: bool) -> TypeStats {
    let periods = view.per_unit(&|s| s.periods as f64);
    let reliability = ratio(&view.per_unit(&|s| s.delivered as f64), &periods);
    let mut p_event = Vec::with_capacity(sizes.max_delay);
    let mut count = Vec::with_capacity(sizes.max_delay);
    for d in 0..sizes.max_delay {
        let c = view.per_unit(&|s| s.count[d] as f64);
        p_event.push(ratio(&view.per_unit(&|s| s.events[d] as f64), &c));
        count.push(c.iter().sum::<f64>() as u64);
    }
    let total: u64 = count.iter().sum();
    let delay_distribution = count.iter().map(|&c| c as f64 / total.max(1) as f64).collect();
    let units: Vec<&super::engine::RunCounts> =
        view.pooled.runs.iter().filter_map(|u| u.get(view.ty)).collect();
    let events_by_run =
        (0..super::engine::RUN_BINS).map(|k| units.iter().map(|u| u.attempts[k]).sum()).collect();
    TypeStats {
        delivery_by_run: super::runs::delivery_by_run(&units),
        events_by_run,
        failure_run_rate: super::runs::failure_run_rate(&units, view.rho),
        settling: type_settling(view, sizes, diagnostics),
        reliability,
        p_event,
        count,
        delay_distribution,
        state2: ratio(&view.per_unit(&|s| s.sum_state2), &periods),
        est2: ratio(&view.per_unit(&|s| s.sum_est2), &periods),
        pred2: ratio(&view.per_unit(&|s| s.sum_pred2), &periods),
    }
}

/// One loop type's settling diagnostics (every moment "not judged"
/// without `diagnostics`).
fn type_settling(view: &TypeView<'_>, sizes: Sizes, diagnostics: bool) -> TypeSettling {
    let tail = if diagnostics {
        let type_tops: Vec<Vec<f64>> =
            view.pooled.tops.iter().map(|t| t.get(view.ty).cloned().unwrap_or_default()).collect();
        let blocks = sizes.counted.div_ceil(super::engine::BLOCK) * view.members.len() * sizes.replications;
        settling::tail_index(&type_tops, blocks as u64)
    } else {
        None
    };
    let settle = |q: usize, f: &dyn Fn(&NodeStats) -> f64| {
        if diagnostics {
            settling::moment(
                &view.segments(q),
                view.members.len(),
                sizes.counted,
                &view.per_unit(f),
                tail.as_ref(),
            )
        } else {
            MomentSettling::not_judged()
        }
    };
    TypeSettling {
        state2: settle(0, &|s| s.sum_state2),
        est2: settle(1, &|s| s.sum_est2),
        pred2: settle(2, &|s| s.sum_pred2),
        tail,
    }
}
