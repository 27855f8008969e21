//! The `slosh` binary end to end: documents in, JSON/CSV out, one-line errors and exit codes.

use crate::common;

use std::io::Write;
use std::process::{Command, Output, Stdio};
use tests::{compare, load_reference, worst};

pub(crate) fn slosh(args: &[&str], stdin: Option<&str>) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_slosh"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("slosh runs");
    if let Some(input) = stdin {
        child
            .stdin
            .take()
            .unwrap()
            .write_all(input.as_bytes())
            .unwrap();
    } else {
        drop(child.stdin.take());
    }
    child.wait_with_output().unwrap()
}

fn reference_path(name: &str) -> String {
    format!(
        "{}/../tests/reference/scenarios/{name}.json",
        env!("CARGO_MANIFEST_DIR")
    )
}

#[test]
fn simulate_a_file_reproduces_the_reference() {
    let out = slosh(
        &["simulate", &reference_path("pub-roll-yaw-single-msd")],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let ours = serde_json::from_slice(&out.stdout).expect("JSON result on stdout");
    let reference = serde_json::from_str(&load_reference("pub-roll-yaw-single-msd").1).unwrap();
    let (signal, ratio) = worst(&compare(&ours, &reference));
    assert!(ratio < 1e-6, "{signal}: {ratio:e}");
}

#[test]
fn simulate_reads_stdin_and_writes_csv_to_a_file() {
    let (scenario, _) = load_reference("pub-four-msd-tanks");
    let path = std::env::temp_dir().join(format!("slosh-cli-{}.csv", std::process::id()));
    let out = slosh(
        &[
            "simulate",
            "-",
            "--format",
            "csv",
            "-o",
            path.to_str().unwrap(),
        ],
        Some(&scenario),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.stdout.is_empty(), "-o sends the output to the file");
    let csv = std::fs::read_to_string(&path).unwrap();
    std::fs::remove_file(&path).ok();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "t_s");
    assert_eq!(
        header.len(),
        14 + 4 * 13 + 8,
        "vehicle columns, 13 per mode, energy, momenta and damping power"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 1501, "30 s at 0.02 s");
    assert!((rows[1500][0] - 30.0).abs() < 1e-9);
}

#[test]
fn output_file_is_replaced_exactly_by_the_new_document() {
    // `-o` overwrites in place and cuts to length; a longer file left from an earlier run must
    // not leave its tail behind, and a shorter one must not cut the new document.
    let path = std::env::temp_dir().join(format!("slosh-cli-{}.json", std::process::id()));
    let scenario = reference_path("pub-roll-yaw-single-msd");
    let expected = slosh(&["simulate", &scenario], None);
    assert!(expected.status.success());
    for previous in [vec![b'x'; 4 * expected.stdout.len()], b"{}".to_vec()] {
        std::fs::write(&path, &previous).unwrap();
        let out = slosh(&["simulate", &scenario, "-o", path.to_str().unwrap()], None);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let written = std::fs::read(&path).unwrap();
        assert_eq!(written.len(), expected.stdout.len());
        assert!(
            written == expected.stdout,
            "the file holds exactly the document"
        );
    }
    std::fs::remove_file(&path).ok();
}

#[test]
fn simulate_without_a_file_summarises_the_bundled_lander() {
    let out = slosh(&["simulate"], None);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("lander-braking-pitchover-tanks"), "{text}");
    // Each tank with its propellant used: 20 %, 20 % and 60 % of the flow.
    for tank in [
        "fuel-left (sphere, msd)",
        "fuel-right (sphere, msd)",
        "oxidiser (capsule, pendulum)",
    ] {
        assert!(text.contains(&format!("tank {tank}")), "{text}");
    }
    let used: Vec<f64> = text
        .lines()
        .filter_map(|l| l.split(" kg used").next()?.rsplit('(').next()?.parse().ok())
        .collect();
    assert_eq!(used.len(), 3, "{text}");
    assert!((used[2] / used[0] - 3.0).abs() < 1e-3, "{used:?}");
    assert!(
        text.contains("peak rate") && text.contains("energy"),
        "{text}"
    );
}

#[test]
fn invalid_documents_exit_2_with_one_line_naming_the_field() {
    let (scenario, _) = load_reference("pub-offaxis-thrust-pendulum");
    let mut doc: serde_json::Value = serde_json::from_str(&scenario).unwrap();
    doc["slosh"][0]["length"] = serde_json::json!(-1.0);
    let out = slosh(&["simulate", "-"], Some(&doc.to_string()));
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("/slosh/0/length") && err.contains("> 0"),
        "{err}"
    );
    assert!(out.stdout.is_empty());

    let out = slosh(
        &["simulate", "-"],
        Some("{\"gravity\": [0, 0, -1.625], \"torqeu\": 1}"),
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/torqeu"));
}

#[test]
fn other_failures_exit_1() {
    let out = slosh(&["simulate", "/nonexistent/scenario.json"], None);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("/nonexistent/scenario.json"), "{err}");

    // A run that exhausts its step budget fails as a simulation, not as a document.
    let (scenario, _) = load_reference("pub-coast-conservation");
    let mut doc: serde_json::Value = serde_json::from_str(&scenario).unwrap();
    doc["integrator"] = serde_json::json!({"max_steps": 5});
    let out = slosh(&["simulate", "-"], Some(&doc.to_string()));
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("step budget"));
}

#[test]
fn terms_lists_the_catalogue_and_the_variants() {
    let out = slosh(&["terms"], None);
    assert!(out.status.success());
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let names: Vec<&str> = doc["terms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["name"].as_str().unwrap())
        .collect();
    for t in tests::CATALOGUE {
        assert!(names.contains(&t), "{t} missing from {names:?}");
    }
    let variants: Vec<&str> = doc["variants"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["name"].as_str().unwrap())
        .collect();
    assert!(variants.contains(&"full") && variants.contains(&"launch-vehicle"));
    assert_eq!(doc["terms"][2]["equation"], "2 ω × ρ̇");
}

#[test]
fn bad_command_lines_exit_2() {
    let out = slosh(&["simulate", "--format", "xml"], None);
    assert_eq!(out.status.code(), Some(2));
}

const WORKED_ZONE: &str = r#"{
  "vehicle": {"mass": 15000, "inertia": 40000, "gimbal_distance": 2.0, "axial_acceleration": 1.625},
  "modes": [{"mass": 1503, "frequency": 1.722827, "station": 0.5, "damping_ratio": 0.0}],
  "control": {"kp": 0.8205, "kd": 1.1487}
}"#;

#[test]
fn danger_zone_prints_the_answer_and_draws_the_picture() {
    let dir = std::env::temp_dir().join(format!("slosh-cli-dz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = dir.join("zone.svg");
    let out = slosh(
        &["danger-zone", "-", "--plot", svg.to_str().unwrap()],
        Some(WORKED_ZONE),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let answer: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let bounds = &answer["modes"][0]["k3_extended"];
    assert!(
        (bounds[0].as_f64().unwrap() + 0.492625).abs() < 1e-6,
        "{bounds}"
    );
    let interval = &answer["sweep"]["unstable_interval"];
    assert!(
        (interval[1].as_f64().unwrap() - 4.0 / 3.0).abs() < 1e-6,
        "{interval}"
    );
    let picture = std::fs::read_to_string(&svg).unwrap();
    assert!(picture.starts_with("<svg") && picture.trim_end().ends_with("</svg>"));
    assert!(picture.contains("centre of percussion") && picture.contains("mode 0: inside"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn danger_zone_without_a_file_analyses_the_bundled_lander() {
    let out = slosh(&["danger-zone"], None);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let answer: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // The lander `slosh simulate` runs: with its tanks (two fuel spheres, a capsule of two modes).
    let expected = eom_core::analysis::danger::danger_zone_json(
        &format!(
            r#"{{"scenario": {}, "time": 0, "plane": "pitch"}}"#,
            eom_core::bundled::LANDER_TANKS
        ),
        None,
    )
    .unwrap();
    assert_eq!(answer["modes"].as_array().unwrap().len(), 4);
    assert_eq!(answer, serde_json::to_value(&expected).unwrap());
    assert_eq!(answer["plane"], "pitch");
}

#[test]
fn danger_zone_bad_input_exits_2_naming_the_field() {
    let bad = WORKED_ZONE.replace(r#""gimbal_distance": 2.0"#, r#""gimbal_distance": 0.0"#);
    let out = slosh(&["danger-zone", "-"], Some(&bad));
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("/vehicle/gimbal_distance"), "{err}");
}

#[test]
fn compare_prints_the_answer_and_the_ablation_table() {
    let doc = format!(
        r#"{{"scenario": {}, "variants": [{{"label": "full"}}, {{"label": "lv", "model": {{"variant": "launch-vehicle"}}}}],
            "output": {{"results": false}}}}"#,
        std::fs::read_to_string(reference_path("pub-pitch-slew-two-tanks")).unwrap()
    );
    let out = slosh(&["compare", "-"], Some(&doc));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let answer: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(answer["baseline"], "full");
    assert_eq!(answer["ranking"][0], "lv");
    let d = &answer["variants"][1]["differences"];
    assert!(d["rates"]["max_relative"].as_f64().unwrap() > 1e-6);
    // No file: the ablation of the bundled scenario, as a table.
    let out = slosh(&["compare", "--format", "table"], None);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8(out.stdout).unwrap();
    assert!(table.starts_with("| rank | variant |"));
    assert_eq!(table.lines().count(), 2 + 11, "{table}");
    for term in ["coriolis", "centrifugal", "euler", "offset_moment"] {
        assert!(table.contains(&format!("| no {term} |")), "{table}");
    }
    for term in ["coriolis", "centrifugal", "euler"] {
        assert!(
            table.contains(&format!("| no {term} anywhere |")),
            "{table}"
        );
    }
}

#[test]
fn compare_bad_input_exits_2_naming_the_field() {
    let doc = r#"{"scenario": {"gravity": [0,0,-1.625]}, "variants": [{"label": "a"}]}"#;
    let out = slosh(&["compare", "-"], Some(doc));
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/scenario/vehicle"), "{err}");
}

/// Every `slosh serve` flag is range-checked before the server starts: exit 2 and one line that
/// names the flag (a deadline of 1e300 s once panicked in `Duration::from_secs_f64`).
#[test]
fn serve_flags_out_of_range_exit_2_naming_the_flag() {
    for (flag, value) in [
        ("--deadline", "1e300"),
        ("--deadline", "0"),
        ("--max-duration", "-1"),
        ("--workers", "0"),
        ("--max-samples", "1"),
        ("--max-result-bytes", "10"),
        ("--max-sweep-points", "1"),
        ("--body-limit", "0"),
    ] {
        let arg = format!("{flag}={value}");
        let out = slosh(&["serve", "--addr", "127.0.0.1:0", &arg], None);
        assert_eq!(out.status.code(), Some(2), "{flag} {value}");
        let stderr = String::from_utf8(out.stderr).unwrap();
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(stderr.contains(flag), "{flag}: {stderr}");
    }
}

/// `slosh example KIND` is a complete document the tools run as it is; `--comments` is the same
/// document with a description above each field; `slosh schema KIND` is a JSON Schema whose
/// fields and references are those the example uses.
#[test]
fn example_and_schema_describe_every_document() {
    for kind in ["scenario", "compare", "danger-zone", "tank", "stability"] {
        let out = slosh(&["example", kind], None);
        assert!(out.status.success(), "{kind}");
        let example: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        // The tools take it as it is.
        let command = if kind == "scenario" { "simulate" } else { kind };
        let run = slosh(&[command, "-"], Some(&example.to_string()));
        assert!(
            run.status.success(),
            "{kind}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        // With comments: the same document once the `//` lines are taken out, and every
        // top-level field described.
        let out = slosh(&["example", kind, "--comments"], None);
        let text = String::from_utf8(out.stdout).unwrap();
        let stripped: String = text
            .lines()
            .filter(|l| !l.trim_start().starts_with("//"))
            .collect::<Vec<_>>()
            .join("\n");
        assert_eq!(
            serde_json::from_str::<serde_json::Value>(&stripped).unwrap(),
            example
        );
        let comments = text
            .lines()
            .filter(|l| l.trim_start().starts_with("// "))
            .count();
        assert!(
            comments >= example.as_object().unwrap().len(),
            "{kind}: {comments} comments"
        );
        // The schema: every field of the example is a property, every required one is there,
        // and every reference resolves.
        let out = slosh(&["schema", kind], None);
        let schema: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(
            schema["$schema"],
            "https://json-schema.org/draft/2020-12/schema"
        );
        let properties = schema["properties"].as_object().unwrap();
        for key in example.as_object().unwrap().keys() {
            assert!(
                properties.contains_key(key),
                "{kind}: {key} not in the schema"
            );
        }
        for required in schema["required"].as_array().into_iter().flatten() {
            assert!(
                example.get(required.as_str().unwrap()).is_some(),
                "{kind}: {required}"
            );
        }
        let text = schema.to_string();
        for name in text
            .split("\"#/$defs/")
            .skip(1)
            .map(|r| &r[..r.find('"').unwrap()])
        {
            assert!(
                schema["$defs"].get(name).is_some(),
                "{kind}: dangling $ref {name}"
            );
        }
        assert!(
            !text.contains("#/components/"),
            "{kind}: an OpenAPI reference left"
        );
    }
}

/// The CSV carries every per-sample field of the JSON result, each column named with its unit:
/// for the closed-loop reference (two modes, control) the values of each column are the JSON's.
#[test]
fn csv_has_every_column_of_the_json_with_units() {
    let (scenario, _) = tests::load_reference("closed-loop/pub-closed-loop-gimbal");
    let json = slosh(&["simulate", "-"], Some(&scenario));
    let csv = slosh(&["simulate", "-", "--format", "csv"], Some(&scenario));
    assert!(json.status.success() && csv.status.success());
    let result: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    let text = String::from_utf8(csv.stdout).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), result["t"].as_array().unwrap().len());
    // 1 + 3 + 3 + 4 + 3, per mode 2 + 2 + 3 + 3 + 3 (displacement, velocity, force, moment,
    // point), energy, two momenta, damping power, gimbal, attitude error.
    assert_eq!(
        header.len(),
        14 + 2 * 13 + 1 + 3 + 3 + 1 + 2 + 3,
        "{header:?}"
    );
    let column = |name: &str| {
        let i = header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("no {name}"));
        rows.iter().map(move |r| r[i])
    };
    let json_series = |path: &str| -> Vec<f64> {
        // "/field/component" per sample, e.g. "/slosh/1/force/*/2".
        let (head, tail) = path.split_once("/*").unwrap();
        result
            .pointer(head)
            .unwrap()
            .as_array()
            .unwrap()
            .iter()
            .map(|s| {
                s.pointer(tail)
                    .map_or_else(|| s.as_f64().unwrap(), |v| v.as_f64().unwrap())
            })
            .collect()
    };
    for (name, path) in [
        ("t_s", "/t/*"),
        ("r_rad_per_s", "/rates/*/2"),
        ("slosh1_z_m", "/slosh/1/displacement/*/1"),
        ("slosh1_force_y_n", "/slosh/1/force/*/1"),
        ("slosh0_moment_z_n_m", "/slosh/0/moment/*/2"),
        ("energy_j", "/energy/*"),
        ("angular_momentum_x_n_m_s", "/angular_momentum/*/0"),
        ("damping_power_w", "/damping_power/*"),
        ("gimbal_yaw_rad", "/gimbal/*/1"),
        ("attitude_error_y_rad", "/attitude_error/*/1"),
    ] {
        let from_csv: Vec<f64> = column(name).collect();
        let from_json = json_series(path);
        assert_eq!(from_csv.len(), from_json.len(), "{name}");
        // The same numbers, written shortest-round-trip both ways; serde_json's own float
        // parsing (without `float_roundtrip`) may land one ulp away.
        let same = |a: f64, b: f64| (a - b).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs());
        if let Some(k) = (0..from_csv.len()).find(|&k| !same(from_csv[k], from_json[k])) {
            panic!(
                "{name} at sample {k}: CSV {} JSON {}",
                from_csv[k], from_json[k]
            );
        }
    }
}

/// Pictures of results: `--plot` on simulate and compare, and `slosh plot` of a saved result
/// or compare answer — aligned panels with units, the variants of a compare overlaid with a
/// legend; a compare answer without results is refused in one line.
#[test]
fn plots_draw_time_histories_of_results_and_compares() {
    let dir = std::env::temp_dir();
    let path = |name: &str| dir.join(format!("slosh-{}-{name}", std::process::id()));
    let scenario = reference_path("pub-three-tanks-mixed");
    let (svg, json) = (path("run.svg"), path("run.json"));
    let out = slosh(
        &[
            "simulate",
            &scenario,
            "-o",
            json.to_str().unwrap(),
            "--plot",
            svg.to_str().unwrap(),
        ],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    for title in [
        "rates (rad/s)",
        "attitude: rotation from the initial attitude (deg)",
        "slosh 2: displacement (m)",
        "slosh 0: force on the vehicle (N)",
        "slosh 1: moment on the vehicle about O (N·m)",
    ] {
        assert!(text.contains(title), "no panel {title}");
    }
    // 2 + 3 × 3 panels; one line per component.
    let lines = text.matches("<polyline").count();
    assert!(lines >= 3 + 1 + 3 * (2 + 3 + 3), "{lines} lines");
    // `slosh plot` of the saved result draws the same picture.
    let again = path("again.svg");
    let out = slosh(
        &[
            "plot",
            json.to_str().unwrap(),
            "-o",
            again.to_str().unwrap(),
        ],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(std::fs::read_to_string(&again).unwrap(), text);
    // A compare: the variants overlaid, labelled; the answer still without results as asked.
    let doc = format!(
        r#"{{"scenario": {}, "variants": [{{"label": "full"}}, {{"label": "launch-vehicle", "model": {{"variant": "launch-vehicle"}}}}], "output": {{"results": false}}}}"#,
        std::fs::read_to_string(&scenario).unwrap()
    );
    let cmp = path("cmp.svg");
    let out = slosh(
        &["compare", "-", "--plot", cmp.to_str().unwrap()],
        Some(&doc),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let answer: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(answer["variants"][1]["result"].is_null());
    let text = std::fs::read_to_string(&cmp).unwrap();
    assert!(text.contains("launch-vehicle") && text.contains("rates (magnitude) (rad/s)"));
    // That answer has no results to draw.
    let saved = path("answer.json");
    std::fs::write(&saved, &out.stdout).unwrap();
    let out = slosh(
        &["plot", saved.to_str().unwrap(), "-o", cmp.to_str().unwrap()],
        None,
    );
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(
        stderr.contains("no results") && stderr.lines().count() == 1,
        "{stderr}"
    );
    for p in [svg, json, again, cmp, saved] {
        std::fs::remove_file(p).ok();
    }
}

/// The scenario schema states what a schema can state of the parser's checks, so that a client
/// generated from it does not send what is refused: fixed-length vectors, positive masses,
/// lengths and times, non-negative stiffness and damping.
#[test]
fn the_scenario_schema_states_lengths_and_signs() {
    let out = slosh(&["schema", "scenario"], None);
    let schema: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let defs = &schema["$defs"];
    let entry = |kind: &str| {
        defs["SloshMode"]["oneOf"]
            .as_array()
            .unwrap()
            .iter()
            .find(|v| v["properties"]["type"]["enum"][0] == kind)
            .unwrap_or_else(|| panic!("no {kind} entry"))["properties"]
            .clone()
    };
    let (msd, pendulum, mode) = (entry("msd"), entry("pendulum"), entry("mode"));
    let vectors = [
        (&schema["properties"]["gravity"], 3),
        (&defs["Vehicle"]["properties"]["cg"], 3),
        (&defs["Vehicle"]["properties"]["inertia"], 3),
        (&defs["Thrust"]["properties"]["point"], 3),
        (&defs["Initial"]["properties"]["attitude"], 4),
        (&defs["Initial"]["properties"]["rates"], 3),
        (&defs["ModeInitial"]["properties"]["displacement"], 2),
        (&msd["position"], 3),
        (&pendulum["hinge"], 3),
    ];
    for (field, n) in vectors {
        assert_eq!(field["minItems"], n, "{field}");
        assert_eq!(field["maxItems"], n, "{field}");
    }
    for field in [
        &defs["Vehicle"]["properties"]["mass"],
        &msd["mass"],
        &pendulum["length"],
        &mode["frequency"],
        &schema["properties"]["duration"],
        &schema["properties"]["output_interval"],
    ] {
        assert_eq!(field["exclusiveMinimum"], 0, "{field}");
    }
    assert_eq!(msd["stiffness"]["minimum"], 0, "{}", msd["stiffness"]);
    // A damping is a constant or a law (docs/model.md); the law's ratio and slope are ≥ 0.
    for field in [
        &msd["damping"],
        &pendulum["damping"],
        &mode["damping_ratio"],
    ] {
        assert_eq!(field["$ref"], "#/$defs/ModeDamping", "{field}");
    }
    let law = &defs["DampingLaw"]["properties"];
    for field in [&law["ratio"], &law["slope"]] {
        assert_eq!(field["minimum"], 0, "{field}");
    }
}

/// The danger-zone and control schemas state the signs the parsers check: a document the
/// schema calls valid at a bound is accepted, one past it refused at the same field.
#[test]
fn the_danger_zone_and_control_schemas_state_their_signs() {
    let out = slosh(&["schema", "danger-zone"], None);
    let schema: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let defs = &schema["$defs"];
    for (def, field) in [
        ("PlanarVehicle", "mass"),
        ("PlanarVehicle", "inertia"),
        ("PlanarVehicle", "gimbal_distance"),
        ("PlanarVehicle", "axial_acceleration"),
        ("PlanarMode", "mass"),
        ("PlanarMode", "frequency"),
        ("ControlSpec", "kp"),
        ("ControlSpec", "bandwidth"),
        ("GimbalLaw", "limit"),
        ("GimbalLaw", "time_constant"),
    ] {
        assert_eq!(
            defs[def]["properties"][field]["exclusiveMinimum"], 0,
            "{def}.{field}"
        );
    }
    for (def, field) in [("PlanarMode", "damping_ratio"), ("GimbalLaw", "kd")] {
        assert_eq!(
            defs[def]["properties"][field]["minimum"], 0,
            "{def}.{field}"
        );
    }
    // At the bound: ζ₀ = 0 is valid to both; a zero mass is invalid to both.
    let doc = |mode: serde_json::Value| {
        serde_json::json!({
            "vehicle": {"mass": 15000, "inertia": 40000, "gimbal_distance": 2.0, "axial_acceleration": 1.625},
            "modes": [mode], "control": {"bandwidth": 1.0, "damping": 0.7}
        })
        .to_string()
    };
    let ok = slosh(
        &["danger-zone", "-"],
        Some(&doc(
            serde_json::json!({"mass": 1503, "frequency": 1.72, "station": 0.5, "damping_ratio": 0}),
        )),
    );
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let bad = slosh(
        &["danger-zone", "-"],
        Some(&doc(
            serde_json::json!({"mass": 0, "frequency": 1.72, "station": 0.5}),
        )),
    );
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("/modes/0/mass"));
}

/// A campaign run in shards and merged is the campaign run on one machine, to the bit; a shard
/// out of range and parts of different campaigns are refused in one line.
#[test]
fn sharded_campaigns_merge_to_the_single_machine_answer() {
    let (scenario, _) = tests::load_reference("pub-pendulum-over-horizontal-coast");
    let scenario: serde_json::Value = serde_json::from_str(&scenario).unwrap();
    let campaign = |seed: u64| {
        serde_json::json!({
            "scenario": scenario, "runs": 7, "seed": seed,
            "dispersions": [{"pointer": "/slosh/0/damping", "uniform": {"low": 0.2, "high": 0.6}},
                            {"pointer": "/initial/rates/1", "normal": {"mean": 0.02, "sd": 0.01}}]
        })
        .to_string()
    };
    let whole = slosh(&["monte-carlo", "-"], Some(&campaign(5)));
    assert!(
        whole.status.success(),
        "{}",
        String::from_utf8_lossy(&whole.stderr)
    );
    // stderr is no terminal here: no progress bar, nothing on it.
    assert!(
        whole.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&whole.stderr)
    );
    let dir = std::env::temp_dir();
    let mut parts = Vec::new();
    for k in [2, 0, 1] {
        let path = dir.join(format!("slosh-{}-part-{k}.json", std::process::id()));
        let spec = format!("{k}/3");
        let out = slosh(
            &[
                "monte-carlo",
                "-",
                "--shard",
                &spec,
                "-o",
                path.to_str().unwrap(),
            ],
            Some(&campaign(5)),
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        parts.push(path.to_str().unwrap().to_string());
    }
    let mut args = vec!["monte-carlo", "merge"];
    args.extend(parts.iter().map(String::as_str));
    let merged = slosh(&args, None);
    assert!(
        merged.status.success(),
        "{}",
        String::from_utf8_lossy(&merged.stderr)
    );
    assert_eq!(
        String::from_utf8(merged.stdout).unwrap(),
        String::from_utf8(whole.stdout).unwrap()
    );
    // A shard past the end.
    let out = slosh(&["monte-carlo", "-", "--shard", "3/3"], Some(&campaign(5)));
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--shard"));
    // A part of another campaign.
    let other = dir.join(format!("slosh-{}-other.json", std::process::id()));
    let out = slosh(
        &[
            "monte-carlo",
            "-",
            "--shard",
            "1/3",
            "-o",
            other.to_str().unwrap(),
        ],
        Some(&campaign(6)),
    );
    assert!(out.status.success());
    let out = slosh(
        &[
            "monte-carlo",
            "merge",
            &parts[1],
            &parts[2],
            other.to_str().unwrap(),
        ],
        None,
    );
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(
        stderr.contains("another campaign") && stderr.lines().count() == 1,
        "{stderr}"
    );
    for p in parts.iter().map(std::path::PathBuf::from).chain([other]) {
        std::fs::remove_file(p).ok();
    }
}

#[test]
fn tank_tabulates_the_bundled_sphere_and_draws_the_chart() {
    let dir = std::env::temp_dir().join(format!("slosh-cli-tank-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = dir.join("tank.svg");
    let out = slosh(&["tank", "--plot", svg.to_str().unwrap()], None);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let answer: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let fills = answer["fills"].as_array().unwrap();
    assert_eq!(fills.len(), 19);
    // docs/tanks.md's example: the half-full sphere of radius 1.2 at 1.625 m/s².
    let half = &fills[9];
    let mode = &half["modes"][0];
    let near =
        |v: &serde_json::Value, want: f64, tol: f64| (v.as_f64().unwrap() - want).abs() < tol;
    assert!(near(&half["volume_fraction"], 0.5, 1e-12), "{half}");
    assert!(near(&mode["frequency"], 1.4535, 1e-4), "{mode}");
    assert!(near(&mode["mass"], 2391.7, 0.1), "{mode}");
    assert!(near(&mode["hinge_height"], 1.2, 1e-9), "{mode}");
    assert!(near(&mode["pendulum_length"], 0.7692, 1e-4), "{mode}");
    let picture = std::fs::read_to_string(&svg).unwrap();
    assert!(picture.starts_with("<svg") && picture.trim_end().ends_with("</svg>"));
    assert!(picture.contains("mass fraction") && picture.contains("hinge 1"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn tank_bad_input_exits_2_naming_the_field() {
    let bad = r#"{"shape": {"kind": "capsule", "radius": 0.6, "cylinder_height": -1}, "density": 1140, "acceleration": 1.625, "fills": {"height": [0.3]}}"#;
    let out = slosh(&["tank", "-"], Some(bad));
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("/shape/cylinder_height"), "{err}");
}

/// `--plot` draws a campaign: a band per envelope signal and arm, a histogram per peak metric;
/// `slosh plot` draws a saved answer the same; `--plot` on a shard is refused in one line.
#[test]
fn a_campaign_plot_draws_its_bands_and_histograms() {
    let dir = std::env::temp_dir().join(format!("slosh-cli-campaign-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (svg, answer, again) = (dir.join("c.svg"), dir.join("a.json"), dir.join("again.svg"));
    let doc = serde_json::json!({
        "scenario": {
            "gravity": [0, 0, -1.625],
            "vehicle": {"mass": 9000, "cg": [0, 0, 0], "inertia": [[12000, 0, 0], [0, 15000, 0], [0, 0, 15000]]},
            "thrust": {"point": [-2, 0, 0], "magnitude": 20000},
            "slosh": [{"type": "mode", "mass": 400, "position": [0.8, 0, 0], "frequency": 2.2, "damping_ratio": 0.01,
                       "initial": {"displacement": [0, 0.02]}}],
            "initial": {"position": [0, 0, 1500], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0], "rates": [0, 0, 0]},
            "duration": 3, "output_interval": 0.05
        },
        "runs": 12, "seed": 1,
        "dispersions": [{"pointer": "/slosh/0/frequency", "normal": {"mean": 2.2, "sd": 0.2}}],
        "analogies": ["msd", "pendulum-hinge-aligned"],
        "output": {"envelopes": ["displacement/0", "rate"]}
    })
    .to_string();
    let out = slosh(
        &[
            "monte-carlo",
            "-",
            "-o",
            answer.to_str().unwrap(),
            "--plot",
            svg.to_str().unwrap(),
        ],
        Some(&doc),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    for caption in [
        "msd: displacement of slosh 0 (12 runs, 5 drawn)",
        "pendulum-hinge-aligned: rate (12 runs, 5 drawn)",
        "msd: peak_displacement of slosh 0: runs per bin",
        "pendulum-hinge-aligned: peak_rate: runs per bin",
        "the band p0.135 to p99.865",
        // Units on the axes: the signals', the metrics'.
        "\nrad/s\n",
        "\npeak_displacement (m)\n",
        "\nruns\n",
    ] {
        assert!(text.contains(caption), "no `{caption}` in the picture");
    }
    // No element with an opacity of its own: a rasteriser composites each such element on a
    // surface of its own, which made the bundled campaign's figure take 20 s (97 s on another
    // machine) to draw at 1800 px.
    assert!(!text.contains("opacity=\"0"), "a translucent element");
    let out = slosh(
        &[
            "plot",
            answer.to_str().unwrap(),
            "-o",
            again.to_str().unwrap(),
        ],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        std::fs::read_to_string(&again)
            .unwrap()
            .contains("runs per bin")
    );
    let out = slosh(
        &[
            "monte-carlo",
            "-",
            "--shard",
            "0/2",
            "--plot",
            svg.to_str().unwrap(),
        ],
        Some(&doc),
    );
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(
        stderr.contains("merge") && stderr.lines().count() == 1,
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The bundled campaign's figure (200 runs, every run overlaid, in two analogies) rasterises at
/// 1800 px: librsvg takes 2.0 s here. Its translucent grid and bars took 20 s (97 s on another
/// machine): the bound, 15 s, is a guard against that regression, not a measurement.
#[test]
fn the_bundled_campaign_figure_rasterises_at_1800_px() {
    let rsvg = std::path::Path::new("/usr/bin/rsvg-convert");
    let Some(rsvg) = common::required(rsvg.exists(), rsvg, "rsvg-convert (librsvg2-bin)") else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("slosh-cli-rsvg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (svg, png) = (dir.join("c.svg"), dir.join("c.png"));
    let out = slosh(
        &[
            "monte-carlo",
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../eom-core/scenarios/campaign-closed-loop.json"
            ),
            "--plot",
            svg.to_str().unwrap(),
            "-o",
            dir.join("a.json").to_str().unwrap(),
        ],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("every run drawn") && text.contains("of oxidiser mode 1"));
    let start = std::time::Instant::now();
    let status = Command::new(rsvg)
        .args([
            "-w",
            "1800",
            svg.to_str().unwrap(),
            "-o",
            png.to_str().unwrap(),
        ])
        .status()
        .unwrap();
    let took = start.elapsed().as_secs_f64();
    assert!(status.success());
    assert!(took < 15.0, "rasterising took {took:.1} s");
    std::fs::remove_dir_all(&dir).ok();
}

/// `--components` draws each signed component of a compare on its own panel (the lateral slosh
/// force apart from the axial weight of the mass); without it, the magnitudes.
#[test]
fn a_compare_plot_draws_signed_components_on_request() {
    let dir = std::env::temp_dir().join(format!("slosh-cli-components-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let doc = format!(
        r#"{{"scenario": {}, "variants": [{{"label": "full"}}, {{"label": "lv", "model": {{"variant": "launch-vehicle"}}}}],
            "output": {{"results": false}}}}"#,
        std::fs::read_to_string(reference_path("pub-pitch-slew-two-tanks")).unwrap()
    );
    for (flag, wanted, unwanted) in [
        (true, "slosh 0: force on the vehicle, z (N)", "(magnitude)"),
        (
            false,
            "slosh 0: force on the vehicle (magnitude) (N)",
            ", z (N)",
        ),
    ] {
        let svg = dir.join(format!("c-{flag}.svg"));
        let mut args = vec!["compare", "-", "--plot", svg.to_str().unwrap()];
        if flag {
            args.push("--components");
        }
        let out = slosh(&args, Some(&doc));
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains(wanted), "--components {flag}: no `{wanted}`");
        assert!(
            !text.contains(unwanted),
            "--components {flag}: `{unwanted}`"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// `slosh stability` with no file analyses the bundled closed-loop lander at 12 s (its slosh
/// modes all peaked and classed); a document whose scenario has no gimbal is exit 2 and one
/// line naming the field.
#[test]
fn stability_runs_the_bundled_lander_and_names_a_missing_gimbal() {
    let out = slosh(&["stability"], None);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let answer: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(answer["time"], 12.0);
    assert_eq!(answer["slosh_peaks"].as_array().unwrap().len(), 4);
    let mut scenario: serde_json::Value =
        serde_json::from_str(eom_core::bundled::LANDER_TANKS).unwrap();
    scenario.as_object_mut().unwrap().remove("control");
    let doc = serde_json::json!({"scenario": scenario});
    let out = slosh(&["stability", "-"], Some(&doc.to_string()));
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("/scenario/control/gimbal"), "{stderr}");
}

/// `slosh stability --plot` draws Bode, Nichols and, with `times`, the margins over the burn:
/// every margin of the answer and every slosh peak is named on the figure.
#[test]
fn stability_draws_bode_nichols_and_the_margins_over_the_burn() {
    let dir = std::env::temp_dir().join(format!("slosh-cli-stability-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = dir.join("stability.svg");
    let scenario: serde_json::Value =
        serde_json::from_str(eom_core::bundled::LANDER_CLOSED_LOOP).unwrap();
    let doc = serde_json::json!({"scenario": scenario, "time": 12, "loop": "pitch", "times": {"points": 6}});
    let out = slosh(
        &["stability", "-", "--plot", svg.to_str().unwrap()],
        Some(&doc.to_string()),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let answer: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let picture = std::fs::read_to_string(&svg).unwrap();
    assert!(picture.starts_with("<svg") && picture.trim_end().ends_with("</svg>"));
    for mark in ["Bode of L", "Nichols", "over the burn", "delay margin"] {
        assert!(picture.contains(mark), "the figure lacks `{mark}`");
    }
    let margins = &answer["margins"];
    assert!(!margins["gain"].as_array().unwrap().is_empty());
    for g in margins["gain"].as_array().unwrap() {
        let text = format!("gain margin {:+.2} dB", g["margin_db"].as_f64().unwrap());
        assert!(picture.contains(&text), "the figure lacks `{text}`");
    }
    for m in margins["phase"].as_array().unwrap() {
        let text = format!("phase margin {:+.2}°", m["margin_deg"].as_f64().unwrap());
        assert!(picture.contains(&text), "the figure lacks `{text}`");
    }
    for p in answer["slosh_peaks"].as_array().unwrap() {
        let label = p["label"].as_str().unwrap();
        assert!(picture.contains(label), "the figure lacks `{label}`");
    }
    // One point a time slice on the margins' lines, one a frequency on the curves.
    assert!(picture.matches("<polyline").count() >= 8);
    std::fs::remove_dir_all(&dir).ok();
}
