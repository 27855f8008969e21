//! One slice of the frequency-domain stability analysis of the bundled closed-loop lander with
//! tanks at 12 s — the exact linearisation, the open and closed loops' eigenvalues with their
//! participation, and `L(jω)` at 600 frequencies with its crossings refined — against the
//! simulation of the same scenario (the whole 30 s run), in the same criterion run; and a
//! campaign of that scenario with and without each run's stability metrics
//! (`"output": {"stability": …}`), on one thread.

use criterion::{Criterion, criterion_group, criterion_main};
use eom_core::analysis::stability::{Channel, FrequencyGrid, slice::analyse_at};
use std::hint::black_box;

fn slice(c: &mut Criterion) {
    let system = eom_core::Scenario::from_json(eom_core::bundled::LANDER_CLOSED_LOOP)
        .unwrap()
        .validate()
        .unwrap();
    let grid = FrequencyGrid::default().frequencies();
    let mut group = c.benchmark_group("stability-slice");
    group.bench_function("one slice, 600 frequencies", |b| {
        b.iter(|| black_box(analyse_at(&system, 12.0, Channel::Pitch, &grid).unwrap()))
    });
    group.bench_function("simulate the scenario (baseline)", |b| {
        b.iter(|| black_box(eom_core::solve::simulate::simulate(&system, None).unwrap()))
    });
    group.finish();
}

fn campaign(c: &mut Criterion) {
    use eom_core::analysis::campaign::CampaignDocument;
    let scenario: serde_json::Value =
        serde_json::from_str(eom_core::bundled::LANDER_CLOSED_LOOP).unwrap();
    let doc = |stability: bool| {
        let mut doc = serde_json::json!({
            "scenario": scenario, "runs": 20, "seed": 3,
            "dispersions": [
                {"pointer": "/control/gimbal/kp", "uniform": {"low": 0.25, "high": 0.35}},
                {"pointer": "/tanks/2/liquid_mass", "uniform": {"low": 1800.0, "high": 2200.0}}],
            "output": {"runs": false}
        });
        if stability {
            doc["output"]["stability"] = serde_json::json!({"time": 12, "loop": "pitch"});
        }
        let doc = CampaignDocument::from_json(&doc.to_string()).unwrap();
        doc.validate().unwrap();
        doc
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut group = c.benchmark_group("stability-campaign");
    group.sample_size(10);
    for (name, stability) in [
        ("20 runs (baseline)", false),
        ("20 runs with stability metrics", true),
    ] {
        let doc = doc(stability);
        group.bench_function(name, |b| b.iter(|| black_box(pool.install(|| doc.run()))));
    }
    group.finish();
}

criterion_group!(benches, slice, campaign);
criterion_main!(benches);
