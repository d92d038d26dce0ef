//! SQP-DMPC on a smooth, obstacle-free single-robot problem (a leader moving along its
//! reference, no neighbours): it reaches a cost at least as low as PSO with the paper's budget
//! (50 particles × 5 iterations, mean over seeds), and its solution is first-order optimal for
//! the box-constrained problem: the projected gradient, by central differences of the true cost
//! (26), is tiny against the gradient at the start.
#![deny(clippy::float_cmp)]

mod common;

use common::{example1, lone_leader_observation};
use mwmr_dmpc::{Controller, DmpcSettings, Plan, Problem, Reference, SolveStatus};
use mwmr_dmpc::{SqpController, SqpSettings};
use mwmr_model::nalgebra::Vector3;
use mwmr_model::{Pose, RobotModel, State};
use mwmr_pso::{Pso, PsoOptions};

/// A leader near Example 1's line (54), moving with it.
fn setup() -> (RobotModel, DmpcSettings, State, Reference) {
    let model = common::model();
    let dmpc = DmpcSettings::default();
    // Moving at the reference velocity (1, 1) m/s, 8 cm and 0.05 rad off the reference: every
    // wheel turns fast, so no wheel crosses zero and the problem is smooth.
    let pose = Pose::new(2.05, 1.94, std::f64::consts::FRAC_PI_4 + 0.05);
    let w = model.wheel_speeds_for_world_velocity(pose.z, &Vector3::new(1.0, 1.0, 0.0));
    (model, dmpc, State::new(pose, w), example1::reference())
}

fn gradient(problem: &Problem, u: &[f64]) -> Vec<f64> {
    let h = 1e-6;
    let mut x = u.to_vec();
    (0..u.len())
        .map(|i| {
            x[i] = u[i] + h;
            let fp = problem.cost(&x);
            x[i] = u[i] - h;
            let fm = problem.cost(&x);
            x[i] = u[i];
            (fp - fm) / (2.0 * h)
        })
        .collect()
}

/// `‖u − clamp(u − ∇J, lo, hi)‖∞`: zero exactly at a first-order point of the box problem.
fn projected_gradient(u: &[f64], g: &[f64], lo: f64, hi: f64) -> f64 {
    u.iter()
        .zip(g)
        .map(|(&u, &g)| (u - (u - g).clamp(lo, hi)).abs())
        .fold(0.0, f64::max)
}

#[test]
fn sqp_beats_paper_pso_and_is_first_order_optimal() {
    let (model, dmpc, state, reference) = setup();
    let obs = lone_leader_observation(0, &state, &reference, &[]);
    let mut problem = Problem::new(model.clone(), &dmpc).expect("valid");
    problem.update(&obs);
    let (lo, hi) = (model.params().torque_min, model.params().torque_max);
    let dim = problem.dim();

    let mut swarm = Pso::new(&vec![lo; dim], &vec![hi; dim], PsoOptions::default()).expect("ok");
    let seeds = 0..8u64;
    let pso_mean = seeds
        .clone()
        .map(|s| {
            swarm
                .minimize(&|u: &[f64]| problem.cost(u), &[], s)
                .expect("solves")
                .best_cost
        })
        .sum::<f64>()
        / 8.0;

    // From zero torques (inside the smooth basin): first-order optimal, and below PSO.
    let g0 = gradient(&problem, &vec![0.0; dim]);
    let g0_norm = g0.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    let mut sqp =
        SqpController::new(1, model.clone(), &dmpc, &SqpSettings::default(), 0).expect("valid");
    let (u_star, status, _) = sqp.minimize(&problem, &vec![0.0; dim]);
    assert_eq!(status, SolveStatus::Converged);
    let best = problem.cost(&u_star);
    assert!(
        best <= pso_mean,
        "SQP {best:e} vs PSO 50×5 mean {pso_mean:e}"
    );
    // Projected gradient below 10⁻⁶ of the gradient at u = 0 (central differences are
    // accurate to ~10⁻⁸ of it).
    let pg = projected_gradient(&u_star, &gradient(&problem, &u_star), lo, hi);
    assert!(
        pg <= 1e-6 * g0_norm,
        "projected gradient {pg:e} vs initial {g0_norm:e}"
    );

    // From the paper's random initial guesses: the agent's solve reports the exact cost (26) of
    // its plan; most starts reach the same optimum (a random guess can spin the robot past the
    // heading wrap into another basin, see docs/paper-map.md), and so does the median.
    let mut costs = Vec::new();
    let mut reached = 0;
    for seed in seeds {
        let mut sqp = SqpController::new(1, model.clone(), &dmpc, &SqpSettings::default(), seed)
            .expect("valid");
        let mut plan = Plan::default();
        let stats = sqp.solve(&obs, &mut plan);
        assert_ne!(stats.status, SolveStatus::Fallback, "seed {seed}");
        let u = sqp.solution().to_vec();
        approx::assert_relative_eq!(stats.cost, problem.cost(&u), max_relative = 1e-12);
        if (stats.cost - best).abs() <= 1e-6 * best {
            reached += 1;
            let pg = projected_gradient(&u, &gradient(&problem, &u), lo, hi);
            assert!(
                pg <= 1e-6 * g0_norm,
                "seed {seed}: projected gradient {pg:e}"
            );
        }
        costs.push(stats.cost);
    }
    costs.sort_by(f64::total_cmp);
    assert!(
        reached >= 5,
        "only {reached} of 8 random starts reached the optimum: {costs:?}"
    );
    assert!(costs[3] <= pso_mean, "median {costs:?} vs PSO {pso_mean:e}");
}

#[test]
fn penalty_curvature_changes_the_path_not_the_optimum() {
    // The leader's reference runs 0.1 m past an obstacle's surface, inside R_obs = 0.3 m: the
    // optimum presses against the penalty (33). With and without the distances' curvature in
    // the Hessian, SQP from the same start reaches the same cost.
    let (model, dmpc, state, reference) = setup();
    let obstacles = [mwmr_dmpc::Obstacle::Circle {
        center: [2.35, 2.05],
        radius: 0.1,
    }];
    let obs = lone_leader_observation(0, &state, &reference, &obstacles);
    let mut problem = Problem::new(model.clone(), &dmpc).expect("valid");
    problem.update(&obs);
    let dim = problem.dim();
    let mut costs = Vec::new();
    for on in [true, false] {
        let mut sqp =
            SqpController::new(1, model.clone(), &dmpc, &SqpSettings::default(), 0).expect("ok");
        sqp.set_penalty_curvature(on);
        let (u, status, _) = sqp.minimize(&problem, &vec![0.0; dim]);
        assert_ne!(status, SolveStatus::Fallback);
        assert!(
            sqp.trace().iter().any(|t| t.working_set > 0),
            "penalty active"
        );
        costs.push(problem.cost(&u));
    }
    approx::assert_relative_eq!(costs[0], costs[1], max_relative = 1e-4);
}
