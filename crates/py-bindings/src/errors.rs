//! The exception hierarchy of the Python module and the conversion of the Rust errors into it.
//!
//! ```text
//! Exception
//! └── MwmrError                      base of everything this package raises itself
//!     ├── ScenarioError(ValueError)  a scenario or setting that cannot be used (file, field, expectation)
//!     ├── ModelError(ValueError)     robot parameters or model arguments out of their domain
//!     └── PsoError(ValueError)       bad bounds or options of the optimizer
//! ```
//!
//! The subclasses are also `ValueError`s (as pydantic-core's `ValidationError`), which takes two
//! bases; `create_exception!` makes single-base types only, so the classes are made with
//! `type(name, bases, namespace)` once per interpreter and kept in a [`PyOnceLock`].
//! Messages are the `Display` of the Rust errors, the same text the command line prints.

use mwmr_dmpc::{ScenarioError, SimError};
use mwmr_model::ModelError;
use mwmr_pso::PsoError;
use pyo3::exceptions::{PyException, PyKeyboardInterrupt, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

static MWMR_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static SCENARIO_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static MODEL_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static PSO_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// Which class of the hierarchy.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Kind {
    Mwmr,
    Scenario,
    Model,
    Pso,
}

impl Kind {
    const ALL: [Kind; 4] = [Kind::Mwmr, Kind::Scenario, Kind::Model, Kind::Pso];

    fn name(self) -> &'static str {
        match self {
            Kind::Mwmr => "MwmrError",
            Kind::Scenario => "ScenarioError",
            Kind::Model => "ModelError",
            Kind::Pso => "PsoError",
        }
    }

    fn doc(self) -> &'static str {
        match self {
            Kind::Mwmr => "Base class of every error raised by mwmr itself.",
            Kind::Scenario => {
                "A scenario or setting that cannot be used; the message names the file, the \
                 field and what was expected (the command line's message)."
            }
            Kind::Model => "Robot parameters or model arguments outside their domain.",
            Kind::Pso => "Bad bounds, warm starts or options of the particle swarm optimizer.",
        }
    }

    fn cell(self) -> &'static PyOnceLock<Py<PyType>> {
        match self {
            Kind::Mwmr => &MWMR_ERROR,
            Kind::Scenario => &SCENARIO_ERROR,
            Kind::Model => &MODEL_ERROR,
            Kind::Pso => &PSO_ERROR,
        }
    }

    /// The class object, made on first use.
    pub(crate) fn type_object(self, py: Python<'_>) -> PyResult<Bound<'_, PyType>> {
        let ty = self
            .cell()
            .get_or_try_init(py, || -> PyResult<Py<PyType>> {
                let bases = match self {
                    Kind::Mwmr => PyTuple::new(py, [py.get_type::<PyException>()])?,
                    _ => PyTuple::new(
                        py,
                        [Kind::Mwmr.type_object(py)?, py.get_type::<PyValueError>()],
                    )?,
                };
                let namespace = PyDict::new(py);
                namespace.set_item("__module__", "mwmr")?;
                namespace.set_item("__doc__", self.doc())?;
                let class = py.import("builtins")?.getattr("type")?.call1((
                    self.name(),
                    bases,
                    namespace,
                ))?;
                Ok(class.cast_into::<PyType>()?.unbind())
            })?;
        Ok(ty.bind(py).clone())
    }

    /// An exception of this class with `message`.
    pub(crate) fn err(self, message: impl Into<String>) -> PyErr {
        let message: String = message.into();
        Python::attach(|py| match self.type_object(py) {
            Ok(ty) => PyErr::from_type(ty, message),
            Err(e) => e,
        })
    }
}

/// Adds the classes to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    for kind in Kind::ALL {
        m.add(kind.name(), kind.type_object(m.py())?)?;
    }
    Ok(())
}

/// Scenario errors (file, field, line, expectation).
pub(crate) fn scenario_err(e: &ScenarioError) -> PyErr {
    Kind::Scenario.err(e.to_string())
}

/// Robot-model errors.
pub(crate) fn model_err(e: &ModelError) -> PyErr {
    Kind::Model.err(e.to_string())
}

/// Optimizer errors.
pub(crate) fn pso_err(e: &PsoError) -> PyErr {
    Kind::Pso.err(e.to_string())
}

/// Errors of a run. Everything but an interruption or a divergence comes from the scenario's
/// content (a setting, the robot parameters or the PSO options it holds), so it is a
/// `ScenarioError`; an interrupted run is the `KeyboardInterrupt` that stopped it, a diverged one
/// an `MwmrError`, a bad `threads` a `ValueError`.
pub(crate) fn sim_err(e: &SimError) -> PyErr {
    match e {
        SimError::Interrupted => PyKeyboardInterrupt::new_err(e.to_string()),
        SimError::Diverged { .. } => Kind::Mwmr.err(e.to_string()),
        SimError::Threads(_) => pyo3::exceptions::PyValueError::new_err(e.to_string()),
        _ => Kind::Scenario.err(e.to_string()),
    }
}
