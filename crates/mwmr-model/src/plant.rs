//! The uncertain plant (16)–(17): the "real" robot the controllers act on.
//!
//! `ẋ = T(θ)(J⁺ + ΔJ) q̇` (16) and
//! `(M_n + ΔM) q̈ = u + u_d(t) − (H_n + ΔH) R_w² q̇ − (F(q̇) + ΔF) R_w` (17), with the deltas
//! drawn once from a seed (see the uncertainty module doc for how the bounds are read) and
//! `u_d(t)` a drawn disturbance profile. The plant integrates the state `(x, q̇)` directly,
//! which is what (18) expresses in the pose.
//!
//! **Integration.** [`Plant::step`] covers one sampling period `t_s` with `substeps` classical
//! Runge–Kutta (RK4) steps under a zero-order-hold torque (saturated first). RK4 is fourth
//! order where the friction signs do not change. When a wheel with static friction changes
//! sign within a sub-step, in the final value or in any RK4 stage (static friction is
//! discontinuous there), the sub-step is redone with the implicit friction impulse of the
//! friction module (first order, exact stiction, no chatter), so that a wheel that friction
//! can stop stops exactly at zero and stays there. Without this, RK4 averages the two friction
//! signs and keeps a slowly turning wheel in a spurious orbit around zero, gaining energy.
//! Wheels exactly at rest get their static friction from its set in every RK4 stage.
//!
//! ```
//! use mwmr_model::{Plant, PlantSettings, RobotModel, RobotParams, State, Torque};
//! let model = RobotModel::new(RobotParams::default())?;
//! let plant = Plant::new(model, &PlantSettings::default(), 42)?;
//! let s1 = plant.step(&State::default(), &Torque::repeat(1.0), 0.0);
//! assert!(s1.pose.x > 0.0);
//! # Ok::<(), mwmr_model::ModelError>(())
//! ```

use nalgebra::{Matrix3x4, Matrix4, Vector4};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

use crate::disturbance::DisturbanceProfile;
use crate::dynamics::RobotModel;
use crate::error::ModelError;
use crate::friction::WheelDynamics;
use crate::kinematics::rotate;
use crate::state::{State, Torque};
use crate::uncertainty::{
    UncertaintyMode, UncertaintySettings, draw_friction, draw_kinematic, draw_mass, draw_symmetric,
};

/// Largest accepted [`PlantSettings::substeps`].
pub const MAX_SUBSTEPS: usize = 100_000;

/// Settings of the plant. `Default`: 10 RK4 sub-steps per `t_s` and §4's uncertainty.
///
/// ```
/// use mwmr_model::PlantSettings;
/// assert!(PlantSettings::default().validate().is_ok());
/// let bad = PlantSettings { substeps: 0, ..PlantSettings::default() };
/// assert!(bad.validate().is_err());
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlantSettings {
    /// RK4 sub-steps per sampling period `t_s`. Default 10 (2.5 ms sub-steps; the fastest mode
    /// of the wheels, the viscous null mode, has a 1.25 s time constant, so this is for the
    /// torque and friction transients, not for stability). Must be in 1..=100000.
    pub substeps: usize,
    /// Uncertainty and disturbance. Default [`UncertaintySettings::default`].
    pub uncertainty: UncertaintySettings,
}

impl Default for PlantSettings {
    fn default() -> Self {
        Self {
            substeps: 10,
            uncertainty: UncertaintySettings::default(),
        }
    }
}

impl PlantSettings {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ModelError::InvalidCount`] for `substeps`, or the first invalid uncertainty field.
    pub fn validate(&self) -> Result<(), ModelError> {
        if !(1..=MAX_SUBSTEPS).contains(&self.substeps) {
            return Err(ModelError::InvalidCount {
                field: "substeps",
                value: self.substeps,
                expected: "an integer in 1..=100000",
            });
        }
        self.uncertainty.validate()
    }
}

/// The uncertain robot: nominal model plus drawn `ΔJ`, `ΔM`, `ΔH`, `ΔF` and `u_d(t)`.
#[derive(Clone, Debug)]
pub struct Plant {
    model: RobotModel,
    substeps: usize,
    delta_kinematics: Matrix3x4<f64>,
    delta_mass: Matrix4<f64>,
    delta_viscous: Matrix4<f64>,
    delta_friction: Vector4<f64>,
    kinematics: Matrix3x4<f64>,
    wheels: WheelDynamics,
    disturbance: DisturbanceProfile,
}

/// Independent stream `k` of a seed: `k` jumps (2¹²⁸ draws each) from the seeded generator.
fn stream(seed: u64, k: usize) -> Xoshiro256PlusPlus {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    for _ in 0..k {
        rng.jump();
    }
    rng
}

impl Plant {
    /// Draws the uncertainty from `seed` (the same seed and settings give the same plant).
    ///
    /// # Errors
    /// The first invalid field of `settings` ([`PlantSettings::validate`]).
    pub fn new(model: RobotModel, settings: &PlantSettings, seed: u64) -> Result<Self, ModelError> {
        settings.validate()?;
        let u = &settings.uncertainty;
        let (dj, dm, dh, df, disturbance) = if u.mode == UncertaintyMode::None {
            (
                Matrix3x4::zeros(),
                Matrix4::zeros(),
                Matrix4::zeros(),
                Vector4::zeros(),
                DisturbanceProfile::zero(),
            )
        } else {
            (
                draw_kinematic(&mut stream(seed, 0), u, model.jacobian_pinv()),
                draw_mass(&mut stream(seed, 1), u, model.mass_matrix()),
                draw_symmetric(
                    &mut stream(seed, 2),
                    u.mode,
                    u.viscous_bound,
                    model.viscous_matrix(),
                ),
                draw_friction(&mut stream(seed, 3), u, model.friction_force()),
                DisturbanceProfile::draw(&mut stream(seed, 4), u),
            )
        };
        let r = model.params().wheel_radius;
        let friction = (Vector4::repeat(model.friction_force()) + df).map(|f| f.max(0.0) * r);
        let wheels = WheelDynamics::new(
            model.mass_matrix() + dm,
            (model.viscous_matrix() + dh) * (r * r),
            friction,
            "mass_matrix + delta_mass",
        )?;
        Ok(Self {
            kinematics: model.jacobian_pinv() + dj,
            model,
            substeps: settings.substeps,
            delta_kinematics: dj,
            delta_mass: dm,
            delta_viscous: dh,
            delta_friction: df,
            wheels,
            disturbance,
        })
    }

    /// The nominal model the plant was drawn around.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }
    /// RK4 sub-steps per `t_s`.
    pub fn substeps(&self) -> usize {
        self.substeps
    }
    /// `ΔJ` (3×4) of (16).
    pub fn delta_kinematics(&self) -> &Matrix3x4<f64> {
        &self.delta_kinematics
    }
    /// `ΔM` (4×4, symmetric) of (17).
    pub fn delta_mass(&self) -> &Matrix4<f64> {
        &self.delta_mass
    }
    /// `ΔH` (4×4, symmetric) of (17).
    pub fn delta_viscous(&self) -> &Matrix4<f64> {
        &self.delta_viscous
    }
    /// `ΔF` (4, N) of (17): the change of each wheel's friction level `f`.
    pub fn delta_friction(&self) -> &Vector4<f64> {
        &self.delta_friction
    }
    /// The drawn disturbance profile.
    pub fn disturbance_profile(&self) -> &DisturbanceProfile {
        &self.disturbance
    }
    /// The disturbance torque `u_d(t)`, N·m.
    pub fn disturbance(&self, t: f64) -> Torque {
        self.disturbance.at(t)
    }

    /// Time derivative of the plant state under the drive torque `u + u_d(t)`.
    fn derivative(&self, s: &State, drive: &Torque) -> State {
        State {
            pose: rotate(s.pose[2], &(self.kinematics * s.wheel_speeds)),
            wheel_speeds: self.wheels.accelerations(&s.wheel_speeds, drive),
        }
    }

    /// One RK4 step of length `dt` from time `t`, torque saturated and held (zero-order hold);
    /// redone with the implicit friction impulse if a wheel changes sign (module doc).
    pub fn advance(&self, state: &State, torque: &Torque, t: f64, dt: f64) -> State {
        let u = self.model.saturate(torque);
        let add = |s: &State, d: &State, h: f64| State {
            pose: s.pose + d.pose * h,
            wheel_speeds: s.wheel_speeds + d.wheel_speeds * h,
        };
        // A sign change of a wheel in any stage means the friction discontinuity lies inside
        // the sub-step, where RK4 averages the two signs and loses both order and stiction.
        let flips = |s: &State| {
            (0..4).any(|i| {
                self.wheels.friction[i] > 0.0 && state.wheel_speeds[i] * s.wheel_speeds[i] < 0.0
            })
        };
        let drive_mid = u + self.disturbance.at(t + 0.5 * dt);
        let k1 = self.derivative(state, &(u + self.disturbance.at(t)));
        let s2 = add(state, &k1, 0.5 * dt);
        let k2 = self.derivative(&s2, &drive_mid);
        let s3 = add(state, &k2, 0.5 * dt);
        let k3 = self.derivative(&s3, &drive_mid);
        let s4 = add(state, &k3, dt);
        let k4 = self.derivative(&s4, &(u + self.disturbance.at(t + dt)));
        let next = State {
            pose: state.pose + (k1.pose + (k2.pose + k3.pose) * 2.0 + k4.pose) * (dt / 6.0),
            wheel_speeds: state.wheel_speeds
                + (k1.wheel_speeds + (k2.wheel_speeds + k3.wheel_speeds) * 2.0 + k4.wheel_speeds)
                    * (dt / 6.0),
        };
        if !(flips(&s2) || flips(&s3) || flips(&s4) || flips(&next)) {
            return next;
        }
        // Friction event inside the sub-step: implicit friction impulse, trapezoidal pose.
        let v = self
            .wheels
            .velocity_step(&state.wheel_speeds, &drive_mid, dt);
        let body0 = self.kinematics * state.wheel_speeds;
        let body1 = self.kinematics * v;
        let theta1 = state.pose[2] + 0.5 * dt * (body0[2] + body1[2]);
        let pose_dot = (rotate(state.pose[2], &body0) + rotate(theta1, &body1)) * 0.5;
        State {
            pose: state.pose + pose_dot * dt,
            wheel_speeds: v,
        }
    }

    /// One sampling period `t_s` from time `t`: `substeps` calls of [`Plant::advance`].
    pub fn step(&self, state: &State, torque: &Torque, t: f64) -> State {
        let h = self.model.params().sample_time / self.substeps as f64;
        let mut s = *state;
        for k in 0..self.substeps {
            s = self.advance(&s, torque, t + k as f64 * h, h);
        }
        s
    }
}
