//! `mwmr.run`: the closed loop of `mwmr_dmpc::sim::run::run`, with the GIL released, Ctrl-C honoured, and
//! the record returned as NumPy arrays (and its animation, `mwmr_dmpc::sim::animation`).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::str::FromStr;

use mwmr_dmpc::sim::animation::{Animation, AnimationOptions};
use mwmr_dmpc::sim::run::RunRecord;
use mwmr_dmpc::sim::with_threads;
use mwmr_dmpc::{ControllerKind, Scenario, SimError};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyInt};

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

/// A seed argument: an int in `0..=u64::MAX`. Out of range is a `ScenarioError` (a `ValueError`)
/// with the command line's message for `--seed` (`invalid value '-1' for 'seed': invalid digit
/// found in string`); not an int is a `TypeError`.
pub(crate) fn seed_arg(value: &Bound<'_, PyAny>, name: &str) -> PyResult<u64> {
    if let Ok(seed) = value.extract::<u64>() {
        return Ok(seed);
    }
    if value.is_instance_of::<PyInt>() && !value.is_instance_of::<PyBool>() {
        let text = value.str()?.to_string();
        // The same parse, so the same reason, as the command line's.
        return match text.parse::<u64>() {
            Ok(seed) => Ok(seed),
            Err(e) => Err(Kind::Scenario.err(format!("invalid value '{text}' for '{name}': {e}"))),
        };
    }
    Err(PyTypeError::new_err(format!(
        "`{name}` must be an int, found {}",
        value.get_type().name()?
    )))
}

/// ``_check_seed(value, name)``: ``value`` as a seed, or the error :func:`run` raises for it
/// (for ``mwmr.sweep``, which checks its seeds before sending any run away).
#[pyfunction]
#[pyo3(name = "_check_seed")]
pub(crate) fn check_seed(value: &Bound<'_, PyAny>, name: &str) -> PyResult<u64> {
    seed_arg(value, name)
}

/// The progress argument: `None` or `False` for none, `True` for a progress bar
/// (`mwmr._progress.Progress`, tqdm's when tqdm is installed), or a callable `(done, total)`.
/// The flag says whether the bar is ours to close.
fn progress_arg(
    progress: Option<&Bound<'_, PyAny>>,
    unit: &str,
) -> PyResult<Option<(Py<PyAny>, bool)>> {
    let Some(p) = progress.filter(|p| !p.is_none()) else {
        return Ok(None);
    };
    if let Ok(flag) = p.cast::<PyBool>() {
        if !flag.is_true() {
            return Ok(None);
        }
        let bar = p
            .py()
            .import("mwmr._progress")?
            .getattr("Progress")?
            .call1((unit,))?;
        return Ok(Some((bar.unbind(), true)));
    }
    if !p.is_callable() {
        return Err(PyTypeError::new_err(format!(
            "`progress` must be True, False, None or a callable (done, total), found {}",
            p.get_type().name()?
        )));
    }
    Ok(Some((p.clone().unbind(), false)))
}

/// Runs `work` with the GIL released, its `on_step` checking for signals (and calling
/// `progress`) every [`CHECK_EVERY`] steps. A panic inside is turned into `MwmrError`.
pub(crate) fn detached<T: Send>(
    py: Python<'_>,
    progress: Option<&Bound<'_, PyAny>>,
    work: impl FnOnce(&mut (dyn FnMut(usize, usize) -> bool + Send)) -> Result<T, SimError> + Send,
) -> PyResult<T> {
    let (progress, ours) = match progress_arg(progress, "steps")? {
        Some((p, ours)) => (Some(p), ours),
        None => (None, false),
    };
    let result = detached_with(py, progress.as_ref(), work);
    // Our bar is closed whatever the outcome; the run's own error comes first.
    let closed = match (&progress, ours) {
        (Some(bar), true) => bar.bind(py).call_method0("close").map(drop),
        _ => Ok(()),
    };
    result.and_then(|value| closed.map(|()| value))
}

fn detached_with<T: Send>(
    py: Python<'_>,
    progress: Option<&Py<PyAny>>,
    work: impl FnOnce(&mut (dyn FnMut(usize, usize) -> bool + Send)) -> Result<T, SimError> + Send,
) -> PyResult<T> {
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
/// ``steps`` for per-step quantities) and robots, and the summary figures.
///
/// :meth:`to_html` writes an animation of the run (one self-contained HTML page, as
/// ``mwmr-sim run --out`` writes ``animation.html``); in Jupyter a ``Run`` shows it inline.
#[pyclass(module = "mwmr", name = "Run", frozen)]
#[derive(Debug)]
pub(crate) struct PyRun {
    /// The summary: the same keys and values as the command line's ``--json``.
    #[pyo3(get)]
    summary: Py<PyAny>,
    /// The scenario that was run (a copy).
    #[pyo3(get)]
    scenario: Py<PyScenario>,
    /// Controller name (``"pso"``, ``"sqp"``, ``"pid"``).
    #[pyo3(get)]
    controller: String,
    /// Seed of the run.
    #[pyo3(get)]
    seed: u64,
    /// Number of sampling steps.
    #[pyo3(get)]
    steps: usize,
    /// Robot ids, in scenario order (the robot axis of every array).
    #[pyo3(get)]
    robot_ids: Vec<u32>,
    /// The obstacles, as dicts (as :attr:`Scenario.obstacles`).
    #[pyo3(get)]
    obstacles: Py<PyAny>,
    /// Sample times (s), shape ``(steps + 1,)``.
    #[pyo3(get)]
    time: Py<PyAny>,
    /// True poses ``(x, y, theta)``, shape ``(steps + 1, robots, 3)``.
    #[pyo3(get)]
    poses: Py<PyAny>,
    /// Wheel speeds (rad/s), shape ``(steps + 1, robots, 4)``.
    #[pyo3(get)]
    wheel_speeds: Py<PyAny>,
    /// Applied torques (N·m, after compensation and saturation, averaged over the period),
    /// shape ``(steps, robots, 4)``.
    #[pyo3(get)]
    torques: Py<PyAny>,
    /// Tracking targets ``x_r(t) + h_i(t)``, shape ``(steps + 1, robots, 3)``.
    #[pyo3(get)]
    desired_poses: Py<PyAny>,
    /// Tracking errors ``pose − desired``, heading wrapped to ``(−π, π]`` (what the RMS (52)
    /// sums), shape ``(steps + 1, robots, 3)``.
    #[pyo3(get)]
    errors: Py<PyAny>,
    /// World-frame velocities ``(vx, vy, omega)`` (m/s, rad/s), shape ``(steps + 1, robots, 3)``.
    #[pyo3(get)]
    velocities: Py<PyAny>,
    /// Distance from each robot to its nearest neighbour within ``R_det`` (m; ``inf`` with
    /// none), shape ``(steps + 1, robots)``.
    #[pyo3(get)]
    nearest: Py<PyAny>,
    /// Number of robot pairs closer than ``R_coll`` at each sample, shape ``(steps + 1,)``.
    #[pyo3(get)]
    close_pairs: Py<PyAny>,
    /// Smallest clearance of each robot to an obstacle surface (m; ``inf`` without obstacles),
    /// shape ``(steps + 1, robots)``.
    #[pyo3(get)]
    clearances: Py<PyAny>,
    /// Consensus error (53) (m²), shape ``(steps + 1,)``.
    #[pyo3(get)]
    consensus_error: Py<PyAny>,
    /// Solve wall time per robot and step (µs), shape ``(steps, robots)``.
    #[pyo3(get)]
    solve_time_us: Py<PyAny>,
    /// Age in steps of the oldest message each robot read at each step (1 on the perfect
    /// network, 0 with none), shape ``(steps, robots)``.
    #[pyo3(get)]
    message_age: Py<PyAny>,
    /// The animation's frames (not a Python attribute: see `to_html`).
    animation: Animation,
}

#[pymethods]
impl PyRun {
    /// Writes the animation of the run to ``path`` (an HTML file that needs no network: open it
    /// in a browser) and returns the path. The player shows the robots with their ids, trails,
    /// formation slots, the obstacles, the reference, the neighbour links within ``R_det`` and
    /// the ``R_coll`` rings (red on a violation), with play/pause, speed and a time slider.
    fn to_html(&self, py: Python<'_>, path: PathBuf) -> PyResult<PathBuf> {
        let html = py.detach(|| self.animation.to_html());
        std::fs::write(&path, html).map_err(|e| {
            pyo3::exceptions::PyOSError::new_err(format!("writing {}: {e}", path.display()))
        })?;
        Ok(path)
    }

    /// The animation for Jupyter: the page inside an ``iframe`` (its own document, so several
    /// runs can be shown in one notebook).
    fn _repr_html_(&self, py: Python<'_>) -> String {
        let html = py.detach(|| self.animation.to_html());
        let escaped = html
            .replace('&', "&amp;")
            .replace('"', "&quot;")
            .replace('<', "&lt;")
            .replace('>', "&gt;");
        format!(
            "<iframe srcdoc=\"{escaped}\" style=\"width: 100%; height: 720px; border: 0;\" \
             sandbox=\"allow-scripts\" title=\"mwmr run animation\"></iframe>"
        )
    }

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
    let nearest = flat(&record.nearest, 1, |d, o| o.push(*d));
    let close: Vec<f64> = record.close_pairs.iter().map(|&c| c as f64).collect();
    let clearances = flat(&record.clearances, 1, |d, o| o.push(*d));
    let solve = flat(&record.solve_time_us, 1, |d, o| o.push(*d));
    let ages = flat(&record.message_age, 1, |a, o| o.push(f64::from(*a)));
    let obstacles = obstacles(py, &scenario)?.unbind();
    let animation = py
        .detach(|| Animation::new(&scenario, &record, &AnimationOptions::default()))
        .map_err(|e| sim_err(&e))?;
    Ok(PyRun {
        summary: json_to_py(py, &summary)?.unbind(),
        controller: record.summary.controller.clone(),
        seed: record.summary.seed,
        steps,
        robot_ids: record.robot_ids,
        obstacles,
        time: array(py, record.time, &[samples])?.unbind(),
        poses: array(py, poses, &[samples, robots, 3])?.unbind(),
        wheel_speeds: array(py, wheels, &[samples, robots, 4])?.unbind(),
        torques: array(py, torques, &[steps, robots, 4])?.unbind(),
        desired_poses: array(py, desired, &[samples, robots, 3])?.unbind(),
        errors: array(py, errors, &[samples, robots, 3])?.unbind(),
        velocities: array(py, velocities, &[samples, robots, 3])?.unbind(),
        nearest: array(py, nearest, &[samples, robots])?.unbind(),
        close_pairs: array(py, close, &[samples])?.unbind(),
        clearances: array(py, clearances, &[samples, robots])?.unbind(),
        consensus_error: array(py, record.consensus_error, &[samples])?.unbind(),
        solve_time_us: array(py, solve, &[steps, robots])?.unbind(),
        message_age: array(py, ages, &[steps, robots])?.unbind(),
        scenario: Py::new(py, PyScenario::from_inner(scenario))?,
        animation,
    })
}

/// Runs ``scenario`` in closed loop and returns its :class:`Run`.
///
/// ``scenario`` is a :class:`Scenario` or the path of a scenario file. ``controller``
/// (``"pso"``, ``"sqp"`` or ``"pid"``) and ``seed`` default to the scenario's own, as on the
/// command line; ``run.summary`` then equals ``mwmr-sim run SCENARIO --json`` for the same
/// controller and seed (all but the timing fields ``solve_time_us`` and ``wall_time_s``).
/// ``progress=True`` shows a progress bar (tqdm's when tqdm is installed, which also draws in
/// notebooks; else a line on stderr); a callable ``progress(done, total)`` is called every 50
/// steps instead. Neither changes the results, nor does ``threads``, the number of worker
/// threads (default: every core). The GIL is released during the run; Ctrl-C stops it with
/// ``KeyboardInterrupt``.
///
/// Raises :class:`ScenarioError` for a scenario or controller that cannot be run or a seed
/// outside ``0..=2**64 - 1``, ``ValueError`` for ``threads`` outside ``1..=1024``, and
/// ``TypeError`` for arguments of the wrong type.
#[pyfunction]
#[pyo3(signature = (scenario, controller = None, seed = None, *, progress = None, threads = None))]
pub(crate) fn run(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    controller: Option<&str>,
    seed: Option<&Bound<'_, PyAny>>,
    progress: Option<&Bound<'_, PyAny>>,
    threads: Option<usize>,
) -> PyResult<PyRun> {
    let scenario = scenario_arg(py, scenario)?;
    let kind = controller_arg(controller, &scenario)?;
    let seed = match seed.filter(|s| !s.is_none()) {
        Some(s) => seed_arg(s, "seed")?,
        None => scenario.seed,
    };
    let record = detached(py, progress, |on_step| {
        with_threads(threads, || {
            mwmr_dmpc::sim::run::run(&scenario, kind, seed, on_step)
        })?
    })?;
    record_to_run(py, record, scenario)
}
