//! The tank solver's table: 50 fills × 3 modes of a `profile` tank (a cone-bottomed cylinder with
//! a rounded top, 11 points), with the default mesh (the one the accuracy tests hold) on every
//! core and on one, and — the baseline — every fill condensed from the tank's bottom on its own
//! (no shared lower slabs), on one core.

use criterion::{Criterion, criterion_group, criterion_main};
use eom_core::document::tank::TankDocument;
use eom_core::model::tank::geometry::Wall;
use eom_core::model::tank::solver::{Discretisation, Solver};
use std::hint::black_box;
use std::time::{Duration, Instant};

fn document() -> TankDocument {
    let fills: Vec<f64> = (0..50).map(|k| 0.02 + 0.96 * k as f64 / 49.0).collect();
    let json = serde_json::json!({
        "shape": {"kind": "profile", "points": [[0.0, 0.0], [0.3, 0.5], [0.6, 0.9], [0.8, 1.0], [2.0, 1.0],
            [2.3, 0.95], [2.6, 0.8], [2.8, 0.6], [2.9, 0.4], [2.95, 0.2], [3.0, 0.0]]},
        "density": 1140.0, "acceleration": 1.625, "modes": 3,
        "fills": {"volume_fraction": fills}
    });
    TankDocument::from_json(&json.to_string()).unwrap()
}

fn table(c: &mut Criterion) {
    let doc = document();
    let mut group = c.benchmark_group("tank-table-50x3");
    group.bench_function("all cores", |b| {
        b.iter(|| black_box(doc.run(None).unwrap()))
    });
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    group.bench_function("one core", |b| {
        b.iter(|| one.install(|| black_box(doc.run(None).unwrap())))
    });
    let heights = doc.heights().unwrap();
    group.bench_function("one core, each fill from the bottom (baseline)", |b| {
        b.iter(|| {
            for &h in &heights {
                // A new solver per fill: nothing below the fill is shared.
                let s = Solver::new(Wall::of(&doc.shape), Discretisation::default());
                black_box(s.solve(h, 3).unwrap());
            }
        })
    });
    group.finish();
}

criterion_group!(benches, table, flight);
criterion_main!(benches);

/// The three-tank 40 s reference run (pub-three-tanks-mixed) with its three slosh entries
/// replaced by tanks from geometry (two spheres, a capsule) draining at isp 320 s, side by side
/// with the same system frozen at t = 0 (fixed modes: the tank solver's, and the fixed liquid in
/// the rigid body). The tank run includes building its tables (validation); the paired bench
/// runs the two alternately and prints their ratio (the one to read on a machine whose speed
/// drifts between benches).
fn flight(c: &mut Criterion) {
    use eom_core::document::scenario::Scenario;
    use eom_core::solve::simulate::simulate;
    let json = include_str!("three-tanks-geometry.json");
    let scenario = Scenario::from_json(json).unwrap();
    let frozen = scenario.validate().unwrap().frozen_at(0.0);
    let mut group = c.benchmark_group("three-tanks-40s");
    group.bench_function("fixed modes (frozen at t = 0)", |b| {
        b.iter(|| black_box(simulate(&frozen, None).unwrap()))
    });
    group.bench_function("tanks draining (tables built + run)", |b| {
        b.iter(|| {
            let system = scenario.validate().unwrap();
            black_box(simulate(&system, None).unwrap())
        })
    });
    group.bench_function("tables built (validation only)", |b| {
        b.iter(|| black_box(scenario.validate().unwrap()))
    });
    let system = scenario.validate().unwrap();
    group.bench_function("tanks draining (run only)", |b| {
        b.iter(|| black_box(simulate(&system, None).unwrap()))
    });
    // The ratio, side by side: each iteration runs the frozen system, then builds and runs the
    // tanks; the bench's time is the tank runs', and the ratio of the two sums is printed. On a
    // machine whose speed drifts between benches, only this pairing gives the ratio.
    let (mut frozen_sum, mut tanks_sum) = (Duration::ZERO, Duration::ZERO);
    group.bench_function(
        "tanks draining (tables built + run), paired with frozen",
        |b| {
            b.iter_custom(|iters| {
                let mut tanks = Duration::ZERO;
                for _ in 0..iters {
                    let start = Instant::now();
                    black_box(simulate(&frozen, None).unwrap());
                    frozen_sum += start.elapsed();
                    let start = Instant::now();
                    let system = scenario.validate().unwrap();
                    black_box(simulate(&system, None).unwrap());
                    tanks += start.elapsed();
                }
                tanks_sum += tanks;
                tanks
            })
        },
    );
    group.finish();
    if frozen_sum > Duration::ZERO {
        eprintln!(
            "three-tanks-40s: tanks draining (tables built + run) / frozen, paired: {:.3}",
            tanks_sum.as_secs_f64() / frozen_sum.as_secs_f64()
        );
    }
    baffled(c, json);
}

/// What ring baffles cost a run: the three tanks with two rings each against the same tanks
/// without, under RK4's fixed step (the same evaluations, so the difference is the laws' square
/// roots and the time table's sixth quantity), run alternately and their ratio printed.
fn baffled(c: &mut Criterion, json: &str) {
    use eom_core::document::scenario::Scenario;
    use eom_core::solve::simulate::simulate;
    let rk4 = |doc: &serde_json::Value| {
        let mut doc = doc.clone();
        doc["integrator"] = serde_json::json!({"method": "rk4", "step": 0.002});
        Scenario::from_json(&doc.to_string())
            .unwrap()
            .validate()
            .unwrap()
    };
    let mut doc: serde_json::Value = serde_json::from_str(json).unwrap();
    let plain = rk4(&doc);
    for tank in doc["tanks"].as_array_mut().unwrap() {
        tank["damping"]["baffles"] = serde_json::json!([
            {"depth": 0.05, "width": 0.05}, {"depth": 0.3, "width": 0.05}
        ]);
    }
    let baffled = rk4(&doc);
    assert!(baffled.modes.iter().all(|m| m.law.is_some()));
    let mut group = c.benchmark_group("three-tanks-40s-rk4");
    let (mut plain_sum, mut baffled_sum) = (Duration::ZERO, Duration::ZERO);
    group.bench_function("baffled, paired with plain (run only)", |b| {
        b.iter_custom(|iters| {
            let mut took = Duration::ZERO;
            for _ in 0..iters {
                let start = Instant::now();
                black_box(simulate(&plain, None).unwrap());
                plain_sum += start.elapsed();
                let start = Instant::now();
                black_box(simulate(&baffled, None).unwrap());
                took += start.elapsed();
            }
            baffled_sum += took;
            took
        })
    });
    group.finish();
    if plain_sum > Duration::ZERO {
        eprintln!(
            "three-tanks-40s-rk4: baffled / plain, paired: {:.3}",
            baffled_sum.as_secs_f64() / plain_sum.as_secs_f64()
        );
    }
}
