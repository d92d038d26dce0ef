//! The world's side of a run over Zenoh: [`ZenohFleet`], a [`Fleet`] whose robots are
//! `mwmr-sim agent` processes.
//!
//! The world listens, spawns the agents it has to (or waits for those started by hand), and
//! shakes hands with each: `Hello` → `Welcome` (controller, seed, preset, the scenario's hash) →
//! `Ready` (the agent's own hash, which must equal the world's). Then each step is one round
//! trip: the world publishes every robot's [`StepInput`] and waits for every reply until the
//! step's deadline (`--step-timeout-ms` after the inputs went out). A robot that has not
//! answered by then, or whose liveliness token has gone (its process died), has no reply for
//! that step: the run loop counts a lost message and holds its drive's torque. A reply that
//! comes after its deadline is dropped and counted as late.

use super::session::{free_loopback_endpoint, open_world};
use super::spawn::{AgentProcesses, describe};
use super::wire::{
    AGENTS_ALIVE, FROM_AGENTS, FromAgent, PROTOCOL, StepInput, ToAgent, WORLD_ALIVE, claimed_robot,
    decode, encode, id_of_key, scenario_hash, to_agent,
};
use mwmr_dmpc::messages::{AgentMessage, RobotId};
use mwmr_dmpc::sim::fleet::{AgentInput, AgentReply, Fleet};
use mwmr_dmpc::{ControllerKind, Preset, Scenario, SimError};
use mwmr_model::State;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use zenoh::Wait;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::sample::SampleKind;

/// How the world runs (the `run --transport zenoh` options).
#[derive(Clone, Debug)]
pub struct WorldOptions {
    /// Endpoints to listen on; none (and no `connect`): a free loopback port.
    pub listen: Vec<String>,
    /// Endpoints to connect to (a zenoh router, say).
    pub connect: Vec<String>,
    /// How long the world waits for a step's replies.
    pub step_timeout: Duration,
    /// How long the world waits for every agent to join.
    pub join_timeout: Duration,
    /// Robots whose agents are started by hand (not spawned).
    pub external: Vec<RobotId>,
    /// The scenario file the spawned agents load.
    pub scenario_file: PathBuf,
    /// The preset applied over it.
    pub preset: Option<Preset>,
    /// The controller of every robot.
    pub controller: ControllerKind,
    /// The run's seed.
    pub seed: u64,
    /// The `mwmr-sim` binary to spawn.
    pub exe: PathBuf,
    /// Spawn echo agents (no solve) for the transport benchmark.
    pub echo: bool,
}

/// Why the world could not start.
#[derive(Debug)]
pub enum StartError {
    /// Bad endpoints, an agent that disagrees or fails to start: exit 2.
    Input(String),
    /// Ctrl-C while waiting: exit 130.
    Interrupted,
}

enum Event {
    Message(Vec<u8>),
    Gone(RobotId),
}

/// A fleet of agent processes over Zenoh. Dropping it stops them (see `spawn.rs`).
pub struct ZenohFleet {
    ids: Vec<RobotId>,
    index: HashMap<RobotId, usize>,
    publishers: Vec<Publisher<'static>>,
    events: mpsc::Receiver<Event>,
    /// Whether robot `i`'s agent is gone (its token went or its process exited).
    gone: Vec<bool>,
    step_timeout: Duration,
    interrupted: &'static AtomicBool,
    round_trips_us: Vec<f64>,
    late: u64,
    processes: AgentProcesses,
    endpoint: String,
    _subscribers: (Subscriber<()>, Subscriber<()>),
    _token: zenoh::liveliness::LivelinessToken,
    session: zenoh::Session,
}

impl std::fmt::Debug for ZenohFleet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ZenohFleet")
            .field("robots", &self.ids)
            .field("endpoint", &self.endpoint)
            .finish_non_exhaustive()
    }
}

fn fail(e: impl std::fmt::Display) -> StartError {
    StartError::Input(e.to_string())
}

/// Where an agent on this machine reaches a world listening on `endpoint`.
fn local_endpoint(endpoint: &str) -> String {
    endpoint
        .replace("tcp/0.0.0.0:", "tcp/127.0.0.1:")
        .replace("tcp/[::]:", "tcp/[::1]:")
}

#[derive(Clone, Debug, PartialEq)]
enum Join {
    Waiting,
    Welcomed(String),
    Ready,
}

impl ZenohFleet {
    /// Opens the world's session, starts the agents and waits until every one is ready.
    ///
    /// ## Errors
    /// See [`StartError`]: every message names the robot or the endpoint.
    pub fn start(
        scenario: &Scenario,
        opts: &WorldOptions,
        interrupted: &'static AtomicBool,
    ) -> Result<Self, StartError> {
        let ids: Vec<RobotId> = scenario.robots.iter().map(|r| r.id).collect();
        for e in &opts.external {
            if !ids.contains(e) {
                return Err(fail(format!("--external {e}: no robot with this id")));
            }
        }
        let listen = if opts.listen.is_empty() && opts.connect.is_empty() {
            vec![free_loopback_endpoint().map_err(fail)?]
        } else {
            opts.listen.clone()
        };
        let session = open_world(&listen, &opts.connect).map_err(fail)?;
        let endpoint = listen
            .first()
            .or(opts.connect.first())
            .map(|e| local_endpoint(e))
            .unwrap_or_default();

        let (tx, events) = mpsc::channel();
        let tx_msg = tx.clone();
        let from = session
            .declare_subscriber(FROM_AGENTS)
            .callback(move |s| {
                let _ = tx_msg.send(Event::Message(s.payload().to_bytes().into_owned()));
            })
            .wait()
            .map_err(fail)?;
        let alive = session
            .liveliness()
            .declare_subscriber(AGENTS_ALIVE)
            .history(true)
            .callback(move |s| {
                if s.kind() == SampleKind::Delete
                    && let Some(id) = id_of_key(s.key_expr().as_str())
                {
                    let _ = tx.send(Event::Gone(id));
                }
            })
            .wait()
            .map_err(fail)?;
        let token = session
            .liveliness()
            .declare_token(WORLD_ALIVE)
            .wait()
            .map_err(fail)?;
        let mut publishers = Vec::with_capacity(ids.len());
        for &id in &ids {
            publishers.push(
                session
                    .declare_publisher(to_agent(id))
                    .congestion_control(zenoh::qos::CongestionControl::Block)
                    .express(true)
                    .wait()
                    .map_err(fail)?,
            );
        }
        let local: Vec<RobotId> = ids
            .iter()
            .copied()
            .filter(|id| !opts.external.contains(id))
            .collect();
        let extra: &[&str] = if opts.echo { &["--echo"] } else { &[] };
        let processes =
            AgentProcesses::spawn(&opts.exe, &opts.scenario_file, &endpoint, &local, extra)
                .map_err(fail)?;
        if !opts.external.is_empty() {
            let list: Vec<String> = opts.external.iter().map(|i| i.to_string()).collect();
            eprintln!(
                "waiting for the agents of robots {} (up to {} s); on their machines run\n  \
                 mwmr-sim agent --connect {} --scenario {} --robot ID",
                list.join(", "),
                opts.join_timeout.as_secs(),
                listen
                    .first()
                    .or(opts.connect.first())
                    .map_or("tcp/HOST:PORT", |e| e),
                opts.scenario_file.display()
            );
        }
        let index: HashMap<RobotId, usize> =
            ids.iter().enumerate().map(|(i, &id)| (id, i)).collect();
        let mut fleet = ZenohFleet {
            gone: vec![false; ids.len()],
            ids,
            index,
            publishers,
            events,
            step_timeout: opts.step_timeout,
            interrupted,
            round_trips_us: Vec::new(),
            late: 0,
            processes,
            endpoint,
            _subscribers: (from, alive),
            _token: token,
            session,
        };
        fleet.handshake(scenario, opts)?;
        eprintln!(
            "zenoh: {} agents joined at {}",
            fleet.ids.len(),
            fleet.endpoint
        );
        Ok(fleet)
    }

    /// Waits for every robot's `Ready`, answering `Hello`s on the way.
    fn handshake(&mut self, scenario: &Scenario, opts: &WorldOptions) -> Result<(), StartError> {
        let hash = scenario_hash(scenario);
        let welcome = |whom: String| ToAgent::Welcome {
            whom,
            controller: opts.controller,
            seed: opts.seed,
            preset: opts.preset,
            scenario_hash: hash.clone(),
        };
        let mut join = vec![Join::Waiting; self.ids.len()];
        let deadline = Instant::now() + opts.join_timeout;
        while join.iter().any(|j| *j != Join::Ready) {
            if self.interrupted.load(Ordering::SeqCst) {
                return Err(StartError::Interrupted);
            }
            if let Some((robot, status)) = self.processes.newly_exited().into_iter().next() {
                return Err(fail(format!(
                    "robot {robot}'s agent {} before joining (its error is above)",
                    describe(status)
                )));
            }
            if Instant::now() >= deadline {
                let missing: Vec<String> = self
                    .ids
                    .iter()
                    .zip(&join)
                    .filter(|(_, j)| **j != Join::Ready)
                    .map(|(id, _)| id.to_string())
                    .collect();
                return Err(fail(format!(
                    "the agents of robots {} did not join within {} s (--join-timeout-s)",
                    missing.join(", "),
                    opts.join_timeout.as_secs()
                )));
            }
            let Ok(event) = self.events.recv_timeout(Duration::from_millis(50)) else {
                continue;
            };
            let Event::Message(bytes) = event else {
                continue;
            };
            let Ok(message) = decode::<FromAgent>(&bytes) else {
                continue;
            };
            let robot = message.robot();
            let Some(&i) = self.index.get(&robot) else {
                if let FromAgent::Hello { whom, .. } = message {
                    let reason = format!("robot {robot} is not in the world's scenario");
                    let _ = self.put_to(robot, &ToAgent::Reject { whom, reason });
                }
                continue;
            };
            match message {
                FromAgent::Hello { protocol, whom, .. } => {
                    if protocol != PROTOCOL {
                        let reason = format!(
                            "robot {robot}'s agent ({whom}) speaks protocol {protocol}, the \
                             world {PROTOCOL}: run the same mwmr-sim version on both sides"
                        );
                        let reject = ToAgent::Reject {
                            whom,
                            reason: reason.clone(),
                        };
                        let _ = self.put(i, &reject);
                        return Err(fail(reason));
                    }
                    match &join[i] {
                        Join::Waiting => join[i] = Join::Welcomed(whom.clone()),
                        Join::Welcomed(w) if *w == whom => {}
                        _ => {
                            let reason =
                                format!("robot {robot} already has an agent; {whom} is a second");
                            let _ = self.put(i, &ToAgent::Reject { whom, reason });
                            continue;
                        }
                    }
                    self.put(i, &welcome(whom)).map_err(fail)?;
                }
                FromAgent::Ready { scenario_hash, .. } => {
                    if scenario_hash != hash {
                        let who = match &join[i] {
                            Join::Welcomed(w) => w.clone(),
                            _ => "?".to_owned(),
                        };
                        return Err(fail(format!(
                            "robot {robot}'s agent ({who}) loaded a different scenario (hash \
                             {scenario_hash}, the world's {hash}): start it with the world's \
                             file {}",
                            opts.scenario_file.display()
                        )));
                    }
                    join[i] = Join::Ready;
                }
                FromAgent::Failed { reason, .. } => {
                    return Err(fail(format!(
                        "robot {robot}'s agent could not start: {reason}"
                    )));
                }
                FromAgent::Announced { .. } | FromAgent::Reply { .. } => {}
            }
        }
        Ok(())
    }

    fn put(&self, i: usize, message: &ToAgent) -> Result<(), String> {
        let bytes = encode(message)?;
        self.publishers[i]
            .put(bytes)
            .wait()
            .map_err(|e| format!("publishing to robot {}: {e}", self.ids[i]))
    }

    fn put_to(&self, robot: RobotId, message: &ToAgent) -> Result<(), String> {
        let bytes = encode(message)?;
        self.session
            .put(to_agent(robot), bytes)
            .wait()
            .map_err(|e| format!("publishing to robot {robot}: {e}"))
    }

    /// The endpoint agents on this machine connect to.
    pub fn endpoint(&self) -> &str {
        &self.endpoint
    }

    /// Round trip of every step all robots answered (µs): the first input out to the last reply
    /// in.
    pub fn round_trips_us(&self) -> &[f64] {
        &self.round_trips_us
    }

    /// Replies that came after their step's deadline.
    pub fn late_replies(&self) -> u64 {
        self.late
    }

    /// Marks robots whose token or process has gone.
    fn note_exits(&mut self) {
        for (robot, _) in self.processes.newly_exited() {
            if let Some(&i) = self.index.get(&robot) {
                self.gone[i] = true;
            }
        }
    }

    /// Waits for one reply per `want[i]`, until `deadline`; `on` gets each in.
    fn collect(
        &mut self,
        want: &mut [bool],
        deadline: Instant,
        on: &mut dyn FnMut(usize, FromAgent) -> bool,
    ) -> Result<(), SimError> {
        loop {
            self.note_exits();
            for (w, g) in want.iter_mut().zip(&self.gone) {
                *w &= !*g;
            }
            if !want.iter().any(|w| *w) {
                return Ok(());
            }
            if self.interrupted.load(Ordering::SeqCst) {
                return Err(SimError::Interrupted);
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(());
            }
            let slice = (deadline - now).min(Duration::from_millis(50));
            match self.events.recv_timeout(slice) {
                Ok(Event::Gone(id)) => {
                    if let Some(&i) = self.index.get(&id) {
                        self.gone[i] = true;
                    }
                }
                Ok(Event::Message(bytes)) => {
                    let message =
                        decode::<FromAgent>(&bytes).map_err(|e| match claimed_robot(&bytes) {
                            Some(r) => transport(format!(
                                "robot {r}'s agent sent {e} (a non-finite number has no JSON \
                                 form: did its controller diverge?)"
                            )),
                            None => transport(e),
                        })?;
                    if let Some(&i) = self.index.get(&message.robot())
                        && want[i]
                        && on(i, message)
                    {
                        want[i] = false;
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(transport("the world's zenoh session closed"));
                }
            }
        }
    }
}

fn transport(e: impl std::fmt::Display) -> SimError {
    SimError::Transport(e.to_string())
}

impl Fleet for ZenohFleet {
    fn announce(&mut self, states: &[State]) -> Result<Vec<AgentMessage>, SimError> {
        for (i, state) in states.iter().enumerate() {
            self.put(i, &ToAgent::Announce { state: *state })
                .map_err(transport)?;
        }
        let mut messages: Vec<Option<AgentMessage>> = vec![None; states.len()];
        let mut want = vec![true; states.len()];
        let deadline = Instant::now() + self.step_timeout;
        self.collect(&mut want, deadline, &mut |i, m| match m {
            FromAgent::Announced { message, .. } => {
                messages[i] = Some(message);
                true
            }
            _ => false,
        })?;
        messages
            .into_iter()
            .zip(&self.ids)
            .map(|(m, id)| {
                m.ok_or_else(|| {
                    transport(format!(
                        "robot {id}'s agent did not announce its initial state within the step \
                         timeout"
                    ))
                })
            })
            .collect()
    }

    fn step(
        &mut self,
        inputs: &[Option<AgentInput<'_>>],
        replies: &mut [Option<AgentReply>],
    ) -> Result<(), SimError> {
        let started = Instant::now();
        let mut want = vec![false; inputs.len()];
        let mut step = 0;
        for (i, input) in inputs.iter().enumerate() {
            replies[i] = None;
            let Some(input) = input else { continue };
            step = input.step;
            if self.gone[i] {
                continue;
            }
            let message = ToAgent::Step(StepInput {
                step: input.step,
                state: *input.state,
                inbox: input.inbox.iter().map(|&m| m.clone()).collect(),
                sensed: input.sensed.to_vec(),
            });
            self.put(i, &message).map_err(transport)?;
            want[i] = true;
        }
        let deadline = started + self.step_timeout;
        let mut late = 0;
        self.collect(&mut want, deadline, &mut |i, m| match m {
            FromAgent::Reply { step: s, reply, .. } if s == step => {
                replies[i] = Some(reply);
                true
            }
            FromAgent::Reply { .. } => {
                late += 1;
                false
            }
            _ => false,
        })?;
        self.late += late;
        if replies
            .iter()
            .zip(inputs)
            .all(|(r, i)| r.is_some() || i.is_none())
        {
            self.round_trips_us
                .push(started.elapsed().as_secs_f64() * 1e6);
        }
        Ok(())
    }
}

impl Drop for ZenohFleet {
    fn drop(&mut self) {
        for i in 0..self.ids.len() {
            if !self.gone[i] {
                let _ = self.put(i, &ToAgent::Stop);
            }
        }
        self.processes.shutdown(Duration::from_secs(2));
    }
}
