//! The swarm workspace [`Pso`]: its constructor, settings and solves (Algorithm 2).
//!
//! Its parts, each in a sibling file: the box and velocity limits (`bounds`), one particle's
//! arithmetic (`kernel`) and its target-specific versions (`kernel_simd`), the rounds of a
//! solve over the whole swarm (`rounds`), and what a solve returns (`solution`).

mod bounds;
mod kernel;
mod kernel_simd;
mod rounds;
mod solution;

pub use solution::{Solution, Status};

use bounds::{Bounds, check_bounds};
use kernel::Start;
use rounds::{BatchEval, PointEval, Rounds, Swarm};

use crate::error::PsoError;
use crate::objective::{BatchObjective, Objective};
use crate::options::{GbestUpdate, PsoOptions};

/// The swarm's workspace: allocated once in [`new`](Self::new), reused by every solve; no
/// allocation per iteration or per solve.
///
/// Memory: `4 × particles × dim` 8-byte numbers (positions, velocities, personal bests and a
/// round's draws), `7 × dim + 4 × particles` more, `particles` 32-byte random streams and flags,
/// and `iterations` history entries — about 48 KiB for the paper's 50 particles in 28-D.
#[derive(Debug)]
pub struct Pso {
    options: PsoOptions,
    dim: usize,
    bounds: Bounds,
    swarm: Swarm,
    solution: Solution,
}

impl Pso {
    /// A workspace for the box `lower ≤ x ≤ upper` (one entry per dimension).
    ///
    /// # Errors
    /// Invalid `options` (see [`PsoOptions::validate`]), empty bounds, bounds of different
    /// lengths, non-finite bounds, or `lower[j] > upper[j]`.
    pub fn new(lower: &[f64], upper: &[f64], options: PsoOptions) -> Result<Self, PsoError> {
        options.validate()?;
        let bounds = Bounds::new(lower, upper, options.velocity_limit)?;
        let dim = lower.len();
        if options.particles.saturating_mul(dim) > crate::options::MAX_SWARM_VALUES {
            return Err(PsoError::InvalidOption {
                field: "particles",
                expected: "particles × dimension at most 50000000",
                found: format!("{} × {dim}", options.particles),
            });
        }
        Ok(Self {
            dim,
            bounds,
            swarm: Swarm::new(options.particles, dim),
            solution: Solution {
                best_position: vec![0.0; dim],
                best_cost: f64::INFINITY,
                evaluations: 0,
                history: Vec::with_capacity(options.iterations),
                status: Status::MaxIterations,
            },
            options,
        })
    }

    /// The problem's dimension `D`.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The options the workspace was built with.
    #[must_use]
    pub fn options(&self) -> &PsoOptions {
        &self.options
    }

    /// The current lower bounds.
    #[must_use]
    pub fn lower(&self) -> &[f64] {
        &self.bounds.lower
    }

    /// The current upper bounds.
    #[must_use]
    pub fn upper(&self) -> &[f64] {
        &self.bounds.upper
    }

    /// The last solve's result (meaningless before the first solve).
    #[must_use]
    pub fn solution(&self) -> &Solution {
        &self.solution
    }

    /// Replaces the box (same dimension), e.g. when a controller's input limits change.
    /// Does not allocate.
    ///
    /// # Errors
    /// Bounds of a length other than [`dim`](Self::dim), non-finite, or `lower[j] > upper[j]`;
    /// the workspace is unchanged on error.
    pub fn set_bounds(&mut self, lower: &[f64], upper: &[f64]) -> Result<(), PsoError> {
        if lower.len() != self.dim {
            return Err(PsoError::BoundsLength {
                field: "lower",
                expected: self.dim,
                found: lower.len(),
            });
        }
        check_bounds(lower, upper)?;
        let b = &mut self.bounds;
        b.lower.copy_from_slice(lower);
        b.upper.copy_from_slice(upper);
        b.derive(self.options.velocity_limit);
        Ok(())
    }

    /// Replaces the options, reallocating only if `particles` or `iterations` grow.
    ///
    /// # Errors
    /// Invalid options (see [`PsoOptions::validate`]); the workspace is unchanged on error.
    pub fn set_options(&mut self, options: PsoOptions) -> Result<(), PsoError> {
        options.validate()?;
        self.swarm.resize(options.particles);
        let h = &mut self.solution.history;
        h.reserve(options.iterations.saturating_sub(h.len()));
        self.bounds.derive(options.velocity_limit);
        self.options = options;
        Ok(())
    }

    /// Minimises `objective` over the box: Algorithm 2 with (34)–(38).
    ///
    /// `warm_starts`: zero or more initial candidates, each of length [`dim`](Self::dim) and
    /// clamped into the box; they replace the first particles (with zero initial velocity),
    /// the rest are drawn uniformly in the box. A warm start is evaluated in round 1, so the
    /// result is never worse than the best of them. `seed` fixes all of the solve's
    /// randomness: the same inputs and seed give the bit-identical [`Solution`] whatever the
    /// thread count or the `parallel` switch.
    ///
    /// ```
    /// use mwmr_pso::{Pso, PsoOptions};
    /// let sphere = |x: &[f64]| x.iter().map(|v| (v - 1.0) * (v - 1.0)).sum::<f64>();
    /// let options = PsoOptions { iterations: 60, ..PsoOptions::default() };
    /// let mut pso = Pso::new(&[-5.0; 4], &[5.0; 4], options)?;
    /// let solution = pso.minimize(&sphere, &[], 42)?;
    /// assert!(solution.best_cost < 1e-3);
    /// assert_eq!(solution.evaluations, 50 * 60);
    /// # Ok::<(), mwmr_pso::PsoError>(())
    /// ```
    ///
    /// # Errors
    /// A warm start of the wrong length or containing NaN, or more warm starts than particles.
    pub fn minimize<O: Objective + ?Sized>(
        &mut self,
        objective: &O,
        warm_starts: &[&[f64]],
        seed: u64,
    ) -> Result<&Solution, PsoError> {
        self.initialise(warm_starts)?;
        let start = Start { seed, warm_starts };
        let (swarm, bounds) = (&mut self.swarm, &self.bounds);
        let rounds = Rounds {
            bounds,
            options: &self.options,
            history: &mut self.solution.history,
        };
        match (self.options.gbest_update, self.options.parallel) {
            // All rounds inside one job on the pool: each round's fork then starts from a worker
            // thread, instead of a caller outside the pool waking a worker and sleeping on a
            // latch every round (a few µs each, more than a 50-particle round of a fast objective).
            (GbestUpdate::Synchronous, true) => {
                rayon::scope(|_| swarm.run_parallel(rounds, objective, start));
            }
            (GbestUpdate::Synchronous, false) => {
                swarm.start_all(bounds, start);
                swarm.run_synchronous(rounds, &mut PointEval(objective));
            }
            (GbestUpdate::Sequential, _) => {
                swarm.start_all(bounds, start);
                swarm.run_sequential(rounds, &mut PointEval(objective));
            }
        }
        Ok(self.finish())
    }

    /// As [`minimize`](Self::minimize), with an objective that evaluates many points per call
    /// (see [`BatchObjective`] for the shapes it receives). `options.parallel` is ignored.
    /// Gives the same result as `minimize` for the same cost function and seed.
    ///
    /// # Errors
    /// As [`minimize`](Self::minimize).
    pub fn minimize_batch<B: BatchObjective + ?Sized>(
        &mut self,
        objective: &mut B,
        warm_starts: &[&[f64]],
        seed: u64,
    ) -> Result<&Solution, PsoError> {
        self.initialise(warm_starts)?;
        let (swarm, bounds) = (&mut self.swarm, &self.bounds);
        swarm.start_all(bounds, Start { seed, warm_starts });
        let rounds = Rounds {
            bounds,
            options: &self.options,
            history: &mut self.solution.history,
        };
        let mut eval = BatchEval(objective);
        match self.options.gbest_update {
            GbestUpdate::Synchronous => swarm.run_synchronous(rounds, &mut eval),
            GbestUpdate::Sequential => swarm.run_sequential(rounds, &mut eval),
        }
        Ok(self.finish())
    }

    /// Checks the warm starts before touching state, then resets `Gbest` and the history. The
    /// particles themselves are reset in their first round.
    fn initialise(&mut self, warm_starts: &[&[f64]]) -> Result<(), PsoError> {
        let (n, d) = (self.options.particles, self.dim);
        if warm_starts.len() > n {
            return Err(PsoError::TooManyWarmStarts {
                expected: n,
                found: warm_starts.len(),
            });
        }
        for (index, w) in warm_starts.iter().enumerate() {
            if w.len() != d {
                return Err(PsoError::WarmStartLength {
                    index,
                    expected: d,
                    found: w.len(),
                });
            }
            if let Some(component) = w.iter().position(|c| c.is_nan()) {
                return Err(PsoError::WarmStartNaN { index, component });
            }
        }
        self.swarm.reset();
        self.solution.history.clear();
        Ok(())
    }

    fn finish(&mut self) -> &Solution {
        let (gbest, gbest_cost) = self.swarm.gbest();
        let s = &mut self.solution;
        s.best_position.copy_from_slice(gbest);
        s.best_cost = gbest_cost;
        s.evaluations = self.options.particles * self.options.iterations;
        s.status = if gbest_cost.is_finite() {
            Status::MaxIterations
        } else {
            Status::NoFiniteCost
        };
        &self.solution
    }
}
