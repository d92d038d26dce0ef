//! Static friction: stiction at rest under sub-friction torques, breakaway above, and no chatter
//! through zero, in the prediction model and in the plant.

mod common;

use approx::assert_relative_eq;
use common::{model, plant_settings};
use mwmr_model::{Integrator, Plant, Pose, State, Torque, UncertaintyMode, WheelSpeeds};

/// The plant with uncertainty `mode` and no disturbance.
fn plant(mode: UncertaintyMode) -> Plant {
    let mut settings = plant_settings(mode);
    settings.uncertainty.disturbance_bound = 0.0;
    Plant::new(model(), &settings, 11).unwrap()
}

/// Each step function advances one `t_s` under a constant torque.
type Stepper = Box<dyn Fn(&State, &Torque, f64) -> State>;

fn steppers() -> Vec<(&'static str, Stepper)> {
    let m = model();
    let m2 = m.clone();
    let p = plant(UncertaintyMode::None);
    let pr = plant(UncertaintyMode::Relative);
    vec![
        (
            "explicit",
            Box::new(move |s, u, _| m.predict(s, u, Integrator::ExplicitEuler)),
        ),
        (
            "semi",
            Box::new(move |s, u, _| m2.predict(s, u, Integrator::SemiImplicitEuler)),
        ),
        ("plant", Box::new(move |s, u, t| p.step(s, u, t))),
        ("plant-uncertain", Box::new(move |s, u, t| pr.step(s, u, t))),
    ]
}

#[test]
fn friction_torque_is_mu_m_w_g_r_w() {
    // the figure the tests below are built around: f R_w = 0.1 · 0.5 · 9.8 · 0.05
    assert_relative_eq!(model().friction_force() * 0.05, 0.0245, epsilon = 1e-15);
}

#[test]
fn a_wheel_at_rest_under_a_sub_friction_torque_stays_at_rest() {
    let s0 = State::new(Pose::new(1.0, -1.0, 0.4), WheelSpeeds::zeros());
    // below f R_w = 0.0245 N·m on one wheel, on all wheels with mixed signs (the relative
    // plant's friction can be 10 % lower: 0.022 N·m)
    for u in [
        Torque::new(0.02, 0.0, 0.0, 0.0),
        Torque::new(0.0, -0.021, 0.0, 0.0),
        Torque::new(0.02, -0.02, 0.015, -0.021),
        Torque::repeat(0.021),
    ] {
        for (name, step) in steppers() {
            let mut s = s0;
            for k in 0..200 {
                s = step(&s, &u, k as f64 * 0.025);
            }
            assert_eq!(s, s0, "{name} under {u}");
        }
    }
}

#[test]
fn a_torque_above_friction_breaks_the_wheels_away() {
    let s0 = State::new(Pose::new(0.0, 0.0, 0.0), WheelSpeeds::zeros());
    for (name, step) in steppers() {
        let s = step(&s0, &Torque::repeat(0.03), 0.0);
        let s = step(&s, &Torque::repeat(0.03), 0.025);
        assert!(
            s.wheel_speeds.iter().all(|&v| v > 0.0),
            "{name}: {}",
            s.wheel_speeds
        );
        assert!(s.pose.x > 0.0, "{name}");
    }
}

#[test]
fn a_torque_on_one_wheel_drags_the_others_without_reversing_any() {
    // A torque on wheel 1 alone, above its own friction: through M the other wheels are
    // dragged along; friction holds those it can. The solution must satisfy Coulomb's law:
    // a resting wheel needs at most f R_w to stay at rest.
    let m = model();
    let s0 = State::default();
    let s1 = m.predict(
        &s0,
        &Torque::new(0.2, 0.0, 0.0, 0.0),
        Integrator::SemiImplicitEuler,
    );
    assert!(s1.wheel_speeds[0] > 0.0);
    // no wheel was pushed through zero by friction, none moves against its drive
    let s2 = m.predict(
        &s1,
        &Torque::new(0.2, 0.0, 0.0, 0.0),
        Integrator::SemiImplicitEuler,
    );
    for i in 0..4 {
        assert!(s1.wheel_speeds[i] * s2.wheel_speeds[i] >= 0.0, "wheel {i}");
    }
}

fn sign_changes(history: &[WheelSpeeds], i: usize) -> usize {
    history
        .windows(2)
        .filter(|w| w[0][i] * w[1][i] < 0.0)
        .count()
}

#[test]
fn no_chatter_through_zero_when_coasting_to_rest() {
    for q in [
        WheelSpeeds::new(0.3, 0.0, 0.0, 0.0),
        WheelSpeeds::new(0.05, -0.02, 0.01, 0.0),
        WheelSpeeds::new(2.0, -1.0, 0.5, -3.0),
        WheelSpeeds::new(0.2, 0.2, -0.2, -0.2),
    ] {
        for (name, step) in steppers() {
            let mut s = State::new(Pose::zeros(), q);
            let mut history = vec![q];
            for k in 0..400 {
                s = step(&s, &Torque::zeros(), k as f64 * 0.025);
                history.push(s.wheel_speeds);
            }
            for i in 0..4 {
                // the coupling may drag a wheel once to the other side; friction never flips
                // it back and forth
                assert!(sign_changes(&history, i) <= 1, "{name} wheel {i} from {q}");
            }
            assert_eq!(s.wheel_speeds, WheelSpeeds::zeros(), "{name} from {q}");
        }
    }
}

#[test]
fn no_chatter_under_a_sub_friction_torque_against_the_motion() {
    // wheel 1 turns backwards against a forward torque smaller than friction: it must stop
    // at zero and stay there, not reverse
    let u = Torque::new(0.02, 0.0, 0.0, 0.0);
    for (name, step) in steppers() {
        let mut s = State::new(Pose::zeros(), WheelSpeeds::new(-0.5, 0.0, 0.0, 0.0));
        let mut history = vec![s.wheel_speeds];
        for k in 0..400 {
            s = step(&s, &u, k as f64 * 0.025);
            history.push(s.wheel_speeds);
        }
        assert!(history.iter().all(|w| w[0] <= 0.0), "{name}");
        assert_eq!(s.wheel_speeds, WheelSpeeds::zeros(), "{name}");
    }
}
