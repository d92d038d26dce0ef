//! The robot's state: world pose and wheel speeds.
//!
//! The dynamic model (13) is second order in the wheel angles `q`, and the pose follows from the
//! wheel speeds by (8), so the state of one robot is `(x, y, θ, q̇₁, q̇₂, q̇₃, q̇₄)`; the wheel
//! angles themselves never enter the equations and are not kept.

use nalgebra::{Vector3, Vector4};
use serde::{Deserialize, Serialize};

/// World-frame pose `(x, y, θ)`: metres, metres, radians (θ is not wrapped).
pub type Pose = Vector3<f64>;
/// Wheel angular speeds `q̇₁..q̇₄`, rad/s, in the wheel order of the Jacobian (4).
pub type WheelSpeeds = Vector4<f64>;
/// Motor torques `u₁..u₄`, N·m, in the wheel order of the Jacobian (4).
pub type Torque = Vector4<f64>;

/// State of one robot: world pose and wheel speeds.
///
/// ```
/// use mwmr_model::{Pose, State, WheelSpeeds};
/// let s = State::new(Pose::new(1.0, 2.0, 0.5), WheelSpeeds::new(1.0, 2.0, 3.0, 4.0));
/// assert_eq!(State::from_array(s.to_array()), s);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct State {
    /// World-frame pose `(x, y, θ)` (m, m, rad).
    pub pose: Pose,
    /// Wheel angular speeds (rad/s).
    pub wheel_speeds: WheelSpeeds,
}

impl State {
    /// A state from its two parts.
    pub fn new(pose: Pose, wheel_speeds: WheelSpeeds) -> Self {
        Self { pose, wheel_speeds }
    }

    /// `[x, y, θ, q̇₁, q̇₂, q̇₃, q̇₄]`.
    pub fn to_array(&self) -> [f64; 7] {
        let p = &self.pose;
        let w = &self.wheel_speeds;
        [p[0], p[1], p[2], w[0], w[1], w[2], w[3]]
    }

    /// Inverse of [`State::to_array`].
    pub fn from_array(a: [f64; 7]) -> Self {
        Self {
            pose: Pose::new(a[0], a[1], a[2]),
            wheel_speeds: WheelSpeeds::new(a[3], a[4], a[5], a[6]),
        }
    }
}
