//! SQP-DMPC baseline (paper §4): the same problem (26)–(33) as PSO-DMPC, solved by sequential
//! quadratic programming with QP subproblems through clarabel.
//!
//! Only the optimizer differs from PSO-DMPC: the problem is [`Problem`] (updated from the
//! observation with [`Problem::update`]), and the reported cost is [`Problem::cost`], the exact
//! (26)–(33).
//!
//! ## Linearization of the prediction model
//! [`Linearization::step`] returns `x⁺ = f(x, u)` ([`RobotModel::predict`]) with the analytic
//! Jacobians `A = ∂x⁺/∂x` (7×7) and `B = ∂x⁺/∂u` (7×4). With `h = t_s`, `K = H_n R_w²`,
//! `c = h f R_w` and the friction-free predictor `v* = q̇ + h M_n⁻¹(u − K q̇)`, the wheel step
//! solves `q̇⁺ = argmin ½‖v − v*‖²_M + Σ c_i|v_i|` (mwmr-model's friction module). Let `Z` be the
//! wheels that end the step held by stiction (`q̇⁺_i = 0`) and `F` the others, whose friction
//! sign `σ_F` is that of `q̇⁺_F`. **Treating the sign pattern (and so `sgn` and the stiction set)
//! as locally constant** — true on an open set around almost every point; the map is only
//! piecewise smooth where a wheel starts or stops — the step is linear:
//! `q̇⁺_F = (M_FF)⁻¹ (M q̇ + h(u − K q̇) − c∘σ)_F`, `q̇⁺_Z = 0`. With `B_F` = `(M_FF)⁻¹`
//! embedded in 4×4 (zero rows/columns on `Z`; `B_F = M_n⁻¹` when every wheel turns):
//!
//! ```text
//! ∂q̇⁺/∂q̇ = B_F (M_n − h K),        ∂q̇⁺/∂u = h B_F            (= I − h M⁻¹K, h M⁻¹ if Z = ∅)
//! explicit Euler:      p⁺ = p + h T(θ) J⁺ q̇
//!   ∂p⁺/∂p = I + h T'(θ) J⁺ q̇ e_θᵀ,   ∂p⁺/∂q̇ = h T(θ) J⁺,     ∂p⁺/∂u = 0
//! semi-implicit Euler: p⁺ = p + h T(θ) J⁺ q̇⁺
//!   ∂p⁺/∂p = I + h T'(θ) J⁺ q̇⁺ e_θᵀ,  ∂p⁺/∂q̇ = h T(θ) J⁺ ∂q̇⁺/∂q̇,  ∂p⁺/∂u = h T(θ) J⁺ ∂q̇⁺/∂u
//! ```
//!
//! A torque outside `[u_min, u_max]` is clipped by `predict`, so its column of `B` is zero. A
//! test checks `A` and `B` against central differences.
//!
//! ## The SQP iteration
//! With the chained sensitivities `G_{s,t} = ∂p(k+s+1)/∂u(k+t)` (`t ≤ s`), each iteration solves
//! for a step `δ` (4·N_p torques) and slacks `τ` (one per penalty term in the working set):
//!
//! ```text
//! min  ½ δᵀ H δ + gᵀ δ + Σ_j K_j τ_j
//! s.t. u_min − u ≤ δ ≤ u_max − u,   τ ≥ 0,   τ_j ≥ R_j − d_j − ∇d_jᵀ δ
//! ```
//!
//! * `H = 2 Σ_s G_sᵀ W_s G_s + 2R` is the **Gauss–Newton** Hessian of the tracking, terminal
//!   (29) and control residuals (`W_s = Q`, times `1 + w_T` at `s = N_p − 1`), `g` the exact
//!   gradient of that smooth part. `H ⪰ 2R ≻ 0`, so every QP is strictly convex.
//! * The **penalties** (32)–(33) are piecewise linear, `K_j max(0, R_j − d_j)`. They enter
//!   *exactly as in PSO's cost*, through an epigraph slack `τ_j` per term on the linearized
//!   distance `d_j + ∇d_jᵀ δ` (an ℓ₁-penalty QP, Fletcher's Sℓ₁QP). So SQP minimises the same
//!   objective as PSO; no hard constraint is added that PSO does not have. The working set holds
//!   the terms with `d_j ≤ R_j + ` [`SqpSettings::penalty_margin`]; a term outside it that a step
//!   would activate is caught by the line search (the merit function is the full cost) and joins
//!   the set at the next iteration.
//! * **Penalty curvature**: with the multipliers `λ_j ∈ [0, K_j]` of the previous QP's penalty rows
//!   (clarabel's duals), `H` also gets `−Σ_j λ_j κ_j (t̂_jᵀG_s)ᵀ(t̂_jᵀG_s)`, the Hessian of the
//!   ℓ₁ Lagrangian in the distances (`∇²_p d_j = κ_j t̂_j t̂_jᵀ`: `1/d` for a neighbour, `1/(d + r)`
//!   beside a circle, 0 beside a rectangle's edge), halved until `H` stays positive definite
//!   (a Cholesky test) and dropped after three halvings. It changes the path, not the optimum
//!   ([`SqpController::set_penalty_curvature`] turns it off).
//! * **Rollout curvature** (optional, [`SqpController::set_second_order`], off by default): the
//!   positions are the only nonlinear part of the rollout in the torques (heading and wheel
//!   speeds are affine with the sign pattern held), `p(k+s+1) = p(k) + Σ_{t≤s} h R(θ_t) c_t` with
//!   `c_t = (J⁺ v_t)_xy`; so the exact Hessian adds `Σ_t ∇²_u [h ν_tᵀ R(θ_t) c_t]`, `ν_t` the
//!   positions' adjoint (`2 W e` of the later steps minus `λ_j n_j` of their penalty terms). It is
//!   used if the Hessian stays positive definite, else its positive part step by step. On the
//!   recorded problems it is indefinite in the slow tails, and its positive part changes basins
//!   (docs/benchmarks.md), so it is off.
//! * **Line search**: backtracking Armijo on the true cost (26) as merit function,
//!   `J(u + αδ) ≤ J(u) − σ α Δm`, `Δm = m(0) − m(δ) ≥ 0` the decrease the QP model predicts
//!   (the model's value at `δ = 0` is `J(u)` exactly), halving `α` at most
//!   [`SqpSettings::max_backtracks`] times. **Step damping**: when the full step is accepted
//!   but overshoots — the parabola through `φ(0) = J(u)`, the model's slope `φ'(0)` and
//!   `φ(1) = J(u + δ)` has its minimum at `β < 0.9` — the cost at `u + βδ` is evaluated too and
//!   kept if lower (one more cost evaluation; [`SqpController::set_step_damping`] turns it off).
//!   Where the Gauss–Newton model misses curvature (the heading's rotation of the positions) the
//!   full steps otherwise overshoot along one direction and the iterates oscillate (each step
//!   ≈ −0.57 × the previous one on the recorded problems: a linear tail of 5–7 QPs); the
//!   parabola's minimum lands near the limit of that oscillation. On the 20 recorded problems,
//!   SQP iterations from zero torques 131 → 115 at the same costs (a test checks this), warm
//!   62.1 → 57.5 interior-point iterations per solve (docs/benchmarks.md).
//! * **Termination**: [`SolveStatus::Converged`] when the predicted decrease `Δm`, the accepted
//!   relative decrease, or the step `‖αδ‖∞` fall below [`SqpSettings::tolerance`] (relative to
//!   `max(1, J)` and `max(1, ‖u‖∞)`), or when two full steps (`α = 1`) in a row have predicted
//!   decreases contracting at `ρ = Δm_k/Δm_{k−1} < 1` with `ρ Δm_k` below that tolerance (the
//!   next QP would predict about that and stop without a step, so its QP is saved);
//!   [`SolveStatus::MaxIterations`] after `I_max` iterations or when a later QP or line search
//!   fails after progress was made.
//! * **Fallback**: if the data are not finite, or the first iteration's QP fails (clarabel status
//!   other than `Solved`/`AlmostSolved`, a panic inside it, or non-finite QP data) or its line
//!   search finds no decrease, the plan is the previous solution shifted by one step (24) — zero
//!   torques at the first solve — and the status is [`SolveStatus::Fallback`].
//!
//! ## Initial guess and randomness
//! As in the paper, each solve starts from a guess uniform in the torque box, drawn from a
//! Xoshiro256++ stream seeded by SplitMix64 from `(seed, id, step)`, so runs are deterministic;
//! [`SqpSettings::warm_start`] starts from the shifted previous solution instead.
//!
//! **Multi-start** ([`SqpSettings::multi_start`], default on): the SQP also runs from the
//! shifted previous solution (24) and from zero torques, and the solve returns the run with the
//! lowest true cost (26) (the status is that run's; a failed run is skipped; the fallback only if
//! every run fails). Why: the heading error in (26) is wrapped, so every *winding* of the plan's
//! heading (a plan that turns by ±2π over the horizon while hitting the desired headings at some
//! samples) is a separate basin, and the wheels reach any speed within a step (±5 N·m drives
//! `|ω|` above 100 rad/s), so a guess uniform in the torque box usually starts in a wound basin.
//! A local method stays in its start's basin: a trust region on the step (0.25–2 N·m, measured)
//! changes nothing. From the random guess alone the closed loop spun its robots at up to
//! 128 rad/s (heading RMS 0.39 rad) and in Example 2 drove one into the obstacle; with the three
//! starts no robot exceeds 0.4 rad/s (docs/paper-map.md, §4 Baselines). A solve costs up to
//! three SQP runs; [`SolveStats::evaluations`] counts the iterations of all of them and
//! [`SqpController::trace`] lists them in order.
//!
//! **The random start is skipped when the shifted run is unwound**: with a previous solution the
//! shifted start runs first, and if its plan follows the desired headings without winding (the
//! raw heading difference stays within `π/2` of one multiple of `2π` over the horizon, so the
//! plan neither turns through nor sits near the ±π seam of the wrapped error), the random start,
//! whose purpose is the paper's guess and another winding, is not run; the zero-torque start
//! always runs (in Example 3, skipping it too raised the heading RMS by a quarter and added a
//! safety violation). This keeps the closed-loop figures of Examples 1–3 (equal in Examples 1
//! and 2, equal or better in Example 3 over seeds 1–3) at a third to a half of the solve time
//! (docs/benchmarks.md, "SQP-DMPC agent-step and optimality gap").
//!
//! ## Memory
//! The QP's sparsity structure depends only on the working-set size `m`; one clarabel solver per
//! `m` is built the first time that size occurs and re-used afterwards through `update_P`,
//! `update_q`, `update_A` and `update_b` (presolve and zero-dropping are off so updates are
//! allowed). Sensitivities, Hessian and rows are buffers of the controller.
//!
//! ## QP solver settings
//! clarabel with gap and feasibility tolerances 10⁻⁷ (its default 10⁻⁸ costs about one more
//! interior-point iteration per QP), **no iterative refinement** and **no equilibration**, QDLDL,
//! `max_step_fraction` 0.999 (its default 0.99 costs 0.6 more interior-point iterations per QP).
//! Profiling showed iterative refinement (extra triangular solves and KKT products on every
//! solve) taking half of each interior-point iteration; with a regularised, quasi-definite KKT
//! matrix of ~100 rows the unrefined solve is accurate enough, and the status is still read (a
//! QP that does not reach `Solved`/`AlmostSolved` is handled as above). Equilibration is
//! computed once per solver and re-applied to later data (clarabel's update rule), where it no
//! longer fits; the objective is normalised instead (largest Hessian diagonal 1).
//!
//! References: R. Fletcher, *Practical Methods of Optimization*, 2nd ed., Wiley 1987, §14.4
//! (Sℓ₁QP); J. Nocedal, S. Wright, *Numerical Optimization*, 2nd ed., Springer 2006, §10.3
//! (Gauss–Newton), §18 (SQP); P. Goulart, Y. Chen, "Clarabel: an interior-point solver for conic
//! programs with quadratic objectives", 2024.

use crate::controller::{Controller, Observation, Plan, SolveStats, SolveStatus, shift_controls};
use crate::error::DmpcError;
use crate::messages::RobotId;
use crate::obstacle::Obstacle;
use crate::problem::{Problem, Weights};
use crate::seed::sqp_solve_seed;
use crate::settings::{DmpcSettings, SqpSettings};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use mwmr_model::nalgebra::{
    DMatrix, DVector, Matrix3, Matrix4, SMatrix, Vector2, Vector3, Vector4,
};
use mwmr_model::{Integrator, RobotModel, State, Torque, rotation, rotation_derivative};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// `∂x⁺/∂x` of one prediction step, state order `(x, y, θ, q̇₁..q̇₄)`.
pub type StateJacobian = SMatrix<f64, 7, 7>;
/// `∂x⁺/∂u` of one prediction step.
pub type InputJacobian = SMatrix<f64, 7, 4>;

/// The prediction model with its analytic Jacobians (see the module docs for the derivation).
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

/// clarabel's gap and feasibility tolerances for the inner QPs (its default 10⁻⁸ costs one or
/// two more interior-point iterations per QP and buys nothing: the step is then scaled by the
/// line search and the QP re-solved at the next iterate).
const QP_TOLERANCE: f64 = 1e-7;

/// clarabel's `max_step_fraction` (its default 0.99): the interior-point step goes 99.9 % of the
/// way to the cone boundary, which saves about 0.6 interior-point iterations per QP here (10.4 →
/// 9.8) at the same solutions (docs/benchmarks.md).
const QP_MAX_STEP_FRACTION: f64 = 0.999;

/// Longest horizon the curvature terms handle (stack buffers); longer horizons use the
/// Gauss–Newton Hessian.
const MAX_HORIZON: usize = 32;

/// One collision or obstacle term of the working set: `K (R − d)` when `d ≤ R`.
#[derive(Clone, Copy, Debug)]
struct Term {
    gain: f64,
    radius: f64,
    distance: f64,
    /// Prediction step `s` of the term (its position is `p(k+s+1)`).
    step: usize,
    /// Index of the term among all `N_p·(neighbours + obstacles)` (for its multiplier).
    key: usize,
    /// Tangent `t̂` and curvature `κ` of the distance: `∇²_p d = κ t̂ t̂ᵀ`.
    tangent: Vector2<f64>,
    curvature: f64,
    /// Unit normal `∇_p d` (the gradient of the distance).
    normal: Vector2<f64>,
}

/// The curvature `κ` of an obstacle's clearance at `p` across its normal `n`, so that
/// `∇²_p d = κ t̂ t̂ᵀ` with `t̂ ⟂ n`: for the distance `‖p − c(p)‖` to a convex set's closest
/// point `c(p)`, `κ = (1 − ∂(t̂ᵀc)/∂(t̂ᵀp)) / d` (a circle of radius `r`: `1/(d + r)`; a
/// rectangle: 0 beside an edge, `1/d` off a corner). Zero inside or on the surface, where the
/// penalty is not smooth anyway.
pub(crate) fn obstacle_curvature(o: &Obstacle, p: &Vector2<f64>, normal: &Vector2<f64>) -> f64 {
    let c = o.clearance(p);
    if c.is_nan() || c <= 1e-6 {
        return 0.0;
    }
    let t = Vector2::new(-normal.y, normal.x);
    let h = 1e-6 * c.max(1e-3);
    let slide = t.dot(&(o.closest_point(&(p + t * h)) - o.closest_point(&(p - t * h)))) / (2.0 * h);
    ((1.0 - slide) / c).max(0.0)
}

/// Whether the symmetric `a` is positive definite: a Cholesky factorization into `l`
/// (lower triangle used; no allocation).
fn positive_definite(a: &DMatrix<f64>, l: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        l[(j, j)] = d;
        for i in j + 1..n {
            let mut v = a[(i, j)];
            for k in 0..j {
                v -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = v / d;
        }
    }
    true
}

/// One clarabel solver for a fixed working-set size, with its data buffers.
struct QpSolver {
    solver: DefaultSolver<f64>,
}

/// The QP data for working-set size `m` (structure fixed, values rewritten each iteration).
struct QpData {
    n_u: usize,
    m: usize,
    p: CscMatrix<f64>,
    a: CscMatrix<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
}

impl QpData {
    fn new(n_u: usize, m: usize) -> Self {
        let n = n_u + m;
        // P: upper triangle of the dense torque block; slack columns empty.
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::with_capacity(n_u * (n_u + 1) / 2);
        colptr.push(0);
        for j in 0..n {
            if j < n_u {
                rowval.extend(0..=j);
            }
            colptr.push(rowval.len());
        }
        let nnz = rowval.len();
        let p = CscMatrix::new(n, n, colptr, rowval, vec![0.0; nnz]);
        // A: rows [0, n_u) δ ≤ ·; [n_u, 2n_u) −δ ≤ ·; [2n_u, 2n_u+m) −τ ≤ 0;
        // [2n_u+m, 2n_u+2m) −∇dᵀδ − τ ≤ d − R.
        let rows = 2 * n_u + 2 * m;
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::with_capacity(n_u * (2 + m) + 2 * m);
        let mut nzval = Vec::with_capacity(n_u * (2 + m) + 2 * m);
        colptr.push(0);
        for j in 0..n_u {
            rowval.push(j);
            nzval.push(1.0);
            rowval.push(n_u + j);
            nzval.push(-1.0);
            for i in 0..m {
                rowval.push(2 * n_u + m + i);
                nzval.push(0.0);
            }
            colptr.push(rowval.len());
        }
        for i in 0..m {
            rowval.push(2 * n_u + i);
            nzval.push(-1.0);
            rowval.push(2 * n_u + m + i);
            nzval.push(-1.0);
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(rows, n, colptr, rowval, nzval);
        Self {
            n_u,
            m,
            p,
            a,
            q: vec![0.0; n],
            b: vec![0.0; rows],
            cones: vec![SupportedConeT::NonnegativeConeT(rows)],
        }
    }

    fn all_finite(&self) -> bool {
        self.p.nzval.iter().all(|v| v.is_finite())
            && self.a.nzval.iter().all(|v| v.is_finite())
            && self.q.iter().all(|v| v.is_finite())
            && self.b.iter().all(|v| v.is_finite())
    }
}

/// Clarabel solvers and QP data, one per working-set size, built on first use.
struct QpCache {
    data: Vec<Option<QpData>>,
    solvers: Vec<Option<QpSolver>>,
    qp_max_iterations: u32,
    settings: DefaultSettings<f64>,
}

impl std::fmt::Debug for QpCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("QpCache")
            .field("sizes", &self.data.iter().filter(|d| d.is_some()).count())
            .field("qp_max_iterations", &self.qp_max_iterations)
            .finish()
    }
}

impl QpCache {
    /// clarabel's settings for the SQP's inner QPs (see the module docs, "QP solver settings").
    fn settings(qp_max_iterations: u32) -> DefaultSettings<f64> {
        DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(qp_max_iterations)
            .tol_gap_abs(QP_TOLERANCE)
            .tol_gap_rel(QP_TOLERANCE)
            .tol_feas(QP_TOLERANCE)
            .equilibrate_enable(false)
            .max_step_fraction(QP_MAX_STEP_FRACTION)
            .iterative_refinement_enable(false)
            .direct_solve_method("qdldl".to_string())
            .build()
            .unwrap_or_default()
    }

    fn data_mut(&mut self, n_u: usize, m: usize) -> &mut QpData {
        if self.data.len() <= m {
            self.data.resize_with(m + 1, || None);
            self.solvers.resize_with(m + 1, || None);
        }
        self.data[m].get_or_insert_with(|| QpData::new(n_u, m))
    }

    /// Solves the QP currently in `data[m]`, writing the primal solution into `x`. Returns
    /// whether clarabel reports `Solved` or `AlmostSolved`.
    fn solve(
        &mut self,
        m: usize,
        x: &mut Vec<f64>,
        z: &mut Vec<f64>,
        iterations: &mut u32,
    ) -> bool {
        *iterations = 0;
        let Some(data) = self.data.get(m).and_then(|d| d.as_ref()) else {
            return false;
        };
        if !data.all_finite() {
            return false;
        }
        // First try the persistent solver (data update), then a fresh one.
        let settings = &self.settings;
        for attempt in 0..2 {
            let slot = &mut self.solvers[m];
            if attempt == 1 || slot.is_none() {
                *slot = DefaultSolver::new(
                    &data.p,
                    &data.q,
                    &data.a,
                    &data.b,
                    &data.cones,
                    settings.clone(),
                )
                .ok()
                .map(|solver| QpSolver { solver });
            } else if let Some(s) = slot.as_mut() {
                let updated = s.solver.update_P(&data.p.nzval).is_ok()
                    && s.solver.update_q(&data.q).is_ok()
                    && s.solver.update_A(&data.a.nzval).is_ok()
                    && s.solver.update_b(&data.b).is_ok();
                if !updated {
                    *slot = None;
                    continue;
                }
            }
            let Some(s) = slot.as_mut() else {
                continue;
            };
            let ran = catch_unwind(AssertUnwindSafe(|| s.solver.solve())).is_ok();
            if ran {
                *iterations += s.solver.solution.iterations;
            }
            let ok =
                ran && matches!(
                    s.solver.solution.status,
                    SolverStatus::Solved | SolverStatus::AlmostSolved
                ) && s.solver.solution.x.iter().all(|v| v.is_finite());
            if ok {
                x.clear();
                x.extend_from_slice(&s.solver.solution.x);
                z.clear();
                z.extend_from_slice(&s.solver.solution.z);
                return true;
            }
            if !ran {
                *slot = None; // its state is unknown after a panic
            }
        }
        false
    }
}

/// One SQP iteration of the last solve ([`SqpController::trace`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SqpIteration {
    /// The true cost (26) at the start of the iteration.
    pub cost: f64,
    /// Penalty terms in the QP's working set.
    pub working_set: usize,
    /// Interior-point iterations clarabel spent on this iteration's QP (both attempts).
    pub qp_iterations: u32,
    /// The decrease `m(0) − m(δ)` the QP model predicts (NaN if the QP failed).
    pub predicted_decrease: f64,
    /// `‖δ‖∞` of the QP step (NaN if the QP failed).
    pub step_norm: f64,
    /// The accepted step length (0 if none was accepted).
    pub alpha: f64,
}

/// Where one SQP run of a solve starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Start {
    /// Uniform in the torque box (the paper's initial guess).
    Random,
    /// The previous solution shifted by one step (24).
    Shifted,
    /// Zero torques.
    Zero,
}

/// How [`SqpController::iterate`] ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Outcome {
    Converged,
    MaxIterations,
    Failed,
}

/// The SQP-DMPC controller of one robot (see the module docs).
///
/// ```
/// use mwmr_dmpc::{Controller, Observation, Plan, Reference, DmpcSettings, SolveStatus};
/// use mwmr_dmpc::{SqpController, SqpSettings};
/// use mwmr_model::{RobotModel, RobotParams, State};
/// let model = RobotModel::new(RobotParams::default())?;
/// let mut sqp = SqpController::new(1, model, &DmpcSettings::default(), &SqpSettings::default(), 7)?;
/// let reference = Reference::Line { start: [0.0, 0.0], velocity: [1.0, 0.0], heading: 0.0 };
/// let state = State::default();
/// let obs = Observation { id: 1, step: 0, time: 0.0, state: &state, offset: [0.0, 0.0],
///     reference: Some(&reference), inbox: &[], obstacles: &[] };
/// let mut plan = Plan::default();
/// let stats = sqp.solve(&obs, &mut plan);
/// assert_ne!(stats.status, SolveStatus::Fallback);
/// assert!(plan.states[7].pose.x > 0.0); // it follows the reference forward
/// # Ok::<(), mwmr_dmpc::DmpcError>(())
/// ```
#[derive(Debug)]
pub struct SqpController {
    id: RobotId,
    seed: u64,
    settings: SqpSettings,
    problem: Problem,
    lin: Linearization,
    lower: f64,
    upper: f64,
    /// Current iterate, trial point, previous solution (shifted at the next solve), fallback.
    u: Vec<f64>,
    trial: Vec<f64>,
    /// The trial point at the parabola's minimum (see [`Self::set_step_damping`]).
    damped: Vec<f64>,
    step_damping: bool,
    previous: Vec<f64>,
    has_previous: bool,
    fallback: Vec<f64>,
    states: Vec<State>,
    a_mats: Vec<StateJacobian>,
    b_mats: Vec<InputJacobian>,
    /// `∂x(k+s+1)/∂u(k+t)` at `[s·N_p + t]`, `t ≤ s`.
    sens: Vec<InputJacobian>,
    /// Weighted pose Jacobian `W^{1/2} G` (3N_p × 4N_p), residuals `W^{1/2} e`, Hessian, gradient.
    jac: DMatrix<f64>,
    residual: DVector<f64>,
    hessian: DMatrix<f64>,
    gradient: DVector<f64>,
    terms: Vec<Term>,
    /// Row `i` of the working set: `∇d_iᵀ ∂p/∂u` at `[i·4N_p ..]`.
    term_rows: Vec<f64>,
    qp: QpCache,
    qp_x: Vec<f64>,
    qp_z: Vec<f64>,
    /// The objective scale of the last QP (its duals are `scale · λ`).
    qp_scale: f64,
    /// Multipliers `λ ∈ [0, K]` of the penalty terms from the last QP, by `Term::key`.
    lambda: Vec<f64>,
    /// Use the penalty terms' curvature `−Σ λ_j ∇²d_j` in the Hessian (default true).
    penalty_curvature: bool,
    /// Use the rollout's second derivatives in the Hessian (default true).
    second_order: bool,
    /// `Σ λ_j κ_j (t̂ᵀG)ᵀ(t̂ᵀG)` and a scratch matrix for the positive-definiteness test.
    curvature: DMatrix<f64>,
    /// Minus the rollout's second-order term of the Hessian ([`Self::rollout_second_order`]).
    second: DMatrix<f64>,
    scratch: DMatrix<f64>,
    chol: DMatrix<f64>,
    trace: Vec<SqpIteration>,
    /// The best solution over the starts of one solve.
    best: Vec<f64>,
}

impl SqpController {
    /// An SQP controller for robot `id`; `seed` drives the random initial guesses.
    ///
    /// ## Errors
    /// [`DmpcError::InvalidSetting`] for a bad [`SqpSettings`] field or a zero horizon.
    pub fn new(
        id: RobotId,
        model: RobotModel,
        dmpc: &DmpcSettings,
        sqp: &SqpSettings,
        seed: u64,
    ) -> Result<Self, DmpcError> {
        sqp.validate()?;
        let problem = Problem::new(model.clone(), dmpc)?;
        let n = problem.horizon();
        let nu = problem.dim();
        let (lower, upper) = (model.params().torque_min, model.params().torque_max);
        Ok(Self {
            id,
            seed,
            settings: sqp.clone(),
            problem,
            lin: Linearization::new(model),
            lower,
            upper,
            u: vec![0.0; nu],
            trial: vec![0.0; nu],
            damped: vec![0.0; nu],
            step_damping: true,
            previous: vec![0.0; nu],
            has_previous: false,
            fallback: vec![0.0; nu],
            states: vec![State::default(); n + 1],
            a_mats: vec![StateJacobian::zeros(); n],
            b_mats: vec![InputJacobian::zeros(); n],
            sens: vec![InputJacobian::zeros(); n * n],
            jac: DMatrix::zeros(3 * n, nu),
            residual: DVector::zeros(3 * n),
            hessian: DMatrix::zeros(nu, nu),
            gradient: DVector::zeros(nu),
            terms: Vec::new(),
            term_rows: Vec::new(),
            qp: QpCache {
                qp_max_iterations: sqp.qp_max_iterations,
                settings: QpCache::settings(sqp.qp_max_iterations),
                data: Vec::new(),
                solvers: Vec::new(),
            },
            qp_x: Vec::with_capacity(nu),
            qp_z: Vec::new(),
            qp_scale: 1.0,
            lambda: Vec::new(),
            penalty_curvature: true,
            second_order: false,
            curvature: DMatrix::zeros(nu, nu),
            second: DMatrix::zeros(nu, nu),
            scratch: DMatrix::zeros(nu, nu),
            chol: DMatrix::zeros(nu, nu),
            trace: Vec::with_capacity(sqp.max_iterations.min(1000)),
            best: vec![0.0; nu],
        })
    }

    /// Whether an accepted full step is also tried shortened to the minimum of the parabola
    /// through the cost at 0 and 1 and the model's slope (see the module docs, "Line search").
    /// Default on.
    pub fn set_step_damping(&mut self, on: bool) {
        self.step_damping = on;
    }

    /// The slope `dφ/dα` at `α = 0⁺` of the QP model along its step `δ` (in `qp_x`), for step
    /// damping: `gᵀδ` plus, for each penalty term of the working set inside its radius,
    /// `−K ∇dᵀδ` (a term exactly at its radius is left out: the parabola is only a proposal,
    /// and the damped point is kept only if its true cost is lower).
    fn model_slope(&self, m: usize) -> f64 {
        let nu = self.problem.dim();
        let delta = &self.qp_x[..nu];
        let mut slope: f64 = self.gradient.iter().zip(delta).map(|(g, d)| g * d).sum();
        for i in 0..m {
            let term = &self.terms[i];
            if term.distance < term.radius {
                let row = &self.term_rows[i * nu..(i + 1) * nu];
                let lin: f64 = row.iter().zip(delta).map(|(g, d)| g * d).sum();
                slope -= term.gain * lin;
            }
        }
        slope
    }

    /// The robot this controller drives.
    pub fn id(&self) -> RobotId {
        self.id
    }

    /// The problem of the last solve (desired states, neighbours, obstacles).
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// Whether the Hessian includes the penalty terms' curvature `−Σ_j λ_j ∇²d_j` (the
    /// Hessian of the ℓ₁ Lagrangian in the distances, with the multipliers of the previous QP;
    /// see the module docs). On by default; off gives the pure Gauss–Newton Hessian.
    pub fn set_penalty_curvature(&mut self, on: bool) {
        self.penalty_curvature = on;
    }

    /// Whether the Hessian includes the rollout's second derivatives (the positions' curvature
    /// in the torques through the heading, weighted by the tracking residuals and the penalty
    /// multipliers; see the module docs). On by default; with [`Self::set_penalty_curvature`]
    /// off as well the Hessian is pure Gauss–Newton.
    pub fn set_second_order(&mut self, on: bool) {
        self.second_order = on;
    }

    /// The iterations of the last solve, in order (for diagnostics, tests and benchmarks).
    pub fn trace(&self) -> &[SqpIteration] {
        &self.trace
    }

    /// The solution of the last solve (`4·N_p` torques, `u[4s + w]`).
    pub fn solution(&self) -> &[f64] {
        &self.previous
    }

    /// Minimises `problem`'s cost from the initial guess `u0` (projected into the torque box)
    /// and returns the solution, its status and the number of SQP iterations. The solver's own
    /// problem is replaced by a copy of `problem`. Used by tests and benchmarks to run the
    /// optimizer on a recorded problem; [`Controller::solve`] is the agent's entry point.
    /// A problem or guess of another dimension than the controller's is not solved: `u0` is
    /// returned with [`SolveStatus::Fallback`].
    pub fn minimize(&mut self, problem: &Problem, u0: &[f64]) -> (Vec<f64>, SolveStatus, usize) {
        if problem.dim() != self.problem.dim() || u0.len() != self.problem.dim() {
            return (u0.to_vec(), SolveStatus::Fallback, 0);
        }
        self.problem.clone_from(problem);
        self.trace.clear();
        for (u, v) in self.u.iter_mut().zip(u0) {
            *u = v.clamp(self.lower, self.upper);
        }
        let (outcome, iterations) = self.iterate();
        let status = match outcome {
            Outcome::Converged => SolveStatus::Converged,
            Outcome::MaxIterations => SolveStatus::MaxIterations,
            Outcome::Failed => SolveStatus::Fallback,
        };
        (self.u.clone(), status, iterations)
    }

    /// Whether the plan `self.u` follows the desired headings without winding: along the
    /// horizon, the raw heading difference `θ(k+s+1) − θ^d(k+s+1)` stays within `π/2` of one
    /// and the same multiple of `2π` (so the wrapped error (26) is the raw one shifted by a
    /// constant, and the plan neither turns through the ±π seam nor sits near it).
    fn unwound(&mut self) -> bool {
        let n = self.problem.horizon();
        self.problem.rollout(&self.u, &mut self.states);
        let mut turns = None;
        for s in 0..n {
            let raw = self.states[s + 1].pose.z - self.problem.desired()[s].z;
            let k = (raw / std::f64::consts::TAU).round();
            let rest = raw - k * std::f64::consts::TAU;
            if rest.is_nan() || rest.abs() > std::f64::consts::FRAC_PI_2 {
                return false;
            }
            match turns {
                None => turns = Some(k),
                Some(t) if (t - k).abs() > 0.5 => return false,
                Some(_) => {}
            }
        }
        true
    }

    /// Rolls the model out at `self.u` with Jacobians, and fills the Gauss–Newton QP data.
    /// Returns the working-set size.
    fn linearize(&mut self) -> usize {
        let n = self.problem.horizon();
        let nu = 4 * n;
        let integrator = self.problem.integrator();
        let Weights {
            q,
            r,
            k_coll,
            r_coll,
            k_obs,
            r_obs,
            terminal: w_t,
        } = self.problem.weights();
        let margin = self.settings.penalty_margin;
        let mut x = *self.problem.initial_state();
        self.states[0] = x;
        for s in 0..n {
            let torque = Torque::new(
                self.u[4 * s],
                self.u[4 * s + 1],
                self.u[4 * s + 2],
                self.u[4 * s + 3],
            );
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
        self.jac.fill(0.0);
        self.terms.clear();
        self.term_rows.clear();
        for s in 0..n {
            let pose = self.states[s + 1].pose;
            let e = self.problem.pose_error(&pose, s);
            let scale = if s + 1 == n { 1.0 + w_t } else { 1.0 };
            for a in 0..3 {
                let w = (q[a] * scale).max(0.0).sqrt();
                self.residual[3 * s + a] = w * e[a];
                for t in 0..=s {
                    let g = &self.sens[s * n + t];
                    for c in 0..4 {
                        self.jac[(3 * s + a, 4 * t + c)] = w * g[(a, c)];
                    }
                }
            }
            // Working set of penalty terms at p(k+s+1).
            let p = pose.xy();
            let nn = self.problem.neighbour_count();
            let per_step = nn + self.problem.obstacles().len();
            let mut add = |key: usize,
                           gain: f64,
                           radius: f64,
                           distance: f64,
                           normal: Vector2<f64>,
                           curvature: f64| {
                self.terms.push(Term {
                    gain,
                    radius,
                    distance,
                    step: s,
                    key,
                    tangent: Vector2::new(-normal.y, normal.x),
                    curvature,
                    normal,
                });
                for t in 0..n {
                    for c in 0..4 {
                        let v = if t <= s {
                            let g = &self.sens[s * n + t];
                            normal.x * g[(0, c)] + normal.y * g[(1, c)]
                        } else {
                            0.0
                        };
                        self.term_rows.push(v);
                    }
                }
            };
            for j in 0..self.problem.neighbour_count() {
                let d = p - self.problem.neighbour_position(s, j);
                let dist = d.norm();
                if dist <= r_coll + margin {
                    let normal = if dist > 0.0 {
                        d / dist
                    } else {
                        Vector2::new(1.0, 0.0)
                    };
                    let curvature = if dist > 1e-6 { 1.0 / dist } else { 0.0 };
                    add(s * per_step + j, k_coll, r_coll, dist, normal, curvature);
                }
            }
            for (index, o) in self.problem.obstacles().iter().enumerate() {
                let (c, normal) = o.clearance_and_normal(&p);
                if c <= r_obs + margin {
                    let curvature = obstacle_curvature(o, &p, &normal);
                    add(
                        s * per_step + nn + index,
                        k_obs,
                        r_obs,
                        c,
                        normal,
                        curvature,
                    );
                }
            }
        }
        // H = 2 JᵀJ + 2R, g = 2 Jᵀ res + 2 R u.
        self.hessian.gemm_tr(2.0, &self.jac, &self.jac, 0.0);
        self.gradient.gemv_tr(2.0, &self.jac, &self.residual, 0.0);
        for i in 0..nu {
            self.hessian[(i, i)] += 2.0 * r[i % 4];
            self.gradient[i] += 2.0 * r[i % 4] * self.u[i];
        }
        if self.penalty_curvature || self.second_order {
            self.add_curvature();
        }
        let m = self.terms.len();
        debug_assert_eq!(self.term_rows.len(), m * nu);
        let (lower, upper) = (self.lower, self.upper);
        let data = self.qp.data_mut(nu, m);
        debug_assert_eq!((data.n_u, data.m), (nu, m));
        // Normalise the objective so that the largest curvature is about 1 (the QP's solution
        // does not change; it helps clarabel's tolerances).
        let scale = 1.0 / (0..nu).map(|i| self.hessian[(i, i)]).fold(1.0, f64::max);
        self.qp_scale = scale;
        let mut k = 0;
        for j in 0..nu {
            for i in 0..=j {
                data.p.nzval[k] = self.hessian[(i, j)] * scale;
                k += 1;
            }
        }
        for i in 0..nu {
            data.q[i] = self.gradient[i] * scale;
            data.b[i] = upper - self.u[i];
            data.b[nu + i] = self.u[i] - lower;
        }
        for (i, term) in self.terms.iter().enumerate() {
            data.q[nu + i] = term.gain * scale;
            data.b[2 * nu + i] = 0.0;
            data.b[2 * nu + m + i] = term.distance - term.radius;
        }
        for j in 0..nu {
            let base = j * (2 + m) + 2;
            for i in 0..m {
                data.a.nzval[base + i] = -self.term_rows[i * nu + j];
            }
        }
        m
    }

    /// Reads the penalty terms' multipliers from the QP just solved: `λ_i = z_i / scale` for the
    /// row `τ_i ≥ R_i − d_i − ∇d_iᵀδ`, clamped to `[0, K_i]`; terms outside the working set get 0.
    fn update_multipliers(&mut self, m: usize) {
        let nu = self.problem.dim();
        let keys = nu / 4 * (self.problem.neighbour_count() + self.problem.obstacles().len());
        self.lambda.clear();
        self.lambda.resize(keys, 0.0);
        if self.qp_z.len() != 2 * nu + 2 * m {
            return;
        }
        for (i, term) in self.terms.iter().enumerate() {
            let z = self.qp_z[2 * nu + m + i] / self.qp_scale;
            if let Some(l) = self.lambda.get_mut(term.key) {
                *l = if z.is_finite() {
                    z.clamp(0.0, term.gain)
                } else {
                    0.0
                };
            }
        }
    }

    /// Fills `self.curvature` with the penalty terms' distance curvature
    /// `Σ_j λ_j κ_j (t̂_jᵀ G_s)ᵀ(t̂_jᵀ G_s)` (to be subtracted from the Hessian). Returns whether
    /// it is non-zero.
    fn penalty_curvature_term(&mut self) -> bool {
        let n = self.problem.horizon();
        self.curvature.fill(0.0);
        let mut any = false;
        let mut row = [0.0; 4 * MAX_HORIZON];
        if n > MAX_HORIZON {
            return false;
        }
        for term in &self.terms {
            let lambda = self.lambda.get(term.key).copied().unwrap_or(0.0);
            let w = lambda * term.curvature;
            if !(w > 0.0 && w.is_finite()) {
                continue;
            }
            any = true;
            let s = term.step;
            let len = 4 * (s + 1);
            for t in 0..=s {
                let g = &self.sens[s * n + t];
                for c in 0..4 {
                    row[4 * t + c] = term.tangent.x * g[(0, c)] + term.tangent.y * g[(1, c)];
                }
            }
            for j in 0..len {
                for i in 0..len {
                    self.curvature[(i, j)] += w * row[i] * row[j];
                }
            }
        }
        any
    }

    /// Fills `self.second` with minus the second derivatives of the rollout weighted by the
    /// adjoint of the positions (to be subtracted from the Hessian, like `self.curvature`):
    /// `−Σ_t ∇²_u [h ν_tᵀ R(θ_t) c_t]` with `c_t = (J⁺ v_t)_xy` (`v_t` the wheel speeds that move
    /// step `t`) and `ν_t = Σ_{s ≥ t} (2 W_s e_s − Σ_j λ_j n_j)_xy` (the penalty terms' part only
    /// `with_penalties`). `θ_t` and `v_t` are affine in `u` (sign pattern held), so with
    /// `a = ∂θ_t/∂u`, `w = h (∂c_t/∂u)ᵀ R'(θ_t)ᵀ ν_t` each step adds
    /// `−h (ν_tᵀ R c_t) a aᵀ + a wᵀ + w aᵀ` to the Hessian. Returns whether it is non-zero.
    fn rollout_second_order(&mut self, with_penalties: bool, convex: bool) -> bool {
        let n = self.problem.horizon();
        let nu = 4 * n;
        self.second.fill(0.0);
        if n > MAX_HORIZON {
            return false;
        }
        let Weights {
            q, terminal: w_t, ..
        } = self.problem.weights();
        let h = self.problem.model().params().sample_time;
        let semi = self.problem.integrator() == Integrator::SemiImplicitEuler;
        let jp = *self.lin.model().jacobian_pinv();
        let mut adjoint = [Vector2::zeros(); MAX_HORIZON];
        let mut acc = Vector2::<f64>::zeros();
        for s in (0..n).rev() {
            let scale = if s + 1 == n { 1.0 + w_t } else { 1.0 };
            for k in 0..2 {
                acc[k] += 2.0 * (q[k] * scale).max(0.0).sqrt() * self.residual[3 * s + k];
            }
            if with_penalties {
                for term in self.terms.iter().filter(|t| t.step == s) {
                    let lambda = self.lambda.get(term.key).copied().unwrap_or(0.0);
                    if lambda.is_finite() {
                        acc -= term.normal * lambda;
                    }
                }
            }
            adjoint[s] = acc;
        }
        let mut a = [0.0; 4 * MAX_HORIZON];
        let mut w = [0.0; 4 * MAX_HORIZON];
        let mut any = false;
        // θ_0 is fixed, so step 0 contributes nothing.
        for (t, &nu_t) in adjoint.iter().enumerate().take(n).skip(1) {
            if !(nu_t.x.is_finite() && nu_t.y.is_finite()) || nu_t.norm_squared() <= 0.0 {
                continue;
            }
            any = true;
            let (sn, cs) = self.states[t].pose.z.sin_cos();
            let v = if semi {
                self.states[t + 1].wheel_speeds
            } else {
                self.states[t].wheel_speeds
            };
            let cx = (0..4).map(|k| jp[(0, k)] * v[k]).sum::<f64>();
            let cy = (0..4).map(|k| jp[(1, k)] * v[k]).sum::<f64>();
            // νᵀ R c and R'ᵀ ν (R = [c −s; s c], R' = [−s −c; c −s]).
            let nrc = nu_t.x * (cs * cx - sn * cy) + nu_t.y * (sn * cx + cs * cy);
            let rx = -sn * nu_t.x + cs * nu_t.y;
            let ry = -cs * nu_t.x - sn * nu_t.y;
            // h J⁺_xyᵀ (R'ᵀ ν).
            let jr: [f64; 4] = std::array::from_fn(|k| h * (jp[(0, k)] * rx + jp[(1, k)] * ry));
            // Steps whose torques move v_t: 0..=t (semi-implicit) or 0..t (explicit).
            let (v_row, v_len) = if semi { (t, t + 1) } else { (t - 1, t) };
            for tau in 0..v_len {
                let g = &self.sens[v_row * n + tau];
                for c in 0..4 {
                    w[4 * tau + c] = (0..4).map(|k| jr[k] * g[(3 + k, c)]).sum::<f64>();
                }
            }
            let (wl, al) = (4 * v_len, 4 * t);
            for tau in 0..t {
                let g = &self.sens[(t - 1) * n + tau];
                for c in 0..4 {
                    a[4 * tau + c] = g[(2, c)];
                }
            }
            let len = wl.max(al).min(nu);
            a[al..len].fill(0.0);
            w[wl..len].fill(0.0);
            if convex {
                self.subtract_convex_part(-h * nrc, &a[..len], &w[..len]);
                continue;
            }
            for j in 0..len {
                for i in 0..len {
                    self.second[(i, j)] -= -h * nrc * a[i] * a[j] + a[i] * w[j] + w[i] * a[j];
                }
            }
        }
        any
    }

    /// Subtracts from `self.second` the positive semidefinite part of `c a aᵀ + a wᵀ + w aᵀ`
    /// (its eigen-decomposition in `span{a, w}`, negative eigenvalues dropped).
    fn subtract_convex_part(&mut self, c: f64, a: &[f64], w: &[f64]) {
        let na = a.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(na > 0.0 && na.is_finite()) {
            return;
        }
        // Orthonormal basis e1 = a/|a|, e2 ⟂ e1 in span{a, w}; w = α e1 + β e2.
        let alpha = a.iter().zip(w).map(|(x, y)| x * y).sum::<f64>() / na;
        let mut e2 = [0.0; 4 * MAX_HORIZON];
        for i in 0..a.len() {
            e2[i] = w[i] - alpha * a[i] / na;
        }
        let beta = e2[..a.len()].iter().map(|v| v * v).sum::<f64>().sqrt();
        // The form in the basis: [[c|a|² + 2|a|α, |a|β], [|a|β, 0]].
        let (m11, m12) = (c * na * na + 2.0 * na * alpha, na * beta);
        let (mean, dev) = (0.5 * m11, (0.25 * m11 * m11 + m12 * m12).sqrt());
        let lambda = mean + dev; // the larger eigenvalue; the other is mean − dev ≤ 0 when β ≠ 0
        let lambda_low = mean - dev;
        for (value, first) in [(lambda, true), (lambda_low, false)] {
            if !(value > 0.0 && value.is_finite()) {
                continue;
            }
            // Eigenvector (v1, v2) of [[m11, m12], [m12, 0]] for `value`.
            let (v1, v2) = if m12.abs() > 1e-300 {
                (value, m12)
            } else if first == (m11 >= 0.0) {
                (1.0, 0.0)
            } else {
                (0.0, 1.0)
            };
            let norm = (v1 * v1 + v2 * v2).sqrt();
            let (v1, v2) = (v1 / norm, v2 / norm);
            let len = a.len();
            let mut y = [0.0; 4 * MAX_HORIZON];
            for i in 0..len {
                let b2 = if beta > 0.0 { e2[i] / beta } else { 0.0 };
                y[i] = v1 * a[i] / na + v2 * b2;
            }
            for j in 0..len {
                for i in 0..len {
                    self.second[(i, j)] -= value * y[i] * y[j];
                }
            }
        }
    }

    /// Whether `H − C` is positive definite for `C = Σ_i factors[i]·{curvature, second}[i]`; if
    /// so it becomes the Hessian.
    fn try_hessian(&mut self, penalty: f64, second: f64) -> bool {
        self.scratch.copy_from(&self.hessian);
        // Contiguous column-major slices (nalgebra's element iterators are several times
        // slower here); a zero factor skips its matrix.
        let h = self.scratch.as_mut_slice();
        let (c, r) = (self.curvature.as_slice(), self.second.as_slice());
        if second == 0.0 {
            for (h, c) in h.iter_mut().zip(c) {
                *h -= penalty * c;
            }
        } else {
            for ((h, c), s) in h.iter_mut().zip(c).zip(r) {
                *h -= penalty * c + second * s;
            }
        }
        if positive_definite(&self.scratch, &mut self.chol) {
            std::mem::swap(&mut self.hessian, &mut self.scratch);
            return true;
        }
        false
    }

    /// Adds the curvature terms to the Gauss–Newton Hessian, keeping it positive definite (a
    /// Cholesky test), the most complete first: the rollout's second derivatives with the
    /// penalty terms' curvature, then without it ([`Self::set_second_order`]); then the penalty
    /// curvature alone, halved up to three times ([`Self::set_penalty_curvature`]); else none.
    /// So every QP stays strictly convex.
    fn add_curvature(&mut self) {
        let penalty = self.penalty_curvature && self.penalty_curvature_term();
        if !penalty {
            self.curvature.fill(0.0);
        }
        if self.second_order {
            let pen_weight = if penalty { 1.0 } else { 0.0 };
            if self.rollout_second_order(true, false) && self.try_hessian(pen_weight, 1.0) {
                return;
            }
            if self.try_hessian(0.0, 1.0) {
                return;
            }
            if self.rollout_second_order(true, true) && self.try_hessian(pen_weight, 1.0) {
                return;
            }
            if self.try_hessian(0.0, 1.0) {
                return;
            }
        }
        if !penalty {
            return;
        }
        let mut factor = 1.0;
        for _ in 0..4 {
            if self.try_hessian(factor, 0.0) {
                return;
            }
            factor *= 0.5;
        }
    }

    /// The decrease `m(0) − m(δ)` the QP model predicts for the step in `self.qp_x`.
    fn predicted_decrease(&self, m: usize) -> f64 {
        let nu = self.problem.dim();
        let delta = &self.qp_x[..nu];
        let mut quad = 0.0;
        for j in 0..nu {
            let mut hd = 0.0;
            for (i, d) in delta.iter().enumerate() {
                hd += self.hessian[(i, j)] * d;
            }
            quad += 0.5 * hd * delta[j] + self.gradient[j] * delta[j];
        }
        let mut penalty = 0.0;
        for i in 0..m {
            let term = &self.terms[i];
            let row = &self.term_rows[i * nu..(i + 1) * nu];
            let lin: f64 = row.iter().zip(delta).map(|(g, d)| g * d).sum();
            let before = (term.radius - term.distance).max(0.0);
            let after = (term.radius - term.distance - lin).max(0.0);
            penalty += term.gain * (before - after);
        }
        penalty - quad
    }

    /// Runs the SQP from `self.u` (inside the box).
    fn iterate(&mut self) -> (Outcome, usize) {
        let tol = self.settings.tolerance;
        let nu = self.problem.dim();
        let mut f = self.problem.cost(&self.u);
        if !f.is_finite() {
            return (Outcome::Failed, 0);
        }
        // The predicted decrease of the last full step (α = 1), for the termination test below.
        let mut last_full_pred: Option<f64> = None;
        // Every iteration that does not return accepts a step, so `it` counts accepted steps.
        for it in 0..self.settings.max_iterations {
            let m = self.linearize();
            let mut qp_iterations = 0;
            let solved = self
                .qp
                .solve(m, &mut self.qp_x, &mut self.qp_z, &mut qp_iterations);
            if solved {
                self.update_multipliers(m);
            }
            self.trace.push(SqpIteration {
                cost: f,
                working_set: m,
                qp_iterations,
                predicted_decrease: f64::NAN,
                step_norm: f64::NAN,
                alpha: 0.0,
            });
            if !solved {
                let outcome = if it == 0 {
                    Outcome::Failed
                } else {
                    Outcome::MaxIterations
                };
                return (outcome, it + 1);
            }
            let pred = self.predicted_decrease(m);
            let u_norm = self.u.iter().fold(1.0_f64, |a, v| a.max(v.abs()));
            let step_norm = self.qp_x[..nu].iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            if let Some(last) = self.trace.last_mut() {
                last.predicted_decrease = pred;
                last.step_norm = step_norm;
            }
            if pred <= tol * f.abs().max(1.0) || step_norm <= tol * u_norm {
                return (Outcome::Converged, it + 1);
            }
            // Backtracking Armijo on the true cost.
            let mut alpha = 1.0;
            let mut found = None;
            for _ in 0..=self.settings.max_backtracks {
                for i in 0..nu {
                    self.trial[i] =
                        (self.u[i] + alpha * self.qp_x[i]).clamp(self.lower, self.upper);
                }
                let ft = self.problem.cost(&self.trial);
                if ft.is_finite() && ft <= f - self.settings.armijo * alpha * pred {
                    found = Some(ft);
                    break;
                }
                alpha *= 0.5;
            }
            let Some(mut ft) = found else {
                let outcome = if it == 0 {
                    Outcome::Failed
                } else {
                    Outcome::Converged
                };
                return (outcome, it + 1);
            };
            // Step damping: an accepted full step that overshoots the parabola through φ(0),
            // φ'(0) (the model's slope) and φ(1) is also tried at the parabola's minimum β < 1,
            // and kept if the true cost is lower there.
            let mut damped = false;
            if self.step_damping && alpha >= 1.0 {
                let slope = self.model_slope(m);
                let c = ft - f - slope;
                if slope < 0.0 && c > 0.0 {
                    let beta = -slope / (2.0 * c);
                    if beta < 0.9 {
                        for i in 0..nu {
                            self.damped[i] =
                                (self.u[i] + beta * self.qp_x[i]).clamp(self.lower, self.upper);
                        }
                        let fd = self.problem.cost(&self.damped);
                        if fd.is_finite() && fd < ft {
                            std::mem::swap(&mut self.trial, &mut self.damped);
                            ft = fd;
                            alpha = beta;
                            damped = true;
                        }
                    }
                }
            }
            if let Some(last) = self.trace.last_mut() {
                last.alpha = alpha;
            }
            std::mem::swap(&mut self.u, &mut self.trial);
            let decrease = (f - ft) / f.abs().max(1.0);
            f = ft;
            if decrease <= tol || alpha * step_norm <= tol * u_norm {
                return (Outcome::Converged, it + 1);
            }
            // Two full steps in a row whose predicted decreases contract at the rate
            // `ρ = Δm_k / Δm_{k−1} < 1`: the next QP would predict about `ρ Δm_k`; if that is
            // below the tolerance, the next iteration would stop without a step, so stop now
            // and save its QP.
            if alpha < 1.0 || damped {
                last_full_pred = None;
            } else {
                if let Some(previous) = last_full_pred {
                    let rate = pred / previous;
                    if rate < 1.0 && rate * pred <= tol * f.abs().max(1.0) {
                        return (Outcome::Converged, it + 1);
                    }
                }
                last_full_pred = Some(pred);
            }
        }
        (Outcome::MaxIterations, self.settings.max_iterations)
    }
}

impl Controller for SqpController {
    fn name(&self) -> &'static str {
        "sqp"
    }

    fn solve(&mut self, obs: &Observation<'_>, plan: &mut Plan) -> SolveStats {
        self.problem.update(obs);
        // The fallback: the previous solution shifted by one step, its last input repeated (24).
        if self.has_previous {
            shift_controls(&self.previous, &mut self.fallback);
        } else {
            self.fallback.fill(0.0);
        }
        self.trace.clear();
        let warm = self.settings.warm_start && self.has_previous;
        let mut starts = [Some(Start::Random); 3];
        if warm {
            starts[0] = Some(Start::Shifted);
        }
        starts[1] =
            (self.settings.multi_start && self.has_previous && !warm).then_some(Start::Shifted);
        starts[2] = self.settings.multi_start.then_some(Start::Zero);
        if self.settings.multi_start && self.has_previous && !warm {
            // The shifted previous solution first: if its plan is unwound, the random start is
            // skipped (see the module docs, "Multi-start").
            starts.swap(0, 1);
        }
        let mut best: Option<(f64, Outcome)> = None;
        let mut iterations = 0;
        let mut skip_random = false;
        for start in starts.into_iter().flatten() {
            if skip_random && start == Start::Random {
                continue;
            }
            match start {
                Start::Shifted => self.u.copy_from_slice(&self.fallback),
                Start::Zero => self.u.fill(0.0_f64.clamp(self.lower, self.upper)),
                Start::Random => {
                    let mut rng = Xoshiro256PlusPlus::seed_from_u64(sqp_solve_seed(
                        self.seed, self.id, obs.step,
                    ));
                    let span = self.upper - self.lower;
                    for u in &mut self.u {
                        let unit = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
                        *u = self.lower + span * unit;
                    }
                }
            }
            let (outcome, its) = self.iterate();
            iterations += its;
            if outcome == Outcome::Failed {
                continue;
            }
            let cost = self.problem.cost(&self.u);
            if best.is_none_or(|(c, _)| cost < c) {
                best = Some((cost, outcome));
                self.best.copy_from_slice(&self.u);
            }
            if start == Start::Shifted && self.unwound() {
                skip_random = true;
            }
        }
        let status = match best {
            Some((_, outcome)) => {
                self.u.copy_from_slice(&self.best);
                if outcome == Outcome::Converged {
                    SolveStatus::Converged
                } else {
                    SolveStatus::MaxIterations
                }
            }
            None => {
                self.u.copy_from_slice(&self.fallback);
                SolveStatus::Fallback
            }
        };
        self.previous.copy_from_slice(&self.u);
        self.has_previous = true;

        let n = self.problem.horizon();
        plan.controls.clear();
        plan.controls
            .extend((0..n).map(|s| self.problem.torque(&self.u, s)));
        plan.states.resize(n + 1, State::default());
        self.problem.rollout(&self.u, &mut plan.states);
        SolveStats {
            status,
            evaluations: iterations,
            cost: self.problem.cost(&self.u),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::positive_definite;
    use super::{DMatrix, Obstacle, Vector2, obstacle_curvature};

    /// Robot 1 alone at step 0, knowing the reference (no neighbours, no obstacles).
    fn lone_leader<'a>(
        state: &'a mwmr_model::State,
        reference: &'a crate::Reference,
    ) -> crate::Observation<'a> {
        crate::Observation {
            id: 1,
            step: 0,
            time: 0.0,
            state,
            offset: [0.0, 0.0],
            reference: Some(reference),
            inbox: &[],
            obstacles: &[],
        }
    }

    /// Second difference of the clearance along the tangent at `p`.
    fn fd_curvature(o: &Obstacle, p: Vector2<f64>) -> f64 {
        let (_, n) = o.clearance_and_normal(&p);
        let t = Vector2::new(-n.y, n.x);
        let h = 1e-4;
        (o.clearance(&(p + t * h)) - 2.0 * o.clearance(&p) + o.clearance(&(p - t * h))) / (h * h)
    }

    #[test]
    fn obstacle_curvature_is_the_clearance_hessian_across_the_normal() {
        let circle = Obstacle::Circle {
            center: [1.0, 2.0],
            radius: 0.5,
        };
        let p = Vector2::new(1.9, 2.4);
        let (d, n) = circle.clearance_and_normal(&p);
        let k = obstacle_curvature(&circle, &p, &n);
        // A circle of radius r: 1/(d + r).
        approx::assert_relative_eq!(k, 1.0 / (d + 0.5), max_relative = 1e-6);
        approx::assert_relative_eq!(k, fd_curvature(&circle, p), max_relative = 1e-4);

        let rect = Obstacle::Rectangle {
            center: [0.0, 0.0],
            length: 2.0,
            width: 1.0,
            angle: 0.3,
        };
        // Beside an edge (straight boundary): zero; off a corner: 1/d.
        let (r, u) = (0.3_f64.cos(), 0.3_f64.sin());
        let local = |x: f64, y: f64| Vector2::new(r * x - u * y, u * x + r * y);
        let beside = local(0.2, 0.9);
        let (_, n) = rect.clearance_and_normal(&beside);
        assert!(obstacle_curvature(&rect, &beside, &n).abs() <= 1e-6);
        let corner = local(1.3, 0.8);
        let (d, n) = rect.clearance_and_normal(&corner);
        approx::assert_relative_eq!(
            obstacle_curvature(&rect, &corner, &n),
            1.0 / d,
            max_relative = 1e-6
        );
        approx::assert_relative_eq!(
            obstacle_curvature(&rect, &corner, &n),
            fd_curvature(&rect, corner),
            max_relative = 1e-4
        );
        // Inside: no curvature (the penalty is not smooth there).
        let inside = Vector2::new(1.1, 2.0);
        let (_, n) = circle.clearance_and_normal(&inside);
        assert!(obstacle_curvature(&circle, &inside, &n).abs() <= 0.0);
    }

    /// The Gauss–Newton Hessian with the rollout's second derivatives is the cost's Hessian
    /// (fourth-order central differences of the true cost), away from penalties, stiction and
    /// saturation; Gauss–Newton alone is not.
    #[test]
    fn second_order_hessian_matches_central_differences() {
        use crate::{Controller, DmpcSettings, Plan, Reference};
        use mwmr_model::{Integrator, Pose, RobotModel, RobotParams, State, WheelSpeeds};
        for integrator in [Integrator::SemiImplicitEuler, Integrator::ExplicitEuler] {
            let model = RobotModel::new(RobotParams::default()).expect("paper parameters");
            let dmpc = DmpcSettings {
                integrator,
                ..DmpcSettings::default()
            };
            let mut sqp =
                super::SqpController::new(1, model, &dmpc, &super::SqpSettings::default(), 3)
                    .expect("valid settings");
            // A reference far off so that the tracking residuals (the second-order weights)
            // are large.
            let reference = Reference::Line {
                start: [1.5, -0.8],
                velocity: [1.0, 0.5],
                heading: 1.2,
            };
            let state = State {
                pose: Pose::new(0.1, 0.2, 0.4),
                wheel_speeds: WheelSpeeds::new(6.0, -4.0, 5.0, -7.0),
            };
            let obs = lone_leader(&state, &reference);
            sqp.solve(&obs, &mut Plan::default()); // sets the problem
            let nu = sqp.problem.dim();
            for (i, u) in sqp.u.iter_mut().enumerate() {
                *u = 1.5 * ((i as f64) * 0.7).sin();
            }
            let u0 = sqp.u.clone();
            sqp.set_penalty_curvature(false);
            sqp.set_second_order(false);
            let _ = sqp.linearize();
            let hessian_gn = sqp.hessian.clone();
            assert!(sqp.rollout_second_order(false, false));
            let exact = &hessian_gn - &sqp.second;
            let f = |u: &[f64]| sqp.problem.cost(u);
            let h = 1e-3;
            let mut fd = DMatrix::zeros(nu, nu);
            let mut v = u0.clone();
            for i in 0..nu {
                for j in 0..=i {
                    let mut at = |di: f64, dj: f64| {
                        v.copy_from_slice(&u0);
                        v[i] += di;
                        v[j] += dj;
                        f(&v)
                    };
                    let d = (at(h, h) - at(h, -h) - at(-h, h) + at(-h, -h)) / (4.0 * h * h);
                    fd[(i, j)] = d;
                    fd[(j, i)] = d;
                }
            }
            let scale = fd.amax();
            let err_exact = (&exact - &fd).amax() / scale;
            let err_gn = (&hessian_gn - &fd).amax() / scale;
            assert!(err_exact < 1e-5, "{integrator:?}: exact {err_exact:e}");
            assert!(err_gn > 1e2 * err_exact, "{integrator:?}: GN {err_gn:e}");
        }
    }

    /// The winding test behind skipping the random start: a plan that holds the desired
    /// heading up to a whole turn is unwound; one that turns by more than π/2 away from it
    /// over the horizon is not.
    #[test]
    fn unwound_plans_hold_the_desired_heading_up_to_whole_turns() {
        use crate::{Controller, DmpcSettings, Plan, Reference};
        use mwmr_model::{Pose, RobotModel, RobotParams, State, WheelSpeeds};
        let model = RobotModel::new(RobotParams::default()).expect("paper parameters");
        let mut sqp = super::SqpController::new(
            1,
            model,
            &DmpcSettings::default(),
            &super::SqpSettings::default(),
            3,
        )
        .expect("valid settings");
        let heading = 0.3;
        let reference = Reference::Line {
            start: [0.0, 0.0],
            velocity: [0.0, 0.0],
            heading,
        };
        let mut check = |state: State| {
            let obs = lone_leader(&state, &reference);
            sqp.solve(&obs, &mut Plan::default()); // sets the problem
            sqp.u.fill(0.0);
            let unwound = sqp.unwound();
            let n = sqp.problem.horizon();
            let turn = sqp.states[n].pose.z - sqp.states[0].pose.z;
            (unwound, turn)
        };
        // At rest, one whole turn ahead of the reference: unwound.
        let (unwound, turn) = check(State {
            pose: Pose::new(0.0, 0.0, heading + std::f64::consts::TAU),
            wheel_speeds: WheelSpeeds::zeros(),
        });
        assert!(unwound && turn.abs() < 0.1, "turn {turn}");
        // Spinning: the coasting plan turns by more than π/2 over the horizon.
        let (unwound, turn) = check(State {
            pose: Pose::new(0.0, 0.0, heading),
            wheel_speeds: WheelSpeeds::new(-300.0, 300.0, -300.0, 300.0),
        });
        assert!(turn.abs() > std::f64::consts::FRAC_PI_2, "turn {turn}");
        assert!(!unwound);
    }

    #[test]
    fn positive_definite_test_matches_eigenvalues() {
        let mut l = DMatrix::zeros(2, 2);
        // Eigenvalues 3 and 1.
        assert!(positive_definite(
            &DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 2.0]),
            &mut l
        ));
        approx::assert_relative_eq!(l[(0, 0)], 2.0_f64.sqrt(), max_relative = 1e-12);
        // Eigenvalues 3 and −1.
        assert!(!positive_definite(
            &DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]),
            &mut l
        ));
        assert!(!positive_definite(
            &DMatrix::from_row_slice(2, 2, &[f64::NAN, 0.0, 0.0, 1.0]),
            &mut l
        ));
    }
}
