//! `SloshEffector`: the slosh of a scenario's modes, for a host that integrates the vehicle.

use crate::{
    CallError, SloshStatus, guard, input, length, output, status, system, text, write_loads,
};
use eom_core::model::dynamics::SloshLoad;
use eom_core::model::effector::{Kinematics, SloshEffector as Effector};
use nalgebra::{SMatrix, SVector, Vector3};
use std::ffi::{c_char, c_int};

/// The slosh of a vehicle (opaque), with its scratch: no allocation per call.
pub struct SloshEffector {
    effector: Effector,
    loads: Vec<SloshLoad>,
}

/// The effector of a scenario document's modes and term set (its vehicle, thrust and torque
/// are the host's); null on failure. Free it with `slosh_effector_free`.
///
/// # Safety
/// `scenario_json` is null or a NUL-terminated string.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_effector_new(scenario_json: *const c_char) -> *mut SloshEffector {
    guard(std::ptr::null_mut(), || {
        // SAFETY: forwarded from the caller's promise.
        let json = unsafe { text(scenario_json) }?;
        let system = system(json)?;
        let effector = Effector::new(&system);
        Ok(Box::into_raw(Box::new(SloshEffector {
            loads: vec![SloshLoad::ZERO; system.modes.len()],
            effector,
        })))
    })
    .0
}

/// Frees an effector (null: nothing).
///
/// # Safety
/// `effector` is null or a pointer from `slosh_effector_new` not yet freed.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_effector_free(effector: *mut SloshEffector) {
    if !effector.is_null() {
        // SAFETY: from `Box::into_raw` in `slosh_effector_new`, freed once.
        drop(unsafe { Box::from_raw(effector) });
    }
}

/// # Safety
/// `e` is null or a live pointer from `slosh_effector_new`.
unsafe fn effector<'a>(e: *mut SloshEffector) -> Result<&'a mut SloshEffector, CallError> {
    if e.is_null() {
        return Err(CallError(
            crate::SLOSH_NULL,
            "the effector is a null pointer".into(),
        ));
    }
    // SAFETY: live and not aliased during the call (the caller's promise).
    Ok(unsafe { &mut *e })
}

/// # Safety
/// `e` is null or a live pointer from `slosh_effector_new`, not written during the call.
unsafe fn effector_ref<'a>(e: *const SloshEffector) -> Result<&'a SloshEffector, CallError> {
    // SAFETY: live and not written during the call (the caller's promise); null is refused.
    unsafe { e.as_ref() }
        .ok_or_else(|| CallError(crate::SLOSH_NULL, "the effector is a null pointer".into()))
}

/// Number of slosh modes (0 for a null effector).
///
/// # Safety
/// `e` is null or a live pointer from `slosh_effector_new`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_effector_modes(e: *const SloshEffector) -> usize {
    // SAFETY: forwarded.
    guard(0, || Ok(unsafe { effector_ref(e) }?.loads.len())).0
}

/// Length of the slosh state (`8 × modes`: per mode `y, z, ẏ, ż`, then per mode its chart).
///
/// # Safety
/// `e` is null or a live pointer from `slosh_effector_new`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_effector_state_len(e: *const SloshEffector) -> usize {
    // SAFETY: forwarded.
    guard(0, || Ok(unsafe { effector_ref(e) }?.effector.state_len())).0
}

/// With tanks: takes the modes as the tanks are at time `t` (s) of the scenario's burn; without,
/// nothing changes.
///
/// # Safety
/// `e` is null or a live pointer from `slosh_effector_new`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_effector_set_time(e: *mut SloshEffector, t: f64) -> SloshStatus {
    status(|| {
        // SAFETY: forwarded.
        let e = unsafe { effector(e) }?;
        if !t.is_finite() {
            return Err(CallError::error(format!("the time is not finite: {t}")));
        }
        e.effector.set_time(t);
        Ok(())
    })
}

/// Writes the modes' initial slosh state (the document's) into `out`.
///
/// # Safety
/// `e` is null or live; `out` is null or has `len` writable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_effector_initial_state(
    e: *const SloshEffector,
    out: *mut f64,
    len: usize,
) -> SloshStatus {
    status(|| {
        // SAFETY: forwarded.
        let e = unsafe { effector_ref(e) }?;
        length(len, e.effector.state_len(), "the state array")?;
        // SAFETY: forwarded.
        unsafe { output(out, len, "the state array") }?
            .copy_from_slice(&e.effector.initial_state());
        Ok(())
    })
}

/// The implicit form: at the vehicle's `omega` (rad/s), `gravity` (m/s²) and rigid centre of
/// mass `cg` (m from O), all B, and slosh state `state`, adds every mode's share to the host's
/// 6×6 `s` (row-major) and 6-vector `f`. The host then solves `(M + s) u = f_host + f` for its
/// accelerations `u = (a_O, ω̇)`; no algebraic loop.
///
/// # Safety
/// `e` is null or live; `omega`, `gravity`, `cg` are null or 3 doubles; `state` is null or `len`
/// doubles; `s` is null or 36 writable doubles, `f` null or 6. No output buffer overlaps
/// another buffer of the call (`s` and `f` are written while the inputs are read).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_effector_condense(
    e: *mut SloshEffector,
    omega: *const f64,
    gravity: *const f64,
    cg: *const f64,
    state: *const f64,
    len: usize,
    s: *mut f64,
    f: *mut f64,
) -> SloshStatus {
    status(|| {
        // SAFETY: forwarded from the caller's promises (and in every block below).
        let e = unsafe { effector(e) }?;
        let vector = |p, what| -> Result<Vector3<f64>, CallError> {
            // SAFETY: see above.
            Ok(Vector3::from_column_slice(unsafe { input(p, 3, what) }?))
        };
        let kinematics = Kinematics {
            omega: vector(omega, "omega")?,
            gravity: vector(gravity, "gravity")?,
            cg: vector(cg, "cg")?,
        };
        length(len, e.effector.state_len(), "the state array")?;
        // SAFETY: see above.
        let state = unsafe { input(state, len, "the state array") }?;
        // SAFETY: see above.
        let s = unsafe { output(s, 36, "s") }?;
        // SAFETY: see above.
        let f = unsafe { output(f, 6, "f") }?;
        let mut sm = SMatrix::<f64, 6, 6>::from_row_slice(s);
        let mut fv = SVector::<f64, 6>::from_column_slice(f);
        e.effector
            .condense(&kinematics, state, &mut sm, &mut fv)
            .map_err(|err| CallError::error(err.to_string()))?;
        for r in 0..6 {
            for c in 0..6 {
                s[6 * r + c] = sm[(r, c)];
            }
        }
        f.copy_from_slice(fv.as_slice());
        Ok(())
    })
}

/// After `slosh_effector_condense`: each mode's load at the host's accelerations `u` (6) into
/// `out` (`len` = 6 × modes), force (N) then moment about O (N·m), B.
///
/// # Safety
/// `e` is null or live; `u` null or 6 doubles; `out` null or `len` writable doubles, not
/// overlapping `u`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_effector_loads(
    e: *mut SloshEffector,
    u: *const f64,
    out: *mut f64,
    len: usize,
) -> SloshStatus {
    status(|| {
        // SAFETY: forwarded.
        let e = unsafe { effector(e) }?;
        // SAFETY: forwarded.
        let u = SVector::<f64, 6>::from_column_slice(unsafe { input(u, 6, "u") }?);
        length(len, 6 * e.loads.len(), "the loads array")?;
        // SAFETY: forwarded.
        let out = unsafe { output(out, len, "the loads array") }?;
        e.effector
            .loads(&u, &mut e.loads)
            .map_err(|err| CallError::error(err.to_string()))?;
        write_loads(&e.loads, out);
        Ok(())
    })
}

/// After `slosh_effector_condense`: the slosh state derivative at the host's accelerations `u`
/// into `out` (`len` = the state length; zero for the charts).
///
/// # Safety
/// `e` is null or live; `u` null or 6 doubles; `out` null or `len` writable doubles, not
/// overlapping `u`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_effector_derivative(
    e: *mut SloshEffector,
    u: *const f64,
    out: *mut f64,
    len: usize,
) -> SloshStatus {
    status(|| {
        // SAFETY: forwarded.
        let e = unsafe { effector(e) }?;
        // SAFETY: forwarded.
        let u = SVector::<f64, 6>::from_column_slice(unsafe { input(u, 6, "u") }?);
        length(len, e.effector.state_len(), "the derivative array")?;
        // SAFETY: forwarded.
        let out = unsafe { output(out, len, "the derivative array") }?;
        e.effector
            .derivative(&u, out)
            .map_err(|err| CallError::error(err.to_string()))
    })
}

/// After a host step: re-centres the pendulum charts of `state` in place. Returns 1 if a chart
/// moved (the host should then re-evaluate), 0 if not, a negative status on failure.
///
/// # Safety
/// `e` is null or live; `state` null or `len` writable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn slosh_effector_recentre(
    e: *mut SloshEffector,
    state: *mut f64,
    len: usize,
) -> c_int {
    let (moved, code) = guard(false, || {
        // SAFETY: forwarded.
        let e = unsafe { effector(e) }?;
        length(len, e.effector.state_len(), "the state array")?;
        // SAFETY: forwarded.
        let state = unsafe { output(state, len, "the state array") }?;
        Ok(e.effector.recentre(state))
    });
    if code == crate::SLOSH_OK {
        c_int::from(moved)
    } else {
        code as c_int
    }
}
