//! The run rejects what it cannot run with an error, never a panic, and stops when asked.

mod common;

use common::{line_along_x, lone_leader, robot};
use mwmr_dmpc::reference::Reference;
use mwmr_dmpc::{ControllerKind, SimError, run};

#[test]
fn two_leaders_are_rejected() {
    let mut s = lone_leader(line_along_x(), 0.5);
    s.robots.push(robot(2, [1.0, 0.0], 0.0, true));
    s.formation.offsets.push([1.0, 0.0]);
    let e = run(&s, ControllerKind::Pso, 0, &mut |_, _| true).unwrap_err();
    assert!(matches!(e, SimError::Scenario(_)), "{e}");
    assert!(e.to_string().contains("leader"), "{e}");
}

#[test]
fn missing_reference_and_wrong_offset_count_are_rejected() {
    let mut s = lone_leader(line_along_x(), 0.5);
    s.reference = None;
    assert!(run(&s, ControllerKind::Pso, 0, &mut |_, _| true).is_err());
    let mut s = lone_leader(line_along_x(), 0.5);
    s.formation.offsets.push([0.0, 1.0]);
    assert!(run(&s, ControllerKind::Pso, 0, &mut |_, _| true).is_err());
}

#[test]
fn returning_false_interrupts() {
    let s = lone_leader(line_along_x(), 1.0);
    let mut calls = 0;
    let e = run(&s, ControllerKind::Pso, 0, &mut |done, total| {
        calls += 1;
        assert_eq!(total, 40);
        done < 3
    })
    .unwrap_err();
    assert!(matches!(e, SimError::Interrupted));
    assert_eq!(calls, 3);
}

#[test]
fn record_shapes_follow_the_api() {
    let mut s = lone_leader(line_along_x(), 0.25);
    s.robots.push(robot(2, [-1.0, 0.0], 0.0, false));
    s.robots.push(robot(3, [-1.0, 1.0], 0.0, false));
    s.formation.offsets = vec![[0.0, 0.0], [-1.0, 0.0], [-1.0, 1.0]];
    let rec = run(&s, ControllerKind::Pso, 0, &mut |_, _| true).expect("valid");
    let n = 10;
    assert_eq!(rec.summary.steps, n);
    assert_eq!(rec.time.len(), n + 1);
    assert_eq!(rec.states.len(), n + 1);
    assert_eq!(rec.torques.len(), n);
    assert_eq!(rec.desired.len(), n + 1);
    assert_eq!(rec.errors.len(), n + 1);
    assert_eq!(rec.velocities.len(), n + 1);
    assert_eq!(rec.errors[n].len(), 3);
    assert_eq!(rec.nearest.len(), n + 1);
    assert_eq!(rec.nearest[0].len(), 3);
    assert_eq!(rec.close_pairs, vec![0; n + 1]);
    assert_eq!(rec.clearances[0], vec![f64::INFINITY; 3]);
    assert_eq!(rec.consensus_error.len(), n + 1);
    assert_eq!(rec.solve_time_us.len(), n);
    assert_eq!(rec.summary.min_obstacle_clearance, None);
    // Initial nearest distances from the spec: 1 m for each (robot 2 is 1 m from 1 and from 3).
    for d in &rec.nearest[0] {
        approx::assert_relative_eq!(*d, 1.0, epsilon = 1e-12);
    }
    let json = serde_json::to_value(&rec.summary).expect("serialisable");
    for key in [
        "scenario",
        "controller",
        "seed",
        "robots",
        "steps",
        "rms",
        "consensus_error",
        "min_robot_distance",
        "min_obstacle_clearance",
        "safety_violations",
        "solver_fallbacks",
        "warnings",
        "control",
        "solve_time_us",
        "wall_time_s",
    ] {
        assert!(json.get(key).is_some(), "missing {key}");
    }
    assert!(json["consensus_error"].get("final").is_some());
}

#[test]
fn initial_wheel_speeds_follow_the_spec_velocity() {
    // A robot spawned at (1, 1) m/s, ω = π/4 (Table 2) has exactly that world velocity at t = 0.
    let mut s = lone_leader(line_along_x(), 0.025);
    s.robots[0].velocity = [1.0, 1.0];
    s.robots[0].angular_velocity = std::f64::consts::FRAC_PI_4;
    s.robots[0].heading = std::f64::consts::FRAC_PI_3;
    let rec = run(&s, ControllerKind::Pso, 0, &mut |_, _| true).expect("valid");
    let model = mwmr_model::RobotModel::new(s.robot.clone()).expect("valid");
    let x0 = rec.states[0][0];
    let v = model.world_velocity(x0.pose.z, &x0.wheel_speeds);
    approx::assert_relative_eq!(v.x, 1.0, epsilon = 1e-9);
    approx::assert_relative_eq!(v.y, 1.0, epsilon = 1e-9);
    approx::assert_relative_eq!(v.z, std::f64::consts::FRAC_PI_4, epsilon = 1e-9);
    // The record carries the same world velocity.
    approx::assert_relative_eq!(rec.velocities[0][0], v, epsilon = 1e-15);
}

#[test]
fn recorded_errors_are_the_wrapped_differences_and_give_the_rms() {
    // A heading error beyond π must come back wrapped: start at 3 rad, the reference at −3 rad.
    let mut s = lone_leader(
        Reference::Line {
            start: [0.0, 0.0],
            velocity: [0.3, 0.0],
            heading: -3.0,
        },
        0.5,
    );
    s.robots[0].heading = 3.0;
    let rec = run(&s, ControllerKind::Pid, 0, &mut |_, _| true).expect("valid");
    let e0 = rec.errors[0][0];
    approx::assert_relative_eq!(e0.z, 6.0 - 2.0 * std::f64::consts::PI, epsilon = 1e-12);
    let (mut sx, mut st, mut n) = (0.0, 0.0, 0.0);
    for (k, row) in rec.errors.iter().enumerate() {
        for (i, e) in row.iter().enumerate() {
            let raw = rec.states[k][i].pose - rec.desired[k][i];
            approx::assert_relative_eq!(e.x, raw.x, epsilon = 1e-15);
            assert!(e.z > -std::f64::consts::PI && e.z <= std::f64::consts::PI);
            approx::assert_relative_eq!(e.z.sin(), raw.z.sin(), epsilon = 1e-12);
            sx += e.x * e.x;
            st += e.z * e.z;
            n += 1.0;
        }
    }
    approx::assert_relative_eq!(rec.summary.rms.x, (sx / n).sqrt(), max_relative = 1e-12);
    approx::assert_relative_eq!(rec.summary.rms.theta, (st / n).sqrt(), max_relative = 1e-12);
}

#[test]
fn the_summary_carries_the_validation_warnings() {
    let mut s = lone_leader(line_along_x(), 0.1);
    s.robots.push(robot(2, [5.0, 0.0], 0.0, false));
    s.formation.offsets.push([5.0, 0.0]);
    let warnings = s.validate().expect("valid");
    assert!(
        !warnings.is_empty(),
        "a robot out of range of the leader is warned about"
    );
    let rec = run(&s, ControllerKind::Pid, 0, &mut |_, _| true).expect("valid");
    assert_eq!(rec.summary.warnings, warnings);
}

#[test]
fn every_controller_kind_runs() {
    for kind in ControllerKind::ALL {
        let s = lone_leader(line_along_x(), 0.1);
        let rec = run(&s, kind, 0, &mut |_, _| true).expect("valid");
        assert_eq!(rec.summary.controller, kind.as_str());
        assert_eq!(rec.states.len(), 5);
    }
}

/// A controller whose plan is NaN torques: the plant's state stops being finite.
#[derive(Debug)]
struct NanController;

impl mwmr_dmpc::Controller for NanController {
    fn name(&self) -> &'static str {
        "nan"
    }

    fn solve(
        &mut self,
        _obs: &mwmr_dmpc::Observation<'_>,
        plan: &mut mwmr_dmpc::Plan,
    ) -> mwmr_dmpc::SolveStats {
        plan.controls = vec![mwmr_model::Torque::repeat(f64::NAN); 7];
        plan.states = vec![mwmr_model::State::default(); 8];
        mwmr_dmpc::SolveStats {
            status: mwmr_dmpc::SolveStatus::MaxIterations,
            evaluations: 0,
            cost: 0.0,
        }
    }
}

#[test]
fn a_run_whose_state_stops_being_finite_stops_with_the_robot_and_the_step() {
    let s = lone_leader(line_along_x(), 0.5);
    let make = |_: usize, _: &mwmr_dmpc::RobotSpec, _: mwmr_model::RobotModel| {
        Ok(Box::new(NanController) as Box<dyn mwmr_dmpc::Controller>)
    };
    let e = mwmr_dmpc::run_with(&s, "nan", 0, &make, &mut |_, _| true).unwrap_err();
    assert!(
        matches!(
            e,
            SimError::Diverged {
                robot: 1,
                step: 0,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("robot 1"), "{e}");
}

#[test]
fn absurd_but_finite_values_are_rejected_naming_the_field() {
    for (field, edit) in [
        (
            "robots[0].velocity[1]",
            Box::new(|s: &mut mwmr_dmpc::Scenario| s.robots[0].velocity = [1.0, -1e308])
                as Box<dyn Fn(&mut mwmr_dmpc::Scenario)>,
        ),
        (
            "robots[0].position[1]",
            Box::new(|s: &mut mwmr_dmpc::Scenario| s.robots[0].position = [3.0, -1e308]),
        ),
        (
            "pso.iterations",
            Box::new(|s: &mut mwmr_dmpc::Scenario| s.pso.iterations = 1_000_000_000_000),
        ),
        (
            "pso.particles",
            Box::new(|s: &mut mwmr_dmpc::Scenario| s.pso.particles = 100_000_000_000),
        ),
    ] {
        let mut s = lone_leader(line_along_x(), 0.5);
        edit(&mut s);
        let e = run(&s, ControllerKind::Pso, 0, &mut |_, _| true).unwrap_err();
        match e {
            SimError::Scenario(err) => assert_eq!(err.field(), Some(field), "{}", err.message),
            other => panic!("{field}: {other}"),
        }
    }
}
