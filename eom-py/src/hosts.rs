//! The hosts' objects: `Effector` (the slosh for a host that integrates the vehicle) and `Model`
//! (the whole lander stepped in time).
//!
//! Vector arguments are numpy arrays or any sequences of numbers ([`numbers`]). A `Model` may be
//! shared between threads: its calls take a lock (with the GIL released while they wait and
//! while a step runs), so they run one at a time, in the order they get it. An `Effector`'s
//! calls are short and hold the GIL, so they too run one at a time.

use crate::convert::numbers;
use crate::interrupt::interruptible;
use crate::{failed, system_of};
use eom_core::model::dynamics::SloshLoad;
use eom_core::model::effector::{Kinematics, SloshEffector};
use eom_core::solve::stepper::{HostInputs, Stepper};
use nalgebra::{SMatrix, SVector, Vector3};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::sync::Mutex;

fn loads_array<'py>(py: Python<'py>, loads: &[SloshLoad]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<Vec<f64>> = loads
        .iter()
        .map(|l| l.force.iter().chain(l.moment.iter()).copied().collect())
        .collect();
    if rows.is_empty() {
        return Ok(PyArray2::zeros(py, [0, 6], false));
    }
    PyArray2::from_vec2(py, &rows).map_err(failed)
}

fn vector3(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vector3<f64>> {
    Ok(Vector3::from_column_slice(&numbers(obj, 3, what)?))
}

fn vector6(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<SVector<f64, 6>> {
    Ok(SVector::<f64, 6>::from_column_slice(&numbers(
        obj, 6, what,
    )?))
}

/// `(S, F)` as numpy arrays.
type Share<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// The slosh of a scenario's modes, for a host that integrates the vehicle itself (the
/// implicit form: `condense` gives the modes' share `S, F` of the vehicle's 6×6 system; the host
/// solves `(M + S) u = f + F` for `u = (a_O, ω̇)`, then `loads(u)` and `derivative(u)`).
#[pyclass(module = "sloshgen")]
pub struct Effector {
    inner: SloshEffector,
    loads: Vec<SloshLoad>,
}

#[pymethods]
impl Effector {
    /// The effector of a scenario document's modes and term set.
    #[new]
    fn new(py: Python<'_>, doc: &Bound<'_, PyAny>) -> PyResult<Self> {
        let (_, system) = system_of(py, doc)?;
        Ok(Effector {
            loads: vec![SloshLoad::ZERO; system.modes.len()],
            inner: SloshEffector::new(&system),
        })
    }

    /// Length of the slosh state (8 per mode).
    #[getter]
    fn state_len(&self) -> usize {
        self.inner.state_len()
    }

    /// With tanks: takes the modes as the tanks are at time `t` (s) of the scenario's burn.
    fn set_time(&mut self, t: f64) -> PyResult<()> {
        if !t.is_finite() {
            return Err(PyValueError::new_err("t is not finite"));
        }
        self.inner.set_time(t);
        Ok(())
    }

    /// The modes' initial slosh state.
    fn initial_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.inner.initial_state())
    }

    /// `(S, F)`: the modes' share of the vehicle's equations (6×6 and 6) at `omega`, `gravity`,
    /// `cg` (B) and the slosh `state`.
    fn condense<'py>(
        &mut self,
        py: Python<'py>,
        omega: &Bound<'py, PyAny>,
        gravity: &Bound<'py, PyAny>,
        cg: &Bound<'py, PyAny>,
        state: &Bound<'py, PyAny>,
    ) -> PyResult<Share<'py>> {
        let kinematics = Kinematics {
            omega: vector3(omega, "omega")?,
            gravity: vector3(gravity, "gravity")?,
            cg: vector3(cg, "cg")?,
        };
        let state = numbers(state, self.inner.state_len(), "state")?;
        let (mut s, mut f) = (SMatrix::<f64, 6, 6>::zeros(), SVector::<f64, 6>::zeros());
        self.inner
            .condense(&kinematics, &state, &mut s, &mut f)
            .map_err(failed)?;
        let rows: Vec<Vec<f64>> = (0..6)
            .map(|r| (0..6).map(|c| s[(r, c)]).collect())
            .collect();
        Ok((
            PyArray2::from_vec2(py, &rows).map_err(failed)?,
            PyArray1::from_vec(py, f.as_slice().to_vec()),
        ))
    }

    /// After `condense`: each mode's force and moment about O on the vehicle at `u`, `(modes, 6)`.
    fn loads<'py>(
        &mut self,
        py: Python<'py>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let u = vector6(u, "u")?;
        self.inner.loads(&u, &mut self.loads).map_err(failed)?;
        loads_array(py, &self.loads)
    }

    /// After `condense`: the slosh state derivative at `u`.
    fn derivative<'py>(
        &self,
        py: Python<'py>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let u = vector6(u, "u")?;
        let mut dx = vec![0.0; self.inner.state_len()];
        self.inner.derivative(&u, &mut dx).map_err(failed)?;
        Ok(PyArray1::from_vec(py, dx))
    }
}

/// The whole lander of a scenario, stepped in time (`step(dt)`), its state and loads read.
#[pyclass(module = "sloshgen", frozen)]
pub struct Model {
    inner: Mutex<Stepper>,
}

/// `f` on the stepper, with the GIL released while the lock is awaited and `f` runs (a step of
/// another thread may hold it).
fn with_stepper<T: Send>(
    py: Python<'_>,
    model: &Model,
    f: impl FnOnce(&mut Stepper) -> T + Send,
) -> PyResult<T> {
    py.detach(|| model.inner.lock().map(|mut s| f(&mut s)).map_err(|_| ()))
        .map_err(|()| failed(POISONED))
}

/// What a `Model` whose lock a panic poisoned answers.
const POISONED: &str = "a call on this Model panicked; make a new one";

#[pymethods]
impl Model {
    /// The model of a scenario document, at its initial state.
    #[new]
    fn new(py: Python<'_>, doc: &Bound<'_, PyAny>) -> PyResult<Self> {
        let (_, system) = system_of(py, doc)?;
        Ok(Model {
            inner: Mutex::new(
                Stepper::new(system).map_err(|e| PyValueError::new_err(e.to_string()))?,
            ),
        })
    }

    /// The current time (s).
    #[getter]
    fn time(&self, py: Python<'_>) -> PyResult<f64> {
        with_stepper(py, self, |s| s.time())
    }

    /// The state: position, velocity, attitude `[w, x, y, z]`, rates, per mode `y, z, ẏ, ż`,
    /// per mode its chart.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x = with_stepper(py, self, |s| s.state().to_vec())?;
        Ok(PyArray1::from_vec(py, x))
    }

    /// Adds `thrust` (N) and `torque` (B, N·m; three numbers) to the scenario's profiles from
    /// now on.
    fn set_inputs(&self, py: Python<'_>, thrust: f64, torque: &Bound<'_, PyAny>) -> PyResult<()> {
        let t = numbers(torque, 3, "torque")?;
        if !thrust.is_finite() {
            return Err(PyValueError::new_err("thrust is not finite"));
        }
        let inputs = HostInputs {
            thrust,
            torque: [t[0], t[1], t[2]],
        };
        with_stepper(py, self, |s| s.set_inputs(inputs))
    }

    /// Integrates by `dt` seconds, the GIL released; Ctrl-C stops it (`KeyboardInterrupt`), and
    /// a step that does not finish leaves the model as it was.
    fn step(&self, py: Python<'_>, dt: f64) -> PyResult<()> {
        let outcome = interruptible(py, |cancel| {
            self.inner
                .lock()
                .map_err(|_| POISONED.to_string())
                .and_then(|mut s| s.step(dt, Some(cancel)).map_err(|e| e.to_string()))
        })?;
        outcome.map(|_| ()).map_err(failed)
    }

    /// Each mode's force and moment about O on the vehicle now, `(modes, 6)`.
    fn loads<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let loads = with_stepper(py, self, |s| s.loads().map(<[SloshLoad]>::to_vec))?;
        loads_array(py, &loads.map_err(failed)?)
    }
}
