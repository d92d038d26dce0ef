//! `mwmr-sim`: runs TOML scenarios of MWMR formations (paper §4) and writes their tables,
//! time series and plots. A thin shell over `dmpc`'s run loop: no control logic lives here.
//!
//! Exit codes: 0 success, 2 bad input or usage, 1 a failure during a run, 130 interrupted.

/// `println!` that ends the program quietly when stdout is closed (`mwmr-sim run --json | head`)
/// instead of panicking.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        if writeln!(std::io::stdout(), $($arg)*).is_err() {
            std::process::exit(0);
        }
    }};
}

/// `print!` as [`outln!`].
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        if write!(std::io::stdout(), $($arg)*).is_err() {
            std::process::exit(0);
        }
    }};
}

mod bench_scale;
#[cfg(feature = "zenoh")]
mod distributed;
mod generate;
mod output;
mod plots;
mod transport;

use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use mwmr_dmpc::sim::compare::{Comparison, MeanStd, compare_with_progress};
use mwmr_dmpc::sim::metrics::Summary;
use mwmr_dmpc::sim::run::{RunRecord, run};
use mwmr_dmpc::sim::with_threads;
use mwmr_dmpc::{ControllerKind, Preset, Scenario, SimError};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use transport::{Transport, ZenohArgs};

/// Set by the SIGINT handler; polled by every step's callback.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

#[derive(Debug, Parser)]
#[command(
    name = "mwmr-sim",
    version,
    about = "Simulate formations of mecanum-wheeled robots under PSO-DMPC, SQP-DMPC or PID"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Worker threads (default: every core, or RAYON_NUM_THREADS); results are bit-identical
    /// whatever the count.
    #[arg(long, global = true)]
    threads: Option<usize>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one scenario with one controller and seed; print a summary.
    Run(RunArgs),
    /// Run several controllers over several seeds; print the paper's RMS table beside ours.
    Compare(CompareArgs),
    /// Write a scenario of any size (grid, line, wedge, circle or random formation) as TOML.
    Generate(generate::GenerateArgs),
    /// PSO-DMPC's closed-loop cost against the number of robots (docs/benchmarks.md, "Scale").
    BenchScale(bench_scale::BenchScaleArgs),
    /// Load and check a scenario without running it; print warnings.
    Validate {
        /// The scenario file (TOML, see docs/scenarios.md).
        scenario: PathBuf,
    },
    /// One robot's agent as its own process, joining a `run --transport zenoh` world.
    #[cfg(feature = "zenoh")]
    Agent(distributed::agent::AgentArgs),
    /// Step round trip over Zenoh for 4, 16 and 64 agent processes, and Example 1's real-time
    /// factor over Zenoh against memory (docs/benchmarks.md, "Over Zenoh").
    #[cfg(feature = "zenoh")]
    BenchZenoh(distributed::bench::BenchZenohArgs),
}

#[derive(Debug, Args)]
struct RunArgs {
    /// The scenario file (TOML, see docs/scenarios.md).
    scenario: PathBuf,
    /// Controller: pso, sqp or pid (default: the scenario's `controller`).
    #[arg(long)]
    controller: Option<ControllerKind>,
    /// Seed of every random draw (default: the scenario's `seed`).
    #[arg(long)]
    seed: Option<u64>,
    /// Apply a preset over the file's settings (`paper`: the paper as printed; docs/scenarios.md).
    #[arg(long)]
    preset: Option<Preset>,
    /// Write summary.json, CSV time series, SVG plots and animation.html into this directory.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the summary as one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
    /// Where the robots' agents run: `memory` (this process) or `zenoh` (one `mwmr-sim agent`
    /// process per robot; README, "Distribution").
    #[arg(long, value_enum, default_value_t = Transport::Memory)]
    transport: Transport,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

#[derive(Debug, Args)]
struct CompareArgs {
    /// The scenario file (TOML, see docs/scenarios.md).
    scenario: PathBuf,
    /// Number of seeds: the scenario's seed and the next N − 1.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    seeds: u64,
    /// Controllers to compare, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "pso,sqp,pid")]
    controllers: Vec<ControllerKind>,
    /// Apply a preset over the file's settings (`paper`: the paper as printed; docs/scenarios.md).
    #[arg(long)]
    preset: Option<Preset>,
    /// Print the comparison as JSON (statistics, per-run rows and the paper's table).
    #[arg(long)]
    json: bool,
    /// Also write comparison.json and runs.csv into this directory.
    #[arg(long)]
    out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

/// Why the command failed, which decides the exit code.
#[derive(Debug)]
enum Failure {
    /// Bad input: exit 2.
    Input(String),
    /// A failure during the run: exit 1.
    Run(anyhow::Error),
    /// Stopped by Ctrl-C: exit 130.
    Interrupted,
}

impl From<SimError> for Failure {
    fn from(e: SimError) -> Self {
        match e {
            SimError::Interrupted => Failure::Interrupted,
            e @ (SimError::Diverged { .. } | SimError::Transport(_)) => {
                Failure::Run(anyhow::anyhow!(e))
            }
            // Everything else `run` reports comes from the scenario's content.
            other => Failure::Input(other.to_string()),
        }
    }
}

/// Runs one subcommand (inside the worker pool of `--threads`).
fn dispatch(command: Command, threads: Option<usize>) -> Result<(), Failure> {
    match command {
        Command::Run(a) => cmd_run(&a),
        Command::Compare(a) => cmd_compare(&a),
        Command::Validate { scenario } => cmd_validate(&scenario),
        Command::Generate(a) => cmd_generate(&a),
        Command::BenchScale(a) => bench_scale::bench_scale(&a, threads).map_err(Failure::Input),
        #[cfg(feature = "zenoh")]
        Command::Agent(a) => cmd_agent(&a),
        #[cfg(feature = "zenoh")]
        Command::BenchZenoh(a) => {
            distributed::bench::bench_zenoh(&a, &INTERRUPTED).map_err(Failure::Input)
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // A second Ctrl-C while a run is stopping quits at once; nothing is half-written because
    // output files are only ever renamed into place whole.
    let _ = ctrlc::set_handler(|| {
        if INTERRUPTED.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    });
    let threads = cli.threads;
    let result = with_threads(threads, move || dispatch(cli.command, threads))
        .map_err(|e| Failure::Input(e.to_string()))
        .and_then(|r| r);
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input(m)) => {
            eprintln!("error: {m}");
            ExitCode::from(2)
        }
        Err(Failure::Run(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
        Err(Failure::Interrupted) => {
            eprintln!("interrupted: no output written");
            ExitCode::from(130)
        }
    }
}

fn load(path: &std::path::Path) -> Result<(Scenario, Vec<String>), Failure> {
    Scenario::load_with_warnings(path).map_err(|e| Failure::Input(e.message))
}

/// Loads `path` and applies `preset` over its settings, checking the result again.
fn load_with_preset(
    path: &std::path::Path,
    preset: Option<Preset>,
) -> Result<(Scenario, Vec<String>), Failure> {
    let (mut scenario, warnings) = load(path)?;
    if let Some(p) = preset {
        p.apply(&mut scenario);
        scenario.validate().map_err(|e| {
            Failure::Input(format!(
                "{}: with --preset {p}: {}",
                path.display(),
                e.message
            ))
        })?;
    }
    Ok((scenario, warnings))
}

fn print_warnings(path: &std::path::Path, warnings: &[String]) {
    for w in warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
}

fn cmd_generate(a: &generate::GenerateArgs) -> Result<(), Failure> {
    let text = generate::scenario_text(a).map_err(Failure::Input)?;
    match a.out() {
        Some(path) => {
            let dir = path
                .parent()
                .filter(|d| !d.as_os_str().is_empty())
                .unwrap_or_else(|| std::path::Path::new("."));
            let name = path.file_name().and_then(|n| n.to_str()).ok_or_else(|| {
                Failure::Input(format!("--out: not a file name: {}", path.display()))
            })?;
            output::write_atomic(dir, name, text.as_bytes()).map_err(Failure::Run)?;
        }
        None => out!("{text}"),
    }
    Ok(())
}

fn cmd_validate(path: &std::path::Path) -> Result<(), Failure> {
    let (s, warnings) = load(path)?;
    print_warnings(path, &warnings);
    outln!(
        "{}: valid: scenario `{}`, {} robots, {} obstacles, {} s ({} steps), {} formation change(s)",
        path.display(),
        s.name,
        s.robots.len(),
        s.obstacles.len(),
        s.duration,
        s.steps(),
        s.formation.changes.len()
    );
    Ok(())
}

fn progress_bar(quiet: bool, total: u64, label: &str) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template(
        "{msg} [{elapsed_precise}] {wide_bar} {pos}/{len} steps (eta {eta})",
    ) {
        bar.set_style(style);
    }
    bar.set_message(label.to_owned());
    bar
}

fn cmd_run(a: &RunArgs) -> Result<(), Failure> {
    let (scenario, warnings) = load_with_preset(&a.scenario, a.preset)?;
    print_warnings(&a.scenario, &warnings);
    let controller = a.controller.unwrap_or(scenario.controller);
    let seed = a.seed.unwrap_or(scenario.seed);
    if a.transport == Transport::Memory
        && let Some(option) = a.zenoh.zenoh_only_option()
    {
        return Err(Failure::Input(format!("{option} needs --transport zenoh")));
    }
    let bar = progress_bar(a.quiet, scenario.steps() as u64, controller.as_str());
    let (started, t_s) = (std::time::Instant::now(), scenario.robot.sample_time);
    let mut on_step = |done: usize, _total: usize| {
        bar.set_position(done as u64);
        // The real-time factor so far: simulated seconds per wall-clock second.
        let wall = started.elapsed().as_secs_f64();
        if wall > 0.0 {
            bar.set_message(format!(
                "{controller} {:.2}× real time",
                done as f64 * t_s / wall
            ));
        }
        !INTERRUPTED.load(Ordering::SeqCst)
    };
    let record = match a.transport {
        Transport::Memory => run(&scenario, controller, seed, &mut on_step),
        Transport::Zenoh => {
            let r = run_zenoh(a, &scenario, controller, seed, &mut on_step);
            bar.finish_and_clear();
            r?
        }
    };
    bar.finish_and_clear();
    let record = record?;
    let written = match &a.out {
        Some(dir) => output::write_run(dir, &scenario, &record).map_err(Failure::Run)?,
        None => Vec::new(),
    };
    if a.json {
        let text = serde_json::to_string_pretty(&record.summary)
            .context("serialising the summary")
            .map_err(Failure::Run)?;
        outln!("{text}");
    } else {
        print_summary(&record);
        if let Some(dir) = &a.out {
            let plots: Vec<&str> = written
                .iter()
                .copied()
                .filter(|n| n.ends_with(".svg"))
                .collect();
            outln!("wrote {} files to {}", written.len(), dir.display());
            outln!("  plots (SVG): {}", plots.join(", "));
            if written.contains(&"animation.html") {
                outln!("  animation: animation.html (open it in a browser)");
            }
        }
    }
    Ok(())
}

/// `run --transport zenoh`: the record, or why there is none; the transport's figures go to
/// standard error (the summary stays that of the in-memory run).
#[cfg(feature = "zenoh")]
fn run_zenoh(
    a: &RunArgs,
    scenario: &Scenario,
    controller: ControllerKind,
    seed: u64,
    on_step: &mut dyn FnMut(usize, usize) -> bool,
) -> Result<Result<RunRecord, SimError>, Failure> {
    use distributed::world::StartError;
    use distributed::{ZenohRunError, run_over_zenoh, world_options};
    let start = |e: StartError| match e {
        StartError::Input(m) => Failure::Input(m),
        StartError::Interrupted => Failure::Interrupted,
    };
    let options =
        world_options(&a.zenoh, &a.scenario, a.preset, controller, seed).map_err(start)?;
    match run_over_zenoh(scenario, &options, &INTERRUPTED, on_step) {
        Ok((record, report)) => {
            let mut rtt = report.round_trips_us.clone();
            let t = mwmr_dmpc::sim::metrics::TimingStats::from_samples(&mut rtt);
            eprintln!(
                "zenoh: {} agents via {}; step round trip p50 {:.0} µs, p99 {:.0} µs; {} late \
                 replies",
                scenario.robots.len(),
                report.endpoint,
                t.p50,
                t.p99,
                report.late_replies
            );
            Ok(Ok(record))
        }
        Err(ZenohRunError::Start(e)) => Err(start(e)),
        Err(ZenohRunError::Run(e)) => Ok(Err(e)),
    }
}

#[cfg(not(feature = "zenoh"))]
fn run_zenoh(
    _: &RunArgs,
    _: &Scenario,
    _: ControllerKind,
    _: u64,
    _: &mut dyn FnMut(usize, usize) -> bool,
) -> Result<Result<RunRecord, SimError>, Failure> {
    Err(Failure::Input(
        "--transport zenoh: this mwmr-sim was built without the `zenoh` feature; build it with \
         `cargo build --release --features mwmr-sim/zenoh`"
            .to_owned(),
    ))
}

/// `mwmr-sim agent`: exit 0 when the world says stop, 2 on bad input or a disagreement, 1 when
/// the world goes away mid-run.
#[cfg(feature = "zenoh")]
fn cmd_agent(a: &distributed::agent::AgentArgs) -> Result<(), Failure> {
    use distributed::agent::{AgentFailure, run_agent};
    run_agent(a).map_err(|e| match e {
        AgentFailure::Input(m) => Failure::Input(m),
        AgentFailure::WorldGone => {
            Failure::Run(anyhow::anyhow!("the world has gone; this agent stops"))
        }
    })
}

fn opt(v: Option<f64>, unit: &str) -> String {
    v.map_or_else(|| "n/a".to_owned(), |v| format!("{v:.4} {unit}"))
}

fn print_summary(r: &RunRecord) {
    let s: &Summary = &r.summary;
    outln!(
        "scenario {} | controller {} | seed {} | {} robots | {} steps",
        s.scenario,
        s.controller,
        s.seed,
        s.robots,
        s.steps
    );
    outln!(
        "RMS error (52):      x {:.4} m   y {:.4} m   θ {:.4} rad",
        s.rms.x,
        s.rms.y,
        s.rms.theta
    );
    outln!(
        "consensus (53):      mean {:.4e}   final {:.4e}   max {:.4e} m²",
        s.consensus_error.mean,
        s.consensus_error.final_,
        s.consensus_error.max
    );
    outln!(
        "min robot distance:  {}   min obstacle clearance: {}",
        opt(s.min_robot_distance, "m"),
        opt(s.min_obstacle_clearance, "m")
    );
    outln!(
        "safety violations:   {}   solver fallbacks: {}",
        s.safety_violations,
        s.solver_fallbacks
    );
    outln!(
        "commands:            mean |Δτ| {:.3} N·m per step   max wheel speed {:.0} rad/s",
        s.control.mean_abs_torque_change,
        s.control.max_wheel_speed
    );
    outln!(
        "solve time per step: mean {:.0} µs   p50 {:.0}   p99 {:.0}   max {:.0}",
        s.solve_time_us.mean,
        s.solve_time_us.p50,
        s.solve_time_us.p99,
        s.solve_time_us.max
    );
    outln!("wall time:           {:.2} s", s.wall_time_s);
}

fn cmd_compare(a: &CompareArgs) -> Result<(), Failure> {
    let (scenario, warnings) = load_with_preset(&a.scenario, a.preset)?;
    print_warnings(&a.scenario, &warnings);
    let seeds: Vec<u64> = (0..a.seeds)
        .map(|k| scenario.seed.wrapping_add(k))
        .collect();
    let steps = scenario.steps() as u64;
    let total = steps * seeds.len() as u64 * a.controllers.len() as u64;
    let bar = progress_bar(a.quiet, total, "compare");
    let mut runs_started = 0u64;
    let comparison = {
        let bar_run = bar.clone();
        let mut on_run = |c: ControllerKind, seed: u64| {
            bar_run.set_message(format!("{c} seed {seed}"));
            runs_started += 1;
            !INTERRUPTED.load(Ordering::SeqCst)
        };
        let bar_step = bar.clone();
        let mut done_before = 0u64;
        let mut last = 0u64;
        let mut on_step = |done: usize, _total: usize| {
            let done = done as u64;
            if done < last {
                done_before += last;
            }
            last = done;
            bar_step.set_position(done_before + done);
            !INTERRUPTED.load(Ordering::SeqCst)
        };
        compare_with_progress(&scenario, &a.controllers, &seeds, &mut on_run, &mut on_step)
    };
    bar.finish_and_clear();
    let comparison = comparison?;
    if let Some(dir) = &a.out {
        output::write_comparison(dir, &comparison).map_err(Failure::Run)?;
    }
    if a.json {
        let text = serde_json::to_string_pretty(&comparison)
            .context("serialising the comparison")
            .map_err(Failure::Run)?;
        outln!("{text}");
    } else {
        print_comparison(&comparison);
    }
    if comparison.controllers.iter().all(|c| c.completed == 0) {
        return Err(Failure::Run(anyhow::anyhow!("every run failed")));
    }
    Ok(())
}

fn ms(v: Option<MeanStd>) -> String {
    v.map_or_else(
        || "—".to_owned(),
        |m| format!("{:.4} ± {:.4}", m.mean, m.std),
    )
}

fn print_comparison(c: &Comparison) {
    let n = c.seeds.len();
    match &c.paper {
        Some(p) => outln!(
            "scenario {}: RMS tracking errors (52), mean ± std over {n} seed(s); paper: Table {} (Example {})",
            c.scenario,
            p.table,
            p.example
        ),
        None => outln!(
            "scenario {}: RMS tracking errors (52), mean ± std over {n} seed(s)",
            c.scenario
        ),
    }
    outln!(
        "{:<5} {:>17} {:>8} {:>17} {:>8} {:>17} {:>8} {:>6} {:>8}",
        "ctrl",
        "RMS x (m)",
        "paper",
        "RMS y (m)",
        "paper",
        "RMS θ (rad)",
        "paper",
        "viol.",
        "fallb."
    );
    for s in &c.controllers {
        let p = |f: fn(&mwmr_dmpc::sim::metrics::Rms) -> f64| {
            s.paper
                .as_ref()
                .map_or_else(|| "—".to_owned(), |r| format!("{:.4}", f(r)))
        };
        if s.completed == 0 {
            outln!(
                "{:<5} FAILED ({} run(s)): {}",
                s.controller.as_str(),
                s.failed,
                s.error.as_deref().unwrap_or("unknown error")
            );
            continue;
        }
        outln!(
            "{:<5} {:>17} {:>8} {:>17} {:>8} {:>17} {:>8} {:>6} {:>8}",
            s.controller.as_str(),
            ms(s.rms_x),
            p(|r| r.x),
            ms(s.rms_y),
            p(|r| r.y),
            ms(s.rms_theta),
            p(|r| r.theta),
            s.safety_violations
                .map_or_else(|| "—".into(), |m| format!("{:.1}", m.mean)),
            s.solver_fallbacks
                .map_or_else(|| "—".into(), |m| format!("{:.1}", m.mean)),
        );
        if s.failed > 0 {
            outln!(
                "      {} run(s) failed: {}",
                s.failed,
                s.error.as_deref().unwrap_or("unknown error")
            );
        }
    }
}
