//! # `sloshgen` for Python
//!
//! `import sloshgen; r = sloshgen.simulate(doc)`: each document function takes the document as a
//! dict (or its JSON text) and gives back the answer document as a dict, whose series are numpy
//! arrays (`r["rates"]` is `(samples, 3)`, `r["slosh"][0]["force"]` too); numpy arrays and
//! scalars may go back into a document (`convert.rs`). The same validation as the CLI and the
//! service: a bad document raises `sloshgen.InvalidDocument` (a `ValueError`) whose `errors` are
//! `(pointer, message)` pairs naming the fields (a NaN too); a valid document whose run fails
//! raises `sloshgen.SimulationError` (a `RuntimeError`).
//!
//! Every run releases the GIL, so Python threads can run simulations side by side, and Ctrl-C
//! stops it within a step, raising `KeyboardInterrupt` (`interrupt.rs`).
//!
//! Besides the documents: `terms()` (the term catalogue), `Effector` (the slosh for a host that
//! integrates the vehicle: the implicit form) and `Model` (the whole lander stepped in time),
//! in `hosts.rs`.

mod convert;
mod hosts;
mod interrupt;

use eom_core::analysis::campaign::CampaignDocument;
use eom_core::document::scenario::Scenario;
use eom_core::model::system::System;
use eom_core::model::validate::NotBuilt;
use interrupt::interruptible;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyList;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

pyo3::create_exception!(
    sloshgen,
    InvalidDocument,
    PyValueError,
    "A document that is not valid; `errors` lists `(pointer, message)` for each field."
);
pyo3::create_exception!(
    sloshgen,
    SimulationError,
    PyRuntimeError,
    "A valid document whose run failed (an integration that stopped, a singular model)."
);

/// `InvalidDocument` with its field errors.
fn invalid(py: Python<'_>, e: eom_core::document::problems::InvalidDocument) -> PyErr {
    let err = InvalidDocument::new_err(e.to_string());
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

/// The document's JSON text, its values read field by field.
fn text_of(py: Python<'_>, doc: &Bound<'_, PyAny>) -> PyResult<String> {
    convert::document_text(doc).map_err(|e| e.into_err(py))
}

fn answer<'py, T: serde::Serialize>(py: Python<'py>, a: &T) -> PyResult<Bound<'py, PyAny>> {
    convert::to_python(py, &serde_json::to_value(a).map_err(failed)?)
}

/// A validation's failure as Python's exception (a cancelled one is the interrupt's, raised by
/// [`interruptible`] before this is reached).
fn not_built(py: Python<'_>, e: NotBuilt) -> PyErr {
    match e {
        NotBuilt::Invalid(e) => invalid(py, e),
        NotBuilt::Cancelled => failed(e),
    }
}

fn system_of(py: Python<'_>, doc: &Bound<'_, PyAny>) -> PyResult<(Scenario, System)> {
    let text = text_of(py, doc)?;
    let scenario = Scenario::from_json(&text).map_err(|e| invalid(py, e))?;
    let system = interruptible(py, |cancel| scenario.validate_until("", Some(cancel)))?
        .map_err(|e| not_built(py, e))?;
    Ok((scenario, system))
}

/// Simulates a scenario (docs/model.md); the result document.
#[pyfunction]
fn simulate<'py>(py: Python<'py>, doc: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let (scenario, system) = system_of(py, doc)?;
    let mut result = interruptible(py, |cancel| {
        eom_core::solve::simulate::simulate(&system, Some(cancel))
    })?
    .map_err(failed)?;
    result.name = scenario.name;
    answer(py, &result)
}

/// Runs a compare document; its answer.
#[pyfunction]
fn compare<'py>(py: Python<'py>, doc: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    use eom_core::analysis::compare::{CompareError, compare_json};
    let text = text_of(py, doc)?;
    match interruptible(py, |cancel| compare_json(&text, Some(cancel)))? {
        Ok(a) => answer(py, &a),
        Err(CompareError::Invalid(e)) => Err(invalid(py, e)),
        Err(e) => Err(failed(e)),
    }
}

/// Runs a danger-zone document; its answer.
#[pyfunction]
fn danger_zone<'py>(py: Python<'py>, doc: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    use eom_core::analysis::danger::{DangerZoneDocument, DangerZoneError, run};
    let text = text_of(py, doc)?;
    let doc = DangerZoneDocument::from_json(&text).map_err(|e| invalid(py, e))?;
    match interruptible(py, |cancel| run(&doc, Some(cancel)))? {
        Ok(a) => answer(py, &a),
        Err(DangerZoneError::Invalid(e)) => Err(invalid(py, e)),
        Err(e) => Err(failed(e)),
    }
}

/// Tabulates a tank document (docs/tanks.md); its answer.
#[pyfunction]
fn tank<'py>(py: Python<'py>, doc: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    use eom_core::analysis::tank::{TankError, tank_json};
    let text = text_of(py, doc)?;
    match interruptible(py, |cancel| tank_json(&text, Some(cancel)))? {
        Ok(a) => answer(py, &a),
        Err(TankError::Invalid(e)) => Err(invalid(py, e)),
        Err(e) => Err(failed(e)),
    }
}

/// The frequency-domain stability of a scenario's attitude loop (a stability document,
/// docs/stability.md); its answer, `L(jω)` and the models' matrices as numpy arrays.
#[pyfunction]
fn stability<'py>(py: Python<'py>, doc: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    use eom_core::analysis::stability::{StabilityDocument, StabilityError, run};
    let text = text_of(py, doc)?;
    let doc = StabilityDocument::from_json(&text).map_err(|e| invalid(py, e))?;
    match interruptible(py, |cancel| run(&doc, Some(cancel)))? {
        Ok(a) => answer(py, &a),
        Err(StabilityError::Invalid(e)) => Err(invalid(py, e)),
        Err(e) => Err(failed(e)),
    }
}

/// The plant of a stability document's scenario at its time, every loop open: a dict of `A`,
/// `B`, `C`, `D` (numpy) and the names of its `states`, `inputs` and `outputs`.
#[pyfunction]
fn linearize<'py>(py: Python<'py>, doc: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    use eom_core::analysis::stability::{StabilityDocument, StabilityError, slice::plant};
    let text = text_of(py, doc)?;
    let doc = StabilityDocument::from_json(&text).map_err(|e| invalid(py, e))?;
    let request = interruptible(py, |cancel| doc.validate_until(Some(cancel)))?
        .map_err(|e| not_built(py, e))?;
    match py.detach(|| plant(&request.system, request.time)) {
        Ok(model) => answer(py, &model),
        Err(StabilityError::Invalid(e)) => Err(invalid(py, e)),
        Err(e) => Err(failed(e)),
    }
}

/// The most worker threads `monte_carlo` takes.
const MAX_THREADS: usize = 1024;

/// Runs a Monte Carlo campaign (docs/campaigns.md); its answer. `threads`: how many worker
/// threads (1 to 1024; every core if not given). `progress`: called as `progress(done, total)`
/// on the calling thread about ten times a second while runs finish, and once at the end; if it
/// raises, the campaign stops and the exception propagates.
#[pyfunction]
#[pyo3(signature = (doc, *, threads = None, progress = None))]
fn monte_carlo<'py>(
    py: Python<'py>,
    doc: &Bound<'py, PyAny>,
    threads: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let pool = match threads {
        Some(n) if !(1..=MAX_THREADS).contains(&n) => {
            return Err(PyValueError::new_err(format!(
                "threads must be from 1 to {MAX_THREADS}, not {n}"
            )));
        }
        Some(n) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(failed)?,
        ),
        None => None,
    };
    if let Some(p) = &progress
        && !p.is_callable()
    {
        return Err(pyo3::exceptions::PyTypeError::new_err(
            "progress must be callable as progress(done, total)",
        ));
    }
    let text = text_of(py, doc)?;
    let doc = CampaignDocument::from_json(&text).map_err(|e| invalid(py, e))?;
    doc.refuse_histories(
        "monte_carlo keeps no per-run time histories: run the campaign with `slosh monte-carlo FILE --histories FILE.parquet` and read the file with pandas, or ask for envelopes (output.envelopes)",
    )
    .map_err(|e| invalid(py, e))?;
    interruptible(py, |cancel| doc.validate_until(Some(cancel)))?.map_err(|e| not_built(py, e))?;
    let done = AtomicUsize::new(0);
    let run = |cancel: &AtomicBool| {
        let all = || {
            doc.run_range_until(
                0..doc.runs,
                &|| {
                    done.fetch_add(1, Ordering::Relaxed);
                },
                Some(cancel),
            )
        };
        match &pool {
            Some(p) => p.install(all),
            None => all(),
        }
    };
    let runs = match progress {
        None => interruptible(py, run)?,
        Some(callback) => with_progress(py, run, &done, doc.runs, &callback)?,
    };
    let a = py.detach(|| doc.answer(runs));
    answer(py, &a)
}

/// Runs `work` on a thread of its own while this one calls `callback(done, total)` about ten
/// times a second (and once at the end); a SIGINT or an exception from the callback stops the
/// work.
fn with_progress<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(&AtomicBool) -> T + Send,
    done: &AtomicUsize,
    total: usize,
    callback: &Bound<'_, PyAny>,
) -> PyResult<T> {
    let cancel = std::sync::Arc::new(AtomicBool::new(false));
    let over = AtomicBool::new(false);
    let out = interrupt::watched(py, &cancel, || {
        std::thread::scope(|s| {
            let (cancel, over) = (&*cancel, &over);
            let worker = s.spawn(move || {
                let out = work(cancel);
                over.store(true, Ordering::Release);
                out
            });
            // Until the work is over or cancelled (polled every 10 ms), about ten times a
            // second.
            let wait = || {
                for _ in 0..10 {
                    if over.load(Ordering::Acquire) || cancel.load(Ordering::Relaxed) {
                        break;
                    }
                    std::thread::sleep(std::time::Duration::from_millis(10));
                }
                over.load(Ordering::Acquire)
            };
            let mut reported = None;
            let reports = loop {
                let ended = py.detach(wait);
                if cancel.load(Ordering::Relaxed) {
                    break Ok(());
                }
                let n = done.load(Ordering::Relaxed);
                if reported != Some(n) {
                    reported = Some(n);
                    if let Err(e) = callback.call1((n, total)) {
                        break Err(e);
                    }
                }
                if ended {
                    break Ok(());
                }
            };
            if reports.is_err() {
                cancel.store(true, Ordering::Relaxed);
            }
            let out = py
                .detach(|| worker.join())
                .map_err(|_| failed("the campaign's thread panicked"))?;
            reports.map(|()| out)
        })
    });
    // The callback's exception first: it raised the flag too.
    let out = out?;
    interrupt::raise_if_interrupted(py, &cancel)?;
    Ok(out)
}

/// The term catalogue: each term's name, equation and what switching it off means.
#[pyfunction]
fn terms<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
    answer(py, &eom_core::eom::slosh::TERMS.to_vec())
}

/// The module.
#[pymodule]
fn sloshgen(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(danger_zone, m)?)?;
    m.add_function(wrap_pyfunction!(tank, m)?)?;
    m.add_function(wrap_pyfunction!(monte_carlo, m)?)?;
    m.add_function(wrap_pyfunction!(stability, m)?)?;
    m.add_function(wrap_pyfunction!(linearize, m)?)?;
    m.add_function(wrap_pyfunction!(terms, m)?)?;
    m.add_class::<hosts::Effector>()?;
    m.add_class::<hosts::Model>()?;
    m.add("InvalidDocument", m.py().get_type::<InvalidDocument>())?;
    m.add("SimulationError", m.py().get_type::<SimulationError>())?;
    Ok(())
}
