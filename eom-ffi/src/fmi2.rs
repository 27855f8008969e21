//! FMI 2.0 Co-Simulation: the whole lander of a scenario as an FMU (`slosh fmu`).
//!
//! **The FMU.** `resources/scenario.json` is the scenario; the library reads it in
//! `fmi2Instantiate` (the GUID of `modelDescription.xml` is a hash of it, checked, so a model
//! description and a scenario that do not belong together are refused). The variables, their
//! GUID and the model description are [`eom_core::solve::fmu`]'s (the same list `slosh fmu`
//! writes into the model description); this module serves them to the host.
//!
//! `fmi2DoStep` integrates by the communication step with the scenario's method (the stepper's
//! `step`). Model Exchange, FMU state get/set and directional derivatives are not offered (their
//! calls answer `fmi2Error`).

use eom_core::eom::slosh::{Analogy, TERMS, Term};
use eom_core::model::dynamics::lateral;
use eom_core::model::system::System;
pub use eom_core::solve::fmu::{
    FmuKind, Kind, Variable, guid, model_description, system_of, variables,
};
use eom_core::solve::stepper::{HostInputs, Stepper};
use std::ffi::{CStr, c_char, c_int, c_uint, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

type Status = c_int;
const OK: Status = 0;
const WARNING: Status = 1;
const ERROR: Status = 3;
const FATAL: Status = 4;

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
    /// The scenario's step budget (`integrator.max_steps`): a communication step needing more
    /// RK4 steps is refused before it starts.
    max_steps: u64,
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
            max_steps: system.settings.max_steps,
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
        let needed = (h / EFFECTOR_STEP).ceil().max(1.0);
        if needed > self.max_steps as f64 {
            return Err(format!(
                "a communication step of {h} s takes {needed} RK4 steps of {EFFECTOR_STEP} s, over the scenario's budget of {} (integrator.max_steps): refused before it starts",
                self.max_steps
            ));
        }
        let steps = needed as usize;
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
        self.effector
            .loads(&u, &mut self.loads)
            .map_err(|e| e.to_string())?;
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
    effector.derivative(&u, out).map_err(|e| e.to_string())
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

#[cfg(test)]
mod tests {
    use super::*;

    /// An effector FMU's communication step that needs more RK4 steps than the scenario's
    /// budget is refused before it starts (`doStep(0, 1e6)` ran for about 20 minutes), and the
    /// effector's time and state are as they were; one within the budget runs.
    #[test]
    fn an_effector_step_over_the_budget_is_refused_before_it_starts() {
        let system = system_of(eom_core::bundled::LANDER_PITCHOVER).expect("the bundled lander");
        let mut run = EffectorRun::new(&system);
        let before = run.state.clone();
        let mut k = [0.0; 15];
        k[9] = -1.625;
        let error = run.step(&k, 1e6).expect_err("a billion RK4 steps");
        assert!(error.contains("integrator.max_steps"), "{error}");
        assert_eq!((run.t, &run.state), (0.0, &before));
        run.step(&k, 0.01).expect("ten steps");
        assert!((run.t - 0.01).abs() < 1e-15);
    }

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
