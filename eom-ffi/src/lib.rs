//! # The C ABI of sloshgen
//!
//! For host simulations written in C, C++ or anything that calls C (a 6-DOF code, a Simulink
//! S-function, an FMU): two opaque objects made from a scenario document (docs/model.md, JSON text),
//! and plain arrays of `double` in and out. The header is `include/sloshgen.h` (cbindgen; a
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
use std::ffi::{CStr, CString, c_char, c_int};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// Success.
pub const SLOSH_OK: c_int = 0;
/// A failure: bad document, bad input, or a model that cannot be evaluated (see
/// `slosh_last_error`).
pub const SLOSH_ERROR: c_int = -1;
/// A required pointer argument was null.
pub const SLOSH_NULL: c_int = -2;
/// An array's length is not the one the object needs.
pub const SLOSH_LENGTH: c_int = -3;
/// A panic inside the library (a bug), caught at the boundary.
pub const SLOSH_PANIC: c_int = -4;

thread_local! {
    static LAST_ERROR: RefCell<Option<CString>> = const { RefCell::new(None) };
}

fn set_error(message: String) {
    let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = Some(text));
}

/// A failure of a call: its status and message.
pub(crate) struct CallError(c_int, String);

impl CallError {
    pub(crate) fn error(message: impl Into<String>) -> Self {
        CallError(SLOSH_ERROR, message.into())
    }
}

/// Runs `f`, catching a panic; records the message of a failure for `slosh_last_error`.
pub(crate) fn guard<T>(failed: T, f: impl FnOnce() -> Result<T, CallError>) -> (T, c_int) {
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

pub(crate) fn status(f: impl FnOnce() -> Result<(), CallError>) -> c_int {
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
