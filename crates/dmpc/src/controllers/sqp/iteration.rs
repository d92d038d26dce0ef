//! One SQP run from an initial guess ([`Solver::iterate`]): linearize at the iterate, solve the
//! QP, backtracking Armijo line search on the true cost (26), step damping, termination. See the
//! module docs, "The SQP iteration".

use super::hessian::Quadratic;
use super::linearization::Rollout;
use super::penalty::WorkingSet;
use super::qp::Qp;
use crate::error::DmpcError;
use crate::problem::Problem;
use crate::settings::{DmpcSettings, SqpSettings};
use mwmr_model::RobotModel;

/// One SQP iteration of the last solve (the controller lists them in `SqpController::trace`).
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

/// How [`Solver::iterate`] ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Outcome {
    Converged,
    MaxIterations,
    Failed,
}

/// The SQP solver's state: the problem, the iterate and every buffer of one iteration (sized
/// once).
#[derive(Debug)]
pub(super) struct Solver {
    pub(super) settings: SqpSettings,
    pub(super) problem: Problem,
    /// The torque box.
    pub(super) lower: f64,
    pub(super) upper: f64,
    /// Current iterate and trial point.
    pub(super) u: Vec<f64>,
    trial: Vec<f64>,
    /// The trial point at the parabola's minimum (see `step_damping`).
    damped: Vec<f64>,
    /// Try an accepted full step shortened to the parabola's minimum (default true).
    pub(super) step_damping: bool,
    pub(super) rollout: Rollout,
    working_set: WorkingSet,
    pub(super) quadratic: Quadratic,
    qp: Qp,
    pub(super) trace: Vec<SqpIteration>,
}

impl Solver {
    /// A solver for `dmpc`'s problem with `model`.
    ///
    /// ## Errors
    /// [`DmpcError::InvalidSetting`] for a bad [`DmpcSettings`] field (from [`Problem::new`]).
    pub(super) fn new(
        model: RobotModel,
        dmpc: &DmpcSettings,
        sqp: &SqpSettings,
    ) -> Result<Self, DmpcError> {
        let problem = Problem::new(model.clone(), dmpc)?;
        let n = problem.horizon();
        let nu = problem.dim();
        let (lower, upper) = (model.params().torque_min, model.params().torque_max);
        Ok(Self {
            settings: sqp.clone(),
            problem,
            lower,
            upper,
            u: vec![0.0; nu],
            trial: vec![0.0; nu],
            damped: vec![0.0; nu],
            step_damping: true,
            rollout: Rollout::new(model, n),
            working_set: WorkingSet::default(),
            quadratic: Quadratic::new(n),
            qp: Qp::new(sqp.qp_max_iterations, nu),
            trace: Vec::with_capacity(sqp.max_iterations.min(1000)),
        })
    }

    /// Rolls the model out at `self.u` with Jacobians, and writes the QP there. Returns the
    /// working-set size.
    pub(super) fn linearize(&mut self) -> usize {
        self.rollout.linearize(&self.problem, &self.u);
        self.working_set
            .collect(&self.problem, &self.rollout, self.settings.penalty_margin);
        self.quadratic.build(
            &self.problem,
            &self.rollout,
            &self.working_set,
            &self.qp.lambda,
            &self.u,
        );
        self.qp.assemble(
            &self.quadratic,
            &self.working_set,
            &self.u,
            self.lower,
            self.upper,
        )
    }

    /// The slope `dφ/dα` at `α = 0⁺` of the QP model along its step `δ` (in `qp.x`), for step
    /// damping: `gᵀδ` plus, for each penalty term of the working set inside its radius,
    /// `−K ∇dᵀδ` (a term exactly at its radius is left out: the parabola is only a proposal,
    /// and the damped point is kept only if its true cost is lower).
    fn model_slope(&self, m: usize) -> f64 {
        let nu = self.problem.dim();
        let delta = &self.qp.x[..nu];
        let mut slope: f64 = self
            .quadratic
            .gradient
            .iter()
            .zip(delta)
            .map(|(g, d)| g * d)
            .sum();
        for i in 0..m {
            let term = &self.working_set.terms[i];
            if term.distance < term.radius {
                let row = &self.working_set.rows[i * nu..(i + 1) * nu];
                let lin: f64 = row.iter().zip(delta).map(|(g, d)| g * d).sum();
                slope -= term.gain * lin;
            }
        }
        slope
    }

    /// The decrease `m(0) − m(δ)` the QP model predicts for the step in `self.qp.x`.
    fn predicted_decrease(&self, m: usize) -> f64 {
        let nu = self.problem.dim();
        let delta = &self.qp.x[..nu];
        let mut quad = 0.0;
        for j in 0..nu {
            let mut hd = 0.0;
            for (i, d) in delta.iter().enumerate() {
                hd += self.quadratic.hessian[(i, j)] * d;
            }
            quad += 0.5 * hd * delta[j] + self.quadratic.gradient[j] * delta[j];
        }
        let mut penalty = 0.0;
        for i in 0..m {
            let term = &self.working_set.terms[i];
            let row = &self.working_set.rows[i * nu..(i + 1) * nu];
            let lin: f64 = row.iter().zip(delta).map(|(g, d)| g * d).sum();
            let before = (term.radius - term.distance).max(0.0);
            let after = (term.radius - term.distance - lin).max(0.0);
            penalty += term.gain * (before - after);
        }
        penalty - quad
    }

    /// Runs the SQP from `self.u` (inside the box).
    pub(super) fn iterate(&mut self) -> (Outcome, usize) {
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
            let solved = self.qp.solve(m, &mut qp_iterations);
            if solved {
                self.qp
                    .update_multipliers(&self.problem, &self.working_set, m);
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
            let step_norm = self.qp.x[..nu].iter().fold(0.0_f64, |a, v| a.max(v.abs()));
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
                        (self.u[i] + alpha * self.qp.x[i]).clamp(self.lower, self.upper);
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
                                (self.u[i] + beta * self.qp.x[i]).clamp(self.lower, self.upper);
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
