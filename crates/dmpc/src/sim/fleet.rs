//! The agents' side of the closed loop, and the boundary between them and the world.
//!
//! Each step the world ([`crate::sim::run`]) hands every robot's agent an [`AgentInput`]: its
//! own sampled state, the messages it holds, and the robots it senses within `R_det`. The agent
//! answers with an [`AgentReply`]: the setpoint of its drive loop and its message for the next
//! step. A [`Fleet`] is whatever carries those inputs and replies: [`MemoryFleet`] runs every
//! [`RobotAgent`] in this process (rayon across agents); a fleet of separate processes plugs in
//! through the same trait. A [`RobotAgent`] holds only what a robot would: the scenario's
//! settings, obstacles and formation, the reference if it leads, and what it is sent.

use crate::agent::Agent;
use crate::compensator::DriveCommand;
use crate::controller::{Controller, Observation, SolveStatus};
use crate::messages::{AgentMessage, RobotId, SENSED_HOPS, refill_inbox, refill_one};
use crate::obstacle::Obstacle;
use crate::settings::ControllerKind;
use crate::sim::error::SimError;
use crate::sim::run::build_controller;
use crate::sim::scenario::Scenario;
use mwmr_model::{RobotModel, State};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// What robot `i`'s agent is given at step `k`.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct AgentInput<'a> {
    /// The step `k`.
    pub step: u64,
    /// The robot's own sampled (measured) state `x_i(k)`.
    pub state: &'a State,
    /// The messages it holds (the freshest of each sender heard, sender order).
    pub inbox: &'a [&'a AgentMessage],
    /// The other robots within `R_det`, at their sensed positions, by index order.
    pub sensed: &'a [SensedRobot],
}

/// A robot sensed within `R_det`: where it is, with no plan.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensedRobot {
    /// Its id.
    pub id: RobotId,
    /// Its sensed position (m).
    pub position: [f64; 2],
}

/// An agent's answer to one step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentReply {
    /// The setpoint of the robot's drive loop for this period.
    pub command: DriveCommand,
    /// The message for step `k + 1`.
    pub message: AgentMessage,
    /// Wall time of the solve (µs). Not deterministic.
    pub solve_time_us: f64,
    /// Whether the solver fell back to the shifted previous plan.
    pub fallback: bool,
}

/// Carries the world's inputs to the agents and their replies back.
pub trait Fleet {
    /// The `k = 0` announcements (Algorithm 1, line 2) from the initial `states`, in robot order.
    ///
    /// ## Errors
    /// A transport that cannot reach its agents.
    fn announce(&mut self, states: &[State]) -> Result<Vec<AgentMessage>, SimError>;

    /// Robot `i` answers from `inputs[i]` into `replies[i]`. `inputs[i] = None`: the world sends
    /// it nothing (it has failed); `replies[i] = None`: it did not answer (the world holds its
    /// drive's torque and counts the step unanswered).
    ///
    /// ## Errors
    /// A transport that fails as a whole (a lone unanswered agent is a `None` reply, not an error).
    fn step(
        &mut self,
        inputs: &[Option<AgentInput<'_>>],
        replies: &mut [Option<AgentReply>],
    ) -> Result<(), SimError>;
}

/// One robot's agent with what it knows of the scenario.
#[derive(Debug)]
pub struct RobotAgent {
    agent: Agent,
    index: usize,
    leader: bool,
    sample_time: f64,
    /// The scenario's obstacles, then this step's sensed robots that sent no plan.
    obstacles: Vec<Obstacle>,
    /// Radius of the disc a sensed robot without a plan is avoided as: the robot pair's
    /// `R_coll` less the obstacle margin `R_obs` (so the obstacle safety condition is the robots').
    sensed_radius: f64,
    /// Whether stale messages are placed where their senders are sensed, and their copies.
    reanchor: bool,
    reanchor_velocity: bool,
    reanchored: Vec<AgentMessage>,
    /// Whether a follower without a relayed reference takes one from sensing while its messages
    /// are late, and the leaders' indices and ids (the estimate is taken towards their slots).
    sensed_reference: bool,
    leaders: Vec<(usize, RobotId)>,
    /// Whether the controller also avoids late plans as sent, and those copies (collisions only).
    as_sent: bool,
    as_sent_copies: Vec<AgentMessage>,
    /// The robots sensed at the previous step (their motion estimates the next), and the
    /// horizon's duration `N_p·t_s` (s).
    last_sensed: Vec<SensedRobot>,
    last_step: Option<u64>,
    horizon_time: f64,
    /// [`DmpcSettings::sensed_velocity_time`](crate::DmpcSettings::sensed_velocity_time), and
    /// the sensed robots' velocities this step and the last.
    velocity_time: f64,
    velocities: Vec<(RobotId, [f64; 2])>,
    last_velocities: Vec<(RobotId, [f64; 2])>,
}

impl RobotAgent {
    /// The agent of the robot at `index` in `scenario` with `controller`.
    ///
    /// ## Errors
    /// An index out of range or an invalid robot model.
    pub fn new(
        scenario: &Scenario,
        index: usize,
        controller: Box<dyn Controller>,
    ) -> Result<Self, SimError> {
        let spec = robot_spec(scenario, index)?;
        let model = RobotModel::new(scenario.robot.clone())?;
        let sample_time = model.params().sample_time;
        let as_sent = controller.avoids_late_plans_as_sent();
        let mut agent = Agent::new(
            spec.id,
            spec.leader,
            controller,
            model,
            scenario.dmpc.integrator,
            scenario.dmpc.horizon,
        );
        agent.set_reference_relay(scenario.dmpc.reference_relay_gain > 0.0);
        Ok(Self {
            agent,
            index,
            leader: spec.leader,
            sample_time,
            obstacles: scenario.obstacles.clone(),
            sensed_radius: (scenario.dmpc.r_coll - scenario.dmpc.r_obs).max(0.0),
            reanchor: scenario.dmpc.reanchor_stale_plans,
            reanchor_velocity: scenario.dmpc.reanchor_velocity,
            reanchored: Vec::new(),
            sensed_reference: scenario.dmpc.sensed_reference
                && scenario.dmpc.reference_relay_gain > 0.0
                && !spec.leader,
            leaders: (scenario.robots.iter().enumerate())
                .filter_map(|(i, r)| r.leader.then_some((i, r.id)))
                .collect(),
            as_sent,
            as_sent_copies: Vec::new(),
            last_sensed: Vec::new(),
            last_step: None,
            horizon_time: scenario.dmpc.horizon as f64 * sample_time,
            velocity_time: scenario.dmpc.sensed_velocity_time,
            velocities: Vec::new(),
            last_velocities: Vec::new(),
        })
    }

    /// The agent of the robot at `index` with a controller of `kind` seeded from the run `seed`.
    ///
    /// ## Errors
    /// As [`RobotAgent::new`], and the controller's setting errors.
    pub fn for_robot(
        scenario: &Scenario,
        index: usize,
        kind: ControllerKind,
        seed: u64,
    ) -> Result<Self, SimError> {
        let spec = robot_spec(scenario, index)?;
        let model = RobotModel::new(scenario.robot.clone())?;
        let controller = build_controller(kind, scenario, spec.id, model, seed)?;
        Self::new(scenario, index, controller)
    }

    /// The robot's id.
    pub fn id(&self) -> RobotId {
        self.agent.id()
    }

    /// The `k = 0` announcement from the initial `state`.
    pub fn announce(&mut self, scenario: &Scenario, state: &State) -> AgentMessage {
        let offset = scenario
            .formation
            .offset_at(self.index, 0.0)
            .unwrap_or([0.0; 2]);
        self.agent.initial_message(state, offset)
    }

    /// This step's velocity of each robot sensed now and at the previous step: from its last two
    /// sensed positions, smoothed with time constant `velocity_time` (0: as measured).
    fn estimate_velocities(&mut self, consecutive: bool, sensed: &[SensedRobot]) {
        std::mem::swap(&mut self.velocities, &mut self.last_velocities);
        self.velocities.clear();
        if !consecutive {
            return;
        }
        let a = self.sample_time / (self.velocity_time + self.sample_time);
        for s in sensed {
            let Some(raw) = sensed_velocity(&self.last_sensed, s, self.sample_time) else {
                continue;
            };
            let v = match velocity_of(&self.last_velocities, s.id) {
                Some(prev) if self.velocity_time > 0.0 => [
                    prev[0] + a * (raw[0] - prev[0]),
                    prev[1] + a * (raw[1] - prev[1]),
                ],
                _ => raw,
            };
            self.velocities.push((s.id, v));
        }
    }

    /// With late messages none of which carries a relayed reference (the relay has not reached
    /// this follower yet, or its neighbours timed out) and none from a leader (whose relay is
    /// next): the reference from sensing, on the copy of the neighbour nearest the leader's slot,
    /// marked [`SENSED_HOPS`]. It is the mean of the neighbours' sensed slots `p_j − h_j`, moving
    /// at the mean sensed velocity of those nearer the leader's slot than this robot's: motion
    /// spreads from the leader by sensing, one step per hop, where the relay takes the network's
    /// delay per hop.
    fn estimate_sensed_reference(
        &mut self,
        scenario: &Scenario,
        input: &AgentInput<'_>,
        offset: [f64; 2],
        time: f64,
    ) {
        let from_leader = |m: &AgentMessage| self.leaders.iter().any(|&(_, id)| id == m.sender);
        if (self.reanchored.iter()).any(|m| !m.reference.is_empty() || from_leader(m)) {
            return;
        }
        let formation = &scenario.formation;
        let to_leader = |h: [f64; 2]| {
            (self.leaders.iter())
                .filter_map(|&(l, _)| formation.offset_at(l, time))
                .map(|l| (h[0] - l[0]).hypot(h[1] - l[1]))
                .fold(f64::INFINITY, f64::min)
        };
        let own = to_leader(offset);
        let (mut slot, mut velocity) = ([0.0; 2], [0.0; 2]);
        let (mut slots, mut nearer) = (0.0, 0.0);
        let mut carrier: Option<(f64, usize)> = None;
        for (j, m) in self.reanchored.iter().enumerate() {
            let Some(s) = input.sensed.iter().find(|s| s.id == m.sender) else {
                continue;
            };
            slot[0] += s.position[0] - m.offset[0];
            slot[1] += s.position[1] - m.offset[1];
            slots += 1.0;
            let d = to_leader(m.offset);
            if d < own {
                let v = velocity_of(&self.velocities, m.sender).unwrap_or([0.0; 2]);
                velocity[0] += v[0];
                velocity[1] += v[1];
                nearer += 1.0;
                if carrier.is_none_or(|(best, _)| d < best) {
                    carrier = Some((d, j));
                }
            }
        }
        let Some((_, j)) = carrier else {
            return;
        };
        let (slot, velocity) = (
            [slot[0] / slots, slot[1] / slots],
            [velocity[0] / nearer, velocity[1] / nearer],
        );
        let m = &mut self.reanchored[j];
        let now = input.step;
        let heading = m.state_at(now, 0).map_or(input.state.pose.z, |x| x[2]);
        let dt = self.sample_time;
        let len = m.states.len();
        m.reference.clear();
        m.reference.extend((0..len).map(|i| {
            let t = ((m.step + i as u64) as f64 - now as f64) * dt;
            [
                slot[0] + velocity[0] * t,
                slot[1] + velocity[1] * t,
                heading,
            ]
        }));
        m.hops = SENSED_HOPS;
    }

    /// Solves step `input.step` and builds the next message.
    pub fn answer(&mut self, scenario: &Scenario, input: &AgentInput<'_>) -> AgentReply {
        let time = input.step as f64 * self.sample_time;
        let offset = scenario
            .formation
            .offset_at(self.index, time)
            .unwrap_or([0.0; 2]);
        // A robot it senses but holds no plan of (silent, crashed, or its messages lost) is
        // avoided as a disc covering where it goes over the horizon at its sensed velocity
        // (from its last two sensed positions; at rest when first sensed).
        self.obstacles.truncate(scenario.obstacles.len());
        let consecutive = self.last_step == input.step.checked_sub(1);
        // The sensed robots' velocities, if this step follows the last one it sensed at.
        self.estimate_velocities(consecutive, input.sensed);
        for s in input.sensed {
            if input.inbox.iter().any(|m| m.sender == s.id) {
                continue;
            }
            let [vx, vy] = velocity_of(&self.velocities, s.id).unwrap_or([0.0; 2]);
            let half = 0.5 * self.horizon_time;
            self.obstacles.push(Obstacle::Circle {
                center: [s.position[0] + vx * half, s.position[1] + vy * half],
                radius: self.sensed_radius + vx.hypot(vy) * half,
            });
        }
        // Only with stale messages (a faulty network): the re-anchored (and bent) copies, the
        // copies as sent that the controller also avoids, and their list.
        let reanchored: Vec<&AgentMessage>;
        let mut inbox = input.inbox;
        if self.reanchor && inbox.iter().any(|m| m.is_stale(input.step)) {
            refill_inbox(&mut self.reanchored, input.inbox.iter().copied());
            let mut copies = 0;
            for m in &mut self.reanchored {
                if let Some(s) = input.sensed.iter().find(|s| s.id == m.sender)
                    && m.is_stale(input.step)
                {
                    m.reanchor(input.step, s.position);
                    let velocity = velocity_of(&self.velocities, s.id);
                    if let Some(v) = velocity.filter(|_| self.reanchor_velocity) {
                        if self.as_sent {
                            refill_one(&mut self.as_sent_copies, copies, m);
                            self.as_sent_copies[copies].collision_only = true;
                            copies += 1;
                        }
                        m.rebend(input.step, v, self.sample_time);
                    }
                }
            }
            self.as_sent_copies.truncate(copies);
            if self.sensed_reference {
                self.estimate_sensed_reference(scenario, input, offset, time);
            }
            reanchored = self.reanchored.iter().chain(&self.as_sent_copies).collect();
            inbox = &reanchored;
        }
        self.last_sensed.clear();
        self.last_sensed.extend_from_slice(input.sensed);
        self.last_step = Some(input.step);
        let obs = Observation {
            id: self.agent.id(),
            step: input.step,
            time,
            state: input.state,
            offset,
            reference: if self.leader {
                scenario.reference.as_ref()
            } else {
                None
            },
            inbox,
            obstacles: &self.obstacles,
        };
        let out = self.agent.step(&obs);
        AgentReply {
            command: out.command,
            message: self.agent.outgoing(input.step + 1),
            solve_time_us: out.solve_time_us,
            fallback: out.stats.status == SolveStatus::Fallback,
        }
    }
}

/// The velocity estimated for robot `id`, if any.
fn velocity_of(list: &[(RobotId, [f64; 2])], id: RobotId) -> Option<[f64; 2]> {
    list.iter().find(|(j, _)| *j == id).map(|(_, v)| *v)
}

/// The velocity of sensed robot `s` from its position in `last` (sensed `dt` earlier), if it
/// was sensed then.
fn sensed_velocity(last: &[SensedRobot], s: &SensedRobot, dt: f64) -> Option<[f64; 2]> {
    let p = last.iter().find(|p| p.id == s.id)?;
    Some([
        (s.position[0] - p.position[0]) / dt,
        (s.position[1] - p.position[1]) / dt,
    ])
}

fn robot_spec(
    scenario: &Scenario,
    index: usize,
) -> Result<&crate::sim::scenario::RobotSpec, SimError> {
    scenario.robots.get(index).ok_or_else(|| {
        SimError::Scenario(crate::sim::scenario::ScenarioError::at_field(
            "robots",
            "an index within the scenario's robots",
        ))
    })
}

/// Every agent in this process, stepped in parallel (rayon); per-agent work reads only that
/// agent's data, so results do not depend on the thread count.
#[derive(Debug)]
pub struct MemoryFleet<'s> {
    scenario: &'s Scenario,
    agents: Vec<RobotAgent>,
}

impl<'s> MemoryFleet<'s> {
    /// A fleet of `agents`, in robot order.
    pub fn new(scenario: &'s Scenario, agents: Vec<RobotAgent>) -> Self {
        Self { scenario, agents }
    }
}

impl Fleet for MemoryFleet<'_> {
    fn announce(&mut self, states: &[State]) -> Result<Vec<AgentMessage>, SimError> {
        let scenario = self.scenario;
        Ok(self
            .agents
            .iter_mut()
            .zip(states)
            .map(|(a, s)| a.announce(scenario, s))
            .collect())
    }

    fn step(
        &mut self,
        inputs: &[Option<AgentInput<'_>>],
        replies: &mut [Option<AgentReply>],
    ) -> Result<(), SimError> {
        let scenario = self.scenario;
        self.agents
            .par_iter_mut()
            .zip(inputs.par_iter())
            .zip(replies.par_iter_mut())
            .for_each(|((agent, input), reply)| {
                *reply = input.as_ref().map(|i| agent.answer(scenario, i));
            });
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::run::build_controller;
    use crate::{ControllerKind, Scenario};
    use approx::assert_relative_eq;

    fn example1() -> Scenario {
        let text = include_str!("../../../../scenarios/example1.toml");
        Scenario::from_toml_str(text, "example1.toml").expect("valid")
    }

    fn agent_of(s: &Scenario, index: usize) -> RobotAgent {
        let model = RobotModel::new(s.robot.clone()).expect("valid");
        let c = build_controller(ControllerKind::Pid, s, 1, model, 1).expect("valid");
        RobotAgent::new(s, index, c).expect("valid")
    }

    fn agent(velocity_time: f64) -> RobotAgent {
        let mut s = example1();
        s.dmpc.sensed_velocity_time = velocity_time;
        agent_of(&s, 0)
    }

    #[test]
    fn before_the_relay_a_follower_takes_the_reference_from_the_robots_it_senses() {
        // Robot 4 (slot (−0.5, −0.5), √2 from the leader's (0.5, 0.5)) at step 3 holds the
        // k = 0 announcements of robots 2 (slot (−0.5, 0.5), 1 m from the leader's) and 3 (moved
        // to (−1.5, −0.5), farther). Sensed at steps 2 and 3, robot 2 moves at (1, 0.5) m/s and
        // robot 3 at (−2, 0); the leader stands.
        let mut s = example1();
        s.formation.offsets[2] = [-1.5, -0.5];
        let dt = mwmr_model::RobotParams::default().sample_time;
        let states: Vec<State> = (s.robots.iter())
            .map(|r| {
                State::from_array([r.position[0], r.position[1], r.heading, 0.0, 0.0, 0.0, 0.0])
            })
            .collect();
        let announced: Vec<AgentMessage> = [0, 1, 2]
            .map(|i| agent_of(&s, i).announce(&s, &states[i]))
            .into();
        let velocity = [[0.0, 0.0], [1.0, 0.5], [-2.0, 0.0]];
        let sensed_at = |k: f64| -> Vec<SensedRobot> {
            (0..3)
                .zip(velocity)
                .map(|(i, v)| SensedRobot {
                    id: s.robots[i].id,
                    position: [
                        s.robots[i].position[0] + v[0] * k * dt,
                        s.robots[i].position[1] + v[1] * k * dt,
                    ],
                })
                .collect()
        };
        let (before, now) = (sensed_at(2.0), sensed_at(3.0));
        let reply_with = |messages: &[AgentMessage], on: bool| {
            let mut s = s.clone();
            s.dmpc.sensed_reference = on;
            let mut a = agent_of(&s, 3);
            a.last_sensed = before.clone();
            a.last_step = Some(2);
            let inbox: Vec<&AgentMessage> = messages.iter().collect();
            let input = AgentInput {
                step: 3,
                state: &states[3],
                inbox: &inbox,
                sensed: &now,
            };
            let reply = a.answer(&s, &input);
            (a, reply)
        };
        let followers = &announced[1..];

        let (a, reply) = reply_with(followers, true);
        let carrier = (a.reanchored.iter())
            .find(|m| m.hops == SENSED_HOPS)
            .expect("an estimate from sensing");
        assert_eq!(
            carrier.sender, 2,
            "on the copy of the neighbour nearest the leader's slot"
        );
        let others = a.reanchored.iter().filter(|m| m.sender != 2);
        assert!(others.into_iter().all(|m| m.reference.is_empty()));
        // Now: the mean of the sensed slots p_j − h_j.
        let mut slot = [0.0; 2];
        for (p, m) in now[1..].iter().zip(followers) {
            slot[0] += (p.position[0] - m.offset[0]) / 2.0;
            slot[1] += (p.position[1] - m.offset[1]) / 2.0;
        }
        let r = carrier.reference_at_step(3).expect("covers now");
        assert_relative_eq!(r[0], slot[0], epsilon = 1e-12);
        assert_relative_eq!(r[1], slot[1], epsilon = 1e-12);
        // Moving at robot 2's velocity only: robot 3's slot is farther from the leader's.
        let later = carrier.reference_at_step(8).expect("covers step 8");
        assert_relative_eq!((later[0] - r[0]) / (5.0 * dt), 1.0, epsilon = 1e-9);
        assert_relative_eq!((later[1] - r[1]) / (5.0 * dt), 0.5, epsilon = 1e-9);
        // It is never forwarded: this robot has no reference to relay.
        assert!(reply.message.reference.is_empty());

        // A relayed estimate in any message it holds: none from sensing, and that one relayed.
        let mut relayed = followers.to_vec();
        relayed[1].reference = vec![[0.0, 0.0, 0.0]; relayed[1].states.len()];
        relayed[1].hops = 2;
        let (a, reply) = reply_with(&relayed, true);
        assert!(a.reanchored.iter().all(|m| m.hops != SENSED_HOPS));
        assert_eq!(reply.message.hops, 3);
        assert!(!reply.message.reference.is_empty());

        // Holding the leader's message (its relay is next), or turned off: none.
        for (messages, on) in [(&announced[..], true), (followers, false)] {
            let (a, _) = reply_with(messages, on);
            assert!(a.reanchored.iter().all(|m| m.reference.is_empty()));
        }
    }

    #[test]
    fn a_sensed_velocity_is_smoothed_over_its_time_constant() {
        // Robot 2 moves east at 1 m/s, sensed with ±1 cm of alternating error: one step apart
        // the positions give 1 ± 0.8 m/s (t_s = 0.025 s).
        let dt = mwmr_model::RobotParams::default().sample_time;
        let sensed = |k: u32| SensedRobot {
            id: 2,
            position: [
                f64::from(k) * dt + if k.is_multiple_of(2) { 0.01 } else { -0.01 },
                0.0,
            ],
        };
        for (tau, smooth) in [(0.0, false), (0.25, true)] {
            let mut a = agent(tau);
            a.last_sensed = vec![sensed(0)];
            let mut largest: f64 = 0.0;
            for k in 1..=80 {
                a.estimate_velocities(true, &[sensed(k)]);
                let v = velocity_of(&a.velocities, 2).expect("sensed twice");
                if k > 40 {
                    largest = largest.max((v[0] - 1.0).abs());
                }
                a.last_sensed = vec![sensed(k)];
            }
            // As measured the error is the noise's 0.8 m/s; smoothed it is under 0.1 m/s.
            let bound = if smooth { 0.1 } else { 0.79 };
            assert_eq!(largest < bound, smooth, "τ = {tau}: error up to {largest}");
        }
        // Not sensed at the previous step: no estimate.
        let mut a = agent(0.25);
        a.estimate_velocities(false, &[sensed(1)]);
        assert!(a.velocities.is_empty());
    }
}
