//! A generic, parallel, bit-reproducible particle swarm optimiser over box bounds.
//!
//! This is Algorithm 2 of the paper (§3.2), which knows nothing of robots: it minimises any
//! [`Objective`] `J(x)`, `x ∈ [lower, upper] ⊂ ℝ^D`. Particle `i` has position `x_i`, velocity
//! `v_i`, personal best `Pbest_i`; the swarm shares the global best `Gbest`. Each move is
//!
//! ```text
//! v_i(nc+1) = w·v_i(nc) + c1·r1·(Pbest_i(nc) − x_i(nc)) + c2·r2·(Gbest(nc) − x_i(nc))   (34)
//! x_i(nc+1) = x_i(nc) + v_i(nc+1)                                                         (35)
//! w         = (w_max − w_min)(Nc_max − nc)/Nc_max + w_min                                 (36)
//! v_i,j     ← clamp(v_i,j, −v_max,j, v_max,j)                                             (37)
//! x_i,j     ← clamp(x_i,j, lower_j, upper_j)                                              (38)
//! ```
//!
//! with `r1, r2 ~ U[0, 1)` drawn once per particle and move, as (34) is printed (the default), or
//! afresh for every dimension as well ([`RandomCoefficients`]), (37) applied to the new velocity
//! before (35), and (38) to the new position.
//!
//! Choices where the paper is silent (each documented where it lives):
//! - **Counting**: `iterations` (`Nc_max`) is the number of evaluation rounds, so a solve makes
//!   exactly `particles × iterations` evaluations and `iterations − 1` moves.
//! - **Inertia**: (36) is indexed over the evaluated moves so that `w` runs from exactly `w_max`
//!   to exactly `w_min` ([`PsoOptions::inertia`]).
//! - **`v_max`**: a fraction of each dimension's range ([`PsoOptions::velocity_limit`]).
//! - **`Gbest` update**: Algorithm 2's in-loop update ([`GbestUpdate::Sequential`]) or once per
//!   round ([`GbestUpdate::Synchronous`], which can evaluate in parallel).
//! - **Non-finite costs** (NaN, ±∞) are read as `+∞` ([`objective::sanitize`]).
//! - **Randomness**: one Xoshiro256++ stream per particle, seeded from `(seed, particle)`, so
//!   results are bit-identical for any thread count (see `src/rng.rs`).
//! - **Speed**: where the processor has AVX2 (chosen at run time, in one file:
//!   `src/swarm/kernel_simd.rs`), the generator steps four particles' streams side by side and
//!   the moves are compiled for AVX2. Every path gives the same bits (no fused multiply-add is
//!   ever formed, and the vector uniforms are exact), so results do not depend on the processor
//!   either.
//!
//! The [`Pso`] workspace is allocated once and reused; a solve allocates nothing.
//!
//! ```
//! use mwmr_pso::{GbestUpdate, Pso, PsoOptions, test_functions::rastrigin};
//! let options = PsoOptions {
//!     gbest_update: GbestUpdate::Synchronous,
//!     parallel: true,
//!     ..PsoOptions::default()
//! };
//! let mut pso = Pso::new(&[-5.12; 28], &[5.12; 28], options)?;
//! let first = pso.minimize(&rastrigin, &[], 7)?.best_cost;
//! let again = pso.minimize(&rastrigin, &[], 7)?.best_cost;
//! assert_eq!(first.to_bits(), again.to_bits());
//! # Ok::<(), mwmr_pso::PsoError>(())
//! ```
//!
//! References: J. Kennedy, R. Eberhart, "Particle swarm optimization", ICNN 1995;
//! Y. Shi, R. Eberhart, "A modified particle swarm optimizer", ICEC 1998 (inertia weight);
//! D. Blackman, S. Vigna, "Scrambled linear pseudorandom number generators", 2021 (Xoshiro256++).

#![warn(missing_docs)]

mod error;
pub mod objective;
mod options;
mod rng;
#[cfg(target_arch = "x86_64")]
mod rng_simd;
mod swarm;
pub mod test_functions;

pub use error::PsoError;
pub use objective::{BatchObjective, Objective};
pub use options::{
    GbestUpdate, MAX_ITERATIONS, MAX_PARTICLES, MAX_SWARM_VALUES, PsoOptions, RandomCoefficients,
};
pub use swarm::{Pso, Solution, Status};
