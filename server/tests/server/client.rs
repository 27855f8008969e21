//! A Python client generated from the service's own `/openapi.json` by openapi-python-client
//! (in the virtual environment `.ci/run` makes) calls every endpoint of a running service
//! (`client/check_client.py`), and what it is answered equals the same documents run in
//! process. The README's client block runs too. Without the generator the tests say so and pass
//! locally; in CI (`CI` set) its absence is a failure.

use crate::common;

use common::{required, root, serve_on_loopback as start, stdout_of, venv_python};
use eom_core::analysis::campaign::CampaignDocument;
use serde_json::{Value, json};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The environment's `bin/`, if it has the generator.
fn venv() -> Option<PathBuf> {
    let bin = venv_python().parent().unwrap().to_path_buf();
    let generator = bin.join("openapi-python-client");
    required(generator.exists(), &generator, "openapi-python-client").map(|_| bin)
}

/// Generates the client from the running service's `/openapi.json` into `dir/slosh_client`.
fn generate(bin: &Path, addr: SocketAddr, dir: &Path) {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    // The per-run table (Parquet) and the campaign figure (SVG) are media types the generator
    // does not know on their own: it is told to treat them as the bytes they are (its
    // documented `content_type_overrides`).
    let config = dir.join("generator.yaml");
    std::fs::write(
        &config,
        "content_type_overrides:\n  application/vnd.apache.parquet: application/octet-stream\n  image/svg+xml: application/octet-stream\n",
    )
    .unwrap();
    let out = Command::new(bin.join("openapi-python-client"))
        .arg("generate")
        .arg("--config")
        .arg(&config)
        .args(["--meta", "none", "--url"])
        .arg(format!("http://{addr}/openapi.json"))
        .env("PATH", path) // its formatter (ruff) is in the environment
        .current_dir(dir)
        .output()
        .unwrap();
    let said =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{said}");
    // A generator that skipped part of the schema says so: every part must have been understood.
    assert!(!said.contains("Warning"), "the generator warned:\n{said}");
    assert!(dir.join("slosh_client/api/slosh/simulate.py").exists());
}

fn python(bin: &Path, dir: &Path, args: &[&str]) -> String {
    stdout_of(
        Command::new(bin.join("python"))
            .args(args)
            .env("PYTHONPATH", dir)
            .current_dir(dir),
    )
}

/// A small campaign: the bundled one at eight runs, one analogy, no envelopes.
fn campaign() -> Value {
    let mut c: Value = serde_json::from_str(eom_core::bundled::CAMPAIGN_CLOSED_LOOP).unwrap();
    c["runs"] = json!(8);
    c.as_object_mut().unwrap().remove("analogies");
    c["output"] = json!({"runs": false});
    c
}

fn example(name: &str) -> String {
    (server::service::web::example(name).unwrap().document)().to_string()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_generated_python_client_calls_every_endpoint_and_gets_the_in_process_answers() {
    let Some(bin) = venv() else { return };
    let addr = start().await;
    let dir = std::env::temp_dir().join(format!("sloshgen-client-{}", std::process::id()));
    let script = root().join("server/tests/client/check_client.py");
    let campaign_text = campaign().to_string();
    let mut stability = server::documents::Kind::Stability.example();
    stability["frequencies"]["points"] = json!(100);
    let stability_text = stability.to_string();
    let printed = tokio::task::spawn_blocking({
        let (bin, dir) = (bin.clone(), dir.clone());
        move || {
            generate(&bin, addr, &dir);
            python(
                &bin,
                &dir,
                &[
                    script.to_str().unwrap(),
                    &format!("http://{addr}"),
                    &campaign_text,
                    &stability_text,
                ],
            )
        }
    })
    .await
    .unwrap();
    let got: Value = serde_json::from_str(&printed).unwrap();

    // Every operation of the OpenAPI document was called.
    let openapi =
        serde_json::to_value(<server::service::ApiDoc as utoipa::OpenApi>::openapi()).unwrap();
    let script_text =
        std::fs::read_to_string(root().join("server/tests/client/check_client.py")).unwrap();
    for (_, item) in openapi["paths"].as_object().unwrap() {
        for (_, op) in item.as_object().unwrap() {
            let id = op["operationId"].as_str().unwrap();
            assert!(
                script_text.contains(&format!("{id}.sync")),
                "the client never calls {id}"
            );
        }
    }

    assert_eq!(got["health"]["status"], "ok");
    assert_eq!(got["models"][0], "full");
    assert!(
        got["terms"]
            .as_array()
            .unwrap()
            .iter()
            .any(|t| t == "coriolis")
    );
    assert_eq!(got["examples"][0], "lander");

    let r = eom_core::solve::simulate::simulate_json(&example("fixed-modes"), None).unwrap();
    assert_eq!(got["simulate"]["samples"], r.t.len());
    assert_eq!(
        got["simulate"]["final_rates"],
        json!(r.rates.last().unwrap())
    );
    assert_eq!(
        got["simulate"]["peak_rate"],
        json!(r.summary.unwrap().peak_rate)
    );
    assert_eq!(
        got["refused"],
        json!({"status": 422, "pointer": "/vehicle/mass"})
    );

    let doc = eom_core::analysis::compare::CompareDocument::from_json(&example("compare")).unwrap();
    let c = eom_core::analysis::compare::compare(&doc, None).unwrap();
    for v in &c.variants {
        assert_eq!(got["compare"][&v.label], json!(v.score), "{}", v.label);
    }
    let d = eom_core::analysis::danger::danger_zone_json(&example("danger-zone"), None).unwrap();
    assert_eq!(
        got["danger_zone"]["required_damping_ratio"],
        json!(d.modes[0].required_damping_ratio)
    );
    assert_eq!(got["danger_zone"]["margin"], json!(d.modes[0].margin));
    let t = eom_core::analysis::tank::tank_json(&example("tank"), None).unwrap();
    assert_eq!(got["tank"]["fills"], t.fills.len());
    assert_eq!(
        got["tank"]["first_frequency"],
        json!(t.fills[0].modes[0].frequency)
    );

    let s = eom_core::analysis::stability::stability_json(&stability.to_string(), None).unwrap();
    assert_eq!(
        got["stability"]["phase_margins"],
        json!(
            s.margins
                .phase
                .iter()
                .map(|p| p.margin_deg)
                .collect::<Vec<_>>()
        )
    );
    assert_eq!(
        got["stability"]["eigenvalues"],
        json!(
            s.eigenvalues
                .iter()
                .map(|e| [e.re, e.im])
                .collect::<Vec<_>>()
        )
    );
    assert_eq!(
        got["stability"]["model_shape"],
        json!([s.model.a.len(), s.model.d[0].len()])
    );
    let answer = CampaignDocument::from_json(&campaign().to_string())
        .unwrap()
        .run();
    assert_eq!(got["campaign"]["status"], "done");
    assert_eq!(got["campaign"]["runs"], 8);
    assert_eq!(got["campaign"]["completed"], 8);
    assert_eq!(
        got["campaign"]["peak_rate_mean"],
        json!(answer.statistics["peak_rate"].mean)
    );
    assert_eq!(got["cancel"], json!({"status": 200, "then": 404}));
    // The per-run table: the runs' own (this campaign lists no runs, so they keep no inputs).
    let doc = CampaignDocument::from_json(&campaign().to_string()).unwrap();
    let runs = doc.run_range(0..doc.runs, &|| {});
    let mut table = Vec::new();
    let columns = eom_core::analysis::campaign::table::runs_table(&runs);
    server::render::table::write_parquet(&mut table, &columns).unwrap();
    assert_eq!(
        got["campaign"]["table"],
        json!({"bytes": table.len(), "magic": "PAR1"})
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The README's client block, with the test service's address and the bundled scenario.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_readme_client_block_runs_and_prints_the_runs_peak_rate() {
    let Some(bin) = venv() else { return };
    let addr = start().await;
    let readme = std::fs::read_to_string(root().join("docs/service.md")).unwrap();
    let start = readme
        .find("<!-- python-client -->")
        .expect("docs/service.md's client section");
    let block = &readme[start..];
    let code = block[block.find("```python\n").unwrap() + 10
        ..block.find("```\n<!-- /python-client -->").unwrap()]
        .replace("http://127.0.0.1:8080", &format!("http://{addr}"));
    let dir = std::env::temp_dir().join(format!("sloshgen-readme-client-{}", std::process::id()));
    let printed = tokio::task::spawn_blocking({
        let (bin, dir) = (bin.clone(), dir.clone());
        move || {
            generate(&bin, addr, &dir);
            std::fs::write(dir.join("scenario.json"), example("fixed-modes")).unwrap();
            python(&bin, &dir, &["-c", &code])
        }
    })
    .await
    .unwrap();
    let r = eom_core::solve::simulate::simulate_json(&example("fixed-modes"), None).unwrap();
    assert_eq!(printed.trim(), r.summary.unwrap().peak_rate.to_string());
    let _ = std::fs::remove_dir_all(&dir);
}
