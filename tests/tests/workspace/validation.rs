//! Bad documents: every class of problem is reported with the JSON pointer of its field and the
//! reason; all problems at once; never a panic, never a run on a wrong document.

use eom_core::document::problems::FieldError;
use eom_core::document::scenario::Scenario;
use proptest::prelude::*;
use serde_json::{Value, json};
use tests::load_reference;
use tests::mutate;

fn base() -> Value {
    serde_json::from_str(&load_reference("pub-pitch-slew-two-tanks").0).unwrap()
}

/// The field errors of a document (parse or validation); panics if it is accepted.
fn errors(doc: &Value) -> Vec<FieldError> {
    match Scenario::from_json(&doc.to_string()) {
        Err(e) => e.errors,
        Ok(s) => match s.validate() {
            Err(e) => e.errors,
            Ok(_) => panic!("accepted an invalid document: {doc}"),
        },
    }
}

fn set(doc: &mut Value, pointer: &str, value: Value) {
    *doc.pointer_mut(pointer)
        .unwrap_or_else(|| panic!("no {pointer}")) = value;
}

fn remove(doc: &mut Value, pointer: &str) {
    let (parent, key) = pointer.rsplit_once('/').unwrap();
    doc.pointer_mut(parent)
        .unwrap()
        .as_object_mut()
        .unwrap()
        .remove(key);
}

/// Asserts that the document's errors name `pointer` with a message containing `reason`.
fn rejects(doc: &Value, pointer: &str, reason: &str) {
    let errs = errors(doc);
    assert!(
        errs.iter()
            .any(|e| e.pointer == pointer && e.message.contains(reason)),
        "expected `{pointer}`: …{reason}…, got {errs:?}"
    );
}

/// An edit that breaks a valid document.
type Mutation = Box<dyn Fn(&mut Value)>;

#[test]
fn every_class_of_bad_field_is_named() {
    // (what, how to break the document, the pointer that must be named, part of the reason)
    let cases: Vec<(&str, Mutation, &str, &str)> = vec![
        (
            "a profile of more knots than any run needs (each run in flight clones its scenario)",
            Box::new(|d| {
                let t: Vec<f64> = (0..100_001).map(f64::from).collect();
                let value = vec![[0.0, 0.0, 0.0]; 100_001];
                set(d, "/torque", json!({"t": t, "value": value}));
            }),
            "/torque/t",
            "more than 100000",
        ),
        (
            "missing field",
            Box::new(|d| remove(d, "/duration")),
            "/duration",
            "required",
        ),
        (
            "missing nested field",
            Box::new(|d| remove(d, "/vehicle/inertia")),
            "/vehicle/inertia",
            "required",
        ),
        (
            "wrong type",
            Box::new(|d| set(d, "/vehicle/mass", json!("heavy"))),
            "/vehicle/mass",
            "invalid type",
        ),
        (
            "out-of-range number",
            Box::new(|d| set(d, "/slosh/0/stiffness", json!(12345.678))),
            "",
            "",
        ),
        (
            "wrong shape",
            Box::new(|d| set(d, "/gravity", json!([0, -1.625]))),
            "/gravity",
            "invalid length",
        ),
        (
            "negative mass",
            Box::new(|d| set(d, "/slosh/0/mass", json!(-600))),
            "/slosh/0/mass",
            "> 0",
        ),
        (
            "zero vehicle mass",
            Box::new(|d| set(d, "/vehicle/mass", json!(0))),
            "/vehicle/mass",
            "> 0",
        ),
        (
            "zero rod length",
            Box::new(|d| set(d, "/slosh/1/length", json!(0.0))),
            "/slosh/1/length",
            "> 0",
        ),
        (
            "negative damping",
            Box::new(|d| set(d, "/slosh/1/damping", json!(-1))),
            "/slosh/1/damping",
            "≥ 0",
        ),
        (
            "displacement beyond the rod",
            Box::new(|d| set(d, "/slosh/1/initial/displacement", json!([0.5, 0.3]))),
            "/slosh/1/initial/displacement",
            "longer than the rod",
        ),
        (
            "rod direction and a disagreeing displacement",
            Box::new(|d| {
                set(
                    d,
                    "/slosh/1/initial",
                    json!({"displacement": [0.1, 0.0], "direction": [1, 0, 0]}),
                )
            }),
            "/slosh/1/initial/displacement",
            "disagrees with `direction`",
        ),
        (
            "zero rod direction",
            Box::new(|d| set(d, "/slosh/1/initial", json!({"direction": [0, 0, 0]}))),
            "/slosh/1/initial/direction",
            "non-zero",
        ),
        (
            "horizontal rod with a lateral rate along it",
            Box::new(|d| {
                set(
                    d,
                    "/slosh/1/initial",
                    json!({"direction": [0, 1, 0], "velocity": [0.2, 0.0]}),
                )
            }),
            "/slosh/1/initial/velocity",
            "along the swing",
        ),
        (
            "a rod direction on an msd",
            Box::new(|d| set(d, "/slosh/0/initial", json!({"direction": [0, 1, 0]}))),
            "/slosh/0/initial/direction",
            "only a pendulum",
        ),
        (
            "zero interval",
            Box::new(|d| set(d, "/output_interval", json!(0))),
            "/output_interval",
            "> 0",
        ),
        (
            "interval beyond duration",
            Box::new(|d| set(d, "/output_interval", json!(31))),
            "/output_interval",
            "exceed the duration",
        ),
        (
            "too long",
            Box::new(|d| set(d, "/duration", json!(1e5))),
            "/duration",
            "at most",
        ),
        (
            "too many samples",
            Box::new(|d| {
                set(d, "/duration", json!(3000));
                set(d, "/output_interval", json!(1e-4));
            }),
            "/output_interval",
            "samples",
        ),
        (
            "asymmetric inertia",
            Box::new(|d| set(d, "/vehicle/inertia/0/1", json!(500))),
            "/vehicle/inertia",
            "symmetric",
        ),
        (
            "indefinite inertia",
            Box::new(|d| set(d, "/vehicle/inertia/2/2", json!(-15000))),
            "/vehicle/inertia",
            "positive-definite",
        ),
        (
            "unrealisable inertia",
            Box::new(|d| set(d, "/vehicle/inertia/0/0", json!(40000))),
            "/vehicle/inertia",
            "triangle inequality",
        ),
        (
            "non-increasing knots",
            Box::new(|d| set(d, "/thrust/magnitude/t/2", json!(5))),
            "/thrust/magnitude/t/2",
            "strictly increasing",
        ),
        (
            "knots and values differ",
            Box::new(|d| {
                d.pointer_mut("/torque/value")
                    .unwrap()
                    .as_array_mut()
                    .unwrap()
                    .pop();
            }),
            "/torque/value",
            "values for",
        ),
        (
            "negative thrust",
            Box::new(|d| set(d, "/thrust/magnitude/value/1", json!(-5))),
            "/thrust/magnitude/value/1",
            "≥ 0",
        ),
        (
            "bad profile",
            Box::new(|d| set(d, "/thrust/magnitude", json!("full"))),
            "/thrust/magnitude",
            "expected a number",
        ),
        (
            "a profile's table without its values",
            Box::new(|d| set(d, "/thrust/magnitude", json!({"t": [0, 1]}))),
            "/thrust/magnitude/value",
            "is required",
        ),
        (
            "zero thrust direction",
            Box::new(|d| set(d, "/thrust/direction", json!([0, 0, 0]))),
            "/thrust/direction",
            "non-zero",
        ),
        (
            "zero quaternion",
            Box::new(|d| set(d, "/initial/attitude", json!([0, 0, 0, 0]))),
            "/initial/attitude",
            "non-zero",
        ),
        (
            "unknown top-level field",
            Box::new(|d| {
                d.as_object_mut()
                    .unwrap()
                    .insert("torqeu".into(), json!([0, 0, 0]));
            }),
            "/torqeu",
            "unknown field",
        ),
        (
            "unknown mode field",
            Box::new(|d| {
                let m = d.pointer_mut("/slosh/0").unwrap().as_object_mut().unwrap();
                let k = m.remove("stiffness").unwrap();
                m.insert("stiffnes".into(), k);
            }),
            "/slosh/0/stiffnes",
            "unknown field",
        ),
        (
            "unknown mode type",
            Box::new(|d| set(d, "/slosh/0/type", json!("spring"))),
            "/slosh/0/type",
            "unknown variant",
        ),
        (
            "unknown term",
            Box::new(|d| {
                d.as_object_mut()
                    .unwrap()
                    .insert("model".into(), json!({"terms": {"coriolys": false}}));
            }),
            "/model/terms/coriolys",
            "the terms are",
        ),
        (
            "unknown variant",
            Box::new(|d| {
                d.as_object_mut()
                    .unwrap()
                    .insert("model".into(), json!({"variant": "rocket"}));
            }),
            "/model/variant",
            "launch-vehicle",
        ),
        (
            "relative switched off",
            Box::new(|d| {
                d.as_object_mut()
                    .unwrap()
                    .insert("model".into(), json!({"terms": {"relative": false}}));
            }),
            "/model/terms/relative",
            "singular",
        ),
        (
            "bad integrator",
            Box::new(|d| {
                d.as_object_mut()
                    .unwrap()
                    .insert("integrator".into(), json!({"method": "euler"}));
            }),
            "/integrator/method",
            "unknown variant",
        ),
        (
            "bad tolerance",
            Box::new(|d| {
                d.as_object_mut()
                    .unwrap()
                    .insert("integrator".into(), json!({"rtol": 0.5}));
            }),
            "/integrator/rtol",
            "between",
        ),
        (
            "analogy-neutral mode with zero frequency",
            Box::new(|d| {
                d.pointer_mut("/slosh")
                    .unwrap()
                    .as_array_mut()
                    .unwrap()
                    .push(
                        json!({"type": "mode", "mass": 100, "frequency": 0, "position": [1, 0, 0]}),
                    );
            }),
            "/slosh/2/frequency",
            "> 0",
        ),
        (
            "bad analogy mapping",
            Box::new(|d| {
                d.as_object_mut()
                    .unwrap()
                    .insert("model".into(), json!({"analogy": "pendulum"}));
            }),
            "/model/analogy",
            "unknown variant",
        ),
        (
            "non-positive nominal axial acceleration",
            Box::new(|d| {
                d.as_object_mut().unwrap().insert(
                    "model".into(),
                    json!({"analogy": "pendulum-hinge-aligned", "axial_acceleration": -1.0}),
                );
            }),
            "/model/axial_acceleration",
            "> 0",
        ),
        ("trailing garbage", Box::new(|_| {}), "", ""),
    ];
    for (what, mutate, pointer, reason) in cases {
        let mut doc = base();
        mutate(&mut doc);
        match what {
            // JSON has no infinity or NaN: the nearest thing is a literal that overflows f64.
            "out-of-range number" => {
                let text = doc.to_string().replacen("12345.678", "1e999", 1);
                let err = Scenario::from_json(&text).unwrap_err();
                assert_eq!(err.errors[0].pointer, "/slosh/0/stiffness", "{what}: {err}");
                assert!(
                    err.errors[0].message.contains("out of range"),
                    "{what}: {err}"
                );
            }
            "trailing garbage" => {
                let err = Scenario::from_json(&format!("{doc} x")).unwrap_err();
                assert!(err.errors[0].message.contains("trailing"), "{what}: {err}");
            }
            _ => rejects(&doc, pointer, reason),
        }
    }
}

#[test]
fn every_problem_is_reported_at_once() {
    let mut doc = base();
    set(&mut doc, "/slosh/0/mass", json!(-1));
    set(&mut doc, "/slosh/1/length", json!(-0.5));
    set(&mut doc, "/output_interval", json!(0));
    set(&mut doc, "/initial/attitude", json!([0, 0, 0, 0]));
    let pointers: Vec<String> = errors(&doc).into_iter().map(|e| e.pointer).collect();
    for p in [
        "/slosh/0/mass",
        "/slosh/1/length",
        "/output_interval",
        "/initial/attitude",
    ] {
        assert!(
            pointers.iter().any(|q| q == p),
            "{p} missing from {pointers:?}"
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(150))]

    #[test]
    fn random_mutations_never_panic_and_never_yield_a_non_finite_result(
        path in proptest::collection::vec(0usize..16, 1..5),
        action in 0u8..6,
        number in prop_oneof![Just(0.0), Just(1e-300), Just(-1.0), Just(1e12), Just(1e308), Just(-1.7e308), -1e4..1e4f64],
    ) {
        let mut doc = base();
        set(&mut doc, "/duration", json!(1.0));
        set(&mut doc, "/output_interval", json!(0.1));
        // A mutation can make the problem stiff (k = 1e12): the step budget ends such runs.
        doc.as_object_mut().unwrap().insert("integrator".into(), json!({"max_steps": 20000}));
        mutate(&mut doc, &path, action, number);
        match eom_core::solve::simulate::simulate_json(&doc.to_string(), None) {
            Ok(result) => {
                for s in &result.slosh {
                    prop_assert!(s.displacement.iter().flatten().all(|v| v.is_finite()));
                }
                prop_assert!(result.rates.iter().flatten().all(|v| v.is_finite()));
                // Every number of the answer, not just these.
                prop_assert_eq!(result.first_non_finite(), None);
            }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}

/// A wrong type inside a slosh entry is named at its own field, not at the entry.
#[test]
fn a_type_error_inside_a_slosh_entry_names_its_field() {
    let mut doc = base();
    set(&mut doc, "/slosh/0/mass", json!("1000"));
    let errs = errors(&doc);
    assert_eq!(errs[0].pointer, "/slosh/0/mass", "{errs:?}");
    assert!(errs[0].message.contains("expected f64"), "{errs:?}");
    let mut doc = base();
    set(
        &mut doc,
        "/slosh/1/initial/displacement",
        json!([0.0, 0.02, 0.0]),
    );
    let errs = errors(&doc);
    assert_eq!(errs[0].pointer, "/slosh/1/initial/displacement", "{errs:?}");
    assert!(
        errs[0].message.contains("more than its fixed length"),
        "{errs:?}"
    );
    assert_eq!(errs.len(), 1, "{errs:?}");
}

/// Unknown fields, wrong types and wrong values, all in one answer: reading goes on past each
/// problem, and the values a placeholder stood in for are not reported a second time.
#[test]
fn problems_of_every_kind_come_in_one_answer() {
    let mut doc = base();
    doc.as_object_mut()
        .unwrap()
        .insert("torqeu".into(), json!([0, 0, 0]));
    set(&mut doc, "/slosh/0/mass", json!("1000"));
    set(&mut doc, "/vehicle/cg", json!([0, 0]));
    set(&mut doc, "/slosh/1/length", json!(-0.5));
    set(&mut doc, "/duration", json!(-3));
    doc["slosh"][0]["colour"] = json!("red");
    let errs = errors(&doc);
    let pointers: Vec<&str> = errs.iter().map(|e| e.pointer.as_str()).collect();
    for p in [
        "/torqeu",
        "/slosh/0/mass",
        "/vehicle/cg",
        "/slosh/1/length",
        "/duration",
        "/slosh/0/colour",
    ] {
        assert!(pointers.contains(&p), "{p} missing from {errs:?}");
    }
    // The placeholder given to /slosh/0/mass and /vehicle/cg raised nothing of its own.
    assert_eq!(
        pointers
            .iter()
            .filter(|p| p.starts_with("/slosh/0/mass"))
            .count(),
        1,
        "{errs:?}"
    );
    assert_eq!(errs.len(), 6, "{errs:?}");
}

/// An analogy-neutral mode's damping is derived from its ratio: a bad ratio is reported there,
/// not also as a damping the user never wrote.
#[test]
fn a_bad_damping_ratio_is_reported_once_at_the_field_written() {
    let doc = json!({
        "gravity": [0, 0, -1.625],
        "vehicle": {"mass": 9000, "cg": [0, 0, 0], "inertia": [[12000, 0, 0], [0, 15000, 0], [0, 0, 15000]]},
        "thrust": {"magnitude": 15000},
        "slosh": [{"type": "mode", "mass": 1000, "frequency": 2.1, "damping_ratio": -0.1, "position": [1, 0, 0]}],
        "initial": {"position": [0, 0, 1500], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0], "rates": [0, 0, 0]},
        "duration": 1, "output_interval": 0.1
    });
    let errs = errors(&doc);
    assert_eq!(errs.len(), 1, "{errs:?}");
    assert_eq!(errs[0].pointer, "/slosh/0/damping_ratio");
}

/// An empty document names every required section in one answer (not one per try), and
/// nothing inside the sections it never gave.
#[test]
fn every_missing_section_comes_in_one_answer() {
    let err = Scenario::from_json("{}").unwrap_err();
    let pointers: Vec<&str> = err.errors.iter().map(|e| e.pointer.as_str()).collect();
    for p in ["/gravity", "/vehicle", "/initial", "/duration"] {
        assert!(pointers.contains(&p), "{p} missing from {pointers:?}");
    }
    assert!(
        err.errors.iter().all(|e| e.message == "is required"),
        "{err}"
    );
    assert!(
        pointers.iter().all(|p| p.matches('/').count() == 1),
        "a problem inside a section never given: {pointers:?}"
    );
}

/// A text that is not JSON is reported as such, before any field is read: its unknown field
/// is not a problem of its own.
#[test]
fn a_syntax_error_comes_before_any_field() {
    let err = Scenario::from_json(r#"{"vehicle": {"oops" , "mass": 9000}}"#).unwrap_err();
    assert_eq!(err.errors.len(), 1, "{err}");
    assert!(err.errors[0].message.starts_with("not JSON: "), "{err}");
    assert!(err.errors[0].message.contains("column"), "{err}");
}

/// An array longer than its fixed length names the field and both lengths.
#[test]
fn an_array_too_long_names_its_field_and_length() {
    let mut doc = base();
    set(&mut doc, "/gravity", json!([0, 0, -1.625, 0]));
    let errs = errors(&doc);
    assert_eq!(errs.len(), 1, "{errs:?}");
    assert_eq!(errs[0].pointer, "/gravity");
    assert_eq!(
        errs[0].message,
        "has 4 elements, more than its fixed length 3"
    );
}

/// A text that is not JSON says where it stopped being JSON.
#[test]
fn a_text_that_is_not_json_gives_its_line_and_column() {
    let err = Scenario::from_json("{\n  \"gravity\": [0, 0, -1.625],\n  oops\n}").unwrap_err();
    assert_eq!(err.errors.len(), 1);
    let message = &err.errors[0].message;
    assert!(message.contains("line 3 column 3"), "{message}");
}

/// What was once quietly accepted: a far-from-unit attitude quaternion, an RK4 step longer than
/// the samples it must land on, a danger zone read after the run's end — each refused at its
/// field; and a mode far above any slosh frequency, which is valid but noted in the result.
#[test]
fn what_was_quietly_accepted_is_refused_or_noted() {
    let mut doc = base();
    set(&mut doc, "/initial/attitude", json!([3.8, 0, 0, 0]));
    rejects(&doc, "/initial/attitude", "unit quaternion");
    // Within the tolerance it is normalised, as before.
    let mut doc = base();
    set(
        &mut doc,
        "/initial/attitude",
        json!([0.7075, 0, -0.7068, 0]),
    );
    assert!(
        Scenario::from_json(&doc.to_string())
            .unwrap()
            .validate()
            .is_ok()
    );

    let mut doc = base();
    doc["integrator"] = json!({"method": "rk4", "step": 0.05});
    rejects(&doc, "/integrator/step", "output interval");

    let zone = json!({"scenario": base(), "time": 31.0});
    let err = eom_core::analysis::danger::danger_zone_json(&zone.to_string(), None).unwrap_err();
    assert!(
        err.to_string()
            .contains("/time: is after the scenario's end"),
        "{err}"
    );

    // A 500 Hz MSD is valid, and the result says what it is.
    let mut doc = base();
    set(
        &mut doc,
        "/slosh/0/stiffness",
        json!(600.0 * (500.0 * std::f64::consts::TAU).powi(2)),
    );
    set(&mut doc, "/duration", json!(0.1));
    let system = Scenario::from_json(&doc.to_string())
        .unwrap()
        .validate()
        .unwrap();
    let result = eom_core::solve::simulate::simulate(&system, None).unwrap();
    assert!(
        result
            .notes
            .iter()
            .any(|n| n.starts_with("mode 0") && n.contains("500.0 Hz")),
        "{:?}",
        result.notes
    );
    let plain = Scenario::from_json(&base().to_string())
        .unwrap()
        .validate()
        .unwrap();
    assert!(
        !plain.notes().iter().any(|n| n.contains(" Hz")),
        "{:?}",
        plain.notes()
    );
}

/// Magnitudes no lander has are range errors at their field (`bounds`), not a run whose
/// numbers overflow: `density: 1e308` gave 100 × `"stiffness": null`, `initial.position:
/// [1.7e308, 0, 0]` null angular momenta, a vehicle of 1e-300 kg "the mass matrix is singular".
#[test]
fn magnitudes_no_lander_has_are_range_errors_at_their_field() {
    let cases: [(&str, Value); 10] = [
        ("/vehicle/mass", json!(1e300)),
        ("/vehicle/mass", json!(1e-300)),
        ("/vehicle/cg", json!([1e30, 0.0, 0.0])),
        (
            "/vehicle/inertia",
            json!([[1e300, 0, 0], [0, 1e300, 0], [0, 0, 1e300]]),
        ),
        ("/initial/position", json!([1.7e308, 0.0, 0.0])),
        ("/initial/velocity", json!([0.0, 1e200, 0.0])),
        ("/initial/rates", json!([0.0, 0.0, 1e10])),
        ("/slosh/0/stiffness", json!(1e308)),
        ("/slosh/1/length", json!(1e300)),
        ("/slosh/0/initial/displacement", json!([1e100, 0.0])),
    ];
    for (pointer, value) in cases {
        let mut doc = base();
        set(&mut doc, pointer, value);
        rejects(&doc, pointer, "out of range");
    }
    let mut tanks: Value = serde_json::from_str(
        &std::fs::read_to_string(
            tests::reference_dir().join("../../eom-core/scenarios/lander-tanks.json"),
        )
        .unwrap(),
    )
    .unwrap();
    set(&mut tanks, "/tanks/0/density", json!(1e308));
    rejects(&tanks, "/tanks/0/density", "out of range");
    // The tank document's own density too.
    let tank = r#"{"shape": {"kind": "sphere", "radius": 0.5}, "density": 1e308, "acceleration": 1.6, "fills": {"height": [0.5]}}"#;
    let e = eom_core::document::tank::TankDocument::from_json(tank)
        .and_then(|d| {
            d.run(None)
                .map_err(|e| match e {
                    eom_core::analysis::tank::TankError::Invalid(e) => e,
                    other => panic!("{other}"),
                })
                .map(|_| ())
        })
        .expect_err("refused");
    assert!(
        e.errors
            .iter()
            .any(|f| f.pointer == "/density" && f.message.contains("out of range")),
        "{e}"
    );
}

/// A result whose state stayed finite but one of whose recorded numbers did not is refused,
/// naming the signal and the time: found at its first sample, whichever signal it is in.
#[test]
fn a_non_finite_number_in_a_result_is_found_with_its_signal_and_time() {
    let mut result = eom_core::solve::simulate::simulate_json(&base().to_string(), None).unwrap();
    assert_eq!(result.first_non_finite(), None);
    let (i, j) = (7, 3);
    result.slosh[1].moment[j][2] = f64::NAN;
    result.angular_momentum[i][0] = f64::INFINITY;
    assert_eq!(
        result.first_non_finite(),
        Some(("slosh 1 moment".to_string(), result.t[j]))
    );
    result.slosh[1].moment[j][2] = 0.0;
    assert_eq!(
        result.first_non_finite(),
        Some(("angular_momentum".to_string(), result.t[i]))
    );
}
