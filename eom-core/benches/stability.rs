//! One slice of the frequency-domain stability analysis of the bundled closed-loop lander with
//! tanks at 12 s — the exact linearisation, the open and closed loops' eigenvalues with their
//! participation, and `L(jω)` at 600 frequencies with its crossings refined — against the
//! simulation of the same scenario (the whole 30 s run), in the same criterion run.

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

criterion_group!(benches, slice);
criterion_main!(benches);
