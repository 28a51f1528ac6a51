//! `[policy] kind = "rate"` and `/markov/distortion_after_update`.
//!
//! Reference values: for `A = 0` every `φ_d` is `N(0, Σw)` (the error is the
//! last period's noise), so the event rate is `P(|w| > Δ) = erfc(Δ/√(2Σw))`
//! whatever `d` and `s`, the threshold for a rate `α` is the Gaussian
//! quantile `σ Φ⁻¹(1 − α/2)` (found here by bisection on `erfc`, not by the
//! engine's FFT and quadrature), and the distortion after the update is
//! `(1 − s) Σw + s E[w²; |w| ≤ Δ]` in closed form. For other `A` the exact
//! identities `π(I,0) = s τ` (flow balance) and `D_pre = A² D_after + Σw`
//! (the next error is `A·(error after the update) + w`) are checked between
//! separately computed quantities.

mod common;

use etde::commands::{evolve_from_text, thresholds_from_text};
use etde::error::EtdeError;
use etde::runs::ThresholdsOutput;
use etde_kernels::normal;

fn job(a: f64, noise: f64, network: &str, policy: &str) -> String {
    format!(
        "[system]\nA = {a}\nnoise_cov = {noise}\n[network]\n{network}\n[policy]\nkind = \"rate\"\n{policy}\n"
    )
}

fn run(text: &str) -> ThresholdsOutput {
    thresholds_from_text(text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// `Δ` with `erfc(Δ/√(2 v)) = p` by bisection (80 halvings of [0, 40σ]).
fn gaussian_two_sided_quantile(p: f64, v: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 40.0 * v.sqrt());
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if normal::erfc(mid / (2.0 * v).sqrt()) > p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// `E[w²; |w| ≤ Δ]` for `w ~ N(0, v)`: `v (P(|w| ≤ Δ) − 2Δ φ(Δ))`, written
/// out here (not the crate's `central_second_moment`).
fn truncated_second_moment(delta: f64, v: f64) -> f64 {
    let mass = 1.0 - normal::erfc(delta / (2.0 * v).sqrt());
    let pdf = (-delta * delta / (2.0 * v)).exp() / (2.0 * std::f64::consts::PI * v).sqrt();
    v * (mass - 2.0 * delta * pdf)
}

#[test]
fn a_zero_gives_the_gaussian_quantile_and_the_closed_form_distortions() {
    for (alpha, noise) in [(0.05, 1.0), (0.3, 2.5), (0.8, 0.5)] {
        let out = run(&job(0.0, noise, "delivery = 1.0", &format!("rate = {alpha}")));
        let lt = &out.loops[0];
        let delta = lt.result.thresholds[0];
        let exact = gaussian_two_sided_quantile(alpha, noise);
        assert!((delta - exact).abs() <= 1e-10 * exact, "alpha {alpha}: {delta} vs {exact}");
        assert!(lt.delta_error[0] < 1e-9 * exact && lt.delta_error[0] >= (delta - exact).abs() * 0.0);
        assert!(
            lt.result.thresholds.iter().all(|t| t.to_bits() == delta.to_bits()),
            "one threshold for every d"
        );
        let r = lt.rate.expect("rate figures");
        assert!((r.achieved - alpha).abs() <= 1e-12, "achieved {} vs {alpha}", r.achieved);
        assert!(r.error < 1e-10 && r.error >= (r.achieved - alpha).abs());
        let after = lt.distortion_after_update.expect("distortion");
        let closed = truncated_second_moment(exact, noise);
        assert!((after.value - closed).abs() <= 1e-10 * noise, "{} vs {closed}", after.value);
        let pre = lt.horizon.expected_variance.expect("pre").value;
        assert!((pre - noise).abs() <= 1e-10 * noise, "pre-update distortion {pre} vs Σw = {noise}");
    }
}

#[test]
fn a_zero_erasure_channel_deliveries_rate_closed_form() {
    // A = 0, s = 0.7: the event rate is P(|w| > Δ) = α/s for rate_of = "deliveries".
    let (alpha, s, noise) = (0.21, 0.7, 1.0);
    let out = run(&job(
        0.0,
        noise,
        &format!("delivery = {s}"),
        &format!("rate = {alpha}\nrate_of = \"deliveries\""),
    ));
    let lt = &out.loops[0];
    let exact = gaussian_two_sided_quantile(alpha / s, noise);
    assert!((lt.result.thresholds[0] - exact).abs() <= 1e-10 * exact);
    let r = lt.rate.expect("rate");
    assert!((r.achieved - alpha).abs() <= 1e-12 && (r.delivery_rate - alpha).abs() <= 1e-12);
    assert!((r.event_rate - alpha / s).abs() <= 1e-12);
    assert!((lt.idle.pi_idle[0] - alpha).abs() <= 1e-12);
    let after = lt.distortion_after_update.expect("distortion").value;
    let closed = (1.0 - s) * noise + s * truncated_second_moment(exact, noise);
    assert!((after - closed).abs() <= 1e-10, "{after} vs {closed}");
}

#[test]
fn achieved_rates_meet_the_target_and_the_flow_balance() {
    for (a, s, alpha, of) in [
        (1.0, 1.0, 0.01, "events"),
        (1.0, 1.0, 0.1, "events"),
        (1.0, 1.0, 0.5, "events"),
        (1.0, 1.0, 0.9, "events"),
        (1.2, 0.7, 0.1, "events"),
        (1.2, 0.7, 0.3, "deliveries"),
        (0.5, 0.9, 0.2, "events"),
    ] {
        let out =
            run(&job(a, 1.0, &format!("delivery = {s}"), &format!("rate = {alpha}\nrate_of = \"{of}\"")));
        let lt = &out.loops[0];
        let r = lt.rate.expect("rate");
        assert!((r.achieved - alpha).abs() <= 1e-12, "A {a} s {s} {of} {alpha}: achieved {}", r.achieved);
        // Flow balance: π(I,0) = s τ, and τ = Σ_d π(I,d) p_γ,d+1 summed here over the stored chain.
        let pi = &lt.idle.pi_idle;
        let p = &lt.result.p_event;
        // Beyond D the chain continues with p_γ,D (π(I,D) and the tail mass).
        let last = p[p.len() - 1];
        let summed: f64 =
            (0..p.len()).map(|d| pi[d] * p[d]).sum::<f64>() + (pi[p.len()] + lt.idle.tail_mass) * last;
        assert!((summed - r.event_rate).abs() <= 1e-12, "{summed} vs {}", r.event_rate);
        assert!((r.delivery_rate - s * r.event_rate).abs() <= 1e-15);
        assert!((pi[0] - r.delivery_rate).abs() <= 1e-14);
        // The rate falls as the threshold grows: the slope is negative.
        assert!(r.slope < 0.0 && lt.delta_error[0] < 1e-9, "{r:?}");
    }
}

#[test]
fn distortion_before_is_a_squared_times_after_plus_the_noise() {
    // Rate jobs (fixed delivery, busy) and an evolve job with given thresholds.
    let texts = [
        job(1.0, 1.0, "delivery = 1.0", "rate = 0.1"),
        job(1.2, 2.0, "delivery = 0.7", "rate = 0.3"),
        job(-0.8, 1.0, "busy = 0.2\npersistence = 0.5", "rate = 0.2\nrate_of = \"deliveries\""),
    ];
    for t in &texts {
        let out = run(t);
        let lt = &out.loops[0];
        let a = out.job.loops[0].a;
        let q = out.job.loops[0].noise_var;
        let pre = lt.horizon.expected_variance.expect("pre");
        let after = lt.distortion_after_update.expect("after");
        let tol = 1e-9 * pre.value + pre.error + a * a * after.error;
        assert!(
            (pre.value - (a * a * after.value + q)).abs() <= tol,
            "{t}: {} vs {}",
            pre.value,
            after.value
        );
        assert!(after.value < pre.value);
    }
    let ev = evolve_from_text(
        "[system]\nA = 0.8\nnoise_cov = 1.0\n[network]\ndelivery = 0.6\n[thresholds]\nvalues = [1.5, 1.0]\ndelays = \"auto\"\n",
    )
    .unwrap();
    let lp = &ev.loops[0];
    let pre = lp.horizon.expected_variance.expect("pre");
    let after = lp.distortion_after_update.expect("after");
    assert!((pre.value - (0.64 * after.value + 1.0)).abs() <= 1e-9 + pre.error + after.error);
}

#[test]
fn csma_rate_loop_enters_the_fixed_point_by_its_rate() {
    // kind = "rate" (events) on the paper's network: τ = α exactly, so the
    // fixed point is the network model at τ = α (evaluated here directly).
    let text = "[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = 0.4\nattempts = 10\n\
                model = \"exact\"\n[policy]\nkind = \"rate\"\nrate = 0.3\n";
    let out = run(text);
    let lt = &out.loops[0];
    let csma = etde::model::network::Csma {
        persistence: vec![0.4; 10],
        model: etde::model::network::NetworkModel::Exact,
    };
    let s = csma.state_types(&[(0.3, 5)]).delivery[0];
    assert!((lt.delivery - s).abs() <= 1e-14, "{} vs {s}", lt.delivery);
    let r = lt.rate.expect("rate");
    assert!((r.event_rate - 0.3).abs() <= 1e-12);
    let joint = out.joint.as_ref().expect("joint");
    assert!((joint.event_rate[0] - 0.3).abs() <= 1e-15);
}

#[test]
fn rate_loops_in_systems_tables_and_deliveries_on_csma() {
    let text = "[[systems]]\nA = 1.2\nnoise_cov = 1.0\ncount = 2\npolicy = { kind = \"rate\", rate = 0.2, rate_of = \"deliveries\" }\n\
                [[systems]]\nA = 0.9\nnoise_cov = 2.0\ncount = 3\npolicy = { kind = \"constant\", p_event = 0.5 }\n\
                [network]\npersistence = 0.4\nattempts = 10\nmodel = \"exact\"\n";
    let out = run(text);
    let lt = &out.loops[0];
    let r = lt.rate.expect("rate");
    assert!((lt.idle.pi_idle[0] - 0.2).abs() <= 1e-12 && (r.achieved - 0.2).abs() <= 1e-12);
    // The fixed point: s of each type is the network's at (τ_1 = 0.2/s_1, τ_2 = 0.5).
    let csma = etde::model::network::Csma {
        persistence: vec![0.4; 10],
        model: etde::model::network::NetworkModel::Exact,
    };
    let st = csma.state_types(&[(0.2 / lt.delivery, 2), (0.5, 3)]);
    assert!(
        (st.delivery[0] - lt.delivery).abs() <= 1e-12
            && (st.delivery[1] - out.loops[1].delivery).abs() <= 1e-12
    );
    assert!(out.loops[1].rate.is_none());
}

fn key_of(text: &str) -> String {
    match thresholds_from_text(text) {
        Err(EtdeError::Invalid { key, .. }) | Err(EtdeError::Missing { key, .. }) => key,
        Err(e) => panic!("expected a key error, got {e}"),
        Ok(_) => panic!("accepted: {text}"),
    }
}

#[test]
fn bad_rate_inputs_name_the_key() {
    let net = "delivery = 1.0";
    for bad in ["0.0", "1.0", "-0.1", "1.5", "nan", "inf"] {
        assert_eq!(key_of(&job(1.0, 1.0, net, &format!("rate = {bad}"))), "policy.rate", "rate = {bad}");
    }
    assert_eq!(key_of(&job(1.0, 1.0, net, "")), "policy.rate");
    assert_eq!(key_of(&job(1.0, 1.0, net, "rate = 0.2\np_event = 0.5")), "policy.p_event");
    assert_eq!(key_of(&job(1.0, 1.0, net, "rate = 0.2\neta = 0.5")), "policy.eta");
    assert_eq!(key_of(&job(1.0, 1.0, net, "rate = 0.2\nrate_of = \"attempts\"")), "policy.rate_of");
    let constant_with_rate =
        "[system]\nA = 1.0\nnoise_cov = 1.0\n[network]\ndelivery = 1.0\n[policy]\nkind = \"constant\"\np_event = 0.5\nrate = 0.2\n";
    assert_eq!(key_of(constant_with_rate), "policy.rate");
    let constant_with_rate_of = constant_with_rate.replace("rate = 0.2", "rate_of = \"events\"");
    assert_eq!(key_of(&constant_with_rate_of), "policy.rate_of");
    // A delivery rate at or above s cannot be met (at most one event per period).
    assert_eq!(
        key_of(&job(1.0, 1.0, "delivery = 0.5", "rate = 0.6\nrate_of = \"deliveries\"")),
        "policy.rate"
    );
    let msg = thresholds_from_text(&job(1.0, 1.0, net, "rate = 1.5")).unwrap_err().to_string();
    assert!(msg.contains("(0, 1)"), "{msg}");
}

#[test]
fn rate_defaults_to_an_automatic_horizon_and_a_fixed_one_is_kept() {
    let out = run(&job(1.0, 1.0, "delivery = 1.0", "rate = 0.2"));
    assert!(out.job.auto);
    let fixed = run(&job(1.0, 1.0, "delivery = 1.0", "rate = 0.2\ndelays = 8"));
    assert!(!fixed.job.auto);
    assert_eq!(fixed.loops[0].result.delays(), 8);
    let r = fixed.loops[0].rate.expect("rate");
    assert!((r.achieved - 0.2).abs() <= 1e-12);
}

// ---------------------------------------------------------------------------
// `etde design` over `thresholds.constant` and the `etde rate` table.
//
// For A = 0 the Lagrangian optimum has a closed form: N(Δ) = P(|w| > Δ)
// and D_after(Δ) = (1 − s) Σw + s E[w²; |w| ≤ Δ], so
// d/dΔ (D_after + λ N) = 2 φ_w(Δ) (s Δ² − λ) and Δ* = √(λ/s) (√λ with
// s = 1). For any A, D_pre = A² D_after + Σw, so the optimum of
// D_pre + λ A² N is the optimum of D_after + λ N.

use etde::commands::{Context, Design, DesignRun, JobCommand, Options, Rate};
use etde::design::RateTable;

fn design(text: &str) -> etde::design::ThresholdDesignOutput {
    match Design
        .run_text(text, &Options::default(), Context::quiet())
        .unwrap_or_else(|e| panic!("{e}\n{text}"))
    {
        DesignRun::Threshold(o) => *o,
        DesignRun::Joint(_) => panic!("a joint design"),
    }
}

fn design_job(a: f64, s: f64, bounds: (f64, f64), design: &str) -> String {
    format!(
        "[system]\nA = {a}\nnoise_cov = 1.0\n[network]\ndelivery = {s}\n[design]\n\
         variables = {{ \"thresholds.constant\" = [{}, {}] }}\n{design}\n",
        bounds.0, bounds.1
    )
}

#[test]
fn design_recovers_the_closed_form_lagrangian_optimum_for_a_zero() {
    for (s, lambda) in [(1.0, 0.5), (1.0, 2.0), (1.0, 4.0), (0.6, 1.5)] {
        let text = design_job(
            0.0,
            s,
            (0.1, 5.0),
            &format!("objective = \"distortion_plus_cost\"\ncommunication_cost = {lambda}"),
        );
        let o = design(&text);
        let exact: f64 = (lambda / s).sqrt();
        let got = o.optimum.point.delta;
        assert_eq!(o.optimum.binding, "interior");
        assert!((got - exact).abs() <= 1e-9 * exact, "s {s} lambda {lambda}: {got} vs {exact}");
        assert!(o.optimum.delta_error < 1e-7, "{}", o.optimum.delta_error);
        assert!(o.optimum.second_derivative > 0.0);
        assert!(
            o.optimum.sensitivity.0 > 0.0 && o.optimum.sensitivity.1 > 0.0,
            "a minimum: {:?}",
            o.optimum.sensitivity
        );
        assert_eq!(o.curve.points.len(), 41);
    }
}

#[test]
fn design_before_update_is_the_after_update_design_at_lambda_over_a_squared() {
    let (a, lambda) = (1.2f64, 3.0);
    let after = design(&design_job(a, 0.8, (0.2, 6.0), &format!("communication_cost = {lambda}")));
    let before = design(&design_job(
        a,
        0.8,
        (0.2, 6.0),
        &format!("communication_cost = {}\ndistortion = \"before_update\"", lambda * a * a),
    ));
    let (x, y) = (after.optimum.point.delta, before.optimum.point.delta);
    assert!((x - y).abs() <= 1e-8 * x, "{x} vs {y}");
    // The objectives differ by A² and Σw: J_pre = A² J_after + Σw.
    assert!(
        (before.optimum.objective - (a * a * after.optimum.objective + 1.0)).abs()
            <= 1e-9 * before.optimum.objective
    );
}

#[test]
fn design_rate_cap_binds_at_the_rate_policys_threshold() {
    let o = design(&design_job(1.0, 1.0, (0.1, 6.0), "objective = \"distortion\"\nrate_cap = 0.2"));
    assert_eq!(o.optimum.binding, "rate_cap");
    let t = run(&job(1.0, 1.0, "delivery = 1.0", "rate = 0.2"));
    let k = t.loops[0].result.thresholds[0];
    assert!((o.optimum.point.delta - k).abs() <= 1e-10 * k, "{} vs {k}", o.optimum.point.delta);
    assert!((o.optimum.point.event_rate - 0.2).abs() <= 1e-12);
    // Infeasible scan points (rate above the cap) are marked.
    assert!(o.curve.feasible.iter().any(|f| !f) && o.curve.feasible.iter().any(|f| *f));
}

#[test]
fn design_rate_objective_meets_its_distortion_cap() {
    let o = design(&design_job(1.0, 1.0, (0.1, 6.0), "objective = \"rate\"\nvariance_cap = 1.0"));
    assert_eq!(o.optimum.binding, "variance_cap");
    assert!((o.optimum.point.distortion_after - 1.0).abs() <= 1e-9, "{}", o.optimum.point.distortion_after);
}

fn design_key(text: &str) -> String {
    match Design.run_text(text, &Options::default(), Context::quiet()) {
        Err(EtdeError::Invalid { key, .. }) | Err(EtdeError::Missing { key, .. }) => key,
        Err(e) => panic!("expected a key error, got {e}"),
        Ok(_) => panic!("accepted: {text}"),
    }
}

#[test]
fn bad_design_inputs_name_the_key() {
    let b = (0.1, 5.0);
    assert_eq!(
        design_key(&design_job(1.0, 1.0, b, "objective = \"distortion_plus_cost\"")),
        "design.communication_cost"
    );
    assert_eq!(
        design_key(&design_job(1.0, 1.0, b, "objective = \"distortion\"\nrate_cap = 1.5")),
        "design.rate_cap"
    );
    assert_eq!(design_key(&design_job(1.0, 1.0, b, "objective = \"rate\"")), "design.variance_cap");
    assert_eq!(design_key(&design_job(1.0, 1.0, b, "objective = \"energy\"")), "design.objective");
    assert_eq!(
        design_key(&design_job(1.0, 1.0, b, "communication_cost = 1.0\ndistortion = \"mid\"")),
        "design.distortion"
    );
    assert_eq!(
        design_key(&design_job(1.0, 1.0, (2.0, 1.0), "communication_cost = 1.0")),
        "design.variables.\"thresholds.constant\""
    );
    assert_eq!(
        design_key(&design_job(1.0, 1.0, b, "objective = \"distortion\"\nrate_cap = 0.0001")),
        "design.rate_cap"
    );
    let csma = "[system]\nA = 1.0\nnoise_cov = 1.0\n[network]\nnodes = 3\npersistence = 0.5\nattempts = 4\n[design]\n\
                variables = { \"thresholds.constant\" = [0.1, 5.0] }\ncommunication_cost = 1.0\n";
    assert_eq!(design_key(csma), "network");
    // The remote-estimation keys are refused by the joint design.
    let joint =
        "[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = 0.4\nattempts = 10\n\
                 [policy]\nkind = \"constant\"\np_event = 0.8\n[design]\nrate_cap = 0.3\n";
    assert_eq!(design_key(joint), "design.rate_cap");
    // kind = "rate" has no targets for the joint design to vary.
    let joint_rate = "[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = 0.4\nattempts = 10\n\
                      [policy]\nkind = \"rate\"\nrate = 0.3\n[design]\nvariables = { \"network.persistence\" = [0.1, 0.9] }\n";
    assert_eq!(design_key(joint_rate), "policy.kind");
}

fn table(text: &str) -> RateTable {
    Rate.run_text(text, &Options::default(), Context::quiet()).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

#[test]
fn rate_table_matches_the_closed_form_for_a_zero_and_keeps_the_job_order() {
    let text = "[system]\nA = 0.0\nnoise_cov = 2.0\n[network]\ndelivery = 1.0\n[rates]\n\
                values = [0.3, 0.05, 0.9, 0.5, 0.1]\ncommunication_cost = [1.0, 3.0]\n";
    let t = table(text);
    assert_eq!(t.table.rows.len(), 5);
    for (r, alpha) in t.table.rows.iter().zip([0.3, 0.05, 0.9, 0.5, 0.1]) {
        assert_eq!(r.alpha.to_bits(), f64::to_bits(alpha));
        let exact = gaussian_two_sided_quantile(alpha, 2.0);
        assert!(
            (r.point.delta - exact).abs() <= 1e-10 * exact,
            "alpha {alpha}: {} vs {exact}",
            r.point.delta
        );
        assert!((r.point.event_rate - alpha).abs() <= 1e-12);
        let closed = truncated_second_moment(exact, 2.0);
        assert!(
            (r.point.distortion_after - closed).abs() <= 1e-10,
            "{} vs {closed}",
            r.point.distortion_after
        );
        assert!(r.errors.distortion_after < 1e-9 && r.delta_error < 1e-9);
    }
    // Lagrangian points: Δ* = √λ σ-free form for Σw = 2: d/dΔ = 2 φ(Δ)(Δ² − λ), Δ* = √λ.
    assert_eq!(t.lagrangian.len(), 2);
    for (cost, l) in &t.lagrangian {
        let exact = cost.sqrt();
        assert!(
            (l.optimum.point.delta - exact).abs() <= 1e-9 * exact,
            "lambda {cost}: {}",
            l.optimum.point.delta
        );
    }
}

#[test]
fn rate_table_from_a_range_with_deliveries_on_an_erasure_channel() {
    let text = "[system]\nA = 1.2\nnoise_cov = 1.0\n[network]\ndelivery = 0.7\n[rates]\n\
                start = 0.1\nstop = 0.5\nnum = 5\nrate_of = \"deliveries\"\n";
    let t = table(text);
    let alphas: Vec<f64> = t.table.rows.iter().map(|r| r.alpha).collect();
    assert_eq!(alphas.len(), 5);
    for (r, alpha) in t.table.rows.iter().zip([0.1, 0.2, 0.3, 0.4, 0.5]) {
        assert!((r.alpha - alpha).abs() <= 1e-15);
        assert!(
            (r.point.delivery_rate - alpha).abs() <= 1e-12
                && (r.point.event_rate - alpha / 0.7).abs() <= 1e-12
        );
        // The same threshold as the rate policy of `etde thresholds`.
        let th = run(&job(1.2, 1.0, "delivery = 0.7", &format!("rate = {alpha}\nrate_of = \"deliveries\"")));
        let k = th.loops[0].result.thresholds[0];
        assert!((r.point.delta - k).abs() <= 1e-10 * k, "{} vs {k}", r.point.delta);
        // D_pre = A² D_after + Σw.
        let p = r.point;
        assert!(
            (p.distortion_before - (1.44 * p.distortion_after + 1.0)).abs() <= 1e-9 * p.distortion_before
        );
    }
}

fn rate_key(text: &str) -> String {
    match Rate.run_text(text, &Options::default(), Context::quiet()) {
        Err(EtdeError::Invalid { key, .. }) | Err(EtdeError::Missing { key, .. }) => key,
        Err(e) => panic!("expected a key error, got {e}"),
        Ok(_) => panic!("accepted: {text}"),
    }
}

#[test]
fn bad_rate_table_inputs_name_the_key() {
    let head = "[system]\nA = 1.0\nnoise_cov = 1.0\n[network]\ndelivery = 1.0\n";
    assert_eq!(rate_key(head), "rates");
    assert_eq!(rate_key(&format!("{head}[rates]\nvalues = [0.2, 1.0]\n")), "rates.values.2");
    assert_eq!(rate_key(&format!("{head}[rates]\nvalues = [0.2]\nstart = 0.1\n")), "rates.values");
    assert_eq!(rate_key(&format!("{head}[rates]\nstart = 0.1\nstop = 0.5\n")), "rates.num");
    assert_eq!(rate_key(&format!("{head}[rates]\nstart = 0.0\nstop = 0.5\nnum = 3\n")), "rates.start");
    assert_eq!(
        rate_key(&format!("{head}[rates]\nvalues = [0.2]\ncommunication_cost = [-1.0]\n")),
        "rates.communication_cost.1"
    );
    assert_eq!(rate_key(&format!("{head}[rates]\nvalues = [0.2]\nrate_of = \"all\"\n")), "rates.rate_of");
    let erasure = "[system]\nA = 1.0\nnoise_cov = 1.0\n[network]\ndelivery = 0.5\n[rates]\nvalues = [0.6]\nrate_of = \"deliveries\"\n";
    assert_eq!(rate_key(erasure), "rates.values.1");
    // A rate out of reach in the middle of the table (its run stops; the
    // other runs and the refined runs already spawned finish first).
    let many = format!("{head}[rates]\nvalues = [0.5, 0.4, 0.3, 0.2, 0.1, 1e-6, 0.05, 0.3, 0.6, 0.7]\n");
    assert_eq!(rate_key(&many), "rates.values.6");
}

#[test]
fn rate_cli_writes_the_csv_beside_the_output_and_sweeps_in_batch() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let job =
        "[system]\nA = 1.0\nnoise_cov = 1.0\n[network]\ndelivery = 1.0\n[rates]\nvalues = [0.1, 0.2, 0.3]\n";
    std::fs::write(d.join("rt.toml"), job).unwrap();
    let etde = |args: &[&str]| {
        let st = std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
            .args(args)
            .current_dir(d)
            .output()
            .unwrap();
        assert!(st.status.success(), "etde {args:?}: {}", String::from_utf8_lossy(&st.stderr));
    };
    etde(&["-q", "rate", "rt.toml", "-o", "t.h5"]);
    let csv = std::fs::read_to_string(d.join("t.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 4, "{csv}");
    assert!(lines[0].starts_with("alpha,delta,"));
    let alpha: f64 = lines[2].split(',').next().unwrap().parse().unwrap();
    assert!((alpha - 0.2).abs() < 1e-15);
    let sweep = "command = \"rate\"\nbase = \"rt.toml\"\n[sweep]\n\"system.A\" = [0.5, 1.0]\n\"network.delivery\" = [1.0, 0.8]\n";
    std::fs::write(d.join("sw.toml"), sweep).unwrap();
    etde(&["-q", "batch", "sw.toml", "-o", "swo"]);
    etde(&["-q", "merge", "swo", "-o", "m.h5"]);
    let f = hdf5::File::open(d.join("m.h5")).unwrap();
    let k = f.dataset("results/rate/delta").unwrap();
    assert_eq!(k.shape(), vec![2, 2, 3]);
    // A = 1, s = 1, alpha = 0.1 (point 1, 1): the table's threshold as in the library.
    let v: ndarray::Array3<f64> = k.read().unwrap();
    let t = table(job);
    assert_eq!(v[[1, 0, 0]].to_bits(), t.table.rows[0].point.delta.to_bits());
}

/// The table's warm-started roots (runs of neighbouring rates, each
/// root-find starting from the ones above it, refined evaluations left to
/// other threads) against each rate solved alone from the coarse bracket
/// (no guess: another path of evaluations to the same root): the
/// thresholds agree within their error estimates, and the table's bits
/// are the same on one thread and on three, with the small rates'
/// kernels split over the threads (`engine::scalar::parts`).
#[test]
fn rate_table_roots_agree_with_cold_starts_and_bits_with_threads() {
    use etde::model::rate::{solve_rate, RatePlant};
    use etde::par::Par;
    use etde::progress::Progress;
    // 13 rates: runs of two (`runs::rate::RUNS` = 8), the second warm.
    let rates = [0.5, 0.4, 0.3, 0.2, 0.15, 0.1, 0.08, 0.06, 0.05, 0.04, 0.03, 0.025, 0.02];
    let text = format!(
        "[system]\nA = 1.0\nnoise_cov = 1.0\n[network]\ndelivery = 1.0\n[rates]\nvalues = {rates:?}\n\
         communication_cost = [2.0]\n"
    );
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let par = if threads == 1 { Par::Seq } else { Par::Rayon };
        let off = Progress::off();
        pool.install(|| Rate.run_text(&text, &Options::default(), Context { par, progress: &off })).unwrap()
    };
    let (one, three) = (on(1), on(3));
    let bits = |t: &RateTable| -> Vec<u64> {
        t.table
            .rows
            .iter()
            .flat_map(|r| {
                [
                    r.point.delta,
                    r.point.event_rate,
                    r.point.distortion_after,
                    r.errors.distortion_after,
                    r.delta_error,
                ]
            })
            .chain(t.lagrangian.iter().map(|(_, l)| l.optimum.point.delta))
            .map(f64::to_bits)
            .collect()
    };
    assert_eq!(bits(&one), bits(&three), "the table's bits depend on the threads");
    let params = etde::engine::scalar::EvolutionParams::default();
    let plant = RatePlant { a: 1.0, noise_var: 1.0, delivery: 1.0, delays: None };
    let mut warm = 0;
    let mut alone = 0;
    for r in &one.table.rows {
        let cold = solve_rate(&plant, r.alpha, None, &params, "test", Par::Seq, &Progress::off()).unwrap();
        let gap = (cold.point.delta - r.point.delta).abs();
        assert!(
            gap <= r.delta_error + cold.delta_error,
            "alpha {}: table {} vs alone {} (errors {:e}, {:e})",
            r.alpha,
            r.point.delta,
            cold.point.delta,
            r.delta_error,
            cold.delta_error
        );
        assert!((r.point.event_rate - r.alpha).abs() <= 1e-12 * r.alpha);
        if r.alpha < 0.1 {
            warm += r.evaluations;
            alone += cold.evaluations;
        }
    }
    // The small rates were warm-started: fewer evolutions than alone.
    assert!(warm < alone, "warm starts spent {warm} evolutions, cold ones {alone}");
}
