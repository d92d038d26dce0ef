//! `mwmr-sim bench-zenoh`: what Zenoh costs (docs/benchmarks.md, "Over Zenoh").
//!
//! 1. The step round trip on loopback for 4, 16 and 64 agent processes: echo agents (the real
//!    `mwmr-sim agent` and its wire, without the solve) on generated grids, each sent its state,
//!    a message from every robot within `R_det` and what it senses, each answering with a
//!    message of a real one's size. The round trip is the time from the world's first put to
//!    its last reply: the transport's share of a step.
//! 2. Example 1's real-time factor (simulated over wall-clock seconds) in memory and over Zenoh,
//!    and whether the two summaries agree (timings aside).

use super::world::{StartError, WorldOptions, ZenohFleet};
use super::{ZenohRunError, run_over_zenoh};
use clap::Args;
use mwmr_dmpc::messages::AgentMessage;
use mwmr_dmpc::sim::fleet::{AgentInput, Fleet, SensedRobot};
use mwmr_dmpc::sim::generate::{FormationShape, GenerateOptions, generate, to_compact_toml};
use mwmr_dmpc::sim::metrics::TimingStats;
use mwmr_dmpc::sim::run::run;
use mwmr_dmpc::{ControllerKind, Scenario};
use mwmr_model::{Pose, State, WheelSpeeds};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

/// Options of `mwmr-sim bench-zenoh`.
#[derive(Debug, Args)]
pub struct BenchZenohArgs {
    /// Numbers of agent processes (comma-separated).
    #[arg(long, value_delimiter = ',', default_values_t = [4usize, 16, 64])]
    agents: Vec<usize>,
    /// Steps timed per size (after 10 not timed).
    #[arg(long, default_value_t = 300)]
    steps: usize,
    /// The scenario of the real-time factor (default: the paper's Example 1).
    #[arg(long, default_value = "scenarios/example1.toml")]
    example: PathBuf,
    /// Its controller.
    #[arg(long, default_value = "pso")]
    controller: ControllerKind,
    /// Skip the real-time factor.
    #[arg(long)]
    no_example: bool,
}

/// Runs the benchmark and prints its two tables.
///
/// ## Errors
/// A message for the user (exit 2).
pub fn bench_zenoh(a: &BenchZenohArgs, interrupted: &'static AtomicBool) -> Result<(), String> {
    let exe = std::env::current_exe().map_err(|e| format!("finding this program: {e}"))?;
    println!(
        "step round trip over Zenoh on loopback (echo agents, {} steps)",
        a.steps
    );
    println!(
        "{:>7} {:>11} {:>10} {:>10} {:>10}",
        "agents", "neighbours", "KiB/step", "p50 µs", "p99 µs"
    );
    for &n in &a.agents {
        let (neighbours, kib, t) = round_trip(n, a.steps, &exe, interrupted)?;
        println!(
            "{n:>7} {neighbours:>11.1} {kib:>10.1} {:>10.0} {:>10.0}",
            t.p50, t.p99
        );
    }
    if a.no_example {
        return Ok(());
    }
    let scenario = Scenario::load(&a.example).map_err(|e| e.message)?;
    let seed = 1;
    let duration = scenario.steps() as f64 * scenario.robot.sample_time;
    let started = Instant::now();
    let memory = run(&scenario, a.controller, seed, &mut |_, _| true).map_err(|e| e.to_string())?;
    let memory_wall = started.elapsed().as_secs_f64();
    let options = WorldOptions {
        listen: Vec::new(),
        connect: Vec::new(),
        step_timeout: Duration::from_secs(60),
        join_timeout: Duration::from_secs(120),
        external: Vec::new(),
        scenario_file: a.example.clone(),
        preset: None,
        controller: a.controller,
        seed,
        exe,
        echo: false,
    };
    // The wall time counts from the world's start: spawning and the handshake included.
    let started = Instant::now();
    let (zenoh, report) = run_over_zenoh(&scenario, &options, interrupted, &mut |_, _| true)
        .map_err(|e| match e {
            ZenohRunError::Start(StartError::Input(m)) => m,
            ZenohRunError::Start(StartError::Interrupted) => "interrupted".to_owned(),
            ZenohRunError::Run(e) => e.to_string(),
        })?;
    let zenoh_wall = started.elapsed().as_secs_f64();
    let same = untimed(&memory.summary) == untimed(&zenoh.summary)
        && memory.states == zenoh.states
        && memory.torques == zenoh.torques;
    let mut rtt = report.round_trips_us;
    let t = TimingStats::from_samples(&mut rtt);
    println!(
        "\n{} with {} (seed {seed}, {} robots, {duration} s simulated)",
        a.example.display(),
        a.controller,
        scenario.robots.len()
    );
    println!(
        "{:>9} {:>9} {:>11} {:>17}",
        "transport", "wall s", "real time", "step p50/p99 ms"
    );
    println!(
        "{:>9} {memory_wall:>9.2} {:>10.2}× {:>17}",
        "memory",
        duration / memory_wall,
        "—"
    );
    println!(
        "{:>9} {zenoh_wall:>9.2} {:>10.2}× {:>17}",
        "zenoh",
        duration / zenoh_wall,
        format!("{:.1}/{:.1}", t.p50 / 1e3, t.p99 / 1e3)
    );
    println!(
        "summary, states and torques identical (timings aside): {}",
        if same { "yes" } else { "NO" }
    );
    if same {
        Ok(())
    } else {
        Err("the run over Zenoh differs from the in-memory run".to_owned())
    }
}

/// The summary as JSON without its timing fields.
pub fn untimed(summary: &mwmr_dmpc::sim::metrics::Summary) -> serde_json::Value {
    let mut v = serde_json::to_value(summary).unwrap_or_default();
    if let Some(o) = v.as_object_mut() {
        o.remove("wall_time_s");
        o.remove("solve_time_us");
    }
    v
}

/// Mean neighbours per robot, payload per step (KiB, both ways) and round-trip statistics for
/// `n` echo agents.
fn round_trip(
    n: usize,
    steps: usize,
    exe: &std::path::Path,
    interrupted: &'static AtomicBool,
) -> Result<(f64, f64, TimingStats), String> {
    let scenario = generate(&GenerateOptions {
        formation: FormationShape::Grid,
        robots: n,
        spacing: 1.5,
        duration: 1.0,
        ..GenerateOptions::default()
    })
    .map_err(|e| e.message)?;
    let file =
        std::env::temp_dir().join(format!("mwmr-bench-zenoh-{}-{n}.toml", std::process::id()));
    let text = to_compact_toml(&scenario, "bench-zenoh").map_err(|e| e.message)?;
    std::fs::write(&file, text).map_err(|e| format!("writing {}: {e}", file.display()))?;
    let options = WorldOptions {
        listen: Vec::new(),
        connect: Vec::new(),
        step_timeout: Duration::from_secs(30),
        join_timeout: Duration::from_secs(120),
        external: Vec::new(),
        scenario_file: file.clone(),
        preset: None,
        controller: ControllerKind::Pso,
        seed: 1,
        exe: exe.to_path_buf(),
        echo: true,
    };
    let fleet = ZenohFleet::start(&scenario, &options, interrupted);
    let _ = std::fs::remove_file(&file);
    let mut fleet = fleet.map_err(|e| match e {
        StartError::Input(m) => m,
        StartError::Interrupted => "interrupted".to_owned(),
    })?;

    let states: Vec<State> = scenario
        .robots
        .iter()
        .map(|r| {
            State::new(
                Pose::new(r.position[0], r.position[1], r.heading),
                WheelSpeeds::zeros(),
            )
        })
        .collect();
    fleet.announce(&states).map_err(|e| e.to_string())?;
    // A message of a real one's size: the horizon's controls and states.
    let horizon = scenario.dmpc.horizon;
    let message = |i: usize| AgentMessage {
        sender: scenario.robots[i].id,
        step: 1,
        offset: [0.1, -0.2],
        controls: vec![[0.123_456_789, -0.2, 0.3, -0.4]; horizon],
        states: vec![states[i].to_array(); horizon + 1],
        ..AgentMessage::default()
    };
    let range = scenario.dmpc.detection_range;
    let near = |i: usize, j: usize| {
        let (a, b) = (&scenario.robots[i].position, &scenario.robots[j].position);
        i != j && (a[0] - b[0]).hypot(a[1] - b[1]) <= range
    };
    let inboxes: Vec<Vec<AgentMessage>> = (0..n)
        .map(|i| (0..n).filter(|&j| near(i, j)).map(message).collect())
        .collect();
    let sensed: Vec<Vec<SensedRobot>> = (0..n)
        .map(|i| {
            (0..n)
                .filter(|&j| near(i, j))
                .map(|j| SensedRobot {
                    id: scenario.robots[j].id,
                    position: scenario.robots[j].position,
                })
                .collect()
        })
        .collect();
    let neighbours = inboxes.iter().map(Vec::len).sum::<usize>() as f64 / n as f64;
    let bytes: usize = inboxes
        .iter()
        .map(|b| serde_json::to_vec(b).map_or(0, |v| v.len()))
        .sum::<usize>()
        + n * serde_json::to_vec(&message(0)).map_or(0, |v| v.len());
    let inbox_refs: Vec<Vec<&AgentMessage>> = inboxes.iter().map(|b| b.iter().collect()).collect();
    let mut replies = vec![None; n];
    for k in 0..steps + 10 {
        let inputs: Vec<Option<AgentInput<'_>>> = (0..n)
            .map(|i| {
                Some(AgentInput {
                    step: k as u64,
                    state: &states[i],
                    inbox: &inbox_refs[i],
                    sensed: &sensed[i],
                })
            })
            .collect();
        fleet
            .step(&inputs, &mut replies)
            .map_err(|e| e.to_string())?;
        if replies.iter().any(Option::is_none) {
            return Err(format!("{n} agents: step {k} timed out"));
        }
    }
    let mut rtt = fleet.round_trips_us()[10..].to_vec();
    Ok((
        neighbours,
        bytes as f64 / 1024.0,
        TimingStats::from_samples(&mut rtt),
    ))
}
