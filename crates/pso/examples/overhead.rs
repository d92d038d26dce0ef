//! The optimiser's overhead on one latency-bound objective, measured as the bench measures it
//! (solve − replay of the same points), for one configuration only, so that two builds can be
//! run alternately:
//!
//! ```text
//! cargo build --release -p mwmr-pso --example overhead
//! target/release/examples/overhead [STEPS] [SOLVES]
//! ```
//!
//! Default options (50 particles × 5 iterations, 28-D, `[−5.12, 5.12]`). The objective is the
//! bench's synthetic chain with a fixed `STEPS` (default 163, ≈ 200 ns on the machine the docs
//! were measured on; fixed rather than calibrated so that every run times the same work).
//! `SOLVES` (default 8) solves per batch: their recorded points must stay within L2, or the
//! replay reads them from L3 and the figure is meaningless (see `benches/pso.rs`). Prints the
//! median over 7 repeats of `fastest solve batch − fastest replay batch` (15 alternating
//! batches each), per particle update and as a fraction of the replay's time per evaluation.

use std::hint::black_box;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use pso::{Objective, Pso, PsoOptions};

const D: usize = 28;

/// A dependent chain of `steps` add-multiply pairs over `x` (the bench's synthetic objective).
struct Chain {
    steps: usize,
}

impl Objective for Chain {
    fn cost(&self, x: &[f64]) -> f64 {
        let mut acc = 0.0;
        for &v in x.iter().cycle().take(black_box(self.steps)) {
            acc = (acc + v) * 0.999_999_9;
        }
        acc * acc
    }
}

/// Every point the objective is asked for, in order.
struct Recorder<'a> {
    objective: &'a dyn Objective,
    points: Mutex<Vec<f64>>,
}

impl Objective for Recorder<'_> {
    fn cost(&self, x: &[f64]) -> f64 {
        if let Ok(mut points) = self.points.lock() {
            points.extend_from_slice(x);
        }
        self.objective.cost(x)
    }
}

fn main() -> Result<(), pso::PsoError> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize, default: usize, name: &str| -> usize {
        args.get(i).map_or(default, |s| {
            s.parse()
                .unwrap_or_else(|_| panic!("{name}: expected a count, found {s:?}"))
        })
    };
    let chain = Chain {
        steps: arg(1, 163, "STEPS"),
    };
    let solves = arg(2, 8, "SOLVES").max(1) as u64;
    let objective: &dyn Objective = &chain;
    let mut pso = Pso::new(&[-5.12; D], &[5.12; D], PsoOptions::default())?;
    let recorder = Recorder {
        objective,
        points: Mutex::new(Vec::new()),
    };
    for seed in 0..solves {
        pso.minimize(&recorder, &[], seed)?;
    }
    let points = recorder.points.into_inner().unwrap_or_default();
    let updates = (points.len() / D) as f64;
    let mut repeats: Vec<(f64, f64)> = (0..7)
        .map(|_| {
            let (mut solve, mut replay) = (Duration::MAX, Duration::MAX);
            for _ in 0..15 {
                let start = Instant::now();
                for seed in 0..solves {
                    black_box(pso.minimize(objective, &[], black_box(seed)).ok());
                }
                solve = solve.min(start.elapsed());
                let start = Instant::now();
                for row in points.chunks_exact(D) {
                    black_box(objective.cost(black_box(row)));
                }
                replay = replay.min(start.elapsed());
            }
            let per_update = |t: Duration| t.as_secs_f64() * 1e9 / updates;
            (per_update(solve) - per_update(replay), per_update(replay))
        })
        .collect();
    repeats.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (overhead, t_obj) = repeats[repeats.len() / 2];
    let (lowest, highest) = (repeats[0].0, repeats[repeats.len() - 1].0);
    println!(
        "overhead {overhead:.1} ns per update ({lowest:.1}–{highest:.1}), t_obj {t_obj:.0} ns, {:.1} %",
        100.0 * overhead / t_obj
    );
    Ok(())
}
