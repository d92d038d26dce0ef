//! Physical parameters of one robot (Table 1 of the paper).
//!
//! [`RobotParams::default`] is Table 1, with two readings where the paper disagrees with itself:
//!
//! * `J_z`: Table 1 gives 0.01875 kg·m²; the formula under (9), `J_z = m((2a)² + (2b)²)/12`, gives
//!   `5·(0.29² + 0.29²)/12 = 0.0701` kg·m². The table is kept (it is what the paper simulated
//!   with); set `inertia_z` to use the formula.
//! * `u_min`: §4 prints `u_min = 5 N·m`, which would make the admissible set a single point;
//!   it is read as `−5 N·m`.
//!
//! The wheel mass is not in Table 1; it follows from `J_w = m_w R_w²/2` (under (9)), so
//! `m_w = 2 J_w / R_w² = 0.5` kg and the maximum static friction is `f = μ m_w g = 0.49` N,
//! a torque of `f R_w = 0.0245` N·m at each wheel.

use serde::{Deserialize, Serialize};

use crate::error::{ModelError, check};

/// Physical parameters of one robot. `Default` is Table 1 of the paper.
///
/// In a settings file only the fields that differ from Table 1 need to be named; unknown fields
/// are rejected.
///
/// ```
/// use mwmr_model::RobotParams;
/// let p: RobotParams = RobotParams { mass: 6.0, ..RobotParams::default() };
/// assert!(p.validate().is_ok());
/// let bad = RobotParams { wheel_radius: -0.05, ..RobotParams::default() };
/// assert!(bad.validate().is_err());
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotParams {
    /// Total mass `m` of the robot, kg. Default 5 (Table 1). In [1e-9, 1e9].
    pub mass: f64,
    /// Sampling period `t_s`, s: the step of the prediction model and of the plant. Default
    /// 0.025 (Table 1). In [1e-9, 1e9].
    pub sample_time: f64,
    /// Wheel radius `R_w`, m. Default 0.05 (Table 1). In [1e-9, 1e9].
    pub wheel_radius: f64,
    /// Moment of inertia `J_z` of the robot about its vertical axis, kg·m². Default 0.01875
    /// (Table 1; the paper's own formula `m((2a)²+(2b)²)/12` gives 0.0701, see the module doc).
    /// In [1e-9, 1e9].
    pub inertia_z: f64,
    /// Moment of inertia `J_w` of one wheel about its axle, kg·m². Default 0.000625 (Table 1).
    /// In [1e-9, 1e9].
    pub inertia_wheel: f64,
    /// Half length `a` (longitudinal distance of the wheels to the centre), m. Default 0.145
    /// (Table 1). In [1e-9, 1e9].
    pub half_length: f64,
    /// Half width `b` (lateral distance of the wheels to the centre), m. Default 0.145 (Table 1).
    /// In [1e-9, 1e9].
    pub half_width: f64,
    /// Viscous friction coefficient `λ_i` of each wheel (the same for all four), N·m·s/rad per
    /// m² of `R_w²` as it enters (13) through `H_n R_w²`. Default 0.2 (Table 1). In [0, 1e9].
    pub viscous_friction: f64,
    /// Static friction coefficient `μ`, dimensionless. Default 0.1 (Table 1). In [0, 1e9].
    pub static_friction_coefficient: f64,
    /// Gravity acceleration `g`, m/s². Default 9.8 (§2.1.2). In [0, 1e9].
    pub gravity: f64,
    /// Lower motor torque limit `u_min`, N·m. Default −5 (§4 prints `u_min = 5`, a misprint).
    /// In [−1e9, 0] and < `torque_max`.
    pub torque_min: f64,
    /// Upper motor torque limit `u_max`, N·m. Default 5 (§4). In [0, 1e9] and > `torque_min`.
    pub torque_max: f64,
}

impl Default for RobotParams {
    fn default() -> Self {
        Self {
            mass: 5.0,
            sample_time: 0.025,
            wheel_radius: 0.05,
            inertia_z: 0.01875,
            inertia_wheel: 0.000625,
            half_length: 0.145,
            half_width: 0.145,
            viscous_friction: 0.2,
            static_friction_coefficient: 0.1,
            gravity: 9.8,
            torque_min: -5.0,
            torque_max: 5.0,
        }
    }
}

/// Smallest accepted value of a positive parameter (mass, sample time, lengths, inertias).
pub const MIN_POSITIVE: f64 = 1e-9;
/// Largest accepted magnitude of any parameter.
pub const MAX_MAGNITUDE: f64 = 1e9;

impl RobotParams {
    /// Checks every field against its domain (see the field docs).
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] naming the first offending field; NaN and ±∞ are always
    /// rejected, and so is any magnitude outside [`MIN_POSITIVE`] (positive fields) ..
    /// [`MAX_MAGNITUDE`].
    pub fn validate(&self) -> Result<(), ModelError> {
        // Physical bounds, not only signs: a wheel radius of 1e-320 m is positive, but the mass
        // matrix built from it is not finite (found by the scenario fuzz harness).
        let pos = |v: f64| (MIN_POSITIVE..=MAX_MAGNITUDE).contains(&v);
        let nonneg = |v: f64| (0.0..=MAX_MAGNITUDE).contains(&v);
        for (field, value, unit) in [
            ("mass", self.mass, "a finite value in [1e-9, 1e9] (kg)"),
            (
                "sample_time",
                self.sample_time,
                "a finite value in [1e-9, 1e9] (s)",
            ),
            (
                "wheel_radius",
                self.wheel_radius,
                "a finite value in [1e-9, 1e9] (m)",
            ),
            (
                "inertia_z",
                self.inertia_z,
                "a finite value in [1e-9, 1e9] (kg m^2)",
            ),
            (
                "inertia_wheel",
                self.inertia_wheel,
                "a finite value in [1e-9, 1e9] (kg m^2)",
            ),
            (
                "half_length",
                self.half_length,
                "a finite value in [1e-9, 1e9] (m)",
            ),
            (
                "half_width",
                self.half_width,
                "a finite value in [1e-9, 1e9] (m)",
            ),
        ] {
            check(field, value, pos, unit)?;
        }
        for (field, value, unit) in [
            (
                "viscous_friction",
                self.viscous_friction,
                "a finite value in [0, 1e9]",
            ),
            (
                "static_friction_coefficient",
                self.static_friction_coefficient,
                "a finite value in [0, 1e9]",
            ),
            (
                "gravity",
                self.gravity,
                "a finite value in [0, 1e9] (m/s^2)",
            ),
        ] {
            check(field, value, nonneg, unit)?;
        }
        check(
            "torque_min",
            self.torque_min,
            |v| (-MAX_MAGNITUDE..=0.0).contains(&v),
            "a finite value in [-1e9, 0] (N m; the paper's `u_min = 5` means -5)",
        )?;
        check(
            "torque_max",
            self.torque_max,
            nonneg,
            "a finite value in [0, 1e9] (N m)",
        )?;
        check(
            "torque_max",
            self.torque_max,
            |v| v > self.torque_min,
            "a value > torque_min (N m)",
        )?;
        Ok(())
    }

    /// `a + b`, m: the lever arm of the wheels in the Jacobian (4).
    pub fn lever(&self) -> f64 {
        self.half_length + self.half_width
    }
}
