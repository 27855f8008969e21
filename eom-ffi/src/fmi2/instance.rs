//! One FMU instance: the scenario's system, its variables, and the model made from them when
//! initialization ends (the lander's stepper, or an effector FMU's slosh).

use super::effector_run::{EffectorRun, StepError};
use super::state::State;
use eom_core::eom::slosh::{Analogy, TERMS, Term};
use eom_core::model::dynamics::lateral;
use eom_core::model::system::System;
use eom_core::solve::fmu::{FmuKind, Kind, Variable, variables};
use eom_core::solve::integrate::SolveError;
use eom_core::solve::stepper::{HostInputs, Stepper};
use std::sync::atomic::AtomicBool;

/// One FMU instance.
pub struct Instance {
    /// Where it is in FMI 2.0's state machine.
    pub state: State,
    /// The system as the scenario gives it (what `fmi2Reset` goes back to).
    scenario: System,
    /// The scenario's system, its parameters as set so far.
    system: System,
    variables: Vec<Variable>,
    stepper: Option<Stepper>,
    inputs: HostInputs,
    fmu: FmuKind,
    /// An effector FMU's slosh, made when initialization ends.
    effector: Option<EffectorRun>,
    /// An effector FMU's inputs `(a_O, ω̇, ω, g, c0)`.
    kinematics: [f64; 15],
}

impl Instance {
    /// The instance of a scenario's system, as `fmi2Instantiate` makes it.
    pub fn new(system: System, fmu: FmuKind) -> Self {
        Instance {
            state: State::Instantiated,
            variables: variables(&system, fmu),
            kinematics: Self::start_kinematics(&system),
            scenario: system.clone(),
            system,
            stepper: None,
            inputs: HostInputs::default(),
            fmu,
            effector: None,
        }
    }

    /// The kinematics' start values: no motion, the scenario's gravity and centre of mass.
    fn start_kinematics(system: &System) -> [f64; 15] {
        let mut k = [0.0; 15];
        k[9..12].copy_from_slice(system.gravity.as_slice());
        k[12..15].copy_from_slice(system.cg.as_slice());
        k
    }

    /// `fmi2Reset`: as `fmi2Instantiate` made it, every variable at its start value.
    pub fn reset(&mut self) {
        *self = Instance::new(self.scenario.clone(), self.fmu);
    }

    /// The model's time (s).
    pub fn time(&mut self) -> Result<f64, String> {
        Ok(match self.fmu {
            FmuKind::Lander => self.stepper()?.time(),
            FmuKind::Effector => self.effector()?.t,
        })
    }

    /// `fmi2ExitInitializationMode`: the model made from the parameters set.
    pub fn initialize(&mut self) -> Result<(), String> {
        match self.fmu {
            FmuKind::Lander => self.stepper().map(|_| ()),
            FmuKind::Effector => self.effector().map(|_| ()),
        }
    }

    /// Steps by `h`, stopping when `cancel` is raised; a step that does not finish leaves the
    /// model as it was.
    pub fn step(&mut self, h: f64, cancel: &AtomicBool) -> Result<(), StepError> {
        match self.fmu {
            FmuKind::Lander => {
                let stepper = self.stepper().map_err(StepError::Failed)?;
                match stepper.step(h, Some(cancel)) {
                    Ok(_) => Ok(()),
                    Err(SolveError::Cancelled(t)) => Err(StepError::Cancelled(t)),
                    Err(e) => Err(StepError::Failed(e.to_string())),
                }
            }
            FmuKind::Effector => {
                let k = self.kinematics;
                self.effector()
                    .map_err(StepError::Failed)?
                    .step(&k, h, cancel)
            }
        }
    }

    fn effector(&mut self) -> Result<&mut EffectorRun, String> {
        if self.effector.is_none() {
            self.effector = Some(EffectorRun::new(&self.system));
        }
        Ok(self.effector.as_mut().expect("just made"))
    }

    fn stepper(&mut self) -> Result<&mut Stepper, String> {
        if self.stepper.is_none() {
            let mut s = Stepper::new(self.system.clone()).map_err(|e| e.to_string())?;
            s.set_inputs(self.inputs);
            self.stepper = Some(s);
        }
        Ok(self.stepper.as_mut().expect("just made"))
    }

    /// The value of variable `vr`.
    pub fn get(&mut self, vr: u32) -> Result<f64, String> {
        let kind = self
            .variables
            .get(vr as usize)
            .ok_or_else(|| format!("no variable has value reference {vr}"))?
            .kind;
        Ok(match kind {
            Kind::Thrust => self.inputs.thrust,
            Kind::Torque(i) => self.inputs.torque[i],
            Kind::Parameter(j, p) => {
                let m = &self.system.modes[j];
                match (p, m.analogy) {
                    (0, _) => m.mass,
                    (1, Analogy::Msd) => m.stiffness,
                    (1, Analogy::Pendulum) => m.length,
                    _ => m.damping,
                }
            }
            Kind::Term(k) => f64::from(u8::from(
                Term::from_name(TERMS[k].name).is_some_and(|t| self.system.terms.contains(t)),
            )),
            Kind::Kinematic(i) => self.kinematics[i],
            Kind::Vehicle(i) => self.stepper()?.state()[i],
            Kind::Motion(j, i) => {
                let mode = self.system.modes[j];
                let (d, v) = match self.fmu {
                    FmuKind::Lander => lateral(&mode, self.stepper()?.state(), j),
                    FmuKind::Effector => {
                        let mut full = eom_core::model::dynamics::rest_state::<f64>(0);
                        full.extend_from_slice(&self.effector()?.state);
                        lateral(&mode, &full, j)
                    }
                };
                if i < 2 { d[i] } else { v[i - 2] }
            }
            Kind::Load(j, i) => {
                let load = match self.fmu {
                    FmuKind::Lander => self.stepper()?.loads().map_err(|e| e.to_string())?[j],
                    FmuKind::Effector => {
                        let k = self.kinematics;
                        self.effector()?.loads(&k)?[j]
                    }
                };
                if i < 3 {
                    load.force[i]
                } else {
                    load.moment[i - 3]
                }
            }
        })
    }

    /// Sets variable `vr`: inputs until the run ends, parameters until initialization ends.
    pub fn set(&mut self, vr: u32, value: f64) -> Result<(), String> {
        let v = self
            .variables
            .get(vr as usize)
            .ok_or_else(|| format!("no variable has value reference {vr}"))?
            .clone();
        if !value.is_finite() {
            return Err(format!("{}: not finite ({value})", v.name));
        }
        match v.kind {
            Kind::Thrust => self.inputs.thrust = value,
            Kind::Torque(i) => self.inputs.torque[i] = value,
            Kind::Kinematic(i) => self.kinematics[i] = value,
            Kind::Parameter(..) | Kind::Term(_) if self.state == State::StepComplete => {
                return Err(format!(
                    "{}: a parameter is fixed once initialization has ended; set it before fmi2ExitInitializationMode",
                    v.name
                ));
            }
            Kind::Parameter(j, p) => {
                let m = &mut self.system.modes[j];
                let field = match (p, m.analogy) {
                    (0, _) => &mut m.mass,
                    (1, Analogy::Msd) => &mut m.stiffness,
                    (1, Analogy::Pendulum) => &mut m.length,
                    _ => &mut m.damping,
                };
                if value < 0.0 || (p != 2 && value == 0.0) {
                    return Err(format!(
                        "{}: must be > 0 (≥ 0 for a damping), found {value}",
                        v.name
                    ));
                }
                *field = value;
            }
            Kind::Term(k) => {
                let term = Term::from_name(TERMS[k].name)
                    .ok_or_else(|| format!("{}: no such term", v.name))?;
                self.system.terms = if value != 0.0 {
                    self.system.terms.with(term)
                } else {
                    self.system.terms.without(term)
                };
            }
            _ => return Err(format!("{} is an output: it cannot be set", v.name)),
        }
        if matches!(v.kind, Kind::Parameter(..) | Kind::Term(_)) {
            // An output read during initialization made the model: it is made again, of the
            // parameters as they are now.
            (self.stepper, self.effector) = (None, None);
        }
        if let Some(s) = self.stepper.as_mut() {
            s.set_inputs(self.inputs);
        }
        Ok(())
    }
}
