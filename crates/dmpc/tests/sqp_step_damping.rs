//! The SQP line search's step damping (module docs of `mwmr_dmpc::controllers::sqp`, "Line search"): where the
//! Gauss–Newton model misses curvature, full steps overshoot and the iterates oscillate along
//! one direction (each step about −0.57 times the previous one, a linear tail of many QPs).
//! Trying the minimum of the parabola through φ(0), φ'(0) and φ(1) cuts that tail: on the
//! recorded problems with the oscillating tail, the damped SQP needs fewer iterations to reach
//! the same cost.
#![deny(clippy::float_cmp)]

mod common;

use common::gap_problems;
use mwmr_dmpc::{DmpcSettings, Problem, SolveStatus};
use mwmr_dmpc::{SqpController, SqpSettings};

#[test]
fn damping_shortens_the_oscillating_tail_at_the_same_cost() {
    let model = common::model();
    let dmpc = DmpcSettings::default();
    let cases = gap_problems::cases(&model, dmpc.horizon, 20, 2024);
    let (mut damped_total, mut plain_total) = (0, 0);
    for case in &cases {
        let mut problem = Problem::new(model.clone(), &dmpc).expect("valid");
        problem.update(&case.observation(&case.inbox_refs()));
        let start = vec![0.0; problem.dim()];
        let run = |damping: bool| {
            let settings = SqpSettings::default();
            let mut sqp =
                SqpController::new(case.id, model.clone(), &dmpc, &settings, 0).expect("valid");
            sqp.set_step_damping(damping);
            let (u, status, iterations) = sqp.minimize(&problem, &start);
            assert_ne!(status, SolveStatus::Fallback, "{}", case.label);
            let damped = sqp.trace().iter().any(|t| t.alpha > 0.0 && t.alpha < 0.9);
            (problem.cost(&u), iterations, damped)
        };
        let (cost_on, it_on, damped) = run(true);
        let (cost_off, it_off, _) = run(false);
        // Same optimum (the SQP's own termination tolerance is 10⁻⁸ on relative decreases; the
        // two paths stop within a few of those of each other).
        assert!(
            cost_on <= cost_off * (1.0 + 1e-6),
            "{}: {cost_on:e} vs {cost_off:e}",
            case.label
        );
        assert!(
            it_on <= it_off,
            "{}: {it_on} vs {it_off} iterations",
            case.label
        );
        if it_on < it_off {
            assert!(
                damped,
                "{}: fewer iterations without a damped step",
                case.label
            );
        }
        damped_total += it_on;
        plain_total += it_off;
    }
    // 115 against 131 when this was written: the three problems with an oscillating tail
    // (15 → 8, 10 → 6, 13 → 8 iterations).
    assert!(
        10 * damped_total <= 9 * plain_total,
        "{damped_total} vs {plain_total} SQP iterations"
    );
}
