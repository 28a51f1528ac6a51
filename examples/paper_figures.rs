//! The seed paper's figures drawn from etde's results, into a folder (PNG
//! and SVG each; the guide's "Paper figures" chapter shows them beside the
//! paper's captions):
//!
//! ```sh
//! cargo run --release --example paper_figures -- [OUT_DIR] [--dpi N]
//! ```
//!
//! `OUT_DIR` defaults to `paper_figures/` (created if missing; files in it
//! with the figures' names are replaced, each written under a temporary
//! name and renamed when complete). Every figure is computed here,
//! by the same commands a user runs (the registry's in-process runs), in
//! well under a minute on two cores.

use etde::commands::{self, Context, Finished, Job, Options};
use etde::output::plot::{save_to, Figure, LinePanel, Panel, Series};
use etde::par::Par;
use etde::progress::Progress;
use std::path::{Path, PathBuf};

/// The paper's constant-policy network (Example 5: M = 5, A = 1.5,
/// R = 10, persistence 0.4, p_γ = 0.8), simulated on the real network.
const SIM_RESULTS: &str =
    "[system]\nA = 1.5\nnoise_cov = 1.0\nB = 1.0\n[network]\nnodes = 5\npersistence = 0.4\n\
    attempts = 10\n[policy]\nkind = \"constant\"\np_event = 0.8\n[thresholds]\ndelays = 12\n\
    [simulate]\nperiods = 20000\nwarmup = 200\nreplications = 40\nseed = 7\ntraces = 0\n";

/// Example 1 (MultiX): A = 1, B = 1, Σw = 1, Δ_d = 0.25, R = 10; the
/// paper gives no persistence: 0.4 here.
fn multix_job(m: usize) -> String {
    format!(
        "[system]\nA = 1.0\nB = 1.0\nnoise_cov = 1.0\n[network]\nnodes = {m}\npersistence = 0.4\nattempts = 10\n\
         [thresholds]\nvalues = [0.25]\ndelays = 60\n[simulate]\nperiods = 1000\nwarmup = 0\nreplications = 2\n\
         seed = 5\ntraces = 1\n"
    )
}

/// The region of Example 5 (M = 5, R = 10, the paper's model) at plant `a`.
fn region_job(a: f64) -> String {
    format!(
        "[system]\nA = {a}\nnoise_cov = 1.0\n[network]\nnodes = 5\nattempts = 10\nmodel = \"bianchi\"\n\
         [region]\np_event_points = 101\npersistence_points = 101\np_event_range = [0.01, 1.0]\n\
         persistence_range = [0.01, 1.0]\n"
    )
}

/// A registered command's run of `text`, in process.
fn run(cmd: &str, text: &str) -> Box<dyn Finished> {
    let c = commands::find(cmd).expect("a registered command");
    let job = Job::parse(text.to_string(), None).expect("the gallery's job parses");
    let (prepared, _) = c.prepare_dyn(&job, &Options { plot: true, flags: vec![] }).expect("a valid job");
    prepared.run(Context { par: Par::Rayon, progress: &Progress::off() }).expect("the run")
}

/// The idle-state ratio `1 − p_γ,D s` of the paper's model at the end of
/// the horizon (Theorem 2 asks for it below `1/(1 + ρ²)`): `etde evolve`
/// of the MultiX loop with the network's fixed point `s`.
fn idle_ratio(m: usize) -> f64 {
    let job = multix_job(m);
    let text = job.split("[simulate]").next().unwrap_or_default();
    let ev = commands::evolve_from_text(text).expect("evolve");
    let l = &ev.loops[0];
    1.0 - l.result.p_event.last().copied().unwrap_or(f64::NAN) * l.problem.delivery
}

/// MultiX: one state trace per network size, on one y scale.
fn multix() -> Figure {
    let sizes = [2usize, 4, 6, 8, 10];
    let traces: Vec<Vec<f64>> = sizes
        .iter()
        .map(|&m| {
            commands::simulate_from_text(&multix_job(m), Par::Rayon).expect("simulate").result.traces[0]
                .clone()
        })
        .collect();
    let top = traces.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs())) * 1.05;
    let panels = sizes
        .iter()
        .zip(&traces)
        .enumerate()
        .map(|(c, (&m, trace))| {
            Panel::Lines(LinePanel {
                title: format!("M = {m}: idle ratio 1 − p_γ,∞ s = {:.3}", idle_ratio(m)),
                x_label: "period k".into(),
                y_label: "state x_k of loop 1 [state units]".into(),
                series: vec![Series {
                    label: String::new(),
                    points: trace.iter().enumerate().map(|(k, &v)| (k as f64, v)).collect(),
                    color: c,
                    ..Default::default()
                }],
                y_range: Some((-top, top)),
                x_integer: true,
                ..Default::default()
            })
        })
        .collect();
    Figure { panels, cols: 5, panel_size: (380, 320) }
}

/// LowerBoundpI0: Remark 3's bound `π(I,0) > ρ²/(1 + ρ²)` against `ρ(A)`,
/// with the reliability etde computes for the paper's design (p_γ = 0.8,
/// persistence 0.4, M = 5, R = 10, Bianchi's model) at three plants.
fn lower_bound() -> Figure {
    let curve: Vec<(f64, f64)> =
        (0..=200).map(|k| 4.0 * f64::from(k) / 200.0).map(|r| (r, r * r / (1.0 + r * r))).collect();
    let mut points = Vec::new();
    for a in [1.25, 1.5, 2.0] {
        let text = SIM_RESULTS.replace("A = 1.5", &format!("A = {a}"));
        let text = text.split("[simulate]").next().unwrap_or_default();
        let out = commands::thresholds_from_text(text).expect("thresholds");
        points.push((a, out.loops[0].idle.pi_idle[0]));
    }
    Figure {
        panels: vec![Panel::Lines(LinePanel {
            title: "sufficient reliability: π(I,0) > ρ(A)² / (1 + ρ(A)²) (Remark 3)".into(),
            x_label: "spectral radius ρ(A) [1]".into(),
            y_label: "network reliability π(I,0) [1]".into(),
            series: vec![
                Series {
                    label: "bound ρ²/(1 + ρ²)".into(), points: curve, color: 0, ..Default::default()
                },
                Series {
                    label: "etde: the paper's design (p_γ = 0.8, p_α = 0.4) at ρ = 1.25, 1.5, 2".into(),
                    points,
                    color: 1,
                    dashed: true,
                    markers: true,
                    ..Default::default()
                },
            ],
            y_range: Some((0.0, 1.0)),
            ..Default::default()
        })],
        cols: 1,
        panel_size: (760, 460),
    }
}

/// Draw every figure into `out` at `dpi`: the PNG paths, in order.
pub fn draw_all(out: &Path, dpi: u32) -> Vec<PathBuf> {
    std::fs::create_dir_all(out).expect("the output folder");
    let mut written = Vec::new();
    // Each figure under temporary names, renamed when both files are complete.
    let mut save = |name: &str, fig: Figure| {
        let (png, svg) = (out.join(format!("{name}.png")), out.join(format!("{name}.svg")));
        let (tp, ts) = (out.join(format!(".{name}.tmp.png")), out.join(format!(".{name}.tmp.svg")));
        save_to(&fig, &tp, &ts, dpi).expect("the figure");
        std::fs::rename(&tp, &png).and_then(|()| std::fs::rename(&ts, &svg)).expect("the figure's rename");
        written.push(png);
    };
    let sim = run("simulate", SIM_RESULTS);
    save("SimResults", sim.figure(0).expect("simulate's figure"));
    let th = run("thresholds", SIM_RESULTS.split("[simulate]").next().unwrap_or_default());
    save("SimResults_thresholds", th.figure(0).expect("thresholds' figure"));
    let maj = run("majorize", include_str!("../data/majorize_example.toml"));
    save("CompCDF", maj.figure(0).expect("majorize's figure"));
    save("LowerBoundpI0", lower_bound());
    save(
        "pSuccessMap",
        run("region", include_str!("../data/region_example.toml")).figure(0).expect("region"),
    );
    for a in [1.25, 2.0] {
        save(&format!("Comparison_A{a}"), run("region", &region_job(a)).figure(0).expect("region"));
    }
    save("MultiX", multix());
    written
}

#[allow(dead_code)] // the tests include this file for `draw_all`
fn main() {
    let mut args = std::env::args().skip(1);
    let (mut out, mut dpi) = (PathBuf::from("paper_figures"), etde::output::plot::BASE_DPI);
    while let Some(a) = args.next() {
        if a == "--dpi" {
            dpi =
                args.next().and_then(|v| v.parse().ok()).filter(|v| (48..=1200).contains(v)).unwrap_or_else(
                    || {
                        eprintln!("--dpi: expected 48 to 1200");
                        std::process::exit(2)
                    },
                );
        } else {
            out = PathBuf::from(a);
        }
    }
    let t0 = std::time::Instant::now();
    for png in draw_all(&out, dpi) {
        println!("{}", png.display());
    }
    println!("paper figures in {} ({:.1} s)", out.display(), t0.elapsed().as_secs_f64());
}
