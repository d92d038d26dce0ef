//! `mwmr.compare`: several controllers over several seeds, `mwmr_dmpc::sim::compare::compare_with_progress`.

use std::str::FromStr;

use mwmr_dmpc::ControllerKind;
use mwmr_dmpc::sim::with_threads;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyInt, PyString};

use crate::convert::json_to_py;
use crate::errors::Kind;
use crate::run::{detached, scenario_arg, seed_arg};

/// Controller names: one string or an iterable of strings.
fn controllers_arg(controllers: &Bound<'_, PyAny>) -> PyResult<Vec<ControllerKind>> {
    let names: Vec<String> = if controllers.is_instance_of::<PyString>() {
        vec![controllers.extract()?]
    } else {
        controllers
            .try_iter()
            .map_err(|_| {
                PyTypeError::new_err("`controllers` must be a string or an iterable of strings")
            })?
            .map(|c| c.and_then(|c| c.extract::<String>()))
            .collect::<PyResult<_>>()?
    };
    if names.is_empty() {
        return Err(
            Kind::Scenario.err("`controllers` is empty: expected at least one of pso, sqp, pid")
        );
    }
    names
        .iter()
        .map(|n| ControllerKind::from_str(n).map_err(|e| Kind::Scenario.err(e)))
        .collect()
}

/// Seeds: a count `n` (the scenario's seed and the next `n − 1`, as the command line's
/// `--seeds`) or an iterable of seeds.
fn seeds_arg(seeds: &Bound<'_, PyAny>, first: u64) -> PyResult<Vec<u64>> {
    let list: Vec<u64> = if seeds.is_instance_of::<PyInt>() {
        let n = seed_arg(seeds, "seeds")?;
        (0..n).map(|k| first.wrapping_add(k)).collect()
    } else {
        seeds
            .try_iter()
            .map_err(|_| {
                PyTypeError::new_err("`seeds` must be a count or an iterable of non-negative ints")
            })?
            .map(|s| s.and_then(|s| seed_arg(&s, "seeds")))
            .collect::<PyResult<_>>()?
    };
    if list.is_empty() {
        return Err(Kind::Scenario.err("`seeds` is empty: expected at least one seed"));
    }
    Ok(list)
}

/// Runs every controller with every seed and returns the comparison table as a dict.
///
/// ``controllers`` defaults to ``("pso", "sqp", "pid")``; ``seeds`` is a count ``n`` (the
/// scenario's seed and the next ``n - 1``, as ``mwmr-sim compare --seeds n``; default 5) or an
/// iterable of seeds. The dict equals ``mwmr-sim compare --json``: ``controllers`` holds each
/// controller's mean ± std of the paper's indices beside the paper's value, ``runs`` one flat
/// record per run (``pandas.DataFrame(table["runs"])``), ``paper`` the paper's table when the
/// scenario names one. A run that fails is recorded in its row, not raised. ``threads`` is the
/// number of worker threads (default: every core; ``ValueError`` outside ``1..=1024``), which
/// never changes the results. The GIL is released; Ctrl-C stops with ``KeyboardInterrupt``.
#[pyfunction]
#[pyo3(signature = (scenario, controllers = None, seeds = None, *, progress = None, threads = None))]
pub(crate) fn compare<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    controllers: Option<&Bound<'py, PyAny>>,
    seeds: Option<&Bound<'py, PyAny>>,
    progress: Option<&Bound<'py, PyAny>>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let scenario = scenario_arg(py, scenario)?;
    let kinds = match controllers {
        Some(c) if !c.is_none() => controllers_arg(c)?,
        _ => ControllerKind::ALL.to_vec(),
    };
    let seeds = match seeds {
        Some(s) if !s.is_none() => seeds_arg(s, scenario.seed)?,
        _ => (0..5).map(|k| scenario.seed.wrapping_add(k)).collect(),
    };
    let comparison = detached(py, progress, |on_step| {
        with_threads(threads, || {
            mwmr_dmpc::sim::compare::compare_with_progress(
                &scenario,
                &kinds,
                &seeds,
                &mut |_, _| true,
                on_step,
            )
        })?
    })?;
    let json = serde_json::to_value(&comparison)
        .map_err(|e| Kind::Mwmr.err(format!("cannot write the comparison: {e}")))?;
    json_to_py(py, &json)
}
