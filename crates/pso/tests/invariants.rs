//! Properties of every solve, over random boxes, dimensions, options and objectives: the
//! returned point lies in the box, its cost is the objective's value there, the history never
//! increases, and the evaluation count is `particles × iterations`.

use std::sync::atomic::{AtomicUsize, Ordering};

use mwmr_pso::{GbestUpdate, Pso, PsoOptions, RandomCoefficients, Status};
use proptest::prelude::*;

/// A box of `dim` dimensions (some degenerate, `lower == upper`) and a quadratic-plus-ripple
/// objective whose optimum may lie outside it, so the clamp (38) is exercised.
fn problem() -> impl Strategy<Value = (Vec<f64>, Vec<f64>, Vec<f64>)> {
    (1usize..12).prop_flat_map(|dim| {
        (
            prop::collection::vec(
                (
                    -100.0f64..100.0,
                    prop_oneof![3 => 0.0f64..50.0, 1 => Just(0.0)],
                ),
                dim,
            ),
            prop::collection::vec(-200.0f64..200.0, dim),
        )
            .prop_map(|(boxes, centre)| {
                let lower: Vec<f64> = boxes.iter().map(|b| b.0).collect();
                let upper: Vec<f64> = boxes.iter().map(|b| b.0 + b.1).collect();
                (lower, upper, centre)
            })
    })
}

fn options() -> impl Strategy<Value = PsoOptions> {
    (
        1usize..20,
        1usize..12,
        0.0f64..1.5,
        0.0f64..3.0,
        0.0f64..3.0,
        0.01f64..2.0,
        any::<bool>(),
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(
            |(particles, iterations, w, c1, c2, velocity_limit, sequential, parallel, scalar)| {
                PsoOptions {
                    particles,
                    iterations,
                    w_max: w,
                    w_min: w * 0.5,
                    c1,
                    c2,
                    velocity_limit,
                    gbest_update: if sequential {
                        GbestUpdate::Sequential
                    } else {
                        GbestUpdate::Synchronous
                    },
                    random_coefficients: if scalar {
                        RandomCoefficients::PerParticle
                    } else {
                        RandomCoefficients::PerDimension
                    },
                    parallel: parallel && !sequential,
                }
            },
        )
}

fn cost(centre: &[f64], x: &[f64]) -> f64 {
    x.iter()
        .zip(centre)
        .map(|(a, c)| (a - c) * (a - c) + (a * 0.3).sin())
        .sum()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn solutions_are_inside_the_box_and_costs_are_honest(
        (lower, upper, centre) in problem(),
        options in options(),
        seed in any::<u64>(),
    ) {
        let calls = AtomicUsize::new(0);
        let f = |x: &[f64]| {
            calls.fetch_add(1, Ordering::Relaxed);
            cost(&centre, x)
        };
        let mut pso = Pso::new(&lower, &upper, options.clone()).expect("valid");
        let s = pso.minimize(&f, &[], seed).expect("solve");
        for ((x, l), u) in s.best_position.iter().zip(&lower).zip(&upper) {
            prop_assert!(l <= x && x <= u, "{x} outside [{l}, {u}]");
        }
        // The contract is bitwise: the reported cost is the objective's value at the point.
        prop_assert_eq!(s.best_cost.to_bits(), cost(&centre, &s.best_position).to_bits());
        prop_assert_eq!(s.history.len(), options.iterations);
        prop_assert!(s.history.windows(2).all(|w| w[1] <= w[0]), "history increased: {:?}", s.history);
        prop_assert_eq!(s.history.last().map(|h| h.to_bits()), Some(s.best_cost.to_bits()));
        prop_assert_eq!(s.evaluations, options.particles * options.iterations);
        prop_assert_eq!(calls.load(Ordering::Relaxed), s.evaluations);
        prop_assert_eq!(s.status, Status::MaxIterations);
    }

    #[test]
    fn warm_starts_are_clamped_and_never_beaten_by_worse(
        (lower, upper, centre) in problem(),
        seed in any::<u64>(),
        scale in -3.0f64..3.0,
    ) {
        let warm: Vec<f64> = centre.iter().map(|c| c * scale).collect();
        let f = |x: &[f64]| cost(&centre, x);
        let options = PsoOptions { particles: 8, iterations: 3, ..PsoOptions::default() };
        let mut pso = Pso::new(&lower, &upper, options).expect("valid");
        let s = pso.minimize(&f, &[&warm], seed).expect("solve");
        let clamped: Vec<f64> = warm.iter().zip(&lower).zip(&upper).map(|((w, l), u)| w.max(*l).min(*u)).collect();
        prop_assert!(s.best_cost <= f(&clamped));
        for ((x, l), u) in s.best_position.iter().zip(&lower).zip(&upper) {
            prop_assert!(l <= x && x <= u);
        }
    }
}
