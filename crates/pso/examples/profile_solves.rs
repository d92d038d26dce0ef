//! A solve loop to profile or count instructions with, 28-D, default options:
//!
//! ```text
//! cargo build --release -p mwmr-pso --example profile_solves
//! valgrind --tool=callgrind target/release/examples/profile_solves [SOLVES] [OBJECTIVE] [R]
//! ```
//!
//! `SOLVES` (default 400) solves with seeds `0..SOLVES` of `OBJECTIVE`: `sphere` (default) or
//! `free` (`x₀² + x₂₇`, nearly no work: what is left is the optimiser's own), with `r1`, `r2`
//! `per-particle` (default) or `per-dimension`. Prints a checksum of the best costs (the same bits
//! from one implementation to the next, if the streams are unchanged) and the wall time per
//! particle update. Divide callgrind's instruction count by `SOLVES` for a per-solve figure.

use std::time::Instant;

use mwmr_pso::{Pso, PsoOptions, RandomCoefficients};

fn main() -> Result<(), mwmr_pso::PsoError> {
    let args: Vec<String> = std::env::args().collect();
    let solves: u64 = args
        .get(1)
        .map_or(400, |s| s.parse().expect("SOLVES: a count"));
    let free = match args.get(2).map(String::as_str) {
        None | Some("sphere") => false,
        Some("free") => true,
        Some(other) => panic!("OBJECTIVE: expected sphere or free, found {other:?}"),
    };
    let random_coefficients = match args.get(3).map(String::as_str) {
        None | Some("per-particle") => RandomCoefficients::PerParticle,
        Some("per-dimension") => RandomCoefficients::PerDimension,
        Some(other) => panic!("R: expected per-particle or per-dimension, found {other:?}"),
    };
    let objective = |x: &[f64]| {
        if free {
            x[0] * x[0] + x[27]
        } else {
            x.iter().map(|v| v * v).sum::<f64>()
        }
    };
    let options = PsoOptions {
        random_coefficients,
        ..PsoOptions::default()
    };
    let updates = (options.particles * options.iterations) as f64 * solves as f64;
    let mut pso = Pso::new(&[-5.12; 28], &[5.12; 28], options)?;
    let mut checksum = 0.0;
    let start = Instant::now();
    for seed in 0..solves {
        checksum += pso.minimize(&objective, &[], seed)?.best_cost;
    }
    let ns = start.elapsed().as_secs_f64() * 1e9 / updates;
    println!("checksum {checksum:.9}, {ns:.1} ns per particle update");
    Ok(())
}
