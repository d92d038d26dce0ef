//! What the swarm minimises: a per-point cost ([`Objective`]) or a whole-swarm batch cost
//! ([`BatchObjective`]).
//!
//! Costs that are NaN or ±∞ are read as `+∞` (see [`sanitize`]): such a point never becomes a
//! personal or global best, so one bad evaluation cannot poison the swarm. (`-∞` is included on
//! purpose: it would otherwise win every comparison and pin the swarm to a broken point.)

/// A cost function over one point of the box, `J(x)`. Lower is better.
///
/// `Sync` so that the swarm can evaluate particles on several threads when
/// [`PsoOptions::parallel`](crate::PsoOptions::parallel) is set. Any
/// `Fn(&[f64]) -> f64 + Sync` closure is an `Objective`.
pub trait Objective: Sync {
    /// The cost at `x` (`x.len()` is the problem's dimension). NaN and ±∞ are read as `+∞`.
    fn cost(&self, x: &[f64]) -> f64;
}

impl<F: Fn(&[f64]) -> f64 + Sync> Objective for F {
    #[inline]
    fn cost(&self, x: &[f64]) -> f64 {
        self(x)
    }
}

/// A cost function that evaluates many points at once, for callers that vectorise
/// (e.g. NumPy behind the Python binding).
///
/// `positions` is row-major, `costs.len()` points × `dim`; write one cost per row into `costs`.
/// With [`GbestUpdate::Synchronous`](crate::GbestUpdate::Synchronous) each call holds the whole
/// swarm; with [`GbestUpdate::Sequential`](crate::GbestUpdate::Sequential) the first round is one
/// call for the whole swarm and every later evaluation is a call with a single row.
/// Any `FnMut(&[f64], usize, &mut [f64])` closure is a `BatchObjective`.
pub trait BatchObjective {
    /// Fill `costs[k]` with the cost of row `k` of `positions`. NaN and ±∞ are read as `+∞`.
    fn cost_batch(&mut self, positions: &[f64], dim: usize, costs: &mut [f64]);
}

impl<F: FnMut(&[f64], usize, &mut [f64])> BatchObjective for F {
    #[inline]
    fn cost_batch(&mut self, positions: &[f64], dim: usize, costs: &mut [f64]) {
        self(positions, dim, costs)
    }
}

/// The swarm's reading of a cost: finite values unchanged, NaN and ±∞ as `+∞`.
#[inline]
#[must_use]
pub fn sanitize(cost: f64) -> f64 {
    if cost.is_finite() {
        cost
    } else {
        f64::INFINITY
    }
}
