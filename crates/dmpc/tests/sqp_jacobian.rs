//! The analytic Jacobians of the prediction step (`mwmr_dmpc::controllers::sqp::Linearization`) against central
//! finite differences of `RobotModel::predict`, for both integrators, with wheels turning and
//! with a wheel held by stiction.
#![deny(clippy::float_cmp)]

mod common;

use common::model;
use mwmr_dmpc::controllers::sqp::Linearization;
use mwmr_model::{Integrator, Pose, State, Torque, WheelSpeeds};

/// Central-difference step: large against round-off of the ~1e0 state, small against curvature.
const H: f64 = 1e-6;
/// Relative tolerance on each entry, relative to the largest entry of its column (plus 1e-9):
/// central differences are O(h²) ≈ 1e-12 accurate, round-off O(ε/h) ≈ 1e-10.
const REL: f64 = 1e-6;

fn check(state: State, torque: Torque, integrator: Integrator) {
    let m = model();
    let lin = Linearization::new(m.clone());
    let (next, a, b) = lin.step(&state, &torque, integrator);
    assert_eq!(next, m.predict(&state, &torque, integrator));
    let x0 = state.to_array();
    for col in 0..7 {
        let mut xp = x0;
        let mut xm = x0;
        xp[col] += H;
        xm[col] -= H;
        let fp = m
            .predict(&State::from_array(xp), &torque, integrator)
            .to_array();
        let fm = m
            .predict(&State::from_array(xm), &torque, integrator)
            .to_array();
        let fd: Vec<f64> = (0..7).map(|r| (fp[r] - fm[r]) / (2.0 * H)).collect();
        let scale = fd.iter().fold(1e-9_f64, |s, v| s.max(v.abs()));
        for (r, v) in fd.iter().enumerate() {
            assert!(
                (a[(r, col)] - v).abs() <= REL * scale,
                "{integrator:?} A[{r},{col}] = {} vs FD {v}",
                a[(r, col)]
            );
        }
    }
    for col in 0..4 {
        let mut up = torque;
        let mut um = torque;
        up[col] += H;
        um[col] -= H;
        let fp = m.predict(&state, &up, integrator).to_array();
        let fm = m.predict(&state, &um, integrator).to_array();
        let fd: Vec<f64> = (0..7).map(|r| (fp[r] - fm[r]) / (2.0 * H)).collect();
        let scale = fd.iter().fold(1e-9_f64, |s, v| s.max(v.abs()));
        for (r, v) in fd.iter().enumerate() {
            assert!(
                (b[(r, col)] - v).abs() <= REL * scale,
                "{integrator:?} B[{r},{col}] = {} vs FD {v}",
                b[(r, col)]
            );
        }
    }
}

const BOTH: [Integrator; 2] = [Integrator::ExplicitEuler, Integrator::SemiImplicitEuler];

#[test]
fn jacobians_match_central_differences_while_moving() {
    let states = [
        State::new(
            Pose::new(1.0, 2.0, 0.7),
            WheelSpeeds::new(20.0, 25.0, 18.0, 30.0),
        ),
        State::new(
            Pose::new(-3.0, 0.5, -2.4),
            WheelSpeeds::new(-12.0, 7.0, 9.0, -15.0),
        ),
        State::new(
            Pose::new(0.0, 0.0, 3.0),
            WheelSpeeds::new(5.0, -5.0, 5.0, -5.0),
        ),
    ];
    let torques = [
        Torque::new(1.0, -0.5, 2.0, 0.3),
        Torque::new(-4.0, 4.5, 0.1, -1.2),
        Torque::new(0.2, 0.2, -0.2, -0.2),
    ];
    for integrator in BOTH {
        for state in states {
            for torque in torques {
                check(state, torque, integrator);
            }
        }
    }
}

#[test]
fn jacobians_match_central_differences_with_a_wheel_held_by_stiction() {
    // At rest, a torque pattern whose holding torque on wheel 3 is within the friction cone
    // (f R_w = 0.0245 N·m) keeps that wheel at zero: its row of ∂q̇⁺ must be zero, and the
    // others follow the reduced block (M_FF)⁻¹.
    let m = model();
    let state = State::new(
        Pose::new(0.3, -0.2, 0.4),
        WheelSpeeds::new(4.0, 3.0, 0.0, 5.0),
    );
    for integrator in BOTH {
        // Find a torque on wheel 3 well inside the set that holds it (the set is ~0.05 N·m wide).
        let held = |u3: f64| {
            let t = Torque::new(0.5, 0.4, u3, 0.6);
            m.predict(&state, &t, integrator).wheel_speeds[2].abs() <= 0.0
        };
        let u3 = (-5000..=5000)
            .map(|i| f64::from(i) * 1e-3)
            .find(|&u| held(u) && held(u - 1e-4) && held(u + 1e-4))
            .expect("some torque on wheel 3 holds it");
        let torque = Torque::new(0.5, 0.4, u3, 0.6);
        let next = m.predict(&state, &torque, integrator);
        assert!(next.wheel_speeds[0].abs() > 0.0, "the other wheels turn");
        check(state, torque, integrator);
        let (_, a, b) = Linearization::new(m.clone()).step(&state, &torque, integrator);
        assert!((0..7).all(|c| a[(5, c)].abs() <= 0.0));
        assert!((0..4).all(|c| b[(5, c)].abs() <= 0.0));
    }
}

#[test]
fn saturated_torque_has_no_effect() {
    let lin = Linearization::new(model());
    let state = State::new(Pose::new(0.0, 0.0, 0.1), WheelSpeeds::repeat(10.0));
    let (_, _, b) = lin.step(
        &state,
        &Torque::new(9.0, 1.0, 1.0, 1.0),
        Integrator::SemiImplicitEuler,
    );
    assert!(b.column(0).iter().all(|v| v.abs() <= 0.0));
    assert!(b.column(1).iter().any(|v| v.abs() > 0.0));
}
