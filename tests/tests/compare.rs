//! Compare: ablation, analogy mappings of analogy-neutral modes, and the integrated formulation
//! against the multibody one — the slides' findings, as numbers.

use eom_core::compare::{CompareAnswer, VariantAnswer, compare_json};

/// A lander thrusting at 1.1 g_lunar, one analogy-neutral mode 1.2 m forward of the rigid CG,
/// displaced 1 cm, with a small pitch-torque doublet: small-amplitude motion.
fn scenario(extra: &str) -> String {
    format!(
        r#"{{
  "gravity": [0, 0, -1.625],
  "vehicle": {{"mass": 9000, "cg": [0, 0, 0], "inertia": [[14000,0,0],[0,18000,0],[0,0,18000]]}},
  "thrust": {{"point": [-2.0, 0, 0], "magnitude": 17875}},
  "torque": {{"t": [0, 2, 2.2, 4, 4.2, 6, 6.2, 30], "value": [[0,0,0],[0,0,0],[0,300,0],[0,300,0],[0,-300,0],[0,-300,0],[0,0,0],[0,0,0]]}},
  "slosh": [{{"type": "mode", "mass": 1000, "frequency": 1.8, "damping_ratio": 0.002,
              "position": [1.2, 0, 0], "initial": {{"displacement": [0, 0.01]}}}}],
  "initial": {{"position": [0,0,1500], "velocity": [0,0,0],
              "attitude": [0.7071067811865476, 0, -0.7071067811865476, 0], "rates": [0,0,0]}},
  "duration": 30, "output_interval": 0.02 {extra}
}}"#
    )
}

fn run(variants: &str) -> CompareAnswer {
    let doc = format!(
        r#"{{"scenario": {}, "variants": {variants}, "output": {{"results": false}}}}"#,
        scenario("")
    );
    compare_json(&doc, None).unwrap()
}

fn label<'a>(answer: &'a CompareAnswer, label: &str) -> &'a VariantAnswer {
    answer.variants.iter().find(|v| v.label == label).unwrap()
}

#[test]
fn msd_and_pendulum_case_a_coincide_and_case_b_does_not() {
    let answer = run(r#"[
        {"label": "msd"},
        {"label": "pendulum (a)", "analogy": "pendulum-mass-aligned"},
        {"label": "pendulum (b)", "analogy": "pendulum-hinge-aligned"}
    ]"#);
    assert_eq!(answer.baseline, "msd");
    let base = label(&answer, "msd");
    assert_eq!(base.differences.score(), 0.0);
    // Case (a), bob at the MSD point and L = a/ω²: the linear models are identical (the danger
    // zone tests check their roots to 1e-9), so the torque on the vehicle coincides up to the
    // second-order terms — (y/L)² ≈ 3e-4 at 1 cm on a 0.55 m rod, (ω/ω_s)² ≈ 1e-4 — which over
    // ~9 slosh periods accumulate as phase: 1e-2 of the peak torque bounds that with margin
    // (measured 3e-3), and a first-order difference would be ~0.1–1.
    let a = &label(&answer, "pendulum (a)").differences;
    assert!(
        a.slosh[0].moment.max_relative < 1e-2,
        "{:?}",
        a.slosh[0].moment
    );
    assert!(a.rates.max_relative < 1e-2, "{:?}", a.rates);
    // Case (b), hinge at the MSD point: the mass sits L lower; a different torque altogether.
    let b = &label(&answer, "pendulum (b)").differences;
    assert!(
        b.slosh[0].moment.max_relative > 0.3,
        "{:?}",
        b.slosh[0].moment
    );
    assert!(b.rates.max_relative > 10.0 * a.rates.max_relative);
}

#[test]
fn integrated_formulation_double_counts_k3_with_a_pendulum_only() {
    let run_pair = |analogy: &str| {
        let answer = run(&format!(
            r#"[
            {{"label": "multibody", "analogy": "{analogy}"}},
            {{"label": "integrated", "analogy": "{analogy}", "formulation": "integrated"}}
        ]"#
        ));
        label(&answer, "integrated").differences.rates.max_relative
    };
    let msd = run_pair("msd");
    let case_a = run_pair("pendulum-mass-aligned");
    let case_b = run_pair("pendulum-hinge-aligned");
    println!(
        "integrated vs multibody, rates max_relative: msd {msd:.2e}, (a) {case_a:.2e}, (b) {case_b:.2e}"
    );
    // MSD: the lateral reaction acts at the mass's own neutral point and the explicit k3 term is
    // the only k3 moment: integrated and multibody agree to second order (measured 1.3e-6).
    assert!(msd < 1e-4, "{msd}");
    // Pendulum (a): the reaction acts at the hinge, L forward, whose extra moment L m ω² δ ≈ m a δ
    // is the k3 moment again, on top of the explicit one: a first-order error (measured 9e-2).
    assert!(
        case_a > 0.03 && case_a > 100.0 * msd,
        "(a) {case_a} vs msd {msd}"
    );
    // Case (b) mitigates it (hinge at the MSD point), though it does not remove it.
    assert!(case_b < case_a, "(b) {case_b} vs (a) {case_a}");
    // The integrated MSD without its explicit k3 term is as wrong as the multibody MSD without it:
    // the term is counted once, and needed.
    let answer = run(r#"[
        {"label": "multibody"},
        {"label": "integrated no k3", "formulation": "integrated", "model": {"terms": {"offset_moment": false}}},
        {"label": "multibody no k3", "model": {"terms": {"offset_moment": false}}}
    ]"#);
    let int = label(&answer, "integrated no k3")
        .differences
        .rates
        .max_relative;
    let mb = label(&answer, "multibody no k3")
        .differences
        .rates
        .max_relative;
    assert!(
        int > 0.03 && (int - mb).abs() < 0.05 * mb,
        "integrated {int} vs multibody {mb}"
    );
}

/// The integrated formulation reports the same quantity as the multibody one — the whole load of
/// each mode on the vehicle, its lumped mass's rigid-body reaction included — so the two are set
/// side by side: for an MSD they agree to second order, as the rates do, while the lateral
/// feedback alone would be off by the mass's whole weight under thrust.
#[test]
fn integrated_loads_are_the_same_quantity_as_the_multibody_loads() {
    let answer = run(r#"[
        {"label": "multibody"},
        {"label": "integrated", "formulation": "integrated"}
    ]"#);
    let d = &label(&answer, "integrated").differences.slosh[0];
    assert!(d.force.max_relative < 1e-3, "{:?}", d.force);
    assert!(d.moment.max_relative < 1e-3, "{:?}", d.moment);
}

#[test]
fn ablation_of_the_bundled_scenario_ranks_every_term() {
    let scenario =
        eom_core::scenario::Scenario::from_json(eom_core::bundled::LANDER_PITCHOVER).unwrap();
    let doc = eom_core::compare::ablation(&scenario);
    let answer = eom_core::compare::compare(&doc, None).unwrap();
    assert_eq!(answer.baseline, "full");
    assert_eq!(answer.ranking.len(), answer.variants.len() - 1);
    for v in answer.variants.iter().filter(|v| !v.baseline) {
        assert!(v.score > 0.0, "{}: no difference", v.label);
        assert!(v.result.is_none(), "results were not asked for");
    }
    // Each score again, independently of compare.rs: every variant simulated on its own and its
    // largest difference from the full model taken here (rates and slosh displacement by vector
    // norm, attitude by the rotation angle, each over the full model's peak or its floor).
    use eom_core::simulate::simulate;
    let run = |i: usize| simulate(&doc.variant_scenario(i).validate().unwrap(), None).unwrap();
    let full = run(0);
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let worst = |a: &[Vec<f64>], b: &[Vec<f64>], floor: f64| {
        let peak = b.iter().map(|v| norm(v)).fold(0.0, f64::max).max(floor);
        a.iter()
            .zip(b)
            .map(|(x, y)| norm(&x.iter().zip(y).map(|(p, q)| p - q).collect::<Vec<_>>()))
            .fold(0.0, f64::max)
            / peak
    };
    let angle = |a: &[f64; 4], b: &[f64; 4]| {
        let qa = nalgebra::Quaternion::new(a[0], a[1], a[2], a[3]);
        let qb = nalgebra::Quaternion::new(b[0], b[1], b[2], b[3]);
        let d = qa.conjugate() * qb;
        2.0 * d.imag().norm().atan2(d.w.abs())
    };
    let rows = |xs: &[[f64; 3]]| xs.iter().map(|x| x.to_vec()).collect::<Vec<_>>();
    let mut independent: Vec<(f64, String)> = Vec::new();
    for (i, v) in doc.variants.iter().enumerate().skip(1) {
        let r = run(i);
        let mut score = worst(&rows(&r.rates), &rows(&full.rates), 0.01);
        let turn = full
            .attitude
            .iter()
            .map(|q| angle(q, &full.attitude[0]))
            .fold(0.0, f64::max)
            .max(0.1);
        let att = r
            .attitude
            .iter()
            .zip(&full.attitude)
            .map(|(a, b)| angle(a, b))
            .fold(0.0, f64::max);
        score = score.max(att / turn);
        for (a, b) in r.slosh.iter().zip(&full.slosh) {
            let d = |t: &eom_core::simulate::SloshTrack| {
                t.displacement
                    .iter()
                    .map(|x| x.to_vec())
                    .collect::<Vec<_>>()
            };
            score = score.max(worst(&d(a), &d(b), 1e-3));
        }
        let reported = label(&answer, &v.label).score;
        assert!(
            (score - reported).abs() <= 1e-9 * score,
            "{}: {score} here, {reported} in the answer",
            v.label
        );
        independent.push((score, v.label.clone()));
    }
    independent.sort_by(|a, b| b.0.total_cmp(&a.0));
    let order: Vec<String> = independent.into_iter().map(|(_, l)| l).collect();
    assert_eq!(answer.ranking, order);
    // The fast-manoeuvre terms matter beyond the reference tolerance (1e-6 of the peak).
    for term in ["coriolis", "centrifugal", "euler", "offset_moment"] {
        let v = label(&answer, &format!("no {term}"));
        assert!(v.score > 1e-6, "{term}: {}", v.score);
    }
}

#[test]
fn results_are_included_and_down_sampled_on_request() {
    let doc = format!(
        r#"{{"scenario": {}, "variants": [{{"label": "full"}}, {{"label": "lv", "model": {{"variant": "launch-vehicle"}}, "baseline": true}}],
            "output": {{"interval": 0.1}}}}"#,
        scenario("")
    );
    let answer = compare_json(&doc, None).unwrap();
    assert_eq!(answer.baseline, "lv");
    let full = label(&answer, "full");
    assert!(!full.baseline && full.model == "full");
    let result = full.result.as_ref().unwrap();
    assert_eq!(result.t.len(), 301);
    assert!((result.t[1] - 0.1).abs() < 1e-12);
    assert_eq!(result.slosh[0].displacement.len(), 301);
    assert_eq!(label(&answer, "lv").terms.len(), 10);
}

#[test]
fn bad_compare_documents_name_the_field() {
    let cases = [
        (r#"[{"label": "a"}, {"label": "a"}]"#, "/variants/1/label"),
        (r#"[]"#, "/variants"),
        (r#"[{"label": ""}]"#, "/variants/0/label"),
        (
            r#"[{"label": "a", "baseline": true}, {"label": "b", "baseline": true}]"#,
            "/variants",
        ),
        (
            r#"[{"label": "a", "model": {"terms": {"coriolus": false}}}]"#,
            "/variants/0/model/terms/coriolus",
        ),
        (
            r#"[{"label": "a", "model": {"variant": "fast"}}]"#,
            "/variants/0/model/variant",
        ),
        (
            r#"[{"label": "a", "analogy": "spring"}]"#,
            "/variants/0/analogy",
        ),
        (
            r#"[{"label": "a", "formulation": "lumped"}]"#,
            "/variants/0/formulation",
        ),
    ];
    for (variants, pointer) in cases {
        let doc = format!(
            r#"{{"scenario": {}, "variants": {variants}}}"#,
            scenario("")
        );
        let err = compare_json(&doc, None).unwrap_err().to_string();
        assert!(err.contains(pointer), "{variants}: {err}");
    }
    // An analogy for a scenario whose tanks are analogies already is refused, not ignored.
    let explicit = scenario("").replace(
        r#"{"type": "mode", "mass": 1000, "frequency": 1.8, "damping_ratio": 0.002,
              "position": [1.2, 0, 0]"#,
        r#"{"type": "msd", "mass": 1000, "stiffness": 3240, "damping": 7.2,
              "position": [1.2, 0, 0]"#,
    );
    assert!(explicit.contains(r#""type": "msd""#));
    let doc = format!(
        r#"{{"scenario": {explicit}, "variants": [{{"label": "a"}}, {{"label": "p", "analogy": "pendulum-mass-aligned"}}]}}"#
    );
    let err = compare_json(&doc, None).unwrap_err().to_string();
    assert!(
        err.contains("/variants/1/analogy") && err.contains("has none"),
        "{err}"
    );
    // A pendulum mapping without thrust has no nominal axial acceleration.
    let no_thrust = scenario("").replace(r#""magnitude": 17875"#, r#""magnitude": 0"#);
    let doc = format!(
        r#"{{"scenario": {no_thrust}, "variants": [{{"label": "p", "analogy": "pendulum-mass-aligned"}}]}}"#
    );
    let err = compare_json(&doc, None).unwrap_err().to_string();
    assert!(
        err.contains("/variants/0/analogy") && err.contains("axial_acceleration"),
        "{err}"
    );
    // A down-sampling interval that is not a multiple of the output interval.
    let doc = format!(
        r#"{{"scenario": {}, "variants": [{{"label": "a"}}], "output": {{"interval": 0.03}}}}"#,
        scenario("")
    );
    let err = compare_json(&doc, None).unwrap_err().to_string();
    assert!(err.contains("/output/interval"), "{err}");
}
