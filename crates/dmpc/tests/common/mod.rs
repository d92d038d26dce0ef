//! Fixtures shared by the tests of `mwmr-dmpc`: the paper's robot model, scenario builders and the
//! example files (`scenarios`), Example 1's pieces (`example1`), observations (`observations`) and
//! the recorded single-step problems (`gap_problems`). The benches and examples include this module
//! by path (`#[path = "../tests/common/mod.rs"] mod common;`), so every fixture is written once.

// Each test binary, bench and example uses a part of the fixtures and of the re-exports below.
#![allow(dead_code, unused_imports)]

pub mod example1;
pub mod gap_problems;
pub mod observations;
pub mod scenarios;

pub use observations::lone_leader_observation;
pub use scenarios::{
    diagonal_line, exact_plant, example_path, line_along_x, load_scenario, lone_leader,
    position_rms_after, repo_root, robot, scenario_path,
};

use mwmr_model::{RobotModel, RobotParams};

/// The prediction model with the paper's parameters (Table 1).
pub fn model() -> RobotModel {
    RobotModel::new(RobotParams::default()).expect("paper parameters are valid")
}
