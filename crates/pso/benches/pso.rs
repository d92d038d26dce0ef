//! Throughput and the optimiser's own overhead.
//!
//! `cargo bench -p mwmr-pso --bench pso` (add `-- --quick` for a fast pass).
//!
//! Two objectives on 28-D: Rastrigin, and a synthetic objective calibrated at start-up to take
//! ≈ 200 ns (a dependent floating-point chain over `x`, the per-evaluation cost the DMPC agent
//! expects). For each budget (50 × 5, 50 × 100) and mode (serial; parallel on rayon's pool;
//! `r1`, `r2` per dimension or per particle) the report first prints
//!
//! `overhead = solve time − replay time` (serial), or `solve − replay / threads` (parallel,
//! against ideal scaling),
//!
//! per particle update and as a fraction of the objective's time, then criterion measures the
//! solves with throughput in evaluations per second. The *replay* evaluates exactly the points
//! the same solves evaluated, in the same order, with nothing else in between: what the solves
//! would cost if the optimiser were free. Solve and replay batches alternate and each keeps its
//! fastest, so both see the same machine, and a batch's points stay within L2
//! ([`POINTS_BYTES`]), as the solver's swarm does. (Timing the objective on other points
//! misleads:
//! Rastrigin's `cos` costs more on a fresh random swarm than near its optimum, and a
//! latency-bound objective leaves the processor room to run the optimiser's own work in its
//! shadow, which only a replay of the same sequence accounts for.) Sphere (a few ns) leaves
//! almost nothing to hide behind: its row is the optimiser's own cost.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, Throughput};
use mwmr_pso::test_functions::{rastrigin, sphere};
use mwmr_pso::{GbestUpdate, Objective, Pso, PsoOptions, RandomCoefficients};

#[path = "support/overhead.rs"]
mod overhead;
use overhead::{Chain, solve_and_replay};

const D: usize = 28;

/// Mean time of one `objective` call over `points` (for calibrating the synthetic objective:
/// every position a real 50 × 100 solve evaluated). Fastest of 20 passes.
fn objective_time<O: Objective + ?Sized>(objective: &O, points: &[f64]) -> Duration {
    let calls = points.len() / D;
    let mut best = Duration::MAX;
    for _ in 0..20 {
        let start = Instant::now();
        for row in points.chunks_exact(D) {
            black_box(objective.cost(black_box(row)));
        }
        best = best.min(start.elapsed() / calls as u32);
    }
    best
}

/// Steps for 200 ns ± 3 %, refined until there (at most 10 rounds; a short chain runs faster
/// per step than a long one, so one extrapolation from a long probe undershoots).
fn calibrate(points: &[f64]) -> Chain {
    let mut synthetic = Chain { steps: 2000 };
    for _ in 0..10 {
        let t = objective_time(&synthetic, points).as_secs_f64();
        if (t / 200e-9 - 1.0).abs() <= 0.03 {
            break;
        }
        synthetic.steps = ((synthetic.steps as f64 * 200e-9 / t).round() as usize).max(1);
    }
    synthetic
}

/// Repetitions of each overhead measurement ([`solve_and_replay`] afresh each time); the
/// report gives their median and range, so one disturbed measurement on a shared machine
/// cannot make or break a figure.
const REPEATS: usize = 7;

fn options(iterations: usize, parallel: bool, update: GbestUpdate) -> PsoOptions {
    PsoOptions {
        iterations,
        parallel,
        gbest_update: update,
        ..PsoOptions::default()
    }
}

const PER_DIMENSION: RandomCoefficients = RandomCoefficients::PerDimension;
const PER_PARTICLE: RandomCoefficients = RandomCoefficients::PerParticle;

/// Batches per measurement: solve and replay batches alternate, and each keeps its fastest.
const BATCHES: usize = 31;

/// At most this many bytes of recorded points per batch (but at least one solve's): the replay
/// must read its points from the same cache level as the solver reads its swarm (L2); read from
/// L3, they made the difference swing from run to run by more than the overhead itself.
const POINTS_BYTES: usize = 512 * 1024;

fn overhead_report(objectives: &[(&str, &dyn Objective)]) {
    let threads = rayon::current_num_threads();
    println!(
        "\n## Optimiser overhead, 28-D, rayon threads = {threads}, median (range) of {REPEATS} repeats\n"
    );
    println!(
        "| objective | t_obj (ns) | budget | mode | solve (µs) | evals/s | overhead/update (ns) | overhead / t_obj |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for (name, objective) in objectives {
        for iterations in [5, 100] {
            for (mode, parallel, update, random) in [
                (
                    "serial, synchronous",
                    false,
                    GbestUpdate::Synchronous,
                    PER_DIMENSION,
                ),
                (
                    "serial, sequential",
                    false,
                    GbestUpdate::Sequential,
                    PER_DIMENSION,
                ),
                (
                    "parallel, synchronous",
                    true,
                    GbestUpdate::Synchronous,
                    PER_DIMENSION,
                ),
                (
                    "serial, synchronous, r per particle",
                    false,
                    GbestUpdate::Synchronous,
                    PER_PARTICLE,
                ),
                (
                    "serial, sequential, r per particle",
                    false,
                    GbestUpdate::Sequential,
                    PER_PARTICLE,
                ),
            ] {
                let options = PsoOptions {
                    random_coefficients: random,
                    ..options(iterations, parallel, update)
                };
                let mut pso = Pso::new(&[-5.12; D], &[5.12; D], options).expect("valid options");
                let evals = (pso.options().particles * iterations) as f64;
                let reps = (POINTS_BYTES / (evals as usize * D * 8)).max(1);
                // (t_obj, t_solve, overhead per update, overhead / t_obj) per repeat.
                let mut rows: Vec<[f64; 4]> = (0..REPEATS)
                    .map(|_| {
                        let (t, replay) = solve_and_replay(&mut pso, *objective, reps, BATCHES);
                        let t_obj = replay / evals;
                        let ideal = if parallel {
                            replay / threads as f64
                        } else {
                            replay
                        };
                        let overhead = (t - ideal) / evals;
                        [t_obj, t, overhead, overhead / t_obj]
                    })
                    .collect();
                let median_and_range = |rows: &mut [[f64; 4]], k: usize| {
                    rows.sort_by(|a, b| a[k].total_cmp(&b[k]));
                    (rows[rows.len() / 2][k], rows[0][k], rows[rows.len() - 1][k])
                };
                let (t_obj, _, _) = median_and_range(&mut rows, 0);
                let (t, _, _) = median_and_range(&mut rows, 1);
                let (o, o_lo, o_hi) = median_and_range(&mut rows, 2);
                let (f, f_lo, f_hi) = median_and_range(&mut rows, 3);
                println!(
                    "| {name} | {:.0} | 50 × {iterations} | {mode} | {:.1} | {:.2e} | {:.1} ({:.1}–{:.1}) | {:.1} % ({:.1}–{:.1}) |",
                    t_obj * 1e9,
                    t * 1e6,
                    evals / t,
                    o * 1e9,
                    o_lo * 1e9,
                    o_hi * 1e9,
                    100.0 * f,
                    100.0 * f_lo,
                    100.0 * f_hi,
                );
            }
        }
    }
    println!();
}

fn bench_solves(c: &mut Criterion, objectives: &[(&str, &dyn Objective)]) {
    for (name, objective) in objectives {
        let mut group = c.benchmark_group(format!("solve_28d_{name}"));
        for iterations in [5, 100] {
            group.throughput(Throughput::Elements(50 * iterations as u64));
            for (mode, parallel) in [("serial", false), ("parallel", true)] {
                let mut pso = Pso::new(
                    &[-5.12; D],
                    &[5.12; D],
                    options(iterations, parallel, GbestUpdate::Synchronous),
                )
                .expect("valid options");
                let mut seed = 0;
                group.bench_function(BenchmarkId::new(mode, format!("50x{iterations}")), |b| {
                    b.iter(|| {
                        seed += 1;
                        black_box(
                            pso.minimize(*objective, &[], seed)
                                .map(|s| s.best_cost)
                                .ok(),
                        )
                    });
                });
            }
        }
        group.finish();
    }
}

fn main() {
    // Points spread through the box so the objective timing sees realistic inputs.
    let mut pso = Pso::new(
        &[-5.12; D],
        &[5.12; D],
        options(1, false, GbestUpdate::Synchronous),
    )
    .expect("valid options");
    let mut points = Vec::new();
    let mut grab = |p: &[f64], d: usize, c: &mut [f64]| {
        points.extend_from_slice(p);
        for (row, c) in p.chunks_exact(d).zip(c) {
            *c = rastrigin(row);
        }
    };
    let _ = pso.minimize_batch(&mut grab, &[], 99);
    let synthetic = calibrate(&points);
    let objectives: [(&str, &dyn Objective); 3] = [
        ("sphere", &sphere),
        ("rastrigin", &rastrigin),
        ("synthetic_200ns", &synthetic),
    ];
    overhead_report(&objectives);

    let mut c = Criterion::default().configure_from_args();
    bench_solves(&mut c, &objectives);
    c.final_summary();
}
