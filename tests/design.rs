//! `etde design`: the optimum against the function it minimises (a local
//! grid around it and the scanned landscape), the constant policy's closed
//! form for the reliability (the region's `s(τ = p_γ)`), constraints and
//! refusals, and `--verify` by the Monte Carlo.

mod common;
use common::etde;
use etde::design::{evaluate, optimize, DesignProblem};
use etde::model::network::NetworkModel;
use etde::par::Par;
use etde::progress::Progress;

fn problem(text: &str) -> DesignProblem {
    DesignProblem::new(&text.parse().unwrap()).unwrap()
}

// The exact intra-period model (the design's default is the coupled one:
// `a_design_without_a_model_uses_the_coupled_one` below).
const PAPER: &str =
    "[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = 0.4\nattempts = 10\nmodel = \"exact\"\n\
                     [policy]\nkind = \"constant\"\np_event = 0.8\n";

#[test]
fn the_optimum_is_a_minimum_of_the_objective_and_beats_the_papers_design() {
    let pb = problem(PAPER);
    let r = optimize(&pb, Par::Rayon, &Progress::off()).unwrap();
    let best = r.eval.value;
    // Every scanned point and a local grid of ±2 % around the optimum are
    // no better (the function the optimiser minimised, evaluated directly).
    for v in r.landscape.value.iter().filter(|v| v.is_finite()) {
        assert!(*v >= best - 1e-9, "scan point {v} below the optimum {best}");
    }
    for i in -2..=2 {
        for j in -2..=2 {
            let x = [r.x[0] * (1.0 + 0.01 * i as f64), r.x[1] * (1.0 + 0.01 * j as f64)];
            let e = evaluate(&pb, &x, &Progress::off()).unwrap();
            assert!(e.value >= best - 1e-8, "({i}, {j}): {} < {best}", e.value);
        }
    }
    assert_eq!(r.binding, vec!["interior", "interior"]);
    assert!(r.sensitivity.iter().all(|&(m, p)| m > 0.0 && p > 0.0), "{:?}", r.sensitivity);
    let (xr, er) = r.reference.as_ref().unwrap();
    assert_eq!(xr, &vec![0.8, 0.4]);
    assert!(best < er.value - 0.5, "designed {best} vs the paper's {}", er.value);
    // Constant policy: τ = p_γ, so π(I,0) = p_γ s(τ = p_γ) in closed form.
    for (x, e) in [(&r.x, &r.eval), (xr, er)] {
        let (s, rel, _) = etde::model::region::point(x[0], x[1], 5, 10, NetworkModel::Exact);
        assert!((e.delivery[0] - s).abs() < 1e-9, "s {} vs {s}", e.delivery[0]);
        assert!((e.reliability[0] - rel).abs() < 1e-9, "π(I,0) {} vs {rel}", e.reliability[0]);
    }
}

#[test]
fn the_event_rate_objective_meets_its_variance_cap() {
    let pb = problem(&format!(
        "{PAPER}[design]\nobjective = \"event_rate\"\nvariance_cap = 1.5\n\
         variables = {{ \"policy.p_event\" = [0.45, 0.99], \"network.persistence\" = [0.05, 1.0] }}\n"
    ));
    let r = optimize(&pb, Par::Rayon, &Progress::off()).unwrap();
    assert!(r.eval.violation.is_none());
    assert!(r.eval.variance[0] <= 1.5 * (1.0 + 1e-6), "{:?}", r.eval.variance);
    // Fewer events cost variance (the least variance, 1.437, is at
    // p_γ ≈ 0.566; p_γ = 0.45 gives 1.535 at best): the cap binds.
    assert!(r.eval.variance[0] > 1.5 * (1.0 - 1e-4), "cap not binding: {:?}", r.eval.variance);
    assert_eq!(r.binding[0], "interior");
    assert!(r.x[0] > 0.45 && r.x[0] < 0.566, "{:?}", r.x);
    assert!((r.eval.value - 5.0 * r.eval.event_rate[0]).abs() < 1e-12);
}

#[test]
fn bad_design_input_names_the_field_and_writes_nothing() {
    let t = tempfile::tempdir().unwrap();
    let cases = [
        ("[design]\nobjective = \"speed\"\n", "design.objective"),
        ("[design]\nvariables = { \"policy.p_event\" = [0.9, 0.2] }\n", "design.variables"),
        ("[design]\nvariables = { \"system.A\" = [1.0, 2.0] }\n", "design.variables"),
        ("[design]\nobjective = \"event_rate\"\n", "design.variance_cap"),
        ("[design]\nscan = 1\n", "design.scan"),
        ("[design]\nbogus = 1\n", "bogus"),
        ("[design]\nvariance_cap = 0.5\nobjective = \"event_rate\"\n", "variance_cap"),
    ];
    for (k, (extra, key)) in cases.iter().enumerate() {
        std::fs::write(t.path().join("d.toml"), format!("{PAPER}{extra}")).unwrap();
        let (code, _, err) = etde(t.path(), &["design", "d.toml", "-o", "d.h5"]);
        assert_ne!(code, 0, "case {k}");
        assert!(err.contains(key), "case {k}: {key} not in {err}");
        assert!(!t.path().join("d.h5").exists(), "case {k}");
    }
    // A fixed delivery has no network to design.
    std::fs::write(
        t.path().join("f.toml"),
        "[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\ndelivery = 0.5\n[policy]\nkind = \"constant\"\np_event = 0.8\n",
    )
    .unwrap();
    let (code, _, err) = etde(t.path(), &["design", "f.toml", "-o", "f.h5"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("network"), "{err}");
}

#[test]
fn verify_simulates_both_designs_and_the_file_holds_the_design_and_its_thresholds() {
    let t = tempfile::tempdir().unwrap();
    let job = format!(
        "{PAPER}[design]\nscan = 5\nstarts = 1\n[simulate]\nperiods = 4000\nwarmup = 200\nreplications = 8\nseed = 3\n"
    );
    std::fs::write(t.path().join("d.toml"), job).unwrap();
    let (code, out, err) = etde(t.path(), &["design", "d.toml", "-o", "d.h5", "--verify", "--plot"]);
    assert_eq!(code, 0, "{err}");
    assert!(t.path().join("d_landscape.png").exists() && t.path().join("d_landscape.svg").exists());
    assert!(out.contains("verify"), "{out}");
    let f = hdf5::File::open(t.path().join("d.h5")).unwrap();
    let get = |p: &str| -> Vec<f64> { f.dataset(p).unwrap().read_raw().unwrap() };
    let x = get("design/values");
    assert_eq!(x.len(), 2);
    let (dv, dse) =
        (get("design/verify/designed/total_variance")[0], get("design/verify/designed/total_variance_se")[0]);
    let (rv, rse) = (
        get("design/verify/reference/total_variance")[0],
        get("design/verify/reference/total_variance_se")[0],
    );
    assert!(dse > 0.0 && rse > 0.0);
    // The designed network is better in the simulation too (by many SE).
    assert!(
        rv - dv > 4.0 * (dse * dse + rse * rse).sqrt(),
        "designed {dv} ± {dse} vs reference {rv} ± {rse}"
    );
    // The thresholds table as `etde thresholds` writes it.
    let delta = get("thresholds/delta");
    assert!(delta.len() > 5 && delta.windows(2).all(|w| w[1] > w[0]));
    assert_eq!(get("design/landscape/objective").len(), 25);
}

#[test]
fn calibrate_brings_the_simulated_event_probabilities_to_their_targets() {
    // The paper's hand-picked design with Bianchi thresholds (no search:
    // an empty variables table): the simulated p_γ,d drift above 0.8 with
    // d (docs/validation.md §1); calibration by the Monte Carlo brings
    // every well-visited delay within 2 SE.
    let t = tempfile::tempdir().unwrap();
    let job = PAPER.replace("model = \"exact\"\n", "model = \"bianchi\"\n")
        + "[design]\nvariables = {}\n[simulate]\nperiods = 5000\nwarmup = 200\nreplications = 8\nseed = 5\n";
    std::fs::write(t.path().join("c.toml"), job).unwrap();
    let (code, out, err) = etde(t.path(), &["design", "c.toml", "-o", "c.h5", "--calibrate"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("within 2 SE"), "{out}");
    let f = hdf5::File::open(t.path().join("c.h5")).unwrap();
    let get = |p: &str| -> Vec<f64> { f.dataset(p).unwrap().read_raw().unwrap() };
    let z = get("design/calibrate/max_abs_z");
    assert!(z[0] > 4.0, "the designed thresholds should miss their targets: |z| = {}", z[0]);
    assert!(z[1] <= 2.0, "calibrated |z| = {}", z[1]);
    let (target, p, se) =
        (get("design/calibrate/target"), get("design/calibrate/p_event"), get("design/calibrate/p_event_se"));
    let steered: Vec<u8> = f.dataset("design/calibrate/steered").unwrap().read_raw().unwrap();
    assert!(steered.iter().filter(|&&s| s == 1).count() >= 4);
    for d in 0..target.len() {
        if steered[d] == 1 {
            assert!(
                (p[d] - target[d]).abs() <= 2.0 * se[d],
                "d = {}: {} ± {} vs {}",
                d + 1,
                p[d],
                se[d],
                target[d]
            );
        }
    }
    // Later delays need larger thresholds than the model gave them.
    let (designed, calibrated) = (get("design/calibrate/delta_designed"), get("design/calibrate/delta"));
    assert!(calibrated[3] > designed[3]);
}

#[test]
fn a_design_without_a_model_uses_the_coupled_one() {
    // One variable on a short scan: the design's figures are the coupled
    // model's (its mean delivery of an event lies below the exact model's,
    // whose closed form the other tests check).
    let job = PAPER.replace("model = \"exact\"\n", "")
        + "[design]\nvariables = { \"network.persistence\" = [0.3, 0.45] }\nscan = 3\n";
    let pb = problem(&job);
    let e = evaluate(&pb, &[0.4], &Progress::off()).unwrap();
    let (s_exact, _, _) = etde::model::region::point(0.8, 0.4, 5, 10, NetworkModel::Exact);
    assert!(
        e.delivery[0] < s_exact - 1e-4 && e.delivery[0] > s_exact - 0.05,
        "{} vs {s_exact}",
        e.delivery[0]
    );
}

/// `design.certified_variance_cap`: the constrained optimum's certified
/// variance bound (from `etde thresholds` at the designed point, the
/// stability report's figure) is within the cap, which binds when set
/// below the unconstrained optimum's bound; a cap no certified design can
/// meet leaves no feasible point.
#[test]
fn the_certified_variance_cap_holds_at_the_optimum() {
    let vars = "variables = { \"policy.p_event\" = [0.45, 0.99], \"network.persistence\" = [0.05, 1.0] }\n";
    let bound_at = |x: &[f64]| {
        let job = PAPER
            .replace("persistence = 0.4", &format!("persistence = {}", x[1]))
            .replace("p_event = 0.8", &format!("p_event = {}\n[thresholds]\ndelays = \"auto\"", x[0]));
        let th = etde::commands::thresholds_from_text(&job).unwrap();
        th.loops[0].stability.certified_variance.map(|b| b.value)
    };
    let free = optimize(&problem(&format!("{PAPER}[design]\n{vars}")), Par::Rayon, &Progress::off()).unwrap();
    let b_free = bound_at(&free.x).expect("the free optimum is certified");
    let cap = 0.95 * b_free;
    let capped = optimize(
        &problem(&format!("{PAPER}[design]\n{vars}certified_variance_cap = {cap}\n")),
        Par::Rayon,
        &Progress::off(),
    )
    .unwrap();
    assert!(capped.eval.violation.is_none(), "{:?}", capped.eval.violation);
    let b = bound_at(&capped.x).expect("certified");
    // The search evaluates at a looser horizon (SEARCH_HORIZON_TOL): the
    // rerun's thresholds run a few delays longer and their largest value,
    // which the bound reads, is up to ~1e-6 higher.
    assert!(b <= cap * (1.0 + 1e-5), "bound {b} above the cap {cap} at {:?}", capped.x);
    assert!(b >= cap * (1.0 - 1e-3), "cap not binding: bound {b}, cap {cap}");
    assert!(capped.eval.value >= free.eval.value - 1e-9, "{} < {}", capped.eval.value, free.eval.value);
    // Below the least bound of any design (the bound is at least Σw = 1).
    let none = optimize(
        &problem(&format!("{PAPER}[design]\n{vars}certified_variance_cap = 0.5\n")),
        Par::Rayon,
        &Progress::off(),
    );
    match none {
        Err(e) => assert!(e.to_string().contains("infeasible design"), "{e}"),
        Ok(r) => assert!(
            r.eval.violation.as_deref().is_some_and(|v| v.contains("certified")),
            "{:?}",
            r.eval.violation
        ),
    }
}

/// The slow, obvious design point: the job table at `x` written as TOML
/// text, parsed and validated again (how a design point was made before
/// it became a typed edit of the validated job).
fn point_by_text(pb: &DesignProblem, x: &[f64]) -> Result<etde::config::ThresholdsJob, String> {
    let text = toml::to_string(&pb.job_at(x).map_err(|e| e.to_string())?).unwrap();
    etde::config::thresholds_job(&etde::config::parse(&text).map_err(|e| e.to_string())?)
        .map_err(|e| e.to_string())
}

#[test]
fn a_typed_design_point_is_the_job_its_text_validates_to() {
    // Every kind of variable: [policy] and systems.K / systems.* policy
    // parameters (constant, additive, table), the persistence (given as
    // one value per attempt) and the attempts.
    let jobs = [
        (PAPER.to_string() + "[design]\nvariables = { \"policy.p_event\" = [0.45, 0.99], \"network.persistence\" = [0.05, 1.0], \"network.attempts\" = [2, 6] }\n"),
        "[[systems]]\nA = 1.2\nnoise_cov = 1.0\n[systems.policy]\nkind = \"additive\"\np_event = 0.3\neta = 0.2\n\
         [[systems]]\nA = 0.9\nnoise_cov = 2.0\ncount = 2\n[systems.policy]\nkind = \"table\"\np_event = [0.5, 0.6]\n\
         [network]\nnodes = 3\npersistence = [0.3, 0.5]\nattempts = 2\nmodel = \"exact\"\n\
         [design]\nvariables = { \"systems.1.policy.eta\" = [-0.5, 0.5], \"systems.*.policy.p_event\" = [0.1, 0.6], \"network.persistence\" = [0.1, 0.9] }\n"
            .to_string(),
    ];
    for text in &jobs {
        let pb = problem(text);
        let mut tried = 0;
        for i in 0..40 {
            // A Halton-like walk over the box, rounding the integers.
            let x: Vec<f64> = pb
                .variables
                .iter()
                .enumerate()
                .map(|(j, v)| {
                    let u = ((i * (2 * j + 3) + 1) as f64 * 0.618_033_988_749_895).fract();
                    let x = v.lower + u * (v.upper - v.lower);
                    if v.integer {
                        x.round()
                    } else {
                        x
                    }
                })
                .collect();
            let typed = pb.point(&x).map_err(|e| e.to_string());
            let text = point_by_text(&pb, &x);
            if typed != text {
                let short = |r: &Result<etde::config::ThresholdsJob, String>| {
                    format!("{r:?}").chars().take(400).collect::<String>()
                };
                panic!("x = {x:?}: typed {} but by text {}", short(&typed), short(&text));
            }
            tried += typed.is_ok() as usize;
        }
        assert!(tried > 10, "only {tried} valid points");
    }
}

#[test]
fn a_design_point_out_of_the_policys_range_is_refused_like_the_job() {
    // p_event + eta / (1 - eta) > 1: targets leave (0, 1), named by the key.
    let pb = problem(
        "[system]\nA = 1.2\nnoise_cov = 1.0\n[network]\nnodes = 3\npersistence = 0.4\nmodel = \"exact\"\n\
         [policy]\nkind = \"additive\"\np_event = 0.3\neta = 0.1\n\
         [design]\nvariables = { \"policy.p_event\" = [0.1, 0.9], \"policy.eta\" = [0.0, 0.6] }\n",
    );
    let e = pb.point(&[0.9, 0.6]).unwrap_err().to_string();
    assert!(e.contains("policy.p_event") && e.contains("(0, 1)"), "{e}");
    assert_eq!(Err(e), point_by_text(&pb, &[0.9, 0.6]));
}

#[test]
fn design_variables_that_cannot_land_on_the_job_are_refused_up_front() {
    // [policy] unused: every [[systems]] table has its own.
    let text = "[[systems]]\nA = 1.2\nnoise_cov = 1.0\n[systems.policy]\nkind = \"constant\"\np_event = 0.5\n\
                [network]\nnodes = 1\npersistence = 0.4\nmodel = \"exact\"\n[policy]\nkind = \"constant\"\np_event = 0.5\n\
                [design]\nvariables = { \"policy.p_event\" = [0.1, 0.9] }\n";
    let e = DesignProblem::new(&text.parse().unwrap()).unwrap_err().to_string();
    assert!(e.contains("design.variables.\"policy.p_event\"") && e.contains("its own policy"), "{e}");
    // R a variable with one persistence per attempt, not all equal.
    let text = "[system]\nA = 1.2\nnoise_cov = 1.0\n[network]\nnodes = 3\npersistence = [0.3, 0.5]\nattempts = 2\nmodel = \"exact\"\n\
                [policy]\nkind = \"constant\"\np_event = 0.5\n\
                [design]\nvariables = { \"policy.p_event\" = [0.1, 0.9], \"network.attempts\" = [1, 4] }\n";
    let e = DesignProblem::new(&text.parse().unwrap()).unwrap_err().to_string();
    assert!(
        e.contains("design.variables.\"network.attempts\"") && e.contains("one network.persistence"),
        "{e}"
    );
}

#[test]
fn the_searchs_small_window_gives_the_objective_of_the_jobs_own_window() {
    // The search evolves |A| > 1 plants on the smallest safe window (no
    // density is kept); `etde thresholds` at the job's default window
    // (8192 points) is the independent run: at the optimum and at the
    // paper's design the variance and π(I,0) agree far inside the
    // search's 1e-10 horizon tolerance.
    let pb = problem(&format!(
        "{PAPER}[design]\nvariables = {{ \"policy.p_event\" = [0.45, 0.99], \"network.persistence\" = [0.05, 1.0] }}\n"
    ));
    let r = optimize(&pb, Par::Rayon, &Progress::off()).unwrap();
    for x in [r.x.clone(), vec![0.8, 0.4]] {
        let e = evaluate(&pb, &x, &Progress::off()).unwrap();
        let text = PAPER
            .replace("persistence = 0.4", &format!("persistence = {:e}", x[1]))
            .replace("p_event = 0.8", &format!("p_event = {:e}", x[0]))
            + "[thresholds]\ndelays = \"auto\"\n";
        let t = etde::commands::thresholds_from_text(&text).unwrap();
        let full = &t.loops[0];
        let v = full.horizon.expected_variance.unwrap().value;
        assert!((e.variance[0] - v).abs() <= 1e-10 * v, "x = {x:?}: variance {} vs {v}", e.variance[0]);
        let rel = full.idle.pi_idle[0];
        assert!((e.reliability[0] - rel).abs() <= 1e-11, "x = {x:?}: π(I,0) {} vs {rel}", e.reliability[0]);
    }
}
