//! The PID baseline on a lone robot: step response to a fixed desired pose, torque limits, and
//! anti-windup. The plant is the nominal prediction model itself, so the only dynamics are the
//! model's.
#![deny(clippy::float_cmp)]

mod common;

use common::{lone_leader_observation, model};
use mwmr_dmpc::{Controller, DmpcSettings, Plan, Reference};
use mwmr_dmpc::{PidController, PidPlan, PidSettings};
use mwmr_model::{Integrator, Pose, RobotParams, State};

/// Closed loop towards the fixed pose `target` for `steps` steps; returns the poses and the
/// applied torques.
fn run(settings: &PidSettings, target: [f64; 3], steps: usize) -> (Vec<Pose>, Vec<[f64; 4]>) {
    let m = model();
    let mut pid = PidController::new(1, m.clone(), &DmpcSettings::default(), settings)
        .expect("valid settings");
    let reference = Reference::Line {
        start: [target[0], target[1]],
        velocity: [0.0, 0.0],
        heading: target[2],
    };
    let mut state = State::default();
    let mut plan = Plan::default();
    let mut poses = vec![state.pose];
    let mut torques = Vec::new();
    for k in 0..steps {
        pid.solve(
            &lone_leader_observation(k as u64, &state, &reference, &[]),
            &mut plan,
        );
        let u = plan.controls[0];
        assert_eq!(plan.controls.len(), 7);
        assert_eq!(plan.states.len(), 8);
        torques.push([u[0], u[1], u[2], u[3]]);
        state = m.predict(&state, &u, Integrator::SemiImplicitEuler);
        poses.push(state.pose);
    }
    (poses, torques)
}

fn error(p: &Pose, target: [f64; 3]) -> f64 {
    ((p.x - target[0]).powi(2) + (p.y - target[1]).powi(2)).sqrt()
}

#[test]
fn lone_robot_settles_at_a_fixed_pose() {
    let target = [1.0, 0.5, 0.3];
    let (poses, _) = run(&PidSettings::default(), target, 400); // 10 s
    // Settled after 3 s: stays within 1 cm, and ends within 1 mm and 1 mrad.
    for p in &poses[120..] {
        assert!(error(p, target) < 1e-2, "not settled: {p:?}");
    }
    let last = poses.last().expect("ran");
    assert!(error(last, target) < 1e-3, "steady error {last:?}");
    assert!((last.z - target[2]).abs() < 1e-3, "heading {last:?}");
}

#[test]
fn torques_respect_the_limits_and_saturate_on_a_large_step() {
    let (_, torques) = run(&PidSettings::default(), [5.0, -3.0, 1.0], 200);
    let p = RobotParams::default();
    let mut hit = false;
    for u in &torques {
        for &w in u {
            assert!(w >= p.torque_min && w <= p.torque_max, "{w}");
            hit |= (w.abs() - p.torque_max).abs() < 1e-12;
        }
    }
    assert!(hit, "a 5.9 m step must saturate the motors");
}

#[test]
fn anti_windup_limits_overshoot() {
    // A strong integral gain (50× the paper's) makes windup visible on a 5 m step along x,
    // during which the torques are saturated for a while.
    let target = [5.0, 0.0, 0.0];
    let base = PidSettings {
        ki: 5.0,
        integral_limit: 1e9,
        ..PidSettings::default()
    };
    let overshoot = |s: &PidSettings| {
        let (poses, _) = run(s, target, 400);
        poses
            .iter()
            .map(|p| p.x - target[0])
            .fold(0.0_f64, f64::max)
    };
    let with = overshoot(&base);
    let without = overshoot(&PidSettings {
        anti_windup: false,
        ..base.clone()
    });
    assert!(
        without > 2.0 * with + 1e-3,
        "overshoot with anti-windup {with}, without {without}"
    );
    // The integral clamp alone bounds it too.
    let clamped = PidSettings {
        anti_windup: false,
        integral_limit: 0.05,
        ..base
    };
    let m = model();
    let mut pid = PidController::new(1, m, &DmpcSettings::default(), &clamped).expect("valid");
    let reference = Reference::Line {
        start: [5.0, 0.0],
        velocity: [0.0, 0.0],
        heading: 0.0,
    };
    let state = State::default();
    let mut plan = Plan::default();
    for k in 0..100 {
        pid.solve(
            &lone_leader_observation(k, &state, &reference, &[]),
            &mut plan,
        );
    }
    assert!(pid.integral().amax() <= 0.05 + 1e-15);
}

#[test]
fn rejects_bad_settings() {
    let bad = PidSettings {
        wheel_time_constant: 0.0,
        ..PidSettings::default()
    };
    assert!(PidController::new(1, model(), &DmpcSettings::default(), &bad).is_err());
    let bad = PidSettings {
        kp: f64::NAN,
        ..PidSettings::default()
    };
    assert!(PidController::new(1, model(), &DmpcSettings::default(), &bad).is_err());
}

/// A lone robot on a line at 1 m/s along x for 10 s: the distance behind the reference at the end.
fn lag_on_a_line(settings: &PidSettings) -> f64 {
    let m = model();
    let mut pid = PidController::new(1, m.clone(), &DmpcSettings::default(), settings)
        .expect("valid settings");
    let reference = Reference::Line {
        start: [0.0, 0.0],
        velocity: [1.0, 0.0],
        heading: 0.0,
    };
    let mut state = State::default();
    let mut plan = Plan::default();
    let steps = 400;
    for k in 0..steps {
        pid.solve(
            &lone_leader_observation(k as u64, &state, &reference, &[]),
            &mut plan,
        );
        state = m.predict(&state, &plan.controls[0], Integrator::SemiImplicitEuler);
    }
    let t = steps as f64 * RobotParams::default().sample_time;
    t - state.pose.x
}

#[test]
fn feedforward_removes_the_proportional_lag_behind_a_moving_reference() {
    // Without feed-forward the P term needs an error v / K_p to the desired pose one step
    // ahead (x_r(t + t_s)) to command v, so the robot trails x_r(t) by v / K_p − v t_s; the
    // tiny K_i (0.1 /s²) has barely begun to remove it after 10 s.
    let plain = PidSettings {
        feedforward: false,
        ..PidSettings::default()
    };
    let ts = RobotParams::default().sample_time;
    let lag = lag_on_a_line(&plain);
    assert!((lag - (1.0 / plain.kp - ts)).abs() < 5e-3, "lag {lag} m");
    let lag = lag_on_a_line(&PidSettings::default());
    assert!(lag.abs() < 1e-6, "lag with feed-forward {lag} m");
}

#[test]
fn the_plan_holds_the_velocity_command_not_the_first_torque() {
    let m = model();
    let target = [5.0, 0.0, 0.0];
    let reference = Reference::Line {
        start: [target[0], target[1]],
        velocity: [0.0, 0.0],
        heading: 0.0,
    };
    let state = State::default();
    let speed_at_end = |plan: PidPlan| {
        let settings = PidSettings {
            plan,
            ..PidSettings::default()
        };
        let mut pid = PidController::new(1, m.clone(), &DmpcSettings::default(), &settings)
            .expect("valid settings");
        let mut out = Plan::default();
        pid.solve(
            &lone_leader_observation(0, &state, &reference, &[]),
            &mut out,
        );
        let last = out.states.last().expect("a plan");
        let v = m.body_velocity(&last.wheel_speeds);
        (v.x, out.states.len())
    };
    // From rest, 5 m away: the command is the 2 m/s limit. Held through the wheel loop the
    // plan cruises near it; the first (accelerating) torque held keeps accelerating past it.
    let (velocity, n) = speed_at_end(PidPlan::Velocity);
    assert_eq!(n, 8);
    assert!(
        (velocity - 2.0).abs() < 0.2,
        "velocity plan ends at {velocity} m/s"
    );
    let (torque, _) = speed_at_end(PidPlan::Torque);
    assert!(torque > 2.5, "torque plan ends at {torque} m/s");
}
