//! One robot as a DMPC agent (Algorithm 1): its controller, its plan, the setpoint it hands the
//! robot's drive loop, and the messages it sends.
//!
//! Per step `k` an agent
//! 1. solves its problem from an [`Observation`] (its own measured state and the messages of
//!    step `k − 1`) — [`Agent::step`];
//! 2. builds the message read by its neighbours at `k + 1` — [`Agent::outgoing`]: the assumed
//!    controls (24), `û(k+1+s|k+1) = u*(k+1+s|k)` for `s < N_p − 1` and the last one repeated,
//!    and the assumed states (25) rolled out with the nominal model from the plan's
//!    `x*(k+1|k)` under those controls (for PSO-DMPC these equal the plan's own predicted
//!    states `x*(k+1+s|k)`, with one extra model step at the end);
//! 3. hands `u*(k|k)` and `x*(k+1|k)` to the robot's drive loop ([`AgentOutput::command`]), the
//!    compensator (39)–(42), which runs on board at the plant's rate
//!    ([`crate::compensator::Compensator::begin`]).
//!
//! At `k = 0` there is no previous plan: [`Agent::initial_message`] announces `x(0)` with zero
//! controls and their prediction (Algorithm 1, line 2).

use crate::compensator::DriveCommand;
use crate::controller::{Controller, Observation, Plan, SolveStats};
use crate::messages::{AgentMessage, RobotId, SENSED_HOPS, best_reference};

use mwmr_model::{Integrator, RobotModel, State, Torque};
use std::time::Instant;

/// What an agent's step produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AgentOutput {
    /// The feed-forward torque `u*(k|k)` (saturated), before compensation.
    pub torque: Torque,
    /// The setpoint for the drive loop (compensator).
    pub command: DriveCommand,
    /// Wall time of the solve (µs). Not deterministic.
    pub solve_time_us: f64,
    /// What the solver reported.
    pub stats: SolveStats,
}

/// One robot: id, role, controller and plan buffers.
#[derive(Debug)]
pub struct Agent {
    id: RobotId,
    leader: bool,
    controller: Box<dyn Controller>,
    model: RobotModel,
    integrator: Integrator,
    horizon: usize,
    plan: Plan,
    offset: [f64; 2],
    last_state: State,
    last_sent: Option<AgentMessage>,
    /// Whether the messages relay the reference estimate.
    relay: bool,
    /// This step's reference estimate `x_r(k + 1 + s)`, `s = 0..=N_p`, for the next message.
    reference_estimate: Vec<[f64; 3]>,
    hops: u32,
}

impl Agent {
    /// An agent for robot `id` whose prediction model is `model` (with `integrator`) over
    /// `horizon` steps.
    pub fn new(
        id: RobotId,
        leader: bool,
        controller: Box<dyn Controller>,
        model: RobotModel,
        integrator: Integrator,
        horizon: usize,
    ) -> Self {
        Self {
            id,
            leader,
            controller,
            model,
            integrator,
            horizon: horizon.max(1),
            plan: Plan {
                controls: Vec::with_capacity(horizon),
                states: Vec::with_capacity(horizon + 1),
            },
            offset: [0.0; 2],
            last_state: State::default(),
            last_sent: None,
            relay: false,
            reference_estimate: Vec::with_capacity(horizon + 1),
            hops: 0,
        }
    }

    /// Turns relaying the reference estimate in the messages on or off
    /// ([`DmpcSettings::reference_relay_gain`](crate::DmpcSettings::reference_relay_gain) > 0).
    pub fn set_reference_relay(&mut self, on: bool) {
        self.relay = on;
    }

    /// The robot's id.
    pub fn id(&self) -> RobotId {
        self.id
    }

    /// Whether it is the leader (`d_i = 1`).
    pub fn is_leader(&self) -> bool {
        self.leader
    }

    /// The controller's name.
    pub fn controller_name(&self) -> &'static str {
        self.controller.name()
    }

    /// The plan of the last step.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// The last message built by [`outgoing`](Self::outgoing) or
    /// [`initial_message`](Self::initial_message).
    pub fn last_sent(&self) -> Option<&AgentMessage> {
        self.last_sent.as_ref()
    }

    /// Solves step `obs.step`.
    pub fn step(&mut self, obs: &Observation<'_>) -> AgentOutput {
        self.offset = obs.offset;
        self.last_state = *obs.state;
        if self.relay {
            self.estimate_reference(obs);
        }
        let start = Instant::now();
        let stats = self.controller.solve(obs, &mut self.plan);
        let solve_time_us = start.elapsed().as_secs_f64() * 1e6;
        AgentOutput {
            torque: self.model.saturate(&self.plan.first_control()),
            command: DriveCommand::from_plan(obs.state, &self.plan),
            solve_time_us,
            stats,
        }
    }

    /// The reference estimate for the next message: the leader's own samples, or the estimate
    /// of the neighbour fewest hops from the leader, one step on (never one made from sensing).
    fn estimate_reference(&mut self, obs: &Observation<'_>) {
        let ts = self.model.params().sample_time;
        self.reference_estimate.clear();
        if let Some(r) = obs.reference {
            for s in 0..=self.horizon {
                let p = r.pose(obs.time + (s + 1) as f64 * ts);
                self.reference_estimate.push([p.x, p.y, p.z]);
            }
            self.hops = 0;
        } else if let Some(m) = best_reference(obs.inbox).filter(|m| m.hops != SENSED_HOPS) {
            for s in 0..=self.horizon {
                self.reference_estimate
                    .extend(m.reference_at(obs.step, s + 1));
            }
            self.hops = m.hops.saturating_add(1);
        }
    }

    /// The message for step `next_step` (= current step + 1), from the last plan: (24)–(25).
    pub fn outgoing(&mut self, next_step: u64) -> AgentMessage {
        let n = self.horizon;
        let mut msg = self.last_sent.take().unwrap_or_default();
        msg.sender = self.id;
        msg.step = next_step;
        msg.offset = self.offset;
        msg.reference.clear();
        msg.reference.extend_from_slice(&self.reference_estimate);
        msg.hops = self.hops;
        msg.controls.clear();
        let plan = &self.plan;
        let last = plan.controls.last().copied().unwrap_or_else(Torque::zeros);
        for s in 0..n {
            let u = plan.controls.get(s + 1).copied().unwrap_or(last);
            msg.controls.push([u[0], u[1], u[2], u[3]]);
        }
        let mut x = match plan.states.get(1) {
            Some(x) => *x,
            None => self
                .model
                .predict(&self.last_state, &plan.first_control(), self.integrator),
        };
        msg.states.clear();
        msg.states.push(x.to_array());
        for u in msg.controls.iter().take(n) {
            x = self.model.predict(&x, &Torque::from(*u), self.integrator);
            msg.states.push(x.to_array());
        }
        self.last_sent = Some(msg.clone());
        msg
    }

    /// The announcement at `k = 0` (Algorithm 1, line 2): `û(s|0) = 0` and the states they
    /// predict from `x(0)`, with offset `offset` (the one in force at `t = 0`).
    pub fn initial_message(&mut self, state: &State, offset: [f64; 2]) -> AgentMessage {
        self.offset = offset;
        self.last_state = *state;
        let mut x = *state;
        let mut states = Vec::with_capacity(self.horizon + 1);
        states.push(x.to_array());
        for _ in 0..self.horizon {
            x = self.model.predict(&x, &Torque::zeros(), self.integrator);
            states.push(x.to_array());
        }
        let msg = AgentMessage {
            sender: self.id,
            step: 0,
            offset,
            controls: vec![[0.0; 4]; self.horizon],
            states,
            reference: Vec::new(),
            hops: 0,
            collision_only: false,
        };
        self.last_sent = Some(msg.clone());
        msg
    }
}
