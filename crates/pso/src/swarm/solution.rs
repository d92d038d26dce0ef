//! What a solve returns: the best point, its cost and history, and why the solve stopped.

/// Why a solve stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// All `iterations` rounds ran and at least one evaluation was finite.
    MaxIterations,
    /// All `iterations` rounds ran but every evaluation was NaN or ±∞: `best_cost` is `+∞` and
    /// `best_position` is the first particle's initial position (a point of the box, nothing more).
    NoFiniteCost,
}

/// The result of a solve, owned by the [`Pso`](crate::Pso) workspace and overwritten by the next solve.
#[derive(Clone, Debug)]
pub struct Solution {
    /// `Gbest(Nc_max)`: the best point evaluated, inside the bounds.
    pub best_position: Vec<f64>,
    /// Its cost (after [sanitising](crate::objective::sanitize): `+∞` if no cost was finite).
    pub best_cost: f64,
    /// Objective evaluations made: always `particles × iterations`.
    pub evaluations: usize,
    /// `J(Gbest)` after each evaluation round; `iterations` entries, never increasing.
    pub history: Vec<f64>,
    /// Why the solve stopped.
    pub status: Status,
}
