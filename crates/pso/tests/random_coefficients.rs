//! What the two readings of `r1`, `r2` in (34) mean geometrically.
//!
//! A warm-started particle starts with zero velocity and is its own `Pbest` after round 1, so
//! its first move is `c2·r2·(Gbest − x)` (set up so that neither clamp acts). With one scalar `r2` per
//! particle ((34) as printed) the step is parallel to `Gbest − x`; with a fresh `r2` per
//! dimension it is not.

use std::sync::Mutex;

use mwmr_pso::{GbestUpdate, Pso, PsoOptions, RandomCoefficients};

const D: usize = 6;

/// The points a 2-particle, 2-round solve evaluates, in order.
fn evaluated_points(random: RandomCoefficients, gbest_update: GbestUpdate) -> Vec<Vec<f64>> {
    let seen = Mutex::new(Vec::new());
    let start = [-1.0, 0.3, -0.2, 0.5, 0.1, -0.4];
    // Cost falls with the distance from the warm start, so the random particle is Gbest
    // after round 1 (with probability 1).
    let f = |x: &[f64]| {
        seen.lock().expect("lock").push(x.to_vec());
        -x.iter()
            .zip(&start)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
    };
    let options = PsoOptions {
        particles: 2,
        iterations: 2,
        // Far beyond any step in the box: (37) never acts.
        velocity_limit: 10.0,
        // c2·r2 < 1: the step ends between the start and Gbest, inside the box, so (38)
        // never acts either.
        c2: 0.5,
        random_coefficients: random,
        gbest_update,
        ..PsoOptions::default()
    };
    let mut pso = Pso::new(&[-100.0; D], &[100.0; D], options).expect("valid");
    pso.minimize(&f, &[&start], 17).expect("solve");
    let points = seen.into_inner().expect("lock");
    assert_eq!(points.len(), 4);
    points
}

/// Ratios `(x₁ − x₀)_j / (g − x₀)_j` of the warm-started particle's first move.
fn step_ratios(points: &[Vec<f64>]) -> Vec<f64> {
    let (x0, g, x1) = (&points[0], &points[1], &points[2]);
    (0..D).map(|j| (x1[j] - x0[j]) / (g[j] - x0[j])).collect()
}

#[test]
fn per_particle_step_is_parallel_to_the_direction_to_gbest() {
    for update in [GbestUpdate::Synchronous, GbestUpdate::Sequential] {
        let points = evaluated_points(RandomCoefficients::PerParticle, update);
        let ratios = step_ratios(&points);
        // One scalar c2·r2 ∈ [0, 0.5) for every dimension.
        assert!((0.0..0.5).contains(&ratios[0]), "{ratios:?}");
        for r in &ratios {
            approx::assert_relative_eq!(*r, ratios[0], max_relative = 1e-9);
        }
    }
}

#[test]
fn per_dimension_step_is_not_parallel_to_the_direction_to_gbest() {
    let points = evaluated_points(RandomCoefficients::PerDimension, GbestUpdate::Synchronous);
    let ratios = step_ratios(&points);
    for r in &ratios {
        assert!((0.0..0.5).contains(r), "{ratios:?}");
    }
    let spread = ratios.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - ratios.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(spread > 1e-3, "{ratios:?}");
}
