//! The joint fixed point of the loops and the network: each loop's event
//! rate `τ_j` depends on its delivery probability `s_j` (through `π(I,d)`,
//! and through the density evolution when thresholds are given), and the
//! network maps all `τ` to all `s`.

use crate::engine::markov::idle_distribution;
use crate::engine::scalar::{
    solve as evolve, DeliveryLaw, DensitySelection, EvolutionParams, EvolutionRequest, HorizonMonitor,
};
use crate::engine::{Horizon, Schedule};
use crate::error::EtdeError;
use crate::model::fixed_point::{self, FixedPointParams, FixedPointReport};
use crate::model::network::{Csma, NetworkState};
use crate::par::Par;
use crate::progress::Progress;

/// One loop type, present `count` times in the network.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopType {
    /// Plant `A`.
    pub a: f64,
    /// `Σw`.
    pub noise_var: f64,
    /// Thresholds or targets.
    pub schedule: Schedule,
    /// Identical loops of this type.
    pub count: usize,
    /// `delays = "auto"`: the trigger's list is the start of a sequence
    /// whose last value repeats, and the horizon follows
    /// `numerics.horizon_tol`.
    pub auto: bool,
}

impl LoopType {
    /// Its evolution under the delivery law `law` (delivery `law.at(0, 0)`,
    /// no density kept), over its schedule's own horizon, or with `auto`
    /// the one the horizon monitor chooses with limit `limit`.
    pub(crate) fn under_law(
        &self,
        law: &DeliveryLaw,
        params: &EvolutionParams,
        limit: Option<f64>,
    ) -> EvolutionRequest {
        let req = EvolutionRequest::new(self.a, self.noise_var, law.at(0, 0), self.schedule.clone())
            .params(*params)
            .keep(DensitySelection::None)
            .law(law.clone());
        if self.auto {
            req.horizon(Horizon::Auto { limit })
        } else {
            req
        }
    }
}

/// The network's steady state with the loops.
#[derive(Debug, Clone)]
pub struct JointSolution {
    /// `s_j` per loop type.
    pub delivery: Vec<f64>,
    /// `τ_j` per loop type.
    pub event_rate: Vec<f64>,
    /// The network model's state, one entry per node (types expanded).
    pub network: NetworkState,
    /// The network model's state, one entry per loop type.
    pub by_type: NetworkState,
    /// How the fixed point ended.
    pub report: FixedPointReport,
    /// Per loop type: estimated change of `s_j` from the horizon (each
    /// loop's `τ` moved by its horizon error through the network model).
    pub delivery_horizon_error: Vec<f64>,
    /// Per loop type: the horizon error of `τ_j`.
    pub event_rate_horizon_error: Vec<f64>,
    /// The coupled network model's solution (`network.model = "coupled"`):
    /// each type's delivery law by failure run; `delivery` then holds the
    /// mean delivery probability of an event, `π(I,0)/τ`.
    pub coupled: Option<crate::model::coupled::CoupledNetwork>,
}

impl JointSolution {
    /// Loop type `k`'s delivery law by class (coupled model only).
    pub fn law(&self, k: usize) -> Option<&crate::engine::scalar::DeliveryLaw> {
        self.coupled.as_ref().and_then(|c| c.loops.get(k)).map(|l| &l.law)
    }
}

/// `τ = π(I,0)/s` for a loop at delivery `s` (flow balance:
/// `π(I,0) = s Σ_d p_γ,d π(I,d−1) = s τ`).
pub fn event_rate(
    lt: &LoopType,
    s: f64,
    params: &EvolutionParams,
    progress: &Progress,
) -> Result<f64, EtdeError> {
    event_rate_with_horizon(lt, s, params, progress).map(|(t, _)| t)
}

/// As [`event_rate`], with the horizon error of `τ` (from the error of
/// `π(I,0)`, `δτ = δπ(I,0)/s`).
pub(crate) fn event_rate_with_horizon(
    lt: &LoopType,
    s: f64,
    params: &EvolutionParams,
    progress: &Progress,
) -> Result<(f64, f64), EtdeError> {
    // Constant policy: π(I,d) = p s (1 − p s)^d, so τ = Σ_d p π(I,d−1) = p
    // whatever s (the closed form; tests cross-check it with the general path).
    if let Schedule::Targets(t) = &lt.schedule {
        if let Some(&p) = t.first() {
            if t.iter().all(|&v| v.to_bits() == p.to_bits()) {
                return Ok((p, crate::tolerances::ROUNDING_FLOOR * p));
            }
        }
    }
    // τ = π(I,0)/s: its horizon error is that of π(I,0) over s, so the horizon
    // tolerance on π(I,0) is scaled by s (then τ, and s through the network
    // model, meet numerics.horizon_tol).
    let params = &EvolutionParams {
        horizon_tol: (params.horizon_tol * s).max(crate::tolerances::MIN_HORIZON_TOL),
        ..*params
    };
    let (p_event, variance) = match (&lt.schedule, lt.auto) {
        (Schedule::Targets(t), false) => (t.clone(), vec![1.0; t.len() + 1]),
        (Schedule::Targets(t), true) => {
            // The targets alone fix π(I,d): take them until the horizon settles.
            let mut mon = HorizonMonitor::new(s, 1.0, None);
            let mut used = Vec::new();
            for (d, &p) in t.iter().enumerate() {
                mon.push(p, 1.0);
                used.push(p);
                if d + 1 >= crate::engine::scalar::MIN_AUTO_DELAYS && mon.settled(params.horizon_tol) {
                    break;
                }
            }
            let n = used.len();
            (used, vec![1.0; n + 1])
        }
        (Schedule::Thresholds(th), auto) => {
            let req = EvolutionRequest::new(lt.a, lt.noise_var, s, Schedule::Thresholds(th.clone()))
                .params(*params)
                .keep(DensitySelection::None);
            let req = if auto { req.horizon(Horizon::Auto { limit: None }) } else { req };
            let r = evolve(&req, Par::Seq, progress)?.result;
            (r.p_event, r.variance_predicted)
        }
    };
    let idle = idle_distribution(&p_event, s);
    let h = HorizonMonitor::replay(s, &p_event, &variance, None).estimate();
    let err = if h.reliability.error.is_finite() { h.reliability.error } else { idle.tail_mass };
    Ok((idle.pi_idle[0] / s, err / s))
}

/// Solve `s = network(τ(s))` for all loop types.
pub fn solve(
    types: &[LoopType],
    csma: &Csma,
    evo: &EvolutionParams,
    fp: &FixedPointParams,
    progress: &Progress,
) -> Result<JointSolution, EtdeError> {
    let counts: Vec<usize> = types.iter().map(|t| t.count).collect();
    solve_with(&counts, csma, fp, |k, s| event_rate_with_horizon(&types[k], s, evo, progress))
}

/// Solve `s = network(τ(s))` for loop types given by their counts and
/// their event rate `rate(k, s) = (τ_k, horizon error of τ_k)` at delivery
/// `s` (a policy's, or `kind = "rate"`'s own).
pub(crate) fn solve_with(
    counts: &[usize],
    csma: &Csma,
    fp: &FixedPointParams,
    rate: impl Fn(usize, f64) -> Result<(f64, f64), EtdeError>,
) -> Result<JointSolution, EtdeError> {
    let groups =
        |tau: &[f64]| -> Vec<(f64, usize)> { tau.iter().copied().zip(counts.iter().copied()).collect() };
    let map = |s: &[f64]| -> Result<Vec<f64>, EtdeError> {
        let tau = s
            .iter()
            .enumerate()
            .map(|(k, &sj)| rate(k, sj.max(crate::tolerances::TINY)).map(|r| r.0))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(csma.state_types(&groups(&tau)).delivery)
    };
    // One loop type: a bracketed root-find (safe whatever the map's slope);
    // several: adaptively damped iteration.
    let (delivery, report) = if counts.len() == 1 {
        let (x, r) = fixed_point::solve_bracketed(fp, |s| Ok(map(&[s])?[0]))?;
        (vec![x], r)
    } else {
        fixed_point::solve_damped(vec![1.0; counts.len()], fp, map)?
    };
    let rates = delivery
        .iter()
        .enumerate()
        .map(|(k, &sj)| rate(k, sj.max(crate::tolerances::TINY)))
        .collect::<Result<Vec<_>, _>>()?;
    let event_rate: Vec<f64> = rates.iter().map(|r| r.0).collect();
    let event_rate_horizon_error: Vec<f64> = rates.iter().map(|r| r.1).collect();
    let group: Vec<usize> = counts.iter().enumerate().flat_map(|(k, &c)| std::iter::repeat_n(k, c)).collect();
    let by_type = csma.state_types(&groups(&event_rate));
    let network = by_type.expand(&group, csma.attempts());
    // The horizon's effect on s: move every τ by its horizon error, both ways.
    let mut delivery_horizon_error = vec![0.0f64; counts.len()];
    for sign in [1.0, -1.0] {
        let moved: Vec<f64> = event_rate
            .iter()
            .zip(&event_rate_horizon_error)
            .map(|(t, e)| (t + sign * e).clamp(0.0, 1.0))
            .collect();
        let st = csma.state_types(&groups(&moved));
        for (k, e) in delivery_horizon_error.iter_mut().enumerate() {
            *e = crate::reduce::max_nan([*e, (st.delivery[k] - by_type.delivery[k]).abs()]);
        }
    }
    Ok(JointSolution {
        delivery,
        event_rate,
        network,
        by_type,
        report,
        delivery_horizon_error,
        event_rate_horizon_error,
        coupled: None,
    })
}
