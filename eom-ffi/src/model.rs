//! `SloshModel`: the whole lander of a scenario, stepped by the host.

use crate::{
    CallError, SloshStatus, guard, input, length, output, status, system, text, write_loads,
};
use eom_core::solve::integrate::SolveError;
use eom_core::solve::stepper::{HostInputs, Stepper};
use std::cell::UnsafeCell;
use std::ffi::c_char;
use std::sync::atomic::{AtomicBool, Ordering};

/// The whole lander of a scenario, stepped by the host (opaque).
pub struct SloshModel {
    /// The model, which one call at a time uses.
    stepper: UnsafeCell<Stepper>,
    /// Raised by `slosh_model_cancel` (from any thread); lowered as a step starts.
    cancel: AtomicBool,
}

/// The model of a scenario document (JSON text), at its initial state, `t = 0`; null on failure
/// (`slosh_last_error` says why, naming the document's fields). Free it with
/// `slosh_model_free`.
///
/// # Safety
/// `scenario_json` is null or a NUL-terminated string.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_model_new(scenario_json: *const c_char) -> *mut SloshModel {
    guard(std::ptr::null_mut(), || {
        // SAFETY: forwarded from the caller's promise.
        let json = unsafe { text(scenario_json) }?;
        let stepper = Stepper::new(system(json)?).map_err(|e| CallError::error(e.to_string()))?;
        Ok(Box::into_raw(Box::new(SloshModel {
            stepper: UnsafeCell::new(stepper),
            cancel: AtomicBool::new(false),
        })))
    })
    .0
}

/// Frees a model (null: nothing).
///
/// # Safety
/// `model` is null or a pointer from `slosh_model_new` not yet freed.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_model_free(model: *mut SloshModel) {
    if !model.is_null() {
        // SAFETY: from `Box::into_raw` in `slosh_model_new`, freed once (the caller's promise).
        drop(unsafe { Box::from_raw(model) });
    }
}

/// # Safety
/// `model` is null or a live pointer from `slosh_model_new`.
unsafe fn model<'a>(model: *mut SloshModel) -> Result<&'a mut Stepper, CallError> {
    if model.is_null() {
        return Err(CallError(
            crate::SLOSH_NULL,
            "the model is a null pointer".into(),
        ));
    }
    // SAFETY: live, and its stepper used by no other call meanwhile (the caller's promise);
    // `slosh_model_cancel` touches only the flag, outside the cell.
    Ok(unsafe { &mut *(*model).stepper.get() })
}

/// # Safety
/// `model` is null or a live pointer from `slosh_model_new`, not written during the call.
unsafe fn model_ref<'a>(model: *const SloshModel) -> Result<&'a Stepper, CallError> {
    // SAFETY: live and not written during the call (the caller's promise); null is refused.
    match unsafe { model.as_ref() } {
        // SAFETY: not written during the call (the caller's promise).
        Some(m) => Ok(unsafe { &*m.stepper.get() }),
        None => Err(CallError(
            crate::SLOSH_NULL,
            "the model is a null pointer".into(),
        )),
    }
}

/// The model's current time (s); NaN for a null model.
///
/// # Safety
/// `model` is null or a live pointer from `slosh_model_new`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_model_time(model: *const SloshModel) -> f64 {
    // SAFETY: forwarded.
    guard(f64::NAN, || Ok(unsafe { model_ref(model) }?.time())).0
}

/// Number of slosh modes (0 for a null model).
///
/// # Safety
/// `model` is null or a live pointer from `slosh_model_new`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_model_modes(model: *const SloshModel) -> usize {
    guard(0, || {
        // SAFETY: forwarded.
        Ok(unsafe { model_ref(model) }?.system().modes.len())
    })
    .0
}

/// Length of the state (`13 + 8 × modes`; 0 for a null model).
///
/// # Safety
/// `model` is null or a live pointer from `slosh_model_new`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_model_state_len(model: *const SloshModel) -> usize {
    // SAFETY: forwarded.
    guard(0, || Ok(unsafe { model_ref(model) }?.state().len())).0
}

/// Copies the state into `out` (`len` = `slosh_model_state_len`): position (m), velocity (m/s),
/// attitude quaternion `[w, x, y, z]`, rates (rad/s, B), then per mode `y, z, ẏ, ż` and per mode
/// its chart quaternion.
///
/// # Safety
/// `model` is null or live; `out` is null or has `len` writable doubles, and is not the
/// model's own memory.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_model_state(
    model: *const SloshModel,
    out: *mut f64,
    len: usize,
) -> SloshStatus {
    status(|| {
        // SAFETY: forwarded.
        let m = unsafe { model_ref(model) }?;
        length(len, m.state().len(), "the state array")?;
        // SAFETY: forwarded.
        unsafe { output(out, len, "the state array") }?.copy_from_slice(m.state());
        Ok(())
    })
}

/// Sets what the host adds to the scenario's thrust magnitude (N) and torque (B, N·m, three
/// numbers), held until set again.
///
/// # Safety
/// `model` is null or live; `torque` is null or has 3 readable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_model_set_inputs(
    model: *mut SloshModel,
    thrust: f64,
    torque: *const f64,
) -> SloshStatus {
    status(|| {
        // SAFETY: forwarded.
        let m = unsafe { self::model(model) }?;
        // SAFETY: forwarded.
        let t = unsafe { input(torque, 3, "the torque") }?;
        if !thrust.is_finite() {
            return Err(CallError::error(format!(
                "the thrust is not finite: {thrust}"
            )));
        }
        m.set_inputs(HostInputs {
            thrust,
            torque: [t[0], t[1], t[2]],
        });
        Ok(())
    })
}

/// Integrates the model by `dt` seconds (> 0) with the scenario's method, stopping at every
/// profile knot and controller sample inside the step. A step that does not finish (refused
/// before it starts, over its budget, cancelled) leaves the model as it was: `SLOSH_CANCELLED`
/// after `slosh_model_cancel`, `SLOSH_ERROR` otherwise.
///
/// # Safety
/// `model` is null or a live pointer from `slosh_model_new`, used by no other call meanwhile
/// but `slosh_model_cancel`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_model_step(model: *mut SloshModel, dt: f64) -> SloshStatus {
    status(|| {
        // SAFETY: forwarded.
        let m = unsafe { self::model(model) }?;
        // SAFETY: live (checked non-null above, the caller's promise); the flag is atomic.
        let cancel = unsafe { &(*model).cancel };
        cancel.store(false, Ordering::SeqCst);
        match m.step(dt, Some(cancel)) {
            Ok(_) => Ok(()),
            Err(SolveError::Cancelled(t)) => Err(CallError(
                crate::SLOSH_CANCELLED,
                format!(
                    "cancelled by slosh_model_cancel at t = {t} s; the model is as it was at t = {} s",
                    m.time()
                ),
            )),
            Err(e) => Err(CallError::error(e.to_string())),
        }
    })
}

/// Stops the `slosh_model_step` running now on another thread within one integration step
/// (it returns `SLOSH_CANCELLED`, the model as it was before the step). With no step running,
/// nothing happens: the next step starts afresh. The one call that may be made while another
/// runs on the same model: a host's watchdog.
///
/// # Safety
/// `model` is null or a live pointer from `slosh_model_new`, not freed during the call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_model_cancel(model: *const SloshModel) -> SloshStatus {
    status(|| {
        // SAFETY: live or null (the caller's promise); only the atomic flag is read, never the
        // stepper a running step uses.
        match unsafe { model.as_ref() } {
            Some(m) => {
                m.cancel.store(true, Ordering::SeqCst);
                Ok(())
            }
            None => Err(CallError(
                crate::SLOSH_NULL,
                "the model is a null pointer".into(),
            )),
        }
    })
}

/// Writes each mode's load on the vehicle now into `out` (`len` = 6 × modes): force (N, B) then
/// moment about O (N·m, B).
///
/// # Safety
/// `model` is null or live; `out` is null or has `len` writable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_model_loads(
    model: *mut SloshModel,
    out: *mut f64,
    len: usize,
) -> SloshStatus {
    status(|| {
        // SAFETY: forwarded.
        let m = unsafe { self::model(model) }?;
        length(len, 6 * m.system().modes.len(), "the loads array")?;
        // SAFETY: forwarded.
        let out = unsafe { output(out, len, "the loads array") }?;
        let loads = m.loads().map_err(|e| CallError::error(e.to_string()))?;
        write_loads(loads, out);
        Ok(())
    })
}
