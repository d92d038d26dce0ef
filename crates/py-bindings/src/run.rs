//! `mwmr.run`: the closed loop of `mwmr_dmpc::sim::run::run`, with the GIL released, Ctrl-C honoured, and
//! the record returned as NumPy arrays.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::str::FromStr;

use mwmr_dmpc::sim::run::RunRecord;
use mwmr_dmpc::{ControllerKind, Scenario, SimError};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;

use crate::convert::{array, json_to_py};
use crate::errors::{Kind, scenario_err, sim_err};
use crate::scenario::{PyScenario, obstacles};

/// How often (steps) a run re-attaches to the interpreter to check for Ctrl-C and report
/// progress: often enough to stop within a fraction of a second, rarely enough to cost nothing.
pub(crate) const CHECK_EVERY: usize = 50;

/// The scenario argument: a `Scenario` or the path of a scenario file.
pub(crate) fn scenario_arg(py: Python<'_>, scenario: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    if let Ok(s) = scenario.cast::<PyScenario>() {
        return Ok(s.borrow().inner.clone());
    }
    match scenario.extract::<PathBuf>() {
        Ok(path) => py
            .detach(|| Scenario::load(&path))
            .map_err(|e| scenario_err(&e)),
        Err(_) => Err(PyTypeError::new_err(format!(
            "`scenario` must be a mwmr.Scenario or the path of a scenario file, found {}",
            scenario.get_type().name()?
        ))),
    }
}

/// The controller argument: `None` for the scenario's own, else its name.
pub(crate) fn controller_arg(name: Option<&str>, scenario: &Scenario) -> PyResult<ControllerKind> {
    match name {
        None => Ok(scenario.controller),
        Some(name) => ControllerKind::from_str(name).map_err(|e| Kind::Scenario.err(e)),
    }
}

/// Runs `work` with the GIL released, its `on_step` checking for signals (and calling
/// `progress`) every [`CHECK_EVERY`] steps. A panic inside is turned into `MwmrError`.
pub(crate) fn detached<T: Send>(
    py: Python<'_>,
    progress: Option<&Bound<'_, PyAny>>,
    work: impl FnOnce(&mut dyn FnMut(usize, usize) -> bool) -> Result<T, SimError> + Send,
) -> PyResult<T> {
    let progress: Option<Py<PyAny>> = progress
        .filter(|p| !p.is_none())
        .map(|p| p.clone().unbind());
    let mut stopped: Option<PyErr> = None;
    let outcome = py.detach(|| {
        let mut on_step = |done: usize, total: usize| -> bool {
            if !done.is_multiple_of(CHECK_EVERY) && done != total {
                return true;
            }
            let checked = Python::attach(|py| {
                py.check_signals()?;
                if let Some(p) = &progress {
                    p.bind(py).call1((done, total))?;
                }
                Ok::<(), PyErr>(())
            });
            match checked {
                Ok(()) => true,
                Err(e) => {
                    stopped = Some(e);
                    false
                }
            }
        };
        catch_unwind(AssertUnwindSafe(|| work(&mut on_step)))
    });
    match outcome {
        Ok(Ok(value)) => {
            // A signal that arrived during the last steps.
            py.check_signals()?;
            Ok(value)
        }
        Ok(Err(SimError::Interrupted)) if stopped.is_some() => {
            Err(stopped.unwrap_or_else(|| sim_err(&SimError::Interrupted)))
        }
        Ok(Err(e)) => Err(sim_err(&e)),
        Err(panic) => {
            let what = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_owned()))
                .unwrap_or_else(|| "unknown panic".to_owned());
            Err(Kind::Mwmr.err(format!("internal error (please report it): {what}")))
        }
    }
}

/// The record of one closed-loop run: NumPy arrays over time (``steps + 1`` samples, or
/// ``steps`` for per-step quantities), robots and pairs, and the summary figures.
#[pyclass(module = "mwmr", name = "Run", frozen, get_all)]
#[derive(Debug)]
pub(crate) struct PyRun {
    /// The summary: the same keys and values as the command line's ``--json``.
    summary: Py<PyAny>,
    /// The scenario that was run (a copy).
    scenario: Py<PyScenario>,
    /// Controller name (``"pso"``, ``"sqp"``, ``"pid"``).
    controller: String,
    /// Seed of the run.
    seed: u64,
    /// Number of sampling steps.
    steps: usize,
    /// Robot ids, in scenario order (the robot axis of every array).
    robot_ids: Vec<u32>,
    /// Robot-index pairs ``(i, j)``, ``i < j``, in order (0, 1), (0, 2), ... (the pair axis).
    pairs: Vec<(usize, usize)>,
    /// The obstacles, as dicts (as :attr:`Scenario.obstacles`).
    obstacles: Py<PyAny>,
    /// Sample times (s), shape ``(steps + 1,)``.
    time: Py<PyAny>,
    /// True poses ``(x, y, theta)``, shape ``(steps + 1, robots, 3)``.
    poses: Py<PyAny>,
    /// Wheel speeds (rad/s), shape ``(steps + 1, robots, 4)``.
    wheel_speeds: Py<PyAny>,
    /// Applied torques (N·m, after compensation and saturation, averaged over the period),
    /// shape ``(steps, robots, 4)``.
    torques: Py<PyAny>,
    /// Tracking targets ``x_r(t) + h_i(t)``, shape ``(steps + 1, robots, 3)``.
    desired_poses: Py<PyAny>,
    /// Tracking errors ``pose − desired``, heading wrapped to ``(−π, π]`` (what the RMS (52)
    /// sums), shape ``(steps + 1, robots, 3)``.
    errors: Py<PyAny>,
    /// World-frame velocities ``(vx, vy, omega)`` (m/s, rad/s), shape ``(steps + 1, robots, 3)``.
    velocities: Py<PyAny>,
    /// Distances of the robot pairs (m), shape ``(steps + 1, pairs)``.
    distances: Py<PyAny>,
    /// Smallest clearance of each robot to an obstacle surface (m; ``inf`` without obstacles),
    /// shape ``(steps + 1, robots)``.
    clearances: Py<PyAny>,
    /// Consensus error (53) (m²), shape ``(steps + 1,)``.
    consensus_error: Py<PyAny>,
    /// Solve wall time per robot and step (µs), shape ``(steps, robots)``.
    solve_time_us: Py<PyAny>,
}

#[pymethods]
impl PyRun {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "Run(scenario={:?}, controller={:?}, seed={}, robots={}, steps={})",
            self.scenario.bind(py).borrow().inner.name,
            self.controller,
            self.seed,
            self.robot_ids.len(),
            self.steps
        ))
    }
}

fn flat<T>(rows: &[Vec<T>], width: usize, mut put: impl FnMut(&T, &mut Vec<f64>)) -> Vec<f64> {
    let mut out = Vec::with_capacity(rows.iter().map(Vec::len).sum::<usize>() * width);
    for row in rows {
        for item in row {
            put(item, &mut out);
        }
    }
    out
}

/// The record as a `Run`.
pub(crate) fn record_to_run(
    py: Python<'_>,
    record: RunRecord,
    scenario: Scenario,
) -> PyResult<PyRun> {
    let robots = record.robot_ids.len();
    let samples = record.time.len();
    let steps = record.torques.len();
    let pairs = record.pairs.len();
    let summary = serde_json::to_value(&record.summary)
        .map_err(|e| Kind::Mwmr.err(format!("cannot write the summary: {e}")))?;
    let poses = flat(&record.states, 3, |s, o| {
        o.extend_from_slice(s.pose.as_slice())
    });
    let wheels = flat(&record.states, 4, |s, o| {
        o.extend_from_slice(s.wheel_speeds.as_slice());
    });
    let torques = flat(&record.torques, 4, |u, o| o.extend_from_slice(u.as_slice()));
    let desired = flat(&record.desired, 3, |p, o| o.extend_from_slice(p.as_slice()));
    let errors = flat(&record.errors, 3, |p, o| o.extend_from_slice(p.as_slice()));
    let velocities = flat(&record.velocities, 3, |v, o| {
        o.extend_from_slice(v.as_slice())
    });
    let distances = flat(&record.distances, 1, |d, o| o.push(*d));
    let clearances = flat(&record.clearances, 1, |d, o| o.push(*d));
    let solve = flat(&record.solve_time_us, 1, |d, o| o.push(*d));
    let obstacles = obstacles(py, &scenario)?.unbind();
    Ok(PyRun {
        summary: json_to_py(py, &summary)?.unbind(),
        controller: record.summary.controller.clone(),
        seed: record.summary.seed,
        steps,
        robot_ids: record.robot_ids,
        pairs: record.pairs,
        obstacles,
        time: array(py, record.time, &[samples])?.unbind(),
        poses: array(py, poses, &[samples, robots, 3])?.unbind(),
        wheel_speeds: array(py, wheels, &[samples, robots, 4])?.unbind(),
        torques: array(py, torques, &[steps, robots, 4])?.unbind(),
        desired_poses: array(py, desired, &[samples, robots, 3])?.unbind(),
        errors: array(py, errors, &[samples, robots, 3])?.unbind(),
        velocities: array(py, velocities, &[samples, robots, 3])?.unbind(),
        distances: array(py, distances, &[samples, pairs])?.unbind(),
        clearances: array(py, clearances, &[samples, robots])?.unbind(),
        consensus_error: array(py, record.consensus_error, &[samples])?.unbind(),
        solve_time_us: array(py, solve, &[steps, robots])?.unbind(),
        scenario: Py::new(py, PyScenario::from_inner(scenario))?,
    })
}

/// Runs ``scenario`` in closed loop and returns its :class:`Run`.
///
/// ``scenario`` is a :class:`Scenario` or the path of a scenario file. ``controller``
/// (``"pso"``, ``"sqp"`` or ``"pid"``) and ``seed`` default to the scenario's own, as on the
/// command line; ``run.summary`` then equals ``mwmr-sim run SCENARIO --json`` for the same
/// controller and seed (all but the timing fields ``solve_time_us`` and ``wall_time_s``).
/// ``progress(done, total)`` is called every 50 steps. The GIL is released during the run;
/// Ctrl-C stops it with ``KeyboardInterrupt``.
///
/// Raises :class:`ScenarioError` for a scenario or controller that cannot be run, and
/// ``TypeError`` for arguments of the wrong type.
#[pyfunction]
#[pyo3(signature = (scenario, controller = None, seed = None, *, progress = None))]
pub(crate) fn run(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    controller: Option<&str>,
    seed: Option<u64>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyRun> {
    let scenario = scenario_arg(py, scenario)?;
    let kind = controller_arg(controller, &scenario)?;
    let seed = seed.unwrap_or(scenario.seed);
    let record = detached(py, progress, |on_step| {
        mwmr_dmpc::sim::run::run(&scenario, kind, seed, on_step)
    })?;
    record_to_run(py, record, scenario)
}
