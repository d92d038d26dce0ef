//! PSO-DMPC (paper §3.1–§3.2, Algorithms 1–2): the robot's problem (26)–(33) solved by PSO.
//!
//! Each solve:
//! 1. [`Problem::update`] sets the desired states (31) from the messages (and the reference for
//!    the leader);
//! 2. the swarm searches the torque box (28) for the minimum of the cost (26), with 10
//!    particles × 5 iterations (the paper: 50 × 5), in the coordinates of
//!    [`DmpcSettings::pso_basis`] and [`DmpcSettings::pso_blocks`] (the paper: the `4·N_p`
//!    wheel torques), plus the rate term of [`DmpcSettings::pso_rate_weight`] when set;
//! 3. a Gauss–Newton step polishes the best position ([`DmpcSettings::pso_refine_steps`],
//!    `refine`); near a neighbour's plan that arrived late it runs only where the robot keeps
//!    formation, and may not come closer to that plan than the swarm's
//!    ([`DmpcSettings::pso_late_polish_band`], [`DmpcSettings::pso_late_polish_error`]);
//! 4. the plan is the best position (saturated) and its rollout through the prediction model
//!    (27), so `Plan::states[s] = x*(k+s|k)`.
//!
//! **Warm start** ([`DmpcSettings::warm_start`], default on): the previous optimum shifted by one
//! step with its last input repeated — the assumed sequence (24) — is injected as one particle,
//! so a solve never returns anything worse than continuing the previous plan. Off gives the
//! paper's Algorithm 2 (every particle drawn at random in the box). **Feedback seed**
//! ([`DmpcSettings::pso_feedback_seed`], default on): one more particle is the plan of a
//! proportional law towards the desired states (31) ([`feedback`]). **Line search**
//! ([`DmpcSettings::pso_line_search`], default on): three points between the warm start and the
//! swarm's best, the lowest kept, which damps the swarm's step-to-step noise in the commands.
//!
//! **Seeding**: every solve's randomness comes from [`crate::seed::pso_solve_seed`]`(run seed, robot id, step)`,
//! a SplitMix64 mix, so a run is bit-identical whatever the number of threads and the order in
//! which agents are solved.
//!
//! Every buffer is allocated once in [`PsoDmpc::new`]; the swarm and the polish's buffers belong
//! to the solving thread (`scratch`), made once per thread and shape.

use crate::controller::{Controller, Observation, Plan, SolveStats, SolveStatus, shift_controls};
use crate::error::DmpcError;
use crate::messages::RobotId;
use crate::problem::Problem;
use crate::seed::pso_solve_seed;
use crate::settings::DmpcSettings;
use basis::Basis;
use feedback::FeedbackLaw;
use mwmr_model::{RobotModel, State};
use mwmr_pso::PsoOptions;
use scratch::{Shape, with_scratch};

mod basis;
pub mod feedback;
mod refine;
mod scratch;

/// The most Gauss–Newton steps [`DmpcSettings::pso_refine_steps`] may ask for.
pub const MAX_REFINE_STEPS: usize = 20;

/// One robot's PSO-DMPC controller.
#[derive(Debug)]
pub struct PsoDmpc {
    id: RobotId,
    seed: u64,
    warm_start: bool,
    problem: Problem,
    /// What fixes the scratch it solves in (the swarm, the polish's buffers; the thread's).
    shape: Shape,
    /// The previous optimum (flat, `4·N_p`); valid when `has_previous`.
    previous: Vec<f64>,
    has_previous: bool,
    /// The shifted previous optimum, the warm start.
    shifted: Vec<f64>,
    basis: Basis,
    /// The feedback seed's law, when on.
    feedback: Option<FeedbackLaw>,
    /// The injected particles in the swarm's coordinates: the warm start, the feedback seed.
    seeds: [Vec<f64>; 2],
    /// A torque sequence (`4·N_p`).
    scratch: Vec<f64>,
    bounds: (f64, f64),
    /// Try points between the warm start and the swarm's best ([`DmpcSettings::pso_line_search`]).
    line_search: bool,
    /// [`DmpcSettings::pso_rate_weight`].
    rate_weight: f64,
    late_polish: LatePolish,
}

/// When the polish may run near a late neighbour plan ([`DmpcSettings::pso_late_polish_band`],
/// [`DmpcSettings::pso_late_polish_error`]).
#[derive(Clone, Copy, Debug)]
struct LatePolish {
    band: f64,
    error: f64,
}

impl LatePolish {
    /// Whether the robot is farther than `error` from its desired position `x^d(k+1)`.
    fn away(&self, problem: &Problem) -> bool {
        let target = problem.desired()[0].xy();
        (target - problem.initial_state().pose.xy()).norm() > self.error
    }
}

impl PsoDmpc {
    /// A PSO-DMPC controller for robot `id` with prediction model `model`, problem settings
    /// `dmpc`, swarm options `options` and run seed `seed`.
    ///
    /// ## Errors
    /// [`DmpcError::InvalidSetting`] for a zero horizon or a PSO-DMPC setting out of its domain;
    /// [`DmpcError::Pso`] for invalid swarm options or an empty torque box.
    ///
    /// ```
    /// use mwmr_dmpc::{Controller, Observation, Plan, PsoDmpc, DmpcSettings};
    /// use mwmr_dmpc::reference::Reference;
    /// use mwmr_model::{RobotModel, RobotParams, State};
    /// let model = RobotModel::new(RobotParams::default())?;
    /// let mut c = PsoDmpc::new(1, model, &DmpcSettings::default(), &mwmr_pso::PsoOptions::default(), 7)?;
    /// let reference = Reference::Line { start: [0.0, 0.0], velocity: [0.5, 0.0], heading: 0.0 };
    /// let state = State::default();
    /// let obs = Observation { id: 1, step: 0, time: 0.0, state: &state, offset: [0.0, 0.0],
    ///     reference: Some(&reference), inbox: &[], obstacles: &[] };
    /// let mut plan = Plan::default();
    /// let stats = c.solve(&obs, &mut plan);
    /// assert_eq!(plan.controls.len(), 7);
    /// assert_eq!(plan.states.len(), 8);
    /// // PsoOptions::default(): the paper's 50 × 5, then the polish: on this first (cold) solve
    /// // up to 20 steps, on the next (warm) one the line search and one step
    /// assert!((252..=471).contains(&stats.evaluations));
    /// let stats = c.solve(&Observation { step: 1, ..obs }, &mut plan);
    /// assert!((254..=259).contains(&stats.evaluations));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(
        id: RobotId,
        model: RobotModel,
        dmpc: &DmpcSettings,
        options: &PsoOptions,
        seed: u64,
    ) -> Result<Self, DmpcError> {
        let (lo, hi) = (model.params().torque_min, model.params().torque_max);
        let mut problem = Problem::new(model, dmpc)?;
        let check = |field: &'static str, ok: bool, expected: &'static str| {
            if ok {
                Ok(())
            } else {
                Err(DmpcError::InvalidSetting { field, expected })
            }
        };
        let w = dmpc.pso_penalty_smoothing;
        check(
            "dmpc.pso_penalty_smoothing",
            w.is_finite() && w >= 0.0,
            "a finite, non-negative depth in metres",
        )?;
        let t = dmpc.pso_feedback_time;
        check(
            "dmpc.pso_feedback_time",
            t.is_finite() && t > 0.0,
            "a finite positive time in seconds",
        )?;
        let band = dmpc.pso_feedback_slide;
        check(
            "dmpc.pso_feedback_slide",
            band.is_finite() && band >= 0.0,
            "a finite, non-negative band in metres",
        )?;
        let rate = dmpc.pso_rate_weight;
        check(
            "dmpc.pso_rate_weight",
            rate.is_finite() && rate >= 0.0,
            "a finite, non-negative weight",
        )?;
        let late_polish = LatePolish {
            band: dmpc.pso_late_polish_band,
            error: dmpc.pso_late_polish_error,
        };
        for (field, v) in [
            ("dmpc.pso_late_polish_band", late_polish.band),
            ("dmpc.pso_late_polish_error", late_polish.error),
        ] {
            check(
                field,
                v.is_finite() && v >= 0.0,
                "a finite, non-negative distance in metres",
            )?;
        }
        check(
            "dmpc.pso_refine_steps",
            dmpc.pso_refine_steps <= MAX_REFINE_STEPS,
            "at most 20 steps",
        )?;
        check(
            "dmpc.pso_cold_refine_steps",
            dmpc.pso_cold_refine_steps <= MAX_REFINE_STEPS,
            "at most 20 steps",
        )?;
        problem.set_penalty_smoothing(w);
        problem.set_late_tail_reference(dmpc.pso_late_tail_reference);
        let dim = problem.dim();
        let basis = Basis::new(dmpc);
        let zdim = basis.dim();
        let (steps, cold_steps) = (dmpc.pso_refine_steps, dmpc.pso_cold_refine_steps);
        let shape = Shape {
            options: options.clone(),
            dim: zdim,
            bounds: (lo, hi),
            refine: (steps > 0 || cold_steps > 0).then_some((dmpc.horizon, steps, cold_steps)),
            params: problem.model().params().clone(),
        };
        // Checks the options; this thread's first solve then finds the scratch.
        scratch::prepare(&shape, problem.model())?;
        Ok(Self {
            id,
            seed,
            warm_start: dmpc.warm_start,
            problem,
            shape,
            previous: vec![0.0; dim],
            has_previous: false,
            shifted: vec![0.0; dim],
            basis,
            feedback: dmpc.pso_feedback_seed.then_some(FeedbackLaw {
                time: t,
                feedforward: dmpc.pso_feedback_feedforward,
                slide: band,
            }),
            seeds: [vec![0.0; zdim], vec![0.0; zdim]],
            scratch: vec![0.0; dim],
            bounds: (lo, hi),
            line_search: dmpc.pso_line_search,
            rate_weight: rate,
            late_polish,
        })
    }

    /// The problem of the last solve (desired states, neighbours, weights).
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// Fills `plan` from the flat decision `u`: saturated controls and their rollout.
    fn write_plan(problem: &Problem, u: &[f64], plan: &mut Plan) {
        let n = problem.horizon();
        plan.controls.clear();
        plan.controls.extend((0..n).map(|s| problem.torque(u, s)));
        plan.states.clear();
        plan.states.resize(n + 1, State::default());
        problem.rollout(u, &mut plan.states);
    }
}

impl Controller for PsoDmpc {
    fn name(&self) -> &'static str {
        "pso"
    }

    fn solve(&mut self, obs: &Observation<'_>, plan: &mut Plan) -> SolveStats {
        self.problem.update(obs);
        if self.rate_weight > 0.0 && self.has_previous {
            let last = self.problem.torque(&self.previous, 0);
            self.problem.set_rate_term(self.rate_weight, last);
        }
        let seed = pso_solve_seed(self.seed, self.id, obs.step);
        let cold = !self.has_previous;
        let use_warm = self.warm_start && self.has_previous;
        if self.has_previous {
            shift_controls(&self.previous, &mut self.shifted);
        }
        let (lo, hi) = self.bounds;
        let basis = &self.basis;
        let mut n_seeds = 0;
        if use_warm {
            into_coordinates(basis, &self.shifted, &mut self.seeds[0], lo, hi);
            n_seeds += 1;
        }
        if let Some(law) = &self.feedback {
            // The desired motion is fed forward only where the target carries the reference: a
            // target made of the neighbours' plans alone would copy their common drift.
            law.plan(&self.problem, self.problem.anchored(), &mut self.scratch);
            into_coordinates(basis, &self.scratch, &mut self.seeds[n_seeds], lo, hi);
            n_seeds += 1;
        }
        let warm: [&[f64]; 2] = [&self.seeds[0], &self.seeds[1]];
        let warm = &warm[..n_seeds];
        let problem = &self.problem;
        // A plan polished against late neighbour plans sits on the penalty's edge of positions
        // that are guesses (docs/paper-map.md, "Faults"): near one, the polish may not come
        // closer than the swarm's plan, and runs only where the robot keeps its formation.
        let late_polish = self.late_polish;
        let (previous, bounds) = (&mut self.previous, self.bounds);
        let (line_search_on, shifted, u_scratch) =
            (self.line_search, &self.shifted, &mut self.scratch);
        let solved = with_scratch(&self.shape, problem.model(), |sc| {
            let result = if basis.literal {
                let objective = |u: &[f64]| problem.cost(u);
                sc.pso.minimize(&objective, warm, seed)
            } else {
                let model = problem.model();
                let objective = |z: &[f64]| {
                    problem
                        .evaluate_with(|s| model.saturate(&basis.torque(z, s)))
                        .total()
                };
                sc.pso.minimize(&objective, warm, seed)
            };
            let solution = result.ok().filter(|s| s.best_cost.is_finite())?;
            let mut evaluations = solution.evaluations;
            let mut cost = solution.best_cost;
            if basis.literal {
                previous.copy_from_slice(&solution.best_position);
            } else {
                basis.expand(problem.model(), &solution.best_position, previous);
            }
            if line_search_on && use_warm {
                let (c, n) = line_search(problem, shifted, previous, cost, u_scratch);
                cost = c;
                evaluations += n;
            }
            if let Some(refiner) = sc.refiner.as_mut() {
                let (before, away) = (problem.late_clearance(previous), late_polish.away(problem));
                if !(before < late_polish.band && away) {
                    u_scratch.copy_from_slice(previous);
                    let (c, n) = refiner.refine(problem, previous, cost, bounds, cold);
                    evaluations += n;
                    let after = problem.late_clearance(previous);
                    if after < late_polish.band && after < before {
                        previous.copy_from_slice(u_scratch);
                    } else {
                        cost = c;
                    }
                }
            }
            Some((cost, evaluations))
        });
        match solved {
            Ok(Some((cost, evaluations))) => {
                self.has_previous = true;
                Self::write_plan(&self.problem, &self.previous, plan);
                SolveStats {
                    status: SolveStatus::MaxIterations,
                    evaluations,
                    cost,
                }
            }
            // Cannot happen with valid inputs (the dimensions are fixed at construction and
            // costs are sanitised), but a controller must always return a plan: continue the
            // previous one, or hold zero torque.
            _ => {
                if self.has_previous {
                    self.previous.copy_from_slice(&self.shifted);
                } else {
                    self.previous.fill(0.0);
                }
                self.has_previous = true;
                Self::write_plan(&self.problem, &self.previous, plan);
                SolveStats {
                    status: SolveStatus::Fallback,
                    evaluations: 0,
                    cost: self.problem.cost(&self.previous),
                }
            }
        }
    }
}

/// The points `w + α (b − w)`, `α` = ¼, ½, ¾, between the warm start `w` and the swarm's best
/// `b` (cost `best`): the lowest replaces `b`. Returns its cost and the evaluations made.
fn line_search(
    problem: &Problem,
    warm: &[f64],
    b: &mut [f64],
    best: f64,
    scratch: &mut [f64],
) -> (f64, usize) {
    let (mut cost, mut alpha) = (best, 1.0);
    for a in [0.25, 0.5, 0.75] {
        for (t, (p, w)) in scratch.iter_mut().zip(b.iter().zip(warm)) {
            *t = w + a * (p - w);
        }
        let c = problem.cost(scratch);
        if c < cost {
            cost = c;
            alpha = a;
        }
    }
    if alpha < 1.0 {
        for (p, w) in b.iter_mut().zip(warm) {
            *p = w + alpha * (*p - w);
        }
    }
    (cost, 3)
}

/// A torque sequence as swarm coordinates: itself for the paper's literal coordinates, else its
/// projection onto the basis.
fn into_coordinates(basis: &Basis, u: &[f64], z: &mut [f64], lo: f64, hi: f64) {
    if basis.literal {
        z.copy_from_slice(u);
    } else {
        basis.project(u, z, lo, hi);
    }
}
