//! Whole-process benchmarks of the `slosh` binary (`cargo bench -p server --bench process`).
//!
//! Each iteration spawns `slosh simulate FILE -o OUT` on the 40 s three-tank public reference
//! scenario and waits for it: process start, JSON parsing, validation, integration, JSON
//! writing. `dop853` runs at the default tolerances (those that meet the references' 1e-6),
//! `rk4` at the default fixed 1 ms step, and `bundled-summary` is the newcomer's
//! `slosh simulate` with no file (the bundled lander, human summary). `process-start` runs
//! `slosh terms` to show what starting the process alone costs, measured in the same run.
//!
//! `campaign-table` runs 40 runs of the bundled closed-loop campaign (`slosh monte-carlo FILE
//! -o OUT`) alone, then writing its per-run table too (`--table runs.parquet`, `runs.csv`):
//! what the table adds to a campaign, against the campaign in the same run; and in process,
//! the same runs against writing their table alone.

use criterion::{Criterion, criterion_group, criterion_main};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::Duration;

const SCENARIO: &str = include_str!("../../tests/reference/scenarios/pub-three-tanks-mixed.json");

fn run(args: &[&str]) {
    let status = Command::new(env!("CARGO_BIN_EXE_slosh"))
        .args(args)
        .stdout(Stdio::null())
        .status()
        .expect("slosh runs");
    assert!(status.success(), "slosh {args:?} failed");
}

fn with_method(method: &str) -> String {
    let mut doc: serde_json::Value = serde_json::from_str(SCENARIO).unwrap();
    doc["integrator"] = serde_json::json!({ "method": method });
    doc.to_string()
}

fn process(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("slosh-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("out.json");
    let out = out.to_str().unwrap();
    let mut group = c.benchmark_group("process");
    group
        .sample_size(30)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(4));
    group.bench_function("process-start", |b| b.iter(|| run(&["terms"])));
    for method in ["dop853", "rk4"] {
        let file: PathBuf = dir.join(format!("three-tanks-{method}.json"));
        std::fs::write(&file, with_method(method)).unwrap();
        let file = file.to_str().unwrap().to_owned();
        group.bench_function(format!("three-tanks-40s/{method}"), |b| {
            b.iter(|| run(&["simulate", &file, "-o", out]))
        });
    }
    group.bench_function("bundled-summary", |b| b.iter(|| run(&["simulate"])));
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

fn campaign_table(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("slosh-bench-table-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut doc: serde_json::Value =
        serde_json::from_str(eom_core::bundled::CAMPAIGN_CLOSED_LOOP).unwrap();
    doc["runs"] = 40.into();
    doc["output"]["overlay"] = 40.into();
    let file = dir.join("campaign.json");
    std::fs::write(&file, doc.to_string()).unwrap();
    let at = |name: &str| dir.join(name).to_str().unwrap().to_owned();
    let (file, out) = (at("campaign.json"), at("answer.json"));
    let mut group = c.benchmark_group("campaign-table");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(8));
    group.bench_function("campaign", |b| {
        b.iter(|| run(&["monte-carlo", &file, "-o", &out, "--threads", "1"]))
    });
    for kind in ["parquet", "csv"] {
        let table = at(&format!("runs.{kind}"));
        group.bench_function(format!("campaign+{kind}"), |b| {
            b.iter(|| {
                run(&[
                    "monte-carlo",
                    &file,
                    "-o",
                    &out,
                    "--threads",
                    "1",
                    "--table",
                    &table,
                ])
            })
        });
    }
    // In process, where the noise of a whole process is not: the campaign's runs (one thread)
    // against writing their table, in the same run.
    let doc = eom_core::CampaignDocument::from_json(&doc.to_string()).unwrap();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let runs = one.install(|| doc.run_range(0..doc.runs, &|| {}));
    group.bench_function("in-process/runs", |b| {
        b.iter(|| one.install(|| doc.run_range(0..doc.runs, &|| {})))
    });
    group.bench_function("in-process/table-parquet", |b| {
        b.iter(|| {
            let columns = eom_core::analysis::campaign::table::runs_table(&runs);
            let mut out = Vec::new();
            server::render::table::write_parquet(&mut out, &columns).unwrap();
            out
        })
    });
    group.bench_function("in-process/table-csv", |b| {
        b.iter(|| {
            let columns = eom_core::analysis::campaign::table::runs_table(&runs);
            server::render::table::to_csv(&columns)
        })
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, process, campaign_table);
criterion_main!(benches);
