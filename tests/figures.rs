//! Every command's `--plot` figures: drawn (PNG and SVG), of the size the
//! figure asks for, with the symbols of the docs (Δ_d, p_γ,d, φ_d, π(I,0),
//! ρ(A)) in the SVG text, and `--dpi` scaling the PNG (the SVG is vector).

mod common;
use common::etde;

/// Width and height of a PNG from its IHDR chunk.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let be = |o: usize| u32::from_be_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    (be(16), be(20))
}

/// `(command, job (None: the built-in default), figure stem, labels the SVG must hold)`.
const FIGURES: &[(&str, Option<&str>, &str, &[&str])] = &[
    ("evolve", None, "x_densities", &["φ_0", "density [1/state units]", "predicted error x [state units]"]),
    (
        "thresholds",
        None,
        "x_thresholds",
        &["thresholds Δ_d by delay", "Δ_d [state units]", "p_γ,d [1]", "delay d [periods]", "target"],
    ),
    ("majorize", None, "x_cdf", &["P(|x| ≤ r) [1]", "√P̂_d", "Gaussian bound (every d)", "F̂_d(r)"]),
    ("region", None, "x_region", &["persistence p_α [1]", "event probability p_γ [1]", "π(I,0)", "ρ(A) ="]),
    (
        "simulate",
        Some("[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 3\npersistence = 0.4\nattempts = 4\n[policy]\nkind = \"constant\"\np_event = 0.8\n[thresholds]\ndelays = 6\n[simulate]\nperiods = 2000\nwarmup = 100\nreplications = 8\nseed = 3\ntraces = 3\n"),
        "x_simulation",
        &["simulated network (± 1 standard error)", "(Bianchi s, independent deliveries)", "coupled network model", "p_γ,d", "loop 3"],
    ),
    ("rate", None, "x_distortion_rate", &["λ = 0.5", "k(α)", "rate of events N [1/period]"]),
    ("design", None, "x_landscape", &["policy.p_event [1]", "network.persistence [1]", "rings: design, reference"]),
    (
        "design",
        Some("[system]\nA = 1.0\nnoise_cov = 1.0\n[network]\ndelivery = 1.0\n[design]\nobjective = \"distortion_plus_cost\"\ncommunication_cost = 2.0\nvariables = { \"thresholds.constant\" = [0.3, 3.0] }\n"),
        "x_landscape",
        &["constant threshold Δ [state units]", "Δ* = ", "D after the update", "N events per period"],
    ),
    ("evolve", Some("ORDER2"), "x_densities", &["φ_0", "x_1 [state units]", "x_2 [state units]", "tr Cov φ_d"]),
];

#[test]
fn every_commands_figures_are_drawn_with_the_docs_symbols_and_dpi_scales_the_png() {
    let dir = tempfile::tempdir().unwrap();
    let order2 =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/data/order2_example.toml")).unwrap();
    for (i, &(cmd, job, stem, labels)) in FIGURES.iter().enumerate() {
        let sub = dir.path().join(format!("f{i}"));
        std::fs::create_dir(&sub).unwrap();
        let mut args = vec![cmd, "-q", "--plot", "-o", "x.h5"];
        let path;
        if let Some(text) = job {
            let text = if text == "ORDER2" { order2.as_str() } else { text };
            path = common::write(&sub, "job.toml", text);
            args.insert(1, path.to_str().unwrap());
        }
        let (code, _, err) = etde(&sub, &args);
        assert_eq!(code, 0, "{cmd}: {err}");
        let svg = std::fs::read_to_string(sub.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "{cmd}");
        for l in labels {
            assert!(svg.contains(l), "{cmd}: the figure lacks the label {l:?}");
        }
        // No ASCII stand-ins for the symbols are left.
        for ascii in ["Delta_d", "p_gamma", "phi_", "P_hat", "<= r", "pi(I,0)", "rho ="] {
            assert!(!svg.contains(ascii), "{cmd}: ASCII label {ascii:?} in the figure");
        }
        let png = std::fs::read(sub.join(format!("{stem}.png"))).unwrap();
        let (w, h) = png_size(&png);
        let (sw, sh) = svg_size(&svg);
        assert_eq!((w, h), (sw, sh), "{cmd}: the PNG at 96 dpi is the SVG's size");
        assert!(w >= 400 && h >= 250, "{cmd}: {w} x {h}");
        if i == 1 {
            // 192 dpi: twice the pixels, same drawing.
            let (code, _, err) = etde(&sub, &[cmd, "-q", "--plot", "--dpi", "192", "-o", "y.h5"]);
            assert_eq!(code, 0, "{err}");
            let big = png_size(&std::fs::read(sub.join("y_thresholds.png")).unwrap());
            assert_eq!(big, (2 * w, 2 * h));
            let (code, _, err) = etde(&sub, &[cmd, "-q", "--plot", "--dpi", "20", "-o", "z.h5"]);
            assert_ne!(code, 0);
            assert!(err.contains("--dpi") && err.contains("48"), "{err}");
            assert!(!sub.join("z.h5").exists());
        }
    }
}

/// The `width` and `height` attributes of an SVG's root element.
fn svg_size(svg: &str) -> (u32, u32) {
    let attr = |name: &str| -> u32 {
        let at = svg.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
        svg[at..].split('"').next().unwrap().parse().unwrap()
    };
    (attr("width"), attr("height"))
}
