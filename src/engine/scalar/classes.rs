//! The evolution with the paths split by the length of the loop's current
//! failure run: classes `(d, k)`, `k` the number of consecutive periods
//! with an event and no delivery that end at delay `d` (the last class
//! pools the longer runs). An event of class `k` is delivered with
//! probability `s(d, k)` ([`DeliveryLaw`]; `crate::model::coupled`
//! computes it); with one value for every class this is the plain
//! evolution.
//!
//! Unnormalised, with `T` the push by `A` plus the noise and
//! `p_{d,k} = P_{φ_{d−1,k}}(|x| > Δ_d)`:
//!
//! `f_{d,0} = T(1_{|x|≤Δ_d} Σ_k f_{d−1,k})`,
//! `f_{d,k+1} = (1 − s_k) T(1_{|x|>Δ_d} f_{d−1,k})`.
//!
//! Every class at `d − 1` lives on one grid, so each step pushes each
//! class's two pieces once (one forward FFT and one cut transform per
//! class, [`Stepper::pushed`]) and assembles each new class from them (one
//! inverse FFT per class). The classes' masses `m_{d,k}` are the
//! stationary law of the loop's `(d, k)` states up to a constant; the
//! aggregate density `φ_d = Σ_k m_{d,k} φ_{d,k} / Σ_k m_{d,k}` is the
//! paper's, and every aggregate quantity of [`EvolutionResult`] is its.
//! The idle chain follows from the delivery of the events at each delay,
//! `s̄_d = Σ_k m_{d−1,k} p_{d,k} s_k / Σ_k m_{d−1,k} p_{d,k}`:
//! `π(I,d) = π(I,d−1)(1 − p_γ,d s̄_d)` ([`ClassTable::delivery`]).

use super::evolve::{DensitySelection, EvolutionProblem, EvolutionResult};
use super::law::{ClassTable, DeliveryLaw};
use super::params::EvolutionParams;
use super::step::{Density1, Pushed, StepReport, StepSpec, Stepper};
use super::window::Window;
use crate::error::EtdeError;
use crate::progress::Progress;
use crate::tolerances::DROP_SHARE;
use etde_kernels::{normal, SpectralPlanner};

/// The rule that gives `Δ_d`.
#[derive(Debug, Clone, Copy)]
pub(crate) enum ClassRule<'a> {
    /// Given thresholds (`D` their count).
    Thresholds(&'a [f64]),
    /// Targets of the aggregate event probability (`D` their count).
    Targets(&'a [f64]),
}

impl ClassRule<'_> {
    fn len(&self) -> usize {
        match self {
            Self::Thresholds(v) | Self::Targets(v) => v.len(),
        }
    }
}

/// One class at the current delay: its mass and normalised density.
#[derive(Debug, Clone)]
struct Class {
    mass: f64,
    den: Density1,
}

/// The class-resolved evolution along `rule` (`D` = its length), stopped
/// early when `stop` says so. `plant` gives `A` and `Σw` (its thresholds
/// and delivery are not read); `law` the delivery by class.
pub(crate) fn evolve_classes(
    plant: &EvolutionProblem,
    law: &DeliveryLaw,
    params: &EvolutionParams,
    keep: &DensitySelection,
    rule: ClassRule<'_>,
    stop: &mut dyn FnMut(&EvolutionResult, &ClassTable) -> bool,
    progress: &Progress,
) -> Result<(EvolutionResult, ClassTable), EtdeError> {
    check_law(law)?;
    let d_max = rule.len();
    let mut run = ClassRun::start(plant, law, params, keep, rule)?;
    for d in 1..=d_max {
        run.step(d, rule)?;
        progress.report_or_stop("evolution by failure-run class: delay", d, Some(d_max))?;
        if stop(&run.res, &run.table) {
            break;
        }
    }
    let mut res = run.res;
    res.classes = Some(Box::new(run.table.clone()));
    Ok((res, run.table))
}

fn check_law(law: &DeliveryLaw) -> Result<(), EtdeError> {
    if !law.is_valid() {
        return Err(EtdeError::Numerics(format!(
            "the delivery law by class must have values in (0, 1], got {law:?}"
        )));
    }
    Ok(())
}

/// The loop's state after delay `d`.
struct ClassRun<'a> {
    plant: &'a EvolutionProblem,
    law: &'a DeliveryLaw,
    sigmas: f64,
    window: Option<Window>,
    cap: f64,
    stepper: Stepper,
    planner: SpectralPlanner,
    keep: &'a DensitySelection,
    classes: Vec<Option<Class>>,
    res: EvolutionResult,
    table: ClassTable,
    p_hat: f64,
    ln_p_hat: f64,
    leak_acc: f64,
    full_bound: f64,
    /// `Σ_k m_{d,k}` (true scale) at the current delay.
    total: f64,
}

impl<'a> ClassRun<'a> {
    fn start(
        plant: &'a EvolutionProblem,
        law: &'a DeliveryLaw,
        params: &EvolutionParams,
        keep: &'a DensitySelection,
        rule: ClassRule<'_>,
    ) -> Result<Self, EtdeError> {
        let (hint, params) = match rule {
            ClassRule::Thresholds(t) => (crate::reduce::max_nan(t.iter().copied()), *params),
            ClassRule::Targets(t) => (0.0, super::threshold::widened_for_targets(params, t)),
        };
        let thresholds = match rule {
            ClassRule::Thresholds(t) => t.to_vec(),
            ClassRule::Targets(t) => vec![1.0; t.len()],
        };
        let probe = EvolutionProblem { thresholds, delivery: 1.0, ..plant.clone() };
        probe.validate()?;
        let stepper = Stepper::new(params, plant.noise_var)?;
        let window = Window::new(plant.a.abs(), plant.noise_var, hint, stepper.omega_cut(), &params);
        let cap = window.map_or(f64::INFINITY, |w| w.half_width());
        super::evolve::check_cut_work(&probe, &params, stepper.omega_cut(), cap, hint)?;
        let l0 = super::evolve::initial_half_width(&probe, &params, cap);
        let first = stepper.initial(l0)?;
        let mut res = super::evolve::empty_result(&first, plant.noise_var, rule.len());
        if keep.keeps(0) {
            res.densities.push(first.clone());
            res.density_delays.push(0);
        }
        let table = ClassTable {
            law: law.clone(),
            mass: vec![vec![1.0]],
            p_next: Vec::new(),
            delivery: Vec::new(),
            dropped: 0.0,
        };
        Ok(Self {
            plant,
            law,
            sigmas: params.domain_sigmas,
            window,
            cap,
            stepper,
            planner: SpectralPlanner::new(),
            keep,
            classes: vec![Some(Class { mass: 1.0, den: first })],
            res,
            table,
            p_hat: plant.noise_var,
            ln_p_hat: plant.noise_var.ln(),
            leak_acc: 0.0,
            full_bound: 0.0,
            total: 1.0,
        })
    }

    /// The aggregate density of the live classes (they share one grid).
    fn aggregate(&self) -> Density1 {
        aggregate(self.classes.iter().flatten())
    }

    /// `Δ_d` from the rule.
    fn threshold(&mut self, d: usize, rule: ClassRule<'_>) -> Result<f64, EtdeError> {
        match rule {
            ClassRule::Thresholds(t) => Ok(t[d - 1]),
            ClassRule::Targets(t) => {
                let agg = self.aggregate();
                super::threshold::threshold_for_target(&agg, t[d - 1], d, &mut self.planner)
            }
        }
    }

    fn step(&mut self, d: usize, rule: ClassRule<'_>) -> Result<(), EtdeError> {
        let delta = self.threshold(d, rule)?;
        self.p_hat = self.plant.a * self.plant.a * self.p_hat + self.plant.noise_var;
        self.ln_p_hat =
            super::evolve::ln_bound_next(self.ln_p_hat, self.plant.a * self.plant.a, self.plant.noise_var);
        let spec = StepSpec {
            a: self.plant.a,
            delta,
            delivery: 1.0,
            min_half_width: (self.sigmas * self.p_hat.sqrt()).min(self.cap),
            window: self.window,
        };
        let current = std::mem::take(&mut self.classes);
        let live: Vec<(usize, &Class)> =
            current.iter().enumerate().filter_map(|(k, c)| c.as_ref().map(|c| (k, c))).collect();
        let layout = self.stepper.layout_of(&live[0].1.den, &spec)?;
        let dens: Vec<&Density1> = live.iter().map(|(_, c)| &c.den).collect();
        let pushed = self.stepper.pushed_even(&dens, &spec, &layout)?;
        let step = self.next_classes(d - 1, &live, &pushed, &layout)?;
        self.record(d, delta, &live, &pushed, step)
    }

    /// The new classes from the pushed pieces of the live ones.
    fn next_classes(
        &mut self,
        d: usize,
        live: &[(usize, &Class)],
        pushed: &[Pushed],
        layout: &super::step::Layout,
    ) -> Result<NextClasses, EtdeError> {
        let (a, q) = (self.plant.a, self.plant.noise_var);
        let top = self.law.classes();
        // Inside pieces → class 0; outside of class k → class min(k + 1, K).
        let mut groups: Vec<Vec<(f64, f64, usize)>> = vec![Vec::new(); top + 1]; // (mass, full, cut) per term
        let mut moments = vec![(0.0f64, 0.0f64, 0.0f64); top + 1]; // mass, ∫x, ∫x² before the push
        for (i, &(k, c)) in live.iter().enumerate() {
            let m = &pushed[i].moments;
            let p = pushed[i].p_event();
            let inside = c.mass * (1.0 - p);
            if inside > 0.0 {
                groups[0].push((inside, 1.0 / (1.0 - p), i));
                moments[0].0 += inside;
                moments[0].1 += c.mass * m.q1;
                moments[0].2 += c.mass * m.q2;
            }
            let out = c.mass * p * (1.0 - self.law.at(d, k));
            if out > 0.0 && p > 0.0 {
                let j = (k + 1).min(top);
                groups[j].push((out, 1.0 / p, i));
                let keep = 1.0 - self.law.at(d, k);
                moments[j].0 += out;
                moments[j].1 += c.mass * keep * (c.den.mean - m.q1);
                moments[j].2 += c.mass * keep * (c.den.second_moment - m.q2);
            }
        }
        let mut classes = vec![None; top + 1];
        for (j, g) in groups.iter().enumerate() {
            let total = moments[j].0;
            if g.is_empty() || total.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                continue;
            }
            let terms: Vec<(f64, f64, &Pushed)> = g
                .iter()
                .map(|&(mass, scale, i)| {
                    let share = mass / total;
                    if j == 0 {
                        (0.0, share * scale, &pushed[i])
                    } else {
                        (share * scale, -share * scale, &pushed[i])
                    }
                })
                .collect();
            let (grid, values, band, resolved) = self.stepper.assemble(a, layout, self.window, &terms)?;
            let mean = a * moments[j].1 / total;
            let second_moment = a * a * moments[j].2 / total + q;
            if !second_moment.is_finite() {
                return Err(EtdeError::Numerics(format!(
                    "the second moment of the predicted error overflows f64 (A = {a:e}); lower thresholds.delays"
                )));
            }
            classes[j] = Some(Class {
                mass: total,
                den: Density1 { grid, values, mean, second_moment, band, resolved },
            });
        }
        Ok(NextClasses { classes })
    }

    /// Record delay `d`: aggregate quantities, the class table, the kept density.
    fn record(
        &mut self,
        d: usize,
        delta: f64,
        live: &[(usize, &Class)],
        pushed: &[Pushed],
        next: NextClasses,
    ) -> Result<(), EtdeError> {
        let before: f64 = live.iter().map(|(_, c)| c.mass).sum();
        let mut p_row = vec![0.0; self.table.mass[d - 1].len()];
        let (mut events, mut delivered, mut undelivered2) = (0.0, 0.0, 0.0);
        for (i, &(k, c)) in live.iter().enumerate() {
            let p = pushed[i].p_event();
            let s = self.law.at(d - 1, k);
            p_row[k] = p;
            events += c.mass * p;
            delivered += c.mass * p * s;
            undelivered2 += c.mass * ((1.0 - s) * c.den.second_moment + s * pushed[i].moments.q2);
        }
        let p_event = events / before;
        let s_bar = if events > 0.0 { delivered / events } else { self.law.at(d - 1, 0) };
        let mut classes = next.classes;
        // Drop classes too light to matter; their mass counts as lost.
        let total: f64 = classes.iter().flatten().map(|c| c.mass).sum();
        for c in classes.iter_mut() {
            if c.as_ref().is_some_and(|c| c.mass < DROP_SHARE * total) {
                self.table.dropped += c.take().map_or(0.0, |c| c.mass / total);
            }
        }
        if classes.iter().all(Option::is_none) {
            return Err(EtdeError::Numerics(format!(
                "every class of the evolution lost its mass at d = {d}"
            )));
        }
        let agg = aggregate(classes.iter().flatten());
        let grid = agg.grid;
        let bound = match (agg.resolved, self.window) {
            (Some(_), Some(w)) => {
                self.leak_acc += w.leak_per_step();
                self.full_bound + self.leak_acc
            }
            _ => {
                self.full_bound = normal::two_sided_tail(grid.half_width(), self.p_hat);
                self.full_bound
            }
        };
        let report = StepReport {
            p_event,
            nodes: pushed.iter().map(|p| p.nodes).max().unwrap_or(0),
            modes: 0,
            padding: 1,
            clipped: pushed.iter().any(|p| p.moments.clipped),
            windowed: agg.resolved.is_some(),
            undelivered_second_moment: undelivered2 / before,
        };
        let res = &mut self.res;
        res.p_event.push(p_event);
        res.p_event_relative.push(false);
        res.thresholds.push(delta);
        res.variance_predicted.push(agg.variance());
        res.variance_bound.push(self.p_hat.min(f64::MAX));
        res.variance_bound_log10.push(self.ln_p_hat * std::f64::consts::LOG10_E);
        res.mean.push(agg.mean);
        res.grid_points.push(grid.n());
        res.resolved_radius.push(agg.resolved_radius());
        res.mass_outside_bound.push(bound + self.table.dropped);
        res.steps.push(report);
        if self.keep.keeps(d) {
            res.densities.push(agg);
            res.density_delays.push(d);
        }
        // The classes' masses are relative to their delay's total (1 at
        // d − 1); the table keeps the true masses.
        let unit = self.total / before;
        self.table.p_next.push(p_row);
        self.table.mass.push(classes.iter().map(|c| c.as_ref().map_or(0.0, |c| unit * c.mass)).collect());
        self.table.delivery.push(s_bar);
        let survived: f64 = classes.iter().flatten().map(|c| c.mass).sum();
        for c in classes.iter_mut().flatten() {
            c.mass /= survived;
        }
        self.total *= survived / before;
        self.classes = classes;
        Ok(())
    }
}

struct NextClasses {
    classes: Vec<Option<Class>>,
}

/// `Σ_k m_k φ_k / Σ_k m_k` of classes on one grid.
fn aggregate<'c>(classes: impl Iterator<Item = &'c Class>) -> Density1 {
    let classes: Vec<&Class> = classes.collect();
    let total: f64 = classes.iter().map(|c| c.mass).sum();
    let first = &classes[0].den;
    let mut values = vec![0.0; first.values.len()];
    let (mut mean, mut second) = (0.0, 0.0);
    let mut band = first.band;
    let mut resolved = first.resolved;
    for c in &classes {
        let w = c.mass / total;
        for (v, x) in values.iter_mut().zip(&c.den.values) {
            *v += w * x;
        }
        mean += w * c.den.mean;
        second += w * c.den.second_moment;
        band = band.max(c.den.band);
        resolved = match (resolved, c.den.resolved) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
    }
    Density1 { grid: first.grid, values, mean, second_moment: second, band, resolved }
}
