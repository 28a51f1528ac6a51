//! Issue 18, inputs and messages (items 11–15, and 9 for `simulate`): what
//! the job-file corpus (tests/corpus/r2-*) cannot hold: `-o` folders, `-q`,
//! the sections rule of every command, number formats in the tables.
//! Every run happens in the test's own temp folder.

mod common;

use common::{etde, files_in};
use std::path::Path;

const EVOLVE_JOB: &str = "[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\nbusy = 0.6\npersistence = 1.0\n\
                          [thresholds]\nvalues = [1.0]\ndelays = 6\n";

fn data(name: &str) -> String {
    std::fs::read_to_string(format!("{}/data/{name}", env!("CARGO_MANIFEST_DIR"))).expect("example job")
}

fn nothing_written(dir: &Path) {
    let left: Vec<String> =
        files_in(dir).into_iter().filter(|n| n.contains(".tmp-") || n.ends_with(".h5")).collect();
    assert!(left.is_empty(), "files left: {left:?}");
}

// ---- item 13: -o in a missing, non-folder or read-only folder ----------------

#[test]
fn output_in_a_missing_folder_is_bad_input_in_words() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("job.toml"), EVOLVE_JOB).unwrap();
    let (code, _, stderr) = etde(d, &["evolve", "job.toml", "-o", "no/such/out.h5"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("output folder no/such does not exist"), "{stderr}");
    assert!(!stderr.contains("HDF5") && !stderr.contains("H5"), "a raw HDF5 error: {stderr}");
    nothing_written(d);
    std::fs::write(d.join("plain"), "x").unwrap();
    let (code, _, stderr) = etde(d, &["evolve", "job.toml", "-o", "plain/out.h5"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("plain is not a folder"), "{stderr}");
}

#[test]
fn output_in_a_read_only_folder_is_bad_input_in_words() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("job.toml"), EVOLVE_JOB).unwrap();
    let ro = d.join("ro");
    std::fs::create_dir(&ro).unwrap();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    // Root writes through permission bits: then mount a small read-only
    // tmpfs inside this test's own folder (unmounted when dropped).
    let writable = std::fs::write(ro.join("probe"), "x").is_ok();
    let mounted = if writable { common::mount_tmpfs(&d.join("ro_mount"), "ro,size=16k") } else { None };
    let target =
        if !writable { Some(ro.join("out.h5")) } else { mounted.as_ref().map(|m| m.0.join("out.h5")) };
    let Some(target) = target else {
        common::skip(
            "read-only-folder",
            "every folder here is writable and a read-only tmpfs cannot be mounted (root without mount rights)",
        );
        return;
    };
    let t = target.display().to_string();
    let (code, _, stderr) = etde(d, &["evolve", "job.toml", "-o", &t]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("not writable") || stderr.contains("read-only"), "{stderr}");
    assert!(!stderr.contains("HDF5"), "{stderr}");
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
}

// ---- item 15: -q is errors only -----------------------------------------------

#[test]
fn quiet_prints_no_warnings() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Δ_2 = 40 lies beyond the grid: clipped, with WARN lines.
    std::fs::write(
        d.join("job.toml"),
        "[system]\nA = 0.5\nnoise_cov = 1.0\n[network]\npersistence = 1.0\nbusy = 0.6\n\
         [thresholds]\nvalues = [1.0, 40.0, 1.0]\ndelays = 3\n",
    )
    .unwrap();
    let (code, _, loud) = etde(d, &["evolve", "job.toml", "-o", "a.h5"]);
    assert_eq!(code, 0, "{loud}");
    assert!(loud.contains("WARN"), "the job warns without -q: {loud}");
    let (code, stdout, stderr) = etde(d, &["evolve", "job.toml", "-o", "b.h5", "-q"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.is_empty() && stdout.is_empty(), "-q printed: {stdout}{stderr}");
    assert!(d.join("b.h5").is_file());
}

// ---- item 14: one rule of sections per command -------------------------------

/// The documented rule (`docs/guide/src/job-file.md`, "Rules"): per command, the sections it reads and the
/// ones it tolerates (a note); anything else is refused.
const RULE: &[(&str, &[&str], &[&str])] = &[
    (
        "evolve",
        &["system", "systems", "network", "thresholds", "numerics", "output"],
        &["simulate", "majorize"],
    ),
    (
        "majorize",
        &["system", "systems", "network", "thresholds", "numerics", "output", "majorize"],
        &["simulate"],
    ),
    (
        "thresholds",
        &["system", "systems", "network", "policy", "thresholds", "numerics", "output"],
        &["simulate", "design"],
    ),
    ("region", &["system", "network", "region", "numerics"], &[]),
    (
        "design",
        &["system", "systems", "network", "policy", "numerics", "design", "simulate"],
        &["thresholds", "output"],
    ),
    (
        "simulate",
        &["system", "systems", "network", "policy", "thresholds", "simulate", "numerics"],
        &["output", "majorize", "design"],
    ),
];

const SECTION_TEXT: &[(&str, &str)] = &[
    ("system", "[system]\nA = 1.0\n"),
    ("systems", "[[systems]]\nA = 1.0\n"),
    ("network", "[network]\nnodes = 2\n"),
    ("policy", "[policy]\nkind = \"constant\"\n"),
    ("thresholds", "[thresholds]\ndelays = 3\n"),
    ("simulate", "[simulate]\nperiods = 10\n"),
    ("numerics", "[numerics]\nhorizon_tol = 1e-9\n"),
    ("majorize", "[majorize]\nradius_points = 8\n"),
    ("region", "[region]\np_event_points = 3\n"),
    ("output", "[output]\ndensities = \"none\"\n"),
    ("design", "[design]\nscan = 3\n"),
];

#[test]
fn every_command_reads_tolerates_or_refuses_each_section_as_documented() {
    for (command, reads, tolerates) in RULE {
        for (section, text) in SECTION_TEXT {
            let job = etde::config::parse(text).unwrap();
            let got = etde::config::check_sections(&job, command);
            if reads.contains(section) {
                assert_eq!(got.unwrap(), Vec::<String>::new(), "{command} reads [{section}]");
            } else if tolerates.contains(section) {
                let notes = got.unwrap();
                assert_eq!(notes.len(), 1, "{command} tolerates [{section}]: {notes:?}");
                assert!(notes[0].contains(&format!("[{section}]")), "{notes:?}");
            } else {
                let e = got.expect_err(&format!("{command} refuses [{section}]")).to_string();
                assert!(e.contains(&format!("[{section}]")) && e.contains(&format!("`{command}`")), "{e}");
                for r in *reads {
                    assert!(e.contains(&format!("[{r}]")), "{command}: the error lists [{r}]: {e}");
                }
            }
        }
    }
}

#[test]
fn loop_table_keys_follow_the_rule() {
    let job = |extra: &str| etde::config::parse(&format!("[system]\nA = 1.0\n{extra}")).unwrap();
    // evolve tolerates the simulation's plant keys, with a note naming them.
    let notes = etde::config::check_sections(&job("B = 1.0\nL = 0.5\n"), "evolve").unwrap();
    assert_eq!(notes.len(), 2, "{notes:?}");
    assert!(notes[0].contains("system.B") && notes[0].contains("simulate"), "{notes:?}");
    // region reads A and noise_cov only.
    let e = etde::config::check_sections(&job("L = 0.5\n"), "region").unwrap_err().to_string();
    assert!(e.contains("system.L") && e.contains("`region`"), "{e}");
    // simulate reads them.
    assert!(etde::config::check_sections(&job("B = 1.0\nL = 0.5\n"), "simulate").unwrap().is_empty());
}

#[test]
fn an_unread_section_is_refused_by_every_command_from_the_cli() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let region = data("region_example.toml")
        .replace("p_event_points = 101", "p_event_points = 3")
        .replace("persistence_points = 101", "persistence_points = 3");
    let cases: Vec<(&str, String, &str)> = vec![
        ("evolve", data("majorization_example.toml"), "region"),
        ("majorize", data("majorize_example.toml"), "design"),
        ("thresholds", data("threshold_example.toml"), "majorize"),
        ("region", region, "simulate"),
        ("design", data("design_example.toml"), "majorize"),
        ("simulate", data("simulate_example.toml"), "region"),
    ];
    for (command, base, extra) in cases {
        let text = SECTION_TEXT.iter().find(|(s, _)| *s == extra).unwrap().1;
        std::fs::write(d.join("job.toml"), format!("{base}\n{text}")).unwrap();
        let (code, _, stderr) = etde(d, &[command, "job.toml", "-o", "out.h5"]);
        assert_eq!(code, 2, "{command} with [{extra}]: {stderr}");
        assert!(stderr.contains(&format!("[{extra}]")) && stderr.contains("not read by"), "{stderr}");
        nothing_written(d);
    }
}

#[test]
fn a_tolerated_section_is_noted_on_stderr_but_not_with_quiet() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("job.toml"), data("majorize_example.toml")).unwrap();
    let (code, _, stderr) = etde(d, &["evolve", "job.toml", "-o", "a.h5"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("note: [majorize] is not read by `evolve`"), "{stderr}");
    let (code, _, stderr) = etde(d, &["evolve", "job.toml", "-o", "b.h5", "-q"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(!stderr.contains("note"), "{stderr}");
}

// ---- item 12: --plot with no kept densities ---------------------------------

#[test]
fn plot_without_kept_densities_is_refused_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for sel in ["\"none\"", "[]", "[7, 9]"] {
        std::fs::write(d.join("job.toml"), format!("{EVOLVE_JOB}[output]\ndensities = {sel}\n")).unwrap();
        let (code, _, stderr) = etde(d, &["evolve", "job.toml", "-o", "out.h5", "--plot"]);
        assert_eq!(code, 2, "densities = {sel}: {stderr}");
        assert!(stderr.contains("output.densities") && stderr.contains("--plot"), "{stderr}");
        nothing_written(d);
        // Without --plot the same job runs.
        let (code, _, stderr) = etde(d, &["evolve", "job.toml", "-o", "out.h5", "-q"]);
        assert_eq!(code, 0, "densities = {sel} without --plot: {stderr}");
        std::fs::remove_file(d.join("out.h5")).unwrap();
    }
}

// ---- item 15: numbers in the tables -------------------------------------------

/// The longest run of digits in `s`.
fn longest_digits(s: &str) -> usize {
    s.split(|c: char| !c.is_ascii_digit()).map(str::len).max().unwrap_or(0)
}

#[test]
fn huge_and_tiny_values_are_printed_in_scientific_form() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let th = data("threshold_example.toml");
    std::fs::write(d.join("big.toml"), th.replace("noise_cov = 1.0", "noise_cov = 1e290")).unwrap();
    let (code, stdout, stderr) = etde(d, &["thresholds", "big.toml", "-o", "big.h5"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("noise_cov = 1e290"), "{stdout}");
    assert!(longest_digits(&stdout) < 30, "a long decimal: {stdout}");
    std::fs::write(d.join("tiny.toml"), th.replace("noise_cov = 1.0", "noise_cov = 1.4e-300")).unwrap();
    let (code, stdout, stderr) = etde(d, &["thresholds", "tiny.toml", "-o", "tiny.h5"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("noise_cov = 1.4e-300"), "{stdout}");
    let horizon = stdout.lines().find(|l| l.starts_with("horizon")).expect("the horizon line");
    assert!(!horizon.contains("variance 0.0000"), "a tiny value printed as zero: {horizon}");
    assert!(horizon.contains("e-300"), "{horizon}");
    assert!(longest_digits(&stdout) < 30, "a long decimal: {stdout}");
}

#[test]
fn simulate_prints_huge_moments_in_scientific_form() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sim = data("simulate_example.toml")
        .replace("noise_cov = 1.0", "noise_cov = 1e100")
        .replace("replications = 40", "replications = 8")
        .replace("periods = 20000", "periods = 4000");
    std::fs::write(d.join("job.toml"), sim).unwrap();
    let (code, stdout, stderr) = etde(d, &["simulate", "job.toml", "-o", "out.h5"]);
    assert_eq!(code, 0, "{stderr}");
    let line = stdout.lines().find(|l| l.contains("E||x||^2 =")).expect("the moments line");
    assert!(line.contains("e100 ±") || line.contains("e99 ±"), "{line}");
    assert!(longest_digits(&stdout) < 30, "a long decimal: {stdout}");
}

// ---- item 9 (simulate): an overflowing simulation is an error -------------------

#[test]
fn simulate_that_overflows_stores_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sim = data("simulate_example.toml")
        .replace("noise_cov = 1.0", "noise_cov = 1e300")
        .replace("replications = 40", "replications = 8")
        .replace("periods = 20000", "periods = 4000");
    std::fs::write(d.join("job.toml"), sim).unwrap();
    let (code, _, stderr) = etde(d, &["simulate", "job.toml", "-o", "out.h5", "-q"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("overflowed") && stderr.contains("noise_cov"), "{stderr}");
    nothing_written(d);
}

// ---- item 11: design reports the user's keys ----------------------------------

#[test]
fn design_reports_a_bad_variable_index_as_the_users_key() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let job = "[[systems]]\nA = 1.5\nnoise_cov = 1.0\ncount = 3\n[systems.policy]\nkind = \"constant\"\np_event = 0.8\n\
               [[systems]]\nA = 1.2\nnoise_cov = 1.0\ncount = 2\n[systems.policy]\nkind = \"additive\"\np_event = 0.7\neta = 0.1\n\
               [network]\nnodes = 5\npersistence = 0.4\nattempts = 10\n";
    for (var, says) in [
        ("\"systems.9.policy.p_event\" = [0.45, 0.99]", "K in 1..=2"),
        ("\"systems.0.policy.p_event\" = [0.45, 0.99]", "K in 1..=2"),
        ("\"systems.1.policy.eta\" = [0.0, 0.5]", "takes p_event"),
        ("\"systems.*.policy.mu\" = [0.5, 0.9]", "kind = \"constant\""),
    ] {
        std::fs::write(d.join("job.toml"), format!("{job}[design]\nvariables = {{ {var} }}\n")).unwrap();
        let (code, _, stderr) = etde(d, &["design", "job.toml", "-o", "out.h5"]);
        assert_eq!(code, 2, "{var}: {stderr}");
        assert!(stderr.contains("design.variables.\"systems."), "{var}: {stderr}");
        assert!(stderr.contains(says), "{var}: {stderr}");
        assert!(!stderr.contains("sweep") && !stderr.contains("no feasible"), "{var}: {stderr}");
        nothing_written(d);
    }
}
