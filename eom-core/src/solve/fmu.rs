//! The FMU of a scenario, as data: its variables (value references, causality, what each one
//! reads or writes), its GUID and its `modelDescription.xml`. Pure, like the rest of the crate:
//! `slosh fmu` writes the description and packs the FMU, the C library (eom-ffi's `fmi2`)
//! serves the same variables to the host.
//!
//! **Why FMI 2.0.** Every host this project's users name imports it (Simulink, Dymola,
//! OpenModelica, fmpy, the co-simulation masters of 6-DOF codes), while FMI 3.0 import is still
//! missing or partial in several of them; Co-Simulation because the model brings its own
//! integrator (the host only sets inputs and steps).
//!
//! The variables ([`variables`]):
//!
//! - inputs `thrust` (N) and `torque[0..2]` (B, N·m), added to the scenario's profiles (zero by
//!   default: nothing connected is `slosh simulate`);
//! - outputs the result document's quantities: `position[i]`, `velocity[i]`, `attitude[i]`,
//!   `rates[i]`, per mode `slosh[j].displacement[i]`, `slosh[j].velocity[i]`,
//!   `slosh[j].force[i]`, `slosh[j].moment[i]`;
//! - parameters, set before initialization: per mode `slosh[j].mass`, `slosh[j].stiffness`
//!   (MSD) or `slosh[j].length` (pendulum), `slosh[j].damping`, and a Boolean per term
//!   `terms.<name>` (the ablation switches).

use crate::document::scenario::Scenario;
use crate::eom::slosh::{Analogy, TERMS, Term};
use crate::model::system::System;

/// Where a variable's value comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// An output: state entry `i` of the vehicle.
    Vehicle(usize),
    /// An output: mode `j`'s displacement (`0`, `1`) or velocity (`2`, `3`).
    Motion(usize, usize),
    /// An output: mode `j`'s load component (`0..3` force, `3..6` moment).
    Load(usize, usize),
    /// The thrust input.
    Thrust,
    /// A torque input component.
    Torque(usize),
    /// Mode `j`'s mass, stiffness-or-length, or damping parameter (`0`, `1`, `2`).
    Parameter(usize, usize),
    /// A term switch.
    Term(usize),
    /// An effector FMU's input: entry `i` of `(a_O, ω̇, ω, g, c0)` (15, B).
    Kinematic(usize),
}

/// What an FMU holds: the whole lander, or the slosh effector alone.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FmuKind {
    /// The scenario's lander, its inputs added to the profiles.
    Lander,
    /// The slosh of the scenario's modes; the host gives the vehicle's kinematics.
    Effector,
}

impl FmuKind {
    /// The marker in `resources/fmu.json` (absent: the lander).
    pub fn name(self) -> &'static str {
        match self {
            FmuKind::Lander => "lander",
            FmuKind::Effector => "effector",
        }
    }
}

/// One variable of the FMU.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    /// Its structured name.
    pub name: String,
    /// Its value reference.
    pub reference: u32,
    /// What it is.
    pub kind: Kind,
    /// Its description, with its unit.
    pub description: String,
    /// Its start value (inputs and parameters).
    pub start: f64,
}

impl Variable {
    /// `input`, `output` or `parameter`.
    pub fn causality(&self) -> &'static str {
        match self.kind {
            Kind::Thrust | Kind::Torque(_) | Kind::Kinematic(_) => "input",
            Kind::Parameter(..) | Kind::Term(_) => "parameter",
            _ => "output",
        }
    }
}

/// The FMU's variables for a system, in value-reference order.
pub fn variables(system: &System, fmu: FmuKind) -> Vec<Variable> {
    let mut list = List(Vec::new());
    outputs(system, fmu, &mut list);
    inputs(system, fmu, &mut list);
    parameters(system, &mut list);
    list.0
}

/// The variables in the making: each pushed takes the next value reference.
struct List(Vec<Variable>);

impl List {
    fn push(&mut self, name: String, kind: Kind, description: String, start: f64) {
        let reference = self.0.len() as u32;
        self.0.push(Variable {
            name,
            reference,
            kind,
            description,
            start,
        });
    }
}

/// The outputs: the lander's vehicle state (an effector FMU has none: the host integrates the
/// vehicle), and per mode its lateral motion and its load.
fn outputs(system: &System, fmu: FmuKind, list: &mut List) {
    let vehicle = [
        ("position", 0, 3, "position of O, inertial (m)"),
        ("velocity", 3, 3, "velocity of O, inertial (m/s)"),
        (
            "attitude",
            6,
            4,
            "attitude quaternion [w, x, y, z], body to inertial",
        ),
        ("rates", 10, 3, "body rates (rad/s, B)"),
    ];
    let vehicle = if fmu == FmuKind::Lander {
        &vehicle[..]
    } else {
        &[]
    };
    for &(name, first, count, what) in vehicle {
        for i in 0..count {
            list.push(
                format!("{name}[{i}]"),
                Kind::Vehicle(first + i),
                what.into(),
                0.0,
            );
        }
    }
    for j in 0..system.modes.len() {
        for (i, what) in ["y", "z"].iter().enumerate() {
            list.push(
                format!("slosh[{j}].displacement[{i}]"),
                Kind::Motion(j, i),
                format!("mode {j}: lateral displacement {what} (m, B)"),
                0.0,
            );
        }
        for (i, what) in ["y", "z"].iter().enumerate() {
            list.push(
                format!("slosh[{j}].velocity[{i}]"),
                Kind::Motion(j, 2 + i),
                format!("mode {j}: lateral velocity {what} (m/s, B)"),
                0.0,
            );
        }
        for i in 0..3 {
            list.push(
                format!("slosh[{j}].force[{i}]"),
                Kind::Load(j, i),
                format!("mode {j}: force on the vehicle (N, B)"),
                0.0,
            );
        }
        for i in 0..3 {
            list.push(
                format!("slosh[{j}].moment[{i}]"),
                Kind::Load(j, 3 + i),
                format!("mode {j}: moment on the vehicle about O (N·m, B)"),
                0.0,
            );
        }
    }
}

/// The inputs: the lander's added thrust and torque, or the effector's kinematics.
fn inputs(system: &System, fmu: FmuKind, list: &mut List) {
    if fmu == FmuKind::Lander {
        list.push(
            "thrust".into(),
            Kind::Thrust,
            "added to the scenario's thrust magnitude (N)".into(),
            0.0,
        );
        for i in 0..3 {
            list.push(
                format!("torque[{i}]"),
                Kind::Torque(i),
                "added to the scenario's torque (N·m, B)".into(),
                0.0,
            );
        }
    } else {
        let inputs = [
            ("acceleration", "acceleration of O, B (m/s²)", [0.0; 3]),
            ("omega_dot", "angular acceleration, B (rad/s²)", [0.0; 3]),
            ("omega", "angular velocity, B (rad/s)", [0.0; 3]),
            ("gravity", "gravity, B (m/s²)", system.gravity.into()),
            (
                "cg",
                "the rigid vehicle's centre of mass from O, B (m)",
                system.cg.into(),
            ),
        ];
        for (k, (name, what, start)) in inputs.iter().enumerate() {
            for (i, v) in start.iter().enumerate() {
                list.push(
                    format!("{name}[{i}]"),
                    Kind::Kinematic(3 * k + i),
                    (*what).into(),
                    *v,
                );
            }
        }
    }
}

/// The parameters: per mode its mass, stiffness or length and damping, and a switch per term.
fn parameters(system: &System, list: &mut List) {
    for (j, m) in system.modes.iter().enumerate() {
        list.push(
            format!("slosh[{j}].mass"),
            Kind::Parameter(j, 0),
            format!("mode {j}: slosh mass (kg)"),
            m.mass,
        );
        let (name, value, what) = match m.analogy {
            Analogy::Msd => ("stiffness", m.stiffness, "spring stiffness (N/m)"),
            Analogy::Pendulum => ("length", m.length, "rod length (m)"),
        };
        list.push(
            format!("slosh[{j}].{name}"),
            Kind::Parameter(j, 1),
            format!("mode {j}: {what}"),
            value,
        );
        list.push(
            format!("slosh[{j}].damping"),
            Kind::Parameter(j, 2),
            format!("mode {j}: damping (N·s/m, or N·m·s/rad for a pendulum)"),
            m.damping,
        );
    }
    for (k, term) in TERMS.iter().enumerate() {
        let on = Term::from_name(term.name).is_some_and(|t| system.terms.contains(t));
        list.push(
            format!("terms.{}", term.name),
            Kind::Term(k),
            format!("term `{}` on", term.name),
            f64::from(u8::from(on)),
        );
    }
}

/// The GUID of an FMU of a scenario text: FNV-1a of the text and the FMU's kind, as a GUID.
pub fn guid(scenario: &str, fmu: FmuKind) -> String {
    let mut h: u128 = 0x6c62272e07bb014262b821756295c58d;
    for b in scenario.bytes().chain(fmu.name().bytes()) {
        h ^= u128::from(b);
        h = h.wrapping_mul(0x0000000001000000000000000000013B);
    }
    let x = format!("{h:032x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &x[0..8],
        &x[8..12],
        &x[12..16],
        &x[16..20],
        &x[20..32]
    )
}

/// Parses and validates a scenario text.
pub fn system_of(text: &str) -> Result<System, String> {
    let scenario = Scenario::from_json(text).map_err(|e| format!("invalid scenario: {e}"))?;
    scenario
        .validate()
        .map_err(|e| format!("invalid scenario: {e}"))
}

/// The model description of a scenario's FMU (`modelDescription.xml`).
pub fn model_description(scenario_text: &str, system: &System, name: &str, fmu: FmuKind) -> String {
    let esc = |s: &str| {
        s.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
            .replace('"', "&quot;")
    };
    let vars = variables(system, fmu);
    let what = match fmu {
        FmuKind::Lander => "The whole lander of a sloshgen scenario: its profiles plus the inputs",
        FmuKind::Effector => {
            "The slosh of a sloshgen scenario's modes: the host gives the vehicle's kinematics, the FMU the loads"
        }
    };
    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    x.push_str(&format!(
        "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"{}\" guid=\"{}\" description=\"{what}\" generationTool=\"sloshgen {}\" variableNamingConvention=\"structured\" numberOfEventIndicators=\"0\">\n",
        esc(name),
        guid(scenario_text, fmu),
        env!("CARGO_PKG_VERSION")
    ));
    x.push_str("  <CoSimulation modelIdentifier=\"slosh\" canHandleVariableCommunicationStepSize=\"true\" canNotUseMemoryManagementFunctions=\"true\"/>\n");
    x.push_str(&format!(
        "  <DefaultExperiment startTime=\"0\" stopTime=\"{}\" stepSize=\"{}\"/>\n",
        system.duration, system.output_interval
    ));
    x.push_str("  <ModelVariables>\n");
    for v in &vars {
        let (attrs, element) = match v.kind {
            Kind::Thrust | Kind::Torque(_) | Kind::Kinematic(_) => (
                "causality=\"input\" variability=\"continuous\"".to_string(),
                format!("<Real start=\"{:e}\"/>", v.start),
            ),
            Kind::Parameter(..) => (
                "causality=\"parameter\" variability=\"fixed\" initial=\"exact\"".to_string(),
                format!("<Real start=\"{:e}\"/>", v.start),
            ),
            Kind::Term(_) => (
                "causality=\"parameter\" variability=\"fixed\" initial=\"exact\"".to_string(),
                format!(
                    "<Boolean start=\"{}\"/>",
                    if v.start != 0.0 { "true" } else { "false" }
                ),
            ),
            _ => (
                "causality=\"output\" variability=\"continuous\" initial=\"calculated\""
                    .to_string(),
                "<Real/>".to_string(),
            ),
        };
        x.push_str(&format!(
            "    <ScalarVariable name=\"{}\" valueReference=\"{}\" description=\"{}\" {attrs}>{element}</ScalarVariable>\n",
            esc(&v.name),
            v.reference,
            esc(&v.description)
        ));
    }
    x.push_str("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n");
    for v in vars.iter().filter(|v| v.causality() == "output") {
        x.push_str(&format!("      <Unknown index=\"{}\"/>\n", v.reference + 1));
    }
    x.push_str("    </Outputs>\n    <InitialUnknowns>\n");
    for v in vars.iter().filter(|v| v.causality() == "output") {
        x.push_str(&format!("      <Unknown index=\"{}\"/>\n", v.reference + 1));
    }
    x.push_str("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
    x
}
