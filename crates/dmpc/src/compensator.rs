//! The double closed-loop disturbance compensator (paper §3.3, eqs (39)–(42)).
//!
//! ```text
//! ẋ*_b = K₁ T(θ)ᵀ (x − x*)          outer loop (39): world pose error → body velocity
//! q̇*   = q̇_plan + J ẋ*_b             (40): the full desired wheel speed
//! u_c  = K₂ (q̇ − q̇*)                inner loop (41)
//! u_a  = sat(u*(k|k) + u_c)          (42)
//! ```
//!
//! Choices where the paper is silent (see also `docs/paper-map.md`):
//! - **What `x*` is.** At the sample instant the DMPC's `x*(k|k)` *is* the measured `x(k)`, so
//!   the error would be zero exactly when the loop is evaluated. Inside the step the nominal
//!   trajectory runs from `x(k)` to the plan's `x*(k+1|k)`; we interpolate it linearly at the
//!   fraction `τ/t_s` of the period, pose and wheel speeds alike (`x*(τ)`, `q̇_plan(τ)`).
//!   The compensator therefore corrects how the uncertain plant leaves the plan *within* a
//!   period; the DMPC re-plans from the measurement at every sample.
//! - **`q̇*` is the full desired wheel speed**: the plan's interpolated wheel speeds plus the
//!   outer loop's correction `J ẋ*_b`; with `x = x*` and `q̇ = q̇_plan` the correction is zero
//!   and `u_a = u*(k|k)`.
//! - **Null mode**: the plan's wheel speeds enter `q̇*` projected onto the range of `J`, so the
//!   inner loop damps wheels spinning against one another, which no cost term sees
//!   ([`CompensatorSettings::damp_null_mode`]).
//! - **Rotation**: (39) maps a world-frame pose error to a body-frame velocity, so the error is
//!   rotated by `T(θ)ᵀ` (θ measured) before `K₁` (identical to the paper for `K₁ = κ I`).
//! - **Rate** ([`CompensatorRate`]): `Substep` (default) evaluates (39)–(42) at every plant
//!   sub-step with the robot's own measured state (a fast on-board loop); `Sample` evaluates it
//!   once per `t_s`, where the interpolated error is zero, so it instead compares the measured
//!   `x(k)` with the previous step's prediction `x*(k|k−1)` and holds `u_a` over the period.
//! - **Gains**: the defaults in [`CompensatorSettings`] and the measurements behind them are in
//!   `docs/paper-map.md`.

use crate::controller::Plan;
use crate::error::DmpcError;
use crate::settings::{CompensatorRate, CompensatorSettings};
use mwmr_model::wrap_angle;
use mwmr_model::{RobotModel, State, Torque, WheelSpeeds, rotation};
use nalgebra::{Matrix4, Vector3, Vector4};
use serde::{Deserialize, Serialize};

/// A step's setpoint for the robot's on-board drive loop: what the DMPC hands the compensator
/// once per period, so the fast loop needs nothing else from the planner.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DriveCommand {
    /// The planned torque `u*(k|k)` (N·m per wheel, unsaturated as planned).
    pub feedforward: [f64; 4],
    /// The plan's `x*(k+1|k)`, the end of the period's nominal trajectory.
    pub target: State,
}

impl DriveCommand {
    /// The command of `plan`, solved from the measured `measured` (its target when the plan has
    /// no predicted state).
    pub fn from_plan(measured: &State, plan: &Plan) -> Self {
        let u = plan.controls.first().copied().unwrap_or_else(Torque::zeros);
        Self {
            feedforward: [u[0], u[1], u[2], u[3]],
            target: plan.states.get(1).copied().unwrap_or(*measured),
        }
    }
}

/// One robot's compensator, holding the current step's plan segment.
#[derive(Clone, Debug)]
pub struct Compensator {
    model: RobotModel,
    enabled: bool,
    rate: CompensatorRate,
    k1: Vector3<f64>,
    k2: Vector4<f64>,
    /// `J J⁺` when the null mode is damped ([`CompensatorSettings::damp_null_mode`]), else `I`.
    plan_projection: Matrix4<f64>,
    feedforward: Torque,
    start: State,
    target: State,
    previous_target: Option<State>,
    held: Torque,
    holding: bool,
}

impl Compensator {
    /// A compensator for a robot with nominal model `model`.
    ///
    /// ## Errors
    /// [`DmpcError::InvalidSetting`] for a non-finite gain.
    pub fn new(model: RobotModel, settings: &CompensatorSettings) -> Result<Self, DmpcError> {
        if !settings.k1.iter().all(|v| v.is_finite()) {
            return Err(DmpcError::InvalidSetting {
                field: "compensator.k1",
                expected: "three finite numbers",
            });
        }
        if !settings.k2.iter().all(|v| v.is_finite()) {
            return Err(DmpcError::InvalidSetting {
                field: "compensator.k2",
                expected: "four finite numbers",
            });
        }
        let plan_projection = if settings.damp_null_mode {
            model.jacobian() * model.jacobian_pinv()
        } else {
            Matrix4::identity()
        };
        Ok(Self {
            model,
            enabled: settings.enabled,
            rate: settings.rate,
            k1: Vector3::from(settings.k1),
            k2: Vector4::from(settings.k2),
            plan_projection,
            feedforward: Torque::zeros(),
            start: State::default(),
            target: State::default(),
            previous_target: None,
            held: Torque::zeros(),
            holding: false,
        })
    }

    /// Whether it corrects at all.
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// Where it runs.
    pub fn rate(&self) -> CompensatorRate {
        self.rate
    }

    /// Starts step `k` from the measured `x(k)` and the plan just solved.
    pub fn begin_step(&mut self, measured: &State, plan: &Plan) {
        self.begin(measured, &DriveCommand::from_plan(measured, plan));
    }

    /// Starts step `k` from the measured `x(k)` and the planner's `command`.
    pub fn begin(&mut self, measured: &State, command: &DriveCommand) {
        self.holding = false;
        self.feedforward = Torque::from(command.feedforward);
        self.start = *measured;
        self.target = command.target;
        self.held = match (self.enabled, self.rate, self.previous_target) {
            (true, CompensatorRate::Sample, Some(prev)) => self
                .model
                .saturate(&(self.feedforward + self.correction(measured, &prev, &prev))),
            _ => self.model.saturate(&self.feedforward),
        };
        self.previous_target = Some(self.target);
    }

    /// A period without a new command (a lost or late answer from the planner): the last
    /// feed-forward torque is held, saturated and uncorrected, since its nominal trajectory has
    /// ended.
    pub fn hold(&mut self) {
        self.holding = true;
        self.held = self.model.saturate(&self.feedforward);
        self.previous_target = None;
    }

    /// The torque `u_a` to apply with the robot's measured `state` at fraction `fraction ∈
    /// [0, 1)` of the period.
    pub fn torque(&self, state: &State, fraction: f64) -> Torque {
        if self.holding || !self.enabled || self.rate == CompensatorRate::Sample {
            return self.held;
        }
        let x_star = lerp(&self.start, &self.target, fraction);
        self.model
            .saturate(&(self.feedforward + self.correction(state, &x_star, &x_star)))
    }

    /// `u_c` of (41) for measured `state`, ideal pose `pose_star.pose` and planned wheel speeds
    /// `wheels_star.wheel_speeds` (unsaturated).
    pub fn correction(&self, state: &State, pose_star: &State, wheels_star: &State) -> Torque {
        let e = Vector3::new(
            state.pose.x - pose_star.pose.x,
            state.pose.y - pose_star.pose.y,
            wrap_angle(state.pose.z - pose_star.pose.z),
        );
        let body_error = rotation(state.pose.z).transpose() * e;
        let body_velocity = self.k1.component_mul(&body_error);
        let q_star: WheelSpeeds =
            self.plan_projection * wheels_star.wheel_speeds + self.model.jacobian() * body_velocity;
        self.k2.component_mul(&(state.wheel_speeds - q_star))
    }
}

fn lerp(a: &State, b: &State, f: f64) -> State {
    State {
        pose: Vector3::new(
            a.pose.x + f * (b.pose.x - a.pose.x),
            a.pose.y + f * (b.pose.y - a.pose.y),
            a.pose.z + f * wrap_angle(b.pose.z - a.pose.z),
        ),
        wheel_speeds: a.wheel_speeds + (b.wheel_speeds - a.wheel_speeds) * f,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use mwmr_model::{Pose, RobotParams};

    fn model() -> RobotModel {
        RobotModel::new(RobotParams::default()).expect("paper parameters are valid")
    }

    #[test]
    fn on_the_plan_the_correction_is_zero() {
        let m = model();
        let c = Compensator::new(m.clone(), &CompensatorSettings::default()).expect("valid");
        let body = m.wheel_speeds_for_body_velocity(&Vector3::new(0.3, -0.2, 0.5));
        let s = State::new(Pose::new(1.0, 2.0, 0.3), body);
        assert_relative_eq!(c.correction(&s, &s, &s), Torque::zeros(), epsilon = 1e-12);
        // Following the plan's wheel speeds whole, any on-plan state is left alone.
        let follow = CompensatorSettings {
            damp_null_mode: false,
            ..CompensatorSettings::default()
        };
        let c = Compensator::new(m, &follow).expect("valid");
        let s = State::new(s.pose, WheelSpeeds::new(1.0, 2.0, 3.0, 4.0));
        assert_relative_eq!(c.correction(&s, &s, &s), Torque::zeros(), epsilon = 1e-12);
    }

    #[test]
    fn the_null_mode_is_damped_even_when_the_plan_carries_it() {
        // [1, 2, 3, 4] = [2, 3, 2, 3] (a body velocity) − [1, 1, −1, −1] (the null mode, which
        // moves nothing): the inner loop K₂ = −0.3 pushes the null part back to zero.
        let c = Compensator::new(model(), &CompensatorSettings::default()).expect("valid");
        let s = State::new(
            Pose::new(1.0, 2.0, 0.3),
            WheelSpeeds::new(1.0, 2.0, 3.0, 4.0),
        );
        let u = c.correction(&s, &s, &s);
        assert_relative_eq!(u, Torque::new(0.3, 0.3, -0.3, -0.3), epsilon = 1e-12);
    }

    #[test]
    fn lagging_robot_is_pushed_forward_in_its_body_frame() {
        // Robot heading +y (θ = π/2), behind its target by 1 cm along +y: the outer loop asks for
        // +x body velocity, which for a mecanum robot is all four wheels forward, and the inner
        // loop then asks for positive torque on every wheel.
        let settings = CompensatorSettings {
            k1: [-1.0; 3],
            k2: [-1.0; 4],
            ..CompensatorSettings::default()
        };
        let c = Compensator::new(model(), &settings).expect("valid");
        let s = State::new(
            Pose::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
            WheelSpeeds::zeros(),
        );
        let star = State::new(
            Pose::new(0.0, 0.01, std::f64::consts::FRAC_PI_2),
            WheelSpeeds::zeros(),
        );
        let u = c.correction(&s, &star, &star);
        // J·(0.01, 0, 0) = 0.01 / R_w on each wheel = 0.2 rad/s; K₂ = −1 → +0.2 N·m.
        for w in 0..4 {
            assert_relative_eq!(u[w], 0.01 / 0.05, epsilon = 1e-9);
        }
    }

    #[test]
    fn disabled_applies_the_saturated_feedforward() {
        let settings = CompensatorSettings {
            enabled: false,
            ..CompensatorSettings::default()
        };
        let mut c = Compensator::new(model(), &settings).expect("valid");
        let plan = Plan {
            controls: vec![Torque::new(9.0, -1.0, 0.5, -9.0)],
            states: vec![State::default(); 2],
        };
        let s = State::new(Pose::new(5.0, 5.0, 1.0), WheelSpeeds::repeat(3.0));
        c.begin_step(&State::default(), &plan);
        assert_relative_eq!(c.torque(&s, 0.5), Torque::new(5.0, -1.0, 0.5, -5.0));
    }

    #[test]
    fn rejects_non_finite_gains() {
        let bad = CompensatorSettings {
            k1: [f64::NAN, 0.0, 0.0],
            ..CompensatorSettings::default()
        };
        assert!(Compensator::new(model(), &bad).is_err());
    }
}
