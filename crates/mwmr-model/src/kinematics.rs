//! Kinematics of the mecanum-wheeled robot, §2.1.1, eqs (1)–(8).
//!
//! * (1)–(2): world velocity from body velocity, `ẋ = T(θ) ẋ_b` with
//!   `T(θ) = [[cos θ, −sin θ, 0], [sin θ, cos θ, 0], [0, 0, 1]]` ([`rotation`]).
//! * (3)–(4): inverse kinematics `q̇ = J ẋ_b` with
//!   `J = (1/R_w) [[1, −1, −(a+b)], [1, 1, a+b], [1, 1, −(a+b)], [1, −1, a+b]]` ([`jacobian`]).
//! * (5)–(7): forward kinematics `ẋ_b = J⁺ q̇`, `J⁺ = (JᵀJ)⁻¹Jᵀ`, which evaluates to
//!   `(R_w/4) [[1, 1, 1, 1], [−1, 1, 1, −1], [−1/(a+b), 1/(a+b), −1/(a+b), 1/(a+b)]]`
//!   ([`jacobian_pinv`]; the code computes (5), a test checks it against the printed (7)).
//! * (8): `ẋ = T(θ) J⁺ q̇` ([`crate::RobotModel::world_velocity`]).
//!
//! The rows of `J⁺` are orthogonal, so the wheel-speed space splits into the three body modes
//! `(1,1,1,1)` (forward, body x), `(−1,1,1,−1)` (sideways, body y), `(−1,1,−1,1)` (turn) and the
//! null mode `(1,1,−1,−1)`, which spins the wheels against each other without moving the body.

use crate::state::Pose;
use nalgebra::{Matrix3, Matrix3x4, Matrix4x3, Vector3};
use std::f64::consts::PI;

use crate::params::RobotParams;

/// The rotation `T(θ)` of the body frame with respect to the world frame, eq (2).
///
/// ```
/// use mwmr_model::{nalgebra::Vector3, rotation};
/// let v = rotation(std::f64::consts::FRAC_PI_2) * Vector3::new(1.0, 0.0, 0.3);
/// approx::assert_relative_eq!(v, Vector3::new(0.0, 1.0, 0.3), epsilon = 1e-15);
/// ```
pub fn rotation(theta: f64) -> Matrix3<f64> {
    let (s, c) = theta.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// `dT/dθ`; the time derivative of (2) is `Ṫ = θ̇ dT/dθ`.
pub fn rotation_derivative(theta: f64) -> Matrix3<f64> {
    let (s, c) = theta.sin_cos();
    Matrix3::new(-s, -c, 0.0, c, -s, 0.0, 0.0, 0.0, 0.0)
}

/// `T(θ) v` without forming the matrix (the same arithmetic as `rotation(theta) * v`).
#[inline]
pub(crate) fn rotate(theta: f64, v: &Vector3<f64>) -> Vector3<f64> {
    rotate_by(theta.sin_cos(), v)
}

/// `T(θ) v` from `(sin θ, cos θ)`.
#[inline]
pub(crate) fn rotate_by((s, c): (f64, f64), v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])
}

/// The inverse-kinematics Jacobian `J` of eq (4), mapping body velocity `(ẋ_b, ẏ_b, θ̇)` to
/// wheel speeds.
pub fn jacobian(params: &RobotParams) -> Matrix4x3<f64> {
    let l = params.lever();
    let k = 1.0 / params.wheel_radius;
    Matrix4x3::new(
        1.0, -1.0, -l, //
        1.0, 1.0, l, //
        1.0, 1.0, -l, //
        1.0, -1.0, l,
    ) * k
}

/// The Moore–Penrose inverse `J⁺ = (JᵀJ)⁻¹Jᵀ` of eq (5); `None` if `JᵀJ` is singular (it is
/// not for valid parameters: `JᵀJ = diag(4, 4, 4(a+b)²)/R_w²`).
pub fn jacobian_pinv(j: &Matrix4x3<f64>) -> Option<Matrix3x4<f64>> {
    let jtj = j.transpose() * j;
    jtj.try_inverse().map(|inv| inv * j.transpose())
}

/// Wraps an angle to `(−π, π]`.
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    // For |a| < 2π, `a % 2π` is `a` exactly (fmod is exact and the quotient truncates to 0), so
    // the library call, most of this function's time, is skipped without changing any result.
    let mut w = if a.abs() < 2.0 * PI {
        a
    } else {
        a % (2.0 * PI)
    };
    if w > PI {
        w -= 2.0 * PI;
    } else if w <= -PI {
        w += 2.0 * PI;
    }
    w
}

/// The tracking error `pose − desired`, the heading difference wrapped to `(−π, π]`: the one
/// convention of every error the project reports (the metrics (52), the CSV files, the plots).
#[inline]
pub fn pose_error(pose: &Pose, desired: &Pose) -> Pose {
    let e = pose - desired;
    Pose::new(e.x, e.y, wrap_angle(e.z))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn wrap_angle_range() {
        assert_relative_eq!(wrap_angle(3.0 * PI), PI, epsilon = 1e-12);
        assert_relative_eq!(wrap_angle(-3.0 * PI), PI, epsilon = 1e-12);
        assert_relative_eq!(wrap_angle(0.5), 0.5, epsilon = 1e-15);
        assert_relative_eq!(wrap_angle(2.0 * PI + 0.1), 0.1, epsilon = 1e-12);
        assert_relative_eq!(wrap_angle(-PI), PI, epsilon = 1e-15);
    }

    #[test]
    fn pose_error_wraps_the_heading_only() {
        let e = pose_error(&Pose::new(1.0, 2.0, 3.0), &Pose::new(0.5, 3.0, -3.0));
        assert_relative_eq!(e.x, 0.5, epsilon = 1e-15);
        assert_relative_eq!(e.y, -1.0, epsilon = 1e-15);
        assert_relative_eq!(e.z, 6.0 - 2.0 * PI, epsilon = 1e-12);
    }
}
