//! The swarm's state and Algorithm 2's rounds over it: serial with a synchronous `Gbest`,
//! parallel (the same rounds, one task per particle), and sequential (Algorithm 2 as printed).
//!
//! Layout: every per-particle quantity is one contiguous row-major `Vec<f64>` of
//! `particles × dim` (positions, velocities, personal bests), plus one `Vec` of per-particle
//! scalars each, all allocated once ([`Swarm::new`]) and reused by every solve.

use rayon::prelude::*;

use super::bounds::Bounds;
use super::kernel::{
    MoveCoefficients, MoveRows, Start, move_particle, place_warm, start_particle, update_pbest,
};
use super::kernel_simd::{draw_initial, fill_pairs, fill_rows, first_minimum_below, move_rows};
use crate::objective::{BatchObjective, Objective, sanitize};
use crate::options::{PsoOptions, RandomCoefficients};
use crate::rng::{Stream, particle_stream};

/// Positions, velocities, personal and global bests and random streams of a swarm.
#[derive(Debug)]
pub(crate) struct Swarm {
    dim: usize,
    /// Positions `x_i`, row-major `particles × dim`.
    x: Vec<f64>,
    /// Velocities `v_i`, same layout.
    v: Vec<f64>,
    /// Personal bests `Pbest_i`, same layout (row `i` is stale while `fresh[i]`).
    pbest: Vec<f64>,
    /// `J(Pbest_i)`.
    pbest_cost: Vec<f64>,
    /// `Pbest_i` is `x_i`, and its row is written at the particle's next move
    /// ([`update_pbest`]).
    fresh: Vec<bool>,
    /// Costs of the current positions (scratch for the serial paths).
    cost: Vec<f64>,
    /// `Gbest` (kept apart from `pbest` so moves can read it while rows are written).
    gbest: Vec<f64>,
    gbest_cost: f64,
    streams: Vec<Stream>,
    /// Draws made for a round of serial moves with `r` per dimension (`particles × dim`),
    /// before their arithmetic is dispatched ([`MoveRows`]).
    draws: Vec<u64>,
    /// Each particle's `(r1, r2)` for a round of serial moves, likewise: the `r1` of all, then
    /// the `r2` of all.
    pairs: Vec<f64>,
}

/// What a round needs besides the swarm: the box, the options and the history to extend.
pub(crate) struct Rounds<'a> {
    pub(crate) bounds: &'a Bounds,
    pub(crate) options: &'a PsoOptions,
    pub(crate) history: &'a mut Vec<f64>,
}

impl Swarm {
    /// A swarm of `particles` in `dim` dimensions.
    pub(crate) fn new(particles: usize, dim: usize) -> Self {
        let n = particles;
        Self {
            dim,
            x: vec![0.0; n * dim],
            v: vec![0.0; n * dim],
            pbest: vec![0.0; n * dim],
            pbest_cost: vec![f64::INFINITY; n],
            fresh: vec![false; n],
            cost: vec![f64::INFINITY; n],
            gbest: vec![0.0; dim],
            gbest_cost: f64::INFINITY,
            streams: (0..n).map(|i| particle_stream(0, i)).collect(),
            draws: vec![0; n * dim],
            pairs: vec![0.0; 2 * n],
        }
    }

    /// Resizes to `particles`, reallocating only if they grow.
    pub(crate) fn resize(&mut self, particles: usize) {
        let (n, d) = (particles, self.dim);
        self.x.resize(n * d, 0.0);
        self.v.resize(n * d, 0.0);
        self.pbest.resize(n * d, 0.0);
        self.pbest_cost.resize(n, f64::INFINITY);
        self.fresh.resize(n, false);
        self.cost.resize(n, f64::INFINITY);
        self.streams.resize_with(n, || particle_stream(0, 0));
        self.draws.resize(n * d, 0);
        self.pairs.resize(2 * n, 0.0);
    }

    /// `Gbest` and its cost.
    pub(crate) fn gbest(&self) -> (&[f64], f64) {
        (&self.gbest, self.gbest_cost)
    }

    /// Forgets the last solve's `Gbest` (the particles are reset in their first round).
    pub(crate) fn reset(&mut self) {
        self.gbest_cost = f64::INFINITY;
    }

    /// Algorithm 2 line 2 for every particle at once (the paths that evaluate whole rounds):
    /// the warm starts, then the drawn particles ([`draw_initial`]). The same numbers as
    /// [`start_particle`] for each.
    pub(crate) fn start_all(&mut self, bounds: &Bounds, start: Start<'_>) {
        let d = self.dim;
        let warm = start.warm_starts.len();
        let rows = self.x.chunks_exact_mut(d).zip(self.v.chunks_exact_mut(d));
        for (i, ((x, v), stream)) in rows.zip(&mut self.streams).enumerate().take(warm) {
            *stream = particle_stream(start.seed, i);
            place_warm(x, v, start.warm_starts[i], bounds);
        }
        let (x, v) = (&mut self.x[warm * d..], &mut self.v[warm * d..]);
        draw_initial(x, v, &mut self.streams[warm..], bounds, start.seed, warm);
    }

    /// Synchronous `Gbest`: evaluate the round, then refresh `Gbest`, then move everyone.
    pub(crate) fn run_synchronous<E: Evaluate>(&mut self, r: Rounds<'_>, eval: &mut E) {
        for nc in 1..=r.options.iterations {
            if nc > 1 {
                self.move_all(r.bounds, coefficients(r.options, nc - 1));
            }
            self.evaluate_all(eval, nc == 1);
            self.update_gbest_from_all(nc == 1);
            r.history.push(self.gbest_cost);
        }
    }

    /// The rounds of [`run_synchronous`](Self::run_synchronous) with each particle's start or
    /// move, evaluation and personal-best update fused into one task on rayon's current pool
    /// ([`particle_round`]). Every task touches only its own rows and stream and reads the
    /// previous round's `Gbest`, so the result is bit-identical to the serial path.
    ///
    /// (The serial path does not fuse: back-to-back evaluations of a latency-bound objective
    /// overlap in the processor, and a move between them breaks that overlap.)
    pub(crate) fn run_parallel<O>(&mut self, r: Rounds<'_>, objective: &O, start: Start<'_>)
    where
        O: Objective + ?Sized,
    {
        let d = self.dim;
        let min_len = r
            .options
            .particles
            .div_ceil(4 * rayon::current_num_threads());
        for nc in 1..=r.options.iterations {
            let prelude = if nc == 1 {
                Prelude::Start(start)
            } else {
                Prelude::Move(coefficients(r.options, nc - 1))
            };
            let (gbest, bounds) = (&self.gbest, r.bounds);
            (
                self.x.par_chunks_exact_mut(d),
                self.v.par_chunks_exact_mut(d),
                self.pbest.par_chunks_exact_mut(d),
                self.pbest_cost.par_iter_mut(),
                self.fresh.par_iter_mut(),
                self.streams.par_iter_mut(),
            )
                .into_par_iter()
                .enumerate()
                .with_min_len(min_len)
                .for_each(|(i, (x, v, p, pc, fresh, s))| {
                    particle_round(i, x, v, p, pc, fresh, s, prelude, gbest, bounds, objective);
                });
            self.update_gbest_from_all(nc == 1);
            r.history.push(self.gbest_cost);
        }
    }

    /// Algorithm 2 as printed. Round 1 (lines 3–10): evaluate all, then `Gbest(1)`; every
    /// particle then makes its first move towards `Gbest(1)` (the pseudo-code omits this move,
    /// which would leave round 2 re-evaluating round 1's points). Rounds `nc ≥ 2`
    /// (lines 13–30): per particle, evaluate, update `Pbest_i`, update `Gbest` at once, then
    /// move by (34)–(38) — skipped in the last round, whose moves would never be evaluated.
    pub(crate) fn run_sequential<E: Evaluate>(&mut self, r: Rounds<'_>, eval: &mut E) {
        let (d, iterations) = (self.dim, r.options.iterations);
        self.evaluate_all(eval, true);
        self.update_gbest_from_all(true);
        r.history.push(self.gbest_cost);
        if iterations > 1 {
            self.move_all(r.bounds, coefficients(r.options, 1));
        }
        for nc in 2..=iterations {
            let k = coefficients(r.options, nc);
            for i in 0..r.options.particles {
                let rows = i * d..(i + 1) * d;
                let c = sanitize(eval.one(&self.x[rows.clone()]));
                let (x, p) = (&mut self.x[rows.clone()], &mut self.pbest[rows]);
                let fresh = &mut self.fresh[i];
                update_pbest(c, &mut self.pbest_cost[i], fresh, false);
                if c < self.gbest_cost {
                    self.gbest.copy_from_slice(x);
                    self.gbest_cost = c;
                }
                if nc < iterations {
                    let v = &mut self.v[i * d..(i + 1) * d];
                    let (b, s) = (r.bounds, &mut self.streams[i]);
                    move_particle(x, v, p, fresh, &self.gbest, b, k, s);
                }
            }
            r.history.push(self.gbest_cost);
        }
    }

    /// Evaluates every particle and updates the personal bests.
    fn evaluate_all<E: Evaluate>(&mut self, eval: &mut E, first: bool) {
        eval.all(&self.x, self.dim, &mut self.cost);
        let bests = self.pbest_cost.iter_mut().zip(&mut self.fresh);
        for (c, (pc, fresh)) in self.cost.iter_mut().zip(bests) {
            *c = sanitize(*c);
            update_pbest(*c, pc, fresh, first);
        }
    }

    /// Algorithm 2 line 10 / 19 for a whole round: `Gbest` from the personal bests (the lowest
    /// index wins ties, so the choice does not depend on evaluation order). In round 1 it is
    /// set outright, to particle 0 if every cost is `+∞`.
    fn update_gbest_from_all(&mut self, first: bool) {
        let c0 = self.pbest_cost[0];
        let best = if first {
            Some(first_minimum_below(&self.pbest_cost, c0).unwrap_or((0, c0)))
        } else {
            first_minimum_below(&self.pbest_cost, self.gbest_cost)
        };
        if let Some((i, best_cost)) = best {
            let d = self.dim;
            let rows = if self.fresh[i] { &self.x } else { &self.pbest };
            self.gbest.copy_from_slice(&rows[i * d..(i + 1) * d]);
            self.gbest_cost = best_cost;
        }
    }

    /// Moves every particle towards the current `Gbest`: the draws first, then the arithmetic
    /// ([`MoveRows`]). The same numbers as [`move_particle`] for each.
    fn move_all(&mut self, bounds: &Bounds, k: MoveCoefficients) {
        match k.random {
            RandomCoefficients::PerParticle => {
                let (r1, r2) = self.pairs.split_at_mut(self.streams.len());
                fill_pairs(&mut self.streams, r1, r2);
            }
            RandomCoefficients::PerDimension => fill_rows(&mut self.streams, &mut self.draws),
        }
        move_rows(MoveRows {
            x: &mut self.x,
            v: &mut self.v,
            pbest: &mut self.pbest,
            fresh: &mut self.fresh,
            gbest: &self.gbest,
            bounds,
            k,
            pairs: &self.pairs,
            draws: &self.draws,
        });
    }
}

/// The coefficients of the move made after evaluation round `nc`.
fn coefficients(options: &PsoOptions, nc: usize) -> MoveCoefficients {
    MoveCoefficients {
        w: options.inertia(nc),
        c1: options.c1,
        c2: options.c2,
        random: options.random_coefficients,
    }
}

/// What a particle does before its evaluation in a round.
#[derive(Clone, Copy)]
enum Prelude<'a> {
    /// Round 1: start ([`start_particle`]).
    Start(Start<'a>),
    /// Later rounds: move towards the previous round's `Gbest`.
    Move(MoveCoefficients),
}

/// One particle's share of a synchronous round: start or move, evaluate, update `Pbest_i`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn particle_round<O: Objective + ?Sized>(
    i: usize,
    x: &mut [f64],
    v: &mut [f64],
    pbest: &mut [f64],
    pbest_cost: &mut f64,
    fresh: &mut bool,
    stream: &mut Stream,
    prelude: Prelude<'_>,
    gbest: &[f64],
    bounds: &Bounds,
    objective: &O,
) {
    let first = match prelude {
        Prelude::Start(start) => {
            start_particle(i, x, v, stream, bounds, start);
            true
        }
        Prelude::Move(k) => {
            move_particle(x, v, pbest, fresh, gbest, bounds, k, stream);
            false
        }
    };
    let c = sanitize(objective.cost(x));
    update_pbest(c, pbest_cost, fresh, first);
}

/// How the serial paths evaluate points: one at a time or a block of rows.
pub(crate) trait Evaluate {
    fn all(&mut self, x: &[f64], dim: usize, costs: &mut [f64]);
    fn one(&mut self, x: &[f64]) -> f64;
}

/// An [`Objective`], one point at a time.
pub(crate) struct PointEval<'a, O: ?Sized>(pub(crate) &'a O);

impl<O: Objective + ?Sized> Evaluate for PointEval<'_, O> {
    #[inline]
    fn all(&mut self, x: &[f64], dim: usize, costs: &mut [f64]) {
        for (row, c) in x.chunks_exact(dim).zip(costs) {
            *c = self.0.cost(row);
        }
    }
    #[inline]
    fn one(&mut self, x: &[f64]) -> f64 {
        self.0.cost(x)
    }
}

/// A [`BatchObjective`]: a whole round per call, or a single row.
pub(crate) struct BatchEval<'a, B: ?Sized>(pub(crate) &'a mut B);

impl<B: BatchObjective + ?Sized> Evaluate for BatchEval<'_, B> {
    fn all(&mut self, x: &[f64], dim: usize, costs: &mut [f64]) {
        self.0.cost_batch(x, dim, costs);
    }
    fn one(&mut self, x: &[f64]) -> f64 {
        let mut c = [f64::INFINITY];
        self.0.cost_batch(x, x.len(), &mut c);
        c[0]
    }
}
