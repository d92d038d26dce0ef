//! Integrators: the order of the plant's RK4, the one-step lag of explicit Euler, the
//! prediction error of both Euler variants against the plant, saturation.

mod common;

use approx::assert_relative_eq;
use common::{model, plant_settings};
use mwmr_model::{
    Integrator, Plant, PlantSettings, Pose, RobotModel, RobotParams, State, Torque,
    UncertaintyMode, WheelSpeeds,
};

fn nominal(params: RobotParams, substeps: usize) -> Plant {
    let settings = PlantSettings {
        substeps,
        ..plant_settings(UncertaintyMode::None)
    };
    Plant::new(RobotModel::new(params).unwrap(), &settings, 0).unwrap()
}

fn distance(a: &State, b: &State) -> f64 {
    let d = a.to_array();
    let e = b.to_array();
    d.iter()
        .zip(e)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn rk4_error_ratio(params: RobotParams, s0: State, u: Torque) -> f64 {
    let run = |n: usize| {
        let p = nominal(params.clone(), n);
        let mut s = s0;
        for k in 0..8 {
            s = p.step(&s, &u, k as f64 * 0.025);
        }
        s
    };
    let reference = run(512);
    let e1 = distance(&run(2), &reference);
    let e2 = distance(&run(4), &reference);
    e1 / e2
}

#[test]
fn rk4_error_falls_sixteen_fold_when_the_substep_halves() {
    // turning and translating at once so that θ(t) makes the pose equation nonlinear
    let s0 = State::new(
        Pose::new(0.0, 0.0, 0.2),
        WheelSpeeds::new(30.0, 50.0, 20.0, 45.0),
    );
    let u = Torque::new(5.0, -3.0, 4.0, -5.0); // drives wheels 2 and 4 through zero
    // friction off
    let frictionless = RobotParams {
        static_friction_coefficient: 0.0,
        ..RobotParams::default()
    };
    let ratio = rk4_error_ratio(frictionless, s0, u);
    assert!((12.0..20.0).contains(&ratio), "ratio {ratio}");
    // friction on, wheels away from zero all along: a torque that accelerates every wheel
    let m = model();
    let u = m.mass_matrix() * WheelSpeeds::new(300.0, 500.0, 200.0, 450.0);
    assert!(u.amax() < 5.0);
    let ratio = rk4_error_ratio(RobotParams::default(), s0, u);
    assert!((12.0..20.0).contains(&ratio), "ratio {ratio}");
}

#[test]
fn explicit_euler_delays_the_torque_by_one_step() {
    let m = model();
    let s0 = State::new(Pose::new(0.5, 0.5, 0.0), WheelSpeeds::zeros());
    let u = Torque::repeat(2.0);
    let e1 = m.predict(&s0, &u, Integrator::ExplicitEuler);
    let e2 = m.predict(&e1, &Torque::zeros(), Integrator::ExplicitEuler);
    let i1 = m.predict(&s0, &u, Integrator::SemiImplicitEuler);
    assert_eq!(e1.pose, s0.pose);
    assert!(e2.pose.x > s0.pose.x);
    assert!(i1.pose.x > s0.pose.x);
    // both give the same wheel speeds: only the pose update differs
    assert_eq!(e1.wheel_speeds, i1.wheel_speeds);
    // a constant-torque acceleration from rest: x(t) ≈ ½ a t², semi-implicit gives a t_s²
    // after one step, explicit 0 then a t_s² after two: bracket the exact ½ a t² and 2 a t_s².
    let plant = nominal(RobotParams::default(), 64);
    let p1 = plant.step(&s0, &u, 0.0);
    assert!(p1.pose.x - 0.5 < i1.pose.x - 0.5);
    assert_relative_eq!(
        (i1.pose.x - 0.5) / (p1.pose.x - 0.5),
        2.0,
        max_relative = 0.05
    );
}

/// Largest pose error over a 7-step horizon (N_p of §4) of the prediction model against the
/// nominal RK4 plant, for a sequence of torques of the size the controller uses.
fn horizon_error(integrator: Integrator) -> f64 {
    let m = model();
    let plant = nominal(RobotParams::default(), 10);
    let torques = [
        Torque::new(2.0, -1.0, 0.5, 1.0),
        Torque::new(-1.0, 3.0, 2.0, -2.0),
        Torque::new(0.5, 0.5, -4.0, 1.0),
        Torque::new(5.0, 5.0, 5.0, 5.0),
        Torque::new(-2.0, 1.0, -2.0, 1.0),
        Torque::new(0.0, -3.0, 1.0, 2.0),
        Torque::new(1.0, 1.0, 1.0, -1.0),
    ];
    let mut worst: f64 = 0.0;
    for start in [
        State::new(Pose::new(0.0, 0.0, 0.0), WheelSpeeds::zeros()),
        State::new(
            Pose::new(1.0, 0.0, 1.0),
            WheelSpeeds::new(20.0, 25.0, 15.0, 30.0),
        ),
    ] {
        let (mut a, mut b) = (start, start);
        for (k, u) in torques.iter().enumerate() {
            a = m.predict(&a, u, integrator);
            b = plant.step(&b, u, k as f64 * 0.025);
            worst = worst.max((a.pose - b.pose).amax());
        }
    }
    worst
}

#[test]
fn semi_implicit_euler_predicts_the_plant_better_than_explicit_euler() {
    let semi = horizon_error(Integrator::SemiImplicitEuler);
    let explicit = horizon_error(Integrator::ExplicitEuler);
    assert!(semi < explicit, "semi {semi} explicit {explicit}");
}

#[test]
fn torques_saturate_to_the_motor_limits() {
    let m = model();
    let u = m.saturate(&Torque::new(7.0, -9.0, 4.0, -5.0));
    assert_eq!(u, Torque::new(5.0, -5.0, 4.0, -5.0));
    let s0 = State::default();
    let big = m.predict(&s0, &Torque::repeat(50.0), Integrator::SemiImplicitEuler);
    let max = m.predict(&s0, &Torque::repeat(5.0), Integrator::SemiImplicitEuler);
    assert_eq!(big, max);
    let plant = nominal(RobotParams::default(), 10);
    assert_eq!(
        plant.step(&s0, &Torque::repeat(-50.0), 0.0),
        plant.step(&s0, &Torque::repeat(-5.0), 0.0)
    );
}
