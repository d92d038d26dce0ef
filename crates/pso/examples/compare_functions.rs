//! Quality and time of this PSO on the 28-D test problems, as JSON on stdout: the Rust side
//! of `benches/pyswarms/compare.py`, which runs the same table with pyswarms.
//!
//! ```text
//! cargo run --release -p mwmr-pso --example compare_functions -- [--seeds 20] [--w 0.65]
//!     [--r per-particle|per-dimension]
//! ```
//!
//! `--w W` fixes the inertia (`w_max = w_min = W`), as pyswarms' `GlobalBestPSO` has a fixed
//! `w`; without it the paper's schedule 0.9 → 0.4 runs. `--r per-dimension` draws `r1`, `r2`
//! afresh for every dimension, as pyswarms does (default: once per particle and move, (34) as
//! printed, the crate's default). All else is the crate's default:
//! c1 = c2 = 2, v_max = 0.1 × range, positions clamped to the box, Synchronous `Gbest`
//! (pyswarms' update), serial. `iterations` counts evaluation rounds, as pyswarms' `iters`.

use std::time::Instant;

use mwmr_pso::test_functions::{SuiteProblem, standard_suite};
use mwmr_pso::{Pso, PsoOptions, RandomCoefficients};

const D: usize = 28;

/// The shift used by the tests and by `compare.py`: `a · sin(1.3 j + 0.7)`.
fn main() -> Result<(), mwmr_pso::PsoError> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
    };
    let seeds: u64 = arg("--seeds").map_or(20, |s| s.parse().expect("--seeds N"));
    let fixed_w: Option<f64> = arg("--w").map(|s| s.parse().expect("--w W"));
    let random = match arg("--r").map(String::as_str) {
        None | Some("per-particle") => RandomCoefficients::PerParticle,
        Some("per-dimension") => RandomCoefficients::PerDimension,
        Some(other) => panic!("--r: expected per-particle or per-dimension, found {other:?}"),
    };
    let mut rows = Vec::new();
    for SuiteProblem {
        name,
        objective: f,
        half_width: half,
    } in &standard_suite(D)
    {
        for iterations in [5usize, 100] {
            let mut options = PsoOptions {
                iterations,
                random_coefficients: random,
                ..PsoOptions::default()
            };
            if let Some(w) = fixed_w {
                (options.w_max, options.w_min) = (w, w);
            }
            let mut pso = Pso::new(&[-half; D], &[*half; D], options)?;
            let mut costs = Vec::new();
            let start = Instant::now();
            for seed in 0..seeds {
                costs.push(pso.minimize(f.as_ref(), &[], seed)?.best_cost);
            }
            let seconds = start.elapsed().as_secs_f64() / seeds as f64;
            let mean = costs.iter().sum::<f64>() / costs.len() as f64;
            costs.sort_by(f64::total_cmp);
            let median = costs[costs.len() / 2];
            rows.push(format!(
                "{{\"function\": \"{name}\", \"dim\": {D}, \"particles\": 50, \"iterations\": {iterations}, \
                 \"evaluations\": {}, \"seeds\": {seeds}, \"mean_best\": {mean:e}, \"median_best\": {median:e}, \
                 \"ms_per_solve\": {:.6}}}",
                50 * iterations,
                seconds * 1e3
            ));
        }
    }
    let w = fixed_w.map_or("\"0.9->0.4\"".to_string(), |w| w.to_string());
    let r = match random {
        RandomCoefficients::PerParticle => "per-particle",
        RandomCoefficients::PerDimension => "per-dimension",
    };
    println!(
        "{{\"optimizer\": \"mwmr-pso\", \"w\": {w}, \"r\": \"{r}\", \"rows\": [\n  {}\n]}}",
        rows.join(",\n  ")
    );
    Ok(())
}
