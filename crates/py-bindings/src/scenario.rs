//! `mwmr.Scenario`: a scenario held as the Rust [`mwmr_dmpc::Scenario`], read and changed through its
//! TOML value tree.
//!
//! Every change goes through the same path as a scenario file: the tree with the new value is
//! written as TOML and read back by [`mwmr_dmpc::Scenario::from_toml_str`], which parses and validates
//! it. So a change is accepted only if the file with that change would be, the error names the
//! field as the command line does, and the held scenario is always valid. Several changes that
//! are only consistent together (say, robots and formation offsets) go through `update`.
//! Settings are named by their dotted path, a [`FieldPath`] of the tree: the notation in which
//! a [`mwmr_dmpc::ScenarioError`] names its field.

use std::path::PathBuf;

use mwmr_dmpc::Preset;
use mwmr_dmpc::Scenario;
use mwmr_dmpc::sim::scenario::{FieldPath, FieldPathError};
use pyo3::exceptions::{PyAttributeError, PyKeyError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use toml::Value;

use crate::convert::py_to_json;
use crate::errors::{Kind, scenario_err};

/// A path that does not parse, or is not in the scenario, as a `KeyError` with the path's message.
fn path_err(e: &FieldPathError) -> PyErr {
    PyKeyError::new_err(e.to_string())
}

/// `robots[0].position` as a [`FieldPath`], or a `KeyError`.
fn parse_path(path: &str) -> PyResult<FieldPath> {
    FieldPath::parse(path).map_err(|e| path_err(&e))
}

/// A JSON-like tree as a TOML value; `null`s inside lists or tables are dropped (TOML has none).
fn json_to_toml(value: serde_json::Value) -> Option<Value> {
    Some(match value {
        serde_json::Value::Null => return None,
        serde_json::Value::Bool(b) => Value::Boolean(b),
        serde_json::Value::Number(n) => match n.as_i64() {
            Some(i) => Value::Integer(i),
            None => Value::Float(n.as_f64().unwrap_or(f64::NAN)),
        },
        serde_json::Value::String(s) => Value::String(s),
        serde_json::Value::Array(items) => {
            Value::Array(items.into_iter().filter_map(json_to_toml).collect())
        }
        serde_json::Value::Object(map) => Value::Table(
            map.into_iter()
                .filter_map(|(k, v)| json_to_toml(v).map(|v| (k, v)))
                .collect(),
        ),
    })
}

/// A TOML value as plain Python objects.
pub(crate) fn toml_to_py<'py>(py: Python<'py>, value: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        Value::Float(f) => f.into_pyobject(py)?.into_any(),
        Value::Boolean(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(toml_to_py(py, item)?)?;
            }
            list.into_any()
        }
        Value::Table(table) => {
            let dict = PyDict::new(py);
            for (k, v) in table {
                dict.set_item(k, toml_to_py(py, v)?)?;
            }
            dict.into_any()
        }
    })
}

/// A rejected change as an exception: `TypeError` for a value of the wrong type, else
/// `ScenarioError`; the message names the field (without the line of the generated TOML text,
/// which would mean nothing to the caller).
fn change_error(e: &mwmr_dmpc::ScenarioError) -> PyErr {
    let d = &e.detail;
    let message = match &d.field {
        Some(field) => format!("field `{field}`: {}", d.reason),
        None => d.reason.clone(),
    };
    if d.reason.starts_with("invalid type") {
        PyTypeError::new_err(message)
    } else {
        Kind::Scenario.err(message)
    }
}

/// A simulation scenario: robots, formation, reference, obstacles and every setting.
///
/// Make one with :meth:`Scenario.load` or :meth:`Scenario.from_toml`. Settings are read and
/// changed as attributes (``s.duration = 2.0``, ``s.pso.particles = 100``), by dotted path
/// (``s.get("dmpc.horizon")``, ``s.set("robots[0].position", [0.0, 1.0])``) or several at once
/// (``s.update({...})``). Each change is validated like a scenario file and rejected with a
/// :class:`ScenarioError` (or ``TypeError``) naming the field; the scenario stays unchanged then.
#[pyclass(module = "mwmr", name = "Scenario")]
#[derive(Clone, Debug)]
pub(crate) struct PyScenario {
    pub(crate) inner: Scenario,
    origin: String,
}

impl PyScenario {
    /// Wraps a (valid) scenario.
    pub(crate) fn from_inner(inner: Scenario) -> Self {
        let origin = format!("<scenario {}>", inner.name);
        Self { inner, origin }
    }

    fn tree(&self) -> PyResult<Value> {
        Value::try_from(&self.inner)
            .map_err(|e| Kind::Scenario.err(format!("cannot write the scenario as TOML: {e}")))
    }

    /// Applies `changes` (path, value) to a copy of the tree and replaces the scenario with the
    /// result if it reads back and validates.
    fn apply(&mut self, changes: Vec<(String, serde_json::Value)>) -> PyResult<()> {
        // A preset named here is applied first, over the current settings (it overwrites them);
        // the other changes come after it. An unknown name is left to the validation's error.
        let preset = changes.iter().find_map(|(path, value)| {
            (path == "preset").then(|| value.as_str().and_then(|v| v.parse::<Preset>().ok()))?
        });
        let mut tree = match preset {
            Some(p) => {
                let mut base = self.inner.clone();
                p.apply(&mut base);
                Value::try_from(&base).map_err(|e| {
                    Kind::Scenario.err(format!("cannot write the scenario as TOML: {e}"))
                })?
            }
            None => self.tree()?,
        };
        for (path, value) in changes {
            parse_path(&path)?
                .set(&mut tree, json_to_toml(value))
                .map_err(|e| path_err(&e))?;
        }
        let text = toml::to_string(&tree)
            .map_err(|e| Kind::Scenario.err(format!("cannot write the scenario as TOML: {e}")))?;
        self.inner = Scenario::from_toml_str(&text, &self.origin).map_err(|e| change_error(&e))?;
        Ok(())
    }

    /// The value at `path` as Python objects (tables as dicts).
    pub(crate) fn get_value<'py>(
        &self,
        py: Python<'py>,
        path: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let tree = self.tree()?;
        let value = parse_path(path)?.lookup(&tree).map_err(|e| path_err(&e))?;
        toml_to_py(py, value)
    }

    fn is_table(&self, path: &str) -> PyResult<bool> {
        let tree = self.tree()?;
        let value = parse_path(path)?.lookup(&tree).map_err(|e| path_err(&e))?;
        Ok(matches!(value, Value::Table(_)))
    }

    fn set_value(&mut self, path: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let json = py_to_json(value, path)?;
        self.apply(vec![(path.to_owned(), json)])
    }

    /// What an attribute of the scenario or of a section reads as: a [`Section`] for a table,
    /// the plain value otherwise; `AttributeError` for a name that is not there.
    fn attribute(slf: &Bound<'_, Self>, path: String) -> PyResult<Py<PyAny>> {
        let py = slf.py();
        let this = slf.borrow();
        let found = this.is_table(&path);
        match found {
            Ok(true) => Ok(Section {
                scenario: slf.clone().unbind(),
                path,
            }
            .into_pyobject(py)?
            .into_any()
            .unbind()),
            Ok(false) => Ok(this.get_value(py, &path)?.unbind()),
            Err(e) if e.is_instance_of::<PyKeyError>(py) => Err(PyAttributeError::new_err(
                format!("the scenario has no setting `{path}`"),
            )),
            Err(e) => Err(e),
        }
    }
}

#[pymethods]
impl PyScenario {
    /// Reads and validates the scenario file at ``path``.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let inner = py
            .detach(|| Scenario::load(&path))
            .map_err(|e| scenario_err(&e))?;
        Ok(Self {
            inner,
            origin: path.display().to_string(),
        })
    }

    /// A generated scenario, as ``mwmr-sim generate`` writes it, from keyword options:
    /// ``formation`` (``"grid"``, ``"line"``, ``"wedge"``, ``"circle"``, ``"random"``), ``robots``,
    /// ``spacing``, ``reference`` (``"line"``, ``"circle"``, ``"path"``), ``speed``, ``heading``,
    /// ``turn_radius``, ``start`` (``"at_rest"``, ``"moving"``), ``offset``, ``heading_error``,
    /// ``obstacles``, ``obstacle_radius``, ``duration``, ``seed``, ``name`` (docs/scenarios.md).
    ///
    /// Raises :class:`ScenarioError` naming the option that makes no scenario, ``TypeError`` for
    /// an unknown option.
    #[staticmethod]
    #[pyo3(signature = (**options))]
    fn generate(options: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let inner = crate::generate::generate_from_kwargs(options)?;
        Ok(Self {
            origin: format!("<generated {}>", inner.name),
            inner,
        })
    }

    /// Parses and validates a scenario from TOML text; ``origin`` names it in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, origin = "<string>"))]
    fn from_toml(text: &str, origin: &str) -> PyResult<Self> {
        let inner = Scenario::from_toml_str(text, origin).map_err(|e| scenario_err(&e))?;
        Ok(Self {
            inner,
            origin: origin.to_owned(),
        })
    }

    /// Makes a scenario from a dict shaped like the TOML file (as :meth:`to_dict` returns).
    #[staticmethod]
    fn from_dict(data: &Bound<'_, PyDict>) -> PyResult<Self> {
        let json = py_to_json(data.as_any(), "scenario")?;
        let tree = json_to_toml(json).unwrap_or_else(|| Value::Table(toml::Table::new()));
        let text = toml::to_string(&tree)
            .map_err(|e| Kind::Scenario.err(format!("cannot write the scenario as TOML: {e}")))?;
        let origin = "<dict>";
        let inner = Scenario::from_toml_str(&text, origin).map_err(|e| change_error(&e))?;
        Ok(Self {
            inner,
            origin: origin.to_owned(),
        })
    }

    /// The scenario as TOML text, which :meth:`from_toml` reads back to an equal scenario.
    fn to_toml(&self) -> PyResult<String> {
        self.inner.to_toml_string().map_err(|e| scenario_err(&e))
    }

    /// The scenario as nested dicts and lists, shaped like the TOML file.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        toml_to_py(py, &self.tree()?)
    }

    /// Validates the scenario again and returns its warnings (questionable but usable choices).
    fn validate(&self) -> PyResult<Vec<String>> {
        self.inner.validate().map_err(|e| scenario_err(&e))
    }

    /// The setting at a dotted path (``"pso.particles"``, ``"robots[0].position"``); sections
    /// come as dicts. ``KeyError`` if there is none.
    fn get<'py>(&self, py: Python<'py>, path: &str) -> PyResult<Bound<'py, PyAny>> {
        self.get_value(py, path)
    }

    /// Sets the setting at a dotted path (``None`` removes it, restoring its default). The whole
    /// scenario is validated again; on error nothing changes.
    fn set(&mut self, path: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_value(path, value)
    }

    /// Sets several settings at once, ``{path: value}``, validated together (for changes that
    /// are only consistent together, such as robots and formation offsets).
    fn update(&mut self, changes: &Bound<'_, PyDict>) -> PyResult<()> {
        let mut list = Vec::with_capacity(changes.len());
        for (k, v) in changes.iter() {
            let path: String = k.extract()?;
            let json = py_to_json(&v, &path)?;
            list.push((path, json));
        }
        self.apply(list)
    }

    /// An independent copy.
    fn copy(&self) -> Self {
        self.clone()
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyScenario>()
            .is_ok_and(|o| o.borrow().inner == self.inner)
    }

    /// Short name used in outputs.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    #[setter]
    fn set_name(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_value("name", value)
    }

    /// Simulated duration (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration
    }

    #[setter]
    fn set_duration(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_value("duration", value)
    }

    /// Seed of every random draw (uncertainty, disturbance, optimizers).
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }

    #[setter]
    fn set_seed(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_value("seed", value)
    }

    /// The preset named by the scenario (``"paper"``: the paper as printed), or ``None``.
    /// Setting one applies its values over the current settings (docs/scenarios.md, "Presets").
    #[getter]
    fn preset(&self) -> Option<String> {
        self.inner.preset.map(|p| p.as_str().to_owned())
    }

    #[setter]
    fn set_preset(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_value("preset", value)
    }

    /// Controller used by :func:`run` when none is given: ``"pso"``, ``"sqp"`` or ``"pid"``.
    #[getter]
    fn controller(&self) -> String {
        self.inner.controller.as_str().to_owned()
    }

    #[setter]
    fn set_controller(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_value("controller", value)
    }

    /// Number of sampling steps of a run, ``round(duration / robot.sample_time)``.
    #[getter]
    fn steps(&self) -> usize {
        self.inner.steps()
    }

    /// The static obstacles, as dicts (``shape``, ``center``, ``radius`` or ``length``,
    /// ``width``, ``angle``).
    #[getter]
    fn obstacles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        obstacles(py, &self.inner)
    }

    /// Settings sections (``pso``, ``dmpc``, ``robot``, ...) as live views; other settings as
    /// plain values (copies).
    fn __getattr__(slf: &Bound<'_, Self>, name: String) -> PyResult<Py<PyAny>> {
        if name.starts_with("__") {
            return Err(PyAttributeError::new_err(name));
        }
        Self::attribute(slf, name)
    }

    fn __dir__(&self) -> PyResult<Vec<String>> {
        let mut names: Vec<String> = match self.tree()? {
            Value::Table(t) => t.keys().cloned().collect(),
            _ => Vec::new(),
        };
        for extra in [
            "load",
            "from_toml",
            "from_dict",
            "to_toml",
            "to_dict",
            "validate",
            "get",
            "set",
            "update",
            "copy",
            "steps",
            "obstacles",
            "preset",
        ] {
            names.push(extra.to_owned());
        }
        names.sort();
        names.dedup();
        Ok(names)
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, robots={}, obstacles={}, duration={:?}, controller={:?}, seed={})",
            self.inner.name,
            self.inner.robots.len(),
            self.inner.obstacles.len(),
            self.inner.duration,
            self.inner.controller.as_str(),
            self.inner.seed
        )
    }
}

/// The obstacles of `scenario` as a list of dicts.
pub(crate) fn obstacles<'py>(py: Python<'py>, scenario: &Scenario) -> PyResult<Bound<'py, PyAny>> {
    let list = PyList::empty(py);
    for o in &scenario.obstacles {
        let v = Value::try_from(o)
            .map_err(|e| Kind::Scenario.err(format!("cannot write an obstacle: {e}")))?;
        list.append(toml_to_py(py, &v)?)?;
    }
    Ok(list.into_any())
}

/// A live view of one section of a :class:`Scenario` (``scenario.pso``, ``scenario.dmpc``, ...):
/// reading an attribute reads the scenario, setting one changes it (validated).
#[pyclass(module = "mwmr", name = "Section")]
#[derive(Debug)]
pub(crate) struct Section {
    scenario: Py<PyScenario>,
    path: String,
}

#[pymethods]
impl Section {
    fn __getattr__(&self, py: Python<'_>, name: String) -> PyResult<Py<PyAny>> {
        if name.starts_with("__") {
            return Err(PyAttributeError::new_err(name));
        }
        PyScenario::attribute(self.scenario.bind(py), format!("{}.{name}", self.path))
    }

    fn __setattr__(&self, py: Python<'_>, name: String, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let path = format!("{}.{name}", self.path);
        self.scenario.bind(py).borrow_mut().set_value(&path, value)
    }

    fn __getitem__(&self, py: Python<'_>, name: String) -> PyResult<Py<PyAny>> {
        self.scenario
            .bind(py)
            .borrow()
            .get_value(py, &format!("{}.{name}", self.path))
            .map(Bound::unbind)
    }

    fn __setitem__(&self, py: Python<'_>, name: String, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.__setattr__(py, name, value)
    }

    /// The section as a dict (a copy).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.scenario.bind(py).borrow().get_value(py, &self.path)
    }

    fn __dir__(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        let value = self.to_dict(py)?;
        let dict = value.cast::<PyDict>()?;
        let mut keys: Vec<String> = dict.keys().extract()?;
        keys.push("to_dict".to_owned());
        Ok(keys)
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "Section({:?}, {})",
            self.path,
            self.to_dict(py)?.repr()?
        ))
    }
}
