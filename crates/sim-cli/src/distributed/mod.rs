//! Robots as separate processes over Zenoh (the `zenoh` feature; README, "Distribution").
//!
//! `run --transport zenoh` keeps the world in this process (the plants and their drives, the
//! radio that decides who hears whom, the record) and gives each robot's agent a process of its
//! own, `mwmr-sim agent`, that talks to the world over Zenoh and nothing else. Every step is
//! one synchronous round trip (`world.rs`): the world publishes each robot's sampled state with
//! the messages delivered to it, every agent answers with its drive command and its next
//! message, and the world advances the plants once it has every answer or the step's timeout
//! has passed. The agents run the library's own `RobotAgent`, the wire carries every `f64` bit
//! for bit (`wire.rs`), so a run over Zenoh that hits no timeout equals the in-memory run.
//!
//! - `session.rs`: explicit TCP endpoints, no scouting; the world listens, agents connect;
//! - `wire.rs`: the messages, their encoding, the key expressions, the scenario hash;
//! - `spawn.rs`: the agent processes and why none outlives the world;
//! - `world.rs`: the handshake and the step protocol ([`world::ZenohFleet`]);
//! - `agent.rs`: `mwmr-sim agent`;
//! - `bench.rs`: `mwmr-sim bench-zenoh` (docs/benchmarks.md, "Over Zenoh").

pub mod agent;
pub mod bench;
mod session;
mod spawn;
pub mod wire;
pub mod world;

use crate::transport::ZenohArgs;
use mwmr_dmpc::sim::run::RunRecord;
use mwmr_dmpc::sim::run::run_fleet;
use mwmr_dmpc::{ControllerKind, Preset, Scenario, SimError};
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Duration;
use world::{StartError, WorldOptions, ZenohFleet};

/// Why a run over Zenoh stopped early.
#[derive(Debug)]
pub enum ZenohRunError {
    /// The world could not start (exit 2 or 130).
    Start(StartError),
    /// The run failed or was interrupted.
    Run(SimError),
}

/// What the world saw of the transport, for the user.
#[derive(Clone, Debug)]
pub struct TransportReport {
    /// Where the agents connected.
    pub endpoint: String,
    /// Step round trips (µs), every step all robots answered.
    pub round_trips_us: Vec<f64>,
    /// Replies that came after their step's deadline.
    pub late_replies: u64,
}

/// The world's options from `run`'s.
pub fn world_options(
    args: &ZenohArgs,
    scenario_file: &Path,
    preset: Option<Preset>,
    controller: ControllerKind,
    seed: u64,
) -> Result<WorldOptions, StartError> {
    let exe = std::env::current_exe()
        .map_err(|e| StartError::Input(format!("finding this program to spawn agents: {e}")))?;
    Ok(WorldOptions {
        listen: args.listen.clone(),
        connect: args.connect.clone(),
        step_timeout: Duration::from_millis(args.step_timeout_ms),
        join_timeout: Duration::from_secs(args.join_timeout_s),
        external: args.external.clone(),
        scenario_file: scenario_file.to_path_buf(),
        preset,
        controller,
        seed,
        exe,
        echo: false,
    })
}

/// Runs `scenario` with one agent process per robot; the world's side runs here.
///
/// ## Errors
/// See [`ZenohRunError`].
pub fn run_over_zenoh(
    scenario: &Scenario,
    options: &WorldOptions,
    interrupted: &'static AtomicBool,
    on_step: &mut dyn FnMut(usize, usize) -> bool,
) -> Result<(RunRecord, TransportReport), ZenohRunError> {
    let mut fleet =
        ZenohFleet::start(scenario, options, interrupted).map_err(ZenohRunError::Start)?;
    let record = run_fleet(
        scenario,
        options.controller.as_str(),
        options.seed,
        &mut fleet,
        on_step,
    )
    .map_err(ZenohRunError::Run)?;
    let report = TransportReport {
        endpoint: fleet.endpoint().to_owned(),
        round_trips_us: fleet.round_trips_us().to_vec(),
        late_replies: fleet.late_replies(),
    };
    Ok((record, report))
}
