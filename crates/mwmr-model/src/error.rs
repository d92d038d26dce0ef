//! The crate's error type.
//!
//! Every constructor that takes user values ([`crate::RobotModel::new`], [`crate::Plant::new`],
//! [`crate::RobotParams::validate`], [`crate::PlantSettings::validate`]) reports a bad value as
//! an [`ModelError`] naming the field and what was expected, so that a scenario loader can show it
//! to users as is. Nothing in this crate panics on user values.

/// What can go wrong when building a model or a plant.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A real-valued parameter or setting is out of its domain (NaN and ±∞ always are).
    #[error("invalid parameter `{field}` = {value}: expected {expected}")]
    InvalidParameter {
        /// The field, as spelled in the settings file (nested fields with a dot).
        field: &'static str,
        /// The value that was given.
        value: f64,
        /// The domain the value must lie in.
        expected: &'static str,
    },
    /// An integer setting is out of its domain.
    #[error("invalid setting `{field}` = {value}: expected {expected}")]
    InvalidCount {
        /// The field, as spelled in the settings file (nested fields with a dot).
        field: &'static str,
        /// The value that was given.
        value: usize,
        /// The domain the value must lie in.
        expected: &'static str,
    },
    /// A matrix that must be symmetric positive definite is not (for valid parameters this
    /// cannot happen for the nominal mass matrix, since `M_n ⪰ J_w I`).
    #[error("matrix `{matrix}` is not symmetric positive definite")]
    NotPositiveDefinite {
        /// Which matrix.
        matrix: &'static str,
    },
}

/// Checks one real value; `ok` is evaluated by the caller on a value already known finite.
pub(crate) fn check(
    field: &'static str,
    value: f64,
    ok: impl FnOnce(f64) -> bool,
    expected: &'static str,
) -> Result<(), ModelError> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(ModelError::InvalidParameter {
            field,
            value,
            expected,
        })
    }
}
