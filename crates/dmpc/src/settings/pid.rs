//! Settings of the PID baseline.

use crate::error::DmpcError;
use serde::{Deserialize, Serialize};

/// Settings of the PID baseline. Only the three gains are the paper's; the rest is ours.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PidSettings {
    /// Proportional gain `K_p` (1/s: m of error → m/s of command). Paper: 15.
    pub kp: f64,
    /// Integral gain `K_i` (1/s²). Paper: 0.1.
    pub ki: f64,
    /// Derivative gain `K_d` (dimensionless). Paper: 0.3.
    pub kd: f64,
    /// Time constant `τ_d` of the first-order filter on the error derivative (s). Default 0.05
    /// (two sampling periods). 0 disables the filter.
    pub derivative_time_constant: f64,
    /// Clamp on each axis of the error integral `∫e dt` (m·s, rad·s). Default 1.0.
    pub integral_limit: f64,
    /// Conditional integration while the torque is saturated (anti-windup). Default true; off
    /// integrates always (still clamped by `integral_limit`).
    pub anti_windup: bool,
    /// Limit on the translational speed of the PID's velocity command (m/s), applied before the
    /// potential field is added. Default 2.0 (the paper's formations move at √2 m/s). Without it
    /// `K_p = 15` commands 75 m/s for a 5 m error and the robot overshoots by metres.
    pub max_speed: f64,
    /// Limit on the turn rate of the PID's velocity command (rad/s). Default π.
    pub max_turn_rate: f64,
    /// Time constant `τ_w` of the wheel-speed loop (s). Default 0.025 (one sampling period:
    /// dead-beat on the nominal model).
    pub wheel_time_constant: f64,
    /// Obstacle repulsion gain `η_o` (m³/s). Default 0.3.
    pub obstacle_gain: f64,
    /// Obstacle influence distance `ρ₀` from the obstacle's surface (m). Default 0.6
    /// (`R_obs` = 0.3 m plus 0.3 m; wider fields stall robots behind obstacles, see
    /// `docs/paper-map.md`, §4 Baselines).
    pub obstacle_influence: f64,
    /// Neighbour repulsion gain `η_n` (m³/s). Default 0.5.
    pub neighbour_gain: f64,
    /// Neighbour influence distance `ρ₀`, centre to centre (m). Default 0.7 (about 1.5 `R_coll`,
    /// below the 1 m side of the paper's formations so that a formation at rest feels nothing).
    pub neighbour_influence: f64,
    /// Feed the desired velocity `(x^d(k+2) − x^d(k+1))/t_s` of (31) forward, before the
    /// PID terms and the command limits. Default true: without it `K_p = 15` trails a formation
    /// moving at √2 m/s by `v/K_p ≈ 9 cm`. The paper's PID (`preset = "paper"`) has none.
    pub feedforward: bool,
    /// What the PID's plan (the assumed trajectory its neighbours read) holds over the horizon:
    /// `velocity` (default) holds the velocity command through the wheel loop, `torque` the
    /// first torque (which keeps accelerating past the command).
    pub plan: PidPlan,
}

/// What a PID plan holds over the horizon ([`PidSettings::plan`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PidPlan {
    /// The velocity command, through the wheel loop at every step.
    #[default]
    Velocity,
    /// The first step's torque.
    Torque,
}

impl Default for PidSettings {
    fn default() -> Self {
        Self {
            kp: 15.0,
            ki: 0.1,
            kd: 0.3,
            derivative_time_constant: 0.05,
            integral_limit: 1.0,
            anti_windup: true,
            max_speed: 2.0,
            max_turn_rate: std::f64::consts::PI,
            wheel_time_constant: 0.025,
            obstacle_gain: 0.3,
            obstacle_influence: 0.6,
            neighbour_gain: 0.5,
            neighbour_influence: 0.7,
            feedforward: true,
            plan: PidPlan::Velocity,
        }
    }
}

impl PidSettings {
    /// Checks every field.
    ///
    /// ## Errors
    /// [`DmpcError::InvalidSetting`] naming the first bad field.
    pub fn validate(&self) -> Result<(), DmpcError> {
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        let pos = |v: f64| v.is_finite() && v > 0.0;
        let checks: [(&'static str, bool, &'static str); 12] = [
            (
                "pid.max_speed",
                pos(self.max_speed),
                "a finite speed > 0 (m/s)",
            ),
            (
                "pid.max_turn_rate",
                pos(self.max_turn_rate),
                "a finite rate > 0 (rad/s)",
            ),
            ("pid.kp", nonneg(self.kp), "a finite gain ≥ 0"),
            ("pid.ki", nonneg(self.ki), "a finite gain ≥ 0"),
            ("pid.kd", nonneg(self.kd), "a finite gain ≥ 0"),
            (
                "pid.derivative_time_constant",
                nonneg(self.derivative_time_constant),
                "a finite time ≥ 0 (s)",
            ),
            (
                "pid.integral_limit",
                nonneg(self.integral_limit),
                "a finite bound ≥ 0",
            ),
            (
                "pid.wheel_time_constant",
                pos(self.wheel_time_constant),
                "a finite time > 0 (s)",
            ),
            (
                "pid.obstacle_gain",
                nonneg(self.obstacle_gain),
                "a finite gain ≥ 0",
            ),
            (
                "pid.obstacle_influence",
                pos(self.obstacle_influence),
                "a finite distance > 0 (m)",
            ),
            (
                "pid.neighbour_gain",
                nonneg(self.neighbour_gain),
                "a finite gain ≥ 0",
            ),
            (
                "pid.neighbour_influence",
                pos(self.neighbour_influence),
                "a finite distance > 0 (m)",
            ),
        ];
        for (field, ok, expected) in checks {
            if !ok {
                return Err(DmpcError::InvalidSetting { field, expected });
            }
        }
        Ok(())
    }
}
