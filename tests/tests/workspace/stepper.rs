//! The lander stepped by a host (`eom_core::solve::stepper`): stepping at the output interval gives
//! `simulate`'s samples within 1e-6 of each signal's scale (each step restarts the integrator,
//! so not to the bit), a sampled controller keeps its state across the host's steps, and the
//! host's inputs add to the scenario's profiles.

use eom_core::document::scenario::Scenario;
use eom_core::model::dynamics::mode_offset;
use eom_core::model::system::System;
use eom_core::solve::simulate::simulate;
use eom_core::solve::stepper::{HostInputs, Stepper};

/// The worst ratio, over rates, position, velocity and each MSD mode's displacement, of the
/// stepped state's difference from `simulate`'s samples to the signal's scale.
fn stepped_against_simulated(system: &System) -> f64 {
    let result = simulate(system, None).unwrap();
    let mut stepper = Stepper::new(system.clone()).unwrap();
    let dt = system.output_interval;
    let scale = |rows: &[[f64; 3]], floor: f64| {
        rows.iter()
            .flat_map(|r| r.iter().map(|v| v.abs()))
            .fold(floor, f64::max)
    };
    let (rs, ps, vs) = (
        scale(&result.rates, 0.01),
        scale(&result.position, 1.0),
        scale(&result.velocity, 0.1),
    );
    let mut worst: f64 = 0.0;
    for k in 0..result.t.len() {
        if k > 0 {
            stepper.step(dt, None).unwrap();
        }
        assert!((stepper.time() - result.t[k]).abs() < 1e-9);
        let x = stepper.state();
        for i in 0..3 {
            worst = worst
                .max((x[i] - result.position[k][i]).abs() / ps)
                .max((x[3 + i] - result.velocity[k][i]).abs() / vs)
                .max((x[10 + i] - result.rates[k][i]).abs() / rs);
        }
        for (j, m) in system.modes.iter().enumerate() {
            if m.analogy == eom_core::eom::slosh::Analogy::Msd {
                let o = mode_offset(j);
                let track = &result.slosh[j].displacement;
                let ds = track
                    .iter()
                    .flat_map(|d| d.iter().map(|v| v.abs()))
                    .fold(1e-3, f64::max);
                let d = track[k];
                worst = worst
                    .max((x[o] - d[0]).abs() / ds)
                    .max((x[o + 1] - d[1]).abs() / ds);
            }
        }
    }
    worst
}

#[test]
fn stepping_at_the_output_interval_gives_the_simulation() {
    let (scenario, _) = tests::load_reference("pub-three-tanks-mixed");
    let system = Scenario::from_json(&scenario).unwrap().validate().unwrap();
    let worst = stepped_against_simulated(&system);
    eprintln!("three tanks, stepped: {worst:.2e} of scale");
    assert!(worst < 1e-6, "{worst:e}");
}

#[test]
fn a_sampled_controller_keeps_its_state_across_host_steps() {
    let system = Scenario::from_json(eom_core::bundled::LANDER_CLOSED_LOOP)
        .unwrap()
        .validate()
        .unwrap();
    let worst = stepped_against_simulated(&system);
    eprintln!("closed loop with tanks, stepped: {worst:.2e} of scale");
    assert!(worst < 1e-6, "{worst:e}");
}

/// A host torque of 2 kN·m about y on a rigid vehicle at rest: after 1 s its pitch rate is
/// `T t / I_yy`, and the same torque written into the scenario gives the same state.
#[test]
fn host_inputs_add_to_the_scenarios_profiles() {
    let doc = serde_json::json!({
        "gravity": [0, 0, 0],
        "vehicle": {"mass": 9000, "cg": [0, 0, 0], "inertia": [[12000, 0, 0], [0, 16000, 0], [0, 0, 15000]]},
        "thrust": {"magnitude": 0},
        "initial": {"position": [0, 0, 0], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0], "rates": [0, 0, 0]},
        "duration": 1, "output_interval": 0.1
    });
    let system = Scenario::from_json(&doc.to_string())
        .unwrap()
        .validate()
        .unwrap();
    let mut stepper = Stepper::new(system).unwrap();
    stepper.set_inputs(HostInputs {
        thrust: 0.0,
        torque: [0.0, 2000.0, 0.0],
    });
    for _ in 0..10 {
        stepper.step(0.1, None).unwrap();
    }
    let q = stepper.state()[11];
    assert!((q - 2000.0 / 16000.0).abs() < 1e-12, "{q}");
    let mut with = doc.clone();
    with["torque"] = serde_json::json!([0, 2000, 0]);
    let system = Scenario::from_json(&with.to_string())
        .unwrap()
        .validate()
        .unwrap();
    let mut written = Stepper::new(system).unwrap();
    written.step(1.0, None).unwrap();
    for (a, b) in stepper.state().iter().zip(written.state()) {
        assert!((a - b).abs() < 1e-12);
    }
    assert!(stepper.step(0.0, None).is_err());
    assert!(stepper.step(f64::NAN, None).is_err());
}

/// A host's step that cannot finish within the budget is refused before it starts, the
/// stepper's time and state as they were: one longer than any run (`slosh_model_step(1e7)` and
/// the lander FMU's `doStep(1e9)` erred only after half a minute), and, under RK4, one of more
/// fixed steps than `integrator.max_steps`.
#[test]
fn a_step_that_cannot_finish_is_refused_before_it_starts() {
    use eom_core::solve::integrate::SolveError;
    let mut doc: serde_json::Value =
        serde_json::from_str(&tests::load_reference("pub-roll-yaw-single-msd").0).unwrap();
    let system = |doc: &serde_json::Value| {
        Scenario::from_json(&doc.to_string())
            .unwrap()
            .validate()
            .unwrap()
    };
    let mut stepper = Stepper::new(system(&doc)).unwrap();
    let before = stepper.state().to_vec();
    assert!(matches!(
        stepper.step(1e7, None),
        Err(SolveError::StepTooLong { step, .. }) if step == 1e7
    ));
    assert_eq!((stepper.time(), stepper.state()), (0.0, &before[..]));
    doc["integrator"] = serde_json::json!({"method": "rk4", "step": 1e-3, "max_steps": 1000});
    let mut stepper = Stepper::new(system(&doc)).unwrap();
    assert!(matches!(
        stepper.step(1.5, None),
        Err(SolveError::StepBudget(1000, t)) if t == 0.0
    ));
    assert_eq!(stepper.time(), 0.0);
    stepper.step(0.5, None).expect("500 steps fit");
}

/// A step that fails as it goes leaves the model as it was, so that the host can change its
/// inputs and step again: one cancelled from another thread (what `slosh_model_cancel`,
/// `fmi2CancelStep` and Python's Ctrl-C raise), the sampled controller's samples taken on the
/// way put back, so that the next step gives the bits of a model never failed; and an adaptive
/// one that runs out of its step budget.
#[test]
fn a_failed_step_leaves_the_model_as_it_was() {
    use eom_core::solve::integrate::SolveError;
    use std::sync::atomic::{AtomicBool, Ordering};
    let system = |integrator: serde_json::Value| {
        let mut doc: serde_json::Value =
            serde_json::from_str(eom_core::bundled::LANDER_CLOSED_LOOP).unwrap();
        doc["integrator"] = integrator;
        Scenario::from_json(&doc.to_string())
            .unwrap()
            .validate()
            .unwrap()
    };
    let fine = system(serde_json::json!({"method": "rk4", "step": 1e-4}));
    let mut never_failed = Stepper::new(fine.clone()).unwrap();
    never_failed.step(0.5, None).unwrap();
    never_failed.step(0.25, None).unwrap();

    let mut stepper = Stepper::new(fine).unwrap();
    stepper.step(0.5, None).unwrap();
    let before = stepper.state().to_vec();
    let cancel = AtomicBool::new(false);
    let outcome = std::thread::scope(|s| {
        s.spawn(|| {
            std::thread::sleep(std::time::Duration::from_millis(50));
            cancel.store(true, Ordering::Relaxed);
        });
        // 10⁵ RK4 steps of the lander with tanks (seconds of work), cancelled after 50 ms,
        // past the controller's first samples.
        stepper.step(10.0, Some(&cancel))
    });
    assert!(
        matches!(outcome, Err(SolveError::Cancelled(t)) if t > 0.5),
        "{outcome:?}"
    );
    assert_eq!((stepper.time(), stepper.state()), (0.5, &before[..]));
    stepper.step(0.25, None).unwrap();
    assert_eq!(stepper.state(), never_failed.state());

    let mut stepper = Stepper::new(system(serde_json::json!({"max_steps": 20}))).unwrap();
    let before = stepper.state().to_vec();
    assert!(matches!(
        stepper.step(30.0, None),
        Err(SolveError::StepBudget(20, _))
    ));
    assert_eq!((stepper.time(), stepper.state()), (0.0, &before[..]));
}
