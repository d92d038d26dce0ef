//! The controller library's error type.

use mwmr_model::ModelError;
use mwmr_pso::PsoError;

/// Errors of the DMPC crate. Bad input is an error; a solver that stops early is a
/// [`crate::controller::SolveStatus`], not an error.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DmpcError {
    /// A setting has a value outside its domain.
    #[error("invalid setting `{field}`: expected {expected}")]
    InvalidSetting {
        /// The dotted path of the setting, e.g. `dmpc.horizon`.
        field: &'static str,
        /// What was expected.
        expected: &'static str,
    },
    /// The robot model rejected its parameters.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The optimizer rejected its options.
    #[error(transparent)]
    Pso(#[from] PsoError),
}
