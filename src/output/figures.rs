//! The figures of each command (built from its output value).

use crate::engine::scalar::upsample;
use crate::error::EtdeError;
use crate::model::region::{RegionProblem, RegionResult};
use crate::output::plot::{Figure, HeatPanel, LinePanel, Panel, Series};
use crate::runs::{EvolveOutput, MajorizeOutput, SimulateOutput, ThresholdsOutput};

/// `evolve`: the densities `φ_d`, one panel per `d`, with the cut `±Δ_{d+1}`.
pub(crate) fn evolve_figure(out: &EvolveOutput, k: usize) -> Result<Figure, EtdeError> {
    let lp = &out.loops[k];
    let mut panels = Vec::new();
    for (d, den) in lp.result.densities.iter().enumerate() {
        let (grid, v) = upsample(den, 4)?;
        let reach = 4.5 * den.variance().sqrt();
        let points: Vec<(f64, f64)> =
            grid.points().into_iter().zip(v).filter(|(x, _)| x.abs() <= reach).collect();
        let vlines = lp.problem.thresholds.get(d).map(|&t| vec![-t, t]).unwrap_or_default();
        panels.push(Panel::Lines(LinePanel {
            title: format!(
                "φ_{d}: density of the predicted error (Var {:.4})",
                lp.result.variance_predicted[d]
            ),
            x_label: "predicted error x [state units]".into(),
            y_label: "density [1/state units]".into(),
            series: vec![Series {
                label: String::new(),
                points,
                color: 0,
                dashed: false,
                ..Default::default()
            }],
            vlines,
            y_range: None,
            ..Default::default()
        }));
    }
    if panels.is_empty() {
        // The far-threshold regime keeps no densities: its event
        // probabilities by delay instead.
        let points = lp.result.p_event.iter().enumerate().map(|(i, &p)| ((i + 1) as f64, p)).collect();
        panels.push(Panel::Lines(LinePanel {
            title: "event probability p_γ,d by delay (far thresholds: closed form)".into(),
            x_label: "delay d [periods]".into(),
            y_label: "p_γ,d [1]".into(),
            series: vec![Series {
                label: String::new(),
                points,
                color: 0,
                markers: true,
                ..Default::default()
            }],
            vlines: vec![],
            y_range: Some((0.0, 1.0)),
            x_integer: true,
            ..Default::default()
        }));
        return Ok(Figure { panels, cols: 1, panel_size: (720, 320) });
    }
    Ok(Figure { panels, cols: 3, panel_size: (420, 300) })
}

/// `majorize`: `F_d` (solid) and the Gaussian bound `F̂_d` (dashed) against
/// the normalised radius, and their difference.
pub(crate) fn majorize_figure(out: &MajorizeOutput, k: usize) -> Figure {
    let rows = &out.rows[k];
    let vb = &out.evolve.loops[k].result.variance_bound;
    let mut cdfs = Vec::new();
    let mut gaps = Vec::new();
    for (d, r) in rows.iter().enumerate() {
        let sd = vb[d].sqrt();
        let x: Vec<f64> = r.radius.iter().map(|v| v / sd).collect();
        cdfs.push(Series {
            label: format!("d = {d}"),
            points: x.iter().copied().zip(r.cdf.iter().copied()).collect(),
            color: d,
            dashed: false,
            ..Default::default()
        });
        if d + 1 == rows.len() {
            // In the normalised radius every bound is the same curve.
            cdfs.push(Series {
                label: "Gaussian bound (every d)".into(),
                points: x.iter().copied().zip(r.cdf_bound.iter().copied()).collect(),
                color: crate::output::plot::BLACK_INDEX,
                dashed: true,
                ..Default::default()
            });
        }
        gaps.push(Series {
            label: format!("d = {d}"),
            points: x.iter().copied().zip(r.cdf.iter().zip(&r.cdf_bound).map(|(a, b)| a - b)).collect(),
            color: d,
            dashed: false,
            ..Default::default()
        });
    }
    Figure {
        panels: vec![
            Panel::Lines(LinePanel {
                title: "CDF of |x| under φ_d against its Gaussian bound N(0, P̂_d)".into(),
                x_label: "radius r / √P̂_d [1]".into(),
                y_label: "P(|x| ≤ r) [1]".into(),
                series: cdfs,
                vlines: vec![],
                y_range: Some((0.0, 1.02)),
                ..Default::default()
            }),
            Panel::Lines(LinePanel {
                title: "majorization margin F_d(r) − F̂_d(r) (≥ 0: the bound holds)".into(),
                x_label: "radius r / √P̂_d [1]".into(),
                y_label: "probability difference [1]".into(),
                series: gaps,
                vlines: vec![],
                y_range: None,
                ..Default::default()
            }),
        ],
        cols: 2,
        panel_size: (620, 440),
    }
}

/// `thresholds`: `Δ_d` and the achieved `p_γ,d` against `d`.
pub(crate) fn thresholds_figure(out: &ThresholdsOutput) -> Figure {
    let mut deltas = Vec::new();
    let mut probs = Vec::new();
    for (k, lt) in out.loops.iter().enumerate() {
        let name = if out.loops.len() > 1 { format!("loop {}", k + 1) } else { "Δ_d".into() };
        deltas.push(Series {
            label: name,
            points: lt.result.thresholds.iter().enumerate().map(|(d, &v)| ((d + 1) as f64, v)).collect(),
            color: k,
            dashed: false,
            markers: true,
            ..Default::default()
        });
        probs.push(Series {
            label: if out.loops.len() > 1 { format!("loop {} achieved", k + 1) } else { "achieved".into() },
            points: lt.result.p_event.iter().enumerate().map(|(d, &v)| ((d + 1) as f64, v)).collect(),
            color: k,
            dashed: false,
            markers: true,
            ..Default::default()
        });
        probs.push(Series {
            label: if out.loops.len() > 1 { format!("loop {} target", k + 1) } else { "target".into() },
            points: out.job.loops[k].targets.iter().enumerate().map(|(d, &v)| ((d + 1) as f64, v)).collect(),
            color: k + 4,
            dashed: true,
            ..Default::default()
        });
    }
    Figure {
        panels: vec![
            Panel::Lines(LinePanel {
                title: "thresholds Δ_d by delay".into(),
                x_label: "delay d [periods]".into(),
                y_label: "Δ_d [state units]".into(),
                series: deltas,
                vlines: vec![],
                y_range: None,
                x_integer: true,
                ..Default::default()
            }),
            Panel::Lines(LinePanel {
                title: "event probability p_γ,d: achieved and target".into(),
                x_label: "delay d [periods]".into(),
                y_label: "p_γ,d [1]".into(),
                series: probs,
                vlines: vec![],
                y_range: Some((0.0, 1.0)),
                x_integer: true,
                ..Default::default()
            }),
        ],
        cols: 2,
        panel_size: (560, 400),
    }
}

/// `region`: the nested stable regions, reliability and loss.
pub(crate) fn region_figure(pb: &RegionProblem, r: &RegionResult) -> Figure {
    let n = r.reliability.len();
    let count: Vec<f64> = (0..n).map(|i| r.stable.iter().filter(|m| m[i] == 1).count() as f64).collect();
    let mut sorted = pb.rho.clone();
    sorted.sort_by(f64::total_cmp);
    let rhos: Vec<String> = sorted.iter().map(|v| format!("{v}")).collect();
    let heat = |title: &str, values: Vec<f64>, range: (f64, f64), scale: String| {
        Panel::Heat(HeatPanel {
            title: title.into(),
            x_label: "persistence p_α [1]".into(),
            y_label: "event probability p_γ [1]".into(),
            x: pb.persistence.clone(),
            y: pb.p_event.clone(),
            values,
            range,
            scale_label: scale,
            overlay: vec![],
            equal_aspect: false,
        })
    };
    let (basis, paper) = if pb.coupled.is_some() {
        ("stable region, coupled model (λ* ρ² < 1)", "coupled model")
    } else {
        ("stable region, Theorem 2", "paper's model")
    };
    let layers = if pb.coupled.is_some() {
        "1 coupled model, 2 certified, 3 both"
    } else {
        "1 Theorem 2, 2 certified, 3 both"
    };
    Figure {
        panels: vec![
            heat(
                basis,
                count,
                (0.0, pb.rho.len() as f64),
                format!("plants stable of ρ(A) = {}", rhos.join(", ")),
            ),
            heat(
                &format!("certified against the {paper}, ρ(A) = {}", pb.rho[0]),
                (0..n).map(|i| f64::from(r.stable[0][i]) + 2.0 * f64::from(r.certified[0][i])).collect(),
                (0.0, 3.0),
                layers.into(),
            ),
            heat("network reliability π(I,0)", r.reliability.clone(), (0.0, 1.0), "probability [1]".into()),
            heat(
                "probability of loss p_l = 1 − π(I,0)",
                r.loss.clone(),
                (0.0, 1.0),
                "probability [1]".into(),
            ),
        ],
        cols: 2,
        panel_size: (600, 480),
    }
}

/// `simulate`: the kept state traces (first state component) of replication 0,
/// over at most the first 400 periods, and the simulated event frequency
/// per delay beside the analytic one.
pub(crate) fn simulate_figure(out: &SimulateOutput) -> Figure {
    let r = &out.result;
    let mut panels = Vec::new();
    if !r.traces.is_empty() {
        let series = r
            .traces
            .iter()
            .enumerate()
            .map(|(i, t)| Series {
                label: format!("loop {}", i + 1),
                points: t.iter().take(400).enumerate().map(|(k, &v)| (k as f64, v)).collect(),
                color: i,
                dashed: false,
                ..Default::default()
            })
            .collect();
        panels.push(Panel::Lines(LinePanel {
            title: format!("state traces x_k of the first loops, M = {}", out.job.nodes()),
            x_label: "period k".into(),
            y_label: "state x_k (first component) [state units]".into(),
            series,
            vlines: vec![],
            y_range: None,
            ..Default::default()
        }));
    }
    let ty = &r.types[0];
    let kept: Vec<(usize, &crate::simulate::estimate::Estimate)> =
        ty.p_event.iter().enumerate().filter(|(d, e)| ty.count[*d] >= 100 && e.value.is_finite()).collect();
    let visited: Vec<(f64, f64)> = kept.iter().map(|(d, e)| ((d + 1) as f64, e.value)).collect();
    let band: Vec<(f64, f64, f64)> = kept
        .iter()
        .filter(|(_, e)| e.se.is_finite())
        .map(|(d, e)| ((d + 1) as f64, e.value - e.se, e.value + e.se))
        .collect();
    let mut series = vec![Series {
        label: "simulated network (± 1 standard error)".into(),
        points: visited.clone(),
        color: 0,
        markers: true,
        band,
        ..Default::default()
    }];
    if let Some(p) = out.predictions.as_ref().and_then(|p| p.first()) {
        let dmax = visited.last().map(|v| v.0 as usize).unwrap_or(1);
        let per_delay =
            |v: &[f64]| v.iter().take(dmax).enumerate().map(|(d, &v)| ((d + 1) as f64, v)).collect();
        if let Some(c) = &p.coupled {
            series.push(Series {
                label: "coupled network model".into(),
                points: per_delay(&c.p_event),
                color: 2,
                markers: true,
                ..Default::default()
            });
        }
        series.push(Series {
            label: "paper's model (Bianchi s, independent deliveries)".into(),
            points: per_delay(&p.p_event_bianchi),
            color: 1,
            dashed: true,
            ..Default::default()
        });
    }
    panels.push(Panel::Lines(LinePanel {
        title: "event probability p_γ,d: simulated network against the models".into(),
        x_label: "delay d [periods]".into(),
        y_label: "p_γ,d (loop type 1) [1]".into(),
        series,
        vlines: vec![],
        y_range: Some((0.0, 1.0)),
        x_integer: true,
        ..Default::default()
    }));
    Figure { cols: panels.len(), panels, panel_size: (620, 420) }
}

/// The colour bar of an order-n density map: `φ_d` (or a 2-D marginal) is
/// a probability per unit area of the state plane.
pub const DENSITY_BAR_LABEL: &str = "density [1/state^2]";

/// Order-n `evolve` / `thresholds`: φ_d on the grid (n = 2; the x1–x2
/// marginal for n = 3) with the trigger ellipse `xᵀWx = Δ_{d+1}²` of the
/// next event, per kept delay (at most six), with equal units per pixel on
/// both axes and a labelled colour bar; the radial CDFs against the
/// Gaussian bound; and `tr Cov φ_d` by delay against `tr P̂_d` (the only
/// panel when no density is kept, e.g. particles for n ≥ 4).
pub(crate) fn vector_figure(out: &crate::runs::VectorOutput) -> Figure {
    let th = out.thresholds();
    let w = out.job.plant.weight();
    let mut panels = Vec::new();
    let shown: Vec<&crate::runs::DelayOutput> =
        out.delays.iter().filter(|k| !k.planes.is_empty()).take(6).collect();
    for k in &shown {
        let p = &k.planes[0];
        let (a, b) = p.axes;
        let (x, y) = (&k.coords[a], &k.coords[b]);
        // values are row-major over (axis a, axis b): rows of the heat map run along y = axis b.
        let mut values = vec![0.0; x.len() * y.len()];
        for i in 0..x.len() {
            for j in 0..y.len() {
                values[j * x.len() + i] = p.values[i * y.len() + j];
            }
        }
        let max = values.iter().copied().fold(0.0, f64::max);
        let mut overlay = vec![];
        if let (Some(&delta), 2) = (th.get(k.d), out.job.plant.n()) {
            // xᵀWx = Δ²: x = Δ L⁻ᵀ (cos t, sin t).
            if let Some(l) = w.clone().cholesky().map(|c| c.l()) {
                if let Some(li) = l.transpose().try_inverse() {
                    overlay.push(
                        (0..=120)
                            .map(|s| {
                                let t = std::f64::consts::TAU * s as f64 / 120.0;
                                let (u, v) = (t.cos(), t.sin());
                                (
                                    delta * (li[(0, 0)] * u + li[(0, 1)] * v),
                                    delta * (li[(1, 0)] * u + li[(1, 1)] * v),
                                )
                            })
                            .collect(),
                    );
                }
            }
        }
        panels.push(Panel::Heat(HeatPanel {
            title: format!(
                "φ_{}{}",
                k.d,
                if overlay.is_empty() {
                    String::new()
                } else {
                    format!(", trigger ellipse of Δ_{}", k.d + 1)
                }
            ),
            x_label: format!("x_{} [state units]", a + 1),
            y_label: format!("x_{} [state units]", b + 1),
            x: x.clone(),
            y: y.clone(),
            values,
            range: (0.0, max),
            scale_label: DENSITY_BAR_LABEL.into(),
            overlay,
            equal_aspect: true,
        }));
    }
    if !out.delays.is_empty() {
        panels.push(cdf_panel(&out.delays));
    }
    panels.push(variance_panel(out));
    Figure { cols: 4.min(panels.len()).max(1), panels, panel_size: (480, 420) }
}

/// The radial CDFs of the kept delays (at most six) against the Gaussian bound.
fn cdf_panel(delays: &[crate::runs::DelayOutput]) -> Panel {
    let mut series = Vec::new();
    for (c, k) in delays.iter().take(6).enumerate() {
        series.push(Series {
            label: format!("F_{}(r)", k.d),
            points: k.radius.iter().copied().zip(k.cdf.iter().copied()).collect(),
            color: c,
            dashed: false,
            ..Default::default()
        });
        series.push(Series {
            label: format!("bound N(0, P̂_{})", k.d),
            points: k.radius.iter().copied().zip(k.cdf_bound.iter().copied()).collect(),
            color: c,
            dashed: true,
            ..Default::default()
        });
    }
    Panel::Lines(LinePanel {
        title: "radial CDF P(|x| ≤ r) against the Gaussian bound".into(),
        x_label: "radius r [state units]".into(),
        y_label: "probability [1]".into(),
        series,
        vlines: vec![],
        y_range: Some((0.0, 1.0)),
        ..Default::default()
    })
}

/// `tr Cov φ_d` by delay against Lemma 4's `tr P̂_d` (every engine; the
/// particle engine's ± one standard error dashed): what an order-n run
/// shows when it keeps no densities (particles, any n).
fn variance_panel(out: &crate::runs::VectorOutput) -> Panel {
    let (trace, se): (&[f64], Option<&[f64]>) = match (&out.quadrature, &out.particles) {
        (Some(q), _) => (&q.cov_trace, None),
        (_, Some(p)) => (&p.cov_trace, Some(&p.cov_trace_se)),
        _ => (&[], None),
    };
    let bound = out.job.plant.bound_traces(trace.len().saturating_sub(1));
    let by_d = |v: &[f64]| -> Vec<(f64, f64)> { v.iter().enumerate().map(|(d, &y)| (d as f64, y)).collect() };
    let mut series = vec![
        Series {
            label: "tr Cov φ_d".into(),
            points: by_d(trace),
            color: 0,
            dashed: false,
            ..Default::default()
        },
        Series {
            label: "tr P̂_d (Lemma 4)".into(),
            points: by_d(&bound),
            color: 1,
            dashed: true,
            ..Default::default()
        },
    ];
    if let Some(se) = se {
        for sign in [-1.0, 1.0] {
            let band: Vec<f64> = trace.iter().zip(se).map(|(t, e)| t + sign * e).collect();
            series.push(Series {
                label: String::new(),
                points: by_d(&band),
                color: 0,
                dashed: true,
                ..Default::default()
            });
        }
    }
    Panel::Lines(LinePanel {
        title: format!("order-{} plant: tr Cov φ_d by delay ({})", out.job.plant.n(), out.job.method.name()),
        x_label: "delay d [periods]".into(),
        y_label: "tr Cov φ_d [state²]".into(),
        series,
        vlines: vec![],
        y_range: None,
        ..Default::default()
    })
}

/// `design`: the scanned landscape — for two variables a heat map of the
/// objective with the optimum and the reference design marked, for one a
/// line, beyond that the scanned objective values in increasing order with
/// the optimum's level.
pub(crate) fn design_figure(out: &crate::design::DesignOutput) -> Figure {
    let pb = &out.problem;
    let r = &out.result;
    let l = &r.landscape;
    let cont: Vec<usize> = (0..pb.variables.len()).filter(|&i| !pb.variables[i].integer).collect();
    let title = format!("{} at the design: {:.5}", pb.objective.name(), r.eval.value);
    let finite: Vec<f64> = l.value.iter().copied().filter(|v| v.is_finite()).collect();
    let (lo, hi) = finite.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let (lo, hi) =
        if lo.is_finite() && hi > lo { (lo, hi) } else { (r.eval.value - 1.0, r.eval.value + 1.0) };
    let marker = |x: f64, y: f64, dx: f64, dy: f64| -> Vec<(f64, f64)> {
        (0..=24)
            .map(|k| {
                let t = std::f64::consts::TAU * k as f64 / 24.0;
                (x + dx * t.cos(), y + dy * t.sin())
            })
            .collect()
    };
    let panel = match (l.grid.as_deref(), cont.len()) {
        (Some([ny, nx]), 2) => {
            let ys: Vec<f64> = (0..*ny).map(|i| l.points[i * nx][0]).collect();
            let xs: Vec<f64> = (0..*nx).map(|j| l.points[j][1]).collect();
            let (vy, vx) = (&pb.variables[cont[0]], &pb.variables[cont[1]]);
            let (dx, dy) = (0.02 * (vx.upper - vx.lower), 0.02 * (vy.upper - vy.lower));
            let mut overlay = vec![marker(r.x[cont[1]], r.x[cont[0]], dx, dy)];
            if let Some((xr, _)) = &r.reference {
                overlay.push(marker(xr[cont[1]], xr[cont[0]], 2.0 * dx, 2.0 * dy));
            }
            Panel::Heat(HeatPanel {
                title: format!("{title}; rings: design, reference (larger)"),
                x_label: format!("{} [1]", vx.key),
                y_label: format!("{} [1]", vy.key),
                x: xs,
                y: ys,
                values: l.value.iter().map(|v| if v.is_finite() { *v } else { hi }).collect(),
                range: (lo, hi),
                scale_label: "objective (infeasible: top colour)".into(),
                overlay,
                equal_aspect: false,
            })
        }
        (_, 1) => Panel::Lines(LinePanel {
            title,
            x_label: format!("{} [1]", pb.variables[cont[0]].key),
            y_label: "objective".into(),
            series: vec![Series {
                label: "scan".into(),
                points: l
                    .points
                    .iter()
                    .zip(&l.value)
                    .filter(|(_, v)| v.is_finite())
                    .map(|(p, v)| (p[0], *v))
                    .collect(),
                color: 0,
                dashed: false,
                ..Default::default()
            }],
            vlines: vec![r.x[cont[0]]],
            y_range: None,
            ..Default::default()
        }),
        _ => {
            let mut sorted = finite.clone();
            sorted.sort_by(f64::total_cmp);
            Panel::Lines(LinePanel {
                title,
                x_label: "scan point, by objective [1]".into(),
                y_label: "objective".into(),
                series: vec![
                    Series {
                        label: "scanned points".into(),
                        points: sorted.iter().enumerate().map(|(i, v)| (i as f64, *v)).collect(),
                        color: 0,
                        dashed: false,
                        ..Default::default()
                    },
                    Series {
                        label: "design".into(),
                        points: vec![(0.0, r.eval.value), (sorted.len().max(1) as f64, r.eval.value)],
                        color: 1,
                        dashed: true,
                        ..Default::default()
                    },
                ],
                vlines: vec![],
                y_range: None,
                ..Default::default()
            })
        }
    };
    Figure { panels: vec![panel], cols: 1, panel_size: (720, 560) }
}
