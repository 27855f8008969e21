//! Documents and vectors between Python and the core.
//!
//! **In.** A document is a `str` of JSON, or Python values JSON has a form for: dicts with
//! string keys, lists and tuples (and other sequences), strings, booleans, integers, finite
//! floats, `None`, and numpy arrays and scalars (through their `tolist()`), so that an answer's
//! arrays can go back into a document. Each value is read with its JSON pointer, so a NaN, an
//! infinity or a value of another type is reported at its field, not at a column of generated
//! text. A vector argument (`omega`, `u`, a torque) is a numpy array or any sequence of numbers.
//!
//! **Out.** An answer document comes back as dicts and lists whose arrays of numbers, and
//! arrays of equal-length rows of numbers, are numpy arrays.

use eom_core::document::problems::InvalidDocument;
use numpy::{PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyByteArray, PyBytes, PyDict, PyFloat, PyInt, PyList, PyString};
use serde_json::{Map, Number, Value};

/// How deep a document may nest: serde_json's own limit for a document's text. A value that
/// contains itself reaches it.
pub const MAX_DEPTH: usize = 128;

/// Why a Python value is not a document.
pub enum NotJson {
    /// A field error: the pointer and the message (a number that is not finite, too deep).
    Field(String, String),
    /// A value JSON has no form for (`TypeError`): the pointer and its type's name.
    Type(String, String),
    /// An error raised by the value itself while being read.
    Raised(PyErr),
}

impl From<PyErr> for NotJson {
    fn from(e: PyErr) -> Self {
        NotJson::Raised(e)
    }
}

/// A document's JSON text: a `str` as it is, other values read field by field.
pub fn document_text(doc: &Bound<'_, PyAny>) -> Result<String, NotJson> {
    if let Ok(text) = doc.cast::<PyString>() {
        return Ok(text.extract::<String>()?);
    }
    let value = to_json(doc, &mut String::new(), 0)?;
    Ok(value.to_string())
}

/// `/`-separated JSON pointer segment of a key (RFC 6901: `~` is `~0`, `/` is `~1`).
fn segment(key: &str) -> String {
    key.replace('~', "~0").replace('/', "~1")
}

/// The JSON value of `obj`, found at `pointer`, `depth` levels down.
fn to_json(obj: &Bound<'_, PyAny>, pointer: &mut String, depth: usize) -> Result<Value, NotJson> {
    if depth > MAX_DEPTH {
        return Err(NotJson::Field(
            pointer.clone(),
            format!("nests deeper than {MAX_DEPTH} levels (a value that contains itself?)"),
        ));
    }
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if obj.cast::<PyInt>().is_ok() {
        if let Ok(i) = obj.extract::<i64>() {
            return Ok(Value::from(i));
        }
        if let Ok(u) = obj.extract::<u64>() {
            return Ok(Value::from(u));
        }
        return number(obj.extract::<f64>()?, pointer);
    }
    if let Ok(f) = obj.cast::<PyFloat>() {
        return number(f.value(), pointer);
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.extract::<String>()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut map = Map::new();
        for (k, v) in d.iter() {
            let Ok(key) = k.cast::<PyString>() else {
                return Err(NotJson::Type(
                    pointer.clone(),
                    format!("a key of type {}", type_name(&k)),
                ));
            };
            let key = key.extract::<String>()?;
            let len = pointer.len();
            pointer.push('/');
            pointer.push_str(&segment(&key));
            let value = to_json(&v, pointer, depth + 1)?;
            pointer.truncate(len);
            map.insert(key, value);
        }
        return Ok(Value::Object(map));
    }
    if obj.cast::<PyBytes>().is_ok() || obj.cast::<PyByteArray>().is_ok() {
        return Err(NotJson::Type(pointer.clone(), type_name(obj)));
    }
    if obj.hasattr("tolist")? {
        // numpy arrays and scalars: their Python form.
        return to_json(&obj.call_method0("tolist")?, pointer, depth + 1);
    }
    if let Ok(list) = obj.cast::<PyList>() {
        return items(list.iter(), pointer, depth);
    }
    if let Ok(seq) = obj.cast::<pyo3::types::PySequence>() {
        return items(
            seq.try_iter()?.collect::<PyResult<Vec<_>>>()?,
            pointer,
            depth,
        );
    }
    Err(NotJson::Type(pointer.clone(), type_name(obj)))
}

fn items<'py>(
    items: impl IntoIterator<Item = Bound<'py, PyAny>>,
    pointer: &mut String,
    depth: usize,
) -> Result<Value, NotJson> {
    let mut out = Vec::new();
    for (i, item) in items.into_iter().enumerate() {
        let len = pointer.len();
        pointer.push_str(&format!("/{i}"));
        out.push(to_json(&item, pointer, depth + 1)?);
        pointer.truncate(len);
    }
    Ok(Value::Array(out))
}

fn number(x: f64, pointer: &str) -> Result<Value, NotJson> {
    Number::from_f64(x).map(Value::Number).ok_or_else(|| {
        NotJson::Field(
            pointer.to_owned(),
            format!("is not a finite number ({x}): JSON has no NaN or infinity"),
        )
    })
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "value".into())
}

impl NotJson {
    /// The Python exception: `InvalidDocument` for a field error (its `errors` naming the
    /// pointer), `TypeError` naming the pointer and the type, or what the value raised.
    pub fn into_err(self, py: Python<'_>) -> PyErr {
        match self {
            NotJson::Field(pointer, message) => {
                crate::invalid(py, InvalidDocument::single(pointer, message))
            }
            NotJson::Type(pointer, what) => {
                let at = if pointer.is_empty() {
                    "(document)"
                } else {
                    &pointer
                };
                PyTypeError::new_err(format!("{at}: a {what} is not a JSON value"))
            }
            NotJson::Raised(e) => e,
        }
    }
}

/// `n` finite numbers from a numpy array of floats or any sequence of numbers, for the
/// argument `what`.
pub fn numbers(obj: &Bound<'_, PyAny>, n: usize, what: &str) -> PyResult<Vec<f64>> {
    let v: Vec<f64> = if let Ok(a) = obj.extract::<PyReadonlyArray1<'_, f64>>() {
        a.as_slice()
            .map(<[f64]>::to_vec)
            .unwrap_or_else(|_| a.as_array().to_vec())
    } else if obj.cast::<PyString>().is_ok() {
        return Err(PyTypeError::new_err(format!(
            "{what} must be a sequence of {n} numbers, not a str"
        )));
    } else {
        obj.extract::<Vec<f64>>().map_err(|_| {
            PyTypeError::new_err(format!(
                "{what} must be a sequence of {n} numbers (a list, a tuple or a numpy array), not a {}",
                type_name(obj)
            ))
        })?
    };
    if v.len() != n {
        return Err(PyValueError::new_err(format!(
            "{what} has {} entries; {n} are needed",
            v.len()
        )));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{what}[{i}] is not finite ({})",
            v[i]
        )));
    }
    Ok(v)
}

/// A JSON value as Python: arrays of numbers (and of equal-length rows of numbers) as numpy
/// arrays, objects as dicts.
pub fn to_python<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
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
