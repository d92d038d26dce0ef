//! Conversions between Python objects, serde value trees and NumPy arrays. No logic lives here.

use numpy::{AllowTypeChange, PyArray1, PyArrayLike1, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::{Map, Number, Value};

/// A serde value tree as plain Python objects (dict, list, str, int, float, bool, None).
/// Floats keep their exact bits.
pub(crate) fn json_to_py<'py>(py: Python<'py>, value: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => {
            if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else {
                PyFloat::new(py, n.as_f64().unwrap_or(f64::NAN)).into_any()
            }
        }
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(json_to_py(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, v) in map {
                dict.set_item(k, json_to_py(py, v)?)?;
            }
            dict.into_any()
        }
    })
}

/// A Python value as a serde value tree. Accepts None, bool, int, float (and NumPy scalars,
/// through `__index__`/`__float__`), str, sequences (list, tuple, 1-D arrays) and dicts with
/// string keys. `what` names the value in error messages.
pub(crate) fn py_to_json(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Value> {
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if obj.is_instance_of::<PyBool>() {
        return Ok(Value::Bool(obj.extract::<bool>()?));
    }
    if obj.is_instance_of::<PyInt>() {
        if let Ok(u) = obj.extract::<u64>() {
            return Ok(Value::Number(u.into()));
        }
        if let Ok(i) = obj.extract::<i64>() {
            return Ok(Value::Number(i.into()));
        }
        return Err(PyValueError::new_err(format!(
            "`{what}`: integer {obj} does not fit in 64 bits"
        )));
    }
    if obj.is_instance_of::<PyFloat>() {
        return float_value(obj.extract::<f64>()?, what);
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(Value::String(obj.extract::<String>()?));
    }
    if let Ok(dict) = obj.cast::<PyDict>() {
        let mut map = Map::new();
        for (k, v) in dict.iter() {
            let key: String = k.extract().map_err(|_| {
                PyTypeError::new_err(format!("`{what}`: dict keys must be str, found {k:?}"))
            })?;
            let field = format!("{what}.{key}");
            map.insert(key, py_to_json(&v, &field)?);
        }
        return Ok(Value::Object(map));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() || has_ndim(obj) {
        let mut items = Vec::new();
        let named = |e: PyErr| PyTypeError::new_err(format!("`{what}`: {}", e.value(obj.py())));
        for (i, item) in obj.try_iter().map_err(named)?.enumerate() {
            items.push(py_to_json(&item.map_err(named)?, &format!("{what}[{i}]"))?);
        }
        return Ok(Value::Array(items));
    }
    // NumPy scalars and other numbers: integers first (exact), then floats.
    if obj.hasattr("__index__")?
        && let Ok(i) = obj
            .call_method0("__index__")
            .and_then(|i| i.extract::<i64>())
    {
        return Ok(Value::Number(i.into()));
    }
    if obj.hasattr("__float__")? {
        let x = obj
            .call_method0("__float__")
            .and_then(|x| x.extract::<f64>());
        let x = x.map_err(|e| PyTypeError::new_err(format!("`{what}`: {}", e.value(obj.py()))))?;
        return float_value(x, what);
    }
    Err(PyTypeError::new_err(format!(
        "`{what}`: expected None, bool, int, float, str, a sequence or a dict, found {}",
        obj.get_type().name()?
    )))
}

/// An array with at least one dimension (a 0-d array is a scalar, read below as a number).
fn has_ndim(obj: &Bound<'_, PyAny>) -> bool {
    obj.getattr("ndim")
        .and_then(|n| n.extract::<usize>())
        .is_ok_and(|n| n > 0)
        && obj.hasattr("__iter__").unwrap_or(false)
}

fn float_value(x: f64, what: &str) -> PyResult<Value> {
    Number::from_f64(x).map(Value::Number).ok_or_else(|| {
        PyValueError::new_err(format!(
            "`{what}`: {x} cannot be stored in a scenario (expected a finite number)"
        ))
    })
}

/// A flat buffer as a NumPy array of `shape` (one copy: the `Vec` is handed to NumPy).
pub(crate) fn array<'py>(
    py: Python<'py>,
    data: Vec<f64>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    let flat = PyArray1::from_vec(py, data);
    Ok(flat.reshape(shape.to_vec())?.into_any())
}

/// A 1-D array of floats from any array-like (list, tuple, NumPy array of any real dtype).
/// Strings and objects that are not numbers are a `TypeError` naming `what` (NumPy itself
/// would report some of them as `ValueError`).
pub(crate) fn float_vector(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    let wrong = |detail: String| {
        PyTypeError::new_err(format!("`{what}` must be a 1-D array of floats: {detail}"))
    };
    if obj.is_instance_of::<PyString>() {
        return Err(wrong("found a str".to_owned()));
    }
    let array: PyArrayLike1<'_, f64, AllowTypeChange> = match obj.extract() {
        Ok(a) => a,
        Err(e) => return Err(wrong(e.value(obj.py()).to_string())),
    };
    Ok(array.as_array().iter().copied().collect())
}
