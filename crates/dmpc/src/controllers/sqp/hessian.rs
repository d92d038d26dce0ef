//! The QP's quadratic model `½ δᵀ H δ + gᵀ δ` of the smooth part of (26): the Gauss–Newton
//! Hessian `H = 2 Σ_s G_sᵀ W_s G_s + 2R` of the tracking, terminal and control residuals with the
//! exact gradient `g`, and the curvature terms added to `H` while it stays positive definite (the
//! penalties' distance curvature, the rollout's second derivatives). See the module docs, "The
//! SQP iteration".

use super::linearization::Rollout;
use super::penalty::WorkingSet;
use crate::problem::{Problem, Weights};
use mwmr_model::Integrator;
use mwmr_model::nalgebra::{DMatrix, DVector, Vector2};

/// Longest horizon the curvature terms handle (stack buffers); longer horizons use the
/// Gauss–Newton Hessian.
const MAX_HORIZON: usize = 32;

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

/// The Hessian and gradient of one QP, with the buffers of the curvature terms (sized once).
#[derive(Clone, Debug)]
pub(super) struct Quadratic {
    /// Weighted pose Jacobian `W^{1/2} G` (3N_p × 4N_p) and residuals `W^{1/2} e`.
    jac: DMatrix<f64>,
    residual: DVector<f64>,
    /// `H` and `g` (unscaled).
    pub(super) hessian: DMatrix<f64>,
    pub(super) gradient: DVector<f64>,
    /// Use the penalty terms' curvature `−Σ λ_j ∇²d_j` in the Hessian (default true).
    pub(super) penalty_curvature: bool,
    /// Use the rollout's second derivatives in the Hessian (default false).
    pub(super) second_order: bool,
    /// `Σ λ_j κ_j (t̂ᵀG)ᵀ(t̂ᵀG)` ([`Self::penalty_curvature_term`]).
    curvature: DMatrix<f64>,
    /// Minus the rollout's second-order term of the Hessian ([`Self::rollout_second_order`]).
    pub(super) second: DMatrix<f64>,
    /// A candidate Hessian and its Cholesky factor, for the positive-definiteness test.
    scratch: DMatrix<f64>,
    chol: DMatrix<f64>,
}

impl Quadratic {
    /// Buffers for horizon `n` (`4n` torques).
    pub(super) fn new(n: usize) -> Self {
        let nu = 4 * n;
        Self {
            jac: DMatrix::zeros(3 * n, nu),
            residual: DVector::zeros(3 * n),
            hessian: DMatrix::zeros(nu, nu),
            gradient: DVector::zeros(nu),
            penalty_curvature: true,
            second_order: false,
            curvature: DMatrix::zeros(nu, nu),
            second: DMatrix::zeros(nu, nu),
            scratch: DMatrix::zeros(nu, nu),
            chol: DMatrix::zeros(nu, nu),
        }
    }

    /// Fills `H` and `g` at the torques `u` from the rollout, then adds the curvature terms that
    /// are on, with the penalty multipliers `lambda` (by `Term::key`) of the previous QP.
    pub(super) fn build(
        &mut self,
        problem: &Problem,
        rollout: &Rollout,
        set: &WorkingSet,
        lambda: &[f64],
        u: &[f64],
    ) {
        let n = problem.horizon();
        let nu = 4 * n;
        let Weights {
            q,
            r,
            terminal: w_t,
            ..
        } = problem.weights();
        self.jac.fill(0.0);
        for s in 0..n {
            let pose = rollout.states[s + 1].pose;
            let e = problem.pose_error(&pose, s);
            let scale = if s + 1 == n { 1.0 + w_t } else { 1.0 };
            for a in 0..3 {
                let w = (q[a] * scale).max(0.0).sqrt();
                self.residual[3 * s + a] = w * e[a];
                for t in 0..=s {
                    let g = &rollout.sens[s * n + t];
                    for c in 0..4 {
                        self.jac[(3 * s + a, 4 * t + c)] = w * g[(a, c)];
                    }
                }
            }
        }
        // H = 2 JᵀJ + 2R, g = 2 Jᵀ res + 2 R u.
        self.hessian.gemm_tr(2.0, &self.jac, &self.jac, 0.0);
        self.gradient.gemv_tr(2.0, &self.jac, &self.residual, 0.0);
        for i in 0..nu {
            self.hessian[(i, i)] += 2.0 * r[i % 4];
            self.gradient[i] += 2.0 * r[i % 4] * u[i];
        }
        if self.penalty_curvature || self.second_order {
            self.add_curvature(problem, rollout, set, lambda);
        }
    }

    /// Fills `self.curvature` with the penalty terms' distance curvature
    /// `Σ_j λ_j κ_j (t̂_jᵀ G_s)ᵀ(t̂_jᵀ G_s)` (to be subtracted from the Hessian). Returns whether
    /// it is non-zero.
    fn penalty_curvature_term(
        &mut self,
        problem: &Problem,
        rollout: &Rollout,
        set: &WorkingSet,
        lambda: &[f64],
    ) -> bool {
        let n = problem.horizon();
        self.curvature.fill(0.0);
        let mut any = false;
        let mut row = [0.0; 4 * MAX_HORIZON];
        if n > MAX_HORIZON {
            return false;
        }
        for term in &set.terms {
            let lambda = lambda.get(term.key).copied().unwrap_or(0.0);
            let w = lambda * term.curvature;
            if !(w > 0.0 && w.is_finite()) {
                continue;
            }
            any = true;
            let s = term.step;
            let len = 4 * (s + 1);
            for t in 0..=s {
                let g = &rollout.sens[s * n + t];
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
    pub(super) fn rollout_second_order(
        &mut self,
        with_penalties: bool,
        convex: bool,
        problem: &Problem,
        rollout: &Rollout,
        set: &WorkingSet,
        lambda: &[f64],
    ) -> bool {
        let n = problem.horizon();
        let nu = 4 * n;
        self.second.fill(0.0);
        if n > MAX_HORIZON {
            return false;
        }
        let Weights {
            q, terminal: w_t, ..
        } = problem.weights();
        let h = problem.model().params().sample_time;
        let semi = problem.integrator() == Integrator::SemiImplicitEuler;
        let jp = *rollout.model().jacobian_pinv();
        let mut adjoint = [Vector2::zeros(); MAX_HORIZON];
        let mut acc = Vector2::<f64>::zeros();
        for s in (0..n).rev() {
            let scale = if s + 1 == n { 1.0 + w_t } else { 1.0 };
            for k in 0..2 {
                acc[k] += 2.0 * (q[k] * scale).max(0.0).sqrt() * self.residual[3 * s + k];
            }
            if with_penalties {
                for term in set.terms.iter().filter(|t| t.step == s) {
                    let lambda = lambda.get(term.key).copied().unwrap_or(0.0);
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
            let (sn, cs) = rollout.states[t].pose.z.sin_cos();
            let v = if semi {
                rollout.states[t + 1].wheel_speeds
            } else {
                rollout.states[t].wheel_speeds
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
                let g = &rollout.sens[v_row * n + tau];
                for c in 0..4 {
                    w[4 * tau + c] = (0..4).map(|k| jr[k] * g[(3 + k, c)]).sum::<f64>();
                }
            }
            let (wl, al) = (4 * v_len, 4 * t);
            for tau in 0..t {
                let g = &rollout.sens[(t - 1) * n + tau];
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
    /// penalty terms' curvature, then without it (`second_order`); then the penalty
    /// curvature alone, halved up to three times (`penalty_curvature`); else none.
    /// So every QP stays strictly convex.
    fn add_curvature(
        &mut self,
        problem: &Problem,
        rollout: &Rollout,
        set: &WorkingSet,
        lambda: &[f64],
    ) {
        let penalty =
            self.penalty_curvature && self.penalty_curvature_term(problem, rollout, set, lambda);
        if !penalty {
            self.curvature.fill(0.0);
        }
        if self.second_order {
            let pen_weight = if penalty { 1.0 } else { 0.0 };
            if self.rollout_second_order(true, false, problem, rollout, set, lambda)
                && self.try_hessian(pen_weight, 1.0)
            {
                return;
            }
            if self.try_hessian(0.0, 1.0) {
                return;
            }
            if self.rollout_second_order(true, true, problem, rollout, set, lambda)
                && self.try_hessian(pen_weight, 1.0)
            {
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
}

#[cfg(test)]
mod tests {
    use super::super::linearization::Rollout;
    use super::super::penalty::WorkingSet;
    use super::{Quadratic, positive_definite};
    use crate::problem::Problem;
    use crate::settings::SqpSettings;
    use crate::{DmpcSettings, Observation, Reference};
    use mwmr_model::nalgebra::DMatrix;
    use mwmr_model::{Integrator, Pose, RobotModel, RobotParams, State, WheelSpeeds};

    /// The Gauss–Newton Hessian with the rollout's second derivatives is the cost's Hessian
    /// (fourth-order central differences of the true cost), away from penalties, stiction and
    /// saturation; Gauss–Newton alone is not.
    #[test]
    fn second_order_hessian_matches_central_differences() {
        for integrator in [Integrator::SemiImplicitEuler, Integrator::ExplicitEuler] {
            let model = RobotModel::new(RobotParams::default()).expect("paper parameters");
            let dmpc = DmpcSettings {
                integrator,
                ..DmpcSettings::default()
            };
            let mut problem = Problem::new(model.clone(), &dmpc).expect("valid settings");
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
            // Robot 1 alone at step 0, knowing the reference (no neighbours, no obstacles).
            problem.update(&Observation {
                id: 1,
                step: 0,
                time: 0.0,
                state: &state,
                offset: [0.0, 0.0],
                reference: Some(&reference),
                inbox: &[],
                obstacles: &[],
            });
            let (n, nu) = (problem.horizon(), problem.dim());
            let u0: Vec<f64> = (0..nu).map(|i| 1.5 * ((i as f64) * 0.7).sin()).collect();
            let mut rollout = Rollout::new(model, n);
            rollout.linearize(&problem, &u0);
            let mut set = WorkingSet::default();
            set.collect(&problem, &rollout, SqpSettings::default().penalty_margin);
            let mut quadratic = Quadratic::new(n);
            quadratic.penalty_curvature = false;
            quadratic.second_order = false;
            quadratic.build(&problem, &rollout, &set, &[], &u0);
            let hessian_gn = quadratic.hessian.clone();
            assert!(quadratic.rollout_second_order(false, false, &problem, &rollout, &set, &[]));
            let exact = &hessian_gn - &quadratic.second;
            let f = |u: &[f64]| problem.cost(u);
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
