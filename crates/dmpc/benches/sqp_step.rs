//! One SQP-DMPC agent-step with the paper's settings (N_p = 7, three neighbours' messages, two
//! obstacles): one descent cold (random initial guess, the paper's) and one warm (from the
//! shifted previous solution), both with `multi_start = false`; the default multi-start solve
//! (shifted, zero and — when the shifted plan is wound — random starts); beside a PSO solve
//! (50 × 5) of the same problem. Each line re-solves the same observation, so the warm and the
//! default lines start from the controller's own previous solution shifted by one step.
//!
//! `cargo bench -p mwmr-dmpc --bench sqp_step`

#[path = "../tests/common/mod.rs"]
mod common;

use common::gap_problems;
use criterion::{Criterion, criterion_group, criterion_main};
use mwmr_dmpc::{Controller, DmpcSettings, Plan, Problem};
use mwmr_dmpc::{SqpController, SqpSettings};
use mwmr_pso::{Pso, PsoOptions};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let model = common::model();
    let dmpc = DmpcSettings::default();
    // A follower near obstacle 1 with three neighbours (case 2 of the gap study).
    let cases = gap_problems::cases(&model, dmpc.horizon, 20, 2024);
    let case = &cases[1];
    let inbox = case.inbox_refs();
    let obs = case.observation(&inbox);
    let mut plan = Plan::default();

    let single = SqpSettings {
        multi_start: false,
        ..SqpSettings::default()
    };
    let mut cold = SqpController::new(case.id, model.clone(), &dmpc, &single, 1).expect("ok");
    c.bench_function("sqp_agent_step_cold", |b| {
        b.iter(|| black_box(cold.solve(black_box(&obs), &mut plan)))
    });

    let warm_settings = SqpSettings {
        warm_start: true,
        ..single.clone()
    };
    let mut warm =
        SqpController::new(case.id, model.clone(), &dmpc, &warm_settings, 1).expect("ok");
    warm.solve(&obs, &mut plan);
    c.bench_function("sqp_agent_step_warm", |b| {
        b.iter(|| black_box(warm.solve(black_box(&obs), &mut plan)))
    });

    let mut multi =
        SqpController::new(case.id, model.clone(), &dmpc, &SqpSettings::default(), 1).expect("ok");
    multi.solve(&obs, &mut plan);
    c.bench_function("sqp_agent_step_default", |b| {
        b.iter(|| black_box(multi.solve(black_box(&obs), &mut plan)))
    });

    let mut problem = Problem::new(model.clone(), &dmpc).expect("ok");
    problem.update(&obs);
    let (lo, hi) = (model.params().torque_min, model.params().torque_max);
    let dim = problem.dim();
    let mut swarm = Pso::new(&vec![lo; dim], &vec![hi; dim], PsoOptions::default()).expect("ok");
    let mut seed = 0;
    c.bench_function("pso_50x5_same_problem", |b| {
        b.iter(|| {
            seed += 1;
            black_box(
                swarm
                    .minimize(&|u: &[f64]| problem.cost(u), &[], seed)
                    .expect("solves")
                    .best_cost,
            )
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
