//! A workspace solves without allocating: every mode, with and without warm starts, the point
//! and the batch objective, after the workspace (and rayon's pool) exist. Counted by an
//! instrumented global allocator; the only test in this binary, so no other test's allocations
//! are counted with it. A region of solves is repeated up to five times: one without an
//! allocation shows the solve path allocates nothing (rayon's workers may, rarely, under load).

use std::alloc::System;

use mwmr_pso::test_functions::rastrigin;
use mwmr_pso::{GbestUpdate, Pso, PsoOptions, RandomCoefficients};
use stats_alloc::{INSTRUMENTED_SYSTEM, Region, StatsAlloc};

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// Solves before counting: rayon's workers allocate a little the first times they take work.
const WARM_UP: u64 = 20;

#[test]
fn solves_allocate_nothing_once_the_workspace_exists() {
    let dim = 28;
    let (lower, upper) = (vec![-5.12; dim], vec![5.12; dim]);
    let warm: Vec<f64> = (0..dim).map(|j| 0.1 * j as f64 - 1.0).collect();
    let warm_starts: [&[f64]; 2] = [&warm, &upper];
    let sphere = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>();
    let mut batch = |x: &[f64], d: usize, costs: &mut [f64]| {
        for (row, c) in x.chunks_exact(d).zip(costs) {
            *c = rastrigin(row);
        }
    };
    // Every combination of the options that choose a different path through a solve.
    for gbest_update in [GbestUpdate::Synchronous, GbestUpdate::Sequential] {
        for random_coefficients in [
            RandomCoefficients::PerParticle,
            RandomCoefficients::PerDimension,
        ] {
            for parallel in [false, true] {
                if parallel && gbest_update == GbestUpdate::Sequential {
                    continue; // not an option: each evaluation needs the one before
                }
                let options = PsoOptions {
                    gbest_update,
                    random_coefficients,
                    parallel,
                    ..PsoOptions::default()
                };
                let mut pso = Pso::new(&lower, &upper, options).expect("valid problem");
                // The first solves start rayon's pool, and its workers, where it is used.
                for seed in 0..WARM_UP {
                    pso.minimize(&sphere, &[], seed).expect("valid solve");
                }
                // A solve that allocates does so every time; rayon's scheduler, under load, now
                // and then allocates on a worker. So one clean region of five proves the point.
                let mode = (gbest_update, random_coefficients, parallel);
                let mut counts = Vec::new();
                for _ in 0..5 {
                    let region = Region::new(GLOBAL);
                    for seed in 1..4 {
                        pso.minimize(&sphere, &[], seed).expect("valid solve");
                        pso.minimize(&sphere, &warm_starts, seed)
                            .expect("valid solve");
                        pso.minimize_batch(&mut batch, &[], seed)
                            .expect("valid solve");
                        pso.minimize_batch(&mut batch, &warm_starts, seed)
                            .expect("valid solve");
                    }
                    let change = region.change();
                    counts.push((change.allocations, change.reallocations));
                    if change.allocations == 0 && change.reallocations == 0 {
                        break;
                    }
                }
                assert!(
                    counts.iter().any(|&(a, r)| a == 0 && r == 0),
                    "allocations and reallocations per region {counts:?}, {mode:?}"
                );
            }
        }
    }
}
