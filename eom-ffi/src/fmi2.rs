//! FMI 2.0 Co-Simulation: the whole lander of a scenario as an FMU (`slosh fmu`).
//!
//! **Why FMI 2.0.** Every host this project's users name imports it (Simulink, Dymola,
//! OpenModelica, fmpy, the co-simulation masters of 6-DOF codes), while FMI 3.0 import is still
//! missing or partial in several of them; Co-Simulation because the model brings its own
//! integrator (the host only sets inputs and steps).
//!
//! **The FMU.** `resources/scenario.json` is the scenario; the library reads it in
//! `fmi2Instantiate` (the GUID of `modelDescription.xml` is a hash of it, checked, so a model
//! description and a scenario that do not belong together are refused). Variables
//! ([`variables`], the same list `slosh fmu` writes into the model description):
//!
//! - inputs `thrust` (N) and `torque[0..2]` (B, N·m), added to the scenario's profiles (zero by
//!   default: nothing connected is `slosh simulate`);
//! - outputs the result document's quantities: `position[i]`, `velocity[i]`, `attitude[i]`,
//!   `rates[i]`, per mode `slosh[j].displacement[i]`, `slosh[j].velocity[i]`,
//!   `slosh[j].force[i]`, `slosh[j].moment[i]`;
//! - parameters, set before initialization: per mode `slosh[j].mass`, `slosh[j].stiffness`
//!   (MSD) or `slosh[j].length` (pendulum), `slosh[j].damping`, and a Boolean per term
//!   `terms.<name>` (the ablation switches).
//!
//! `fmi2DoStep` integrates by the communication step with the scenario's method (the stepper's
//! `step`). Model Exchange, FMU state get/set and directional derivatives are not offered (their
//! calls answer `fmi2Error`).

use eom_core::document::scenario::Scenario;
use eom_core::eom::slosh::{Analogy, TERMS, Term};
use eom_core::model::dynamics::lateral;
use eom_core::model::system::System;
use eom_core::solve::stepper::{HostInputs, Stepper};
use std::ffi::{CStr, c_char, c_int, c_uint, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

type Status = c_int;
const OK: Status = 0;
const WARNING: Status = 1;
const ERROR: Status = 3;
const FATAL: Status = 4;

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
    let mut out = Vec::new();
    let mut push = |name: String, kind: Kind, description: String, start: f64| {
        let reference = out.len() as u32;
        out.push(Variable {
            name,
            reference,
            kind,
            description,
            start,
        });
    };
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
    for (name, first, count, what) in vehicle {
        for i in 0..count {
            push(
                format!("{name}[{i}]"),
                Kind::Vehicle(first + i),
                what.into(),
                0.0,
            );
        }
    }
    for j in 0..system.modes.len() {
        for (i, what) in ["y", "z"].iter().enumerate() {
            push(
                format!("slosh[{j}].displacement[{i}]"),
                Kind::Motion(j, i),
                format!("mode {j}: lateral displacement {what} (m, B)"),
                0.0,
            );
        }
        for (i, what) in ["y", "z"].iter().enumerate() {
            push(
                format!("slosh[{j}].velocity[{i}]"),
                Kind::Motion(j, 2 + i),
                format!("mode {j}: lateral velocity {what} (m/s, B)"),
                0.0,
            );
        }
        for i in 0..3 {
            push(
                format!("slosh[{j}].force[{i}]"),
                Kind::Load(j, i),
                format!("mode {j}: force on the vehicle (N, B)"),
                0.0,
            );
        }
        for i in 0..3 {
            push(
                format!("slosh[{j}].moment[{i}]"),
                Kind::Load(j, 3 + i),
                format!("mode {j}: moment on the vehicle about O (N·m, B)"),
                0.0,
            );
        }
    }
    if fmu == FmuKind::Lander {
        push(
            "thrust".into(),
            Kind::Thrust,
            "added to the scenario's thrust magnitude (N)".into(),
            0.0,
        );
        for i in 0..3 {
            push(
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
                push(
                    format!("{name}[{i}]"),
                    Kind::Kinematic(3 * k + i),
                    (*what).into(),
                    *v,
                );
            }
        }
    }
    for (j, m) in system.modes.iter().enumerate() {
        push(
            format!("slosh[{j}].mass"),
            Kind::Parameter(j, 0),
            format!("mode {j}: slosh mass (kg)"),
            m.mass,
        );
        let (name, value, what) = match m.analogy {
            Analogy::Msd => ("stiffness", m.stiffness, "spring stiffness (N/m)"),
            Analogy::Pendulum => ("length", m.length, "rod length (m)"),
        };
        push(
            format!("slosh[{j}].{name}"),
            Kind::Parameter(j, 1),
            format!("mode {j}: {what}"),
            value,
        );
        push(
            format!("slosh[{j}].damping"),
            Kind::Parameter(j, 2),
            format!("mode {j}: damping (N·s/m, or N·m·s/rad for a pendulum)"),
            m.damping,
        );
    }
    for (k, term) in TERMS.iter().enumerate() {
        let on = Term::from_name(term.name).is_some_and(|t| system.terms.contains(t));
        push(
            format!("terms.{}", term.name),
            Kind::Term(k),
            format!("term `{}` on", term.name),
            f64::from(u8::from(on)),
        );
    }
    out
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

/// The logger a host gives (`fmi2CallbackLogger`).
type Logger =
    unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char, ...);

/// The host's callbacks (`fmi2CallbackFunctions`).
#[repr(C)]
pub struct Callbacks {
    logger: Option<Logger>,
    allocate: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    free: Option<unsafe extern "C" fn(*mut c_void)>,
    step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    environment: *mut c_void,
}

/// One FMU instance.
pub struct Instance {
    name: std::ffi::CString,
    logger: Option<Logger>,
    environment: *mut c_void,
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

/// The slosh an effector FMU integrates.
struct EffectorRun {
    effector: eom_core::model::effector::SloshEffector,
    state: Vec<f64>,
    t: f64,
    loads: Vec<eom_core::model::dynamics::SloshLoad>,
    /// RK4's start, stages and argument, sized once.
    scratch: [Vec<f64>; 6],
}

/// Longest internal RK4 step of an effector FMU (s): a communication step is cut into steps
/// no longer than this.
pub const EFFECTOR_STEP: f64 = 1e-3;

impl EffectorRun {
    fn new(system: &System) -> Self {
        let effector = eom_core::model::effector::SloshEffector::new(system);
        let n = effector.state_len();
        EffectorRun {
            scratch: std::array::from_fn(|_| vec![0.0; n]),
            state: effector.initial_state(),
            loads: vec![eom_core::model::dynamics::SloshLoad::ZERO; system.modes.len()],
            effector,
            t: 0.0,
        }
    }

    fn split(
        k: &[f64; 15],
    ) -> (
        eom_core::model::effector::Kinematics,
        nalgebra::SVector<f64, 6>,
    ) {
        let v = |i: usize| nalgebra::Vector3::new(k[i], k[i + 1], k[i + 2]);
        (
            eom_core::model::effector::Kinematics {
                omega: v(6),
                gravity: v(9),
                cg: v(12),
            },
            nalgebra::SVector::<f64, 6>::from([k[0], k[1], k[2], k[3], k[4], k[5]]),
        )
    }

    /// Integrates by `h` with RK4 in steps of at most [`EFFECTOR_STEP`], the kinematics held.
    fn step(&mut self, k: &[f64; 15], h: f64) -> Result<(), String> {
        let steps = (h / EFFECTOR_STEP).ceil().max(1.0) as usize;
        let dt = h / steps as f64;
        let n = self.state.len();
        let t0 = self.t;
        let EffectorRun {
            effector,
            state,
            scratch,
            ..
        } = self;
        let [x, k1, k2, k3, k4, tmp] = scratch;
        let f = |effector: &mut eom_core::model::effector::SloshEffector,
                 at: &[f64],
                 out: &mut [f64]| { derivative(effector, k, at, out) };
        for step in 0..steps {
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
        self.t += h;
        Ok(())
    }

    /// The loads now, under the held kinematics.
    fn loads(&mut self, k: &[f64; 15]) -> Result<&[eom_core::model::dynamics::SloshLoad], String> {
        self.effector.set_time(self.t);
        let (kin, u) = Self::split(k);
        let (mut s, mut f) = (
            nalgebra::SMatrix::<f64, 6, 6>::zeros(),
            nalgebra::SVector::<f64, 6>::zeros(),
        );
        self.effector
            .condense(&kin, &self.state, &mut s, &mut f)
            .map_err(|e| e.to_string())?;
        self.effector.loads(&u, &mut self.loads);
        Ok(&self.loads)
    }
}

/// The slosh state derivative at `state` under the held kinematics `k`.
fn derivative(
    effector: &mut eom_core::model::effector::SloshEffector,
    k: &[f64; 15],
    state: &[f64],
    out: &mut [f64],
) -> Result<(), String> {
    let (kin, u) = EffectorRun::split(k);
    let (mut s, mut f) = (
        nalgebra::SMatrix::<f64, 6, 6>::zeros(),
        nalgebra::SVector::<f64, 6>::zeros(),
    );
    effector
        .condense(&kin, state, &mut s, &mut f)
        .map_err(|e| e.to_string())?;
    effector.derivative(&u, out);
    Ok(())
}

/// Logs through the host's logger, if it gave one.
fn log_to(
    logger: Option<Logger>,
    environment: *mut c_void,
    name: &CStr,
    status: Status,
    message: &str,
) {
    if let Some(logger) = logger {
        let text = std::ffi::CString::new(message.replace('\0', " ")).unwrap_or_default();
        // SAFETY: the host's logger, called with its own environment, the instance name and a
        // "%s" format with one NUL-terminated string, as FMI 2.0 defines it.
        unsafe {
            logger(
                environment,
                name.as_ptr(),
                status,
                c"sloshgen".as_ptr(),
                c"%s".as_ptr(),
                text.as_ptr(),
            )
        };
    }
}

impl Instance {
    fn log(&self, status: Status, message: &str) {
        log_to(self.logger, self.environment, &self.name, status, message);
    }

    fn effector(&mut self) -> Result<&mut EffectorRun, String> {
        if self.effector.is_none() {
            self.effector = Some(EffectorRun::new(&self.system));
        }
        Ok(self.effector.as_mut().expect("just made"))
    }

    /// Whether initialization has ended (the model made).
    fn started(&self) -> bool {
        self.stepper.is_some() || self.effector.is_some()
    }

    fn stepper(&mut self) -> Result<&mut Stepper, String> {
        if self.stepper.is_none() {
            let mut s = Stepper::new(self.system.clone()).map_err(|e| e.to_string())?;
            s.set_inputs(self.inputs);
            self.stepper = Some(s);
        }
        Ok(self.stepper.as_mut().expect("just made"))
    }

    fn get(&mut self, vr: u32) -> Result<f64, String> {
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

    fn set(&mut self, vr: u32, value: f64) -> Result<(), String> {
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
            Kind::Parameter(..) | Kind::Term(_) if self.started() => {
                return Err(format!(
                    "{}: a parameter is set before initialization ends",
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
        if let Some(s) = self.stepper.as_mut() {
            s.set_inputs(self.inputs);
        }
        Ok(())
    }
}

/// The instance behind a component pointer.
///
/// # Safety
/// `c` is null or a live pointer from `fmi2Instantiate`.
unsafe fn instance<'a>(c: *mut c_void) -> Option<&'a mut Instance> {
    // SAFETY: the caller's promise; null is None.
    unsafe { c.cast::<Instance>().as_mut() }
}

/// Runs `f` on the instance, turning an error into `fmi2Error` (logged) and a panic into
/// `fmi2Fatal`.
///
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate` (not yet freed), used by no other
/// call while this one runs (FMI 2.0: a component is not used from two threads at once).
unsafe fn with(c: *mut c_void, f: impl FnOnce(&mut Instance) -> Result<Status, String>) -> Status {
    // SAFETY: the caller's promise.
    let Some(inst) = (unsafe { instance(c) }) else {
        return ERROR;
    };
    match catch_unwind(AssertUnwindSafe(|| f(inst))) {
        Ok(Ok(s)) => s,
        Ok(Err(message)) => {
            // SAFETY: the same live component, derived again from the caller's pointer: the
            // closure's borrow of it has ended.
            if let Some(inst) = unsafe { instance(c) } {
                inst.log(ERROR, &message);
            }
            ERROR
        }
        Err(_) => FATAL,
    }
}

/// Reads the scenario of a resource location (`file:///…/resources` or a path), and the FMU's
/// kind (`fmu.json`: `{"kind": "effector"}`; absent: the lander).
fn scenario_text(location: &str) -> Result<(String, FmuKind), String> {
    let path = location
        .strip_prefix("file://")
        .map(|p| p.strip_prefix("localhost").unwrap_or(p))
        .unwrap_or(location);
    let dir = std::path::PathBuf::from(percent_decode(path));
    let file = dir.join("scenario.json");
    let text = std::fs::read_to_string(&file)
        .map_err(|e| format!("cannot read {}: {e}", file.display()))?;
    let kind = match std::fs::read_to_string(dir.join("fmu.json")) {
        Ok(k) if k.contains("\"effector\"") => FmuKind::Effector,
        _ => FmuKind::Lander,
    };
    Ok((text, kind))
}

fn percent_decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%'
            && i + 2 < bytes.len()
            && let Ok(b) = u8::from_str_radix(
                std::str::from_utf8(&bytes[i + 1..i + 3]).unwrap_or("zz"),
                16,
            )
        {
            out.push(b);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Parses and validates a scenario text.
pub fn system_of(text: &str) -> Result<System, String> {
    let scenario = Scenario::from_json(text).map_err(|e| format!("invalid scenario: {e}"))?;
    scenario
        .validate()
        .map_err(|e| format!("invalid scenario: {e}"))
}

/// The text of a C string; empty for null or invalid UTF-8.
///
/// # Safety
/// `p` is null or points to a NUL-terminated string that lives and is not written for `'a`.
unsafe fn cstr<'a>(p: *const c_char) -> &'a str {
    if p.is_null() {
        return "";
    }
    // SAFETY: the caller's promise.
    unsafe { CStr::from_ptr(p) }.to_str().unwrap_or("")
}

/// `fmi2GetTypesPlatform`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate`: Co-Simulation only.
///
/// # Safety
/// As FMI 2.0 defines: NUL-terminated strings, `functions` null or valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resource_location: *const c_char,
    functions: *const Callbacks,
    _visible: c_int,
    _logging_on: c_int,
) -> *mut c_void {
    let made = catch_unwind(|| {
        // SAFETY: null or the host's callbacks, alive for the instance's life (FMI 2.0).
        let callbacks = unsafe { functions.as_ref() };
        // SAFETY: FMI 2.0's strings, NUL-terminated and alive during the call.
        let name = std::ffi::CString::new(unsafe { cstr(instance_name) }).unwrap_or_default();
        let logger = callbacks.and_then(|c| c.logger);
        let environment = callbacks.map_or(std::ptr::null_mut(), |c| c.environment);
        let system = (|| {
            if fmu_type != 1 {
                return Err("this FMU is Co-Simulation only".to_string());
            }
            // SAFETY: as above.
            let (text, fmu) = scenario_text(unsafe { cstr(resource_location) })?;
            // SAFETY: as above.
            let given = unsafe { cstr(guid) };
            if self::guid(&text, fmu) != given {
                return Err("the GUID does not match resources/scenario.json: the model description is of another scenario".into());
            }
            Ok((system_of(&text)?, fmu))
        })();
        match system {
            Ok((system, fmu)) => Box::into_raw(Box::new(Instance {
                name,
                logger,
                environment,
                variables: variables(&system, fmu),
                kinematics: {
                    let mut k = [0.0; 15];
                    k[9..12].copy_from_slice(system.gravity.as_slice());
                    k[12..15].copy_from_slice(system.cg.as_slice());
                    k
                },
                system,
                stepper: None,
                inputs: HostInputs::default(),
                fmu,
                effector: None,
            }))
            .cast::<c_void>(),
            Err(message) => {
                log_to(logger, environment, &name, ERROR, &message);
                std::ptr::null_mut()
            }
        }
    });
    made.unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance`.
///
/// # Safety
/// `c` is null or from `fmi2Instantiate`, not yet freed.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: *mut c_void) {
    if !c.is_null() {
        // SAFETY: from `Box::into_raw` in `fmi2Instantiate`, freed once.
        drop(unsafe { Box::from_raw(c.cast::<Instance>()) });
    }
}

/// `fmi2SetDebugLogging` (the logger is always used for errors).
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// every other pointer is null or holds what FMI 2.0 says it holds.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    _c: *mut c_void,
    _on: c_int,
    _n: usize,
    _categories: *const *const c_char,
) -> Status {
    OK
}

/// `fmi2SetupExperiment`: a start time other than 0 is refused.
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// every other pointer is null or holds what FMI 2.0 says it holds.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: *mut c_void,
    _tolerance_defined: c_int,
    _tolerance: f64,
    start: f64,
    _stop_defined: c_int,
    _stop: f64,
) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe {
        with(c, |_| {
            if start != 0.0 {
                return Err(format!("the scenario starts at t = 0, not {start}"));
            }
            Ok(OK)
        })
    }
}

/// `fmi2EnterInitializationMode`.
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// every other pointer is null or holds what FMI 2.0 says it holds.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: *mut c_void) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe { with(c, |_| Ok(OK)) }
}

/// `fmi2ExitInitializationMode`: the parameters are fixed from here.
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// every other pointer is null or holds what FMI 2.0 says it holds.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: *mut c_void) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe {
        with(c, |inst| match inst.fmu {
            FmuKind::Lander => inst.stepper().map(|_| OK),
            FmuKind::Effector => inst.effector().map(|_| OK),
        })
    }
}

/// `fmi2Terminate`.
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// every other pointer is null or holds what FMI 2.0 says it holds.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: *mut c_void) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe { with(c, |_| Ok(OK)) }
}

/// `fmi2Reset`: back to the scenario's initial state, parameters kept.
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// every other pointer is null or holds what FMI 2.0 says it holds.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: *mut c_void) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe {
        with(c, |inst| {
            inst.stepper = None;
            inst.effector = None;
            inst.inputs = HostInputs::default();
            Ok(OK)
        })
    }
}

/// The value references and the values a get call writes: `n` each (empty for `n = 0`).
///
/// # Safety
/// Each pointer is null or holds `n` entries (FMI 2.0).
unsafe fn written<'a, T>(
    vr: *const c_uint,
    n: usize,
    value: *mut T,
) -> Result<(&'a [c_uint], &'a mut [T]), String> {
    if n == 0 {
        return Ok((&[], &mut []));
    }
    if vr.is_null() || value.is_null() {
        return Err("null array".into());
    }
    // SAFETY: non-null, `n` entries each (the caller's promise).
    Ok(unsafe {
        (
            std::slice::from_raw_parts(vr, n),
            std::slice::from_raw_parts_mut(value, n),
        )
    })
}

/// The value references and the values a set call reads: `n` each (empty for `n = 0`).
///
/// # Safety
/// Each pointer is null or holds `n` entries (FMI 2.0).
unsafe fn read<'a, T>(
    vr: *const c_uint,
    n: usize,
    value: *const T,
) -> Result<(&'a [c_uint], &'a [T]), String> {
    if n == 0 {
        return Ok((&[], &[]));
    }
    if vr.is_null() || value.is_null() {
        return Err("null array".into());
    }
    // SAFETY: non-null, `n` entries each (the caller's promise).
    Ok(unsafe {
        (
            std::slice::from_raw_parts(vr, n),
            std::slice::from_raw_parts(value, n),
        )
    })
}

/// `fmi2GetReal`.
///
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// `vr` and `value` are null or hold `n` entries each, and do not overlap.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetReal(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    value: *mut f64,
) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe {
        with(c, |inst| {
            // SAFETY: `n` entries each (FMI 2.0).
            let (vr, value) = written(vr, n, value)?;
            for (r, v) in vr.iter().zip(value) {
                *v = inst.get(*r)?;
            }
            Ok(OK)
        })
    }
}

/// `fmi2SetReal`: inputs any time, parameters before initialization ends.
///
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// `vr` and `value` are null or hold `n` entries each, and do not overlap.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetReal(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    value: *const f64,
) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe {
        with(c, |inst| {
            // SAFETY: `n` entries each (FMI 2.0).
            let (vr, value) = read(vr, n, value)?;
            for (r, v) in vr.iter().zip(value) {
                inst.set(*r, *v)?;
            }
            Ok(OK)
        })
    }
}

/// `fmi2GetBoolean`: the term switches.
///
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// `vr` and `value` are null or hold `n` entries each, and do not overlap.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    value: *mut c_int,
) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe {
        with(c, |inst| {
            // SAFETY: `n` entries each (FMI 2.0).
            let (vr, value) = written(vr, n, value)?;
            for (r, v) in vr.iter().zip(value) {
                *v = c_int::from(inst.get(*r)? != 0.0);
            }
            Ok(OK)
        })
    }
}

/// `fmi2SetBoolean`: the term switches, before initialization ends.
///
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// `vr` and `value` are null or hold `n` entries each, and do not overlap.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    value: *const c_int,
) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe {
        with(c, |inst| {
            // SAFETY: `n` entries each (FMI 2.0).
            let (vr, value) = read(vr, n, value)?;
            for (r, v) in vr.iter().zip(value) {
                inst.set(*r, f64::from(u8::from(*v != 0)))?;
            }
            Ok(OK)
        })
    }
}

/// `fmi2GetInteger`, `fmi2SetInteger`, `fmi2GetString`, `fmi2SetString`: this FMU has no such
/// variables.
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// every other pointer is null or holds what FMI 2.0 says it holds.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetInteger(
    c: *mut c_void,
    _vr: *const c_uint,
    n: usize,
    _v: *mut c_int,
) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe {
        with(c, |_| {
            if n == 0 {
                Ok(OK)
            } else {
                Err("this FMU has no Integer variables".into())
            }
        })
    }
}

/// See [`fmi2GetInteger`].
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// every other pointer is null or holds what FMI 2.0 says it holds.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetInteger(
    c: *mut c_void,
    _vr: *const c_uint,
    n: usize,
    _v: *const c_int,
) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe {
        with(c, |_| {
            if n == 0 {
                Ok(OK)
            } else {
                Err("this FMU has no Integer variables".into())
            }
        })
    }
}

/// See [`fmi2GetInteger`].
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// every other pointer is null or holds what FMI 2.0 says it holds.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetString(
    c: *mut c_void,
    _vr: *const c_uint,
    n: usize,
    _v: *mut *const c_char,
) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe {
        with(c, |_| {
            if n == 0 {
                Ok(OK)
            } else {
                Err("this FMU has no String variables".into())
            }
        })
    }
}

/// See [`fmi2GetInteger`].
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// every other pointer is null or holds what FMI 2.0 says it holds.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetString(
    c: *mut c_void,
    _vr: *const c_uint,
    n: usize,
    _v: *const *const c_char,
) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe {
        with(c, |_| {
            if n == 0 {
                Ok(OK)
            } else {
                Err("this FMU has no String variables".into())
            }
        })
    }
}

/// `fmi2DoStep`: integrates from `t` (the model's time) by `h`.
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// every other pointer is null or holds what FMI 2.0 says it holds.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: *mut c_void,
    t: f64,
    h: f64,
    _no_set_state_prior: c_int,
) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe {
        with(c, |inst| {
            if !(h.is_finite() && h > 0.0) {
                return Err(format!("a communication step must be > 0 s, found {h}"));
            }
            let now = match inst.fmu {
                FmuKind::Lander => inst.stepper()?.time(),
                FmuKind::Effector => inst.effector()?.t,
            };
            if (now - t).abs() > 1e-9 * t.abs().max(1.0) {
                return Err(format!(
                    "the model is at t = {now} s, asked to step from {t} s"
                ));
            }
            match inst.fmu {
                FmuKind::Lander => {
                    inst.stepper()?.step(h, None).map_err(|e| e.to_string())?;
                }
                FmuKind::Effector => {
                    let k = inst.kinematics;
                    inst.effector()?.step(&k, h)?;
                }
            }
            Ok(OK)
        })
    }
}

/// `fmi2CancelStep`: steps are synchronous; nothing to cancel.
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// every other pointer is null or holds what FMI 2.0 says it holds.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2CancelStep(c: *mut c_void) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe { with(c, |_| Ok(WARNING)) }
}

macro_rules! refused {
    ($($name:ident ( $($arg:ident : $ty:ty),* );)*) => {$(
        /// Not offered by this FMU: answers `fmi2Error`.
        ///
        /// # Safety
        /// `c` is null or a live component from `fmi2Instantiate`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(c: *mut c_void, $($arg: $ty),*) -> Status {
            $(let _ = $arg;)*
            // SAFETY: the caller's promise.
            unsafe { with(c, |_| Err(concat!(stringify!($name), " is not offered by this FMU").into())) }
        }
    )*};
}

refused! {
    fmi2GetFMUstate(_s: *mut *mut c_void);
    fmi2SetFMUstate(_s: *mut c_void);
    fmi2FreeFMUstate(_s: *mut *mut c_void);
    fmi2SerializedFMUstateSize(_s: *mut c_void, _n: *mut usize);
    fmi2SerializeFMUstate(_s: *mut c_void, _b: *mut c_char, _n: usize);
    fmi2DeSerializeFMUstate(_b: *const c_char, _n: usize, _s: *mut *mut c_void);
    fmi2GetDirectionalDerivative(_u: *const c_uint, _nu: usize, _z: *const c_uint, _nz: usize, _dv: *const f64, _dz: *mut f64);
    fmi2SetRealInputDerivatives(_vr: *const c_uint, _n: usize, _o: *const c_int, _v: *const f64);
    fmi2GetRealOutputDerivatives(_vr: *const c_uint, _n: usize, _o: *const c_int, _v: *mut f64);
    fmi2GetStatus(_k: c_int, _v: *mut c_int);
    fmi2GetRealStatus(_k: c_int, _v: *mut f64);
    fmi2GetIntegerStatus(_k: c_int, _v: *mut c_int);
    fmi2GetBooleanStatus(_k: c_int, _v: *mut c_int);
    fmi2GetStringStatus(_k: c_int, _v: *mut *const c_char);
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
    x.push_str("  <CoSimulation modelIdentifier=\"sloshgen\" canHandleVariableCommunicationStepSize=\"true\" canNotUseMemoryManagementFunctions=\"true\"/>\n");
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A component of the bundled lander, as fmi2Instantiate makes one.
    fn component() -> *mut c_void {
        let system = system_of(eom_core::bundled::LANDER_PITCHOVER).expect("the bundled lander");
        Box::into_raw(Box::new(Instance {
            name: std::ffi::CString::new("test").unwrap(),
            logger: None,
            environment: std::ptr::null_mut(),
            variables: variables(&system, FmuKind::Lander),
            kinematics: [0.0; 15],
            system,
            stepper: None,
            inputs: HostInputs::default(),
            fmu: FmuKind::Lander,
            effector: None,
        }))
        .cast()
    }

    /// Every entry point runs through `with`: a panic inside is `fmi2Fatal` (never an unwind
    /// into the host), an error `fmi2Error`, a null component `fmi2Error`; the component
    /// outlives a fatal call so that the host can still free it.
    #[test]
    fn a_panic_inside_a_call_is_fmi2_fatal_and_an_error_fmi2_error() {
        let c = component();
        // SAFETY: `c` is a live component made above, used by this thread alone.
        unsafe {
            assert_eq!(with(c, |_| panic!("a bug inside the FMU")), FATAL);
            assert_eq!(with(c, |_| Err("a bad value".into())), ERROR);
            assert_eq!(with(c, |_| Ok(OK)), OK);
            assert_eq!(with(std::ptr::null_mut(), |_| Ok(OK)), ERROR);
            fmi2FreeInstance(c);
        }
    }
}
