//! Fixtures shared by the tests of `mwmr-model`: the model with the paper's parameters and the
//! plant settings for one uncertainty mode.

// Each test binary uses a part of the fixtures.
#![allow(dead_code)]

use mwmr_model::{PlantSettings, RobotModel, RobotParams, UncertaintyMode, UncertaintySettings};

/// The prediction model with the paper's parameters (Table 1).
pub fn model() -> RobotModel {
    RobotModel::new(RobotParams::default()).unwrap()
}

/// The default plant settings (§4) with uncertainty `mode`; `UncertaintyMode::None` is the
/// nominal plant, with neither model uncertainty nor disturbance.
pub fn plant_settings(mode: UncertaintyMode) -> PlantSettings {
    PlantSettings {
        uncertainty: UncertaintySettings {
            mode,
            ..UncertaintySettings::default()
        },
        ..PlantSettings::default()
    }
}
