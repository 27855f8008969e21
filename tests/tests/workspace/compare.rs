//! Compare: ablation, analogy mappings of analogy-neutral modes, and the integrated formulation
//! against the multibody one — the slides' findings, as numbers.

use eom_core::analysis::compare::{CompareAnswer, VariantAnswer, compare_json};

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
        eom_core::document::scenario::Scenario::from_json(eom_core::bundled::LANDER_PITCHOVER)
            .unwrap();
    let doc = eom_core::analysis::compare::ablation(&scenario);
    let answer = eom_core::analysis::compare::compare(&doc, None).unwrap();
    assert_eq!(answer.baseline, "full");
    assert_eq!(answer.ranking.len(), answer.variants.len() - 1);
    for v in answer.variants.iter().filter(|v| !v.baseline) {
        assert!(v.score > 0.0, "{}: no difference", v.label);
        assert!(v.result.is_none(), "results were not asked for");
    }
    // Each score again, independently of compare.rs: every variant simulated on its own and its
    // largest difference from the full model taken here (rates and slosh displacement by vector
    // norm, attitude by the rotation angle, each over the full model's peak or its floor).
    use eom_core::solve::simulate::simulate;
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
            let d = |t: &eom_core::solve::simulate::SloshTrack| {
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
        // The analogy and the formulation in both of a variant's places: refused, not one of
        // them silently dropped.
        (
            r#"[{"label": "a", "analogy": "msd", "model": {"analogy": "pendulum-mass-aligned"}}]"#,
            "/variants/0/analogy: given twice",
        ),
        (
            r#"[{"label": "a", "formulation": "integrated", "model": {"formulation": "multibody"}}]"#,
            "/variants/0/formulation: given twice",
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

/// The slides' three statements on the integrated formulation, with where a pendulum's mass is
/// lumped as a choice (`model.lump`): the integrated MSD is the multibody model (second order);
/// the integrated pendulum (a), lumped at its bob, counts the k3 moment twice (its lateral
/// reaction acts at the hinge, a rod length from the mass); with the hinge at the MSD point
/// (case (b)) and the mass lumped there — the slides' mitigation — most of that error goes.
/// Each is the integrated variant against the multibody model of the same analogy.
#[test]
fn lumping_a_case_b_pendulum_at_its_hinge_removes_most_of_the_double_counting() {
    let error = |analogy: &str, lump: &str| {
        let answer = run(&format!(
            r#"[
            {{"label": "multibody", "analogy": "{analogy}"}},
            {{"label": "integrated", "analogy": "{analogy}", "formulation": "integrated", "model": {{"lump": "{lump}"}}}}
        ]"#
        ));
        label(&answer, "integrated").differences.rates.max_relative
    };
    let msd = error("msd", "bob");
    let a_bob = error("pendulum-mass-aligned", "bob");
    let b_bob = error("pendulum-hinge-aligned", "bob");
    let b_hinge = error("pendulum-hinge-aligned", "hinge");
    let a_hinge = error("pendulum-mass-aligned", "hinge");
    println!(
        "integrated vs multibody, rates max_relative: msd {msd:.3e}, (a) bob {a_bob:.3e}, (a) hinge {a_hinge:.3e}, (b) bob {b_bob:.3e}, (b) hinge {b_hinge:.3e}"
    );
    // An MSD's lumped point is its neutral point whatever `lump` says.
    assert_eq!(msd, error("msd", "hinge"));
    assert!(msd < 1e-4, "{msd}");
    assert!(a_bob > 0.03, "(a) {a_bob}");
    // Measured 3.8e-5 against 9.0e-2: lumped where its reaction acts, the mass no longer adds
    // the k3 moment a second time.
    assert!(
        b_hinge < 1e-2 * a_bob,
        "(b) at the hinge {b_hinge} vs (a) {a_bob}"
    );
    assert!(
        b_hinge < b_bob,
        "(b) at the hinge {b_hinge} vs at the bob {b_bob}"
    );
}

/// `model.lump` means nothing to the multibody model: refused there, naming the field.
#[test]
fn a_lump_without_the_integrated_formulation_is_refused() {
    let doc = format!(
        r#"{{"scenario": {}, "variants": [{{"label": "m"}}, {{"label": "l", "model": {{"lump": "hinge"}}}}]}}"#,
        scenario("")
    );
    let err = compare_json(&doc, None).unwrap_err().to_string();
    assert!(
        err.contains("/variants/1/model/lump: applies to the integrated formulation only"),
        "{err}"
    );
}

/// A compare's `window` takes every difference over the samples inside it, and the signed
/// components say which way a variant differs: both checked here against the variants' own
/// results, sample by sample.
#[test]
fn a_window_and_signed_components_are_taken_from_the_samples_inside_it() {
    let doc = format!(
        r#"{{"scenario": {}, "window": [0.5, 1.5], "variants": [
            {{"label": "msd"}}, {{"label": "pendulum (b)", "analogy": "pendulum-hinge-aligned"}}]}}"#,
        scenario("")
    );
    let answer = compare_json(&doc, None).unwrap();
    let (base, b) = (label(&answer, "msd"), label(&answer, "pendulum (b)"));
    let (rb, rv) = (base.result.as_ref().unwrap(), b.result.as_ref().unwrap());
    let inside: Vec<usize> = (0..rb.t.len())
        .filter(|&k| rb.t[k] >= 0.5 - 1e-9 && rb.t[k] <= 1.5 + 1e-9)
        .collect();
    assert_eq!(inside.len(), 51);
    // Magnitudes: the largest rate difference inside the window.
    let dq = |k: usize| rv.rates[k][1] - rb.rates[k][1];
    let norm = |k: usize| {
        (0..3)
            .map(|i| (rv.rates[k][i] - rb.rates[k][i]).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let max = inside.iter().map(|&k| norm(k)).fold(0.0, f64::max);
    assert!(
        (b.differences.rates.max - max).abs() <= 1e-15 * max,
        "{max}"
    );
    let whole = (0..rb.t.len()).map(norm).fold(0.0, f64::max);
    assert!(
        whole > 2.0 * max,
        "the window must matter here: {whole} vs {max}"
    );
    // Signed: the pitch-rate difference of largest magnitude, its time, its mean.
    let c = b.differences.components.rates[1];
    let k = *inside
        .iter()
        .max_by(|&&i, &&j| dq(i).abs().total_cmp(&dq(j).abs()))
        .unwrap();
    assert_eq!((c.max, c.at), (dq(k), rb.t[k]));
    let mean = inside.iter().map(|&k| dq(k)).sum::<f64>() / inside.len() as f64;
    assert!((c.mean - mean).abs() <= 1e-12 * mean.abs().max(1e-12));
    // The lateral force component z of mode 0, signed, from the results' forces.
    let fz = b.differences.components.slosh[0].force[2];
    let dfz = |k: usize| rv.slosh[0].force[k][2] - rb.slosh[0].force[k][2];
    let kz = *inside
        .iter()
        .max_by(|&&i, &&j| dfz(i).abs().total_cmp(&dfz(j).abs()))
        .unwrap();
    assert_eq!(fz.max, dfz(kz));
    // A window with no sample in it, or outside the run, is refused at /window.
    for bad in ["[0.501, 0.509]", "[2, 1]", "[0, 31]"] {
        let doc = format!(
            r#"{{"scenario": {}, "window": {bad}, "variants": [{{"label": "m"}}]}}"#,
            scenario("")
        );
        let err = compare_json(&doc, None).unwrap_err().to_string();
        assert!(err.starts_with("/window: "), "{bad}: {err}");
    }
}

/// Each mode's force comes with where it acts: an MSD's at its mass (the moment about O is
/// `point × force` exactly), a pendulum's at its hinge (with no hinge damping, `point × force`
/// again: the rod carries the whole load).
#[test]
fn each_modes_force_acts_at_its_point() {
    for (analogy, damping) in [("msd", "0.002"), ("pendulum-mass-aligned", "0")] {
        let doc = scenario(&format!(r#", "model": {{"analogy": "{analogy}"}}"#)).replace(
            r#""damping_ratio": 0.002"#,
            &format!(r#""damping_ratio": {damping}"#),
        );
        let r = eom_core::solve::simulate::simulate_json(&doc, None).unwrap();
        let s = &r.slosh[0];
        assert_eq!(s.point.len(), r.t.len());
        let peak = s
            .moment
            .iter()
            .flatten()
            .fold(0.0_f64, |m, v| m.max(v.abs()));
        for ((p, f), m) in s.point.iter().zip(&s.force).zip(&s.moment) {
            let pxf = [
                p[1] * f[2] - p[2] * f[1],
                p[2] * f[0] - p[0] * f[2],
                p[0] * f[1] - p[1] * f[0],
            ];
            for i in 0..3 {
                assert!(
                    (pxf[i] - m[i]).abs() <= 1e-9 * peak,
                    "{analogy}: {pxf:?} vs {m:?}"
                );
            }
        }
        if analogy == "msd" {
            // The mass moves: its point follows the displacement.
            assert!((s.point[10][2] - s.displacement[10][1]).abs() < 1e-15);
        } else {
            assert!(
                s.point.iter().all(|p| *p == s.point[0]),
                "a hinge is fixed in B"
            );
        }
        assert_eq!(s.label, "slosh 0");
    }
}

/// Under a throttle-down the proper acceleration drops by a third. A pendulum's frequency
/// follows it through its length, `ω² = k3/L`; an MSD given by its frequency parameter follows
/// it too, `k = m λ k3(t)`, and an analogy-neutral mode mapped to an MSD is one. So the MSD and
/// case (a) describe one mode alike through the throttle change (second order, as at constant
/// thrust), while an MSD of fixed stiffness drifts away from both — by bookkeeping, not
/// physics — and its run's notes say so.
#[test]
fn an_msd_frequency_follows_the_acceleration_like_a_pendulums() {
    let throttled = scenario("").replace(
        r#""magnitude": 17875"#,
        r#""magnitude": {"t": [0, 3, 4, 30], "value": [17875, 17875, 11000, 11000]}"#,
    );
    let neutral: serde_json::Value = serde_json::from_str(&throttled).unwrap();
    // The same mode written as an MSD of fixed stiffness k = m ω² (its value at t = 0).
    let mut fixed = neutral.clone();
    fixed["slosh"][0] = serde_json::json!({"type": "msd", "mass": 1000, "position": [1.2, 0, 0],
        "stiffness": 1000.0 * 1.8 * 1.8, "damping": 2.0 * 0.002 * 1000.0 * 1.8,
        "initial": {"displacement": [0, 0.01]}});
    let compare = |scenario: &serde_json::Value, variants: &str| {
        let doc = format!(
            r#"{{"scenario": {scenario}, "variants": {variants}, "output": {{"results": false}}}}"#
        );
        compare_json(&doc, None).unwrap()
    };
    let answer = compare(
        &neutral,
        r#"[{"label": "msd"}, {"label": "pendulum (a)", "analogy": "pendulum-mass-aligned"}]"#,
    );
    let following = label(&answer, "pendulum (a)").differences.clone();
    // The fixed-stiffness MSD against the same pendulum (a).
    let mut pendulum = neutral.clone();
    pendulum["model"] = serde_json::json!({"analogy": "pendulum-mass-aligned"});
    let run = |s: &serde_json::Value| {
        let system = eom_core::document::scenario::Scenario::from_json(&s.to_string())
            .unwrap()
            .validate()
            .unwrap();
        (
            eom_core::solve::simulate::simulate(&system, None).unwrap(),
            system.notes(),
        )
    };
    let ((fixed_run, notes), (pendulum_run, _)) = (run(&fixed), run(&pendulum));
    let c0 = [0.0; 3];
    let drift = eom_core::analysis::compare::differences(&fixed_run, &pendulum_run, &c0, None);
    println!(
        "against pendulum (a) through the throttle-down, rates max_relative: following MSD {:.2e}, fixed-stiffness MSD {:.2e}",
        following.rates.max_relative, drift.rates.max_relative
    );
    assert!(following.rates.max_relative < 1e-2, "{:?}", following.rates);
    assert!(following.slosh[0].moment.max_relative < 1e-2);
    assert!(
        drift.rates.max_relative > 5.0 * following.rates.max_relative,
        "{:?}",
        drift.rates
    );
    assert!(
        notes
            .iter()
            .any(|n| n.contains("MSD mode(s) 0 keep the frequency of their fixed stiffness")),
        "{notes:?}"
    );
    // Written with its frequency parameter, the same MSD follows, and no note is made.
    let mut lambda = fixed.clone();
    lambda["slosh"][0]
        .as_object_mut()
        .unwrap()
        .remove("stiffness");
    lambda["slosh"][0]["frequency_parameter"] = serde_json::json!(1.8 * 1.8 / 1.7875);
    let (lambda_run, notes) = run(&lambda);
    assert!(notes.is_empty(), "{notes:?}");
    let d = eom_core::analysis::compare::differences(&lambda_run, &pendulum_run, &c0, None);
    assert!(d.rates.max_relative < 1e-2, "{:?}", d.rates);
    // Both, or neither: refused at the field.
    for (entry, pointer) in [
        (
            r#"{"stiffness": 3240, "frequency_parameter": 1.8}"#,
            "/slosh/0/frequency_parameter",
        ),
        (r#"{}"#, "/slosh/0/stiffness"),
    ] {
        let mut bad = fixed.clone();
        let slot = bad["slosh"][0].as_object_mut().unwrap();
        slot.remove("stiffness");
        for (k, v) in
            serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(entry).unwrap()
        {
            slot.insert(k, v);
        }
        let err = eom_core::document::scenario::Scenario::from_json(&bad.to_string())
            .unwrap()
            .validate()
            .unwrap_err();
        assert!(
            err.errors.iter().any(|e| e.pointer == pointer),
            "{pointer}: {err}"
        );
    }
}
