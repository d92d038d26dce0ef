//! The QP subproblem: its data for working-set size `m` (torque box, slacks and linearized
//! penalty rows, structure fixed and values rewritten each iteration), clarabel's settings, one
//! solver per `m` re-used through data updates, and the penalty multipliers read from its duals.
//! See the module docs, "The SQP iteration", "Memory" and "QP solver settings".

use super::hessian::Quadratic;
use super::penalty::WorkingSet;
use crate::problem::Problem;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// clarabel's gap and feasibility tolerances for the inner QPs (its default 10⁻⁸ costs one or
/// two more interior-point iterations per QP and buys nothing: the step is then scaled by the
/// line search and the QP re-solved at the next iterate).
const QP_TOLERANCE: f64 = 1e-7;

/// clarabel's `max_step_fraction` (its default 0.99): the interior-point step goes 99.9 % of the
/// way to the cone boundary, which saves about 0.6 interior-point iterations per QP here (10.4 →
/// 9.8) at the same solutions (docs/benchmarks.md).
const QP_MAX_STEP_FRACTION: f64 = 0.999;

/// One clarabel solver for a fixed working-set size.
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

/// Clarabel solvers and QP data, one per working-set size, built on first use, and the last QP's
/// solution.
pub(super) struct Qp {
    data: Vec<Option<QpData>>,
    solvers: Vec<Option<QpSolver>>,
    qp_max_iterations: u32,
    settings: DefaultSettings<f64>,
    /// The last QP's primal solution: the step `δ` (`4·N_p` torques), then the slacks `τ`.
    pub(super) x: Vec<f64>,
    /// Its duals.
    z: Vec<f64>,
    /// The objective scale of the last QP (its duals are `scale · λ`).
    scale: f64,
    /// Multipliers `λ ∈ [0, K]` of the penalty terms from the last QP, by `Term::key`.
    pub(super) lambda: Vec<f64>,
}

impl std::fmt::Debug for Qp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Qp")
            .field("sizes", &self.data.iter().filter(|d| d.is_some()).count())
            .field("qp_max_iterations", &self.qp_max_iterations)
            .finish()
    }
}

impl Qp {
    /// No solver yet; buffers for `nu` torques.
    pub(super) fn new(qp_max_iterations: u32, nu: usize) -> Self {
        Self {
            qp_max_iterations,
            settings: Self::settings(qp_max_iterations),
            data: Vec::new(),
            solvers: Vec::new(),
            x: Vec::with_capacity(nu),
            z: Vec::new(),
            scale: 1.0,
            lambda: Vec::new(),
        }
    }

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

    /// Writes the QP at the torques `u` (box `[lower, upper]`) into the data for the working
    /// set's size `m`: the objective `quadratic` and the penalty slacks, scaled so that the
    /// largest Hessian diagonal is about 1, the box rows and the linearized penalty rows.
    /// Returns `m`.
    pub(super) fn assemble(
        &mut self,
        quadratic: &Quadratic,
        set: &WorkingSet,
        u: &[f64],
        lower: f64,
        upper: f64,
    ) -> usize {
        let nu = u.len();
        let m = set.terms.len();
        debug_assert_eq!(set.rows.len(), m * nu);
        // Normalise the objective so that the largest curvature is about 1 (the QP's solution
        // does not change; it helps clarabel's tolerances).
        let scale = 1.0
            / (0..nu)
                .map(|i| quadratic.hessian[(i, i)])
                .fold(1.0, f64::max);
        self.scale = scale;
        let data = self.data_mut(nu, m);
        debug_assert_eq!((data.n_u, data.m), (nu, m));
        let mut k = 0;
        for j in 0..nu {
            for i in 0..=j {
                data.p.nzval[k] = quadratic.hessian[(i, j)] * scale;
                k += 1;
            }
        }
        for (i, &ui) in u.iter().enumerate() {
            data.q[i] = quadratic.gradient[i] * scale;
            data.b[i] = upper - ui;
            data.b[nu + i] = ui - lower;
        }
        for (i, term) in set.terms.iter().enumerate() {
            data.q[nu + i] = term.gain * scale;
            data.b[2 * nu + i] = 0.0;
            data.b[2 * nu + m + i] = term.distance - term.radius;
        }
        for j in 0..nu {
            let base = j * (2 + m) + 2;
            for i in 0..m {
                data.a.nzval[base + i] = -set.rows[i * nu + j];
            }
        }
        m
    }

    /// Solves the QP last assembled for `m` terms, its primal solution into `x` and its duals
    /// into `z`, counting clarabel's iterations (both attempts) in `iterations`. Returns whether
    /// clarabel reports `Solved` or `AlmostSolved` with a finite solution.
    pub(super) fn solve(&mut self, m: usize, iterations: &mut u32) -> bool {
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
                self.x.clear();
                self.x.extend_from_slice(&s.solver.solution.x);
                self.z.clear();
                self.z.extend_from_slice(&s.solver.solution.z);
                return true;
            }
            if !ran {
                *slot = None; // its state is unknown after a panic
            }
        }
        false
    }

    /// Reads the penalty terms' multipliers from the QP just solved: `λ_i = z_i / scale` for the
    /// row `τ_i ≥ R_i − d_i − ∇d_iᵀδ`, clamped to `[0, K_i]`; terms outside the working set get 0.
    pub(super) fn update_multipliers(&mut self, problem: &Problem, set: &WorkingSet, m: usize) {
        let nu = problem.dim();
        let keys = nu / 4 * (problem.neighbour_count() + problem.obstacles().len());
        self.lambda.clear();
        self.lambda.resize(keys, 0.0);
        if self.z.len() != 2 * nu + 2 * m {
            return;
        }
        for (i, term) in set.terms.iter().enumerate() {
            let z = self.z[2 * nu + m + i] / self.scale;
            if let Some(l) = self.lambda.get_mut(term.key) {
                *l = if z.is_finite() {
                    z.clamp(0.0, term.gain)
                } else {
                    0.0
                };
            }
        }
    }
}
