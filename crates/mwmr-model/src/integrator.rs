//! The prediction model `f(·)` of (25)/(27): one step of length `t_s` of (8) and (13).
//!
//! Both integrators advance the wheel speeds the same way, explicit in the torque and the
//! viscous term and implicit in the static-friction impulse (see the friction module doc):
//! `q̇_{k+1} = argmin ½‖v − v*‖²_M + t_s f R_w ‖v‖₁`, `v* = q̇_k + t_s M_n⁻¹(u_k − H_n R_w² q̇_k)`.
//! They differ in the pose:
//!
//! * [`Integrator::ExplicitEuler`]: `x_{k+1} = x_k + t_s T(θ_k) J⁺ q̇_k`. A torque `u_k` changes
//!   `q̇_{k+1}` and reaches the pose only at `x_{k+2}`: the first torque of a horizon has no
//!   effect on the first predicted pose, and the last torque none on any pose of the horizon.
//! * [`Integrator::SemiImplicitEuler`] (default): `x_{k+1} = x_k + t_s T(θ_k) J⁺ q̇_{k+1}`. The
//!   torque reaches the pose in the same step, which is what the cost (30) assumes
//!   (`x(k+s+1|k)` is penalised together with `u(k+s|k)`), and over a 7-step horizon of random
//!   torques its position error against the RK4 plant is half that of explicit Euler, the
//!   heading error about equal (figures in `docs/paper-map.md`, "§2.1 Model").
//!
//! Torques are saturated to `[torque_min, torque_max]` inside [`crate::RobotModel::predict`]
//! (constraint (28)). The heading's sine and cosine come from [`crate::trig::sin_cos`].

use serde::{Deserialize, Serialize};

use crate::dynamics::RobotModel;
use crate::kinematics::rotate_by;
use crate::state::{State, Torque};
use crate::trig::sin_cos;

/// How [`RobotModel::predict`] steps the pose (serde: `explicit_euler`, `semi_implicit_euler`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Pose from the wheel speeds at the start of the step: torque reaches the pose after two
    /// steps.
    ExplicitEuler,
    /// Pose from the wheel speeds at the end of the step (symplectic Euler): torque reaches
    /// the pose after one step. Default: measured closer to the plant and matches (30).
    #[default]
    SemiImplicitEuler,
}

impl RobotModel {
    /// One prediction step of length `t_s` from `state` under `torque` (saturated first).
    ///
    /// Does not allocate. Nominal model: no uncertainty, no disturbance.
    ///
    /// ```
    /// use mwmr_model::{Integrator, Pose, RobotModel, RobotParams, State, Torque, WheelSpeeds};
    /// let model = RobotModel::new(RobotParams::default())?;
    /// let s0 = State::default();
    /// let u = Torque::new(-1.0, 1.0, 1.0, -1.0); // sideways, along body y
    /// let explicit = model.predict(&s0, &u, Integrator::ExplicitEuler);
    /// let semi = model.predict(&s0, &u, Integrator::SemiImplicitEuler);
    /// assert_eq!(explicit.pose, Pose::zeros()); // the torque has not reached the pose yet
    /// assert!(semi.pose.y > 0.0);
    /// # Ok::<(), mwmr_model::ModelError>(())
    /// ```
    #[inline]
    pub fn predict(&self, state: &State, torque: &Torque, integrator: Integrator) -> State {
        self.predict_saturated(state, &self.saturate(torque), integrator)
    }

    /// [`predict`](Self::predict) for a torque that already lies in the torque box (as
    /// [`saturate`](Self::saturate) returns it): the same result without saturating again.
    /// A torque outside the box is used as given.
    ///
    /// `T(θ)` uses [`crate::trig::sin_cos`] (within an ulp of the C library's, cheaper).
    #[inline]
    pub fn predict_saturated(&self, state: &State, u: &Torque, integrator: Integrator) -> State {
        let h = self.params().sample_time;
        let q_dot = &state.wheel_speeds;
        let next = self.wheels.velocity_step(q_dot, u, h);
        let moving = match integrator {
            Integrator::ExplicitEuler => q_dot,
            Integrator::SemiImplicitEuler => &next,
        };
        let pose_dot = rotate_by(sin_cos(state.pose[2]), &(self.jacobian_pinv() * moving));
        State {
            pose: state.pose + pose_dot * h,
            wheel_speeds: next,
        }
    }
}
