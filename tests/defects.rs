//! Regression tests of the quiet defects of issue 19 (each failed before
//! its fix): serialisation failures behind point ids, NaN hidden by
//! `fold(0.0, f64::max)`, `central_mass`'s ignored arguments, citations of
//! a file that is not in the repository.

use etde::batch::sweep::{canonical_text, point_id};
use etde::batch::BatchCommand;
use etde::engine::scalar::{central_mass, Density1};
use etde::model::fixed_point::{FixedPointParams, FixedPointState};
use etde_kernels::{normal, Grid1};
use toml::value::Datetime;
use toml::{Table, Value};

#[test]
fn a_job_toml_cannot_write_has_no_point_id() {
    // A datetime with no date, time or offset prints as "", which TOML
    // cannot read back: the writer refuses it. Its point id used to be the
    // hash of the empty text (shared by every such job).
    let mut job = Table::new();
    job.insert("when".into(), Value::Datetime(Datetime { date: None, time: None, offset: None }));
    let err = canonical_text(&job).unwrap_err().to_string();
    assert!(err.contains("cannot be written as TOML"), "{err}");
}

#[test]
fn point_ids_of_ordinary_jobs_are_unchanged() {
    // The id is SHA-256 over the command and the key-sorted text, as before
    // (the merged file's points/id depends on it).
    let job: Table = toml::from_str("[system]\nnoise_cov = 1.0\nA = 1.5\n").unwrap();
    let text = canonical_text(&job).unwrap();
    assert_eq!(text, "[system]\nA = 1.5\nnoise_cov = 1.0\n");
    let id = point_id(BatchCommand::parse("evolve").unwrap(), &text);
    assert_eq!(id.len(), 32);
    assert_eq!(id, point_id(BatchCommand::parse("evolve").unwrap(), "[system]\nA = 1.5\nnoise_cov = 1.0\n"));
}

#[test]
fn a_fixed_point_residual_with_a_nan_component_is_nan() {
    // The residual max |x' − x| is the iteration's error estimate: a NaN
    // component must not leave the finite one as "the" residual.
    let mut st = FixedPointState::new(vec![f64::NAN, 0.5]);
    st.step(&FixedPointParams::default(), &mut |_| Ok(vec![0.3, 0.3])).unwrap();
    assert!(st.residual.is_nan(), "residual {}", st.residual);
}

#[test]
fn central_mass_of_a_gaussian_is_the_normal_central_mass() {
    // `central_mass(den, radii)`: the density carries its band limit (the
    // noise variance and spectral cut it used to take were ignored).
    let var = 1.7;
    let grid = Grid1::with_half_width(512, 12.0 * f64::sqrt(var)).unwrap();
    let values = grid.points().iter().map(|&x| normal::pdf(x, var)).collect();
    let den = Density1::new(grid, values, 0.0, var, normal::band_limit(var, 1e-18));
    let radii = [0.0, 0.3, 1.0, 2.5, 4.0];
    let got = central_mass(&den, &radii).unwrap();
    for (r, g) in radii.iter().zip(&got) {
        let want = normal::central_mass(*r, var);
        assert!((g - want).abs() < 1e-14, "r = {r}: {g} vs {want}");
    }
}

/// Every file under `dir` (recursively) with its text.
fn sources(dir: &std::path::Path, out: &mut Vec<(String, String)>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            sources(&p, out);
        } else if let Ok(t) = std::fs::read_to_string(&p) {
            out.push((p.display().to_string(), t));
        }
    }
}

#[test]
fn the_code_cites_no_design_file_outside_the_repository() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for d in ["src", "tests", "benches", "examples", "kernels/src", "kernels/tests"] {
        sources(&root.join(d), &mut files);
    }
    assert!(files.len() > 50, "found {} files", files.len());
    // Spelled in pieces so that this file does not cite it either.
    let name = ["DESIGN", ".md"].concat();
    let section = ["DESIGN", " §"].concat();
    let erratum = ["DESIGN", " erratum"].concat();
    let shared = ["..", "/shared"].concat();
    let mut hits = Vec::new();
    for (path, text) in &files {
        for (k, line) in text.lines().enumerate() {
            if [&name, &section, &erratum, &shared].iter().any(|s| line.contains(s.as_str())) {
                hits.push(format!("{path}:{}: {line}", k + 1));
            }
        }
    }
    assert!(
        root.join(&name).exists() || hits.is_empty(),
        "citations of a file not in the repository:\n{}",
        hits.join("\n")
    );
}

const PAPER: &str =
    "[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = 0.4\nattempts = 10\n";

fn design_problem(text: &str) -> etde::design::DesignProblem {
    etde::design::DesignProblem::new(&text.parse().unwrap()).unwrap()
}

#[test]
fn an_unstable_design_point_is_infeasible_not_an_error() {
    // p_γ = 0.45, pα = 0.05: (1 − p s) A² = 1.87 ≥ 1, the density outgrows
    // the grid and the thresholds cannot be synthesised: infeasible (the
    // search ranks it DESIGN_INFEASIBLE_COST), not an error.
    let pb = design_problem(&format!(
        "{PAPER}[policy]\nkind = \"constant\"\np_event = 0.8\n[design]\n\
         variables = {{ \"policy.p_event\" = [0.45, 0.99], \"network.persistence\" = [0.05, 1.0] }}\n"
    ));
    match etde::design::evaluate_point(&pb, &[0.45, 0.05], &etde::progress::Progress::off()).unwrap() {
        etde::design::Point::Infeasible(why) => assert!(why.contains("(1 - p s) A^2"), "{why}"),
        etde::design::Point::Evaluated(e) => panic!("evaluated: {e:?}"),
    }
    assert!(etde::design::evaluate(&pb, &[0.45, 0.05], &etde::progress::Progress::off())
        .unwrap_err()
        .to_string()
        .contains("infeasible"));
}

#[test]
fn a_design_box_with_invalid_jobs_is_an_error_not_infeasible_points() {
    // Additive policy p_γ,d = 0.5 + η + … : η ≥ 0.5 makes targets ≥ 1, a bad
    // job (Invalid), which must reach the user instead of being scored as
    // an infeasible point (the search used to return a design regardless).
    let pb = design_problem(&format!(
        "{PAPER}[policy]\nkind = \"additive\"\np_event = 0.5\neta = 0.1\n[design]\nscan = 5\n\
         variables = {{ \"policy.eta\" = [-0.5, 0.9] }}\n"
    ));
    let err = etde::design::optimize(&pb, etde::par::Par::Seq, &etde::progress::Progress::off())
        .map(|r| r.x)
        .unwrap_err();
    assert!(matches!(err, etde::EtdeError::Invalid { .. }), "{err}");
}

/// Issue 19: a warning was printed once per evolution (the thresholds and
/// the two network models' predictions beside a simulation: up to 12
/// times); each distinct warning is now printed once per process.
#[test]
fn each_warning_of_a_simulation_is_printed_once() {
    let dir = tempfile::tempdir().unwrap();
    let job = dir.path().join("j.toml");
    std::fs::write(
        &job,
        "[system]\nA = 0.9\nnoise_cov = 1.0\nB = 1.0\n[network]\nnodes = 2\npersistence = 0.4\nattempts = 2\n\
         [policy]\nkind = \"constant\"\np_event = 1e-25\n[thresholds]\ndelays = 12\n\
         [simulate]\nperiods = 2000\nwarmup = 20\nreplications = 2\nseed = 7\n",
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
        .args(["simulate", job.to_str().unwrap(), "-o", dir.path().join("o.h5").to_str().unwrap()])
        .env_remove("ETDE_LOG")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    // The text after the timestamp and level of each warning line.
    let warnings: Vec<&str> = err.lines().filter_map(|l| l.split_once("WARN ").map(|(_, w)| w)).collect();
    assert!(warnings.iter().any(|w| w.contains("clipped")), "the job warns: {err}");
    let distinct: std::collections::BTreeSet<&&str> = warnings.iter().collect();
    assert_eq!(distinct.len(), warnings.len(), "a warning printed twice:\n{err}");
}
