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
//!
//! The figure moves by several ns with where the linker places the code;
//! `scripts/overhead-layouts` measures it over several layouts of the same build.

use mwmr_pso::{Objective, Pso, PsoOptions};

#[path = "../benches/support/overhead.rs"]
mod overhead;
use overhead::{Chain, solve_and_replay};

fn main() -> Result<(), mwmr_pso::PsoError> {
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
    let solves = arg(2, 8, "SOLVES").max(1);
    let objective: &dyn Objective = &chain;
    let options = PsoOptions::default();
    let updates = (options.particles * options.iterations) as f64;
    let mut pso = Pso::new(&[-5.12; 28], &[5.12; 28], options)?;
    let mut repeats: Vec<(f64, f64)> = (0..7)
        .map(|_| {
            let (solve, replay) = solve_and_replay(&mut pso, objective, solves, 15);
            let per_update = |t: f64| t * 1e9 / updates;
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
