//! Issue 18, order-n plants: the grid engine within `numerics.max_memory`,
//! `--plot` for any order, the slow cliffs (engine choice, trimmed default
//! outputs), finite densities for huge noise, and density maps drawn at
//! equal units per pixel with a labelled colour bar.

mod common;
use common::etde;
use std::path::Path;
use std::time::{Duration, Instant};

const ORDER2: &str = "[system]\nA = [[1.1, 0.6], [-0.3, 0.9]]\nnoise_cov = [[1.0, 0.4], [0.4, 0.6]]\n\
    trigger_weight = [[1.0, 0.2], [0.2, 1.5]]\n[network]\npersistence = 1.0\nbusy = 0.5\n";

/// Run `etde` in `dir`, killed after `limit`: `Some((code, stdout, stderr))`,
/// `None` when it ran past the limit (a hang).
fn etde_within(dir: &Path, args: &[&str], limit: Duration) -> Option<(i32, String, String)> {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
        .args(args)
        .current_dir(dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run etde");
    let t0 = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            let out = child.wait_with_output().expect("output");
            return Some((
                out.status.code().unwrap_or(-1),
                String::from_utf8_lossy(&out.stdout).into_owned(),
                String::from_utf8_lossy(&out.stderr).into_owned(),
            ));
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn read(f: &hdf5::File, name: &str) -> Vec<f64> {
    f.dataset(name).unwrap().read_raw().unwrap()
}

#[test]
fn grid_engine_refuses_a_lattice_over_numerics_max_memory() {
    // 18.1: the grid engine ignored max_memory (7.5 GB, abort). 1 MiB holds
    // no lattice of this plant with the refined run beside it.
    let t = tempfile::tempdir().unwrap();
    let job = format!(
        "{ORDER2}[thresholds]\nvalues = [1.2, 1.0, 1.4, 1.1, 1.6, 1.3]\n[numerics]\nmethod = \"grid\"\nmax_memory = 1048576\n"
    );
    std::fs::write(t.path().join("g.toml"), job).unwrap();
    let (code, _, err) = etde(t.path(), &["evolve", "g.toml", "-o", "g.h5", "-q"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("numerics.max_memory") && err.contains("needs about"), "{err}");
    assert!(!t.path().join("g.h5").exists());
    // Within the default limit the same job runs.
    let job = format!(
        "{ORDER2}[thresholds]\nvalues = [1.2, 1.0, 1.4, 1.1, 1.6, 1.3]\n[numerics]\nmethod = \"grid\"\n"
    );
    std::fs::write(t.path().join("h.toml"), job).unwrap();
    let (code, _, err) = etde(t.path(), &["evolve", "h.toml", "-o", "h.h5", "-q"]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn plot_of_an_order_4_plant_ends_with_a_figure() {
    // 18.2: --plot spun forever in plotters' tick search on the empty CDF
    // panel's infinite range (the particle engine keeps no densities).
    let t = tempfile::tempdir().unwrap();
    let job = "[system]\nA = [[0.5,0,0,0],[0,0.5,0,0],[0,0,0.5,0],[0,0,0,0.5]]\n\
        noise_cov = [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]\n[network]\ndelivery = 0.8\n\
        [thresholds]\nvalues = [2.0]\ndelays = 3\n";
    std::fs::write(t.path().join("p.toml"), job).unwrap();
    let got =
        etde_within(t.path(), &["evolve", "p.toml", "-o", "p.h5", "-q", "--plot"], Duration::from_secs(60));
    let (code, _, err) = got.expect("evolve --plot of an order-4 plant ran past 60 s");
    assert_eq!(code, 0, "{err}");
    let svg = std::fs::read_to_string(t.path().join("p_densities.svg")).unwrap();
    assert!(svg.contains("tr Cov φ_d by delay"), "the variance panel is drawn");
    assert!(t.path().join("p_densities.png").exists());
}

#[test]
fn a_tiny_target_synthesis_is_fast_on_the_engine_chosen_for_it() {
    // 18.5: p_event = 1e-10 at D = 3 took 70 s (the root-find ran all its
    // iterations on p itself, each on a ball rule 15 σ wide); the grid
    // engine, chosen when no method is named, takes about a second.
    let t = tempfile::tempdir().unwrap();
    let job = format!("{ORDER2}[policy]\nkind = \"constant\"\np_event = 1e-10\n[thresholds]\ndelays = 3\n");
    std::fs::write(t.path().join("t.toml"), job).unwrap();
    let got = etde_within(t.path(), &["thresholds", "t.toml", "-o", "t.h5"], Duration::from_secs(60));
    let (code, out, err) = got.expect("thresholds with p_event = 1e-10 ran past 60 s");
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("method grid"), "{out}");
    let f = hdf5::File::open(t.path().join("t.h5")).unwrap();
    for p in read(&f, "thresholds/p_event") {
        assert!((p / 1e-10 - 1.0).abs() < 1e-3, "achieved p_event {p:e} for the target 1e-10");
    }
    // The engine named keeps the quadrature, whose root-find now stops at
    // p's rounding floor: the same thresholds to the engines' accuracy.
    let job1 = format!("{ORDER2}[policy]\nkind = \"constant\"\np_event = 1e-10\n[thresholds]\ndelays = 1\n[numerics]\nmethod = \"quadrature\"\n");
    std::fs::write(t.path().join("q.toml"), job1).unwrap();
    let got = etde_within(t.path(), &["thresholds", "q.toml", "-o", "q.h5", "-q"], Duration::from_secs(60));
    let (code, _, err) = got.expect("quadrature synthesis at D = 1 ran past 60 s");
    assert_eq!(code, 0, "{err}");
    let q = hdf5::File::open(t.path().join("q.h5")).unwrap();
    let (dq, dg) = (read(&q, "thresholds/delta")[0], read(&f, "thresholds/delta")[0]);
    assert!((dq / dg - 1.0).abs() < 1e-5, "Δ_1 quadrature {dq} vs grid {dg}");
}

#[test]
fn default_densities_of_a_long_order_n_run_are_trimmed_with_a_note() {
    // 18.5: D = 60 spent 270 of its 290 s writing 61 default density grids
    // (each a mixture of d × nodes Gaussians on 81² points and CDF shells).
    let t = tempfile::tempdir().unwrap();
    let job = format!("{ORDER2}[thresholds]\nvalues = [1.2, 1.0, 1.4, 1.1, 1.6, 1.3]\ndelays = 20\n");
    std::fs::write(t.path().join("l.toml"), &job).unwrap();
    let (code, _, err) = etde(t.path(), &["evolve", "l.toml", "-o", "l.h5"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("[output] densities"), "{err}");
    let f = hdf5::File::open(t.path().join("l.h5")).unwrap();
    assert!(f.dataset("density/d_0/phi").is_ok());
    assert!(f.dataset("density/d_20/phi").is_err(), "the default writes the early delays only");
    // Asked for, a late one is written.
    std::fs::write(t.path().join("m.toml"), format!("{job}[output]\ndensities = [20]\n")).unwrap();
    let (code, _, err) = etde(t.path(), &["evolve", "m.toml", "-o", "m.h5", "-q"]);
    assert_eq!(code, 0, "{err}");
    let f = hdf5::File::open(t.path().join("m.h5")).unwrap();
    assert_eq!(f.dataset("density/d_20/phi").unwrap().shape(), vec![81, 81]);
}

#[test]
fn huge_noise_stores_finite_densities() {
    // 18.9: noise_cov 1e200 stored NaN densities with exit 0 (det of a 2×2
    // block overflowed). The density at the mean of N(0, 1e200 I) pushed
    // stays about 1/(2π · 1e200 · …), finite and positive.
    let t = tempfile::tempdir().unwrap();
    let job = "[system]\nA = [[1.1, 0.6], [-0.3, 0.9]]\nnoise_cov = 1e200\n\
        trigger_weight = [[1.0, 0.2], [0.2, 1.5]]\n[network]\npersistence = 1.0\nbusy = 0.5\n\
        [thresholds]\nvalues = [1.2, 1.0, 1.4, 1.1, 1.6, 1.3]\n";
    std::fs::write(t.path().join("n.toml"), job).unwrap();
    let (code, _, err) = etde(t.path(), &["evolve", "n.toml", "-o", "n.h5", "-q"]);
    assert_eq!(code, 0, "{err}");
    let f = hdf5::File::open(t.path().join("n.h5")).unwrap();
    for d in 0..=6 {
        let v = read(&f, &format!("density/d_{d}/phi"));
        assert!(v.iter().all(|x| x.is_finite() && *x >= 0.0), "d = {d}");
        assert!(v.iter().any(|x| *x > 0.0), "d = {d}");
    }
    // φ_0 = N(0, 1e200 I) at its centre: 1/(2π 1e200).
    let v = read(&f, "density/d_0/phi");
    let centre = v[40 * 81 + 40];
    let want = 1.0 / (std::f64::consts::TAU * 1e200);
    assert!((centre / want - 1.0).abs() < 1e-12, "{centre:e} vs {want:e}");
}

/// `(width, height)` of every `<rect>` in an SVG.
fn rects(svg: &str) -> Vec<(f64, f64)> {
    let attr = |tag: &str, name: &str| -> Option<f64> {
        let k = tag.find(&format!(" {name}=\""))? + name.len() + 3;
        tag[k..].split('"').next()?.parse().ok()
    };
    svg.split("<rect").skip(1).filter_map(|t| Some((attr(t, "width")?, attr(t, "height")?))).collect()
}

#[test]
fn density_maps_draw_equal_units_per_pixel_and_label_the_colour_bar() {
    // 18.22: a 21 × 6 map of unit cells was drawn 21 cells wide and 6 high
    // over the same panel (cells 4× taller than wide); the colour bar had
    // no label.
    use etde::output::plot::{heat_svg, HeatPanel};
    let (nx, ny) = (21, 6);
    let panel = HeatPanel {
        title: "unit cells".into(),
        x_label: "x1 [state]".into(),
        y_label: "x2 [state]".into(),
        x: (0..nx).map(f64::from).collect(),
        y: (0..ny).map(f64::from).collect(),
        values: (0..nx * ny).map(f64::from).collect(),
        range: (0.0, f64::from(nx * ny)),
        scale_label: etde::output::figures::DENSITY_BAR_LABEL.into(),
        overlay: vec![],
        equal_aspect: true,
    };
    let (svg, layout) = heat_svg(&panel, (480, 420)).unwrap();
    let (w, h) = (f64::from(layout.plot_px.0), f64::from(layout.plot_px.1));
    let sx = (layout.x_range.1 - layout.x_range.0) / w;
    let sy = (layout.y_range.1 - layout.y_range.0) / h;
    assert!((sx / sy - 1.0).abs() < 1e-12, "units per pixel: x {sx}, y {sy}");
    assert!(
        layout.x_range.0 <= -0.5
            && layout.x_range.1 >= 20.5
            && layout.y_range.0 <= -0.5
            && layout.y_range.1 >= 5.5
    );
    // The drawn cells: as wide as high, up to a pixel of rounding.
    let cells: Vec<(f64, f64)> =
        rects(&svg).into_iter().filter(|(a, b)| *a > 3.0 && *a < 60.0 && *b > 3.0).collect();
    assert!(cells.len() >= (nx * ny) as usize, "{} cells", cells.len());
    let square = cells.iter().filter(|(a, b)| (a - b).abs() <= 1.5).count();
    assert!(square >= (nx * ny) as usize, "only {square} of {} cells are square", cells.len());
    assert_eq!(layout.bar_label, "density [1/state^2]");
    assert!(svg.contains("density [1/state^2]"), "the colour bar's label is drawn");
    // A real order-2 run's figure carries the label.
    let t = tempfile::tempdir().unwrap();
    let job = format!("{ORDER2}[thresholds]\nvalues = [1.2, 1.0, 1.4]\n");
    std::fs::write(t.path().join("o.toml"), job).unwrap();
    let (code, _, err) = etde(t.path(), &["evolve", "o.toml", "-o", "o.h5", "-q", "--plot"]);
    assert_eq!(code, 0, "{err}");
    let svg = std::fs::read_to_string(t.path().join("o_densities.svg")).unwrap();
    assert!(svg.contains("density [1/state^2]"), "colour bar label in the evolve figure");
}
