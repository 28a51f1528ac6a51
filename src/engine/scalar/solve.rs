//! The scalar engine's one front door: [`solve`] runs an
//! [`EvolutionRequest`] on grids, in closed form (far thresholds) or by
//! failure-run class (a delivery law), over a fixed or a chosen horizon,
//! with the refined run of its error estimate.

use super::classes::{evolve_classes, ClassRule};
use super::estimate::ErrorEstimate;
use super::evolve::{DensitySelection, EvolutionProblem, EvolutionResult};
use super::horizon::{HorizonEstimate, HorizonMonitor};
use super::law::{ClassTable, DeliveryLaw};
use super::params::EvolutionParams;
use super::request::{Estimate, EvolutionRequest};
use crate::engine::{Horizon, Schedule};
use crate::error::EtdeError;
use crate::par::Par;
use crate::progress::Progress;

/// What [`solve`] returns.
#[derive(Debug, Clone)]
pub struct Evolution {
    /// The evolution at the request's settings (its `D` is the chosen
    /// horizon with [`Horizon::Auto`]).
    pub result: EvolutionResult,
    /// The refined run ([`Estimate::Refined`]).
    pub refined: Option<EvolutionResult>,
    /// `result` against `refined` ([`Estimate::Refined`]).
    pub estimate: Option<ErrorEstimate>,
    /// The horizon monitor's estimate at `D` ([`Horizon::Auto`]; for a fixed
    /// horizon, replay the result through
    /// [`super::HorizonMonitor::replay`]).
    pub horizon: Option<HorizonEstimate>,
}

/// Run the request. `par` decides whether the base and the refined run of
/// a fixed horizon overlap (results never depend on it); `progress` gets
/// the delays as they are done.
pub fn solve(req: &EvolutionRequest, par: Par, progress: &Progress) -> Result<Evolution, EtdeError> {
    if let Some(law) = &req.delivery_law {
        return solve_classes(req, law, par, progress);
    }
    let refined = req.params.refined();
    match req.horizon {
        Horizon::Fixed(d) => {
            let far = far_regime(req, d)?;
            let (result, fine) = match req.estimate {
                Estimate::None => (run(req, &req.params, d, far, par, progress)?, None),
                Estimate::Refined => {
                    let (base, fine) = par.join(
                        || run(req, &req.params, d, far, par, progress),
                        || run(req, &refined, d, far, par, progress),
                    );
                    (base?, Some(fine?))
                }
            };
            Ok(finish(result, fine, None))
        }
        Horizon::Auto { limit } => {
            let far = far_regime(req, req.params.max_delays.max(req.schedule.len()))?;
            let (result, horizon) = run_auto(req, limit, far, par, progress)?;
            let fine = match req.estimate {
                Estimate::None => None,
                Estimate::Refined => Some(run(req, &refined, result.delays(), far, par, progress)?),
            };
            Ok(finish(result, fine, Some(horizon)))
        }
    }
}

/// Whether the request runs in the far-threshold regime ([`super::far`]),
/// decided once for its base and refined runs: wherever the regime holds,
/// except that a request for every density (`DensitySelection::All`:
/// majorization, `[output] densities = "all"`) stays on the grids where
/// they can start (their cut work over `d_max` delays within the limit).
/// The closed form keeps no densities; a warning says so when some were
/// asked for (far thresholds on grids take minutes: `A = 1.2`, `Δ = 2000`
/// ran more than five on the development machine).
fn far_regime(req: &EvolutionRequest, d_max: usize) -> Result<bool, EtdeError> {
    let Schedule::Thresholds(_) = &req.schedule else { return Ok(false) };
    let pb = problem(req, req.schedule.values_to(d_max));
    pb.validate()?;
    if !super::far::applies(&pb) {
        return Ok(false);
    }
    if req.keep == DensitySelection::All && super::evolve::grid_admits(&pb, &req.params) {
        return Ok(false);
    }
    if req.keep != DensitySelection::None {
        tracing::warn!(
            "the thresholds lie in the far-threshold regime (unstable plant, thresholds and margins beyond \
             {} noise standard deviations): computed in closed form, which keeps no densities \
             ([output] densities = \"all\" keeps the grids where they can run)",
            super::far::FAR_SIGMAS
        );
    }
    Ok(true)
}

fn finish(
    result: EvolutionResult,
    refined: Option<EvolutionResult>,
    horizon: Option<HorizonEstimate>,
) -> Evolution {
    let estimate = refined.as_ref().map(|fine| ErrorEstimate::between(&result, fine));
    Evolution { result, refined, estimate, horizon }
}

/// A request with a delivery law by failure run: the class-resolved
/// evolution, over a fixed horizon or `delays = "auto"` (the horizon
/// monitor continues the idle chain with each delay's delivery `s̄_d`).
fn solve_classes(
    req: &EvolutionRequest,
    law: &DeliveryLaw,
    par: Par,
    progress: &Progress,
) -> Result<Evolution, EtdeError> {
    let plant = problem(req, Vec::new());
    let limit = match req.horizon {
        Horizon::Auto { limit } => limit,
        Horizon::Fixed(_) => None,
    };
    let one = |params: &EvolutionParams,
               values: &[f64],
               stop: &mut dyn FnMut(&EvolutionResult, &ClassTable) -> bool|
     -> Result<(EvolutionResult, ClassTable), EtdeError> {
        let rule = match req.schedule {
            Schedule::Thresholds(_) => ClassRule::Thresholds(values),
            Schedule::Targets(_) => ClassRule::Targets(values),
        };
        let out = evolve_classes(&plant, law, params, &req.keep, rule, stop, progress)?;
        if req.schedule.is_targets() {
            super::threshold::check_targets_met(&out.0, values)?;
        }
        Ok(out)
    };
    let refined = req.params.refined();
    let ((result, table), fine, horizon) = match req.horizon {
        Horizon::Fixed(d) => {
            let values = req.schedule.values_to(d);
            let (base, fine) = match req.estimate {
                Estimate::None => (one(&req.params, &values, &mut |_, _| false)?, None),
                Estimate::Refined => {
                    let (b, f) = par.join(
                        || one(&req.params, &values, &mut |_, _| false),
                        || one(&refined, &values, &mut |_, _| false),
                    );
                    (b?, Some(f?.0))
                }
            };
            (base, fine, None)
        }
        Horizon::Auto { .. } => {
            let (d_max, min_d) = match &req.schedule {
                Schedule::Thresholds(t) => {
                    (req.params.max_delays.max(t.len()), t.len().max(super::evolve::MIN_AUTO_DELAYS))
                }
                Schedule::Targets(t) => (t.len(), super::evolve::MIN_AUTO_DELAYS),
            };
            let values = req.schedule.values_to(d_max);
            let mut mon = HorizonMonitor::new(law.at(0, 0), req.noise_var, limit);
            let tol = req.params.horizon_tol;
            let mut stop = |r: &EvolutionResult, t: &ClassTable| {
                let d = r.delays();
                mon.push_delivered(r.p_event[d - 1], r.variance_predicted[d], t.delivery[d - 1]);
                let clipped = r.steps.last().is_some_and(|s| s.clipped);
                d >= min_d && !clipped && mon.settled(tol)
            };
            let base = one(&req.params, &values, &mut stop)?;
            let est = mon.estimate();
            super::evolve::warn_unsettled(&est, &req.params);
            let fine = match req.estimate {
                Estimate::None => None,
                Estimate::Refined => Some(one(&refined, &values[..base.0.delays()], &mut |_, _| false)?.0),
            };
            (base, fine, Some(est))
        }
    };
    let estimate = fine.as_ref().map(|f| ErrorEstimate::between(&result, f));
    let _ = table;
    Ok(Evolution { result, refined: fine, estimate, horizon })
}

/// One run over `d_max` delays at `params`.
fn run(
    req: &EvolutionRequest,
    params: &EvolutionParams,
    d_max: usize,
    far: bool,
    par: Par,
    progress: &Progress,
) -> Result<EvolutionResult, EtdeError> {
    let values = req.schedule.values_to(d_max);
    let mut never = |_: &EvolutionResult| false;
    match &req.schedule {
        Schedule::Thresholds(_) => {
            let problem = problem(req, values);
            along_thresholds(&problem, params, &req.keep, (far, par), &mut never, progress)
        }
        Schedule::Targets(_) => super::threshold::along_targets(
            &problem(req, Vec::new()),
            &req.keep,
            &values,
            params,
            &mut never,
            par,
            progress,
        ),
    }
}

/// The evolution along given thresholds: in closed form in the
/// far-threshold regime ([`far_regime`]), else on grids.
fn along_thresholds(
    problem: &EvolutionProblem,
    params: &EvolutionParams,
    keep: &DensitySelection,
    (far, par): (bool, Par),
    stop: &mut dyn FnMut(&EvolutionResult) -> bool,
    progress: &Progress,
) -> Result<EvolutionResult, EtdeError> {
    if far {
        super::far::in_closed_form(problem, &DensitySelection::None, stop, progress)
    } else {
        super::evolve::on_grids(problem, params, keep, stop, par, progress)
    }
}

/// The scalar problem of the request with thresholds `thresholds`.
fn problem(req: &EvolutionRequest, thresholds: Vec<f64>) -> EvolutionProblem {
    EvolutionProblem { a: req.a, noise_var: req.noise_var, thresholds, delivery: req.delivery }
}

/// `delays = "auto"`: the run up to the longest horizon, stopped by the
/// horizon monitor; a warning when `numerics.max_delays` came first.
fn run_auto(
    req: &EvolutionRequest,
    limit: Option<f64>,
    far: bool,
    par: Par,
    progress: &Progress,
) -> Result<(EvolutionResult, HorizonEstimate), EtdeError> {
    let params = &req.params;
    let listed = req.schedule.len();
    let (d_max, min_d) = match &req.schedule {
        // The list is the start of a sequence whose last value repeats.
        Schedule::Thresholds(t) => {
            problem(req, t.clone()).validate()?;
            (params.max_delays.max(listed), listed.max(super::evolve::MIN_AUTO_DELAYS))
        }
        // The list runs to the longest horizon.
        Schedule::Targets(_) => (listed, super::evolve::MIN_AUTO_DELAYS),
    };
    let (mut mon, mut rule) =
        super::evolve::auto_stop(req.delivery, req.noise_var, limit, min_d, params.horizon_tol);
    let values = req.schedule.values_to(d_max);
    let mut stop = |r: &EvolutionResult| rule(&mut mon, r);
    let res = match &req.schedule {
        Schedule::Thresholds(_) => {
            along_thresholds(&problem(req, values), params, &req.keep, (far, par), &mut stop, progress)?
        }
        Schedule::Targets(_) => super::threshold::along_targets(
            &problem(req, Vec::new()),
            &req.keep,
            &values,
            params,
            &mut stop,
            par,
            progress,
        )?,
    };
    let est = mon.estimate();
    super::evolve::warn_unsettled(&est, params);
    Ok((res, est))
}
