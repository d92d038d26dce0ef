//! The overhead measurement shared by `benches/pso.rs` and `examples/overhead.rs`: a synthetic
//! latency-bound objective, and the solve − replay timing.

use std::hint::black_box;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use mwmr_pso::{Objective, Pso};

/// A dependent chain of `steps` add-multiply pairs over `x`: work the compiler cannot elide or
/// vectorise away, about a nanosecond per step.
pub struct Chain {
    pub steps: usize,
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

/// Wall time of one solve and of its replay (the same points through the objective alone, in
/// the same order), each the fastest of `batches` alternating batches of `reps` solves with
/// seeds `0..reps`. Keep `reps` solves' points within L2, as the solver's swarm is, or the
/// replay reads them from L3 and the difference means nothing (see `POINTS_BYTES` in
/// `benches/pso.rs`).
pub fn solve_and_replay(
    pso: &mut Pso,
    objective: &dyn Objective,
    reps: usize,
    batches: usize,
) -> (f64, f64) {
    let recorder = Recorder {
        objective,
        points: Mutex::new(Vec::new()),
    };
    for seed in 0..reps {
        black_box(pso.minimize(&recorder, &[], seed as u64).ok());
    }
    let points = recorder.points.into_inner().unwrap_or_default();
    let (mut solve, mut replay) = (Duration::MAX, Duration::MAX);
    for _ in 0..batches {
        let start = Instant::now();
        for seed in 0..reps {
            black_box(pso.minimize(objective, &[], seed as u64).ok());
        }
        solve = solve.min(start.elapsed());
        let start = Instant::now();
        for row in points.chunks_exact(pso.dim()) {
            black_box(objective.cost(black_box(row)));
        }
        replay = replay.min(start.elapsed());
    }
    (
        solve.as_secs_f64() / reps as f64,
        replay.as_secs_f64() / reps as f64,
    )
}
