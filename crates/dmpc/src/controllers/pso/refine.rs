//! A Gauss–Newton polish of the swarm's best plan ([`DmpcSettings::pso_refine_steps`]).
//!
//! The swarm finds the basin; ten particles cannot find its floor. Away from the collision and
//! obstacle penalties the cost (26) is a smooth sum of squares, and each step linearizes the
//! rollout at the plan (SQP-DMPC's analytic sensitivities `G_{s,t} = ∂p(k+s+1)/∂u(k+t)`) and
//! solves `H δ = −g`, with half the smooth part's Gauss–Newton Hessian and gradient:
//!
//! ```text
//! g = Σ_s Σ_{t≤s} G_{s,t}ᵀ W_s e_s + R u + w_Δ (u(k|k) − u(k−1|k−1))
//! H = Σ_s G_sᵀ W_s G_s + R + w_Δ E₀          (W_s = Q, times 1 + w_T at s = N_p − 1)
//! ```
//!
//! then tries `u + α δ` clipped into the torque box for `α = 1, ½, …, 1/16` and keeps the first
//! that lowers the swarm's cost without raising its penalties. On a cold solve (no previous plan),
//! far from the plan that the rollout's linearization describes, a step none of whose lengths
//! pays is retried as `(H + λ h̄ I) δ = −g` (Levenberg–Marquardt, `h̄` the mean of `H`'s
//! diagonal) for `λ = 10⁻³ … 10²`, and up to [`DmpcSettings::pso_cold_refine_steps`] steps run.
//! The penalties stay out of the model: their cliffs `K (R − d)`, K = 10⁷, are what a quadratic model cannot follow, and
//! polished plans pressed against them tracked 2–3× worse in Example 3 (docs/paper-map.md).
//!
//! [`DmpcSettings::pso_refine_steps`]: crate::settings::DmpcSettings::pso_refine_steps
//! [`DmpcSettings::pso_cold_refine_steps`]: crate::settings::DmpcSettings::pso_cold_refine_steps

use crate::controllers::sqp::Rollout;
use crate::problem::{CostBreakdown, Problem, Weights};
use mwmr_model::RobotModel;
use nalgebra::{Matrix3x4, Vector3, Vector4};

/// The fractions of the Gauss–Newton step tried, longest first: the rollout bends with the
/// heading and kinks where a wheel's friction changes sign, so the full step can overshoot.
const STEP_LENGTHS: [f64; 5] = [1.0, 0.5, 0.25, 0.125, 0.0625];

/// The Levenberg–Marquardt dampings `λ` tried on a cold solve, in units of `H`'s mean diagonal.
const DAMPINGS: [f64; 6] = [1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0];

/// Buffers of the polish, sized once for the horizon.
#[derive(Clone, Debug)]
pub(super) struct Refiner {
    rollout: Rollout,
    /// Steps on a warm and on a cold solve.
    steps: usize,
    cold_steps: usize,
    /// `H`, row-major `4N_p × 4N_p`, factored in place.
    hess: Vec<f64>,
    grad: Vec<f64>,
    /// `H` and `g` as assembled, for the damped retries.
    hess0: Vec<f64>,
    grad0: Vec<f64>,
    trial: Vec<f64>,
    /// The pose rows of `G_{s,t}`, `t = 0..=s`, for the step `s` being assembled.
    rows: Vec<Matrix3x4<f64>>,
}

impl Refiner {
    pub(super) fn new(model: RobotModel, horizon: usize, steps: usize, cold_steps: usize) -> Self {
        let m = 4 * horizon;
        Self {
            rollout: Rollout::new(model, horizon),
            steps,
            cold_steps,
            hess: vec![0.0; m * m],
            grad: vec![0.0; m],
            hess0: vec![0.0; m * m],
            grad0: vec![0.0; m],
            trial: vec![0.0; m],
            rows: vec![Matrix3x4::zeros(); horizon],
        }
    }

    /// Polishes `u` (in the torque box `[lo, hi]`, cost `cost`) in place, with the cold solve's
    /// steps and damping when `cold`; returns its cost and the cost evaluations made.
    pub(super) fn refine(
        &mut self,
        problem: &Problem,
        u: &mut [f64],
        mut cost: f64,
        (lo, hi): (f64, f64),
        cold: bool,
    ) -> (f64, usize) {
        let penalty = |b: &CostBreakdown| b.collision + b.obstacle;
        let start = penalty(&problem.breakdown(u));
        let mut evaluations = 1;
        let (steps, damped) = if cold && self.cold_steps > 0 {
            (self.cold_steps, true)
        } else {
            (self.steps, false)
        };
        for _ in 0..steps {
            self.rollout.linearize(problem, u);
            self.assemble(problem, u);
            let m = self.grad.len();
            // Torques on the box's faces that the gradient pushes out stay there (projected
            // Newton): their rows and columns leave the system.
            for (i, &x) in u.iter().enumerate() {
                let g = self.grad[i];
                if (x <= lo && g > 0.0) || (x >= hi && g < 0.0) {
                    self.grad[i] = 0.0;
                    for j in 0..m {
                        self.hess[i * m + j] = 0.0;
                        self.hess[j * m + i] = 0.0;
                    }
                    self.hess[i * m + i] = 1.0;
                }
            }
            if damped {
                self.hess0.copy_from_slice(&self.hess);
                self.grad0.copy_from_slice(&self.grad);
            }
            if !cholesky_solve(&mut self.hess, &mut self.grad, m) {
                break;
            }
            // `u − α δ` in the box, kept if it lowers the cost and raises no penalty.
            let mut take = |trial: &mut [f64], step: &[f64], alpha: f64, u: &mut [f64]| {
                for ((t, &x), &d) in trial.iter_mut().zip(u.iter()).zip(step) {
                    *t = (x - alpha * d).clamp(lo, hi);
                }
                let b = problem.breakdown(trial);
                evaluations += 1;
                let kept = b.total() < cost && penalty(&b) <= start;
                if kept {
                    cost = b.total();
                    u.copy_from_slice(trial);
                }
                kept
            };
            let mut improved = STEP_LENGTHS
                .into_iter()
                .any(|alpha| take(&mut self.trial, &self.grad, alpha, u));
            if !improved && damped {
                let scale = (0..m).map(|i| self.hess0[i * m + i]).sum::<f64>() / m as f64;
                for lambda in DAMPINGS {
                    self.hess.copy_from_slice(&self.hess0);
                    self.grad.copy_from_slice(&self.grad0);
                    for i in 0..m {
                        self.hess[i * m + i] += lambda * scale;
                    }
                    if cholesky_solve(&mut self.hess, &mut self.grad, m)
                        && take(&mut self.trial, &self.grad, 1.0, u)
                    {
                        improved = true;
                        break;
                    }
                }
            }
            if !improved {
                break;
            }
        }
        (cost, evaluations)
    }

    /// `H` and `g` (half the smooth part's Gauss–Newton Hessian and gradient) at the rollout of
    /// `u`.
    fn assemble(&mut self, problem: &Problem, u: &[f64]) {
        let n = problem.horizon();
        let m = 4 * n;
        let Weights { q, r, terminal, .. } = problem.weights();
        self.hess.fill(0.0);
        for (i, g) in self.grad.iter_mut().enumerate() {
            *g = r[i % 4] * u[i];
            self.hess[i * m + i] = r[i % 4];
        }
        let (rate, previous) = problem.rate_term();
        if rate > 0.0 {
            for w in 0..4 {
                self.grad[w] += rate * (u[w] - previous[w]);
                self.hess[w * m + w] += rate;
            }
        }
        for s in 0..n {
            for (t, row) in self.rows[..=s].iter_mut().enumerate() {
                *row = self.rollout.sens[s * n + t]
                    .fixed_view::<3, 4>(0, 0)
                    .into_owned();
            }
            let x = &self.rollout.states[s + 1];
            let w: Vector3<f64> = if s + 1 == n { q * (1.0 + terminal) } else { q };
            let we = w.component_mul(&problem.pose_error(&x.pose, s));
            for (t, gt) in self.rows[..=s].iter().enumerate() {
                add_to(&mut self.grad[4 * t..4 * t + 4], &(gt.transpose() * we));
                let wg = Matrix3x4::from_fn(|a, b| w[a] * gt[(a, b)]);
                // The factorization reads the lower triangle only.
                for (t2, g2) in self.rows[..=t].iter().enumerate() {
                    let block = wg.transpose() * g2;
                    add_block(&mut self.hess, m, t, t2, |a, b| block[(a, b)]);
                }
            }
        }
    }
}

fn add_to(dst: &mut [f64], v: &Vector4<f64>) {
    for (d, x) in dst.iter_mut().zip(v.iter()) {
        *d += x;
    }
}

/// Adds the 4×4 block `f(a, b)` at block row `t`, block column `t2` of the `m × m` matrix.
fn add_block(h: &mut [f64], m: usize, t: usize, t2: usize, f: impl Fn(usize, usize) -> f64) {
    for a in 0..4 {
        for b in 0..4 {
            h[(4 * t + a) * m + 4 * t2 + b] += f(a, b);
        }
    }
}

/// Solves `A x = b` for symmetric positive definite `A` (`m × m`, row-major, lower triangle
/// read) by Cholesky in place: `A`'s lower triangle becomes the factor `L` and `b` becomes `x`.
/// False if `A` is not positive definite.
fn cholesky_solve(a: &mut [f64], b: &mut [f64], m: usize) -> bool {
    for j in 0..m {
        let (top, below) = a.split_at_mut((j + 1) * m);
        let row_j = &mut top[j * m..];
        let d = row_j[j] - dot(&row_j[..j], &row_j[..j]);
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        row_j[j] = d;
        let l_j = &row_j[..j];
        for row_i in below.chunks_exact_mut(m) {
            row_i[j] = (row_i[j] - dot(&row_i[..j], l_j)) / d;
        }
    }
    // L y = b, then Lᵀ x = y.
    for i in 0..m {
        let row = &a[i * m..i * m + i + 1];
        b[i] = (b[i] - dot(&row[..i], &b[..i])) / row[i];
    }
    for i in (0..m).rev() {
        let mut v = b[i];
        for k in i + 1..m {
            v -= a[k * m + i] * b[k];
        }
        b[i] = v / a[i * m + i];
    }
    true
}

/// `Σ a_k b_k` with four partial sums (the factorization's inner loop).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut tail = 0.0;
    for (x, y) in ra.iter().zip(rb) {
        tail += x * y;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}
#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::Observation;
    use crate::reference::Reference;
    use crate::settings::DmpcSettings;
    use mwmr_model::{RobotParams, State};

    /// A leader's problem at step 0: a robot at `pose` moving at body velocity `body`, a line
    /// reference, and the neighbours' messages `inbox`.
    fn leader(
        pose: mwmr_model::Pose,
        body: [f64; 3],
        reference: Reference,
        inbox: &[&crate::messages::AgentMessage],
    ) -> Problem {
        let model = RobotModel::new(RobotParams::default()).expect("paper parameters");
        let mut problem = Problem::new(model.clone(), &DmpcSettings::default()).expect("valid");
        let state = State {
            pose,
            wheel_speeds: model.wheel_speeds_for_body_velocity(&nalgebra::Vector3::from(body)),
        };
        problem.update(&Observation {
            id: 1,
            step: 0,
            time: 0.0,
            state: &state,
            offset: [0.0, 0.0],
            reference: Some(&reference),
            inbox,
            obstacles: &[],
        });
        problem
    }

    /// A leader moving at 0.3 m/s, 0.1 m behind and turned from a line reference: no penalty.
    fn leader_problem() -> Problem {
        let reference = Reference::Line {
            start: [0.0, 0.0],
            velocity: [0.5, 0.2],
            heading: 0.3,
        };
        let pose = mwmr_model::Pose::new(-0.1, 0.05, 0.1);
        let mut problem = leader(pose, [0.3, 0.0, 0.1], reference, &[]);
        problem.set_rate_term(50.0, mwmr_model::Torque::new(0.2, -0.1, 0.3, 0.0));
        problem
    }

    #[test]
    fn the_gradient_is_half_the_costs_central_difference() {
        let problem = leader_problem();
        let n = problem.horizon();
        let u: Vec<f64> = (0..4 * n).map(|i| 0.4 * ((i as f64) * 0.7).sin()).collect();
        let mut r = Refiner::new(problem.model().clone(), n, 1, 0);
        r.rollout.linearize(&problem, &u);
        r.assemble(&problem, &u);
        let h = 1e-6;
        for i in 0..4 * n {
            let (mut up, mut down) = (u.clone(), u.clone());
            up[i] += h;
            down[i] -= h;
            let fd = (problem.cost(&up) - problem.cost(&down)) / (4.0 * h);
            assert!(
                (r.grad[i] - fd).abs() <= 1e-4 * fd.abs().max(1.0),
                "∂J/∂u[{i}]: {} against {fd}",
                r.grad[i]
            );
        }
    }

    #[test]
    fn a_step_lowers_the_cost_and_more_steps_reach_sqps_minimum() {
        let problem = leader_problem();
        let n = problem.horizon();
        let bounds = (-5.0, 5.0);
        let mut u = vec![0.0; 4 * n];
        let start = problem.cost(&u);
        let mut one = Refiner::new(problem.model().clone(), n, 1, 0);
        let (after_one, evaluations) = one.refine(&problem, &mut u, start, bounds, false);
        assert!(after_one < 0.5 * start, "{start} → {after_one}");
        assert!((2..=4).contains(&evaluations));
        // The cost returned is the plan's, bit for bit.
        assert_eq!(after_one.to_bits(), problem.cost(&u).to_bits());
        // More steps approach the minimum SQP-DMPC's solver finds from the same start.
        let mut many = Refiner::new(
            problem.model().clone(),
            n,
            super::super::MAX_REFINE_STEPS,
            0,
        );
        let (floor, _) = many.refine(&problem, &mut u, after_one, bounds, false);
        let mut sqp = crate::SqpController::new(
            1,
            problem.model().clone(),
            &DmpcSettings::default(),
            &crate::SqpSettings::default(),
            1,
        )
        .expect("valid");
        let (best, _, _) = sqp.minimize(&problem, &vec![0.0; 4 * n]);
        let optimum = problem.cost(&best);
        assert!(
            floor <= after_one && floor < 1.05 * optimum,
            "{floor} against SQP's {optimum}"
        );
    }

    #[test]
    fn a_step_never_raises_the_penalties() {
        // A robot moving at 0.3 m/s towards a neighbour holding still 0.3 m ahead: inside
        // R_coll at every step.
        let msg = crate::messages::AgentMessage {
            sender: 2,
            step: 0,
            offset: [0.3, 0.0],
            controls: vec![[0.0; 4]; 7],
            states: vec![[0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]; 8],
            ..Default::default()
        };
        let reference = Reference::Line {
            start: [1.0, 0.0],
            velocity: [0.0, 0.0],
            heading: 0.0,
        };
        let pose = mwmr_model::Pose::zeros();
        let problem = leader(pose, [0.3, 0.0, 0.0], reference, &[&msg]);
        for cold in [false, true] {
            let mut u = vec![0.2; 28];
            let before = problem.breakdown(&u);
            assert!(before.collision > 0.0);
            let mut r = Refiner::new(problem.model().clone(), 7, 3, 20);
            let (cost, _) = r.refine(&problem, &mut u, before.total(), (-5.0, 5.0), cold);
            let after = problem.breakdown(&u);
            assert_eq!(cost.to_bits(), after.total().to_bits());
            assert!(cost <= before.total());
            assert!(
                after.collision <= before.collision,
                "cold {cold}: {after:?} against {before:?}"
            );
        }
    }

    /// A leader at rest 1.5 m behind and 1 m beside a line reference, turned 1.2 rad from it:
    /// the rollout's linearization at the start describes no full step.
    fn far_leader_problem() -> Problem {
        let reference = Reference::Line {
            start: [1.5, 1.0],
            velocity: [0.5, 0.0],
            heading: 1.2,
        };
        leader(mwmr_model::Pose::zeros(), [0.0, 0.0, 0.0], reference, &[])
    }

    #[test]
    fn on_a_cold_solve_damping_goes_on_where_the_line_search_stalls() {
        let problem = far_leader_problem();
        let n = problem.horizon();
        let bounds = (-5.0, 5.0);
        let start: Vec<f64> = (0..4 * n).map(|i| 4.0 * ((i as f64) * 1.3).sin()).collect();
        let run = |cold: bool| {
            let mut u = start.clone();
            let mut r = Refiner::new(problem.model().clone(), n, 20, 20);
            let cost = problem.cost(&u);
            r.refine(&problem, &mut u, cost, bounds, cold).0
        };
        let (undamped, damped) = (run(false), run(true));
        let mut sqp = crate::SqpController::new(
            1,
            problem.model().clone(),
            &DmpcSettings::default(),
            &crate::SqpSettings::default(),
            1,
        )
        .expect("valid");
        let (best, _, _) = sqp.minimize(&problem, &start);
        let optimum = problem.cost(&best);
        assert!(damped < undamped, "{damped} against {undamped}");
        assert!(damped < 1.05 * optimum, "{damped} against SQP's {optimum}");
    }

    #[test]
    fn cholesky_solves_what_nalgebra_solves() {
        let m = 11;
        let g = nalgebra::DMatrix::from_fn(m, m, |i, j| ((i * 7 + j * 3) as f64 * 0.37).sin());
        let a = &g * g.transpose() + nalgebra::DMatrix::identity(m, m) * 0.1;
        let b = nalgebra::DVector::from_fn(m, |i, _| (i as f64).cos());
        let expected = a.clone().lu().solve(&b).expect("invertible");
        let mut flat: Vec<f64> = (0..m * m).map(|k| a[(k / m, k % m)]).collect();
        let mut x: Vec<f64> = b.iter().copied().collect();
        assert!(cholesky_solve(&mut flat, &mut x, m));
        for (x, e) in x.iter().zip(expected.iter()) {
            assert!((x - e).abs() < 1e-9 * e.abs().max(1.0), "{x} against {e}");
        }
        let mut indefinite = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_solve(&mut indefinite, &mut [1.0, 1.0], 2));
    }
}
