//! How far is PSO's cost from SQP's on the same single-step problems?
//!
//! Builds 20 recorded agent-steps in Example 1-like situations (`benches/support`), solves each
//! with SQP-DMPC (the paper's settings: random initial guess in the torque box, `I_max = 30`)
//! and with PSO at three budgets (50 × 5 as in the paper, 50 × 20, 100 × 50), and prints the
//! costs (26) and the relative gaps as a Markdown table.
//!
//! `cargo run --release -p mwmr-dmpc --example optimality_gap`

#[path = "../benches/support/gap_problems.rs"]
mod gap_problems;

use dmpc::sqp::{SqpController, SqpSettings};
use dmpc::{Controller, DmpcSettings, Plan, Problem};
use mwmr_model::{RobotModel, RobotParams};
use pso::{Pso, PsoOptions};
use std::time::Instant;

const SEEDS: u64 = 5;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = RobotModel::new(RobotParams::default())?;
    let dmpc = DmpcSettings::default();
    let n = dmpc.horizon;
    let cases = gap_problems::cases(&model, n, 20, 2024);
    let (lo, hi) = (model.params().torque_min, model.params().torque_max);
    let lower = vec![lo; 4 * n];
    let upper = vec![hi; 4 * n];
    let budgets = [(50, 5), (50, 20), (100, 50)];

    println!(
        "| # | case | J_SQP (mean of {SEEDS} starts) | J_SQP best | SQP iters | PSO 50×5 gap | PSO 50×20 gap | PSO 100×50 gap |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let mut gap_sums = [0.0; 3];
    let mut gap_max = [f64::NEG_INFINITY; 3];
    let mut sqp_gap_sum = 0.0;
    let mut cold_us = Vec::new();
    let mut warm_us = Vec::new();
    let mut pso_us = Vec::new();
    let mut fallbacks = 0;
    for (c, case) in cases.iter().enumerate() {
        let obs = case.observation();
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
            if stats.status == dmpc::SolveStatus::Fallback {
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

        let mut pso_means = [0.0; 3];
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
        for b in 0..3 {
            gap_sums[b] += gaps[b];
            gap_max[b] = gap_max[b].max(gaps[b]);
        }
        sqp_gap_sum += gap(sqp_mean);
        println!(
            "| {} | {} | {:.4e} | {:.4e} | {:.1} | {:+.2}% | {:+.2}% | {:+.2}% |",
            c + 1,
            case.label,
            sqp_mean,
            best,
            iters as f64 / SEEDS as f64,
            100.0 * gaps[0],
            100.0 * gaps[1],
            100.0 * gaps[2],
        );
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
