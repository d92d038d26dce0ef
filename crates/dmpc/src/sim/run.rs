//! The world's side of the closed loop: every robot's uncertain plant and drive loop, the radio
//! between the robots, and the record of the run. The agents are reached through a
//! [`Fleet`] ([`crate::sim::fleet`]).
//!
//! Step `k` (time `t_k = k·t_s`, `k = 0..N_t`, `N_t = round(duration / t_s)`):
//! 1. every robot measures its own true state `x_i(k)` and senses the robots within `R_det`;
//! 2. every agent answers from its own [`AgentInput`] — own state, the messages it holds, the
//!    robots it senses — with its drive's setpoint and its message for `k + 1`
//!    ([`RobotAgent::answer`]); nothing reads another robot's state;
//! 3. the medium delivers each message to the robots within `R_det` of the sender by the true
//!    positions at sending time ([`crate::neighbours`], [`crate::sim::network`]);
//! 4. every plant ([`mwmr_model::Plant`], one per robot, seeded from `(seed, robot index)`)
//!    advances over `t_s` in its sub-steps, with the drive loop, the compensator (39)–(42),
//!    computing the applied torque at its rate.
//!
//! Per-agent work reads only that agent's data and all randomness is seeded per (robot, step),
//! so the states are bit-identical for any rayon thread count or fleet. Only the timing fields
//! differ between runs.

use crate::compensator::Compensator;
use crate::controller::Controller;
use crate::controllers::pid::PidController;
use crate::controllers::pso::PsoDmpc;
use crate::controllers::sqp::SqpController;
use crate::error::DmpcError;
use crate::messages::{AgentMessage, RobotId};
use crate::neighbours::NeighbourGrid;
use crate::seed::plant_seed;
use crate::settings::ControllerKind;
use crate::sim::error::SimError;
use crate::sim::faults::{FailureEvent, FaultState, PoseFilter, failures_at, odometry_increment};
use crate::sim::fleet::{AgentInput, AgentReply, Fleet, MemoryFleet, RobotAgent, SensedRobot};
use crate::sim::metrics::{
    ControlStats, RmsAccumulator, Summary, TimingStats, consensus_error, consensus_stats,
};
use crate::sim::network::{MessageStats, Network};
use crate::sim::scenario::{RobotSpec, Scenario, ScenarioError};
use mwmr_model::{Plant, Pose, RobotModel, State, Torque, pose_error};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// Everything recorded in a run (shapes in the field docs; `M` robots, `N_t` steps).
#[derive(Clone, Debug, Serialize)]
pub struct RunRecord {
    /// The summary figures.
    pub summary: Summary,
    /// Robot ids in scenario order.
    pub robot_ids: Vec<RobotId>,
    /// Sample times `t_k` (s), `[N_t + 1]`.
    pub time: Vec<f64>,
    /// True states, `[N_t + 1][M]`.
    pub states: Vec<Vec<State>>,
    /// Applied torque (after compensation and saturation), averaged over the plant sub-steps of
    /// the period, `[N_t][M]` (N·m).
    pub torques: Vec<Vec<Torque>>,
    /// The tracking target `x_r(t_k) + h_i(t_k)`, `[N_t + 1][M]`.
    pub desired: Vec<Vec<Pose>>,
    /// The tracking error `x_i(t_k) − x^d_i(t_k)`, heading wrapped to `(−π, π]`
    /// ([`mwmr_model::pose_error`]), `[N_t + 1][M]`: what the RMS (52) sums.
    pub errors: Vec<Vec<Pose>>,
    /// World-frame velocities `(v_x, v_y, ω)` (m/s, rad/s) from the wheel speeds (1),
    /// `[N_t + 1][M]`.
    pub velocities: Vec<Vec<Vector3<f64>>>,
    /// Distance from each robot to its nearest neighbour within `R_det` (m; `+∞` with none),
    /// `[N_t + 1][M]`: memory linear in the number of robots.
    pub nearest: Vec<Vec<f64>>,
    /// Number of robot pairs closer than `R_coll` at each sample, `[N_t + 1]`.
    pub close_pairs: Vec<usize>,
    /// Smallest clearance to an obstacle surface (m; `+∞` without obstacles), `[N_t + 1][M]`.
    pub clearances: Vec<Vec<f64>>,
    /// Consensus error (53) (m²), `[N_t + 1]`.
    pub consensus_error: Vec<f64>,
    /// Solve wall time per agent-step (µs), `[N_t][M]`.
    pub solve_time_us: Vec<Vec<f64>>,
    /// Age in steps (since it was built) of the oldest message each robot read at each step: 1
    /// on the perfect network, 0 with none, `[N_t][M]`.
    pub message_age: Vec<Vec<u32>>,
}

/// Makes robot `index`'s controller from its spec and nominal model.
pub type ControllerFactory<'a> =
    dyn Fn(usize, &RobotSpec, RobotModel) -> Result<Box<dyn Controller>, DmpcError> + Sync + 'a;

/// The controller of kind `kind` for robot `id` of `scenario`, seeded from the run `seed`.
///
/// ## Errors
/// The controller's own setting errors.
pub fn build_controller(
    kind: ControllerKind,
    scenario: &Scenario,
    id: RobotId,
    model: RobotModel,
    seed: u64,
) -> Result<Box<dyn Controller>, DmpcError> {
    match kind {
        ControllerKind::Pso => Ok(Box::new(PsoDmpc::new(
            id,
            model,
            &scenario.dmpc,
            &scenario.pso,
            seed,
        )?)),
        ControllerKind::Pid => Ok(Box::new(PidController::new(
            id,
            model,
            &scenario.dmpc,
            &scenario.pid,
        )?)),
        ControllerKind::Sqp => Ok(Box::new(SqpController::new(
            id,
            model,
            &scenario.dmpc,
            &scenario.sqp,
            seed,
        )?)),
    }
}

/// Runs `scenario` with `controller` and `seed`, calling `on_step(steps done, total)` after
/// every step.
///
/// ## Errors
/// [`SimError::Interrupted`] when `on_step` returns false; [`SimError::Scenario`] for an invalid
/// scenario and [`SimError::Dmpc`] for settings a controller rejects (never a panic).
///
/// ```
/// use mwmr_dmpc::{RobotSpec, Scenario, ControllerKind, Formation, run};
/// use mwmr_dmpc::reference::Reference;
/// let scenario = Scenario {
///     duration: 0.1,
///     robots: vec![RobotSpec { id: 1, position: [0.0, 0.0], heading: 0.0, velocity: [0.0, 0.0],
///                              angular_velocity: 0.0, leader: true }],
///     formation: Formation { offsets: vec![[0.0, 0.0]], changes: vec![] },
///     reference: Some(Reference::Line { start: [0.0, 0.0], velocity: [0.2, 0.0], heading: 0.0 }),
///     ..Scenario::default()
/// };
/// let record = run(&scenario, ControllerKind::Pso, 1, &mut |_, _| true)?;
/// assert_eq!(record.summary.steps, 4);
/// assert_eq!(record.states.len(), 5);
/// # Ok::<(), mwmr_dmpc::SimError>(())
/// ```
pub fn run(
    scenario: &Scenario,
    controller: ControllerKind,
    seed: u64,
    on_step: &mut dyn FnMut(usize, usize) -> bool,
) -> Result<RunRecord, SimError> {
    let make = |_: usize, spec: &RobotSpec, model: RobotModel| {
        build_controller(controller, scenario, spec.id, model, seed)
    };
    run_with(scenario, controller.as_str(), seed, &make, on_step)
}

/// One robot on the world's side: its plant, its drive loop (the compensator), what it last
/// sent and what it holds.
struct Robot {
    id: RobotId,
    plant: Plant,
    drive: Compensator,
    fault: FaultState,
    state: State,
    /// The robot's measurement (or estimate) of `state` this step, and its pose error
    /// (`[sensing]`).
    sample: State,
    noise: [f64; 3],
    /// Its own pose filter (`sensing.pose_filter_time` > 0 with noise) and the true pose it last
    /// saw.
    filter: Option<PoseFilter>,
    last_pose: Pose,
    next: State,
    /// The senders it heard (indices), whose outboxes it reads: the perfect network.
    heard: Vec<usize>,
    /// What it holds through a faulty network (copies).
    inbox: Vec<AgentMessage>,
    outbox: Option<AgentMessage>,
    sensed: Vec<SensedRobot>,
    applied: Torque,
    solve_time_us: f64,
    fallback: bool,
}

/// As [`run`], with a caller-supplied controller per robot (`controller_name` goes into the
/// summary). Used by tests and by anyone bringing their own [`Controller`].
///
/// ## Errors
/// As [`run`], plus whatever `make` returns.
pub fn run_with(
    scenario: &Scenario,
    controller_name: &str,
    seed: u64,
    make: &ControllerFactory<'_>,
    on_step: &mut dyn FnMut(usize, usize) -> bool,
) -> Result<RunRecord, SimError> {
    // The one validation of the run; its warnings go into the summary.
    let warnings = scenario.validate()?;
    let model = RobotModel::new(scenario.robot.clone())?;
    let mut agents = Vec::with_capacity(scenario.robots.len());
    for (index, spec) in scenario.robots.iter().enumerate() {
        agents.push(RobotAgent::new(
            scenario,
            index,
            make(index, spec, model.clone())?,
        )?);
    }
    world_loop(
        scenario,
        warnings,
        controller_name,
        seed,
        &mut MemoryFleet::new(scenario, agents),
        on_step,
    )
}

/// The world's loop: the plants, their drive loops, the radio and the record, with the agents
/// reached through `fleet` (in this process or elsewhere).
///
/// ## Errors
/// As [`run`], plus the fleet's transport errors.
pub fn run_fleet(
    scenario: &Scenario,
    controller_name: &str,
    seed: u64,
    fleet: &mut dyn Fleet,
    on_step: &mut dyn FnMut(usize, usize) -> bool,
) -> Result<RunRecord, SimError> {
    let warnings = scenario.validate()?;
    world_loop(scenario, warnings, controller_name, seed, fleet, on_step)
}

fn world_loop(
    scenario: &Scenario,
    warnings: Vec<String>,
    controller_name: &str,
    seed: u64,
    fleet: &mut dyn Fleet,
    on_step: &mut dyn FnMut(usize, usize) -> bool,
) -> Result<RunRecord, SimError> {
    let wall = Instant::now();
    let model = RobotModel::new(scenario.robot.clone())?;
    let mut grid = NeighbourGrid::new(scenario.dmpc.detection_range)?;
    let reference = scenario
        .reference
        .as_ref()
        .ok_or_else(|| ScenarioError::at_field("reference", "a reference trajectory"))?;
    let t_s = model.params().sample_time;
    let steps = scenario.steps();
    let m = scenario.robots.len();
    let substeps = scenario.plant.substeps.max(1);
    let h = t_s / substeps as f64;

    let mut robots = Vec::with_capacity(m);
    for (index, spec) in scenario.robots.iter().enumerate() {
        let drive = Compensator::new(model.clone(), &scenario.compensator)?;
        let plant = Plant::new(model.clone(), &scenario.plant, plant_seed(seed, index))?;
        let world = Vector3::new(spec.velocity[0], spec.velocity[1], spec.angular_velocity);
        let state = State::new(
            Pose::new(spec.position[0], spec.position[1], spec.heading),
            model.wheel_speeds_for_world_velocity(spec.heading, &world),
        );
        robots.push(Robot {
            id: spec.id,
            plant,
            drive,
            fault: FaultState::default(),
            state,
            sample: state,
            noise: [0.0; 3],
            filter: (scenario.sensing.pose_filter_time > 0.0 && !scenario.sensing.is_exact())
                .then(|| PoseFilter::new(scenario.sensing.pose_filter_time, t_s)),
            last_pose: state.pose,
            next: state,
            heard: Vec::new(),
            inbox: Vec::new(),
            outbox: None,
            sensed: Vec::new(),
            applied: Torque::zeros(),
            solve_time_us: 0.0,
            fallback: false,
        });
    }

    let mut record = RunRecord {
        summary: Summary {
            scenario: scenario.name.clone(),
            controller: controller_name.to_string(),
            seed,
            robots: m,
            steps,
            rms: Default::default(),
            consensus_error: Default::default(),
            min_robot_distance: None,
            min_obstacle_clearance: None,
            safety_violations: 0,
            solver_fallbacks: 0,
            warnings,
            control: Default::default(),
            messages: MessageStats::default(),
            failures: Vec::new(),
            solve_time_us: TimingStats::default(),
            wall_time_s: 0.0,
        },
        robot_ids: scenario.robots.iter().map(|r| r.id).collect(),
        time: Vec::with_capacity(steps + 1),
        states: Vec::with_capacity(steps + 1),
        torques: Vec::with_capacity(steps),
        desired: Vec::with_capacity(steps + 1),
        errors: Vec::with_capacity(steps + 1),
        velocities: Vec::with_capacity(steps + 1),
        nearest: Vec::with_capacity(steps + 1),
        close_pairs: Vec::with_capacity(steps + 1),
        clearances: Vec::with_capacity(steps + 1),
        consensus_error: Vec::with_capacity(steps + 1),
        solve_time_us: Vec::with_capacity(steps),
        message_age: Vec::with_capacity(steps),
    };
    let mut rms = RmsAccumulator::default();
    let mut positions = vec![[0.0; 2]; m];
    // Each robot as the others sense it this sample.
    let mut sampled = vec![
        SensedRobot {
            id: 0,
            position: [0.0; 2]
        };
        m
    ];
    let mut offsets = vec![[0.0; 2]; m];
    let mut adjacency: Vec<Vec<usize>> = vec![Vec::new(); m];
    let mut replies: Vec<Option<AgentReply>> = vec![None; m];
    let (r_coll, r_obs) = (scenario.dmpc.r_coll, scenario.dmpc.r_obs);
    // The paper's network delivers everything at once; a faulty one goes through `Network`.
    let mut network = (!scenario.network.is_perfect())
        .then(|| Network::new(&scenario.network, &scenario.dmpc, m, seed));
    let mut perfect = MessageStats::default();
    let mut unanswered = 0;
    let index_of = |id: RobotId| scenario.robots.iter().position(|r| r.id == id);

    for k in 0..=steps {
        let t = k as f64 * t_s;
        // Sample k: true positions, each robot's measurement, the R_det graph, what each robot
        // senses, and the record.
        for (i, r) in robots.iter_mut().enumerate() {
            positions[i] = [r.state.pose.x, r.state.pose.y];
            offsets[i] = scenario.formation.offset_at(i, t).unwrap_or([0.0; 2]);
            r.sample = r.state;
            if !scenario.sensing.is_exact() {
                r.noise = scenario.sensing.error(seed, k as u64, i);
                r.sample.pose += Vector3::from(r.noise);
            }
            // The others sense the raw measurement; the robot itself may filter it.
            sampled[i] = SensedRobot {
                id: r.id,
                position: [r.sample.pose.x, r.sample.pose.y],
            };
            if let Some(filter) = r.filter.as_mut() {
                let increment = odometry_increment(&r.last_pose, &r.state.pose);
                r.sample.pose = filter.update(&increment, &r.sample.pose);
                r.noise = (r.sample.pose - r.state.pose).into();
            }
            r.last_pose = r.state.pose;
        }
        for (i, kind) in failures_at(&scenario.failures, index_of, k, t_s) {
            let f = &mut robots[i].fault;
            f.motors_off |= kind.motors_off();
            f.mute |= kind.mute();
            record.summary.failures.push(FailureEvent {
                robot: robots[i].id,
                step: k,
                time: t,
                kind: format!("{kind:?}").to_lowercase(),
            });
        }
        grid.rebuild(&positions);
        for_each_robot(&mut adjacency, |i, adj| {
            grid.neighbours_into(i, &positions, adj);
        });
        for_each_robot(&mut robots, |i, r| {
            r.sensed.clear();
            r.sensed.extend(adjacency[i].iter().map(|&j| sampled[j]));
        });
        record_sample(
            &mut record,
            &mut rms,
            scenario,
            &model,
            reference,
            &robots,
            &positions,
            &offsets,
            &adjacency,
            t,
            r_coll,
            r_obs,
        );
        // The k = 0 announcements are delivered by the positions x(0).
        if k == 0 {
            let states: Vec<State> = robots.iter().map(|r| r.state).collect();
            for (r, msg) in robots.iter_mut().zip(fleet.announce(&states)?) {
                r.outbox = Some(msg);
            }
            exchange(&mut robots, &adjacency, network.as_mut(), &mut perfect, 0);
        }
        if k == steps {
            break;
        }

        // Every inbox as one list of borrowed messages: the perfect network's point to the
        // senders' outboxes (nothing copied), a faulty one's to the copies it delivered.
        let faulty = network.is_some();
        let total = robots
            .iter()
            .map(|r| if faulty { r.inbox.len() } else { r.heard.len() })
            .sum();
        let mut held: Vec<&AgentMessage> = Vec::with_capacity(total);
        let mut spans = Vec::with_capacity(m);
        let outboxes: Vec<Option<&AgentMessage>> =
            robots.iter().map(|r| r.outbox.as_ref()).collect();
        for r in &robots {
            let start = held.len();
            if faulty {
                held.extend(r.inbox.iter());
            } else {
                held.extend(r.heard.iter().filter_map(|&j| outboxes[j]));
            }
            spans.push(start..held.len());
        }
        let inputs: Vec<Option<AgentInput<'_>>> = robots
            .iter()
            .zip(&spans)
            .map(|(r, span)| {
                (!r.fault.mute).then_some(AgentInput {
                    step: k as u64,
                    state: &r.sample,
                    inbox: &held[span.clone()],
                    sensed: &r.sensed,
                })
            })
            .collect();
        fleet.step(&inputs, &mut replies)?;
        drop(inputs);
        record.message_age.push(
            spans
                .iter()
                .map(|span| oldest_age(&held[span.clone()], k as u64))
                .collect(),
        );
        drop(held);
        drop(outboxes);
        for (r, reply) in robots.iter_mut().zip(&replies) {
            if reply.is_none() && !r.fault.mute {
                unanswered += 1;
                if !r.fault.unanswered {
                    r.fault.unanswered = true;
                    record.summary.failures.push(FailureEvent {
                        robot: r.id,
                        step: k,
                        time: t,
                        kind: String::from("unanswered"),
                    });
                }
            }
        }
        // The replies taken in (the old messages freed on the workers) and every plant advanced.
        robots
            .par_iter_mut()
            .zip(replies.par_iter_mut())
            .for_each(|(r, reply)| {
                match reply.take() {
                    Some(reply) => {
                        r.drive.begin(&r.sample, &reply.command);
                        r.outbox = Some(reply.message);
                        r.solve_time_us = reply.solve_time_us;
                        r.fallback = reply.fallback;
                    }
                    None => {
                        r.drive.hold();
                        r.outbox = None;
                        r.solve_time_us = 0.0;
                        r.fallback = false;
                    }
                }
                let mut x = r.state;
                let mut sum = Torque::zeros();
                for j in 0..substeps {
                    let u = if r.fault.motors_off {
                        Torque::zeros()
                    } else {
                        let mut measured = x;
                        measured.pose += Vector3::from(r.noise);
                        r.drive.torque(&measured, j as f64 / substeps as f64)
                    };
                    sum += u;
                    x = r.plant.advance(&x, &u, t + j as f64 * h, h);
                }
                r.applied = sum / substeps as f64;
                r.next = x;
            });
        // Messages sent at the end of step k, delivered by the positions x(k) (this sample's
        // graph), read at step k + 1.
        exchange(
            &mut robots,
            &adjacency,
            network.as_mut(),
            &mut perfect,
            k as u64 + 1,
        );

        record
            .torques
            .push(robots.iter().map(|r| r.applied).collect());
        record
            .solve_time_us
            .push(robots.iter().map(|r| r.solve_time_us).collect());
        record.summary.solver_fallbacks += robots.iter().filter(|r| r.fallback).count();
        if let Some(r) = robots
            .iter()
            .find(|r| !r.next.to_array().iter().all(|v| v.is_finite()))
        {
            return Err(SimError::Diverged {
                robot: r.id,
                step: k,
                time: t,
            });
        }
        for r in &mut robots {
            r.state = r.next;
        }
        if !on_step(k + 1, steps) {
            return Err(SimError::Interrupted);
        }
    }

    record.summary.rms = rms.rms();
    record.summary.consensus_error = consensus_stats(&record.consensus_error);
    record.summary.control = ControlStats::of(&record.torques, &record.states);
    record.summary.messages = network.map_or(perfect, |n| n.stats);
    record.summary.messages.unanswered = unanswered;
    let mut times: Vec<f64> = record.solve_time_us.iter().flatten().copied().collect();
    record.summary.solve_time_us = TimingStats::from_samples(&mut times);
    record.summary.wall_time_s = wall.elapsed().as_secs_f64();
    Ok(record)
}

/// Sends the outboxes (a robot that sent nothing has none) to the robots that hear them and
/// fills the inboxes read at step `now`: through `network` when it has faults, else at once
/// ([`deliver`], counted in `perfect`).
fn exchange(
    robots: &mut [Robot],
    adjacency: &[Vec<usize>],
    network: Option<&mut Network>,
    perfect: &mut MessageStats,
    now: u64,
) {
    match network {
        Some(net) => {
            let outboxes: Vec<Option<AgentMessage>> =
                robots.iter_mut().map(|r| r.outbox.take()).collect();
            let refs: Vec<Option<&AgentMessage>> = outboxes.iter().map(Option::as_ref).collect();
            let mut inboxes: Vec<&mut Vec<AgentMessage>> =
                robots.iter_mut().map(|r| &mut r.inbox).collect();
            net.exchange(now, &refs, adjacency, &mut inboxes);
            for (r, out) in robots.iter_mut().zip(outboxes) {
                r.outbox = out;
            }
        }
        None => {
            let n = deliver(robots, adjacency);
            perfect.sent += n;
            perfect.delivered += n;
            if n > 0 {
                perfect.max_age_steps = 1;
            }
        }
    }
}

/// The age in steps of the oldest message in `inbox` read at step `now` (0 for none).
fn oldest_age(inbox: &[&AgentMessage], now: u64) -> u32 {
    inbox
        .iter()
        .map(|m| (now + 1).saturating_sub(m.step).min(u64::from(u32::MAX)) as u32)
        .max()
        .unwrap_or(0)
}

/// Makes every robot hear its neighbours that sent something (in index order), read from
/// their outboxes at the next step; returns the number of transmissions.
fn deliver(robots: &mut [Robot], adjacency: &[Vec<usize>]) -> u64 {
    let sent: Vec<bool> = robots.iter().map(|r| r.outbox.is_some()).collect();
    for_each_robot(robots, |i, r| {
        r.heard.clear();
        r.heard
            .extend(adjacency[i].iter().copied().filter(|&j| sent[j]));
    });
    robots.iter().map(|r| r.heard.len() as u64).sum()
}

/// Fleets this large share the run loop's per-robot work (neighbour queries, sensing, the
/// record's distances) among the workers; below it a dispatch costs more than the work.
const PARALLEL_FROM: usize = 128;

/// `f(i, &mut items[i])` for every item: on the pool for a fleet of [`PARALLEL_FROM`] or more.
fn for_each_robot<T: Send>(items: &mut [T], f: impl Fn(usize, &mut T) + Sync) {
    if items.len() >= PARALLEL_FROM {
        items.par_iter_mut().enumerate().for_each(|(i, x)| f(i, x));
    } else {
        items.iter_mut().enumerate().for_each(|(i, x)| f(i, x));
    }
}

#[allow(clippy::too_many_arguments)]
fn record_sample(
    record: &mut RunRecord,
    rms: &mut RmsAccumulator,
    scenario: &Scenario,
    model: &RobotModel,
    reference: &crate::reference::Reference,
    robots: &[Robot],
    positions: &[[f64; 2]],
    offsets: &[[f64; 2]],
    adjacency: &[Vec<usize>],
    t: f64,
    r_coll: f64,
    r_obs: f64,
) {
    let r = reference.pose(t);
    let mut desired = Vec::with_capacity(robots.len());
    let mut errors = Vec::with_capacity(robots.len());
    let mut clearances = Vec::with_capacity(robots.len());
    for (i, robot) in robots.iter().enumerate() {
        let d = Pose::new(r.x + offsets[i][0], r.y + offsets[i][1], r.z);
        let e = pose_error(&robot.state.pose, &d);
        // A failed robot no longer tracks anything, nor answers for where it drifts.
        let in_service = !robot.fault.failed();
        if in_service {
            rms.add([e.x, e.y, e.z]);
        }
        desired.push(d);
        errors.push(e);
        let p = nalgebra::Vector2::new(positions[i][0], positions[i][1]);
        let mut min_c = f64::INFINITY;
        for o in &scenario.obstacles {
            let c = o.clearance(&p);
            if c < r_obs && in_service {
                record.summary.safety_violations += 1;
            }
            min_c = min_c.min(c);
        }
        if !scenario.obstacles.is_empty() {
            let best = record
                .summary
                .min_obstacle_clearance
                .map_or(min_c, |v| v.min(min_c));
            record.summary.min_obstacle_clearance = Some(best);
        }
        clearances.push(min_c);
    }
    // Per robot, its nearest neighbour and its pairs within R_coll (validation keeps R_coll
    // below R_det), each pair counted once (i < j).
    let mut pairs = vec![(f64::INFINITY, 0); robots.len()];
    for_each_robot(&mut pairs, |i, (nearest, close)| {
        for &j in &adjacency[i] {
            let d = ((positions[i][0] - positions[j][0]).powi(2)
                + (positions[i][1] - positions[j][1]).powi(2))
            .sqrt();
            *nearest = nearest.min(d);
            if i < j && d < r_coll && !(robots[i].fault.failed() && robots[j].fault.failed()) {
                *close += 1;
            }
        }
    });
    let nearest: Vec<f64> = pairs.iter().map(|p| p.0).collect();
    let close = pairs.iter().map(|p| p.1).sum();
    record.summary.safety_violations += close;
    if let Some(d) = nearest
        .iter()
        .copied()
        .reduce(f64::min)
        .filter(|d| d.is_finite())
    {
        let best = record.summary.min_robot_distance.map_or(d, |v| v.min(d));
        record.summary.min_robot_distance = Some(best);
    }
    record.time.push(t);
    record.states.push(robots.iter().map(|r| r.state).collect());
    record.desired.push(desired);
    record.errors.push(errors);
    record.velocities.push(
        robots
            .iter()
            .map(|r| model.world_velocity(r.state.pose.z, &r.state.wheel_speeds))
            .collect(),
    );
    record.clearances.push(clearances);
    record.nearest.push(nearest);
    record.close_pairs.push(close);
    record
        .consensus_error
        .push(consensus_error(positions, offsets, |i| {
            adjacency[i].as_slice()
        }));
}
