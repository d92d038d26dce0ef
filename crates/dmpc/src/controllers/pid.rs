//! PID baseline (paper §4): `K_p = 15`, `K_i = 0.1`, `K_d = 0.3` on each robot's error to its
//! desired state (19), with an artificial potential field for collision and obstacle avoidance.
//!
//! The paper gives the three gains and nothing else. What the robot does with them here, from
//! the same information as a DMPC agent (its measured state, its offset, the neighbours'
//! messages, the obstacles and — the leader alone — the reference):
//!
//! 1. **Desired state** `x^d(k+1)` from (19)/(31): [`Problem::update`]'s desired pose at `s = 0`
//!    (neighbours' assumed states at `k+1` plus offsets, and for the leader the reference).
//! 2. **PID on the world-frame pose error** `e = x^d − x` (heading wrapped):
//!    `v = K_p e + K_i ∫e dt + K_d ė_f`, a world-frame velocity command `(ẋ, ẏ, θ̇)`, limited
//!    to [`PidSettings::max_speed`] and [`PidSettings::max_turn_rate`].
//!    * *Derivative filtering*: `ė_f` is the backward difference of `e` through a first-order
//!      low-pass with time constant [`PidSettings::derivative_time_constant`]
//!      (`ė_f ← ė_f + t_s/(τ_d + t_s)·((e − e_prev)/t_s − ė_f)`); it is reset (not differenced)
//!      at the first step and after a gap in the step index, so the start does not kick.
//!    * *Anti-windup*: conditional integration — an axis integrates only while neither the torque
//!      nor the velocity command was saturated at the previous step, or when integrating shrinks its integral; and every axis
//!      is clamped to `±`[`PidSettings::integral_limit`].
//! 3. **Potential field** added to `v` (Khatib's FIRAS gradient): every obstacle with clearance
//!    `ρ` (to its surface) below the influence distance `ρ₀` pushes along the outward normal with
//!    speed `η (1/ρ − 1/ρ₀)/ρ²`; every neighbour whose assumed position at `k+1` is closer than its
//!    own `ρ₀` pushes the same way along the line between centres. `ρ` is floored at 1 cm so the
//!    push stays finite (the torque limit bounds it anyway). Gains and ranges are
//!    [`PidSettings`] fields (our choice; the paper does not say how its PID avoids obstacles).
//! 4. **World → body → wheels**: `ẋ_b = T(θ)ᵀ v`, `q̇_cmd = J ẋ_b` (3).
//! 5. **Wheel-speed loop with model feed-forward**: the torque that takes the wheels from `q̇` to
//!    `q̇_cmd` in [`PidSettings::wheel_time_constant`] under the nominal (13):
//!    `u = M_n (q̇_cmd − q̇)/τ_w + H_n R_w² q̇ + f R_w sgn(q̇_cmd)`, then saturated to
//!    `[u_min, u_max]` (28).
//!
//! The plan repeats this torque over the horizon and rolls the prediction model out with it, so
//! neighbours receive a meaningful assumed trajectory (24)–(25).

use crate::controller::{Controller, Observation, Plan, SolveStats, SolveStatus};
use crate::error::DmpcError;
use crate::messages::RobotId;
use crate::problem::Problem;
use crate::settings::{DmpcSettings, PidPlan, PidSettings};
use mwmr_model::nalgebra::{Vector2, Vector3};
use mwmr_model::wrap_angle;
use mwmr_model::{RobotModel, State, Torque, WheelSpeeds, rotation};

/// Smallest distance used in the potential field (m), so the push stays finite.
const MIN_RANGE: f64 = 0.01;

/// FIRAS repulsion speed `η (1/ρ − 1/ρ₀)/ρ²` (0 beyond `ρ₀`).
fn firas(gain: f64, rho: f64, rho0: f64) -> f64 {
    if rho >= rho0 {
        return 0.0;
    }
    let r = rho.max(MIN_RANGE);
    gain * (1.0 / r - 1.0 / rho0) / (r * r)
}

/// The PID baseline controller of one robot (see the module docs).
///
/// ```
/// use mwmr_dmpc::{Controller, Observation, Plan, Reference, DmpcSettings};
/// use mwmr_dmpc::{PidController, PidSettings};
/// use mwmr_model::{RobotModel, RobotParams, State};
/// let model = RobotModel::new(RobotParams::default())?;
/// let mut pid = PidController::new(1, model, &DmpcSettings::default(), &PidSettings::default())?;
/// let reference = Reference::Line { start: [1.0, 0.0], velocity: [0.0, 0.0], heading: 0.0 };
/// let state = State::default();
/// let obs = Observation { id: 1, step: 0, time: 0.0, state: &state, offset: [0.0, 0.0],
///     reference: Some(&reference), inbox: &[], obstacles: &[] };
/// let mut plan = Plan::default();
/// pid.solve(&obs, &mut plan);
/// assert!(plan.controls[0].iter().all(|u| *u > 0.0)); // forward, towards x = 1
/// # Ok::<(), mwmr_dmpc::DmpcError>(())
/// ```
#[derive(Debug)]
pub struct PidController {
    id: RobotId,
    model: RobotModel,
    settings: PidSettings,
    problem: Problem,
    integral: Vector3<f64>,
    derivative: Vector3<f64>,
    previous_error: Vector3<f64>,
    previous_step: Option<u64>,
    saturated: bool,
}

impl PidController {
    /// A PID controller for robot `id`.
    ///
    /// ## Errors
    /// [`DmpcError::InvalidSetting`] for a bad [`PidSettings`] field or a zero horizon.
    pub fn new(
        id: RobotId,
        model: RobotModel,
        dmpc: &DmpcSettings,
        pid: &PidSettings,
    ) -> Result<Self, DmpcError> {
        pid.validate()?;
        let problem = Problem::new(model.clone(), dmpc)?;
        Ok(Self {
            id,
            model,
            settings: pid.clone(),
            problem,
            integral: Vector3::zeros(),
            derivative: Vector3::zeros(),
            previous_error: Vector3::zeros(),
            previous_step: None,
            saturated: false,
        })
    }

    /// The robot this controller drives.
    pub fn id(&self) -> RobotId {
        self.id
    }

    /// The current error integral `∫e dt` (world frame: m·s, m·s, rad·s).
    pub fn integral(&self) -> Vector3<f64> {
        self.integral
    }

    /// The potential-field velocity (world frame, m/s) at position `p`, from the obstacles and
    /// the neighbours' assumed positions at `k+1` in the current problem.
    fn repulsion(&self, p: &Vector2<f64>) -> Vector2<f64> {
        let s = &self.settings;
        let mut v = Vector2::zeros();
        for o in self.problem.obstacles() {
            let (c, n) = o.clearance_and_normal(p);
            v += n * firas(s.obstacle_gain, c, s.obstacle_influence);
        }
        for j in 0..self.problem.neighbour_count() {
            let d = p - self.problem.neighbour_position(0, j);
            let dist = d.norm();
            if dist < s.neighbour_influence {
                let n = if dist > 0.0 {
                    d / dist
                } else {
                    Vector2::new(1.0, 0.0)
                };
                v += n * firas(s.neighbour_gain, dist, s.neighbour_influence);
            }
        }
        v
    }

    /// The desired velocity at `k+1` (world frame, heading rate wrapped) from the desired
    /// states (31) of the current problem; zero with a one-step horizon.
    fn desired_velocity(&self, ts: f64) -> Vector3<f64> {
        match self.problem.desired() {
            [a, b, ..] => Vector3::new(
                (b.x - a.x) / ts,
                (b.y - a.y) / ts,
                wrap_angle(b.z - a.z) / ts,
            ),
            _ => Vector3::zeros(),
        }
    }

    /// The torque `u = M_n (q̇_cmd − q̇)/τ_w + H_n R_w² q̇ + f R_w sgn(q̇_cmd)` (unsaturated).
    fn wheel_loop(&self, q_dot: &WheelSpeeds, q_cmd: &WheelSpeeds) -> Torque {
        self.model
            .torque_towards(q_dot, q_cmd, self.settings.wheel_time_constant)
    }
}

impl Controller for PidController {
    fn name(&self) -> &'static str {
        "pid"
    }

    fn solve(&mut self, obs: &Observation<'_>, plan: &mut Plan) -> SolveStats {
        let ts = self.model.params().sample_time;
        let s = self.settings.clone();
        self.problem.update(obs);
        let x = *obs.state;
        let desired = self.problem.desired()[0];
        // With feed-forward the feed-forward term covers the step's travel, so the error is
        // taken to where the robot should be now, x^d(k+1) − v_ff t_s.
        let feedforward = if s.feedforward {
            self.desired_velocity(ts)
        } else {
            Vector3::zeros()
        };
        let e = Vector3::new(
            desired.x - feedforward.x * ts - x.pose.x,
            desired.y - feedforward.y * ts - x.pose.y,
            wrap_angle(desired.z - feedforward.z * ts - x.pose.z),
        );

        let consecutive = self
            .previous_step
            .is_some_and(|k| obs.step == k.wrapping_add(1));
        if consecutive {
            let raw = (e - self.previous_error) / ts;
            let alpha = ts / (s.derivative_time_constant + ts);
            self.derivative += (raw - self.derivative) * alpha;
            for a in 0..3 {
                // Conditional integration: hold the integral while saturated unless it unwinds.
                let step = e[a] * ts;
                if !(s.anti_windup && self.saturated) || step * self.integral[a] < 0.0 {
                    self.integral[a] =
                        (self.integral[a] + step).clamp(-s.integral_limit, s.integral_limit);
                }
            }
        } else {
            self.derivative = Vector3::zeros();
        }
        self.previous_error = e;
        self.previous_step = Some(obs.step);

        let mut v = feedforward + e * s.kp + self.integral * s.ki + self.derivative * s.kd;
        // Command limits: a clamped command counts as saturation for the anti-windup.
        let speed = v.xy().norm();
        let mut clamped = false;
        if speed > s.max_speed {
            let k = s.max_speed / speed;
            v.x *= k;
            v.y *= k;
            clamped = true;
        }
        if v.z.abs() > s.max_turn_rate {
            v.z = s.max_turn_rate.copysign(v.z);
            clamped = true;
        }
        let push = self.repulsion(&x.pose.xy());
        v.x += push.x;
        v.y += push.y;

        let body = rotation(x.pose.z).transpose() * v;
        let q_cmd = self.model.wheel_speeds_for_body_velocity(&body);
        let raw = self.wheel_loop(&x.wheel_speeds, &q_cmd);
        let u = self.model.saturate(&raw);
        // A NaN command counts as saturated so that it cannot wind the integral up either.
        self.saturated = clamped || (0..4).any(|w| raw[w].is_nan() || (raw[w] - u[w]).abs() > 0.0);
        let u = if u.iter().all(|c| c.is_finite()) {
            u
        } else {
            Torque::zeros()
        };

        let n = self.problem.horizon();
        plan.controls.clear();
        plan.states.clear();
        plan.states.push(x);
        let mut state: State = x;
        for step in 0..n {
            let torque = match s.plan {
                PidPlan::Torque => u,
                // The velocity command held: the wheel loop's torque from each predicted state.
                PidPlan::Velocity if step > 0 => {
                    let t = self
                        .model
                        .saturate(&self.wheel_loop(&state.wheel_speeds, &q_cmd));
                    if t.iter().all(|c| c.is_finite()) {
                        t
                    } else {
                        Torque::zeros()
                    }
                }
                PidPlan::Velocity => u,
            };
            plan.controls.push(torque);
            state = self
                .model
                .predict(&state, &torque, self.problem.integrator());
            plan.states.push(state);
        }
        SolveStats {
            status: SolveStatus::Converged,
            evaluations: 0,
            cost: f64::NAN,
        }
    }
}
