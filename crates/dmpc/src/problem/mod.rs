//! The finite-horizon problem (26)–(33) of one robot, shared by PSO-DMPC and SQP-DMPC.
//!
//! For robot `i` at step `k`, with decision `u = [u(k|k), …, u(k+N_p−1|k)]` (4·N_p torques,
//! laid out `u[4s + w]`):
//!
//! ```text
//! J_i(u) = Σ_{s=0}^{N_p−1} ( ‖x(k+s+1|k) − x^d(k+s+1)‖²_Q + ‖u(k+s|k)‖²_R           (30)
//!                          + Σ_j J^c(p(k+s+1|k), p̂_j(k+s+1|k)) + Σ_l J^o(p(k+s+1|k)) )  (32)(33)
//!        + w_T ‖x(k+N_p|k) − x^d(k+N_p)‖²_Q                                             (29)
//! ```
//!
//! where `x(k+s+1|k) = f(x(k+s|k), u(k+s|k))` is the prediction model (27) on the *pose* part of
//! the state, `J^c = K_coll·(R_coll − d)` when `d ≤ R_coll` (else 0), `J^o = K_obs·(R_obs − c)`
//! when the clearance `c` to the obstacle's surface is `≤ R_obs` (else 0), and the terminal
//! equality (29) enters as a penalty of weight `w_T` ([`DmpcSettings::terminal_weight`]). Heading
//! errors are wrapped to `(−π, π]`.
//!
//! The desired states (31) are computed once per solve by [`Problem::update`], from the
//! neighbours' assumed trajectories in the messages and, for the leader, the reference; an
//! evaluation ([`Problem::cost`]) then only rolls the model out and sums. It does not allocate.
//!
//! In (31) the leader weights the reference by its gain `d_i` ([`DmpcSettings::leader_gain`]):
//!
//! ```text
//! x^d_i(k+s+1) = ( Σ_{j∈𝒩_i} (x̂_j(k+s+1) + h_i − h_j) + d_i (x_r + h_i) ) / (N_i + d_i)
//! ```
//!
//! with `d_i = 0` for followers. The paper's `d_i = 1` leaves the formation's common motion
//! almost unanchored (followers chase one another's predictions, the leader gives the reference
//! `1/(N_i + 1)`); the default is 10 — see `docs/paper-map.md`, "Leader gain". A follower that
//! hears a relayed reference estimate `x̂_r` adds `d_f (x̂_r + h_i)` the same way
//! ([`DmpcSettings::reference_relay_gain`]; docs/paper-map.md, "Reference relay").

mod reach;

use crate::controller::Observation;
use crate::error::DmpcError;
use crate::messages::{AgentMessage, best_reference};
use crate::obstacle::Obstacle;
use crate::settings::{DmpcSettings, NeighbourHeading};
use mwmr_model::{Integrator, Pose, RobotModel, State, Torque, pose_error, wrap_angle};
use nalgebra::{Vector2, Vector3, Vector4};
use reach::{REACH_MARGIN, Reach};

/// The weights and radii of the cost (26), the radii being where the penalties act:
/// [`DmpcSettings::r_coll`] and [`DmpcSettings::r_obs`] plus [`DmpcSettings::safety_margin`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights {
    /// Diagonal of the state weight `Q` (x, y, θ).
    pub q: Vector3<f64>,
    /// Diagonal of the input weight `R` (four wheels).
    pub r: Vector4<f64>,
    /// Collision penalty gain `K_coll` (32).
    pub k_coll: f64,
    /// Radius below which the collision penalty acts (m).
    pub r_coll: f64,
    /// Obstacle penalty gain `K_obs` (33).
    pub k_obs: f64,
    /// Clearance below which the obstacle penalty acts (m).
    pub r_obs: f64,
    /// Weight `w_T` of the terminal penalty (29).
    pub terminal: f64,
}

/// The terms of the cost (26), for diagnostics and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CostBreakdown {
    /// `Σ ‖x − x^d‖²_Q` over `s = 1..=N_p` (formation/tracking part of (30)).
    pub tracking: f64,
    /// `Σ ‖u‖²_R` (control part of (30)).
    pub control: f64,
    /// Collision penalties (32).
    pub collision: f64,
    /// Obstacle penalties (33).
    pub obstacle: f64,
    /// The extra terminal penalty (29).
    pub terminal: f64,
    /// PSO-DMPC's torque-rate term `w_Δ ‖u(k|k) − u(k−1|k−1)‖²` on the command's change from
    /// the previous step's ([`DmpcSettings::pso_rate_weight`]; 0 in SQP-DMPC).
    pub rate: f64,
}

impl CostBreakdown {
    /// The total cost (26), with PSO-DMPC's rate term when it is set.
    pub fn total(&self) -> f64 {
        self.tracking + self.control + self.collision + self.obstacle + self.terminal + self.rate
    }
}

/// One robot's problem at one step: the data fixed during a solve, in buffers reused every step.
#[derive(Clone, Debug)]
pub struct Problem {
    model: RobotModel,
    integrator: Integrator,
    horizon: usize,
    q: Vector3<f64>,
    r: Vector4<f64>,
    k_coll: f64,
    r_coll: f64,
    k_obs: f64,
    r_obs: f64,
    terminal_weight: f64,
    reference_preview: bool,
    leader_gain: f64,
    neighbour_heading: NeighbourHeading,
    relay_gain: f64,
    /// Huber width of the penalties' kink (0: the paper's `K δ`).
    smoothing: f64,
    /// Weight `w_Δ` of the torque-rate term (0: the paper's cost).
    rate_weight: f64,
    /// `u(k−1|k−1)`: the command of the previous step, the rate term's anchor.
    previous_torque: Torque,
    /// Whether this solve's desired states carry the reference (the leader's own, or relayed).
    anchored: bool,
    x0: State,
    /// `x^d(k+s+1)`, `s = 0..N_p`.
    desired: Vec<Pose>,
    /// `p̂_j(k+s+1|k)` at `[s * n_neighbours + j]`.
    neighbour_positions: Vec<Vector2<f64>>,
    /// The neighbours' terms of (31) summed, per step (a buffer of `update`).
    sums: Vec<Vector3<f64>>,
    n_neighbours: usize,
    obstacles: Vec<Obstacle>,
    /// The obstacles the robot can reach within the horizon (see [`Reach`]); the others
    /// contribute exactly zero to every evaluation of this solve.
    active_obstacles: Vec<Obstacle>,
    /// The neighbour positions the robot can come within `R_coll` of, step by step:
    /// `active_neighbours[active_start[s]..active_start[s + 1]]` for `x(k+s+1|k)`.
    active_neighbours: Vec<Vector2<f64>>,
    active_start: Vec<usize>,
    /// The neighbours (inbox indices) not wholly out of reach, for the active sets, each with
    /// whether its plan arrived late.
    near_neighbours: Vec<(usize, bool)>,
    /// The positions of late plans in the active sets, with their step `s` (for `x(k+s+1|k)`).
    late_active: Vec<(usize, Vector2<f64>)>,
    /// See [`Problem::set_late_tail_reference`].
    late_tail_reference: bool,
    reach: Reach,
}

/// `J^o` (33) of one obstacle at `p`, with a square-root-free early out for discs: when
/// `‖p − centre‖²` exceeds `(R_o + R_obs)²` by a relative margin far above round-off, the
/// clearance exceeds `R_obs` and the term is exactly zero, as the full formula would give.
#[inline(always)]
fn obstacle_term(o: &Obstacle, p: &Vector2<f64>, k_obs: f64, r_obs: f64, smooth: f64) -> f64 {
    if let Obstacle::Circle { center, radius } = *o {
        let t = radius + r_obs;
        let d2 = (p.x - center[0]) * (p.x - center[0]) + (p.y - center[1]) * (p.y - center[1]);
        if d2 > t * t * (1.0 + 1e-9) {
            return 0.0;
        }
    }
    let c = o.clearance(p);
    if c <= r_obs {
        k_obs * depth(r_obs - c, smooth)
    } else {
        0.0
    }
}

/// A penalty's depth term: `δ` (the paper), or with `smooth = w > 0` its Huber smoothing,
/// `δ²/(2w)` below `w` and `δ − w/2` beyond, which has no kink where the penalty starts.
#[inline(always)]
fn depth(delta: f64, smooth: f64) -> f64 {
    if smooth <= 0.0 {
        delta
    } else if delta < smooth {
        delta * delta / (2.0 * smooth)
    } else {
        delta - 0.5 * smooth
    }
}

impl Problem {
    /// A problem for a robot with `model` and `settings`; buffers sized for the horizon.
    ///
    /// ## Errors
    /// [`DmpcError::InvalidSetting`] if the horizon is zero.
    pub fn new(model: RobotModel, settings: &DmpcSettings) -> Result<Self, DmpcError> {
        if settings.horizon == 0 {
            return Err(DmpcError::InvalidSetting {
                field: "dmpc.horizon",
                expected: "a positive number of steps",
            });
        }
        if !(settings.leader_gain.is_finite() && settings.leader_gain > 0.0) {
            return Err(DmpcError::InvalidSetting {
                field: "dmpc.leader_gain",
                expected: "a finite positive gain d_i",
            });
        }
        if !(settings.reference_relay_gain.is_finite() && settings.reference_relay_gain >= 0.0) {
            return Err(DmpcError::InvalidSetting {
                field: "dmpc.reference_relay_gain",
                expected: "a finite, non-negative gain d_f",
            });
        }
        if !(settings.safety_margin.is_finite() && settings.safety_margin >= 0.0) {
            return Err(DmpcError::InvalidSetting {
                field: "dmpc.safety_margin",
                expected: "a finite, non-negative distance in metres",
            });
        }
        let n = settings.horizon;
        Ok(Self {
            integrator: settings.integrator,
            horizon: n,
            q: Vector3::from(settings.q),
            r: Vector4::from(settings.r),
            k_coll: settings.k_coll,
            r_coll: settings.r_coll + settings.safety_margin,
            k_obs: settings.k_obs,
            r_obs: settings.r_obs + settings.safety_margin,
            terminal_weight: settings.terminal_weight,
            reference_preview: settings.reference_preview,
            leader_gain: settings.leader_gain,
            neighbour_heading: settings.neighbour_heading,
            relay_gain: settings.reference_relay_gain,
            smoothing: 0.0,
            rate_weight: 0.0,
            previous_torque: Torque::zeros(),
            anchored: false,
            x0: State::default(),
            desired: vec![Pose::zeros(); n],
            neighbour_positions: Vec::with_capacity(8 * n),
            sums: vec![Vector3::zeros(); n],
            n_neighbours: 0,
            obstacles: Vec::new(),
            active_obstacles: Vec::new(),
            active_neighbours: Vec::with_capacity(8 * n),
            active_start: vec![0; n + 1],
            near_neighbours: Vec::new(),
            late_active: Vec::new(),
            late_tail_reference: false,
            reach: Reach::new(&model, n),
            model,
        })
    }

    /// The prediction horizon `N_p`.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// Number of decision variables, `4·N_p`.
    pub fn dim(&self) -> usize {
        4 * self.horizon
    }

    /// The robot model used for prediction.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The prediction integrator.
    pub fn integrator(&self) -> Integrator {
        self.integrator
    }

    /// The measured initial state `x(k)` of the current solve.
    pub fn initial_state(&self) -> &State {
        &self.x0
    }

    /// The desired poses `x^d(k+s+1)`, `s = 0..N_p`, of the current solve.
    pub fn desired(&self) -> &[Pose] {
        &self.desired
    }

    /// Whether the desired states of the current solve carry the reference: the leader's own,
    /// or a relayed estimate.
    pub fn anchored(&self) -> bool {
        self.anchored
    }

    /// The smallest distance, less `R_coll` + margin, from the plan `u` to a position of a
    /// late neighbour plan at the same step; infinite when there is none within reach.
    pub fn late_clearance(&self, u: &[f64]) -> f64 {
        let Some(&(last, _)) = self.late_active.last() else {
            return f64::INFINITY;
        };
        let mut x = self.x0;
        let mut late = self.late_active.iter().peekable();
        let mut least = f64::INFINITY;
        for s in 0..=last {
            x = self
                .model
                .predict_saturated(&x, &self.torque(u, s), self.integrator);
            while let Some((_, q)) = late.next_if(|(t, _)| *t == s) {
                least = least.min((x.pose.xy() - q).norm() - self.r_coll);
            }
        }
        least
    }

    /// Past its end, a late plan's positions in the collision terms go on with the
    /// reference's motion (`true`, [`DmpcSettings::pso_late_tail_reference`]) or are held at its
    /// last one (`false`, a new problem's value).
    pub fn set_late_tail_reference(&mut self, on: bool) {
        self.late_tail_reference = on;
    }

    /// Smooths the kinks of the penalties (32)–(33) over a depth `width` (m), see
    /// [`DmpcSettings::pso_penalty_smoothing`]; `0`, a new problem's value, is the paper's.
    pub fn set_penalty_smoothing(&mut self, width: f64) {
        self.smoothing = width.max(0.0);
    }

    /// Adds the torque-rate term of weight `weight` ([`DmpcSettings::pso_rate_weight`]) anchored
    /// at the previous step's command `previous`; `0`, a new problem's value, is the paper's cost.
    pub fn set_rate_term(&mut self, weight: f64, previous: Torque) {
        self.rate_weight = weight.max(0.0);
        self.previous_torque = previous;
    }

    /// The rate term's weight and anchor (see [`Problem::set_rate_term`]).
    pub fn rate_term(&self) -> (f64, Torque) {
        (self.rate_weight, self.previous_torque)
    }

    /// Number of neighbour plans this step (collision-only copies included).
    pub fn neighbour_count(&self) -> usize {
        self.n_neighbours
    }

    /// Neighbour `j`'s assumed position at `k+s+1`.
    pub fn neighbour_position(&self, s: usize, j: usize) -> Vector2<f64> {
        self.neighbour_positions[s * self.n_neighbours + j]
    }

    /// The obstacles considered in this solve.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// The weights and radii of the cost (26).
    pub fn weights(&self) -> Weights {
        Weights {
            q: self.q,
            r: self.r,
            k_coll: self.k_coll,
            r_coll: self.r_coll,
            k_obs: self.k_obs,
            r_obs: self.r_obs,
            terminal: self.terminal_weight,
        }
    }

    /// Sets the problem for step `obs.step`: the initial state, the desired states (31) over the
    /// horizon and the neighbours' assumed positions, from the observation alone. A robot given
    /// the reference (the leader) weights it by `d_i` = [`DmpcSettings::leader_gain`]; a
    /// follower weights the relayed estimate fewest hops from the leader by `d_f` =
    /// [`DmpcSettings::reference_relay_gain`].
    ///
    /// A message that starts at an older step than `obs.step` (a delayed one) is read shifted by
    /// the difference, its last state held beyond its end. A message marked `collision_only` (a
    /// late plan as sent, kept beside its bent copy) enters the collision terms (32) alone. A
    /// robot that hears nobody and is not the leader has no information about where to be
    /// (`N_i + d_i = 0` in (31)); it then holds its current pose.
    pub fn update(&mut self, obs: &Observation<'_>) {
        let n = self.horizon;
        let ts = self.model.params().sample_time;
        self.x0 = *obs.state;
        self.obstacles.clear();
        self.obstacles.extend_from_slice(obs.obstacles);
        let h_i = Vector2::new(obs.offset[0], obs.offset[1]);
        let theta_i = obs.state.pose.z;

        let nn = obs.inbox.len();
        self.n_neighbours = nn;
        self.neighbour_positions.clear();
        self.neighbour_positions.resize(n * nn, Vector2::zeros());
        let relayed = if obs.reference.is_none() && self.relay_gain > 0.0 {
            best_reference(obs.inbox)
        } else {
            None
        };
        self.anchored = obs.reference.is_some() || relayed.is_some();
        self.reach
            .update(&self.x0.wheel_speeds, self.integrator, ts);
        let p0 = self.x0.pose.xy();
        // A neighbour all of whose positions lie farther than this gives no collision term.
        let beyond = self.r_coll + self.reach.distance[n] + REACH_MARGIN;
        self.near_neighbours.clear();
        // One message at a time (each read once, in cache), summed per step in inbox order.
        self.sums.clear();
        self.sums.resize(n, Vector3::zeros());
        let mut formation = 0;
        // Past its end a late plan's collision position at `x(k+s+1)` moves on with the
        // reference from the plan's last step (`late_tail_reference`), else it is held there.
        let reference_at = |step: u64| -> Option<Vector2<f64>> {
            match (obs.reference, relayed) {
                (Some(r), _) => {
                    let p = r.pose(obs.time + (step as f64 - obs.step as f64) * ts);
                    Some(Vector2::new(p.x, p.y))
                }
                (None, Some(m)) => m.reference_at_step(step).map(|r| Vector2::new(r[0], r[1])),
                (None, None) => None,
            }
        };
        let tail_shift = |msg: &AgentMessage, s: usize| -> Option<Vector2<f64>> {
            let end = msg.step + (msg.states.len() as u64).checked_sub(1)?;
            let at = obs.step + s as u64 + 1;
            if !self.late_tail_reference || at <= end {
                return None;
            }
            Some(reference_at(at)? - reference_at(end)?)
        };
        for (j, msg) in obs.inbox.iter().enumerate() {
            let h_j = Vector2::new(msg.offset[0], msg.offset[1]);
            let in_formation = !msg.collision_only;
            formation += usize::from(in_formation);
            let inside = msg.states_after(obs.step, n);
            let first_heading = match inside {
                Some(rows) => Some(rows[0][2]),
                None => msg.state_at(obs.step, 1).map(|f| f[2]),
            };
            let (mut lo, mut hi) = (
                Vector2::repeat(f64::INFINITY),
                Vector2::repeat(f64::NEG_INFINITY),
            );
            for s in 0..n {
                // Collisions are checked against the plan as sent, held at its end: a late
                // plan's tail is a guess, and held it keeps the neighbour where it planned to be.
                let (x, held) = match inside {
                    Some(rows) => (rows[s], rows[s]),
                    None => (
                        msg.state_at(obs.step, s + 1).unwrap_or([0.0; 7]),
                        msg.state_held_at(obs.step, s + 1).unwrap_or([0.0; 7]),
                    ),
                };
                let mut held = held;
                if let Some(d) = tail_shift(msg, s) {
                    held[0] += d.x;
                    held[1] += d.y;
                }
                let q = Vector2::new(held[0], held[1]);
                lo = lo.inf(&q);
                hi = hi.sup(&q);
                self.neighbour_positions[s * nn + j] = q;
                let p = Vector2::new(x[0], x[1]) + h_i - h_j;
                let theta_j = match self.neighbour_heading {
                    NeighbourHeading::Trajectory => x[2],
                    NeighbourHeading::Hold => first_heading.unwrap_or(x[2]),
                };
                if in_formation {
                    self.sums[s] += Vector3::new(p.x, p.y, wrap_angle(theta_j - theta_i));
                }
            }
            // The distance from p0 to the box of its positions bounds every one's from below
            // (exactly, in floating point too), and the reach grows with the step.
            let gap = (lo - p0).sup(&(p0 - hi)).sup(&Vector2::zeros()).norm();
            let out_of_reach = gap > beyond;
            if !out_of_reach {
                self.near_neighbours.push((j, msg.is_stale(obs.step)));
            }
        }
        for s in 0..n {
            let mut sum = self.sums[s];
            let mut count = formation as f64;
            if let Some(reference) = obs.reference {
                let t = if self.reference_preview {
                    obs.time + (s + 1) as f64 * ts
                } else {
                    obs.time
                };
                let r = reference.pose(t);
                let d = self.leader_gain;
                sum += d * Vector3::new(r.x + h_i.x, r.y + h_i.y, wrap_angle(r.z - theta_i));
                count += d;
            } else if let Some(r) = relayed.and_then(|m| m.reference_at(obs.step, s + 1)) {
                let d = self.relay_gain;
                sum += d * Vector3::new(r[0] + h_i.x, r[1] + h_i.y, wrap_angle(r[2] - theta_i));
                count += d;
            }
            self.desired[s] = if count > 0.0 {
                let m = sum / count;
                Pose::new(m.x, m.y, theta_i + m.z)
            } else {
                obs.state.pose
            };
        }
        self.update_active_sets();
    }

    /// The obstacles and neighbour positions within reach of this solve (see [`Reach`]).
    fn update_active_sets(&mut self) {
        let n = self.horizon;
        let p0 = self.x0.pose.xy();
        let far = |gap: f64, radius: f64, reach: f64| gap > radius + reach + REACH_MARGIN;
        let horizon_reach = self.reach.distance[n];
        self.active_obstacles.clear();
        for o in &self.obstacles {
            if !far(o.clearance(&p0), self.r_obs, horizon_reach) {
                self.active_obstacles.push(o.clone());
            }
        }
        self.active_neighbours.clear();
        self.late_active.clear();
        for s in 0..n {
            self.active_start[s] = self.active_neighbours.len();
            let reach = self.reach.distance[s + 1];
            let row = &self.neighbour_positions[s * self.n_neighbours..(s + 1) * self.n_neighbours];
            for &(j, late) in &self.near_neighbours {
                let q = row[j];
                if !far((q - p0).norm(), self.r_coll, reach) {
                    self.active_neighbours.push(q);
                    if late {
                        self.late_active.push((s, q));
                    }
                }
            }
        }
        self.active_start[n] = self.active_neighbours.len();
    }

    /// Rolls the prediction model (27) out from `x(k)` under `u` (saturated), writing
    /// `x(k+s|k)`, `s = 0..=N_p`, into `states` (length `N_p + 1`).
    pub fn rollout(&self, u: &[f64], states: &mut [State]) {
        let mut x = self.x0;
        states[0] = x;
        for s in 0..self.horizon {
            let torque = self.torque(u, s);
            x = self.model.predict_saturated(&x, &torque, self.integrator);
            states[s + 1] = x;
        }
    }

    /// The saturated torque `u(k+s|k)` from the flat decision vector.
    #[inline]
    pub fn torque(&self, u: &[f64], s: usize) -> Torque {
        let t = Torque::new(u[4 * s], u[4 * s + 1], u[4 * s + 2], u[4 * s + 3]);
        self.model.saturate(&t)
    }

    /// The cost (26) of the decision `u` (length `4·N_p`). Does not allocate.
    ///
    /// Bit-identical to `breakdown(u).total()`: the same terms summed in the same order, with
    /// the penalties of obstacles and neighbour positions out of reach for this solve (exactly
    /// zero, see the `Reach` notes in the source) skipped.
    #[inline]
    pub fn cost(&self, u: &[f64]) -> f64 {
        self.evaluate(u).total()
    }

    /// The cost (26) of `u`, term by term.
    pub fn breakdown(&self, u: &[f64]) -> CostBreakdown {
        self.evaluate(u)
    }

    #[inline(always)]
    fn evaluate(&self, u: &[f64]) -> CostBreakdown {
        let u = &u[..4 * self.horizon];
        self.evaluate_with(|s| self.torque(u, s))
    }

    /// The rollout and the sums of (26) for the torque sequence `torque_of(s)`, `s = 0..N_p`,
    /// each already in the torque box (the breakdown lives in registers).
    #[inline(always)]
    pub fn evaluate_with<F: Fn(usize) -> Torque>(&self, torque_of: F) -> CostBreakdown {
        let n = self.horizon;
        let (q, r) = (&self.q, &self.r);
        let mut c = CostBreakdown::default();
        let mut x = self.x0;
        for s in 0..n {
            let torque = torque_of(s);
            if s == 0 && self.rate_weight > 0.0 {
                c.rate = self.rate_weight * (torque - self.previous_torque).norm_squared();
            }
            x = self.model.predict_saturated(&x, &torque, self.integrator);
            let e = self.pose_error(&x.pose, s);
            let tracking = e.dot(&q.component_mul(&e));
            c.tracking += tracking;
            if s + 1 == n {
                c.terminal += self.terminal_weight * tracking;
            }
            c.control += torque.dot(&r.component_mul(&torque));
            let p = x.pose.xy();
            let near = &self.active_neighbours[self.active_start[s]..self.active_start[s + 1]];
            c.collision += self.collision_sum(near, &p);
            c.obstacle += self.obstacle_sum(&self.active_obstacles, &p);
        }
        c
    }

    /// `x − x^d(k+s+1)` with the heading wrapped.
    #[inline]
    pub fn pose_error(&self, pose: &Pose, s: usize) -> Vector3<f64> {
        pose_error(pose, &self.desired[s])
    }

    /// `Σ_j J^c` (32) at predicted position `p = p(k+s+1|k)`.
    pub fn collision_penalty(&self, p: &Vector2<f64>, s: usize) -> f64 {
        let row = &self.neighbour_positions[s * self.n_neighbours..(s + 1) * self.n_neighbours];
        self.collision_sum(row, p)
    }

    /// `Σ_l J^o` (33) at predicted position `p`.
    pub fn obstacle_penalty(&self, p: &Vector2<f64>) -> f64 {
        self.obstacle_sum(&self.obstacles, p)
    }

    /// `Σ_j J^c` (32) at `p` over the neighbour positions `points`.
    #[inline(always)]
    fn collision_sum(&self, points: &[Vector2<f64>], p: &Vector2<f64>) -> f64 {
        let r2 = self.r_coll * self.r_coll;
        let mut sum = 0.0;
        for q in points {
            let d2 = (p - q).norm_squared();
            if d2 <= r2 {
                sum += self.k_coll * depth(self.r_coll - d2.sqrt(), self.smoothing);
            }
        }
        sum
    }

    /// `Σ_l J^o` (33) at `p` over `obstacles`.
    #[inline(always)]
    fn obstacle_sum(&self, obstacles: &[Obstacle], p: &Vector2<f64>) -> f64 {
        let mut sum = 0.0;
        for o in obstacles {
            sum += obstacle_term(o, p, self.k_obs, self.r_obs, self.smoothing);
        }
        sum
    }
}

#[cfg(test)]
mod tests;
