//! SQP-DMPC never panics on degenerate data: non-finite states or obstacles, and QPs that
//! clarabel does not solve, lead to the fallback (the previous solution shifted by one step,
//! zero torques at the first solve) with `SolveStatus::Fallback`.
#![deny(clippy::float_cmp)]

mod common;

use common::{lone_leader_observation, model};
use mwmr_dmpc::{AgentMessage, Controller, DmpcSettings, Obstacle, Plan, Reference, SolveStatus};
use mwmr_dmpc::{SqpController, SqpSettings};
use mwmr_model::{Pose, State, WheelSpeeds};

fn reference() -> Reference {
    Reference::Line {
        start: [0.2, 0.1],
        velocity: [1.0, 0.5],
        heading: 0.1,
    }
}

fn controller(settings: &SqpSettings) -> SqpController {
    SqpController::new(1, model(), &DmpcSettings::default(), settings, 3).expect("valid settings")
}

#[test]
fn nan_state_falls_back_to_zero_torques_at_the_first_solve() {
    let mut sqp = controller(&SqpSettings::default());
    let state = State::new(Pose::new(f64::NAN, 0.0, 0.0), WheelSpeeds::zeros());
    let r = reference();
    let mut plan = Plan::default();
    let stats = sqp.solve(&lone_leader_observation(0, &state, &r, &[]), &mut plan);
    assert_eq!(stats.status, SolveStatus::Fallback);
    assert_eq!(plan.controls.len(), 7);
    assert!(
        plan.controls
            .iter()
            .all(|u| u.iter().all(|v| v.abs() <= 0.0))
    );
}

#[test]
fn nan_neighbour_message_falls_back_to_the_shifted_previous_solution() {
    let mut sqp = controller(&SqpSettings::default());
    let state = State::new(Pose::new(0.0, 0.0, 0.0), WheelSpeeds::repeat(10.0));
    let r = reference();
    let mut plan = Plan::default();
    let first = sqp.solve(&lone_leader_observation(0, &state, &r, &[]), &mut plan);
    assert_ne!(first.status, SolveStatus::Fallback);
    let previous = plan.controls.clone();
    // A neighbour whose assumed trajectory is NaN makes the desired states (31) NaN.
    let msg = AgentMessage {
        sender: 2,
        step: 1,
        offset: [0.0, 1.0],
        controls: vec![[0.0; 4]; 7],
        states: vec![[f64::NAN; 7]; 8],
        ..Default::default()
    };
    let mut o = lone_leader_observation(1, &state, &r, &[]);
    let inbox = [&msg];
    o.inbox = &inbox;
    let stats = sqp.solve(&o, &mut plan);
    assert_eq!(stats.status, SolveStatus::Fallback);
    // (24): û(k+s|k) = u*(k+s|k−1) for s < N_p − 1, the last one repeated.
    for s in 0..6 {
        assert_eq!(plan.controls[s], previous[s + 1]);
    }
    assert_eq!(plan.controls[6], previous[6]);
}

#[test]
fn nan_obstacle_does_not_panic() {
    // A NaN obstacle never satisfies `c ≤ R_obs`, so (33) ignores it, for PSO and SQP alike.
    let mut sqp = controller(&SqpSettings::default());
    let state = State::new(Pose::new(0.0, 0.0, 0.0), WheelSpeeds::repeat(10.0));
    let r = reference();
    let bad = [Obstacle::Circle {
        center: [f64::NAN, 1.0],
        radius: 0.5,
    }];
    let mut plan = Plan::default();
    let stats = sqp.solve(&lone_leader_observation(0, &state, &r, &bad), &mut plan);
    assert!(stats.cost.is_finite());
}

#[test]
fn a_qp_clarabel_does_not_solve_leads_to_the_fallback() {
    // One interior-point iteration cannot solve the QP: clarabel reports MaxIterations.
    let settings = SqpSettings {
        qp_max_iterations: 1,
        ..SqpSettings::default()
    };
    let mut sqp = controller(&settings);
    let state = State::new(Pose::new(0.0, 0.0, 0.0), WheelSpeeds::repeat(10.0));
    let r = reference();
    let mut plan = Plan::default();
    let stats = sqp.solve(&lone_leader_observation(0, &state, &r, &[]), &mut plan);
    assert_eq!(stats.status, SolveStatus::Fallback);
    assert!(
        plan.controls
            .iter()
            .all(|u| u.iter().all(|v| v.abs() <= 0.0))
    );
    assert!(stats.cost.is_finite());
}

#[test]
fn infinite_weights_do_not_panic() {
    let dmpc = DmpcSettings {
        q: [f64::INFINITY, 1e5, 1e5],
        ..DmpcSettings::default()
    };
    let mut sqp =
        SqpController::new(1, model(), &dmpc, &SqpSettings::default(), 1).expect("constructs");
    let state = State::new(Pose::new(0.0, 0.0, 0.0), WheelSpeeds::repeat(10.0));
    let r = reference();
    let mut plan = Plan::default();
    let stats = sqp.solve(&lone_leader_observation(0, &state, &r, &[]), &mut plan);
    assert_eq!(stats.status, SolveStatus::Fallback);
}

#[test]
fn solves_are_deterministic_in_seed_id_and_step() {
    let state = State::new(Pose::new(0.0, 0.0, 0.0), WheelSpeeds::repeat(10.0));
    let r = reference();
    let run = |seed: u64| {
        let mut sqp = SqpController::new(
            1,
            model(),
            &DmpcSettings::default(),
            &SqpSettings::default(),
            seed,
        )
        .expect("valid");
        let mut plan = Plan::default();
        sqp.solve(&lone_leader_observation(0, &state, &r, &[]), &mut plan);
        plan
    };
    assert_eq!(run(5), run(5));
}

#[test]
fn rejects_bad_settings() {
    for bad in [
        SqpSettings {
            max_iterations: 0,
            ..SqpSettings::default()
        },
        SqpSettings {
            tolerance: f64::NAN,
            ..SqpSettings::default()
        },
        SqpSettings {
            armijo: 1.0,
            ..SqpSettings::default()
        },
    ] {
        assert!(SqpController::new(1, model(), &DmpcSettings::default(), &bad, 0).is_err());
    }
}
