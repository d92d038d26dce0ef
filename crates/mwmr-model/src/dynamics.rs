//! Lagrangian dynamics of the robot, §2.1.2, eqs (9)–(15), and the nominal [`RobotModel`].
//!
//! * (9): kinetic energy `K = ½m(ẋ² + ẏ²) + ½J_z θ̇² + ½J_w Σq̇_i²`. With `ẋ = T J⁺ q̇` and
//!   `T` a rotation, `K = ½ q̇ᵀ M_n q̇` with `M_n = J⁺ᵀ diag(m, m, J_z) J⁺ + J_w I`
//!   ([`RobotModel::mass_matrix`]), which is the printed (14) with `J_A = J_z R_w²/(16(a+b)²)`,
//!   `J_B = m R_w²/8` (a test checks both).
//! * (10): dissipation `D = ½ q̇ᵀ H_n q̇`, `H_n = diag(λ₁..λ₄)` ([`RobotModel::viscous_matrix`]).
//! * (12)–(13): `M_n q̈ = u − H_n R_w² q̇ − F(q̇) R_w`, `F_i = f sgn(q̇_i)`, `f = μ m_w g`
//!   ([`RobotModel::wheel_accelerations`]; the treatment of `sgn` at rest is in the friction
//!   module doc: static friction is set-valued at `q̇_i = 0`, solved jointly for the four wheels).
//! * (15) is (13) expressed in the pose: differentiating `ẋ = T J⁺ q̇` gives
//!   `ẍ = Ṫ J⁺ q̇ + T J⁺ q̈`. The paper's `T Ṫ⁻¹` is `T · d(T⁻¹)/dt`; from `T T⁻¹ = I`,
//!   `−T d(T⁻¹)/dt = Ṫ T⁻¹`, so the first term of (15) is `Ṫ T⁻¹ ẋ = Ṫ J⁺ q̇`. With
//!   `q̇ = J T⁻¹ ẋ` (exact when `q̇` has no null-mode part; with equal `λ_i`, `M_n⁻¹ H_n`
//!   commutes with the projector `J J⁺` and the identity holds for every `q̇`), (15) follows.
//!   The crate integrates the state `(x, q̇)` with (8) and (13), which is equivalent and keeps
//!   the null mode of the wheels; a test checks the identity against (15) as printed.

use nalgebra::{Matrix3, Matrix3x4, Matrix4, Matrix4x3, Vector3, Vector4};

use crate::error::ModelError;
use crate::friction::WheelDynamics;
use crate::kinematics::{jacobian, jacobian_pinv, rotate};
use crate::params::RobotParams;
use crate::state::{State, Torque, WheelSpeeds};

/// The nominal model of one robot: parameters and every derived quantity, computed once.
///
/// ```
/// use mwmr_model::{Integrator, Pose, RobotModel, RobotParams, State, Torque, WheelSpeeds};
/// let model = RobotModel::new(RobotParams::default())?;
/// let s0 = State::new(Pose::zeros(), WheelSpeeds::zeros());
/// // equal torques on the four wheels push the robot along its body x-axis
/// let s1 = model.predict(&s0, &Torque::repeat(1.0), Integrator::SemiImplicitEuler);
/// assert!(s1.pose.x > 0.0);
/// approx::assert_abs_diff_eq!(s1.pose.y, 0.0, epsilon = 1e-12);
/// # Ok::<(), mwmr_model::ModelError>(())
/// ```
#[derive(Clone, Debug)]
pub struct RobotModel {
    params: RobotParams,
    jacobian: Matrix4x3<f64>,
    jacobian_pinv: Matrix3x4<f64>,
    viscous: Matrix4<f64>,
    j_a: f64,
    j_b: f64,
    wheel_mass: f64,
    friction_force: f64,
    pub(crate) wheels: WheelDynamics,
}

impl RobotModel {
    /// Validates `params` and computes `J`, `J⁺`, `J_A`, `J_B`, `M_n`, `M_n⁻¹`, `H_n`,
    /// `m_w = 2J_w/R_w²` and `f = μ m_w g`.
    ///
    /// # Errors
    /// The first invalid field of `params` ([`RobotParams::validate`]).
    pub fn new(params: RobotParams) -> Result<Self, ModelError> {
        params.validate()?;
        let j = jacobian(&params);
        let j_pinv = jacobian_pinv(&j).ok_or(ModelError::InvalidParameter {
            field: "half_length",
            value: params.half_length,
            expected: "a + b > 0 so that J^T J is invertible",
        })?;
        let r = params.wheel_radius;
        let l = params.lever();
        let j_a = params.inertia_z * r * r / (16.0 * l * l);
        let j_b = params.mass * r * r / 8.0;
        // (9) written in wheel speeds
        let body_inertia =
            Matrix3::from_diagonal(&Vector3::new(params.mass, params.mass, params.inertia_z));
        let mass =
            j_pinv.transpose() * body_inertia * j_pinv + Matrix4::identity() * params.inertia_wheel;
        let mass = (mass + mass.transpose()) * 0.5; // exact symmetry
        let viscous = Matrix4::identity() * params.viscous_friction;
        let wheel_mass = 2.0 * params.inertia_wheel / (r * r);
        let friction_force = params.static_friction_coefficient * wheel_mass * params.gravity;
        let wheels = WheelDynamics::new(
            mass,
            viscous * (r * r),
            Vector4::repeat(friction_force * r),
            "mass_matrix",
        )?;
        Ok(Self {
            params,
            jacobian: j,
            jacobian_pinv: j_pinv,
            viscous,
            j_a,
            j_b,
            wheel_mass,
            friction_force,
            wheels,
        })
    }

    /// The parameters the model was built from.
    pub fn params(&self) -> &RobotParams {
        &self.params
    }
    /// `J`, eq (4) (1/s per m/s; rad per m).
    pub fn jacobian(&self) -> &Matrix4x3<f64> {
        &self.jacobian
    }
    /// `J⁺ = (JᵀJ)⁻¹Jᵀ`, eqs (5)/(7).
    pub fn jacobian_pinv(&self) -> &Matrix3x4<f64> {
        &self.jacobian_pinv
    }
    /// `M_n`, eq (14) (kg·m²).
    pub fn mass_matrix(&self) -> &Matrix4<f64> {
        &self.wheels.mass
    }
    /// `M_n⁻¹`.
    pub fn mass_matrix_inv(&self) -> &Matrix4<f64> {
        &self.wheels.mass_inv
    }
    /// `H_n = diag(λ₁..λ₄)`, eq (10).
    pub fn viscous_matrix(&self) -> &Matrix4<f64> {
        &self.viscous
    }
    /// `J_A = J_z R_w² / (16 (a+b)²)`, under (14) (kg·m²).
    pub fn j_a(&self) -> f64 {
        self.j_a
    }
    /// `J_B = m R_w² / 8`, under (14) (kg·m²).
    pub fn j_b(&self) -> f64 {
        self.j_b
    }
    /// Wheel mass `m_w = 2 J_w / R_w²` (kg), from `J_w = m_w R_w²/2` under (9).
    pub fn wheel_mass(&self) -> f64 {
        self.wheel_mass
    }
    /// Maximum static friction `f = μ m_w g` (N); the friction torque at a wheel is `f R_w`.
    pub fn friction_force(&self) -> f64 {
        self.friction_force
    }

    /// Body velocity `ẋ_b = J⁺ q̇`, eq (6).
    pub fn body_velocity(&self, q_dot: &WheelSpeeds) -> Vector3<f64> {
        self.jacobian_pinv * q_dot
    }
    /// World velocity `ẋ = T(θ) J⁺ q̇`, eq (8).
    pub fn world_velocity(&self, theta: f64, q_dot: &WheelSpeeds) -> Vector3<f64> {
        rotate(theta, &(self.jacobian_pinv * q_dot))
    }
    /// Wheel speeds `q̇ = J ẋ_b` for a body velocity, eq (3).
    pub fn wheel_speeds_for_body_velocity(&self, body: &Vector3<f64>) -> WheelSpeeds {
        self.jacobian * body
    }
    /// The torque that takes the wheels from `q_dot` to `target` in time `tau` on the nominal
    /// model, unsaturated: `M (q̇* − q̇)/τ + H R_w² q̇ + f R_w sgn(q̇*)` (inertia, viscous and
    /// friction terms of (13)). The wheel loop of the PID and of PSO-DMPC's feedback seed.
    pub fn torque_towards(&self, q_dot: &WheelSpeeds, target: &WheelSpeeds, tau: f64) -> Torque {
        let r = self.params.wheel_radius;
        let viscous = self.viscous_matrix() * (r * r);
        let sign = target.map(|w| {
            if w > 0.0 {
                1.0
            } else if w < 0.0 {
                -1.0
            } else {
                0.0
            }
        });
        self.mass_matrix() * (target - q_dot) / tau
            + viscous * q_dot
            + sign * (self.friction_force() * r)
    }

    /// Wheel speeds `q̇ = J T(θ)ᵀ ẋ` for a world velocity (eqs (1) and (3)).
    pub fn wheel_speeds_for_world_velocity(&self, theta: f64, world: &Vector3<f64>) -> WheelSpeeds {
        self.jacobian * rotate(-theta, world)
    }

    /// Wheel accelerations of the nominal model, (13) solved for `q̈`:
    /// `q̈ = M_n⁻¹(u − H_n R_w² q̇ − F(q̇) R_w)`, with the static friction of wheels at rest
    /// (`q̇_i == 0`) taken from its set so that they stay at rest when friction can hold them.
    /// The torque is used as given (not saturated).
    pub fn wheel_accelerations(&self, q_dot: &WheelSpeeds, torque: &Torque) -> WheelSpeeds {
        self.wheels.accelerations(q_dot, torque)
    }

    /// Time derivative of the state: `(ẋ, q̈)` with `ẋ = T(θ)J⁺q̇` (8) and `q̈` from
    /// [`RobotModel::wheel_accelerations`]. The torque is used as given (not saturated).
    pub fn derivative(&self, state: &State, torque: &Torque) -> State {
        State {
            pose: self.world_velocity(state.pose[2], &state.wheel_speeds),
            wheel_speeds: self.wheel_accelerations(&state.wheel_speeds, torque),
        }
    }

    /// Clamps each torque to `[torque_min, torque_max]` (a NaN stays NaN).
    #[inline]
    pub fn saturate(&self, torque: &Torque) -> Torque {
        let (lo, hi) = (self.params.torque_min, self.params.torque_max);
        // Compare-and-select (NaN fails both tests and stays NaN, as with `f64::clamp`, whose
        // `lo <= hi` assertion `RobotParams::validate` already guarantees).
        torque.map(|u| {
            let u = if u < lo { lo } else { u };
            if u > hi { hi } else { u }
        })
    }

    /// Kinetic energy (9), J: `½m(ẋ² + ẏ²) + ½J_z θ̇² + ½J_w Σq̇_i²`, evaluated from the body
    /// velocity (`ẋ² + ẏ²` does not depend on `θ`).
    pub fn kinetic_energy(&self, state: &State) -> f64 {
        let p = &self.params;
        let b = self.body_velocity(&state.wheel_speeds);
        0.5 * p.mass * (b[0] * b[0] + b[1] * b[1])
            + 0.5 * p.inertia_z * b[2] * b[2]
            + 0.5 * p.inertia_wheel * state.wheel_speeds.norm_squared()
    }
}
