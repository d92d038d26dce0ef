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
//!   full steps otherwise overshoot along one direction and the iterates oscillate; the
//!   parabola's minimum lands near the limit of that oscillation, so fewer SQP iterations reach
//!   the same costs (a test checks this; figures in docs/paper-map.md, §4 Baselines).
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
//! A local method stays in its start's basin (a trust region on the step changes nothing): from
//! the random guess alone the closed loop spun its robots and in Example 2 drove one into the
//! obstacle, with the three starts it does not (docs/paper-map.md, §4 Baselines, "Winding of the
//! heading"). A solve costs up to three SQP runs; [`SolveStats::evaluations`] counts the
//! iterations of all of them and [`SqpController::trace`] lists them in order.
//!
//! **The random start is skipped when the shifted run is unwound**: with a previous solution the
//! shifted start runs first, and if its plan follows the desired headings without winding (the
//! raw heading difference stays within `π/2` of one multiple of `2π` over the horizon, so the
//! plan neither turns through nor sits near the ±π seam of the wrapped error), the random start,
//! whose purpose is the paper's guess and another winding, is not run; the zero-torque start
//! always runs (skipping it too made Example 3 worse). This keeps the closed-loop figures of
//! Examples 1–3 (equal or better) at a third to a half of the solve time (docs/benchmarks.md,
//! "SQP-DMPC agent-step and optimality gap").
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
//! ## Where the parts are
//! `linearization.rs`: the prediction step with its Jacobians and the rollout's sensitivities;
//! `penalty.rs`: the working set of penalty terms; `hessian.rs`: `H` and `g` with the curvature
//! terms; `qp.rs`: the QP data, clarabel and the multipliers; `iteration.rs`: one SQP run (line
//! search, step damping, termination); this file: the controller and its multi-start.
//!
//! References: R. Fletcher, *Practical Methods of Optimization*, 2nd ed., Wiley 1987, §14.4
//! (Sℓ₁QP); J. Nocedal, S. Wright, *Numerical Optimization*, 2nd ed., Springer 2006, §10.3
//! (Gauss–Newton), §18 (SQP); P. Goulart, Y. Chen, "Clarabel: an interior-point solver for conic
//! programs with quadratic objectives", 2024.

mod hessian;
mod iteration;
mod linearization;
mod penalty;
mod qp;

pub use iteration::SqpIteration;
pub(crate) use linearization::Rollout;
pub use linearization::{InputJacobian, Linearization, StateJacobian};

use crate::controller::{Controller, Observation, Plan, SolveStats, SolveStatus, shift_controls};
use crate::error::DmpcError;
use crate::messages::RobotId;
use crate::problem::Problem;
use crate::seed::sqp_solve_seed;
use crate::settings::{DmpcSettings, SqpSettings};
use iteration::{Outcome, Solver};
use mwmr_model::{RobotModel, State};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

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
    solver: Solver,
    /// The previous solution (shifted at the next solve) and the fallback.
    previous: Vec<f64>,
    has_previous: bool,
    fallback: Vec<f64>,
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
        let solver = Solver::new(model, dmpc, sqp)?;
        let nu = solver.problem.dim();
        Ok(Self {
            id,
            seed,
            solver,
            previous: vec![0.0; nu],
            has_previous: false,
            fallback: vec![0.0; nu],
            best: vec![0.0; nu],
        })
    }

    /// Whether an accepted full step is also tried shortened to the minimum of the parabola
    /// through the cost at 0 and 1 and the model's slope (see the module docs, "Line search").
    /// Default on.
    pub fn set_step_damping(&mut self, on: bool) {
        self.solver.step_damping = on;
    }

    /// The robot this controller drives.
    pub fn id(&self) -> RobotId {
        self.id
    }

    /// The problem of the last solve (desired states, neighbours, obstacles).
    pub fn problem(&self) -> &Problem {
        &self.solver.problem
    }

    /// Whether the Hessian includes the penalty terms' curvature `−Σ_j λ_j ∇²d_j` (the
    /// Hessian of the ℓ₁ Lagrangian in the distances, with the multipliers of the previous QP;
    /// see the module docs). On by default; off gives the pure Gauss–Newton Hessian.
    pub fn set_penalty_curvature(&mut self, on: bool) {
        self.solver.quadratic.penalty_curvature = on;
    }

    /// Whether the Hessian includes the rollout's second derivatives (the positions' curvature
    /// in the torques through the heading, weighted by the tracking residuals and the penalty
    /// multipliers; see the module docs). Off by default; with [`Self::set_penalty_curvature`]
    /// off as well the Hessian is pure Gauss–Newton.
    pub fn set_second_order(&mut self, on: bool) {
        self.solver.quadratic.second_order = on;
    }

    /// The iterations of the last solve, in order (for diagnostics, tests and benchmarks).
    pub fn trace(&self) -> &[SqpIteration] {
        &self.solver.trace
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
        let sqp = &mut self.solver;
        if problem.dim() != sqp.problem.dim() || u0.len() != sqp.problem.dim() {
            return (u0.to_vec(), SolveStatus::Fallback, 0);
        }
        sqp.problem.clone_from(problem);
        sqp.trace.clear();
        for (u, v) in sqp.u.iter_mut().zip(u0) {
            *u = v.clamp(sqp.lower, sqp.upper);
        }
        let (outcome, iterations) = sqp.iterate();
        let status = match outcome {
            Outcome::Converged => SolveStatus::Converged,
            Outcome::MaxIterations => SolveStatus::MaxIterations,
            Outcome::Failed => SolveStatus::Fallback,
        };
        (sqp.u.clone(), status, iterations)
    }

    /// Whether the plan of the solver's iterate follows the desired headings without winding:
    /// along the horizon, the raw heading difference `θ(k+s+1) − θ^d(k+s+1)` stays within `π/2`
    /// of one and the same multiple of `2π` (so the wrapped error (26) is the raw one shifted by
    /// a constant, and the plan neither turns through the ±π seam nor sits near it).
    fn unwound(&mut self) -> bool {
        let sqp = &mut self.solver;
        let n = sqp.problem.horizon();
        sqp.problem.rollout(&sqp.u, &mut sqp.rollout.states);
        let mut turns = None;
        for s in 0..n {
            let raw = sqp.rollout.states[s + 1].pose.z - sqp.problem.desired()[s].z;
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
}

impl Controller for SqpController {
    fn name(&self) -> &'static str {
        "sqp"
    }

    fn avoids_late_plans_as_sent(&self) -> bool {
        self.solver.settings.late_plan_as_sent
    }

    fn solve(&mut self, obs: &Observation<'_>, plan: &mut Plan) -> SolveStats {
        self.solver.problem.update(obs);
        // The fallback: the previous solution shifted by one step, its last input repeated (24).
        if self.has_previous {
            shift_controls(&self.previous, &mut self.fallback);
        } else {
            self.fallback.fill(0.0);
        }
        self.solver.trace.clear();
        let warm = self.solver.settings.warm_start && self.has_previous;
        let mut starts = [Some(Start::Random); 3];
        if warm {
            starts[0] = Some(Start::Shifted);
        }
        starts[1] = (self.solver.settings.multi_start && self.has_previous && !warm)
            .then_some(Start::Shifted);
        starts[2] = self.solver.settings.multi_start.then_some(Start::Zero);
        if self.solver.settings.multi_start && self.has_previous && !warm {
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
                Start::Shifted => self.solver.u.copy_from_slice(&self.fallback),
                Start::Zero => self
                    .solver
                    .u
                    .fill(0.0_f64.clamp(self.solver.lower, self.solver.upper)),
                Start::Random => {
                    let mut rng = Xoshiro256PlusPlus::seed_from_u64(sqp_solve_seed(
                        self.seed, self.id, obs.step,
                    ));
                    let span = self.solver.upper - self.solver.lower;
                    for u in &mut self.solver.u {
                        let unit = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
                        *u = self.solver.lower + span * unit;
                    }
                }
            }
            let (outcome, its) = self.solver.iterate();
            iterations += its;
            if outcome == Outcome::Failed {
                continue;
            }
            let cost = self.solver.problem.cost(&self.solver.u);
            if best.is_none_or(|(c, _)| cost < c) {
                best = Some((cost, outcome));
                self.best.copy_from_slice(&self.solver.u);
            }
            if start == Start::Shifted && self.unwound() {
                skip_random = true;
            }
        }
        let status = match best {
            Some((_, outcome)) => {
                self.solver.u.copy_from_slice(&self.best);
                if outcome == Outcome::Converged {
                    SolveStatus::Converged
                } else {
                    SolveStatus::MaxIterations
                }
            }
            None => {
                self.solver.u.copy_from_slice(&self.fallback);
                SolveStatus::Fallback
            }
        };
        self.previous.copy_from_slice(&self.solver.u);
        self.has_previous = true;

        let n = self.solver.problem.horizon();
        plan.controls.clear();
        plan.controls
            .extend((0..n).map(|s| self.solver.problem.torque(&self.solver.u, s)));
        plan.states.resize(n + 1, State::default());
        self.solver
            .problem
            .rollout(&self.solver.u, &mut plan.states);
        SolveStats {
            status,
            evaluations: iterations,
            cost: self.solver.problem.cost(&self.solver.u),
        }
    }
}

#[cfg(test)]
mod tests {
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
            sqp.solver.u.fill(0.0);
            let unwound = sqp.unwound();
            let n = sqp.solver.problem.horizon();
            let turn = sqp.solver.rollout.states[n].pose.z - sqp.solver.rollout.states[0].pose.z;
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
}
