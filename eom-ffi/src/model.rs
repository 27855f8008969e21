//! `SloshModel`: the whole lander of a scenario, stepped by the host.

use crate::{
    CallError, SloshStatus, guard, input, length, output, status, system, text, write_loads,
};
use eom_core::solve::stepper::{HostInputs, Stepper};
use std::ffi::c_char;

/// The whole lander of a scenario (opaque).
pub struct SloshModel(Stepper);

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
        Ok(Box::into_raw(Box::new(SloshModel(stepper))))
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
    // SAFETY: live and not aliased during the call (the caller's promise).
    Ok(&mut unsafe { &mut *model }.0)
}

/// # Safety
/// `model` is null or a live pointer from `slosh_model_new`, not written during the call.
unsafe fn model_ref<'a>(model: *const SloshModel) -> Result<&'a Stepper, CallError> {
    // SAFETY: live and not written during the call (the caller's promise); null is refused.
    match unsafe { model.as_ref() } {
        Some(m) => Ok(&m.0),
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
/// profile knot and controller sample inside the step.
///
/// # Safety
/// `model` is null or a live pointer from `slosh_model_new`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_model_step(model: *mut SloshModel, dt: f64) -> SloshStatus {
    status(|| {
        // SAFETY: forwarded.
        let m = unsafe { self::model(model) }?;
        m.step(dt, None)
            .map_err(|e| CallError::error(e.to_string()))?;
        Ok(())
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
