//! The streams are part of the crate's contract: the same options, bounds, warm starts and seed
//! give the same bits from one release to the next, whatever the implementation underneath.
//!
//! The fingerprints below were recorded from the implementation that drew its numbers through
//! `rand_xoshiro` and copied every improving position into its `Pbest` row at once; the present
//! one runs its own Xoshiro256++, defers that copy to the next move and keeps a box with equal
//! bounds in every dimension in registers. A change that moves any of these numbers changes
//! every seeded result downstream (the DMPC runs in `docs/results.md`) and must say so.

use mwmr_pso::{GbestUpdate, Pso, PsoOptions, RandomCoefficients};

/// FNV-1a over the bits of every solve's best position, best cost and history, for 20 seeds
/// of six set-ups: both ways of drawing `r1`, `r2`, both `Gbest` updates, a box with the same
/// bounds in every dimension and one without, with and without a warm start.
fn fingerprint() -> [u64; 6] {
    let sphere = |x: &[f64]| {
        x.iter()
            .enumerate()
            .map(|(j, v)| {
                let d = v - 0.1 * j as f64;
                d * d
            })
            .sum::<f64>()
    };
    let uniform = ([-5.12; 28], [5.12; 28]);
    let mut lower = [0.0; 28];
    let mut upper = [0.0; 28];
    for j in 0..28 {
        lower[j] = -5.0 - 0.25 * j as f64;
        upper[j] = 1.0 + 0.5 * j as f64;
    }
    let warm = [0.3; 28];
    let cases: [(RandomCoefficients, GbestUpdate, bool, bool); 6] = [
        (
            RandomCoefficients::PerParticle,
            GbestUpdate::Synchronous,
            true,
            false,
        ),
        (
            RandomCoefficients::PerDimension,
            GbestUpdate::Synchronous,
            true,
            false,
        ),
        (
            RandomCoefficients::PerParticle,
            GbestUpdate::Sequential,
            true,
            false,
        ),
        (
            RandomCoefficients::PerParticle,
            GbestUpdate::Synchronous,
            false,
            false,
        ),
        (
            RandomCoefficients::PerDimension,
            GbestUpdate::Sequential,
            false,
            true,
        ),
        (
            RandomCoefficients::PerParticle,
            GbestUpdate::Synchronous,
            false,
            true,
        ),
    ];
    cases.map(|(random, update, same_box, warm_start)| {
        let options = PsoOptions {
            random_coefficients: random,
            gbest_update: update,
            iterations: 8,
            ..PsoOptions::default()
        };
        let (lo, hi): (&[f64], &[f64]) = if same_box {
            (&uniform.0, &uniform.1)
        } else {
            (&lower, &upper)
        };
        let mut pso = Pso::new(lo, hi, options).unwrap();
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for seed in 0..20 {
            let starts: &[&[f64]] = if warm_start { &[&warm] } else { &[] };
            let s = pso.minimize(&sphere, starts, seed).unwrap();
            let bits = s
                .best_position
                .iter()
                .chain([&s.best_cost])
                .chain(&s.history)
                .map(|v| v.to_bits());
            for b in bits {
                h = (h ^ b).wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
        h
    })
}

#[test]
fn solves_give_the_recorded_bits() {
    let expected: [u64; 6] = [
        0x301372da763f213e,
        0x72d20792b2de190d,
        0x39cceb491c25c75d,
        0xc5122e0d9975d479,
        0x83a48326bd929015,
        0x569ca30611606e0a,
    ];
    assert_eq!(fingerprint(), expected);
}
