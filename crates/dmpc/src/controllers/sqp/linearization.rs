//! The prediction model (27) linearized: one step `x⁺ = f(x, u)` with its analytic Jacobians
//! ([`Linearization`], derived in the [module docs](super#linearization-of-the-prediction-model)),
//! and the rollout over the horizon with the chained sensitivities
//! `G_{s,t} = ∂x(k+s+1)/∂u(k+t)` that every part of the QP is built from ([`Rollout`]).

use crate::problem::Problem;
use mwmr_model::nalgebra::{Matrix3, Matrix4, SMatrix, Vector3, Vector4};
use mwmr_model::{Integrator, RobotModel, State, Torque, rotation, rotation_derivative};

/// `∂x⁺/∂x` of one prediction step, state order `(x, y, θ, q̇₁..q̇₄)`.
pub type StateJacobian = SMatrix<f64, 7, 7>;
/// `∂x⁺/∂u` of one prediction step.
pub type InputJacobian = SMatrix<f64, 7, 4>;

/// The prediction model with its analytic Jacobians (derived in the
/// [module docs](super#linearization-of-the-prediction-model)).
///
/// ```
/// use mwmr_dmpc::controllers::sqp::Linearization;
/// use mwmr_model::{Integrator, RobotModel, RobotParams, State, Torque};
/// let model = RobotModel::new(RobotParams::default())?;
/// let lin = Linearization::new(model.clone());
/// let x = State::default();
/// let u = Torque::new(1.0, 0.5, -0.2, 0.3);
/// let (next, _a, b) = lin.step(&x, &u, Integrator::SemiImplicitEuler);
/// assert_eq!(next, model.predict(&x, &u, Integrator::SemiImplicitEuler));
/// assert!(b[(0, 0)] > 0.0); // wheel 1 pushes the robot forward
/// # Ok::<(), mwmr_model::ModelError>(())
/// ```
#[derive(Clone, Debug)]
pub struct Linearization {
    model: RobotModel,
    /// `(M_FF)⁻¹` embedded in 4×4 for each set `F` of free wheels (bit `i`: wheel `i` turns).
    block_inv: [Matrix4<f64>; 16],
    /// `M_n − h K`.
    mass_minus_damping: Matrix4<f64>,
}

impl Linearization {
    /// Precomputes the inverses of the principal blocks of `M_n`.
    pub fn new(model: RobotModel) -> Self {
        let m = *model.mass_matrix();
        let mut block_inv = [Matrix4::zeros(); 16];
        for (mask, slot) in block_inv.iter_mut().enumerate() {
            let p = Matrix4::from_diagonal(&Vector4::from_fn(|i, _| {
                if mask & (1 << i) != 0 { 1.0 } else { 0.0 }
            }));
            // P M P + (I − P) is block-diagonal [M_FF, I]; M_n is SPD so the block is too.
            let reduced = p * m * p + (Matrix4::identity() - p);
            let inv = reduced.try_inverse().unwrap_or_else(Matrix4::zeros);
            *slot = p * inv * p;
        }
        let p = model.params();
        let h = p.sample_time;
        let k = model.viscous_matrix() * (p.wheel_radius * p.wheel_radius);
        Self {
            block_inv,
            mass_minus_damping: m - k * h,
            model,
        }
    }

    /// The model being linearized.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// One prediction step `x⁺ = f(x, u)` ([`RobotModel::predict`], torque saturated) with
    /// `A = ∂x⁺/∂x` and `B = ∂x⁺/∂u`, the friction sign pattern held constant.
    pub fn step(
        &self,
        state: &State,
        torque: &Torque,
        integrator: Integrator,
    ) -> (State, StateJacobian, InputJacobian) {
        let p = self.model.params();
        let h = p.sample_time;
        let next = self.model.predict(state, torque, integrator);
        let has_friction = self.model.friction_force() > 0.0;
        let mut mask = 0usize;
        for i in 0..4 {
            // A held wheel ends the step at exactly zero (its row of the block inverse is zero).
            if !(has_friction && next.wheel_speeds[i] == 0.0) {
                mask |= 1 << i;
            }
        }
        let bf = &self.block_inv[mask];
        let dv_dq = bf * self.mass_minus_damping;
        let mut dv_du = bf * h;
        for w in 0..4 {
            let u = torque[w];
            if !(u >= p.torque_min && u <= p.torque_max) {
                dv_du.column_mut(w).fill(0.0); // clipped by saturation
            }
        }
        let theta = state.pose.z;
        let t_jp = rotation(theta) * self.model.jacobian_pinv() * h; // h T J⁺ (3×4)
        let dt_jp = rotation_derivative(theta) * self.model.jacobian_pinv() * h;
        let mut a = StateJacobian::zeros();
        let mut b = InputJacobian::zeros();
        a.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&Matrix3::identity());
        a.fixed_view_mut::<4, 4>(3, 3).copy_from(&dv_dq);
        b.fixed_view_mut::<4, 4>(3, 0).copy_from(&dv_du);
        let moving = match integrator {
            Integrator::ExplicitEuler => state.wheel_speeds,
            Integrator::SemiImplicitEuler => next.wheel_speeds,
        };
        let d_theta: Vector3<f64> = dt_jp * moving;
        a.fixed_view_mut::<3, 1>(0, 2)
            .copy_from(&(Vector3::new(0.0, 0.0, 1.0) + d_theta));
        match integrator {
            Integrator::ExplicitEuler => {
                a.fixed_view_mut::<3, 4>(0, 3).copy_from(&t_jp);
            }
            Integrator::SemiImplicitEuler => {
                a.fixed_view_mut::<3, 4>(0, 3).copy_from(&(t_jp * dv_dq));
                b.fixed_view_mut::<3, 4>(0, 0).copy_from(&(t_jp * dv_du));
            }
        }
        (next, a, b)
    }
}

/// The model rolled out at a torque sequence, with every step's Jacobians and their chained
/// products (buffers sized once for the horizon).
#[derive(Clone, Debug)]
pub(crate) struct Rollout {
    lin: Linearization,
    /// `x(k), x(k+1), …, x(k+N_p)`.
    pub(crate) states: Vec<State>,
    a_mats: Vec<StateJacobian>,
    b_mats: Vec<InputJacobian>,
    /// `∂x(k+s+1)/∂u(k+t)` at `[s·N_p + t]`, `t ≤ s`.
    pub(crate) sens: Vec<InputJacobian>,
}

impl Rollout {
    /// Buffers for horizon `n`.
    pub(crate) fn new(model: RobotModel, n: usize) -> Self {
        Self {
            lin: Linearization::new(model),
            states: vec![State::default(); n + 1],
            a_mats: vec![StateJacobian::zeros(); n],
            b_mats: vec![InputJacobian::zeros(); n],
            sens: vec![InputJacobian::zeros(); n * n],
        }
    }

    /// The model being linearized.
    pub(super) fn model(&self) -> &RobotModel {
        self.lin.model()
    }

    /// Rolls the model out from `problem`'s initial state at the torques `u` (`u[4s + w]`), with
    /// the Jacobians of every step and the sensitivities `∂x(k+s+1)/∂u(k+t)`.
    pub(crate) fn linearize(&mut self, problem: &Problem, u: &[f64]) {
        let n = problem.horizon();
        let integrator = problem.integrator();
        let mut x = *problem.initial_state();
        self.states[0] = x;
        for s in 0..n {
            let torque = Torque::new(u[4 * s], u[4 * s + 1], u[4 * s + 2], u[4 * s + 3]);
            let (next, a, b) = self.lin.step(&x, &torque, integrator);
            self.a_mats[s] = a;
            self.b_mats[s] = b;
            x = next;
            self.states[s + 1] = x;
        }
        // Sensitivities ∂x(s+1)/∂u(t).
        for s in 0..n {
            for t in 0..s {
                self.sens[s * n + t] = self.a_mats[s] * self.sens[(s - 1) * n + t];
            }
            self.sens[s * n + s] = self.b_mats[s];
        }
    }
}
