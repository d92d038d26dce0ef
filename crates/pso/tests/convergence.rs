//! The optimiser reaches stated tolerances on 28-D test problems with known optima (0), each
//! also shifted so the optimum is away from the origin, for every one of 20 seeds.
//!
//! Budgets and tolerances are the paper's parameters (c1 = c2 = 2, w 0.9 → 0.4, defaults
//! otherwise) with the round count given per problem, for both readings of `r1`, `r2`
//! ([`RandomCoefficients`]). Tolerances are set with a margin over the worst of the 20 seeds
//! measured when the test was written (see each row; per dimension / per particle); they are
//! what this PSO honestly achieves, not textbook figures. At this budget (50 × 200) scalar
//! coefficients converge less far on the smooth problems, hence their looser tolerances.
//! Rastrigin's are loose: a 28-D Rastrigin has ~10^28 local minima and PSO with these
//! parameters settles in one of them.

use mwmr_pso::test_functions::{Shifted, rastrigin, rosenbrock, sphere, standard_shift};
use mwmr_pso::{Objective, Pso, PsoOptions, RandomCoefficients};

const D: usize = 28;
const SEEDS: u64 = 20;

/// Solves for every seed; returns the worst best cost and the worst distance to `optimum`.
fn worst<O: Objective + ?Sized>(
    f: &O,
    half: f64,
    iterations: usize,
    random: RandomCoefficients,
    optimum: &[f64],
) -> (f64, f64) {
    let options = PsoOptions {
        iterations,
        random_coefficients: random,
        ..PsoOptions::default()
    };
    let mut pso = Pso::new(&[-half; D], &[half; D], options).expect("valid");
    let (mut cost, mut dist) = (0.0_f64, 0.0_f64);
    for seed in 0..SEEDS {
        let s = pso.minimize(f, &[], seed).expect("solve");
        let d = s
            .best_position
            .iter()
            .zip(optimum)
            .map(|(x, o)| (x - o).powi(2))
            .sum::<f64>()
            .sqrt();
        cost = cost.max(s.best_cost);
        dist = dist.max(d);
    }
    (cost, dist)
}

fn check<O: Objective + ?Sized>(
    name: &str,
    f: &O,
    half: f64,
    iterations: usize,
    optimum: &[f64],
    per_dimension: (f64, f64),
    per_particle: (f64, f64),
) {
    for (random, (cost_tol, dist_tol)) in [
        (RandomCoefficients::PerDimension, per_dimension),
        (RandomCoefficients::PerParticle, per_particle),
    ] {
        let (cost, dist) = worst(f, half, iterations, random, optimum);
        println!(
            "{name} {random:?}: 50 × {iterations}: worst cost {cost:.3e}, worst distance {dist:.3e}"
        );
        assert!(
            cost <= cost_tol,
            "{name} {random:?}: worst best cost {cost} > {cost_tol}"
        );
        assert!(
            dist <= dist_tol,
            "{name} {random:?}: worst distance to optimum {dist} > {dist_tol}"
        );
    }
}

#[test]
fn sphere_28d() {
    // measured worst: 3.2e-2, distance 0.18 / 0.40, distance 0.63
    check(
        "sphere",
        &sphere,
        5.12,
        200,
        &[0.0; D],
        (0.1, 0.5),
        (1.0, 1.0),
    );
}

#[test]
fn sphere_28d_shifted() {
    // measured worst: 4.3e-2, distance 0.21 / 0.39, distance 0.62
    let s = standard_shift(D, 1.5);
    check(
        "sphere shifted",
        &Shifted {
            f: sphere,
            shift: s.clone(),
        },
        5.12,
        200,
        &s,
        (0.1, 0.5),
        (1.0, 1.0),
    );
}

#[test]
fn rosenbrock_28d() {
    // measured worst: 27.5 / 32.9 (from ~1e4 at random points): the swarm reaches the curved valley
    // and crawls along it; the distance to (1, …, 1) is not asserted for that reason.
    check(
        "rosenbrock",
        &rosenbrock,
        2.048,
        200,
        &[1.0; D],
        (40.0, f64::INFINITY),
        (50.0, f64::INFINITY),
    );
}

#[test]
fn rosenbrock_28d_shifted() {
    // measured worst: 27.7 / 47.6
    let s = standard_shift(D, 0.5);
    let optimum: Vec<f64> = s.iter().map(|v| v + 1.0).collect();
    check(
        "rosenbrock shifted",
        &Shifted {
            f: rosenbrock,
            shift: s,
        },
        2.048,
        200,
        &optimum,
        (40.0, f64::INFINITY),
        (60.0, f64::INFINITY),
    );
}

#[test]
fn rastrigin_28d() {
    // measured worst: 63.4 / 73.8 (best of the random initial swarm: ~350)
    check(
        "rastrigin",
        &rastrigin,
        5.12,
        200,
        &[0.0; D],
        (100.0, f64::INFINITY),
        (100.0, f64::INFINITY),
    );
}

#[test]
fn rastrigin_28d_shifted() {
    // measured worst: 77.7 / 108.9
    let s = standard_shift(D, 1.5);
    check(
        "rastrigin shifted",
        &Shifted {
            f: rastrigin,
            shift: s.clone(),
        },
        5.12,
        200,
        &s,
        (100.0, f64::INFINITY),
        (130.0, f64::INFINITY),
    );
}
