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
//!
//! **The order of calls** is FMI 2.0's ([`state`]): a call out of order answers `fmi2Error`
//! naming the call and the state; a call that fails leaves the instance in the error state,
//! from which only reading, `fmi2Reset` and `fmi2FreeInstance` are allowed.
//!
//! **Cancelling a step.** `fmi2CancelStep`, called from another thread while `fmi2DoStep` runs,
//! stops the step within one internal step: `fmi2DoStep` answers `fmi2Error`, the model as it
//! was before the step, and the instance is in `StepCanceled` (read, reset or free). FMI 2.0
//! defines the call for asynchronous steps, which this FMU does not make; a host's watchdog is
//! what it serves here.

mod effector_run;
mod instance;
pub mod state;

pub use effector_run::EFFECTOR_STEP;
use effector_run::StepError;
pub use eom_core::solve::fmu::{
    FmuKind, Kind, Variable, guid, model_description, system_of, variables,
};
use instance::Instance;
use state::{Call, State};
use std::cell::UnsafeCell;
use std::ffi::{CStr, CString, c_char, c_int, c_uint, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, Ordering};

type Status = c_int;
const OK: Status = 0;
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

/// What a component pointer points to: the instance, which one call at a time uses, and what
/// another thread may touch while a call runs (the host's logger, and a running step's cancel).
pub struct Component {
    name: CString,
    logger: Option<Logger>,
    environment: *mut c_void,
    /// Whether `fmi2DoStep` is running.
    stepping: AtomicBool,
    /// Raised by `fmi2CancelStep` while `fmi2DoStep` runs; lowered as a step starts.
    cancel: AtomicBool,
    instance: UnsafeCell<Instance>,
}

impl Component {
    fn new(name: CString, logger: Option<Logger>, environment: *mut c_void, i: Instance) -> Self {
        Component {
            name,
            logger,
            environment,
            stepping: AtomicBool::new(false),
            cancel: AtomicBool::new(false),
            instance: UnsafeCell::new(i),
        }
    }

    fn log(&self, status: Status, message: &str) {
        log_to(self.logger, self.environment, &self.name, status, message);
    }
}

/// Why a call failed, and the state it leaves the instance in.
struct Failure {
    message: String,
    to: State,
}

impl From<String> for Failure {
    fn from(message: String) -> Self {
        Failure {
            message,
            to: State::Error,
        }
    }
}

/// Runs `f` on the instance if `call` is allowed in its state: a call out of order is
/// `fmi2Error` (logged, the state kept), a failure `fmi2Error` (logged, the state `f` names,
/// the error state unless it says otherwise), a panic `fmi2Fatal`.
///
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate` (not yet freed), used by no other
/// call but `fmi2CancelStep` while this one runs (FMI 2.0: a component is not used from two
/// threads at once).
unsafe fn with(
    c: *mut c_void,
    name: &str,
    call: Call,
    f: impl FnOnce(&mut Instance, &Component) -> Result<Status, Failure>,
) -> Status {
    // SAFETY: the caller's promise; null is None.
    let Some(component) = (unsafe { c.cast::<Component>().as_ref() }) else {
        return ERROR;
    };
    // SAFETY: no other call uses the instance while this one runs (the caller's promise);
    // `fmi2CancelStep` touches only the component's atomics, outside the cell.
    let inst = unsafe { &mut *component.instance.get() };
    if !call.allowed_in(inst.state) {
        let state = inst.state;
        component.log(
            ERROR,
            &format!(
                "{name} is not allowed in state {state:?} (FMI 2.0 §4.2.4): {}",
                call.hint(state)
            ),
        );
        return ERROR;
    }
    match catch_unwind(AssertUnwindSafe(|| f(&mut *inst, component))) {
        Ok(Ok(s)) => s,
        Ok(Err(Failure { message, to })) => {
            inst.state = to;
            component.log(ERROR, &format!("{name}: {message}"));
            ERROR
        }
        Err(_) => {
            inst.state = State::Fatal;
            FATAL
        }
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
            Ok((system, fmu)) => Box::into_raw(Box::new(Component::new(
                name,
                logger,
                environment,
                Instance::new(system, fmu),
            )))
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
        drop(unsafe { Box::from_raw(c.cast::<Component>()) });
    }
}

/// `fmi2SetDebugLogging` (the logger is always used for errors).
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// every other pointer is null or holds what FMI 2.0 says it holds.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: *mut c_void,
    _on: c_int,
    _n: usize,
    _categories: *const *const c_char,
) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe { with(c, "fmi2SetDebugLogging", Call::Other, |_, _| Ok(OK)) }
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
        with(c, "fmi2SetupExperiment", Call::SetupExperiment, |_, _| {
            if start != 0.0 {
                return Err(format!("the scenario starts at t = 0, not {start}").into());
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
    unsafe {
        with(
            c,
            "fmi2EnterInitializationMode",
            Call::EnterInitializationMode,
            |inst, _| {
                inst.state = State::Initialization;
                Ok(OK)
            },
        )
    }
}

/// `fmi2ExitInitializationMode`: the parameters are fixed from here.
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// every other pointer is null or holds what FMI 2.0 says it holds.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: *mut c_void) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe {
        with(
            c,
            "fmi2ExitInitializationMode",
            Call::ExitInitializationMode,
            |inst, _| {
                inst.initialize()?;
                inst.state = State::StepComplete;
                Ok(OK)
            },
        )
    }
}

/// `fmi2Terminate`.
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// every other pointer is null or holds what FMI 2.0 says it holds.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: *mut c_void) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe {
        with(c, "fmi2Terminate", Call::Terminate, |inst, _| {
            inst.state = State::Terminated;
            Ok(OK)
        })
    }
}

/// `fmi2Reset`: as `fmi2Instantiate` made it, every variable at its start value.
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile;
/// every other pointer is null or holds what FMI 2.0 says it holds.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: *mut c_void) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe {
        with(c, "fmi2Reset", Call::Reset, |inst, _| {
            inst.reset();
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
        with(c, "fmi2GetReal", Call::Get, |inst, _| {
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
        with(c, "fmi2SetReal", Call::Set, |inst, _| {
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
        with(c, "fmi2GetBoolean", Call::Get, |inst, _| {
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
        with(c, "fmi2SetBoolean", Call::Set, |inst, _| {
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
        with(c, "fmi2GetInteger", Call::Get, |_, _| {
            if n == 0 {
                Ok(OK)
            } else {
                Err(String::from("this FMU has no Integer variables").into())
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
        with(c, "fmi2SetInteger", Call::Set, |_, _| {
            if n == 0 {
                Ok(OK)
            } else {
                Err(String::from("this FMU has no Integer variables").into())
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
        with(c, "fmi2GetString", Call::Get, |_, _| {
            if n == 0 {
                Ok(OK)
            } else {
                Err(String::from("this FMU has no String variables").into())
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
        with(c, "fmi2SetString", Call::Set, |_, _| {
            if n == 0 {
                Ok(OK)
            } else {
                Err(String::from("this FMU has no String variables").into())
            }
        })
    }
}

/// `fmi2DoStep`: integrates from `t` (the model's time) by `h`. A step that does not finish
/// (refused, cancelled, failed) leaves the model as it was.
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, used by no other call meanwhile
/// but `fmi2CancelStep`; every other pointer is null or holds what FMI 2.0 says it holds.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: *mut c_void,
    t: f64,
    h: f64,
    _no_set_state_prior: c_int,
) -> Status {
    // SAFETY: the caller's promise (this function's).
    unsafe {
        with(c, "fmi2DoStep", Call::DoStep, |inst, component| {
            if !(h.is_finite() && h > 0.0) {
                return Err(format!("a communication step must be > 0 s, found {h}").into());
            }
            let now = inst.time()?;
            if (now - t).abs() > 1e-9 * t.abs().max(1.0) {
                return Err(
                    format!("the model is at t = {now} s, asked to step from {t} s").into(),
                );
            }
            component.cancel.store(false, Ordering::SeqCst);
            component.stepping.store(true, Ordering::SeqCst);
            inst.state = State::StepInProgress;
            let outcome = inst.step(h, &component.cancel);
            component.stepping.store(false, Ordering::SeqCst);
            inst.state = State::StepComplete;
            match outcome {
                Ok(()) => Ok(OK),
                Err(StepError::Cancelled(at)) => Err(Failure {
                    message: format!(
                        "cancelled by fmi2CancelStep at t = {at} s; the model is as it was at t = {now} s"
                    ),
                    to: State::StepCanceled,
                }),
                Err(StepError::Failed(message)) => Err(message.into()),
            }
        })
    }
}

/// `fmi2CancelStep`: from another thread while `fmi2DoStep` runs, stops the step (the module's
/// documentation); with no step running, `fmi2Error`.
/// # Safety
/// `c` is null or a live component from `fmi2Instantiate`, not freed during the call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2CancelStep(c: *mut c_void) -> Status {
    // SAFETY: the caller's promise; only the component's atomics and its logger are touched,
    // never the instance a running step uses.
    let Some(component) = (unsafe { c.cast::<Component>().as_ref() }) else {
        return ERROR;
    };
    if component.stepping.load(Ordering::SeqCst) {
        component.cancel.store(true, Ordering::SeqCst);
        OK
    } else {
        component.log(
            ERROR,
            "fmi2CancelStep is not allowed with no step in progress (FMI 2.0 §4.2.4)",
        );
        ERROR
    }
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
            unsafe {
                with(c, stringify!($name), Call::Other, |_, _| {
                    Err(String::from("not offered by this FMU").into())
                })
            }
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

    /// A component of the bundled lander (its integrator replaced by `integrator`, if given),
    /// as fmi2Instantiate makes one.
    fn component(integrator: Option<&str>) -> *mut c_void {
        let mut doc: serde_json::Value =
            serde_json::from_str(eom_core::bundled::LANDER_PITCHOVER).unwrap();
        if let Some(i) = integrator {
            doc["integrator"] = serde_json::from_str(i).unwrap();
        }
        let system = system_of(&doc.to_string()).expect("the bundled lander");
        let instance = Instance::new(system, FmuKind::Lander);
        Box::into_raw(Box::new(Component::new(
            CString::new("test").unwrap(),
            None,
            std::ptr::null_mut(),
            instance,
        )))
        .cast()
    }

    /// The value reference of the variable named `name` in the bundled lander's FMU.
    fn reference(name: &str) -> c_uint {
        let system = system_of(eom_core::bundled::LANDER_PITCHOVER).unwrap();
        variables(&system, FmuKind::Lander)
            .iter()
            .find(|v| v.name == name)
            .unwrap_or_else(|| panic!("no variable {name}"))
            .reference
    }

    /// # Safety
    /// `c` is a live component.
    unsafe fn get(c: *mut c_void, name: &str) -> Result<f64, Status> {
        let (vr, mut v) = (reference(name), 0.0);
        // SAFETY: one reference, one value (and the caller's promise).
        match unsafe { fmi2GetReal(c, &vr, 1, &mut v) } {
            OK => Ok(v),
            s => Err(s),
        }
    }

    /// # Safety
    /// `c` is a live component.
    unsafe fn set(c: *mut c_void, name: &str, v: f64) -> Status {
        let vr = reference(name);
        // SAFETY: one reference, one value (and the caller's promise).
        unsafe { fmi2SetReal(c, &vr, 1, &v) }
    }

    /// # Safety
    /// `c` is a live component.
    unsafe fn state(c: *mut c_void) -> State {
        // SAFETY: no call runs on `c` meanwhile (the caller's promise).
        unsafe { (*(*c.cast::<Component>()).instance.get()).state }
    }

    /// Every entry point runs through `with`: a panic inside is `fmi2Fatal` (never an unwind
    /// into the host) and leaves only `fmi2FreeInstance`, an error `fmi2Error`, a null
    /// component `fmi2Error`; the component outlives a fatal call so that the host can free it.
    #[test]
    fn a_panic_inside_a_call_is_fmi2_fatal_and_an_error_fmi2_error() {
        let c = component(None);
        // SAFETY: `c` is a live component made above, used by this thread alone.
        unsafe {
            assert_eq!(with(c, "t", Call::Other, |_, _| Ok(OK)), OK);
            let bad = with(c, "t", Call::Other, |_, _| Err(String::from("bad").into()));
            assert_eq!((bad, state(c)), (ERROR, State::Error));
            assert_eq!(fmi2Reset(c), OK);
            assert_eq!(state(c), State::Instantiated);
            assert_eq!(with(c, "t", Call::Other, |_, _| panic!("a bug")), FATAL);
            assert_eq!((fmi2Reset(c), state(c)), (ERROR, State::Fatal));
            assert_eq!(
                with(std::ptr::null_mut(), "t", Call::Other, |_, _| Ok(OK)),
                ERROR
            );
            fmi2FreeInstance(c);
        }
    }

    /// FMI 2.0's order of calls: no step before initialization or after termination; no read
    /// before initialization mode; a parameter set during initialization acts although an
    /// output was read before it (reading froze the parameters, and the later set failed with
    /// a message that read backwards); after initialization a parameter is refused, and the
    /// failed call leaves the error state, from which `fmi2Reset` starts again at the start
    /// values.
    #[test]
    #[cfg_attr(
        miri,
        ignore = "seconds of integration and a wall-clock bound: run natively by the test stage"
    )]
    fn calls_follow_the_fmi_state_machine() {
        let [c, fresh, plain] = [(); 3].map(|_| component(None));
        let motion = "slosh[0].displacement[1]";
        // SAFETY: live components made above, used by this thread alone.
        unsafe {
            assert_eq!(fmi2DoStep(c, 0.0, 0.1, 1), ERROR);
            assert_eq!(get(c, motion), Err(ERROR));
            assert_eq!(state(c), State::Instantiated);
            for x in [c, fresh, plain] {
                assert_eq!(set(x, "torque[1]", 3000.0), OK);
            }
            assert_eq!(fmi2EnterInitializationMode(c), OK);
            get(c, motion).expect("outputs are read in initialization mode");
            assert_eq!(set(c, "slosh[0].mass", 900.0), OK);
            assert_eq!(fmi2ExitInitializationMode(c), OK);
            assert_eq!(get(c, "slosh[0].mass"), Ok(900.0));
            // The run is the heavier mode's: that of a component given 900 kg at once, not
            // that of the scenario's mass.
            assert_eq!(set(fresh, "slosh[0].mass", 900.0), OK);
            for x in [fresh, plain] {
                assert_eq!(fmi2EnterInitializationMode(x), OK);
                assert_eq!(fmi2ExitInitializationMode(x), OK);
            }
            for x in [c, fresh, plain] {
                assert_eq!(fmi2DoStep(x, 0.0, 0.1, 1), OK);
            }
            assert_eq!(get(c, motion), get(fresh, motion));
            assert_ne!(get(c, motion), get(plain, motion));
            fmi2FreeInstance(plain);

            assert_eq!(
                set(c, "torque[1]", 50.0),
                OK,
                "inputs are set between steps"
            );
            assert_eq!(fmi2Terminate(c), OK);
            assert_eq!(fmi2DoStep(c, 0.1, 0.1, 1), ERROR);
            assert_eq!(set(c, "torque[1]", 0.0), ERROR);
            assert!(get(c, "rates[1]").is_ok(), "the final values are read");
            assert_eq!(state(c), State::Terminated);

            assert_eq!(fmi2Reset(c), OK);
            assert_eq!(fmi2EnterInitializationMode(c), OK);
            assert_eq!(fmi2ExitInitializationMode(c), OK);
            let start = component(None);
            assert_eq!(fmi2EnterInitializationMode(start), OK);
            let mass = get(c, "slosh[0].mass").unwrap();
            assert_eq!(Ok(mass), get(start, "slosh[0].mass"));
            assert_ne!(
                mass, 900.0,
                "fmi2Reset sets the parameters back to their start values"
            );
            fmi2FreeInstance(start);
            assert_eq!(set(c, "slosh[0].mass", 800.0), ERROR);
            assert_eq!(state(c), State::Error);
            assert_eq!(fmi2DoStep(c, 0.0, 0.1, 1), ERROR);
            fmi2FreeInstance(c);
            fmi2FreeInstance(fresh);
        }
    }

    /// `fmi2CancelStep` from another thread stops a running `fmi2DoStep` of seconds within a
    /// fraction of one, the model as it was (outputs unchanged) and the instance cancelled;
    /// with no step running it is refused.
    #[test]
    #[cfg_attr(
        miri,
        ignore = "seconds of integration and a wall-clock bound: run natively by the test stage"
    )]
    fn a_step_is_cancelled_from_another_thread() {
        let c = component(Some(r#"{"method": "rk4", "step": 1e-5}"#));
        // SAFETY: a live component made above; the other thread calls only fmi2CancelStep.
        unsafe {
            assert_eq!(fmi2CancelStep(c), ERROR);
            assert_eq!(fmi2EnterInitializationMode(c), OK);
            assert_eq!(fmi2ExitInitializationMode(c), OK);
            assert_eq!(fmi2DoStep(c, 0.0, 0.01, 1), OK);
            let before = get(c, "rates[1]").unwrap();
            let address = c as usize;
            let started = std::time::Instant::now();
            let watchdog = std::thread::spawn(move || {
                std::thread::sleep(std::time::Duration::from_millis(100));
                // The component lives until the step has returned and this thread has been
                // joined; fmi2CancelStep touches only its atomics.
                fmi2CancelStep(address as *mut c_void)
            });
            // 10⁶ RK4 steps: many seconds.
            let status = fmi2DoStep(c, 0.01, 10.0, 1);
            let took = started.elapsed();
            assert_eq!(watchdog.join().unwrap(), OK);
            assert_eq!((status, state(c)), (ERROR, State::StepCanceled));
            assert!(took < std::time::Duration::from_secs(1), "{took:?}");
            assert_eq!(get(c, "rates[1]"), Ok(before));
            assert_eq!(fmi2DoStep(c, 0.01, 0.01, 1), ERROR);
            assert_eq!(fmi2Reset(c), OK);
            fmi2FreeInstance(c);
        }
    }
}
