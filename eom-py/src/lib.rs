//! # `sloshgen` for Python
//!
//! `import sloshgen; r = sloshgen.simulate(doc)`: each document function takes the document as a
//! dict (or its JSON text) and gives back the answer document as a dict, whose series are numpy
//! arrays (`r["rates"]` is `(samples, 3)`, `r["slosh"][0]["force"]` too). The same validation as
//! the CLI and the service: a bad document raises `sloshgen.InvalidDocument` (a `ValueError`)
//! whose `errors` are `(pointer, message)` pairs naming the fields; a valid document whose run
//! fails raises `sloshgen.SimulationError` (a `RuntimeError`). Every run releases the GIL, so
//! Python threads can run simulations side by side.
//!
//! Besides the documents: `terms()` (the term catalogue), `Effector` (the slosh for a host that
//! integrates the vehicle: the implicit form) and `Model` (the whole lander stepped in time).

use eom_core::document::problems::InvalidDocument;
use eom_core::document::scenario::Scenario;
use eom_core::model::dynamics::SloshLoad;
use eom_core::model::system::System;
use nalgebra::{SMatrix, SVector, Vector3};
use numpy::{PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use serde_json::Value;

pyo3::create_exception!(
    sloshgen,
    InvalidDocument_,
    PyValueError,
    "A document that is not valid; `errors` lists `(pointer, message)` for each field."
);
pyo3::create_exception!(
    sloshgen,
    SimulationError,
    PyRuntimeError,
    "A valid document whose run failed (an integration that stopped, a singular model)."
);

/// The document's JSON text: a `str` as it is, anything else through `json.dumps`.
fn json_text(doc: &Bound<'_, PyAny>) -> PyResult<String> {
    if doc.is_instance_of::<PyString>() {
        return doc.extract();
    }
    let json = doc.py().import("json")?;
    json.call_method1("dumps", (doc,))?.extract()
}

/// `InvalidDocument` with its field errors.
fn invalid(py: Python<'_>, e: InvalidDocument) -> PyErr {
    let err = InvalidDocument_::new_err(e.to_string());
    let pairs: Vec<(String, String)> = e
        .errors
        .iter()
        .map(|f| (f.pointer.clone(), f.message.clone()))
        .collect();
    if let Ok(list) = PyList::new(py, pairs) {
        let _ = err.value(py).setattr("errors", list);
    }
    err
}

fn failed(e: impl std::fmt::Display) -> PyErr {
    SimulationError::new_err(e.to_string())
}

/// A JSON value as Python: arrays of numbers (and of equal-length rows of numbers) as numpy
/// arrays, objects as dicts.
fn to_python<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match n.as_i64() {
            Some(i) if !n.is_f64() => i.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(items) => {
            if !items.is_empty() && items.iter().all(Value::is_number) {
                let v: Vec<f64> = items.iter().filter_map(Value::as_f64).collect();
                return Ok(PyArray1::from_vec(py, v).into_any());
            }
            let rows: Option<Vec<Vec<f64>>> = items
                .iter()
                .map(|r| {
                    r.as_array()
                        .filter(|r| !r.is_empty() && r.iter().all(Value::is_number))
                        .map(|r| r.iter().filter_map(Value::as_f64).collect())
                })
                .collect();
            if let Some(rows) = rows.filter(|r| !r.is_empty())
                && let Ok(array) = PyArray2::from_vec2(py, &rows)
            {
                return Ok(array.into_any());
            }
            let list = PyList::empty(py);
            for item in items {
                list.append(to_python(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, item) in map {
                dict.set_item(k, to_python(py, item)?)?;
            }
            dict.into_any()
        }
    })
}

fn answer<'py, T: serde::Serialize>(py: Python<'py>, a: &T) -> PyResult<Bound<'py, PyAny>> {
    to_python(py, &serde_json::to_value(a).map_err(failed)?)
}

fn system_of(py: Python<'_>, doc: &Bound<'_, PyAny>) -> PyResult<(Scenario, System)> {
    let text = json_text(doc)?;
    let scenario = Scenario::from_json(&text).map_err(|e| invalid(py, e))?;
    let system = py
        .detach(|| scenario.validate())
        .map_err(|e| invalid(py, e))?;
    Ok((scenario, system))
}

/// Simulates a scenario (docs/model.md); the result document.
#[pyfunction]
fn simulate<'py>(py: Python<'py>, doc: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let (scenario, system) = system_of(py, doc)?;
    let mut result = py
        .detach(|| eom_core::solve::simulate::simulate(&system, None))
        .map_err(failed)?;
    result.name = scenario.name;
    answer(py, &result)
}

/// Runs a compare document; its answer.
#[pyfunction]
fn compare<'py>(py: Python<'py>, doc: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let text = json_text(doc)?;
    let a = py.detach(|| eom_core::analysis::compare::compare_json(&text, None));
    match a {
        Ok(a) => answer(py, &a),
        Err(eom_core::analysis::compare::CompareError::Invalid(e)) => Err(invalid(py, e)),
        Err(e) => Err(failed(e)),
    }
}

/// Runs a danger-zone document; its answer.
#[pyfunction]
fn danger_zone<'py>(py: Python<'py>, doc: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let text = json_text(doc)?;
    let doc = eom_core::analysis::danger::DangerZoneDocument::from_json(&text)
        .map_err(|e| invalid(py, e))?;
    match py.detach(|| eom_core::analysis::danger::run(&doc, None)) {
        Ok(a) => answer(py, &a),
        Err(eom_core::analysis::danger::DangerZoneError::Invalid(e)) => Err(invalid(py, e)),
        Err(e) => Err(failed(e)),
    }
}

/// Tabulates a tank document (docs/tanks.md); its answer.
#[pyfunction]
fn tank<'py>(py: Python<'py>, doc: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let text = json_text(doc)?;
    match py.detach(|| eom_core::analysis::tank::tank_json(&text, None)) {
        Ok(a) => answer(py, &a),
        Err(eom_core::analysis::tank::TankError::Invalid(e)) => Err(invalid(py, e)),
        Err(e) => Err(failed(e)),
    }
}

/// Runs a Monte Carlo campaign (docs/campaigns.md) on every core; its answer.
#[pyfunction]
fn monte_carlo<'py>(py: Python<'py>, doc: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let text = json_text(doc)?;
    let doc = eom_core::analysis::campaign::CampaignDocument::from_json(&text)
        .map_err(|e| invalid(py, e))?;
    py.detach(|| doc.validate()).map_err(|e| invalid(py, e))?;
    let a = py.detach(|| doc.run());
    answer(py, &a)
}

/// The term catalogue: each term's name, equation and what switching it off means.
#[pyfunction]
fn terms<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
    answer(py, &eom_core::eom::slosh::TERMS.to_vec())
}

fn vector(v: PyReadonlyArray1<'_, f64>, n: usize, what: &str) -> PyResult<Vec<f64>> {
    let s = v
        .as_slice()
        .map_err(|e| PyValueError::new_err(format!("{what}: {e}")))?;
    if s.len() != n {
        return Err(PyValueError::new_err(format!(
            "{what} has {} entries; {n} are needed",
            s.len()
        )));
    }
    if let Some(i) = s.iter().position(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!("{what}[{i}] is not finite")));
    }
    Ok(s.to_vec())
}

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

/// `(S, F)` as numpy arrays.
type Share<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// The slosh of a scenario's modes, for a host that integrates the vehicle itself (the
/// implicit form: `condense` gives the modes' share `S, F` of the vehicle's 6×6 system; the host
/// solves `(M + S) u = f + F` for `u = (a_O, ω̇)`, then `loads(u)` and `derivative(u)`).
#[pyclass]
struct Effector {
    inner: eom_core::model::effector::SloshEffector,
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
            inner: eom_core::model::effector::SloshEffector::new(&system),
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
        omega: PyReadonlyArray1<'py, f64>,
        gravity: PyReadonlyArray1<'py, f64>,
        cg: PyReadonlyArray1<'py, f64>,
        state: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Share<'py>> {
        let v3 = |a, w| vector(a, 3, w).map(|v| Vector3::from_column_slice(&v));
        let kinematics = eom_core::model::effector::Kinematics {
            omega: v3(omega, "omega")?,
            gravity: v3(gravity, "gravity")?,
            cg: v3(cg, "cg")?,
        };
        let state = vector(state, self.inner.state_len(), "state")?;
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
        u: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let u = SVector::<f64, 6>::from_column_slice(&vector(u, 6, "u")?);
        self.inner.loads(&u, &mut self.loads).map_err(failed)?;
        loads_array(py, &self.loads)
    }

    /// After `condense`: the slosh state derivative at `u`.
    fn derivative<'py>(
        &self,
        py: Python<'py>,
        u: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let u = SVector::<f64, 6>::from_column_slice(&vector(u, 6, "u")?);
        let mut dx = vec![0.0; self.inner.state_len()];
        self.inner.derivative(&u, &mut dx).map_err(failed)?;
        Ok(PyArray1::from_vec(py, dx))
    }
}

/// The whole lander of a scenario, stepped in time (`step(dt)`), its state and loads read.
#[pyclass]
struct Model {
    inner: eom_core::solve::stepper::Stepper,
}

#[pymethods]
impl Model {
    /// The model of a scenario document, at its initial state.
    #[new]
    fn new(py: Python<'_>, doc: &Bound<'_, PyAny>) -> PyResult<Self> {
        let (_, system) = system_of(py, doc)?;
        Ok(Model {
            inner: eom_core::solve::stepper::Stepper::new(system)
                .map_err(|e| PyValueError::new_err(e.to_string()))?,
        })
    }

    /// The current time (s).
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time()
    }

    /// The state: position, velocity, attitude `[w, x, y, z]`, rates, per mode `y, z, ẏ, ż`,
    /// per mode its chart.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.state())
    }

    /// Adds `thrust` (N) and `torque` (B, N·m) to the scenario's profiles from now on.
    fn set_inputs(&mut self, thrust: f64, torque: PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        let t = vector(torque, 3, "torque")?;
        if !thrust.is_finite() {
            return Err(PyValueError::new_err("thrust is not finite"));
        }
        self.inner.set_inputs(eom_core::solve::stepper::HostInputs {
            thrust,
            torque: [t[0], t[1], t[2]],
        });
        Ok(())
    }

    /// Integrates by `dt` seconds (the GIL released).
    fn step(&mut self, py: Python<'_>, dt: f64) -> PyResult<()> {
        let inner = &mut self.inner;
        py.detach(|| inner.step(dt, None)).map_err(failed)?;
        Ok(())
    }

    /// Each mode's force and moment about O on the vehicle now, `(modes, 6)`.
    fn loads<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let loads = self.inner.loads().map_err(failed)?.to_vec();
        loads_array(py, &loads)
    }
}

/// The module.
#[pymodule]
fn sloshgen(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(danger_zone, m)?)?;
    m.add_function(wrap_pyfunction!(tank, m)?)?;
    m.add_function(wrap_pyfunction!(monte_carlo, m)?)?;
    m.add_function(wrap_pyfunction!(terms, m)?)?;
    m.add_class::<Effector>()?;
    m.add_class::<Model>()?;
    m.add("InvalidDocument", m.py().get_type::<InvalidDocument_>())?;
    m.add("SimulationError", m.py().get_type::<SimulationError>())?;
    Ok(())
}
