//! The harness's error type.

use crate::error::DmpcError;
use crate::sim::scenario::ScenarioError;
use mwmr_model::ModelError;
use mwmr_pso::PsoError;

/// Errors of a run, a comparison or a scenario. Bad input is an error; a solver that stops early
/// is a [`crate::SolveStatus`], and a run that fails inside a comparison is a row of its table.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A scenario is malformed or inconsistent.
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
    /// A controller, the model or the optimizer rejected its settings.
    #[error(transparent)]
    Dmpc(#[from] DmpcError),
    /// The run was stopped by its caller (e.g. Ctrl-C).
    #[error("run interrupted")]
    Interrupted,
    /// The transport between the world and its agents failed as a whole (a lone agent that does
    /// not answer is not an error: its step is counted unanswered).
    #[error("transport: {0}")]
    Transport(String),
    /// A worker-thread count out of its domain, or a pool the system refused.
    #[error("{0}")]
    Threads(String),
    /// A robot's true state stopped being finite: the run stops rather than report NaN.
    #[error(
        "robot {robot}'s state is not finite after step {step} (t = {time} s): the run diverged; \
         check the scenario's initial states, gains and limits"
    )]
    Diverged {
        /// The robot's id.
        robot: crate::messages::RobotId,
        /// The step whose plant advance produced it.
        step: usize,
        /// Its time (s).
        time: f64,
    },
}

impl From<ModelError> for SimError {
    fn from(e: ModelError) -> Self {
        SimError::Dmpc(DmpcError::Model(e))
    }
}

impl From<PsoError> for SimError {
    fn from(e: PsoError) -> Self {
        SimError::Dmpc(DmpcError::Pso(e))
    }
}
