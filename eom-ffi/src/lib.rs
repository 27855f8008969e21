//! # The C ABI of sloshgen
//!
//! For host simulations written in C, C++ or anything that calls C (a 6-DOF code, a Simulink
//! S-function, an FMU): two opaque objects made from a scenario document (docs/model.md, JSON text),
//! and plain arrays of `double` in and out. The header is `include/slosh.h` (cbindgen; a
//! test holds it equal to what this source generates).
//!
//! - **`SloshModel`**: the whole lander of the scenario, stepped by the host
//!   (`slosh_model_step`) with the project's integrator; the host reads its state and each
//!   mode's loads, and may add thrust and torque to the scenario's profiles.
//! - **`SloshEffector`**: the slosh alone, for a host that integrates the vehicle itself
//!   (`eom_core::model::effector`): per host evaluation `slosh_effector_condense` adds every mode's
//!   share `S_j, F_j` to the host's 6×6 system (the implicit form, no algebraic loop), then
//!   `slosh_effector_loads` and `slosh_effector_derivative` at the host's solved accelerations.
//!
//! **Errors.** Every function returns a status (`SLOSH_OK` = 0, or a negative code) or a null
//! pointer, and `slosh_last_error()` gives the message of the calling thread's last failure
//! (field errors of a bad document name the field as a JSON pointer). A null argument, an array
//! of the wrong length, a non-finite input: each an error, never undefined behaviour inside the
//! library. A panic never crosses the boundary: it is caught and reported as `SLOSH_PANIC`.
//!
//! **Conventions.** Vectors are in the body frame B; a 6-vector of vehicle accelerations is
//! `(a_O, ω̇)`; a 6×6 matrix is row-major; a mode's load is six numbers, force (N) then moment
//! about O (N·m).

use eom_core::document::scenario::Scenario;
use eom_core::model::dynamics::SloshLoad;
use eom_core::model::system::System;
use std::cell::RefCell;
use std::ffi::{CStr, CString, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// What every call of the C ABI returns: `SLOSH_OK`, or what went wrong (the message in
/// `slosh_last_error`). A C `enum` of the size of an `int`; the negative values are failures.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(non_camel_case_types)] // the C names, which cbindgen writes as they are
pub enum SloshStatus {
    /// Success.
    SLOSH_OK = 0,
    /// A failure: bad document, bad input, or a model that cannot be evaluated (see
    /// `slosh_last_error`).
    SLOSH_ERROR = -1,
    /// A required pointer argument was null.
    SLOSH_NULL = -2,
    /// An array's length is not the one the object needs.
    SLOSH_LENGTH = -3,
    /// A panic inside the library (a bug), caught at the boundary.
    SLOSH_PANIC = -4,
    /// A step stopped by `slosh_model_cancel`; the model is as it was before the step.
    SLOSH_CANCELLED = -5,
}

pub use SloshStatus::{
    SLOSH_CANCELLED, SLOSH_ERROR, SLOSH_LENGTH, SLOSH_NULL, SLOSH_OK, SLOSH_PANIC,
};

thread_local! {
    static LAST_ERROR: RefCell<Option<CString>> = const { RefCell::new(None) };
}

fn set_error(message: String) {
    let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = Some(text));
}

/// A failure of a call: its status and message.
pub(crate) struct CallError(SloshStatus, String);

impl CallError {
    pub(crate) fn error(message: impl Into<String>) -> Self {
        CallError(SLOSH_ERROR, message.into())
    }
}

/// Runs `f`, catching a panic; records the message of a failure for `slosh_last_error`.
pub(crate) fn guard<T>(failed: T, f: impl FnOnce() -> Result<T, CallError>) -> (T, SloshStatus) {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(v)) => (v, SLOSH_OK),
        Ok(Err(CallError(code, message))) => {
            set_error(message);
            (failed, code)
        }
        Err(_) => {
            set_error("a panic inside sloshgen (a bug; please report it with the document)".into());
            (failed, SLOSH_PANIC)
        }
    }
}

pub(crate) fn status(f: impl FnOnce() -> Result<(), CallError>) -> SloshStatus {
    guard((), f).1
}

/// The document text behind a C string.
///
/// # Safety
/// `text` is null or points to a NUL-terminated string.
pub(crate) unsafe fn text<'a>(text: *const c_char) -> Result<&'a str, CallError> {
    if text.is_null() {
        return Err(CallError(
            SLOSH_NULL,
            "the document is a null pointer".into(),
        ));
    }
    // SAFETY: non-null, and the caller promises a NUL-terminated string.
    unsafe { CStr::from_ptr(text) }
        .to_str()
        .map_err(|e| CallError::error(format!("the document is not UTF-8: {e}")))
}

/// A validated system from a scenario document.
pub(crate) fn system(json: &str) -> Result<System, CallError> {
    let scenario = Scenario::from_json(json)
        .map_err(|e| CallError::error(format!("invalid document: {e}")))?;
    scenario
        .validate()
        .map_err(|e| CallError::error(format!("invalid document: {e}")))
}

/// `len` doubles at `ptr`, readable.
///
/// # Safety
/// `ptr` is null or points to at least `len` readable doubles.
pub(crate) unsafe fn input<'a>(
    ptr: *const f64,
    len: usize,
    what: &str,
) -> Result<&'a [f64], CallError> {
    if ptr.is_null() {
        return Err(CallError(SLOSH_NULL, format!("{what} is a null pointer")));
    }
    // SAFETY: non-null, and the caller promises `len` doubles.
    let v = unsafe { std::slice::from_raw_parts(ptr, len) };
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(CallError::error(format!(
            "{what}[{i}] is not finite: {}",
            v[i]
        )));
    }
    Ok(v)
}

/// `len` doubles at `ptr`, writable.
///
/// # Safety
/// `ptr` is null or points to at least `len` writable doubles.
pub(crate) unsafe fn output<'a>(
    ptr: *mut f64,
    len: usize,
    what: &str,
) -> Result<&'a mut [f64], CallError> {
    if ptr.is_null() {
        return Err(CallError(SLOSH_NULL, format!("{what} is a null pointer")));
    }
    // SAFETY: non-null, and the caller promises `len` writable doubles.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, len) })
}

pub(crate) fn length(len: usize, needed: usize, what: &str) -> Result<(), CallError> {
    if len == needed {
        Ok(())
    } else {
        Err(CallError(
            SLOSH_LENGTH,
            format!("{what} has {len} entries; this object needs {needed}"),
        ))
    }
}

pub(crate) fn write_loads(loads: &[SloshLoad], out: &mut [f64]) {
    for (l, o) in loads.iter().zip(out.chunks_exact_mut(6)) {
        o[..3].copy_from_slice(l.force.as_slice());
        o[3..].copy_from_slice(l.moment.as_slice());
    }
}

/// The library's version (a static string).
#[unsafe(no_mangle)]
pub extern "C" fn slosh_version() -> *const c_char {
    static VERSION: &CStr = c"sloshgen 0.1.0";
    VERSION.as_ptr()
}

/// The message of the calling thread's last failure, or null if none failed yet. Valid until
/// the thread's next failing call; owned by the library.
#[unsafe(no_mangle)]
pub extern "C" fn slosh_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ref().map_or(std::ptr::null(), |s| s.as_ptr()))
}

mod effector;
pub mod fmi2;
mod model;

pub use effector::*;
pub use model::*;

#[cfg(test)]
mod tests {
    use super::*;

    fn last_error() -> String {
        let p = slosh_last_error();
        assert!(!p.is_null(), "a failure leaves its message");
        // SAFETY: a non-null pointer from slosh_last_error is the library's NUL-terminated
        // string, valid until this thread's next failing call.
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }

    /// A panic inside a call never crosses the boundary: the call returns `SLOSH_PANIC` and its
    /// failure value, and the thread's message says what happened; an error keeps its own code
    /// and message; a success leaves the status `SLOSH_OK`.
    #[test]
    fn a_panic_inside_a_call_is_slosh_panic_with_its_message() {
        let (value, code) = guard(-1.0, || -> Result<f64, CallError> {
            panic!("a bug inside the library")
        });
        assert_eq!((value, code), (-1.0, SLOSH_PANIC));
        assert!(
            last_error().contains("a panic inside sloshgen"),
            "{}",
            last_error()
        );
        let (value, code) = guard(0, || -> Result<i32, CallError> {
            Err(CallError(SLOSH_LENGTH, "12 numbers, 13 given".into()))
        });
        assert_eq!((value, code), (0, SLOSH_LENGTH));
        assert_eq!(last_error(), "12 numbers, 13 given");
        assert_eq!(guard(0, || Ok(5)), (5, SLOSH_OK));
    }

    /// A small lander: one MSD and one pendulum, short enough for Miri.
    const LANDER: &CStr = c"{\"gravity\": [0, 0, -1.625],
        \"vehicle\": {\"mass\": 9000, \"cg\": [0, 0, 0], \"inertia\": [[12000, 0, 0], [0, 15000, 0], [0, 0, 15000]]},
        \"thrust\": {\"magnitude\": 16000},
        \"slosh\": [{\"type\": \"msd\", \"mass\": 300, \"stiffness\": 900, \"damping\": 5, \"position\": [0.5, 0, 0], \"initial\": {\"displacement\": [0.02, 0]}},
                  {\"type\": \"pendulum\", \"mass\": 200, \"hinge\": [1, 0, 0], \"length\": 0.4, \"damping\": 0}],
        \"initial\": {\"position\": [0, 0, 1500], \"velocity\": [0, 0, 0], \"attitude\": [1, 0, 0, 0], \"rates\": [0, 0.01, 0]},
        \"duration\": 1, \"output_interval\": 0.5}";

    /// Both objects through their C entry points, every buffer the caller's (what Miri checks:
    /// each pointer read and written within its length, the handles freed once), with a null
    /// handle and a short buffer answered by their statuses.
    #[test]
    fn both_objects_through_their_pointers() {
        // SAFETY: every pointer below is a live Rust allocation of the length passed, or null
        // where the test checks the null answer; each handle is freed once, at the end.
        unsafe {
            let m = slosh_model_new(LANDER.as_ptr());
            assert!(!m.is_null(), "{}", last_error());
            let n = slosh_model_state_len(m);
            assert_eq!(slosh_model_modes(m), 2);
            let mut x = vec![0.0; n];
            assert_eq!(slosh_model_state(m, x.as_mut_ptr(), n), SLOSH_OK);
            assert_eq!(slosh_model_state(m, x.as_mut_ptr(), n - 1), SLOSH_LENGTH);
            assert_eq!(
                slosh_model_state(std::ptr::null(), x.as_mut_ptr(), n),
                SLOSH_NULL
            );
            let torque = [0.0, 10.0, 0.0];
            assert_eq!(slosh_model_set_inputs(m, 100.0, torque.as_ptr()), SLOSH_OK);
            assert_eq!(slosh_model_step(m, 0.01), SLOSH_OK, "{}", last_error());
            assert!((slosh_model_time(m) - 0.01).abs() < 1e-12);
            let mut loads = vec![0.0; 12];
            assert_eq!(slosh_model_loads(m, loads.as_mut_ptr(), 12), SLOSH_OK);
            assert!(loads.iter().all(|v| v.is_finite()) && loads.iter().any(|&v| v != 0.0));
            slosh_model_free(m);

            let e = slosh_effector_new(LANDER.as_ptr());
            assert!(!e.is_null(), "{}", last_error());
            let n = slosh_effector_state_len(e);
            let mut state = vec![0.0; n];
            assert_eq!(
                slosh_effector_initial_state(e, state.as_mut_ptr(), n),
                SLOSH_OK
            );
            let (omega, gravity, cg) = ([0.0, 0.01, 0.0], [-1.625, 0.0, 0.0], [0.0; 3]);
            let (mut s6, mut f6) = ([0.0; 36], [0.0; 6]);
            let status = slosh_effector_condense(
                e,
                omega.as_ptr(),
                gravity.as_ptr(),
                cg.as_ptr(),
                state.as_ptr(),
                n,
                s6.as_mut_ptr(),
                f6.as_mut_ptr(),
            );
            assert_eq!(status, SLOSH_OK, "{}", last_error());
            // Along the thrust axis both masses move with the vehicle (the MSD's spring and the
            // pendulum's rod are lateral): their whole 500 kg is in the share's axial entry.
            assert!((s6[0] - 500.0).abs() < 1e-9 * 500.0, "{s6:?}");
            let u = [1.7, 0.0, 0.0, 0.0, 0.0, 0.0];
            let mut loads = vec![0.0; 12];
            assert_eq!(
                slosh_effector_loads(e, u.as_ptr(), loads.as_mut_ptr(), 12),
                SLOSH_OK
            );
            let mut dx = vec![0.0; n];
            assert_eq!(
                slosh_effector_derivative(e, u.as_ptr(), dx.as_mut_ptr(), n),
                SLOSH_OK
            );
            assert_eq!(
                dx[0], state[2],
                "the MSD's displacement rate is its velocity state"
            );
            assert_eq!(
                slosh_effector_loads(e, u.as_ptr(), loads.as_mut_ptr(), 11),
                SLOSH_LENGTH
            );
            slosh_effector_free(e);
        }
    }

    /// Calls out of order and answers that would not be finite are errors with their reason,
    /// never `SLOSH_OK` with zeros or infinities: loads and derivative before any condense; a
    /// condense at a rate of 1e200 rad/s (its share overflows) leaves the host's `s` and `f`
    /// as they were, and the loads after it are refused too; loads at u = 1e308.
    #[test]
    fn calls_out_of_order_and_non_finite_answers_are_errors() {
        // SAFETY: as in `both_objects_through_their_pointers`.
        unsafe {
            let e = slosh_effector_new(LANDER.as_ptr());
            assert!(!e.is_null(), "{}", last_error());
            let n = slosh_effector_state_len(e);
            let mut state = vec![0.0; n];
            assert_eq!(
                slosh_effector_initial_state(e, state.as_mut_ptr(), n),
                SLOSH_OK
            );
            let u = [1.7, 0.0, 0.0, 0.0, 0.0, 0.0];
            let (mut loads, mut dx) = (vec![0.0; 12], vec![0.0; n]);
            assert_eq!(
                slosh_effector_loads(e, u.as_ptr(), loads.as_mut_ptr(), 12),
                SLOSH_ERROR
            );
            assert!(
                last_error().contains("call condense first"),
                "{}",
                last_error()
            );
            assert_eq!(
                slosh_effector_derivative(e, u.as_ptr(), dx.as_mut_ptr(), n),
                SLOSH_ERROR
            );
            let condense = |omega: [f64; 3], s6: &mut [f64; 36], f6: &mut [f64; 6]| {
                let (gravity, cg) = ([-1.625, 0.0, 0.0], [0.0; 3]);
                slosh_effector_condense(
                    e,
                    omega.as_ptr(),
                    gravity.as_ptr(),
                    cg.as_ptr(),
                    state.as_ptr(),
                    n,
                    s6.as_mut_ptr(),
                    f6.as_mut_ptr(),
                )
            };
            let (mut s6, mut f6) = ([7.0; 36], [7.0; 6]);
            assert_eq!(condense([0.0, 1e200, 0.0], &mut s6, &mut f6), SLOSH_ERROR);
            assert!(last_error().contains("not finite"), "{}", last_error());
            assert_eq!((s6, f6), ([7.0; 36], [7.0; 6]), "the host's sums untouched");
            assert_eq!(
                slosh_effector_loads(e, u.as_ptr(), loads.as_mut_ptr(), 12),
                SLOSH_ERROR,
                "no loads of a condense that failed"
            );
            let (mut s6, mut f6) = ([0.0; 36], [0.0; 6]);
            assert_eq!(condense([0.0, 0.01, 0.0], &mut s6, &mut f6), SLOSH_OK);
            let huge = [1e308, 1e308, 0.0, 0.0, 0.0, 0.0];
            assert_eq!(
                slosh_effector_loads(e, huge.as_ptr(), loads.as_mut_ptr(), 12),
                SLOSH_ERROR
            );
            assert!(
                last_error().contains("load is not finite"),
                "{}",
                last_error()
            );
            assert_eq!(
                slosh_effector_loads(e, u.as_ptr(), loads.as_mut_ptr(), 12),
                SLOSH_OK
            );
            slosh_effector_free(e);
        }
    }

    /// `slosh_model_cancel` from another thread stops a `slosh_model_step` of seconds within
    /// a fraction of one: `SLOSH_CANCELLED`, its reason, the time and state as they were, and
    /// the model steps on afterwards. A cancel with no step running does not stop the next.
    #[test]
    #[cfg_attr(
        miri,
        ignore = "seconds of integration and a wall-clock bound: run natively by the test stage"
    )]
    fn a_step_is_cancelled_from_another_thread() {
        let mut doc: serde_json::Value =
            serde_json::from_str(eom_core::bundled::LANDER_PITCHOVER).unwrap();
        doc["integrator"] = serde_json::json!({"method": "rk4", "step": 1e-5});
        let text = CString::new(doc.to_string()).unwrap();
        // SAFETY: as in `both_objects_through_their_pointers`; the other thread calls only
        // `slosh_model_cancel`, and is joined before the model is freed.
        unsafe {
            let m = slosh_model_new(text.as_ptr());
            assert!(!m.is_null(), "{}", last_error());
            assert_eq!(slosh_model_cancel(m), SLOSH_OK);
            assert_eq!(
                slosh_model_step(m, 0.01),
                SLOSH_OK,
                "an old cancel is not kept"
            );
            let n = slosh_model_state_len(m);
            let (mut before, mut after) = (vec![0.0; n], vec![0.0; n]);
            assert_eq!(slosh_model_state(m, before.as_mut_ptr(), n), SLOSH_OK);
            let address = m as usize;
            let started = std::time::Instant::now();
            let watchdog = std::thread::spawn(move || {
                std::thread::sleep(std::time::Duration::from_millis(100));
                slosh_model_cancel(address as *const model::SloshModel)
            });
            // 10⁶ RK4 steps: many seconds.
            let status = slosh_model_step(m, 10.0);
            let took = started.elapsed();
            assert_eq!(watchdog.join().unwrap(), SLOSH_OK);
            assert_eq!(status, SLOSH_CANCELLED, "{}", last_error());
            assert!(took < std::time::Duration::from_secs(1), "{took:?}");
            assert!(last_error().contains("cancelled"), "{}", last_error());
            assert_eq!(slosh_model_time(m), 0.01);
            assert_eq!(slosh_model_state(m, after.as_mut_ptr(), n), SLOSH_OK);
            assert_eq!(before, after);
            assert_eq!(slosh_model_step(m, 0.01), SLOSH_OK);
            assert_eq!(slosh_model_cancel(std::ptr::null()), SLOSH_NULL);
            slosh_model_free(m);
        }
    }
}
