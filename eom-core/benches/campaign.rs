//! A Monte Carlo campaign's speed: 1000 runs of the three-tank 40 s public reference with three
//! dispersions, on one thread and on two (rayon pools of that size), the same campaign.

use criterion::{Criterion, criterion_group, criterion_main};
use eom_core::analysis::campaign::CampaignDocument;
use std::time::Duration;

fn campaign(c: &mut Criterion) {
    let scenario: serde_json::Value = serde_json::from_str(include_str!(
        "../../tests/reference/scenarios/pub-three-tanks-mixed.json"
    ))
    .unwrap();
    let doc = serde_json::json!({
        "scenario": scenario, "runs": 1000, "seed": 7,
        "dispersions": [
            {"pointer": "/slosh/0/damping", "normal": {"mean": 140.0, "sd": 14.0}},
            {"pointer": "/vehicle/cg/1", "normal": {"mean": -0.0385, "sd": 0.01}},
            {"pointer": "/vehicle/mass", "uniform": {"low": 9800.0, "high": 10200.0}}],
        "output": {"runs": false}
    });
    let doc = CampaignDocument::from_json(&doc.to_string()).unwrap();
    doc.validate().unwrap();
    let mut group = c.benchmark_group("campaign");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(100))
        .measurement_time(Duration::from_secs(15));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        group.bench_function(format!("three-tanks-1000-runs/{threads}-threads"), |b| {
            b.iter(|| pool.install(|| doc.run()))
        });
    }
    group.finish();
}

criterion_group!(benches, campaign);
criterion_main!(benches);
