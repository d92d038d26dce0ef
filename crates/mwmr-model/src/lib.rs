//! Kinematics and Lagrangian dynamics of a mecanum-wheeled mobile robot (MWMR) and its
//! uncertain plant, after §2.1 of Zhang & Zhang, "Distributed Model Predictive Control with
//! Particle Swarm Optimizer for Collision-Free Trajectory Tracking of MWMR Formation".
//!
//! The state of a robot is its world pose `x = (x, y, θ)` and its wheel speeds `q̇ ∈ ℝ⁴`
//! ([`State`]); the input is the four motor torques `u` ([`Torque`]).
//!
//! * Kinematics ([`kinematics`]): `ẋ = T(θ) J⁺ q̇` (8), with `T` the rotation (2), `J` the
//!   inverse-kinematics Jacobian (4) and `J⁺ = (JᵀJ)⁻¹Jᵀ` (5)/(7).
//! * Dynamics ([`dynamics`]): `M_n q̈ = u − H_n R_w² q̇ − F(q̇) R_w` (13), with the mass matrix
//!   (14) from the kinetic energy (9), viscous friction (10) and static friction
//!   `F_i = f sgn(q̇_i)`, `f = μ m_w g`, set-valued at rest ([`friction`]). Equivalent to (15).
//! * Prediction model ([`RobotModel::predict`], [`integrator`]): one step of `t_s` of the
//!   nominal model, the `f(·)` of (25)/(27), semi-implicit Euler by default.
//! * Plant ([`Plant`], [`plant`], [`uncertainty`], [`disturbance`]): (16)–(17) with drawn
//!   `ΔJ`, `ΔM`, `ΔH`, `ΔF` and a time-varying input disturbance `u_d(t)`, integrated by RK4
//!   with sub-steps under zero-order-hold torques.
//!
//! Every choice made where the paper is silent or inconsistent is listed, with measurements,
//! in `docs/paper-map.md`, section "§2.1 Model".
//!
//! ```
//! use mwmr_model::{Integrator, Plant, PlantSettings, RobotModel, RobotParams, State, Torque};
//! let model = RobotModel::new(RobotParams::default())?;
//! let plant = Plant::new(model.clone(), &PlantSettings::default(), 7)?;
//! let u = Torque::new(-1.0, 1.0, -1.0, 1.0); // turn in place
//! let predicted = model.predict(&State::default(), &u, Integrator::default());
//! let actual = plant.step(&State::default(), &u, 0.0);
//! assert!(predicted.pose.z > 0.0 && actual.pose.z > 0.0);
//! # Ok::<(), mwmr_model::ModelError>(())
//! ```
//!
//! # References
//! T. Zhang, X. Zhang, *Distributed Model Predictive Control with Particle Swarm Optimizer for
//! Collision-Free Trajectory Tracking of MWMR Formation*, §2.1 and §4.
//! J. J. Moreau, *Unilateral contact and dry friction in finite freedom dynamics* (1988), for
//! the time-stepping of static friction.

#![warn(missing_docs)]

pub use nalgebra;

pub mod disturbance;
pub mod dynamics;
pub mod error;
pub mod friction;
pub mod integrator;
pub mod kinematics;
pub mod params;
pub mod plant;
pub mod state;
pub mod trig;
pub mod uncertainty;

pub use disturbance::DisturbanceProfile;
pub use dynamics::RobotModel;
pub use error::ModelError;
pub use integrator::Integrator;
pub use kinematics::{pose_error, rotation, rotation_derivative, wrap_angle};
pub use params::{MAX_MAGNITUDE, MIN_POSITIVE, RobotParams};
pub use plant::{MAX_SUBSTEPS, Plant, PlantSettings};
pub use state::{Pose, State, Torque, WheelSpeeds};
pub use uncertainty::{MAX_DISTURBANCE_COMPONENTS, UncertaintyMode, UncertaintySettings};
