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
//! `1/(N_i + 1)`); the default is 10 — see `docs/paper-map.md`, "Leader gain".

use crate::controller::Observation;
use crate::error::DmpcError;
use crate::obstacle::Obstacle;
use crate::settings::DmpcSettings;
use mwmr_model::{Integrator, Pose, RobotModel, State, Torque};
use nalgebra::{Vector2, Vector3, Vector4};
use std::f64::consts::PI;

/// Wraps an angle to `(−π, π]`.
pub fn wrap_angle(a: f64) -> f64 {
    let mut w = a % (2.0 * PI);
    if w > PI {
        w -= 2.0 * PI;
    } else if w <= -PI {
        w += 2.0 * PI;
    }
    w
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
}

impl CostBreakdown {
    /// The total cost (26).
    pub fn total(&self) -> f64 {
        self.tracking + self.control + self.collision + self.obstacle + self.terminal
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
    x0: State,
    /// `x^d(k+s+1)`, `s = 0..N_p`.
    desired: Vec<Pose>,
    /// `p̂_j(k+s+1|k)` at `[s * n_neighbours + j]`.
    neighbour_positions: Vec<Vector2<f64>>,
    n_neighbours: usize,
    obstacles: Vec<Obstacle>,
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
        let n = settings.horizon;
        Ok(Self {
            model,
            integrator: settings.integrator,
            horizon: n,
            q: Vector3::from(settings.q),
            r: Vector4::from(settings.r),
            k_coll: settings.k_coll,
            r_coll: settings.r_coll,
            k_obs: settings.k_obs,
            r_obs: settings.r_obs,
            terminal_weight: settings.terminal_weight,
            reference_preview: settings.reference_preview,
            leader_gain: settings.leader_gain,
            x0: State::default(),
            desired: vec![Pose::zeros(); n],
            neighbour_positions: Vec::with_capacity(8 * n),
            n_neighbours: 0,
            obstacles: Vec::new(),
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

    /// Number of neighbours heard this step.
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

    /// `(Q diagonal, R diagonal, K_coll, R_coll, K_obs, R_obs, terminal weight)`.
    pub fn weights(&self) -> (Vector3<f64>, Vector4<f64>, f64, f64, f64, f64, f64) {
        (
            self.q,
            self.r,
            self.k_coll,
            self.r_coll,
            self.k_obs,
            self.r_obs,
            self.terminal_weight,
        )
    }

    /// Sets the problem for step `obs.step`: the initial state, the desired states (31) over the
    /// horizon and the neighbours' assumed positions, from the observation alone. A robot given
    /// the reference (the leader) weights it by `d_i` = [`DmpcSettings::leader_gain`].
    ///
    /// A message that starts at an older step than `obs.step` (a delayed one) is read shifted by
    /// the difference, its last state held beyond its end. A robot that hears nobody and is not
    /// the leader has no information about where to be (`N_i + d_i = 0` in (31)); it then holds
    /// its current pose.
    pub fn update(&mut self, obs: &Observation<'_>) {
        let n = self.horizon;
        let ts = self.model.params().sample_time;
        self.x0 = *obs.state;
        self.obstacles.clear();
        self.obstacles.extend_from_slice(obs.obstacles);
        let h_i = Vector2::new(obs.offset[0], obs.offset[1]);
        let theta_i = obs.state.pose.z;

        self.n_neighbours = obs.inbox.len();
        self.neighbour_positions.clear();
        for s in 0..n {
            let mut sum = Vector3::zeros();
            let mut count = 0.0;
            for msg in obs.inbox {
                let idx = message_index(msg.step, obs.step, s + 1, msg.states.len());
                let x = msg.states.get(idx).copied().unwrap_or([0.0; 7]);
                self.neighbour_positions.push(Vector2::new(x[0], x[1]));
                let h_j = Vector2::new(msg.offset[0], msg.offset[1]);
                let p = Vector2::new(x[0], x[1]) + h_i - h_j;
                sum += Vector3::new(p.x, p.y, wrap_angle(x[2] - theta_i));
                count += 1.0;
            }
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
            }
            self.desired[s] = if count > 0.0 {
                let m = sum / count;
                Pose::new(m.x, m.y, theta_i + m.z)
            } else {
                obs.state.pose
            };
        }
    }

    /// Rolls the prediction model (27) out from `x(k)` under `u` (saturated), writing
    /// `x(k+s|k)`, `s = 0..=N_p`, into `states` (length `N_p + 1`).
    pub fn rollout(&self, u: &[f64], states: &mut [State]) {
        let mut x = self.x0;
        states[0] = x;
        for s in 0..self.horizon {
            let torque = self.torque(u, s);
            x = self.model.predict(&x, &torque, self.integrator);
            states[s + 1] = x;
        }
    }

    /// The saturated torque `u(k+s|k)` from the flat decision vector.
    pub fn torque(&self, u: &[f64], s: usize) -> Torque {
        let t = Torque::new(u[4 * s], u[4 * s + 1], u[4 * s + 2], u[4 * s + 3]);
        self.model.saturate(&t)
    }

    /// The cost (26) of the decision `u` (length `4·N_p`). Does not allocate.
    pub fn cost(&self, u: &[f64]) -> f64 {
        self.breakdown(u).total()
    }

    /// The cost (26) of `u`, term by term.
    pub fn breakdown(&self, u: &[f64]) -> CostBreakdown {
        let mut c = CostBreakdown::default();
        let mut x = self.x0;
        for s in 0..self.horizon {
            let torque = self.torque(u, s);
            x = self.model.predict(&x, &torque, self.integrator);
            let e = self.pose_error(&x.pose, s);
            let tracking = e.dot(&self.q.component_mul(&e));
            c.tracking += tracking;
            if s + 1 == self.horizon {
                c.terminal += self.terminal_weight * tracking;
            }
            c.control += torque.dot(&self.r.component_mul(&torque));
            let p = x.pose.xy();
            c.collision += self.collision_penalty(&p, s);
            c.obstacle += self.obstacle_penalty(&p);
        }
        c
    }

    /// `x − x^d(k+s+1)` with the heading wrapped.
    pub fn pose_error(&self, pose: &Pose, s: usize) -> Vector3<f64> {
        let d = &self.desired[s];
        Vector3::new(pose.x - d.x, pose.y - d.y, wrap_angle(pose.z - d.z))
    }

    /// `Σ_j J^c` (32) at predicted position `p = p(k+s+1|k)`.
    pub fn collision_penalty(&self, p: &Vector2<f64>, s: usize) -> f64 {
        let r2 = self.r_coll * self.r_coll;
        let row = &self.neighbour_positions[s * self.n_neighbours..(s + 1) * self.n_neighbours];
        let mut sum = 0.0;
        for q in row {
            let d2 = (p - q).norm_squared();
            if d2 <= r2 {
                sum += self.k_coll * (self.r_coll - d2.sqrt());
            }
        }
        sum
    }

    /// `Σ_l J^o` (33) at predicted position `p`.
    pub fn obstacle_penalty(&self, p: &Vector2<f64>) -> f64 {
        let mut sum = 0.0;
        for o in &self.obstacles {
            let c = o.clearance(p);
            if c <= self.r_obs {
                sum += self.k_obs * (self.r_obs - c);
            }
        }
        sum
    }
}

/// Index into a message's `states` for absolute step `now + s`, given that the message's
/// trajectory starts at step `msg_step`; clamped to the last state.
pub fn message_index(msg_step: u64, now: u64, s: usize, len: usize) -> usize {
    let lag = now.saturating_sub(msg_step) as usize;
    (lag + s).min(len.saturating_sub(1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::AgentMessage;
    use crate::reference::Reference;
    use approx::assert_relative_eq;
    use mwmr_model::RobotParams;

    fn problem() -> Problem {
        let model = RobotModel::new(RobotParams::default()).expect("paper parameters are valid");
        Problem::new(model, &DmpcSettings::default()).expect("default settings are valid")
    }

    #[test]
    fn wrap_angle_range() {
        assert_relative_eq!(wrap_angle(3.0 * PI), PI, epsilon = 1e-12);
        assert_relative_eq!(wrap_angle(-3.0 * PI), PI, epsilon = 1e-12);
        assert_relative_eq!(wrap_angle(0.5), 0.5, epsilon = 1e-15);
        assert_relative_eq!(wrap_angle(2.0 * PI + 0.1), 0.1, epsilon = 1e-12);
    }

    fn problem_with_leader_gain(d: f64) -> Problem {
        let model = RobotModel::new(RobotParams::default()).expect("paper parameters are valid");
        let settings = DmpcSettings {
            leader_gain: d,
            ..DmpcSettings::default()
        };
        Problem::new(model, &settings).expect("valid settings")
    }

    #[test]
    fn leader_gain_must_be_finite_and_positive() {
        let model = RobotModel::new(RobotParams::default()).expect("paper parameters are valid");
        for d in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let settings = DmpcSettings {
                leader_gain: d,
                ..DmpcSettings::default()
            };
            assert!(Problem::new(model.clone(), &settings).is_err(), "d = {d}");
        }
    }

    #[test]
    fn leader_gain_weights_the_reference_in_eq_31() {
        // A leader at rest with one neighbour 1 m east of its slot and the reference at its slot:
        // x^d = (x̂_j + h_i − h_j + d (x_r + h_i)) / (1 + d), i.e. 1/(1 + d) of the way east.
        let msg = AgentMessage {
            sender: 2,
            step: 0,
            offset: [0.0, 0.0],
            controls: vec![[0.0; 4]; 7],
            states: vec![[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]; 8],
        };
        let reference = Reference::Line {
            start: [0.0, 0.0],
            velocity: [0.0, 0.0],
            heading: 0.0,
        };
        let state = State::default();
        let obs = Observation {
            id: 1,
            step: 0,
            time: 0.0,
            state: &state,
            offset: [0.0, 0.0],
            reference: Some(&reference),
            inbox: std::slice::from_ref(&msg),
            obstacles: &[],
        };
        for d in [1.0, 10.0] {
            let mut p = problem_with_leader_gain(d);
            p.update(&obs);
            for s in 0..7 {
                assert_relative_eq!(
                    p.desired()[s],
                    Pose::new(1.0 / (1.0 + d), 0.0, 0.0),
                    epsilon = 1e-12
                );
            }
        }
    }

    #[test]
    fn desired_state_is_eq_31_average() {
        // A leader with the paper's d_i = 1 and one neighbour: x^d = ½ (x̂_j + h_i − h_j + x_r + h_i).
        let mut p = problem_with_leader_gain(1.0);
        let state = State::default();
        let msg = AgentMessage {
            sender: 2,
            step: 0,
            offset: [1.0, 0.0],
            controls: vec![[0.0; 4]; 7],
            states: (0..8)
                .map(|s| [s as f64, 2.0, 0.2, 0.0, 0.0, 0.0, 0.0])
                .collect(),
        };
        let reference = Reference::Line {
            start: [0.0, 0.0],
            velocity: [0.0, 0.0],
            heading: 0.0,
        };
        let obs = Observation {
            id: 1,
            step: 0,
            time: 0.0,
            state: &state,
            offset: [0.0, 1.0],
            reference: Some(&reference),
            inbox: std::slice::from_ref(&msg),
            obstacles: &[],
        };
        p.update(&obs);
        for s in 0..7 {
            let xj = (s + 1) as f64;
            let expect = Pose::new(0.5 * (xj - 1.0), 0.5 * (2.0 + 1.0 + 1.0), 0.1);
            assert_relative_eq!(p.desired()[s], expect, epsilon = 1e-12);
        }
    }

    #[test]
    fn zero_controls_at_desired_cost_only_terminal_free() {
        // A robot at rest exactly at its (held) desired pose with zero torque costs nothing.
        let mut p = problem();
        let state = State::default();
        let obs = Observation {
            id: 1,
            step: 0,
            time: 0.0,
            state: &state,
            offset: [0.0, 0.0],
            reference: None,
            inbox: &[],
            obstacles: &[],
        };
        p.update(&obs);
        let u = vec![0.0; p.dim()];
        assert_relative_eq!(p.cost(&u), 0.0, epsilon = 1e-12);
    }

    #[test]
    fn penalties_are_linear_inside_the_radius() {
        let mut p = problem();
        let state = State::default();
        let obstacle = Obstacle::Circle {
            center: [1.0, 0.0],
            radius: 0.8,
        };
        let obs = Observation {
            id: 1,
            step: 0,
            time: 0.0,
            state: &state,
            offset: [0.0, 0.0],
            reference: None,
            inbox: &[],
            obstacles: std::slice::from_ref(&obstacle),
        };
        p.update(&obs);
        // Clearance 0.2 < R_obs = 0.3: K_obs · 0.1.
        assert_relative_eq!(
            p.obstacle_penalty(&Vector2::new(0.0, 0.0)),
            1e7 * 0.1,
            epsilon = 1e-6
        );
        assert_relative_eq!(p.obstacle_penalty(&Vector2::new(-0.2, 0.0)), 0.0);
    }
}
