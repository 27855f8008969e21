//! The documentation's examples, executed: what the README and the pages under `docs/` show is
//! what the tools answer.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The documentation's pages: the README, then every page under `docs/`, in name order.
fn pages() -> Vec<PathBuf> {
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    let mut pages: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    pages.sort();
    pages.insert(0, root.join("README.md"));
    pages
}

/// The whole documentation as one text (the README and `docs/`): a summary, table or example is
/// looked for wherever it is.
fn readme() -> String {
    pages()
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn the_ablation_table_is_what_slosh_compare_prints() {
    let text = readme();
    let start = text.find("<!-- ablation-table").expect("table marker");
    let start = start + text[start..].find('\n').unwrap() + 1;
    let end = text.find("<!-- /ablation-table -->").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_slosh"))
        .args(["compare", "--format", "table"])
        .output()
        .unwrap();
    assert!(out.status.success());
    assert_eq!(&text[start..end], String::from_utf8(out.stdout).unwrap());
}

#[test]
fn the_danger_zone_example_gives_the_numbers_the_readme_quotes() {
    let text = readme();
    let doc_start = text
        .find(r#"{"vehicle": {"mass": 15000"#)
        .expect("example document");
    let doc_end = doc_start + text[doc_start..].find("\n```").unwrap();
    let answer =
        eom_core::analysis::danger::danger_zone_json(&text[doc_start..doc_end], None).unwrap();
    let m = &answer.modes[0];
    let quoted = |s: &str| assert!(text.contains(s), "README no longer quotes {s}");
    quoted("`centre_of_percussion` 1.33333 m");
    assert!((answer.centre_of_percussion - 1.33333).abs() < 5e-6);
    quoted("`k3_extended` [−0.492625, 1.333333] m");
    assert!(
        (m.k3_extended[0] + 0.492625).abs() < 5e-7 && (m.k3_extended[1] - 1.333333).abs() < 5e-7
    );
    quoted("`required_damping_ratio` 0.011568");
    assert!((m.required_damping_ratio.unwrap() - 0.011568).abs() < 5e-7);
    quoted("`unstable_interval` [−0.4926245, 1.3333333]");
    let [a, b] = answer.sweep.unstable_interval.unwrap();
    assert!(
        (a + 0.4926245).abs() < 5e-8 && (b - 1.3333333).abs() < 5e-8,
        "[{a}, {b}]"
    );
    assert!(m.inside);
}

#[test]
fn the_bundled_summary_is_what_slosh_simulate_prints() {
    let text = readme();
    let out = Command::new(env!("CARGO_BIN_EXE_slosh"))
        .arg("simulate")
        .output()
        .unwrap();
    assert!(out.status.success());
    let printed = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains(&printed),
        "README's summary differs from:\n{printed}"
    );
}

#[test]
fn the_closed_loop_summary_is_what_slosh_simulate_prints() {
    summary_is_quoted("lander-closed-loop.json");
}

/// The worked lander's limit cycle (README, "A limit cycle"): the run as printed, and the
/// danger zone of the same scenario predicting the cycle the README quotes (the run's own
/// amplitude is held to it in `tests/tests/workspace/damping.rs`).
#[test]
fn the_limit_cycle_summary_is_what_slosh_simulate_prints() {
    summary_is_quoted("worked-limit-cycle.json");
    let scenario: serde_json::Value = serde_json::from_str(include_str!(
        "../../../eom-core/scenarios/worked-limit-cycle.json"
    ))
    .unwrap();
    let doc = serde_json::json!({"scenario": scenario, "time": 0});
    let zone = eom_core::analysis::danger::danger_zone_json(&doc.to_string(), None).unwrap();
    let mode = &zone.modes[0];
    assert!(mode.inside);
    let cycle = mode.limit_cycle.unwrap().amplitude_instantaneous_law;
    assert!((cycle - 0.2655).abs() < 1e-4, "{cycle}");
    assert!(readme().contains("= 0.2655 m`"));
}

/// The documentation quotes `slosh simulate eom-core/scenarios/FILE --format summary` as it
/// prints.
fn summary_is_quoted(file: &str) {
    let text = readme();
    let path = format!(
        "{}/../eom-core/scenarios/{file}",
        env!("CARGO_MANIFEST_DIR")
    );
    let out = Command::new(env!("CARGO_BIN_EXE_slosh"))
        .args(["simulate", &path, "--format", "summary"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let printed = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains(&printed),
        "the documentation's summary of {file} differs from:\n{printed}"
    );
}

/// `expected` is contained in `actual`: every key of an object (recursively), every element of
/// an array; `"…"` matches anything.
fn contained(
    expected: &serde_json::Value,
    actual: &serde_json::Value,
    at: &str,
) -> Result<(), String> {
    use serde_json::Value;
    match (expected, actual) {
        (Value::String(s), _) if s == "…" => Ok(()),
        (Value::Object(e), Value::Object(a)) => {
            for (k, v) in e {
                let Some(got) = a.get(k) else {
                    return Err(format!("{at}/{k}: missing"));
                };
                contained(v, got, &format!("{at}/{k}"))?;
            }
            Ok(())
        }
        (Value::Array(e), Value::Array(a)) => {
            if e.len() != a.len() {
                return Err(format!(
                    "{at}: {} elements, README shows {}",
                    a.len(),
                    e.len()
                ));
            }
            for (i, (x, y)) in e.iter().zip(a).enumerate() {
                contained(x, y, &format!("{at}/{i}"))?;
            }
            Ok(())
        }
        (e, a) if e == a => Ok(()),
        (e, a) => Err(format!("{at}: README shows {e}, the service answers {a}")),
    }
}

#[tokio::test]
async fn the_http_examples_are_what_the_service_answers() {
    use http_body_util::BodyExt;
    use tower::ServiceExt;
    let text = readme();
    let mut count = 0;
    for chunk in text.split("<!-- example: http -->").skip(1) {
        let sh = &chunk[chunk.find("```sh\n").unwrap() + 6..];
        let sh = &sh[..sh.find("```").unwrap()];
        let json = &chunk[chunk.find("```json\n").unwrap() + 8..];
        let json = &json[..json.find("```").unwrap()];
        let expected: serde_json::Value =
            serde_json::from_str(json).expect("README answer is JSON");
        let url = sh
            .split_whitespace()
            .find(|w| w.starts_with("localhost:8080"))
            .unwrap();
        let path = &url["localhost:8080".len()..];
        let body = sh.find("-d '").map(|i| {
            let rest = &sh[i + 4..];
            rest[..rest.find('\'').unwrap()].to_owned()
        });
        let method = if sh.contains("-X POST") {
            "POST"
        } else {
            "GET"
        };
        let mut request = axum::http::Request::builder().method(method).uri(path);
        if body.is_some() {
            request = request.header("content-type", "application/json");
        }
        let config = server::service::Config {
            workers: 2,
            queue: 8,
            limits: server::service::Limits::default(),
        };
        let response = server::service::app(server::service::AppState::new(config))
            .oneshot(
                request
                    .body(axum::body::Body::from(body.unwrap_or_default()))
                    .unwrap(),
            )
            .await
            .unwrap();
        let status = response.status().as_u16();
        let bytes = response.into_body().collect().await.unwrap().to_bytes();
        let actual: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
        let expected_status = expected
            .get("status")
            .and_then(|s| s.as_u64())
            .filter(|_| expected.get("type").is_some())
            .unwrap_or(200);
        assert_eq!(
            u64::from(status),
            expected_status,
            "{method} {path}: {actual}"
        );
        if let Err(e) = contained(&expected, &actual, "") {
            panic!("{method} {path}: {e}");
        }
        count += 1;
    }
    assert_eq!(count, 5, "README examples");
}

/// The tank table the README shows, from its example document.
fn tank_table(json: &str) -> String {
    let answer = eom_core::analysis::tank::tank_json(json, None).unwrap();
    let mut t = String::from(
        "| fill | depth (m) | ω₁ (rad/s) | m₁ (kg) | z₁ (m) | L₁ (m) | hinge (m) | m₀ (kg) | z₀ (m) | I₀ (kg m²) | frozen (kg m²) |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for f in &answer.fills {
        let m = &f.modes[0];
        t.push_str(&format!(
            "| {:.1} | {:.4} | {:.4} | {:.1} | {:.4} | {:.4} | {:.4} | {:.1} | {:.4} | {:.2} | {:.1} |\n",
            f.volume_fraction,
            f.height,
            m.frequency,
            m.mass,
            m.spring_height.expect("a first mode has mass"),
            m.pendulum_length,
            m.hinge_height.expect("a first mode has mass"),
            f.fixed.mass,
            f.fixed.height,
            f.fixed.inertia,
            f.frozen_inertia
        ));
    }
    t
}

#[test]
fn the_tank_table_is_what_slosh_tank_answers() {
    let text = readme();
    let example = text
        .find("<!-- tank-example -->")
        .expect("tank example marker");
    let doc_start = example + text[example..].find("```json\n").unwrap() + 8;
    let doc_end = doc_start + text[doc_start..].find("\n```").unwrap();
    let table = tank_table(&text[doc_start..doc_end]);
    let start = text.find("<!-- tank-table").expect("table marker");
    let start = start + text[start..].find('\n').unwrap() + 1;
    let end = text.find("<!-- /tank-table -->").unwrap();
    assert_eq!(&text[start..end], table, "README's tank table:\n{table}");
}

/// The campaign table the README shows: per peak metric, mean and p99.865 for each analogy.
fn campaign_table(answer: &eom_core::analysis::campaign::CampaignAnswer) -> String {
    let mut t = String::from(
        "| metric | MSD mean | MSD p99.865 | pendulum (hinge-aligned) mean | pendulum p99.865 |\n|---|---|---|---|---|\n",
    );
    let names: Vec<&str> = answer
        .statistics
        .keys()
        .filter_map(|k| k.strip_prefix("msd/"))
        .collect();
    for name in names {
        let m = answer.statistics[&format!("msd/{name}")];
        let p = answer.statistics[&format!("pendulum-hinge-aligned/{name}")];
        t.push_str(&format!(
            "| `{name}` | {:.4} | {:.4} | {:.4} | {:.4} |\n",
            m.mean, m.p99_865, p.mean, p.p99_865
        ));
    }
    t
}

#[test]
fn the_campaign_table_is_what_slosh_monte_carlo_answers() {
    let text = readme();
    let doc = eom_core::analysis::campaign::CampaignDocument::from_json(
        eom_core::bundled::CAMPAIGN_CLOSED_LOOP,
    )
    .unwrap();
    doc.validate().unwrap();
    let answer = doc.run();
    assert_eq!(answer.failures, 0);
    let table = campaign_table(&answer);
    let start = text
        .find("<!-- campaign-table")
        .expect("the README's campaign table");
    let body = &text[start..];
    let body = &body[body.find('\n').unwrap() + 1..body.find("<!-- /campaign-table -->").unwrap()];
    assert_eq!(
        body, table,
        "README's campaign table differs from:\n{table}"
    );
}

/// Every JSON block of the documentation (the README and `docs/`) is an example the tools
/// accept: each is marked (`<!-- example: KIND -->` on the line before its fence) and run by its
/// kind — a scenario simulated, a compare, danger-zone, tank or campaign document analysed, a
/// compare whose scenario is written as changes to the bundled lander (`compare on the lander`),
/// a fragment (`scenario fragment`, `tanks fragment`, `control fragment`) merged into the
/// bundled lander and validated, an `http answer` checked against the service by
/// [`the_http_examples_are_what_the_service_answers`] — and an `answer` block's fields are all in
/// the answer of the document before it (a documented field that the tools do not write fails).
#[test]
fn the_docs_examples_are_documents_the_tools_accept() {
    use serde_json::Value;
    let mut checked = 0;
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        let name = page.file_name().unwrap().to_string_lossy().to_string();
        let lines: Vec<&str> = text.lines().collect();
        let mut previous: Option<Value> = None;
        let mut i = 0;
        while i < lines.len() {
            if lines[i].trim_start() != "```json" {
                i += 1;
                continue;
            }
            let kind = i
                .checked_sub(1)
                .and_then(|k| lines[k].strip_prefix("<!-- example: "))
                .and_then(|k| k.strip_suffix(" -->"))
                .unwrap_or_else(|| {
                    panic!(
                        "{name}:{}: a JSON block without its `<!-- example: KIND -->` marker",
                        i + 1
                    )
                });
            let end = i
                + 1
                + lines[i + 1..]
                    .iter()
                    .position(|l| l.trim() == "```")
                    .unwrap();
            let block = lines[i + 1..end].join("\n");
            let at = format!("{name}:{}", i + 1);
            let answer: Value = match kind {
                "scenario" => serde_json::to_value(
                    eom_core::solve::simulate::simulate_json(&block, None)
                        .unwrap_or_else(|e| panic!("{at}: {e}")),
                )
                .unwrap(),
                "compare" => serde_json::to_value(
                    eom_core::analysis::compare::compare_json(&block, None)
                        .unwrap_or_else(|e| panic!("{at}: {e}")),
                )
                .unwrap(),
                "danger-zone" => serde_json::to_value(
                    eom_core::analysis::danger::danger_zone_json(&block, None)
                        .unwrap_or_else(|e| panic!("{at}: {e}")),
                )
                .unwrap(),
                "tank" => serde_json::to_value(
                    eom_core::analysis::tank::tank_json(&block, None)
                        .unwrap_or_else(|e| panic!("{at}: {e}")),
                )
                .unwrap(),
                "campaign" => serde_json::to_value(
                    eom_core::analysis::campaign::CampaignDocument::from_json(&block)
                        .unwrap_or_else(|e| panic!("{at}: {e}"))
                        .run(),
                )
                .unwrap(),
                "compare on the lander" => {
                    // A compare document whose scenario is written as the changes it makes to
                    // the bundled lander (`"…"` stands for the rest of it).
                    let mut doc: Value = serde_json::from_str(&block)
                        .unwrap_or_else(|e| panic!("{at}: not JSON: {e}"));
                    let mut lander: Value =
                        serde_json::from_str(eom_core::bundled::LANDER_PITCHOVER).unwrap();
                    for (k, v) in doc["scenario"].as_object().unwrap() {
                        if k != "…" {
                            lander[k] = v.clone();
                        }
                    }
                    doc["scenario"] = lander;
                    serde_json::to_value(
                        eom_core::analysis::compare::compare_json(&doc.to_string(), None)
                            .unwrap_or_else(|e| panic!("{at}: {e}")),
                    )
                    .unwrap()
                }
                "campaign on the closed-loop lander" => {
                    // A campaign on the bundled closed-loop lander (`"…"` stands for its
                    // scenario).
                    let mut doc: Value = serde_json::from_str(&block)
                        .unwrap_or_else(|e| panic!("{at}: not JSON: {e}"));
                    doc["scenario"] =
                        serde_json::from_str(eom_core::bundled::LANDER_CLOSED_LOOP).unwrap();
                    let campaign =
                        eom_core::analysis::campaign::CampaignDocument::from_json(&doc.to_string())
                            .unwrap_or_else(|e| panic!("{at}: {e}"));
                    campaign.validate().unwrap_or_else(|e| panic!("{at}: {e}"));
                    serde_json::to_value(campaign.run()).unwrap()
                }
                "stability on the closed-loop lander" => {
                    // A stability document on the bundled closed-loop lander (`"…"` stands for
                    // its scenario).
                    let mut doc: Value = serde_json::from_str(&block)
                        .unwrap_or_else(|e| panic!("{at}: not JSON: {e}"));
                    doc["scenario"] =
                        serde_json::from_str(eom_core::bundled::LANDER_CLOSED_LOOP).unwrap();
                    serde_json::to_value(
                        eom_core::analysis::stability::stability_json(&doc.to_string(), None)
                            .unwrap_or_else(|e| panic!("{at}: {e}")),
                    )
                    .unwrap()
                }
                // Checked against the service by the_http_examples_are_what_the_service_answers.
                "http answer" => Value::Null,
                "tanks fragment" | "control fragment" | "scenario fragment" => {
                    let mut lander: Value =
                        serde_json::from_str(eom_core::bundled::LANDER_PITCHOVER).unwrap();
                    let fragment: Value = serde_json::from_str(&block)
                        .unwrap_or_else(|e| panic!("{at}: not JSON: {e}"));
                    for (k, v) in fragment.as_object().unwrap() {
                        lander[k] = v.clone();
                    }
                    eom_core::document::scenario::Scenario::from_json(&lander.to_string())
                        .and_then(|s| s.validate().map(|_| ()))
                        .unwrap_or_else(|e| panic!("{at}: {e}"));
                    Value::Null
                }
                "answer" => {
                    let shown: Value = serde_json::from_str(&block)
                        .unwrap_or_else(|e| panic!("{at}: not JSON: {e}"));
                    let real = previous
                        .as_ref()
                        .unwrap_or_else(|| panic!("{at}: an answer with no document before it"));
                    fields_are_in(&shown, real, "", &at);
                    Value::Null
                }
                other => panic!("{at}: unknown example kind `{other}`"),
            };
            // An answer block shows the answer of the last document that has one (a fragment
            // and an answer have none of their own).
            if !answer.is_null() {
                previous = Some(answer);
            }
            checked += 1;
            i = end + 1;
        }
    }
    // The examples of model.md, tanks.md, campaigns.md and the tutorials, at the least.
    assert!(checked >= 17, "{checked} examples");
}

/// Every object key of `shown` (recursively; an array's elements against the real array's
/// first) is in `real`.
fn fields_are_in(shown: &serde_json::Value, real: &serde_json::Value, path: &str, at: &str) {
    use serde_json::Value;
    match (shown, real) {
        (Value::Object(s), Value::Object(r)) => {
            for (k, v) in s {
                let here = format!("{path}/{k}");
                let found = r.get(k).unwrap_or_else(|| {
                    panic!("{at}: documented field {here} is not in the answer")
                });
                fields_are_in(v, found, &here, at);
            }
        }
        (Value::Array(s), Value::Array(r)) => {
            if let (Some(s0), Some(r0)) = (s.first(), r.first()) {
                fields_are_in(s0, r0, &format!("{path}/0"), at);
            }
        }
        (Value::Object(_), _) => panic!("{at}: {path} is not an object in the answer"),
        _ => {}
    }
}

/// The DSL page's excerpt of the equations is an excerpt: every line of it but the elisions
/// (`…`) is in `eom-core/src/eom.rs`, whitespace aside, so an edit of the equations that the page
/// does not follow fails here.
#[test]
fn the_dsl_excerpt_is_the_equations_file() {
    let page =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/dsl.md")).unwrap();
    let start = page.find("```rust,ignore\n").expect("the excerpt") + "```rust,ignore\n".len();
    let excerpt = &page[start..start + page[start..].find("```").unwrap()];
    let squeeze = |s: &str| s.split_whitespace().collect::<Vec<_>>().join(" ");
    let equations = squeeze(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../eom-core/src/eom.rs"
        ))
        .unwrap(),
    );
    let mut lines = 0;
    for line in excerpt.lines().map(str::trim) {
        if line.is_empty() || line.contains('…') {
            continue;
        }
        assert!(
            equations.contains(&squeeze(line)),
            "docs/dsl.md's excerpt has a line eom.rs does not: {line}"
        );
        lines += 1;
    }
    assert!(lines > 20, "{lines} lines checked");
}
