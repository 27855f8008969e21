//! The whole lander, stepped by a host: what the C ABI's model and the FMU run.
//!
//! A host that does not integrate the vehicle itself (a Modelica tool, a co-simulation master, a
//! notebook stepping in time) asks for the state after each of its steps. [`Stepper::step`]
//! integrates the scenario's system from its current time by `dt` with the scenario's own
//! method and tolerances, stopping at every profile knot and controller sample inside the step
//! ([`crate::solve::integrate::advance`]), and keeps the sampled controller's history across steps. A
//! host's inputs are added to the scenario's own profiles ([`HostInputs`]), held over the step:
//! with nothing added, stepping at the output interval gives `slosh simulate`'s samples (within
//! the integrator's tolerance; each step starts afresh).

use crate::model::control::sampled::Sampler;
use crate::model::dynamics::{Dynamics, Plant, SloshLoad, initial_state};
use crate::model::system::System;
use crate::solve::integrate::{Budget, SolveError, Stats, advance};
use std::sync::atomic::AtomicBool;

/// What a host adds to the scenario's own profiles, held over a step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HostInputs {
    /// Added to the thrust magnitude (N).
    pub thrust: f64,
    /// Added to the external torque (B, N·m).
    pub torque: [f64; 3],
}

/// A scenario's lander, stepped in time by a host.
pub struct Stepper {
    /// The system as the scenario gives it.
    base: System,
    /// The system of the current step (the host's inputs added).
    system: System,
    t: f64,
    x: Vec<f64>,
    stops: Vec<f64>,
    sampler: Option<Sampler>,
    loads: Vec<SloshLoad>,
    inputs: HostInputs,
}

/// Why a system cannot be stepped by a host.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum StepperError {
    /// The integrated formulation is there to be compared against, not flown.
    #[error("a host steps the multibody model: leave `formulation` out")]
    Integrated,
}

impl Stepper {
    /// A stepper at the scenario's initial state, `t = 0`; the multibody formulation only (the
    /// integrated one is there to be compared against, not flown).
    pub fn new(system: System) -> Result<Self, StepperError> {
        if system.formulation != crate::document::scenario::Formulation::Multibody {
            return Err(StepperError::Integrated);
        }
        let x = initial_state(&system);
        let mut stops = system.stops();
        stops.push(system.duration);
        Ok(Stepper {
            loads: vec![SloshLoad::ZERO; system.modes.len()],
            sampler: Sampler::for_control(system.control.as_ref()),
            system: system.clone(),
            base: system,
            t: 0.0,
            x,
            stops,
            inputs: HostInputs::default(),
        })
    }

    /// The current time (s).
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The current state (`13 + 8N`: position, velocity, attitude, rates, per mode `y, z, ẏ, ż`,
    /// per mode its chart).
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// The system being stepped (the scenario's, with the host's inputs of the last step).
    pub fn system(&self) -> &System {
        &self.system
    }

    /// Sets what the host adds from now on, held until changed.
    pub fn set_inputs(&mut self, inputs: HostInputs) {
        self.inputs = inputs;
        self.system = self.base.clone();
        self.system.thrust = self.base.thrust.offset(inputs.thrust);
        self.system.torque = self.base.torque.offset(inputs.torque);
    }

    /// The host's inputs in force.
    pub fn inputs(&self) -> HostInputs {
        self.inputs
    }

    /// Integrates by `dt` (> 0).
    pub fn step(&mut self, dt: f64, cancel: Option<&AtomicBool>) -> Result<Stats, SolveError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SolveError::InvalidStep(dt));
        }
        // What can be known before the work: no run is longer than the longest scenario, and
        // RK4's steps are counted in advance.
        let most = crate::document::scenario::MAX_DURATION;
        if dt > most {
            return Err(SolveError::StepTooLong { step: dt, most });
        }
        let settings = &self.system.settings;
        if settings.method == crate::document::integrator::Method::Rk4
            && (dt / settings.step).ceil() > settings.max_steps as f64
        {
            return Err(SolveError::StepBudget(settings.max_steps, self.t));
        }
        let t1 = self.t + dt;
        // A step that fails (cancelled, over its budget, a singular model) leaves the model as
        // it was, so that the host may read it, change its inputs and step again: `advance`
        // writes the state only at the end, and the controller's samples taken on the way are
        // put back.
        let sampler0 = self.sampler.clone();
        let mut dynamics = Dynamics::new(&self.system, self.system.terms);
        if let Some(s) = self.sampler.take() {
            dynamics.set_sampler(s);
        }
        let control = Budget {
            max_steps: self.system.settings.max_steps,
            cancel,
        };
        let outcome = advance(
            &mut dynamics,
            &mut self.x,
            self.t,
            t1,
            &self.stops,
            &self.system.settings,
            control,
        );
        self.sampler = dynamics.take_sampler();
        match outcome {
            Ok(stats) => {
                self.t = t1;
                Ok(stats)
            }
            Err(e) => {
                self.sampler = sampler0;
                Err(e)
            }
        }
    }

    /// Each mode's force and moment (about O, B) on the vehicle now.
    pub fn loads(&mut self) -> Result<&[SloshLoad], SolveError> {
        let mut dynamics = Dynamics::new(&self.system, self.system.terms);
        if let Some(s) = self.sampler.take() {
            dynamics.set_sampler(s);
        }
        let outcome = dynamics.slosh_loads(self.t, &self.x, &mut self.loads);
        self.sampler = dynamics.take_sampler();
        outcome.map_err(|error| SolveError::Dynamics { t: self.t, error })?;
        Ok(&self.loads)
    }
}
