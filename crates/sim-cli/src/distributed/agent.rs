//! `mwmr-sim agent`: one robot's controller as its own process.
//!
//! It holds what the robot would: the scenario file (settings, obstacles, formation offsets and,
//! for the leader only, the reference), its own sampled state and the messages it receives,
//! each step, from the world. It joins the world at `--connect`, checks that both run the same
//! scenario (a hash in the handshake), then answers every `Announce` and `Step` with a
//! [`RobotAgent`] until `Stop` or until the world goes.

use super::session::open_agent;
use super::wire::{
    FromAgent, PROTOCOL, StepInput, ToAgent, WORLD_ALIVE, agent_alive, decode, encode, from_agent,
    scenario_hash, to_agent,
};
use mwmr_dmpc::Scenario;
use mwmr_dmpc::compensator::DriveCommand;
use mwmr_dmpc::messages::{AgentMessage, RobotId};
use mwmr_dmpc::sim::fleet::{AgentInput, AgentReply, RobotAgent};
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::{Duration, Instant};
use zenoh::Wait;
use zenoh::sample::SampleKind;

/// Options of `mwmr-sim agent`.
#[derive(Debug, clap::Args)]
pub struct AgentArgs {
    /// The world's endpoint, tcp/HOST:PORT (repeat for several).
    #[arg(long, required = true)]
    connect: Vec<String>,
    /// The scenario file; the world checks that it loads to the same scenario as its own.
    #[arg(long)]
    scenario: PathBuf,
    /// The robot this agent controls (its `id` in the scenario).
    #[arg(long)]
    robot: RobotId,
    /// Give up when the world does not answer within this many seconds.
    #[arg(long, default_value_t = 30)]
    join_timeout_s: u64,
    /// Exit when standard input closes (set by the world for the agents it spawns, so that
    /// none outlives it).
    #[arg(long, hide = true)]
    exit_with_stdin: bool,
    /// Answer every step at once with a fixed reply, without solving (bench-zenoh's transport
    /// round trip).
    #[arg(long, hide = true)]
    echo: bool,
}

/// Why an agent stopped early, which decides its exit code.
#[derive(Debug)]
pub enum AgentFailure {
    /// Bad input, an unreachable world, a scenario the world disagrees with: exit 2.
    Input(String),
    /// The world went away mid-run: exit 1.
    WorldGone,
}

/// What the agent's zenoh callbacks hand its loop.
enum Event {
    Message(Vec<u8>),
    WorldGone,
}

/// Runs one agent until the world says `Stop` (Ok) or goes away.
///
/// ## Errors
/// See [`AgentFailure`].
pub fn run_agent(a: &AgentArgs) -> Result<(), AgentFailure> {
    let input = |m: String| AgentFailure::Input(format!("robot {}: {m}", a.robot));
    let mut scenario = Scenario::load(&a.scenario).map_err(|e| input(e.message))?;
    let Some(index) = scenario.robots.iter().position(|r| r.id == a.robot) else {
        let ids: Vec<String> = scenario.robots.iter().map(|r| r.id.to_string()).collect();
        return Err(input(format!(
            "{}: no robot with this id (the scenario has {})",
            a.scenario.display(),
            ids.join(", ")
        )));
    };
    if a.exit_with_stdin {
        // The world holds the other end; when it goes, so does this process.
        std::thread::spawn(|| {
            let _ = std::io::copy(&mut std::io::stdin(), &mut std::io::sink());
            std::process::exit(1);
        });
    }
    let timeout = Duration::from_secs(a.join_timeout_s.max(1));
    let session = open_agent(&a.connect, timeout).map_err(input)?;
    let (tx, rx) = mpsc::channel::<Event>();
    let tx_msg = tx.clone();
    let _inbox = session
        .declare_subscriber(to_agent(a.robot))
        .callback(move |s| {
            let _ = tx_msg.send(Event::Message(s.payload().to_bytes().into_owned()));
        })
        .wait()
        .map_err(|e| input(format!("subscribing: {e}")))?;
    let _world = session
        .liveliness()
        .declare_subscriber(WORLD_ALIVE)
        .callback(move |s| {
            if s.kind() == SampleKind::Delete {
                let _ = tx.send(Event::WorldGone);
            }
        })
        .wait()
        .map_err(|e| input(format!("watching the world: {e}")))?;
    let _alive = session
        .liveliness()
        .declare_token(agent_alive(a.robot))
        .wait()
        .map_err(|e| input(format!("declaring liveliness: {e}")))?;
    let out = session
        .declare_publisher(from_agent(a.robot))
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .express(true)
        .wait()
        .map_err(|e| input(format!("declaring the publisher: {e}")))?;
    let send = |m: &FromAgent| -> Result<(), AgentFailure> {
        let bytes = encode(m).map_err(input)?;
        out.put(bytes)
            .wait()
            .map_err(|e| input(format!("publishing: {e}")))
    };

    // Handshake: Hello until Welcome (the first may cross the world's subscription on the way).
    let whom = format!("{}:{}", host_name(), std::process::id());
    let hello = FromAgent::Hello {
        robot: a.robot,
        protocol: PROTOCOL,
        whom: whom.clone(),
    };
    let deadline = Instant::now() + timeout;
    let (controller, seed, preset, hash) = loop {
        send(&hello)?;
        match next(&rx, Duration::from_millis(300))? {
            Some(ToAgent::Welcome {
                whom: to,
                controller,
                seed,
                preset,
                scenario_hash,
            }) if to == whom => break (controller, seed, preset, scenario_hash),
            Some(ToAgent::Reject { whom: to, reason }) if to == whom => {
                return Err(input(reason));
            }
            Some(ToAgent::Stop) => return Ok(()),
            _ if Instant::now() >= deadline => {
                return Err(input(format!(
                    "the world at {} did not answer within {} s",
                    a.connect.join(", "),
                    timeout.as_secs()
                )));
            }
            _ => {}
        }
    };
    if let Some(p) = preset {
        p.apply(&mut scenario);
    }
    let ours = scenario_hash(&scenario);
    let failed = |reason: String| {
        let _ = send(&FromAgent::Failed {
            robot: a.robot,
            reason: reason.clone(),
        });
        input(reason)
    };
    if ours != hash {
        return Err(failed(format!(
            "{} loads to a different scenario from the world's (hash {ours}, the world's \
             {hash}): give the agent the world's scenario file",
            a.scenario.display()
        )));
    }
    let mut agent = if a.echo {
        None
    } else {
        Some(
            RobotAgent::for_robot(&scenario, index, controller, seed)
                .map_err(|e| failed(e.to_string()))?,
        )
    };
    send(&FromAgent::Ready {
        robot: a.robot,
        scenario_hash: ours,
    })?;

    let mut echo = AgentReply {
        command: DriveCommand::default(),
        message: AgentMessage::default(),
        solve_time_us: 0.0,
        fallback: false,
    };
    let mut unreachable_since: Option<Instant> = None;
    loop {
        let message = next(&rx, Duration::from_millis(250))?;
        if message.is_none() {
            // A client is not told of a peer's tokens when its link to that peer breaks (it
            // waits to reconnect), so also watch the link: two seconds with no world is gone.
            let info = session.info();
            let linked = info.peers_zid().wait().next().is_some()
                || info.routers_zid().wait().next().is_some();
            match (linked, unreachable_since) {
                (true, _) => unreachable_since = None,
                (false, None) => unreachable_since = Some(Instant::now()),
                (false, Some(t)) if t.elapsed() > Duration::from_secs(2) => {
                    return Err(AgentFailure::WorldGone);
                }
                (false, Some(_)) => {}
            }
            continue;
        }
        match message {
            Some(ToAgent::Announce { state }) => {
                let message = match &mut agent {
                    Some(agent) => agent.announce(&scenario, &state),
                    None => Default::default(),
                };
                send(&FromAgent::Announced {
                    robot: a.robot,
                    message,
                })?;
            }
            Some(ToAgent::Step(s)) => {
                let reply = match &mut agent {
                    Some(agent) => {
                        let inbox: Vec<&AgentMessage> = s.inbox.iter().collect();
                        agent.answer(&scenario, &as_input(&s, &inbox))
                    }
                    None => echo_reply(&mut echo, &s),
                };
                send(&FromAgent::Reply {
                    robot: a.robot,
                    step: s.step,
                    reply,
                })?;
            }
            Some(ToAgent::Stop) => return Ok(()),
            // A repeated Welcome answers a repeated Hello; a Reject now is for a duplicate.
            Some(ToAgent::Welcome { .. }) | None => {}
            Some(ToAgent::Reject { whom: to, reason }) if to == whom => {
                return Err(input(reason));
            }
            Some(ToAgent::Reject { .. }) => {}
        }
    }
}

/// The borrowed view the controller library reads (`inbox` lists `s.inbox`).
fn as_input<'a>(s: &'a StepInput, inbox: &'a [&'a AgentMessage]) -> AgentInput<'a> {
    AgentInput {
        step: s.step,
        state: &s.state,
        inbox,
        sensed: &s.sensed,
    }
}

/// bench-zenoh's agent: a reply the size of a real one (its message carries the first inbox
/// message's trajectories back), at once.
fn echo_reply(echo: &mut AgentReply, s: &StepInput) -> AgentReply {
    if let Some(m) = s.inbox.first() {
        echo.message.controls.clone_from(&m.controls);
        echo.message.states.clone_from(&m.states);
    }
    echo.message.step = s.step + 1;
    echo.clone()
}

/// The next message from the world within `wait` (`None` if none came).
fn next(rx: &mpsc::Receiver<Event>, wait: Duration) -> Result<Option<ToAgent>, AgentFailure> {
    match rx.recv_timeout(wait) {
        Ok(Event::Message(bytes)) => decode(&bytes).map(Some).map_err(AgentFailure::Input),
        Ok(Event::WorldGone) => Err(AgentFailure::WorldGone),
        Err(mpsc::RecvTimeoutError::Timeout) => Ok(None),
        Err(mpsc::RecvTimeoutError::Disconnected) => Err(AgentFailure::WorldGone),
    }
}

/// This machine's name, for the world's messages about an agent.
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|h| h.trim().to_owned())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "localhost".to_owned())
}
