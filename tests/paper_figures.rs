//! The paper's gallery (`examples/paper_figures.rs`) runs and draws every
//! figure with its labels, in its own temporary folder.

#[path = "../examples/paper_figures.rs"]
#[allow(dead_code, unreachable_pub, missing_docs)]
mod gallery;

#[test]
fn the_paper_gallery_draws_every_figure_with_its_labels() {
    let dir = tempfile::tempdir().unwrap();
    let pngs = gallery::draw_all(dir.path(), 96);
    let names: Vec<String> =
        pngs.iter().map(|p| p.file_stem().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(
        names,
        [
            "SimResults",
            "SimResults_thresholds",
            "CompCDF",
            "LowerBoundpI0",
            "pSuccessMap",
            "Comparison_A1.25",
            "Comparison_A2",
            "MultiX"
        ]
    );
    let labels: &[(&str, &[&str])] = &[
        ("SimResults", &["p_γ,d", "simulated network (± 1 standard error)", "coupled network model"]),
        ("SimResults_thresholds", &["Δ_d [state units]"]),
        ("CompCDF", &["P(|x| ≤ r) [1]"]),
        ("LowerBoundpI0", &["ρ(A)² / (1 + ρ(A)²)", "network reliability π(I,0) [1]"]),
        ("pSuccessMap", &["persistence p_α [1]", "network reliability π(I,0)", "probability of loss p_l"]),
        ("Comparison_A1.25", &["ρ(A) = 1.25"]),
        ("Comparison_A2", &["ρ(A) = 2"]),
        ("MultiX", &["M = 2:", "M = 10:", "idle ratio 1 − p_γ,∞ s"]),
    ];
    let tmp: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp."))
        .collect();
    assert!(tmp.is_empty(), "temporary files left: {tmp:?}");
    for (name, want) in labels {
        let svg = std::fs::read_to_string(dir.path().join(format!("{name}.svg"))).unwrap();
        for l in *want {
            assert!(svg.contains(l), "{name}: no {l:?}");
        }
        let png = std::fs::read(dir.path().join(format!("{name}.png"))).unwrap();
        assert!(png.len() > 10_000 && png.starts_with(b"\x89PNG"), "{name}");
    }
}
