//! The swarm's settings: the paper's values by default, validated before use.

use serde::{Deserialize, Serialize};

use crate::error::PsoError;

/// When the global best `Gbest` is refreshed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GbestUpdate {
    /// Once per round, after every particle has been evaluated (classic global-best PSO).
    /// Evaluations within a round are independent, so they can run in parallel.
    Synchronous,
    /// Algorithm 2 as printed: `Gbest` is refreshed inside the particle loop (line 19), right
    /// after each evaluation, and the particle then moves towards it (lines 20–21). Later
    /// particles of the same round see the improvement at once; evaluations are serial.
    Sequential,
}

/// How the random factors `r1`, `r2` of (34) are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RandomCoefficients {
    /// Fresh `r1`, `r2` for every particle, move **and dimension** (Kennedy & Eberhart's
    /// original PSO, Shi & Eberhart's inertia-weight PSO, pyswarms): each coordinate is pulled
    /// towards `Pbest` and `Gbest` by its own random amount.
    PerDimension,
    /// Two scalars `r1`, `r2` per particle and move, shared by all dimensions: (34) as printed
    /// ("`r1, r2` are random numbers"). The move then stays in the span of the velocity and of
    /// the directions to `Pbest` and `Gbest`, and it needs 2 draws per move instead of `2·D`.
    PerParticle,
}

/// Largest swarm accepted ([`PsoOptions::particles`]).
pub const MAX_PARTICLES: usize = 100_000;
/// Largest number of rounds accepted ([`PsoOptions::iterations`]).
pub const MAX_ITERATIONS: usize = 1_000_000;
/// Largest `particles × dimension` a workspace holds (four such arrays of `f64`: 1.6 GB).
pub const MAX_SWARM_VALUES: usize = 50_000_000;

/// Settings of a [`Pso`](crate::Pso) swarm.
///
/// `Default` gives the paper's values (§4: `M_pop = 50`, `Nc_max = 5`, `w_max = 0.9`,
/// `w_min = 0.4`, `c1 = c2 = 2`) plus this crate's choices where the paper is silent.
/// Deserialising fills missing fields from `Default` and rejects unknown ones, so a TOML
/// file need only name what differs from the paper.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PsoOptions {
    /// Population size `M_pop`. Default `50`. Must be in `1..=100000`.
    pub particles: usize,
    /// `Nc_max`: evaluation rounds, so exactly `particles × iterations` evaluations per solve
    /// (as pyswarms counts `iters`; docs/paper-map.md §3.2). Default `5`. Must be in `1..=1000000`.
    pub iterations: usize,
    /// Inertia weight of the first move, `w_max` in (36). Default `0.9`. Finite, ≥ 0, ≥ `w_min`.
    pub w_max: f64,
    /// Inertia weight of the last move, `w_min` in (36). Default `0.4`. Finite, ≥ 0.
    pub w_min: f64,
    /// Cognitive factor `c1` of (34). Default `2.0`. Finite, ≥ 0.
    pub c1: f64,
    /// Social factor `c2` of (34). Default `2.0`. Finite, ≥ 0.
    pub c2: f64,
    /// `v_max,j` of (37) as a fraction of dimension `j`'s range; not in the paper, default `0.1`
    /// (docs/paper-map.md, "v_max"). Finite, > 0.
    pub velocity_limit: f64,
    /// When `Gbest` is refreshed. Default [`GbestUpdate::Synchronous`], Algorithm 2's is
    /// [`GbestUpdate::Sequential`] (docs/paper-map.md, "Gbest update").
    pub gbest_update: GbestUpdate,
    /// How `r1`, `r2` of (34) are drawn. Default [`RandomCoefficients::PerParticle`], (34) as
    /// printed (docs/paper-map.md, "r1, r2").
    pub random_coefficients: RandomCoefficients,
    /// Evaluate the swarm on rayon's current thread pool, with bit-identical results. Default
    /// `false` (the DMPC layer parallelises across agents); requires
    /// [`GbestUpdate::Synchronous`]; ignored by [`Pso::minimize_batch`](crate::Pso::minimize_batch).
    pub parallel: bool,
}

impl Default for PsoOptions {
    fn default() -> Self {
        Self {
            particles: 50,
            iterations: 5,
            w_max: 0.9,
            w_min: 0.4,
            c1: 2.0,
            c2: 2.0,
            velocity_limit: 0.1,
            gbest_update: GbestUpdate::Synchronous,
            random_coefficients: RandomCoefficients::PerParticle,
            parallel: false,
        }
    }
}

fn non_negative(field: &'static str, value: f64) -> Result<(), PsoError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(PsoError::InvalidOption {
            field,
            expected: "a finite number >= 0",
            found: value.to_string(),
        })
    }
}

impl PsoOptions {
    /// Checks every field and the relations between them.
    ///
    /// # Errors
    /// [`PsoError::InvalidOption`] naming the first offending field: `particles` or
    /// `iterations` zero; `w_max`, `w_min`, `c1`, `c2` negative or not finite; `w_min > w_max`;
    /// `velocity_limit` not finite or ≤ 0; `parallel` with [`GbestUpdate::Sequential`].
    pub fn validate(&self) -> Result<(), PsoError> {
        if self.particles == 0 || self.particles > MAX_PARTICLES {
            return Err(PsoError::InvalidOption {
                field: "particles",
                expected: "an integer in 1..=100000",
                found: self.particles.to_string(),
            });
        }
        if self.iterations == 0 || self.iterations > MAX_ITERATIONS {
            return Err(PsoError::InvalidOption {
                field: "iterations",
                expected: "an integer in 1..=1000000",
                found: self.iterations.to_string(),
            });
        }
        non_negative("w_max", self.w_max)?;
        non_negative("w_min", self.w_min)?;
        non_negative("c1", self.c1)?;
        non_negative("c2", self.c2)?;
        if self.w_min > self.w_max {
            return Err(PsoError::InvalidOption {
                field: "w_min",
                expected: "w_min <= w_max",
                found: format!("w_min = {} > w_max = {}", self.w_min, self.w_max),
            });
        }
        if !(self.velocity_limit.is_finite() && self.velocity_limit > 0.0) {
            return Err(PsoError::InvalidOption {
                field: "velocity_limit",
                expected: "a finite number > 0 (fraction of each dimension's range)",
                found: self.velocity_limit.to_string(),
            });
        }
        if self.parallel && self.gbest_update == GbestUpdate::Sequential {
            return Err(PsoError::InvalidOption {
                field: "parallel",
                expected: "false when gbest_update = sequential (each evaluation depends on \
                           the Gbest left by the previous one); use gbest_update = synchronous",
                found: "true".into(),
            });
        }
        Ok(())
    }

    /// Inertia weight of the move made after evaluation round `nc` (`1 ≤ nc < iterations`).
    ///
    /// Eq. (36), `w = (w_max − w_min)(Nc_max − nc)/Nc_max + w_min`, indexed over the moves that
    /// are actually evaluated: with `K = iterations − 1` moves, move `nc` uses
    /// `w = w_max − (w_max − w_min)(nc − 1)/(K − 1)`, so the first move uses exactly `w_max` and
    /// the last exactly `w_min` (with a single move, `w_max`). Read literally with
    /// `nc = 1 … Nc_max − 1`, (36) would never reach either end (0.8 … 0.5 for the paper's values).
    #[must_use]
    pub fn inertia(&self, nc: usize) -> f64 {
        let moves = self.iterations.saturating_sub(1);
        if moves <= 1 {
            return self.w_max;
        }
        let t = (nc.saturating_sub(1)) as f64 / (moves - 1) as f64;
        self.w_max - (self.w_max - self.w_min) * t
    }
}
