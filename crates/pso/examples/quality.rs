//! Mean best cost over seeds for Sequential vs Synchronous `Gbest` updates (and, with
//! `--vmax a,b,c`, several velocity limits) on the 28-D test problems.
//!
//! `cargo run --release -p mwmr-pso --example quality -- [--seeds 50] [--vmax 0.5]
//! [--random per_dimension|per_particle]`

use mwmr_pso::test_functions::{SuiteProblem, standard_suite};
use mwmr_pso::{GbestUpdate, Pso, PsoOptions, RandomCoefficients};

const D: usize = 28;

fn main() -> Result<(), mwmr_pso::PsoError> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .map(|i| args[i + 1].clone())
    };
    let seeds: u64 = arg("--seeds").map_or(50, |s| s.parse().expect("--seeds N"));
    let vmaxes: Vec<f64> = arg("--vmax").map_or(vec![PsoOptions::default().velocity_limit], |s| {
        s.split(',')
            .map(|v| v.parse().expect("--vmax a,b"))
            .collect()
    });
    let random = match arg("--random").as_deref() {
        None | Some("per_dimension") => RandomCoefficients::PerDimension,
        Some("per_particle") => RandomCoefficients::PerParticle,
        Some(other) => panic!("--random per_dimension|per_particle, found {other}"),
    };
    println!("| function | particles × iterations | v_max | sequential mean | synchronous mean |");
    println!("|---|---|---|---|---|");
    for SuiteProblem {
        name,
        objective: f,
        half_width: half,
    } in &standard_suite(D)
    {
        for iterations in [5, 100] {
            for &velocity_limit in &vmaxes {
                let mut means = [0.0; 2];
                for (k, update) in [GbestUpdate::Sequential, GbestUpdate::Synchronous]
                    .into_iter()
                    .enumerate()
                {
                    let options = PsoOptions {
                        iterations,
                        velocity_limit,
                        gbest_update: update,
                        random_coefficients: random,
                        ..PsoOptions::default()
                    };
                    let mut pso = Pso::new(&[-half; D], &[*half; D], options)?;
                    let mut sum = 0.0;
                    for seed in 0..seeds {
                        sum += pso.minimize(f.as_ref(), &[], seed)?.best_cost;
                    }
                    means[k] = sum / seeds as f64;
                }
                println!(
                    "| {name} | 50 × {iterations} | {velocity_limit} | {:.4e} | {:.4e} |",
                    means[0], means[1]
                );
            }
        }
    }
    Ok(())
}
