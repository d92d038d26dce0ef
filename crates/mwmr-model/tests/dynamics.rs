//! Dynamics (9)–(15): the mass matrix from the kinetic energy and as printed, the identity with
//! (15), energy decay, the torque patterns and rotation equivariance.

mod common;

use approx::{assert_abs_diff_eq, assert_relative_eq};
use common::{model, plant_settings};
use mwmr_model::nalgebra::{Matrix3, Matrix4, Vector3, Vector4};
use mwmr_model::{
    Integrator, Plant, PlantSettings, Pose, RobotModel, RobotParams, State, Torque,
    UncertaintyMode, WheelSpeeds, rotation, rotation_derivative,
};
use proptest::prelude::*;

fn nominal_plant(model: RobotModel) -> Plant {
    Plant::new(model, &plant_settings(UncertaintyMode::None), 0).unwrap()
}

#[test]
fn derived_scalars_follow_table_1() {
    let m = model();
    assert_relative_eq!(m.wheel_mass(), 0.5, epsilon = 1e-15); // 2 J_w / R_w²
    assert_relative_eq!(m.friction_force(), 0.49, epsilon = 1e-15); // μ m_w g
    assert_relative_eq!(m.j_b(), 5.0 * 0.0025 / 8.0, epsilon = 1e-18);
    assert_relative_eq!(
        m.j_a(),
        0.01875 * 0.0025 / (16.0 * 0.29 * 0.29),
        epsilon = 1e-18
    );
    assert_relative_eq!(
        *m.viscous_matrix(),
        Matrix4::identity() * 0.2,
        epsilon = 1e-15
    );
}

#[test]
fn mass_matrix_is_the_kinetic_energy_9_in_wheel_speeds() {
    let p = RobotParams::default();
    let m = model();
    let jp = m.jacobian_pinv();
    let d = Matrix3::from_diagonal(&Vector3::new(p.mass, p.mass, p.inertia_z));
    let expected = jp.transpose() * d * jp + Matrix4::identity() * p.inertia_wheel;
    assert_relative_eq!(*m.mass_matrix(), expected, epsilon = 1e-15);
    // ½ q̇ᵀ M q̇ equals (9) written with the world velocity, for arbitrary q̇ and θ
    for (k, q) in [
        Vector4::new(1.0, -2.0, 3.0, 0.5),
        Vector4::new(-7.0, 0.1, 0.0, 2.0),
        Vector4::new(1.0, 1.0, -1.0, -1.0),
    ]
    .iter()
    .enumerate()
    {
        let theta = 0.7 * k as f64;
        let w = m.world_velocity(theta, q);
        let k9 = 0.5 * p.mass * (w[0] * w[0] + w[1] * w[1])
            + 0.5 * p.inertia_z * w[2] * w[2]
            + 0.5 * p.inertia_wheel * q.norm_squared();
        let quad = 0.5 * (q.transpose() * m.mass_matrix() * q)[0];
        assert_relative_eq!(quad, k9, max_relative = 1e-12);
        let s = State::new(Pose::new(0.0, 0.0, theta), *q);
        assert_relative_eq!(m.kinetic_energy(&s), k9, max_relative = 1e-12);
    }
}

#[test]
fn mass_matrix_equals_the_printed_eq_14() {
    let m = model();
    let (a, b, w) = (m.j_a(), m.j_b(), RobotParams::default().inertia_wheel);
    let d = a + b + w;
    let printed = Matrix4::new(
        d,
        -a,
        a,
        b - a, //
        -a,
        d,
        b - a,
        a, //
        a,
        b - a,
        d,
        -a, //
        b - a,
        a,
        -a,
        d,
    );
    assert_relative_eq!(*m.mass_matrix(), printed, epsilon = 1e-15);
    assert_relative_eq!(
        m.mass_matrix() * m.mass_matrix_inv(),
        Matrix4::identity(),
        epsilon = 1e-12
    );
}

/// ẍ by (15) as printed, with `Ṫ⁻¹` read as `d(T⁻¹)/dt = θ̇ (dT/dθ)ᵀ`.
fn eq15(
    m: &RobotModel,
    theta: f64,
    x_dot: &Vector3<f64>,
    q_dot: &WheelSpeeds,
    u: &Torque,
) -> Vector3<f64> {
    let p = m.params();
    let r = p.wheel_radius;
    let t = rotation(theta);
    let t_inv = t.transpose();
    let t_inv_dot = rotation_derivative(theta).transpose() * x_dot[2];
    let jp = m.jacobian_pinv();
    let minv = m.mass_matrix_inv();
    let f = m.friction_force();
    let friction = q_dot.map(|v| f * v.signum());
    t * jp * minv * u
        - t * jp * minv * friction * r
        - (t * t_inv_dot + t * jp * minv * m.viscous_matrix() * m.jacobian() * t_inv * (r * r))
            * x_dot
}

#[test]
fn dynamics_equal_the_pose_form_15() {
    let m = model();
    let cases = [
        (
            0.3,
            Vector3::new(0.4, -0.1, 0.8),
            Torque::new(1.0, -2.0, 0.5, 3.0),
        ),
        (
            -2.0,
            Vector3::new(-0.2, 0.3, -1.5),
            Torque::new(-4.0, 0.0, 2.0, 1.0),
        ),
        (
            5.0,
            Vector3::new(1.0, 1.0, 0.1),
            Torque::new(0.1, 0.2, 0.3, 0.4),
        ),
    ];
    for (theta, body, u) in cases {
        // q̇ in the range of J (no null mode), all wheels turning
        let q_dot = m.wheel_speeds_for_body_velocity(&body);
        assert!(q_dot.iter().all(|v| v.abs() > 1e-3));
        let x_dot = m.world_velocity(theta, &q_dot);
        let s = State::new(Pose::new(0.0, 0.0, theta), q_dot);
        let d = m.derivative(&s, &u);
        // differentiate ẋ = T(θ) J⁺ q̇: ẍ = θ̇ T'(θ) J⁺ q̇ + T(θ) J⁺ q̈
        let chain = rotation_derivative(theta) * m.jacobian_pinv() * q_dot * x_dot[2]
            + rotation(theta) * m.jacobian_pinv() * d.wheel_speeds;
        let printed = eq15(&m, theta, &x_dot, &q_dot, &u);
        assert_relative_eq!(chain, printed, max_relative = 1e-10, epsilon = 1e-10);
        // and by central differences along the flow
        let h = 1e-6;
        let fwd = m.world_velocity(theta + h * d.pose[2], &(q_dot + d.wheel_speeds * h));
        let bwd = m.world_velocity(theta - h * d.pose[2], &(q_dot - d.wheel_speeds * h));
        assert_relative_eq!(
            (fwd - bwd) / (2.0 * h),
            printed,
            max_relative = 1e-6,
            epsilon = 1e-6
        );
    }
}

#[test]
fn pose_form_15_also_holds_with_a_null_mode_when_all_lambda_are_equal() {
    let m = model();
    let theta = 1.1;
    let q_dot = WheelSpeeds::new(3.0, 1.0, -2.0, -0.5); // has a (1,1,−1,−1) component
    let u = Torque::new(0.3, -0.7, 1.2, 0.1);
    let x_dot = m.world_velocity(theta, &q_dot);
    let d = m.derivative(&State::new(Pose::new(0.0, 0.0, theta), q_dot), &u);
    let chain = rotation_derivative(theta) * m.jacobian_pinv() * q_dot * x_dot[2]
        + rotation(theta) * m.jacobian_pinv() * d.wheel_speeds;
    assert_relative_eq!(chain, eq15(&m, theta, &x_dot, &q_dot, &u), epsilon = 1e-10);
}

#[test]
fn torque_patterns_move_the_body_along_its_axes() {
    // (checked against J: the sign convention of (4) makes the patterns of the issue right)
    let m = model();
    let plant = nominal_plant(m.clone());
    let theta = 0.6;
    let s0 = State::new(Pose::new(1.0, 2.0, theta), WheelSpeeds::zeros());
    let patterns = [
        (Torque::repeat(2.0), 0),               // body x
        (Torque::new(-2.0, 2.0, 2.0, -2.0), 1), // body y
        (Torque::new(-2.0, 2.0, -2.0, 2.0), 2), // turn
    ];
    for (u, axis) in patterns {
        let mut s = s0;
        let mut p = s0;
        for k in 0..5 {
            s = m.predict(&s, &u, Integrator::SemiImplicitEuler);
            p = plant.step(&p, &u, k as f64 * 0.025);
        }
        for st in [s, p] {
            let body_disp = rotation(theta).transpose() * (st.pose - s0.pose);
            let moved = body_disp[axis];
            assert!(moved > 1e-3, "axis {axis}: {body_disp}");
            for other in (0..3).filter(|&a| a != axis) {
                // turning rotates the body frame; only the pure translations stay on one axis
                if axis != 2 {
                    assert_abs_diff_eq!(body_disp[other], 0.0, epsilon = 1e-12);
                }
            }
            if axis == 2 {
                assert_abs_diff_eq!(st.pose[0], s0.pose[0], epsilon = 1e-12);
                assert_abs_diff_eq!(st.pose[1], s0.pose[1], epsilon = 1e-12);
            }
        }
    }
}

fn energy_never_increases(step: impl Fn(&State, f64) -> State, m: &RobotModel, s0: State) {
    let mut s = s0;
    let mut e = m.kinetic_energy(&s);
    for k in 0..4000 {
        let next = step(&s, k as f64 * 0.025);
        let e_next = m.kinetic_energy(&next);
        assert!(e_next <= e * (1.0 + 1e-14), "step {k}: {e} -> {e_next}");
        s = next;
        e = e_next;
    }
    // friction stops the robot in finite time
    assert_eq!(s.wheel_speeds, WheelSpeeds::zeros());
}

#[test]
fn kinetic_energy_never_increases_without_torque() {
    let m = model();
    let plant = nominal_plant(m.clone());
    let starts = [
        WheelSpeeds::new(10.0, -3.0, 0.2, 5.0),
        WheelSpeeds::new(0.3, 0.3, -0.3, -0.3),
        WheelSpeeds::new(-1.0, 2.0, -0.01, 0.7),
    ];
    for q in starts {
        let s0 = State::new(Pose::new(0.0, 0.0, 0.3), q);
        for integrator in [Integrator::ExplicitEuler, Integrator::SemiImplicitEuler] {
            energy_never_increases(|s, _| m.predict(s, &Torque::zeros(), integrator), &m, s0);
        }
        energy_never_increases(|s, t| plant.step(s, &Torque::zeros(), t), &m, s0);
    }
}

fn rotate_state(s: &State, phi: f64) -> State {
    let xy = rotation(phi) * Vector3::new(s.pose[0], s.pose[1], 0.0);
    State::new(Pose::new(xy[0], xy[1], s.pose[2] + phi), s.wheel_speeds)
}

proptest! {
    #[test]
    fn dynamics_are_equivariant_under_a_rotation_of_the_world(
        x in -5.0..5.0f64, y in -5.0..5.0f64, th in -4.0..4.0f64, phi in -4.0..4.0f64,
        q in prop::array::uniform4(-20.0..20.0f64), u in prop::array::uniform4(-6.0..6.0f64),
    ) {
        let m = model();
        let plant = Plant::new(m.clone(), &PlantSettings::default(), 3).unwrap();
        let s = State::new(Pose::new(x, y, th), WheelSpeeds::from(q));
        let u = Torque::from(u);
        let rs = rotate_state(&s, phi);
        // derivative: pose rate rotates, wheel accelerations are unchanged
        let d = m.derivative(&s, &u);
        let rd = m.derivative(&rs, &u);
        let rot = rotation(phi);
        let expected = Vector3::new((rot * d.pose)[0], (rot * d.pose)[1], d.pose[2]);
        prop_assert!((rd.pose - expected).amax() < 1e-10);
        prop_assert!((rd.wheel_speeds - d.wheel_speeds).amax() < 1e-9);
        // one prediction step and one plant step commute with the rotation
        for integrator in [Integrator::ExplicitEuler, Integrator::SemiImplicitEuler] {
            let a = rotate_state(&m.predict(&s, &u, integrator), phi);
            let b = m.predict(&rs, &u, integrator);
            prop_assert!((a.pose - b.pose).amax() < 1e-9);
            prop_assert!((a.wheel_speeds - b.wheel_speeds).amax() < 1e-9);
        }
        let a = rotate_state(&plant.step(&s, &u, 0.1), phi);
        let b = plant.step(&rs, &u, 0.1);
        prop_assert!((a.pose - b.pose).amax() < 1e-9);
        prop_assert!((a.wheel_speeds - b.wheel_speeds).amax() < 1e-9);
    }
}

#[test]
fn torque_towards_reaches_its_target_speeds_in_one_explicit_step() {
    // On the nominal model, explicit Euler over τ = t_s is q̇⁺ = q̇ + t_s M⁻¹(u − H R² q̇ − f R sgn q̇):
    // with wheels turning the way of their targets the torque is dead-beat.
    let m = model();
    let h = m.params().sample_time;
    let q = Vector4::new(3.0, 2.0, 4.0, 1.0);
    let target = Vector4::new(3.5, 1.5, 4.2, 0.8);
    let u = m.torque_towards(&q, &target, h);
    let state = State {
        pose: Vector3::zeros(),
        wheel_speeds: q,
    };
    let next = m.predict(&state, &u, Integrator::ExplicitEuler);
    assert_abs_diff_eq!(next.wheel_speeds, target, epsilon = 1e-9);
    // Holding a speed needs exactly the viscous and friction torques.
    let hold = m.torque_towards(&q, &q, h);
    let r = m.params().wheel_radius;
    let expected = m.viscous_matrix() * q * (r * r) + Vector4::repeat(m.friction_force() * r);
    assert_abs_diff_eq!(hold, expected, epsilon = 1e-9);
}
