//! How far is PSO's cost from SQP's on the same single-step problems?
//!
//! Builds 20 agent-steps in Example 1-like situations (`tests/common/gap_problems.rs`) and records
//! 18 more from closed-loop runs of family scenarios (PSO-DMPC, seed 1: robots 1 and a middle one
//! at 1, 3 and 5 s), solves each with SQP-DMPC (the paper's settings: random initial guess in the
//! torque box, `I_max = 30`), with the bare PSO over the wheel torques at three budgets (50 × 5 as
//! in the paper, 50 × 20, 100 × 50) and with the PSO-DMPC controller at its defaults (10 × 5 in
//! body-frame coordinates with its seeds, the cost of its plan taken without the smoothing and
//! the rate term), and
//! prints the costs (26) and the relative gaps as a Markdown table.
//!
//! `cargo run --release -p mwmr-dmpc --example optimality_gap`
//!
//! With `-- --sqp-only` it skips PSO and prints SQP's solve times (the fastest of
//! `REPEATS` identical solves, so the figures hold up on a busy machine), SQP iterations,
//! clarabel's interior-point iterations and the costs reached, cold (one descent from the
//! paper's random guess, `multi_start = false`) and warm (one descent from the cold solution
//! shifted by one step), per case and in total, and the totals of the default multi-start solve
//! (three descents) re-solving the same observation;
//! `SQP_TRACE=<case #>` (`SQP_TRACE_WARM=<case #>`) also prints that case's cold (warm)
//! iterations (`SqpController::trace`) to stderr.

#[path = "../tests/common/mod.rs"]
mod common;

use common::gap_problems;
use common::gap_problems::Case;
use mwmr_dmpc::{Controller, DmpcSettings, Observation, Plan, Problem, PsoDmpc, SolveStats};
use mwmr_dmpc::{SqpController, SqpSettings};
use mwmr_model::RobotModel;
use mwmr_pso::{Pso, PsoOptions};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// PSO-DMPC that records its observations at chosen steps.
#[derive(Debug)]
struct Recorder {
    inner: PsoDmpc,
    /// The paper's (unsmoothed) problem, to price the plans.
    truth: Problem,
    label: String,
    steps: &'static [u64],
    sink: Arc<Mutex<Vec<(Case, f64)>>>,
}

impl Controller for Recorder {
    fn name(&self) -> &'static str {
        "pso"
    }

    fn solve(&mut self, obs: &Observation<'_>, plan: &mut Plan) -> SolveStats {
        let stats = self.inner.solve(obs, plan);
        if self.steps.contains(&obs.step) {
            self.truth.update(obs);
            let u: Vec<f64> = plan
                .controls
                .iter()
                .flat_map(|t| t.iter().copied())
                .collect();
            let in_loop = self.truth.cost(&u);
            let case = Case {
                label: format!("{} r{} t={:.0}s", self.label, obs.id, obs.time),
                id: obs.id,
                step: obs.step,
                time: obs.time,
                state: *obs.state,
                offset: obs.offset,
                reference: obs.reference.cloned(),
                inbox: obs.inbox.iter().map(|&m| m.clone()).collect(),
                obstacles: obs.obstacles.to_vec(),
            };
            if let Ok(mut v) = self.sink.lock() {
                v.push((case, in_loop));
            }
        }
        stats
    }
}

/// Agent-steps of robot 1 and a middle robot of three family scenarios, in a PSO-DMPC run, each
/// with the true cost of the plan PSO-DMPC made there in the loop (warm-started).
fn family_cases() -> Result<Vec<(Case, f64)>, Box<dyn std::error::Error>> {
    let sink = Arc::new(Mutex::new(Vec::new()));
    for name in [
        "grid-16-1m-line",
        "wedge-16-1.5m-obstacles",
        "circle-4-1m-line",
    ] {
        let scenario = common::load_scenario(&format!("family/{name}"));
        let middle = scenario.robots.len() / 2;
        let make = |index: usize, spec: &mwmr_dmpc::RobotSpec, model: RobotModel| {
            let truth = Problem::new(model.clone(), &scenario.dmpc)?;
            let inner = PsoDmpc::new(spec.id, model, &scenario.dmpc, &scenario.pso, 1)?;
            let steps: &'static [u64] = if index == 0 || index == middle {
                &[40, 120, 200]
            } else {
                &[]
            };
            Ok(Box::new(Recorder {
                inner,
                truth,
                label: name.to_string(),
                steps,
                sink: Arc::clone(&sink),
            }) as Box<dyn Controller>)
        };
        let mut short = scenario.clone();
        short.duration = 5.1;
        mwmr_dmpc::run_with(&short, "pso", 1, &make, &mut |_, _| true)?;
    }
    let mut cases = sink.lock().map_err(|_| "poisoned")?.clone();
    cases.sort_by(|a, b| a.0.label.cmp(&b.0.label));
    Ok(cases)
}

/// The true cost (26) of the plan PSO-DMPC at its defaults returns for `obs`.
fn pso_dmpc_cost(
    model: &RobotModel,
    dmpc: &DmpcSettings,
    problem: &Problem,
    obs: &Observation<'_>,
    seed: u64,
) -> Result<f64, Box<dyn std::error::Error>> {
    let swarm = mwmr_dmpc::Scenario::default().pso;
    let mut c = PsoDmpc::new(obs.id, model.clone(), dmpc, &swarm, seed)?;
    let mut plan = Plan::default();
    c.solve(obs, &mut plan);
    let u: Vec<f64> = plan
        .controls
        .iter()
        .flat_map(|t| t.iter().copied())
        .collect();
    Ok(problem.cost(&u))
}

const SEEDS: u64 = 5;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = common::model();
    let dmpc = DmpcSettings::default();
    let n = dmpc.horizon;
    let recorded = family_cases()?;
    let mut cases = gap_problems::cases(&model, n, 20, 2024);
    let synthetic = cases.len();
    cases.extend(recorded.iter().map(|(c, _)| c.clone()));
    if std::env::args().any(|a| a == "--sqp-only") {
        return sqp_only(&model, &dmpc, &cases);
    }
    let (lo, hi) = (model.params().torque_min, model.params().torque_max);
    let lower = vec![lo; 4 * n];
    let upper = vec![hi; 4 * n];
    let budgets = [(50, 5), (50, 20), (100, 50)];

    println!(
        "| # | case | J_SQP (mean of {SEEDS} starts) | J_SQP best | SQP iters | PSO 50×5 gap | PSO 50×20 gap | PSO 100×50 gap | PSO-DMPC defaults gap | PSO-DMPC in the loop gap |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let (mut loop_sum, mut loop_max, mut loop_n) = (0.0, f64::NEG_INFINITY, 0usize);
    let mut gap_sums = [0.0; 4];
    let mut gap_max = [f64::NEG_INFINITY; 4];
    let mut sqp_gap_sum = 0.0;
    let mut cold_us = Vec::new();
    let mut warm_us = Vec::new();
    let mut pso_us = Vec::new();
    let mut fallbacks = 0;
    for (c, case) in cases.iter().enumerate() {
        let inbox = case.inbox_refs();
        let obs = case.observation(&inbox);
        let mut problem = Problem::new(model.clone(), &dmpc)?;
        problem.update(&obs);

        // SQP from the paper's random initial guess, several seeds.
        let mut sqp_costs = Vec::new();
        let mut iters = 0;
        for seed in 0..SEEDS {
            let mut sqp =
                SqpController::new(case.id, model.clone(), &dmpc, &SqpSettings::default(), seed)?;
            let mut plan = Plan::default();
            let t0 = Instant::now();
            let stats = sqp.solve(&obs, &mut plan);
            cold_us.push(t0.elapsed().as_secs_f64() * 1e6);
            if stats.status == mwmr_dmpc::SolveStatus::Fallback {
                fallbacks += 1;
            }
            sqp_costs.push(stats.cost);
            iters += stats.evaluations;
            // Warm: the same agent solves again, from its shifted solution.
            let mut warm = SqpController::new(
                case.id,
                model.clone(),
                &dmpc,
                &SqpSettings {
                    warm_start: true,
                    ..SqpSettings::default()
                },
                seed,
            )?;
            warm.solve(&obs, &mut plan);
            let t0 = Instant::now();
            warm.solve(&obs, &mut plan);
            warm_us.push(t0.elapsed().as_secs_f64() * 1e6);
        }
        let sqp_mean = sqp_costs.iter().sum::<f64>() / SEEDS as f64;
        let mut best = sqp_costs.iter().copied().fold(f64::INFINITY, f64::min);

        let mut pso_means = [0.0; 4];
        let mut sum = 0.0;
        for seed in 0..SEEDS {
            let cost = pso_dmpc_cost(&model, &dmpc, &problem, &obs, seed)?;
            sum += cost;
            best = best.min(cost);
        }
        pso_means[3] = sum / SEEDS as f64;
        let in_loop = c.checked_sub(synthetic).map(|r| recorded[r].1);
        if let Some(j) = in_loop {
            best = best.min(j);
        }
        for (b, &(particles, iterations)) in budgets.iter().enumerate() {
            let options = PsoOptions {
                particles,
                iterations,
                ..PsoOptions::default()
            };
            let mut swarm = Pso::new(&lower, &upper, options)?;
            let mut sum = 0.0;
            for seed in 0..SEEDS {
                let t0 = Instant::now();
                let cost = swarm
                    .minimize(&|u: &[f64]| problem.cost(u), &[], seed)?
                    .best_cost;
                if b == 0 {
                    pso_us.push(t0.elapsed().as_secs_f64() * 1e6);
                }
                sum += cost;
                best = best.min(cost);
            }
            pso_means[b] = sum / SEEDS as f64;
        }
        let gap = |j: f64| (j - best) / best.abs().max(1e-12);
        let gaps: Vec<f64> = pso_means.iter().map(|&j| gap(j)).collect();
        for b in 0..4 {
            gap_sums[b] += gaps[b];
            gap_max[b] = gap_max[b].max(gaps[b]);
        }
        sqp_gap_sum += gap(sqp_mean);
        println!(
            "| {} | {} | {:.4e} | {:.4e} | {:.1} | {:+.2}% | {:+.2}% | {:+.2}% | {:+.2}% | {} |",
            c + 1,
            case.label,
            sqp_mean,
            best,
            iters as f64 / SEEDS as f64,
            100.0 * gaps[0],
            100.0 * gaps[1],
            100.0 * gaps[2],
            100.0 * gaps[3],
            in_loop.map_or("—".to_string(), |j| format!("{:+.2}%", 100.0 * gap(j))),
        );
        if let Some(j) = in_loop {
            loop_sum += gap(j);
            loop_max = loop_max.max(gap(j));
            loop_n += 1;
        }
    }
    let k = cases.len() as f64;
    println!();
    println!(
        "Gaps are (J − J_best)/J_best, J_best the lowest cost any run found; PSO and SQP costs are means over {SEEDS} seeds."
    );
    println!(
        "- SQP (random start) mean gap: {:+.3}%",
        100.0 * sqp_gap_sum / k
    );
    for (b, &(p, i)) in budgets.iter().enumerate() {
        println!(
            "- PSO {p}×{i}: mean gap {:+.2}%, max {:+.2}%",
            100.0 * gap_sums[b] / k,
            100.0 * gap_max[b]
        );
    }
    println!(
        "- PSO-DMPC at its defaults: mean gap {:+.2}%, max {:+.2}%",
        100.0 * gap_sums[3] / k,
        100.0 * gap_max[3]
    );
    println!(
        "- PSO-DMPC in the loop (warm-started; the {loop_n} recorded problems): mean gap {:+.2}%, max {:+.2}%",
        100.0 * loop_sum / loop_n.max(1) as f64,
        100.0 * loop_max
    );
    let stats = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (
            v.iter().sum::<f64>() / v.len() as f64,
            v[v.len() / 2],
            v[v.len() - 1],
        )
    };
    let (m, p50, max) = stats(&mut cold_us);
    println!(
        "- SQP cold solve: mean {m:.0} µs, median {p50:.0} µs, max {max:.0} µs ({fallbacks} fallbacks)"
    );
    let (m, p50, max) = stats(&mut warm_us);
    println!("- SQP warm solve: mean {m:.0} µs, median {p50:.0} µs, max {max:.0} µs");
    let (m, p50, max) = stats(&mut pso_us);
    println!("- PSO 50×5 solve: mean {m:.0} µs, median {p50:.0} µs, max {max:.0} µs");
    Ok(())
}

/// Identical solves repeated to take the fastest (load on the machine only adds time).
const REPEATS: usize = 3;

/// SQP alone: per case and seed, the cold solve (paper: random guess) and the warm one (from
/// the cold solution shifted by one step (24)), timed as the fastest of `REPEATS` identical
/// solves on a controller whose clarabel solvers are already built.
fn sqp_only(
    model: &RobotModel,
    dmpc: &DmpcSettings,
    cases: &[gap_problems::Case],
) -> Result<(), Box<dyn std::error::Error>> {
    #[derive(Default)]
    struct Acc {
        us: Vec<f64>,
        sqp: usize,
        qp: u64,
        cost: f64,
        fallbacks: usize,
    }
    let mut cold = Acc::default();
    let mut warm = Acc::default();
    let mut multi = Acc::default();
    println!(
        "| # | case | cold µs | cold SQP it | cold QP it | J cold | warm µs | warm SQP it | warm QP it | J warm |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for (c, case) in cases.iter().enumerate() {
        let inbox = case.inbox_refs();
        let obs = case.observation(&inbox);
        let mut problem = Problem::new(model.clone(), dmpc)?;
        problem.update(&obs);
        let mut row = [Acc::default(), Acc::default(), Acc::default()];
        for seed in 0..SEEDS {
            let single = SqpSettings {
                multi_start: false,
                ..SqpSettings::default()
            };
            let mut sqp = SqpController::new(case.id, model.clone(), dmpc, &single, seed)?;
            let mut plan = Plan::default();
            sqp.solve(&obs, &mut plan); // builds the clarabel solvers this problem needs
            let mut best = f64::INFINITY;
            let mut stats = sqp.solve(&obs, &mut plan);
            for _ in 0..REPEATS {
                let t0 = Instant::now();
                stats = sqp.solve(&obs, &mut plan);
                best = best.min(t0.elapsed().as_secs_f64() * 1e6);
            }
            let qp: u64 = sqp.trace().iter().map(|t| u64::from(t.qp_iterations)).sum();
            if std::env::var("SQP_TRACE").ok().as_deref() == Some(&(c + 1).to_string()) {
                for t in sqp.trace() {
                    eprintln!("{t:?}");
                }
                eprintln!("--");
            }
            let r = &mut row[0];
            r.us.push(best);
            r.sqp += stats.evaluations;
            r.qp += qp;
            r.cost += stats.cost;
            r.fallbacks += usize::from(stats.status == mwmr_dmpc::SolveStatus::Fallback);

            // The default: three descents (random, shifted — here the problem's own solution
            // shifted, as the controller has solved before —, zero).
            let mut multi =
                SqpController::new(case.id, model.clone(), dmpc, &SqpSettings::default(), seed)?;
            multi.solve(&obs, &mut plan);
            let mut best = f64::INFINITY;
            let mut mstats = multi.solve(&obs, &mut plan);
            for _ in 0..REPEATS {
                let t0 = Instant::now();
                mstats = multi.solve(&obs, &mut plan);
                best = best.min(t0.elapsed().as_secs_f64() * 1e6);
            }
            let qp: u64 = multi
                .trace()
                .iter()
                .map(|t| u64::from(t.qp_iterations))
                .sum();
            let r = &mut row[2];
            r.us.push(best);
            r.sqp += mstats.evaluations;
            r.qp += qp;
            r.cost += mstats.cost;
            r.fallbacks += usize::from(mstats.status == mwmr_dmpc::SolveStatus::Fallback);

            let u = sqp.solution();
            let dim = u.len();
            let mut shifted = u[4..].to_vec();
            shifted.extend_from_slice(&u[dim - 4..]);
            let mut w =
                SqpController::new(case.id, model.clone(), dmpc, &SqpSettings::default(), seed)?;
            let (mut sol, mut status, mut iters) = w.minimize(&problem, &shifted);
            let mut best = f64::INFINITY;
            for _ in 0..REPEATS {
                let t0 = Instant::now();
                (sol, status, iters) = w.minimize(&problem, &shifted);
                best = best.min(t0.elapsed().as_secs_f64() * 1e6);
            }
            let qp: u64 = w.trace().iter().map(|t| u64::from(t.qp_iterations)).sum();
            if std::env::var("SQP_TRACE_WARM").ok().as_deref() == Some(&(c + 1).to_string()) {
                for t in w.trace() {
                    eprintln!("{t:?}");
                }
                eprintln!("--");
            }
            let r = &mut row[1];
            r.us.push(best);
            r.sqp += iters;
            r.qp += qp;
            r.cost += problem.cost(&sol);
            r.fallbacks += usize::from(status == mwmr_dmpc::SolveStatus::Fallback);
        }
        let k = SEEDS as f64;
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        println!(
            "| {} | {} | {:.0} | {:.1} | {:.1} | {:.4e} | {:.0} | {:.1} | {:.1} | {:.4e} |",
            c + 1,
            case.label,
            mean(&row[0].us),
            row[0].sqp as f64 / k,
            row[0].qp as f64 / k,
            row[0].cost / k,
            mean(&row[1].us),
            row[1].sqp as f64 / k,
            row[1].qp as f64 / k,
            row[1].cost / k,
        );
        for (acc, r) in [&mut cold, &mut warm, &mut multi].into_iter().zip(row) {
            acc.us.extend(r.us);
            acc.sqp += r.sqp;
            acc.qp += r.qp;
            acc.cost += r.cost;
            acc.fallbacks += r.fallbacks;
        }
    }
    println!();
    let solves = (cases.len() as u64 * SEEDS) as f64;
    for (name, acc) in [
        ("cold", &mut cold),
        ("warm", &mut warm),
        ("multi-start (default)", &mut multi),
    ] {
        acc.us.sort_by(f64::total_cmp);
        let v = &acc.us;
        println!(
            "- SQP {name}: mean {:.0} µs, median {:.0} µs, max {:.0} µs; {:.2} SQP iterations, {:.1} QP iterations per solve ({:.1} per QP); mean cost {:.6e}; {} fallbacks",
            v.iter().sum::<f64>() / v.len() as f64,
            v[v.len() / 2],
            v[v.len() - 1],
            acc.sqp as f64 / solves,
            acc.qp as f64 / solves,
            acc.qp as f64 / acc.sqp.max(1) as f64,
            acc.cost / solves,
            acc.fallbacks
        );
    }
    Ok(())
}
