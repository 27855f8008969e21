//! The slosh an effector FMU integrates: the modes alone under the kinematics the host holds
//! over a communication step, by RK4 in steps of at most [`EFFECTOR_STEP`].

use eom_core::model::dynamics::SloshLoad;
use eom_core::model::effector::{Kinematics, SloshEffector};
use eom_core::model::system::System;
use nalgebra::{SMatrix, SVector, Vector3};
use std::sync::atomic::{AtomicBool, Ordering};

/// The slosh an effector FMU integrates.
pub(super) struct EffectorRun {
    effector: SloshEffector,
    pub(super) state: Vec<f64>,
    pub(super) t: f64,
    loads: Vec<SloshLoad>,
    /// RK4's start, stages and argument, and the state at the communication step's start (put
    /// back if the step fails), sized once.
    scratch: [Vec<f64>; 7],
    /// The scenario's step budget (`integrator.max_steps`): a communication step needing more
    /// RK4 steps is refused before it starts.
    max_steps: u64,
}

/// Why a communication step did not finish; the run is then as it was before the step.
#[derive(Debug)]
pub(super) enum StepError {
    /// Cancelled (`fmi2CancelStep`) at this time (s).
    Cancelled(f64),
    /// Refused before it started, or the model could not be evaluated.
    Failed(String),
}

/// Longest internal RK4 step of an effector FMU (s): a communication step is cut into steps
/// no longer than this.
pub const EFFECTOR_STEP: f64 = 1e-3;

impl EffectorRun {
    pub(super) fn new(system: &System) -> Self {
        let effector = SloshEffector::new(system);
        let n = effector.state_len();
        EffectorRun {
            scratch: std::array::from_fn(|_| vec![0.0; n]),
            state: effector.initial_state(),
            loads: vec![SloshLoad::ZERO; system.modes.len()],
            effector,
            t: 0.0,
            max_steps: system.settings.max_steps,
        }
    }

    fn split(k: &[f64; 15]) -> (Kinematics, SVector<f64, 6>) {
        let v = |i: usize| Vector3::new(k[i], k[i + 1], k[i + 2]);
        (
            Kinematics {
                omega: v(6),
                gravity: v(9),
                cg: v(12),
            },
            SVector::<f64, 6>::from([k[0], k[1], k[2], k[3], k[4], k[5]]),
        )
    }

    /// Integrates by `h` with RK4 in steps of at most [`EFFECTOR_STEP`], the kinematics held,
    /// stopping when `cancel` is raised. A step that does not finish leaves the run as it was.
    pub(super) fn step(
        &mut self,
        k: &[f64; 15],
        h: f64,
        cancel: &AtomicBool,
    ) -> Result<(), StepError> {
        let needed = (h / EFFECTOR_STEP).ceil().max(1.0);
        if needed > self.max_steps as f64 {
            return Err(StepError::Failed(format!(
                "a communication step of {h} s takes {needed} RK4 steps of {EFFECTOR_STEP} s, over the scenario's budget of {} (integrator.max_steps): refused before it starts",
                self.max_steps
            )));
        }
        let steps = needed as usize;
        let dt = h / steps as f64;
        let t0 = self.t;
        let EffectorRun {
            effector,
            state,
            scratch,
            ..
        } = self;
        let [x, k1, k2, k3, k4, tmp, start] = scratch;
        start.copy_from_slice(state);
        let outcome = Self::rk4(
            effector,
            k,
            state,
            [x, k1, k2, k3, k4, tmp],
            (t0, dt, steps),
            cancel,
        );
        if outcome.is_err() {
            state.copy_from_slice(start);
        } else {
            self.t += h;
        }
        outcome
    }

    /// `steps` RK4 steps of `dt` from `t0`, in place.
    fn rk4(
        effector: &mut SloshEffector,
        k: &[f64; 15],
        state: &mut [f64],
        [x, k1, k2, k3, k4, tmp]: [&mut Vec<f64>; 6],
        (t0, dt, steps): (f64, f64, usize),
        cancel: &AtomicBool,
    ) -> Result<(), StepError> {
        let n = state.len();
        let f = |effector: &mut SloshEffector, at: &[f64], out: &mut [f64]| {
            derivative(effector, k, at, out).map_err(StepError::Failed)
        };
        for step in 0..steps {
            if cancel.load(Ordering::Relaxed) {
                return Err(StepError::Cancelled(t0 + step as f64 * dt));
            }
            // With tanks the modes follow the burn, taken at each step's middle.
            effector.set_time(t0 + (step as f64 + 0.5) * dt);
            x.copy_from_slice(state);
            f(effector, x, k1)?;
            for i in 0..n {
                tmp[i] = x[i] + 0.5 * dt * k1[i];
            }
            f(effector, tmp, k2)?;
            for i in 0..n {
                tmp[i] = x[i] + 0.5 * dt * k2[i];
            }
            f(effector, tmp, k3)?;
            for i in 0..n {
                tmp[i] = x[i] + dt * k3[i];
            }
            f(effector, tmp, k4)?;
            for i in 0..n {
                state[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            effector.recentre(state);
        }
        Ok(())
    }

    /// The loads now, under the held kinematics.
    pub(super) fn loads(&mut self, k: &[f64; 15]) -> Result<&[SloshLoad], String> {
        self.effector.set_time(self.t);
        let (kin, u) = Self::split(k);
        let (mut s, mut f) = (SMatrix::<f64, 6, 6>::zeros(), SVector::<f64, 6>::zeros());
        self.effector
            .condense(&kin, &self.state, &mut s, &mut f)
            .map_err(|e| e.to_string())?;
        self.effector
            .loads(&u, &mut self.loads)
            .map_err(|e| e.to_string())?;
        Ok(&self.loads)
    }
}

/// The slosh state derivative at `state` under the held kinematics `k`.
fn derivative(
    effector: &mut SloshEffector,
    k: &[f64; 15],
    state: &[f64],
    out: &mut [f64],
) -> Result<(), String> {
    let (kin, u) = EffectorRun::split(k);
    let (mut s, mut f) = (SMatrix::<f64, 6, 6>::zeros(), SVector::<f64, 6>::zeros());
    effector
        .condense(&kin, state, &mut s, &mut f)
        .map_err(|e| e.to_string())?;
    effector.derivative(&u, out).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run_and_kinematics() -> (EffectorRun, [f64; 15]) {
        let system = eom_core::solve::fmu::system_of(eom_core::bundled::LANDER_PITCHOVER)
            .expect("the bundled lander");
        let mut k = [0.0; 15];
        k[2] = 2.0;
        k[11] = -1.625;
        (EffectorRun::new(&system), k)
    }

    /// A communication step that needs more RK4 steps than the scenario's budget is refused
    /// before it starts (`doStep(0, 1e6)` ran for about 20 minutes), the time and state as they
    /// were; one within the budget runs.
    #[test]
    fn a_step_over_the_budget_is_refused_before_it_starts() {
        let (mut run, k) = run_and_kinematics();
        let before = run.state.clone();
        let never = AtomicBool::new(false);
        let error = run.step(&k, 1e6, &never).expect_err("a billion RK4 steps");
        assert!(
            matches!(&error, StepError::Failed(m) if m.contains("integrator.max_steps")),
            "{error:?}"
        );
        assert_eq!((run.t, &run.state), (0.0, &before));
        run.step(&k, 0.01, &never).expect("ten steps");
        assert!((run.t - 0.01).abs() < 1e-15);
    }

    /// A step cancelled on its way puts the state back as it was at the step's start (RK4
    /// writes the state in place), and the time stays.
    #[test]
    fn a_cancelled_step_leaves_the_run_as_it_was() {
        let (mut run, k) = run_and_kinematics();
        let never = AtomicBool::new(false);
        run.step(&k, 0.05, &never).unwrap();
        let before = run.state.clone();
        let cancel = AtomicBool::new(false);
        let outcome = std::thread::scope(|s| {
            s.spawn(|| {
                std::thread::sleep(std::time::Duration::from_millis(30));
                cancel.store(true, Ordering::Relaxed);
            });
            run.step(&k, 3000.0, &cancel)
        });
        assert!(
            matches!(outcome, Err(StepError::Cancelled(t)) if t > 0.05),
            "{outcome:?}"
        );
        assert_eq!((run.t, &run.state), (0.05, &before));
    }
}
