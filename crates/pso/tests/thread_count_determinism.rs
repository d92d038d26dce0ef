//! Results must be bitwise identical for any rayon pool size, with or without the `parallel`
//! switch, through either entry point, and across reuse of one workspace.

use mwmr_pso::test_functions::rastrigin;
use mwmr_pso::{GbestUpdate, Pso, PsoOptions, Solution};

const D: usize = 28;

fn options(parallel: bool, update: GbestUpdate) -> PsoOptions {
    PsoOptions {
        iterations: 20,
        parallel,
        gbest_update: update,
        ..PsoOptions::default()
    }
}

/// Every bit of a solution: position, cost and history.
fn bits(s: &Solution) -> Vec<u64> {
    let mut bits: Vec<u64> = s.best_position.iter().map(|v| v.to_bits()).collect();
    bits.push(s.best_cost.to_bits());
    bits.extend(s.history.iter().map(|v| v.to_bits()));
    bits
}

/// Every bit of a solve of Rastrigin.
fn fingerprint(pso: &mut Pso, seed: u64) -> Vec<u64> {
    bits(pso.minimize(&rastrigin, &[], seed).expect("solve"))
}

fn in_pool(threads: usize, options: PsoOptions, seed: u64) -> Vec<u64> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    pool.install(|| {
        let mut pso = Pso::new(&[-5.12; D], &[5.12; D], options).expect("valid");
        fingerprint(&mut pso, seed)
    })
}

#[test]
fn parallel_solve_is_bit_identical_on_1_and_4_threads() {
    for seed in [0, 1, 0xDEAD_BEEF] {
        let one = in_pool(1, options(true, GbestUpdate::Synchronous), seed);
        let four = in_pool(4, options(true, GbestUpdate::Synchronous), seed);
        assert_eq!(one, four, "seed {seed}");
    }
}

#[test]
fn parallel_switch_does_not_change_the_result() {
    let serial = in_pool(4, options(false, GbestUpdate::Synchronous), 3);
    let parallel = in_pool(4, options(true, GbestUpdate::Synchronous), 3);
    assert_eq!(serial, parallel);
}

#[test]
fn sequential_is_bit_identical_on_1_and_4_threads() {
    let one = in_pool(1, options(false, GbestUpdate::Sequential), 5);
    let four = in_pool(4, options(false, GbestUpdate::Sequential), 5);
    assert_eq!(one, four);
}

#[test]
fn batch_entry_point_matches_the_pointwise_one() {
    for update in [GbestUpdate::Synchronous, GbestUpdate::Sequential] {
        let mut pso = Pso::new(&[-5.12; D], &[5.12; D], options(false, update)).expect("valid");
        let point = fingerprint(&mut pso, 11);
        let mut batch = |x: &[f64], d: usize, c: &mut [f64]| {
            for (row, c) in x.chunks_exact(d).zip(c) {
                *c = rastrigin(row);
            }
        };
        let s = pso.minimize_batch(&mut batch, &[], 11).expect("solve");
        assert_eq!(point, bits(s), "{update:?}");
    }
}

#[test]
fn reused_workspace_gives_the_same_result_as_a_fresh_one() {
    let mut reused = Pso::new(
        &[-5.12; D],
        &[5.12; D],
        options(false, GbestUpdate::Synchronous),
    )
    .expect("valid");
    let first = fingerprint(&mut reused, 21);
    let _ = fingerprint(&mut reused, 22);
    // A solve whose every cost is +∞ must not leave stale bests behind either.
    let _ = reused
        .minimize(&|_: &[f64]| f64::NAN, &[], 23)
        .expect("solve");
    assert_eq!(first, fingerprint(&mut reused, 21));
    let mut fresh = Pso::new(
        &[-5.12; D],
        &[5.12; D],
        options(false, GbestUpdate::Synchronous),
    )
    .expect("valid");
    assert_eq!(first, fingerprint(&mut fresh, 21));
}

#[test]
fn different_seeds_give_different_solves() {
    let mut pso = Pso::new(
        &[-5.12; D],
        &[5.12; D],
        options(false, GbestUpdate::Synchronous),
    )
    .expect("valid");
    assert_ne!(fingerprint(&mut pso, 1), fingerprint(&mut pso, 2));
}

#[test]
fn per_particle_coefficients_are_bit_identical_on_1_and_4_threads() {
    let opts = |parallel| PsoOptions {
        random_coefficients: mwmr_pso::RandomCoefficients::PerParticle,
        ..options(parallel, GbestUpdate::Synchronous)
    };
    let serial = in_pool(1, opts(false), 9);
    assert_eq!(serial, in_pool(4, opts(true), 9));
    assert_eq!(serial, in_pool(1, opts(true), 9));
}

/// Warm starts are placed by each particle in its first round (inside the pool job on the
/// parallel path): the same bits serially and in parallel, on 1 and 4 threads, and the result is
/// never worse than the best warm start.
#[test]
fn warm_starts_give_the_same_bits_serially_and_in_parallel() {
    let a = [0.5; D];
    let b: Vec<f64> = (0..D).map(|j| -1.0 + 0.05 * j as f64).collect();
    let warm: [&[f64]; 2] = [&a, &b];
    let run = |threads: usize, parallel: bool| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            let options = PsoOptions {
                iterations: 4,
                ..options(parallel, GbestUpdate::Synchronous)
            };
            let mut pso = Pso::new(&[-5.12; D], &[5.12; D], options).expect("valid");
            let s = pso.minimize(&rastrigin, &warm, 17).expect("solve");
            (bits(s), s.best_cost)
        })
    };
    let (serial, cost) = run(1, false);
    assert_eq!(serial, run(1, true).0);
    assert_eq!(serial, run(4, true).0);
    assert!(cost <= rastrigin(&a).min(rastrigin(&b)));
}
