//! Kinematics (1)–(8): the pseudo-inverse, the printed (7), the motion patterns of the wheels.

mod common;

use approx::assert_relative_eq;
use common::model;
use mwmr_model::nalgebra::{Matrix3, Matrix3x4, Vector3, Vector4};
use mwmr_model::{RobotParams, rotation};

#[test]
fn pinv_is_the_moore_penrose_inverse_of_j() {
    let m = model();
    let j = m.jacobian();
    let by_formula = (j.transpose() * j).try_inverse().unwrap() * j.transpose();
    assert_relative_eq!(*m.jacobian_pinv(), by_formula, epsilon = 1e-12);
    let by_svd = j.pseudo_inverse(1e-12).unwrap();
    assert_relative_eq!(*m.jacobian_pinv(), by_svd, epsilon = 1e-10);
    assert_relative_eq!(m.jacobian_pinv() * j, Matrix3::identity(), epsilon = 1e-12);
}

#[test]
fn pinv_equals_the_printed_eq_7() {
    let p = RobotParams::default();
    let m = model();
    let l = 1.0 / (p.half_length + p.half_width);
    let printed = Matrix3x4::new(
        1.0, 1.0, 1.0, 1.0, //
        -1.0, 1.0, 1.0, -1.0, //
        -l, l, -l, l,
    ) * (p.wheel_radius / 4.0);
    assert_relative_eq!(*m.jacobian_pinv(), printed, epsilon = 1e-15);
    // the entries the issue quotes: R_w/4 = 0.0125 and R_w/(4(a+b)) = 0.0431
    assert_relative_eq!(printed[(0, 0)], 0.0125, epsilon = 1e-15);
    assert_relative_eq!(printed[(2, 1)], 0.043103448275862, epsilon = 1e-12);
}

#[test]
fn wheel_patterns_move_the_body_along_its_axes() {
    let m = model();
    let r = RobotParams::default().wheel_radius;
    // equal speeds: straight along body x
    let b = m.body_velocity(&Vector4::repeat(1.0));
    assert_relative_eq!(b, Vector3::new(r, 0.0, 0.0), epsilon = 1e-15);
    // (−,+,+,−): along body y (positive)
    let b = m.body_velocity(&Vector4::new(-1.0, 1.0, 1.0, -1.0));
    assert_relative_eq!(b, Vector3::new(0.0, r, 0.0), epsilon = 1e-15);
    // (−,+,−,+): turn in place, counter-clockwise
    let b = m.body_velocity(&Vector4::new(-1.0, 1.0, -1.0, 1.0));
    assert_relative_eq!(b, Vector3::new(0.0, 0.0, r / 0.29), epsilon = 1e-15);
    // (+,+,−,−): the null mode, no body motion
    let b = m.body_velocity(&Vector4::new(1.0, 1.0, -1.0, -1.0));
    assert_relative_eq!(b, Vector3::zeros(), epsilon = 1e-15);
}

#[test]
fn inverse_kinematics_round_trips_through_the_world_frame() {
    let m = model();
    let world = Vector3::new(0.3, -0.2, 0.7);
    for theta in [0.0, 0.4, -2.0, 3.0] {
        let q = m.wheel_speeds_for_world_velocity(theta, &world);
        assert_relative_eq!(m.world_velocity(theta, &q), world, epsilon = 1e-14);
        let body = rotation(theta).transpose() * world;
        assert_relative_eq!(q, m.wheel_speeds_for_body_velocity(&body), epsilon = 1e-12);
    }
}

#[test]
fn rotation_is_orthonormal_with_unit_determinant() {
    for theta in [0.0, 0.1, 1.7, -3.0] {
        let t = rotation(theta);
        assert_relative_eq!(t * t.transpose(), Matrix3::identity(), epsilon = 1e-15);
        assert_relative_eq!(t.determinant(), 1.0, epsilon = 1e-15);
    }
}
