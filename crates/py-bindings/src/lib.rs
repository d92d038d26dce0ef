//! Python bindings of mwmr: the native module `mwmr._mwmr`, re-exported by the `mwmr` package.
//!
//! The module converts and nothing else: scenarios, runs, the robot model and the optimizer are
//! the Rust crates' (`dmpc`, `mwmr_model`, `pso`); here Python values become Rust values and
//! results become NumPy arrays. Long runs release the GIL and stop on Ctrl-C.

#![warn(missing_docs)]

mod compare;
mod convert;
mod errors;
mod generate;
mod model;
mod optimize;
mod run;
mod scenario;

use pyo3::prelude::*;

/// The native part of the `mwmr` package (import `mwmr`, not this module).
#[pymodule]
fn _mwmr(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<scenario::PyScenario>()?;
    m.add_class::<scenario::Section>()?;
    m.add_class::<run::PyRun>()?;
    m.add_class::<model::PyRobotModel>()?;
    m.add_class::<optimize::PsoResult>()?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(run::check_seed, m)?)?;
    m.add_function(wrap_pyfunction!(compare::compare, m)?)?;
    m.add_function(wrap_pyfunction!(optimize::pso_minimize, m)?)?;
    Ok(())
}
