//! `pso_minimize`: the generic swarm of the `pso` crate on a Python callable.
//!
//! A Python callable needs the interpreter, so evaluations are serial and the GIL stays held
//! during the solve. A Python exception raised by the callable must reach the caller as that
//! exception: the first one is kept, every later evaluation returns `+∞` at once without calling
//! Python again (the optimizer reads `+∞` as "worst"), and the error is raised after the solve.

use std::sync::Mutex;

use mwmr_pso::{Pso, PsoOptions, Solution};
use numpy::{AllowTypeChange, PyArray1, PyArrayLike1, PyArrayLikeDyn, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{float_vector, py_to_json};
use crate::errors::{Kind, pso_err};

/// The result of :func:`pso_minimize`.
///
/// Attributes (also readable as ``result["x"]`` etc.):
///
/// - ``x``: the best position found, shape ``(dim,)``, inside the bounds.
/// - ``fun``: its cost.
/// - ``history``: the best cost after each evaluation round, shape ``(iterations,)``, never
///   increasing.
/// - ``evaluations``: objective evaluations made (``particles * iterations``).
/// - ``status``: why the solve stopped: ``"max_iterations"``, or ``"no_finite_cost"`` when
///   every evaluation was NaN or infinite.
#[pyclass(module = "mwmr", frozen, get_all, name = "PsoResult")]
#[derive(Debug)]
pub(crate) struct PsoResult {
    x: Py<PyAny>,
    fun: f64,
    history: Py<PyAny>,
    evaluations: usize,
    status: String,
}

#[pymethods]
impl PsoResult {
    fn __getitem__(&self, py: Python<'_>, key: &str) -> PyResult<Py<PyAny>> {
        Ok(match key {
            "x" => self.x.clone_ref(py),
            "fun" => self.fun.into_pyobject(py)?.into_any().unbind(),
            "history" => self.history.clone_ref(py),
            "evaluations" => self.evaluations.into_pyobject(py)?.into_any().unbind(),
            "status" => self.status.clone().into_pyobject(py)?.into_any().unbind(),
            _ => return Err(pyo3::exceptions::PyKeyError::new_err(key.to_owned())),
        })
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "PsoResult(x={}, fun={:?}, evaluations={}, status={:?})",
            self.x.bind(py).repr()?,
            self.fun,
            self.evaluations,
            self.status
        ))
    }
}

/// `MaxIterations` → `"max_iterations"`: the Rust variant name in snake case.
fn snake_case(name: &str) -> String {
    let mut out = String::with_capacity(name.len() + 4);
    for (i, c) in name.chars().enumerate() {
        if c.is_ascii_uppercase() {
            if i > 0 {
                out.push('_');
            }
            out.push(c.to_ascii_lowercase());
        } else {
            out.push(c);
        }
    }
    out
}

/// The options: the paper's defaults, then `particles`, `iterations`, then `**options`, read
/// through serde so that unknown names and wrong types are reported like in a scenario file.
fn build_options(
    particles: usize,
    iterations: usize,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PsoOptions> {
    let mut tree = serde_json::to_value(PsoOptions::default())
        .map_err(|e| Kind::Pso.err(format!("invalid options: {e}")))?;
    if let Some(map) = tree.as_object_mut() {
        map.insert("particles".into(), particles.into());
        map.insert("iterations".into(), iterations.into());
        if let Some(options) = options {
            for (k, v) in options.iter() {
                let key: String = k.extract()?;
                let value = py_to_json(&v, &key)?;
                map.insert(key, value);
            }
        }
    }
    let options: PsoOptions = serde_json::from_value(tree.clone()).map_err(|e| {
        // serde names no key: find the first one that fails alone, to name it.
        let culprit = options.and_then(|o| {
            o.keys().into_iter().find_map(|k| {
                let key: String = k.extract().ok()?;
                let mut one = serde_json::to_value(PsoOptions::default()).ok()?;
                one.as_object_mut()?
                    .insert(key.clone(), tree.get(&key)?.clone());
                serde_json::from_value::<PsoOptions>(one)
                    .is_err()
                    .then_some(key)
            })
        });
        match culprit {
            Some(key) => Kind::Pso.err(format!("invalid option `{key}`: {e}")),
            None => Kind::Pso.err(format!("invalid options: {e}")),
        }
    })?;
    options.validate().map_err(|e| pso_err(&e))?;
    Ok(options)
}

/// A size argument (`particles`, `iterations`): any int, so that a negative or huge one is a
/// `PsoError` naming it (PyO3 would raise `OverflowError`); not an int is a `TypeError`.
fn count_arg(value: &Bound<'_, PyAny>, name: &str) -> PyResult<usize> {
    if let Ok(n) = value.extract::<usize>() {
        return Ok(n);
    }
    if value.is_instance_of::<pyo3::types::PyInt>() {
        return Err(Kind::Pso.err(format!(
            "invalid option `{name}`: expected a positive integer, found {}",
            value.str()?
        )));
    }
    Err(PyTypeError::new_err(format!(
        "`{name}` must be an int, found {}",
        value.get_type().name()?
    )))
}

/// Warm starts: None, one point `(dim,)` or several `(k, dim)`.
fn warm_starts(x0: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Vec<f64>>> {
    let Some(x0) = x0 else {
        return Ok(Vec::new());
    };
    if x0.is_none() {
        return Ok(Vec::new());
    }
    let array: PyArrayLikeDyn<'_, f64, AllowTypeChange> = x0.extract().map_err(|e: PyErr| {
        PyTypeError::new_err(format!(
            "`x0` must be an array of floats: {}",
            e.value(x0.py())
        ))
    })?;
    let view = array.as_array();
    if let Some(v) = view.iter().find(|v| !v.is_finite()) {
        return Err(Kind::Pso.err(format!(
            "invalid warm start: `x0` holds {v}, expected finite numbers"
        )));
    }
    match view.ndim() {
        1 => Ok(vec![view.iter().copied().collect()]),
        2 => Ok(view.outer_iter().map(|row| row.iter().copied().collect()).collect()),
        n => Err(Kind::Pso.err(format!(
            "invalid warm start: `x0` has {n} dimensions, expected 1 (one point) or 2 (one point per row)"
        ))),
    }
}

/// Minimises ``fun`` over the box ``[lower, upper]`` with the particle swarm of Algorithm 2.
///
/// ``fun(x)`` takes a point, shape ``(dim,)``, and returns its cost; with ``batch=True`` it
/// takes the points as rows, shape ``(n, dim)``, and returns ``n`` costs. NaN and infinite
/// costs count as ``+inf``. ``particles`` × ``iterations`` evaluations are made; ``seed`` makes
/// the result reproducible; ``x0`` gives warm starts (one point or one per row) that replace
/// the first particles. Further keywords are :class:`PsoOptions` fields of the Rust crate:
/// ``w_max``, ``w_min``, ``c1``, ``c2``, ``velocity_limit`` (fraction of each range),
/// ``gbest_update`` (``"synchronous"`` or ``"sequential"``), ``random_coefficients``
/// (``"per_particle"``, the default: one ``r1``, ``r2`` per particle and move as (34) is
/// printed, or ``"per_dimension"``).
///
/// An exception raised by ``fun`` stops the evaluations and is raised again, unchanged.
/// Bad bounds or options raise :class:`PsoError`; a non-callable ``fun`` ``TypeError``.
#[pyfunction]
// The sizes and the seed are read by hand (named errors for any int); the text signature keeps
// the defaults that `None` stands for.
#[pyo3(
    signature = (fun, lower, upper, *, particles = None, iterations = None, seed = None, batch = false, x0 = None, **options),
    text_signature = "(fun, lower, upper, *, particles=50, iterations=100, seed=0, batch=False, x0=None, **options)"
)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn pso_minimize(
    py: Python<'_>,
    fun: &Bound<'_, PyAny>,
    lower: &Bound<'_, PyAny>,
    upper: &Bound<'_, PyAny>,
    particles: Option<&Bound<'_, PyAny>>,
    iterations: Option<&Bound<'_, PyAny>>,
    seed: Option<&Bound<'_, PyAny>>,
    batch: bool,
    x0: Option<&Bound<'_, PyAny>>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PsoResult> {
    if !fun.is_callable() {
        return Err(PyTypeError::new_err(format!(
            "`fun` must be callable, found {}",
            fun.get_type().name()?
        )));
    }
    let particles = particles.map_or(Ok(50), |v| count_arg(v, "particles"))?;
    let iterations = iterations.map_or(Ok(100), |v| count_arg(v, "iterations"))?;
    let seed = seed.map_or(Ok(0), |v| crate::run::seed_arg(v, "seed"))?;
    let options = build_options(particles, iterations, options)?;
    if options.parallel && !batch {
        return Err(Kind::Pso.err(
            "invalid option `parallel`: a Python callable is evaluated serially (it needs the \
             interpreter); vectorise it with `batch=True` instead",
        ));
    }
    let lower = float_vector(lower, "lower")?;
    let upper = float_vector(upper, "upper")?;
    let starts = warm_starts(x0)?;
    let start_refs: Vec<&[f64]> = starts.iter().map(Vec::as_slice).collect();
    let mut swarm = Pso::new(&lower, &upper, options).map_err(|e| pso_err(&e))?;

    let solution = if batch {
        let mut failure: Option<PyErr> = None;
        let mut objective = |positions: &[f64], dim: usize, costs: &mut [f64]| {
            if failure.is_none()
                && let Err(e) = call_batch(py, fun, positions, dim, costs)
            {
                failure = Some(e);
            }
            if failure.is_some() {
                costs.fill(f64::INFINITY);
            }
        };
        let solution = swarm
            .minimize_batch(&mut objective, &start_refs, seed)
            .map_err(|e| pso_err(&e))?
            .clone();
        if let Some(e) = failure {
            return Err(e);
        }
        solution
    } else {
        let callable: Py<PyAny> = fun.clone().unbind();
        let failure: Mutex<Option<PyErr>> = Mutex::new(None);
        let objective = |x: &[f64]| -> f64 {
            let mut slot = failure
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            if slot.is_some() {
                return f64::INFINITY;
            }
            // Serial (checked above): this runs on the calling thread, which holds the GIL.
            Python::attach(|py| {
                let point = PyArray1::from_slice(py, x);
                match callable
                    .bind(py)
                    .call1((point,))
                    .and_then(|c| c.extract::<f64>())
                {
                    Ok(cost) => cost,
                    Err(e) => {
                        *slot = Some(e);
                        f64::INFINITY
                    }
                }
            })
        };
        let solution = swarm
            .minimize(&objective, &start_refs, seed)
            .map_err(|e| pso_err(&e))?
            .clone();
        let failed = failure
            .into_inner()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(e) = failed {
            return Err(e);
        }
        solution
    };
    result(py, solution)
}

/// One batch call: `fun(positions as (rows, dim))` must return `rows` costs.
fn call_batch(
    py: Python<'_>,
    fun: &Bound<'_, PyAny>,
    positions: &[f64],
    dim: usize,
    costs: &mut [f64],
) -> PyResult<()> {
    let rows = costs.len();
    let points = PyArray1::from_slice(py, positions).reshape([rows, dim])?;
    let returned = fun.call1((points,))?;
    let values: PyArrayLike1<'_, f64, AllowTypeChange> = returned.extract().map_err(|_| {
        PyTypeError::new_err(
            "with `batch=True`, `fun` must return a 1-D array of floats, one cost per row",
        )
    })?;
    let values = values.as_array();
    if values.len() != rows {
        return Err(PyValueError::new_err(format!(
            "with `batch=True`, `fun` returned {} costs for {rows} rows (expected shape ({rows},))",
            values.len()
        )));
    }
    for (cost, value) in costs.iter_mut().zip(values.iter()) {
        *cost = *value;
    }
    Ok(())
}

fn result(py: Python<'_>, solution: Solution) -> PyResult<PsoResult> {
    Ok(PsoResult {
        x: PyArray1::from_vec(py, solution.best_position)
            .into_any()
            .unbind(),
        fun: solution.best_cost,
        history: PyArray1::from_vec(py, solution.history).into_any().unbind(),
        evaluations: solution.evaluations,
        status: snake_case(&format!("{:?}", solution.status)),
    })
}
