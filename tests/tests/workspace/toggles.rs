//! Compile-time and run-time term sets are the same model, to the bit: a named variant's type
//! (its disabled terms compiled out) and the run-time `TermSet` with its bits give identical
//! derivatives and loads at every state, and so do a compile-time mask that names no variant
//! (`slosh::Static<MASK>`) and the same mask chosen at run time. On the real model: the bundled
//! lander's MSD and pendulum modes, at states away from rest.

use eom_core::eom::slosh::{self, Term, TermSet, TermSource};
use eom_core::model::dynamics::{Dynamics, Plant, SloshLoad, initial_state};
use eom_core::model::system::System;

fn lander() -> System {
    eom_core::Scenario::from_json(eom_core::bundled::LANDER_PITCHOVER)
        .unwrap()
        .validate()
        .unwrap()
}

/// States away from rest: rates, slosh offsets and their rates, all nonzero, deterministic.
fn states(system: &System) -> Vec<Vec<f64>> {
    let x0 = initial_state(system);
    (1..=6)
        .map(|k| {
            let s = k as f64;
            let mut x = x0.clone();
            x[10] = 0.01 * s;
            x[11] = -0.02 * s;
            x[12] = 0.005 * s;
            for j in 0..system.modes.len() {
                let o = eom_core::model::dynamics::mode_offset(j);
                x[o] = 0.01 * s * (j as f64 + 1.0);
                x[o + 1] = -0.007 * s;
                x[o + 2] = 0.03 * s;
                x[o + 3] = 0.02;
            }
            x
        })
        .collect()
}

/// Every derivative and load of `a` and `b` at `system`'s test states, as bits.
fn same_model<A: TermSource, B: TermSource>(system: &System, a: A, b: B) -> usize {
    let n = initial_state(system).len();
    let (mut da, mut db) = (vec![0.0; n], vec![0.0; n]);
    let modes = system.modes.len();
    let (mut la, mut lb) = (vec![SloshLoad::ZERO; modes], vec![SloshLoad::ZERO; modes]);
    let (mut pa, mut pb) = (Dynamics::new(system, a), Dynamics::new(system, b));
    let mut compared = 0;
    for (k, x) in states(system).iter().enumerate() {
        let t = 0.3 * k as f64;
        pa.eval(t, x, &mut da).unwrap();
        pb.eval(t, x, &mut db).unwrap();
        pa.slosh_loads(t, x, &mut la).unwrap();
        pb.slosh_loads(t, x, &mut lb).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&da), bits(&db), "derivatives at state {k}");
        assert!(da.iter().any(|&v| v != 0.0));
        for (p, q) in la.iter().zip(&lb) {
            assert_eq!(
                (bits(p.force.as_slice()), bits(p.moment.as_slice())),
                (bits(q.force.as_slice()), bits(q.moment.as_slice())),
                "loads at state {k}"
            );
        }
        compared += 1;
    }
    compared
}

#[test]
fn every_named_variant_at_compile_time_is_its_run_time_set_to_the_bit() {
    let system = lander();
    let analogies: Vec<_> = system.modes.iter().map(|m| m.analogy).collect();
    assert!(
        analogies.contains(&slosh::Analogy::Msd) && analogies.contains(&slosh::Analogy::Pendulum)
    );
    let run_time = |name: &str| {
        let v = slosh::VARIANTS.iter().find(|v| v.name == name).unwrap();
        TermSet::from_bits(v.bits)
    };
    assert_eq!(
        same_model(&system, slosh::Full::default(), run_time("full")),
        6
    );
    assert_eq!(
        same_model(
            &system,
            slosh::LaunchVehicle::default(),
            run_time("launch-vehicle")
        ),
        6
    );
    assert_eq!(
        same_model(&system, slosh::OneWay::default(), run_time("one-way")),
        6
    );
    assert_eq!(
        same_model(
            &system,
            slosh::NeutralArms::default(),
            run_time("neutral-arms")
        ),
        6
    );
    assert_eq!(
        slosh::VARIANTS.len(),
        4,
        "a new variant belongs in this test"
    );
}

/// A mask that is no variant: the generic path with the mask a constant, and with it read at
/// run time.
#[test]
fn a_compile_time_mask_that_names_no_variant_is_its_run_time_set_to_the_bit() {
    const NO_CORIOLIS_NO_GYRO: u64 =
        TermSet::ALL.bits() & !Term::Coriolis.bit() & !Term::Gyroscopic.bit();
    let system = lander();
    assert!(
        slosh::VARIANTS
            .iter()
            .all(|v| v.bits != NO_CORIOLIS_NO_GYRO)
    );
    assert_eq!(
        same_model(
            &system,
            slosh::Static::<NO_CORIOLIS_NO_GYRO>,
            TermSet::from_bits(NO_CORIOLIS_NO_GYRO)
        ),
        6
    );
}
