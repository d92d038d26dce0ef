//! `Scenario.generate(...)`: the keyword arguments become the library's `GenerateOptions`
//! (`mwmr_dmpc::sim::generate`), so Python and `mwmr-sim generate` make the same scenarios.

use mwmr_dmpc::Scenario;
use mwmr_dmpc::sim::generate::{GenerateOptions, generate};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::py_to_json;
use crate::errors::{Kind, scenario_err};

/// The scenario `mwmr-sim generate` makes from the same options (keyword names as the
/// command line's, with `_` for `-`; enum values as strings: `formation="wedge"`).
pub(crate) fn generate_from_kwargs(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Scenario> {
    let json = match kwargs {
        Some(k) => py_to_json(k.as_any(), "generate")?,
        None => serde_json::Value::Object(serde_json::Map::new()),
    };
    let options: GenerateOptions = serde_json::from_value(json).map_err(|e| {
        let m = e.to_string();
        if m.starts_with("unknown field") {
            PyTypeError::new_err(format!("Scenario.generate(): {m}"))
        } else {
            Kind::Scenario.err(format!("Scenario.generate(): {m}"))
        }
    })?;
    generate(&options).map_err(|e| scenario_err(&e))
}
