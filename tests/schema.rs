//! The HDF5 schema table (`src/output/schema.rs`) against what the writers
//! write and against the user guide's HDF5 table (`docs/guide/src/hdf5.md`).
//!
//! Every `data/` example runs, in process, through each command that
//! accepts it (the command registry and a memory writer, as `etde <command>`
//! and batch points do); every dataset written must match an
//! entry of the table (path, units and description), every group
//! attribute an attribute entry. The guide chapter's block between
//! `<!-- hdf5-table:begin -->` and `<!-- hdf5-table:end -->` must be the
//! table as `schema::markdown` renders it; `ETDE_BLESS=1 cargo test
//! --release --test schema` rewrites that block.

use etde::commands::{self, Context, Job, Options};
use etde::error::EtdeError;
use etde::output::{schema, H5Writer, Item, ItemValue};
use std::path::Path;

const BEGIN: &str = "<!-- hdf5-table:begin -->";
const END: &str = "<!-- hdf5-table:end -->";
/// The guide chapter that holds the generated table.
const GUIDE_HDF5: &str = "docs/guide/src/hdf5.md";

/// Run `command` on the job `text` into a memory writer, through the
/// command registry (as `etde <command>` and batch points do).
fn record(command: &str, text: &str, verify: bool) -> Result<Vec<Item>, EtdeError> {
    let cmd = commands::find(command).unwrap_or_else(|| panic!("no command {command}"));
    let job = Job::parse(text.to_string(), None)?;
    let flags = if verify { vec!["verify"] } else { vec![] };
    let (prepared, _) = cmd.prepare_dyn(&job, &Options { plot: false, flags })?;
    let done = prepared.run(Context::quiet())?;
    let w = H5Writer::memory();
    done.write(&w)?;
    Ok(w.into_items())
}

/// What in `items` no schema entry describes.
fn unlisted(items: &[Item]) -> Vec<String> {
    let entries = &commands::schema_entries()[..];
    let mut out = Vec::new();
    for it in items {
        let known = match &it.value {
            ItemValue::Numbers { .. } => {
                schema::find_in(entries, &it.path, &it.units, &it.description).is_some()
            }
            ItemValue::Text(_) => schema::find_attribute_in(entries, &it.path).is_some(),
        };
        if !known {
            out.push(format!("{} [{}] {:?}", it.path, it.units, it.description));
        }
    }
    out
}

#[test]
fn every_dataset_of_every_example_is_in_the_schema() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut jobs: Vec<_> = std::fs::read_dir(root.join("data"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml") && !p.ends_with("sweep_example.toml"))
        .collect();
    jobs.sort();
    let mut runs = 0;
    let mut missing = Vec::new();
    let mut runs_of = |command: &str, name: &str, text: &str, verify: bool| {
        // A command that does not take this job refuses it before writing.
        if let Ok(items) = record(command, text, verify) {
            runs += 1;
            assert!(!items.is_empty(), "{command} {name}: nothing recorded");
            missing.extend(unlisted(&items).into_iter().map(|m| format!("{command} {name}: {m}")));
        }
    };
    for job in &jobs {
        let text = std::fs::read_to_string(job).unwrap();
        let name = job.file_name().unwrap().to_string_lossy().into_owned();
        // Every registered command but `design` (below).
        for c in commands::REGISTRY.iter().map(|c| c.spec().name).filter(|&n| n != "design") {
            runs_of(c, &name, &text, false);
        }
        // `design` (slow): once, with `--verify`, whose layout holds the
        // plain design's.
        if name == "design_example.toml" {
            runs_of("design", "design_example.toml --verify", &text, true);
        }
    }
    assert!(runs >= 20, "only {runs} example runs succeeded");
    assert!(
        missing.is_empty(),
        "{} datasets are not in src/output/schema.rs:\n{}",
        missing.len(),
        missing.join("\n")
    );
}

#[test]
fn a_dataset_outside_the_schema_is_caught() {
    let w = H5Writer::memory();
    w.f64_1d("evolution/p_event", &[0.5], "1", "a description that no entry has").unwrap();
    w.f64_1d("evolution/not_a_dataset", &[0.5], "1", "mean of phi_d; d = 0..D").unwrap();
    w.f64_1d("evolution/mean", &[0.5], "state^2", "mean of phi_d; d = 0..D").unwrap();
    w.f64_1d("evolution/mean", &[0.5], "state", "mean of phi_d; d = 0..D").unwrap();
    w.f64_1d("loop_2/evolution/mean", &[0.5], "state", "mean of phi_d; d = 0..D").unwrap();
    w.group_attr("stability", "not_an_attribute", "x").unwrap();
    w.group_attr("stability", "verdict", "x").unwrap();
    let bad = unlisted(&w.into_items());
    assert_eq!(bad.len(), 4, "{bad:#?}");
}

#[test]
fn guide_hdf5_table_is_the_schema() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(GUIDE_HDF5);
    let chapter = std::fs::read_to_string(&path).unwrap();
    let (head, rest) =
        chapter.split_once(BEGIN).expect("docs/guide/src/hdf5.md has the hdf5-table:begin marker");
    let (block, tail) = rest.split_once(END).expect("docs/guide/src/hdf5.md has the hdf5-table:end marker");
    let want = format!("\n{}\n", commands::schema_markdown().trim());
    if std::env::var("ETDE_BLESS").is_ok_and(|v| v == "1") {
        std::fs::write(&path, format!("{head}{BEGIN}{want}{END}{tail}")).unwrap();
        return;
    }
    assert!(
        block == want,
        "docs/guide/src/hdf5.md's HDF5 table differs from src/output/schema.rs: run `ETDE_BLESS=1 cargo test --release --test schema`"
    );
}

#[test]
fn readme_has_no_second_copy_of_the_hdf5_table() {
    // The table lives in the guide only; a copy in README would drift.
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    assert!(
        !readme.contains(BEGIN) && !readme.contains(END),
        "README.md has hdf5-table markers: the generated table belongs in {GUIDE_HDF5}"
    );
}
