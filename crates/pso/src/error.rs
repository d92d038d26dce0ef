//! The crate's one error type: bad input, never an optimisation outcome.
//!
//! A solve that merely ran out of iterations is not an error; it is reported through
//! [`Status`](crate::Status) in the [`Solution`](crate::Solution).

/// Everything that can be wrong with the options, bounds or warm starts handed to [`Pso`](crate::Pso).
///
/// Every variant names the option or argument at fault and what was expected.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PsoError {
    /// A field of [`PsoOptions`](crate::PsoOptions) has a value outside its domain.
    #[error("invalid option `{field}`: expected {expected}, found {found}")]
    InvalidOption {
        /// The field of `PsoOptions`, e.g. `"particles"`.
        field: &'static str,
        /// What the field must satisfy.
        expected: &'static str,
        /// The offending value (or values, for relations between fields).
        found: String,
    },
    /// `lower` and `upper` are empty: the search space needs at least one dimension.
    #[error("invalid bounds: `lower` and `upper` are empty (need at least one dimension)")]
    EmptyBounds,
    /// A bound vector has the wrong length.
    #[error("invalid bounds: `{field}` has {found} entries, expected {expected}")]
    BoundsLength {
        /// `"lower"` or `"upper"`.
        field: &'static str,
        /// The length required (the other bound's length, or the workspace's dimension).
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A bound is NaN or infinite.
    #[error("invalid bounds: `{field}[{index}]` = {value} is not finite")]
    NonFiniteBound {
        /// `"lower"` or `"upper"`.
        field: &'static str,
        /// The dimension.
        index: usize,
        /// The value given.
        value: f64,
    },
    /// `lower[index] > upper[index]`, or their difference overflows.
    #[error(
        "invalid bounds: expected `lower[{index}]` <= `upper[{index}]` with a finite range, \
         found lower = {lower}, upper = {upper}"
    )]
    InvertedBounds {
        /// The dimension.
        index: usize,
        /// `lower[index]`.
        lower: f64,
        /// `upper[index]`.
        upper: f64,
    },
    /// A warm start does not have one entry per dimension.
    #[error(
        "invalid warm start: `warm_starts[{index}]` has {found} entries, expected dim = {expected}"
    )]
    WarmStartLength {
        /// Which warm start.
        index: usize,
        /// The workspace's dimension.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A warm start has a NaN entry (infinite entries are clamped into the box like any other).
    #[error("invalid warm start: `warm_starts[{index}][{component}]` is NaN, expected a number")]
    WarmStartNaN {
        /// Which warm start.
        index: usize,
        /// Which entry.
        component: usize,
    },
    /// More warm starts than particles.
    #[error("invalid warm starts: {found} given, expected at most `particles` = {expected}")]
    TooManyWarmStarts {
        /// `options.particles`.
        expected: usize,
        /// The number given.
        found: usize,
    },
}
