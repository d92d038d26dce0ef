//! `mwmr-sim bench-scale`: PSO-DMPC closed-loop cost against the number of robots, on generated
//! grid formations (docs/benchmarks.md, "Scale").
//!
//! Each size runs in a child process of this binary (`--one N`), so that its peak memory (the
//! kernel's high-water mark of resident memory) is its own. A small fleet repeats its run until
//! it has simulated [`MIN_AGENT_STEPS`], and its wall is the median run's: one 16-robot run of
//! 2 s lasts 0.04 s, too short to time alone.

use clap::Args;
use mwmr_dmpc::ControllerKind;
use mwmr_dmpc::sim::generate::{FormationShape, GenerateOptions, generate};
use mwmr_dmpc::sim::run::run;
use std::process::Command;

#[derive(Debug, Args)]
pub struct BenchScaleArgs {
    /// Robot counts (comma-separated).
    #[arg(long, value_delimiter = ',', default_values_t = [16usize, 64, 256, 1000])]
    robots: Vec<usize>,
    /// Also 10,000 robots.
    #[arg(long)]
    large: bool,
    /// Grid spacings (m), comma-separated: 1 is dense (about 70 neighbours within R_det = 5 m),
    /// 2 sparse.
    #[arg(long, value_delimiter = ',', default_values_t = [1.0f64, 2.0])]
    spacing: Vec<f64>,
    /// Simulated seconds per run.
    #[arg(long, default_value_t = 2.0)]
    duration: f64,
    /// Run one size in this process and print its figures as one line (used by the parent).
    #[arg(long, hide = true)]
    one: Option<usize>,
}

/// Fewest agent-steps a size is timed over (1,000 robots × 2 s are 80,000).
const MIN_AGENT_STEPS: usize = 50_000;

/// Most runs a size is timed over.
const MAX_RUNS: usize = 100;

/// One size's figures.
struct Figures {
    robots: usize,
    spacing: f64,
    runs: usize,
    /// The median run's.
    wall_s: f64,
    real_time_factor: f64,
    mean_us: f64,
    p99_us: f64,
    neighbours: f64,
    peak_mib: f64,
}

fn measure(robots: usize, spacing: f64, duration: f64) -> Result<Figures, String> {
    let options = GenerateOptions {
        formation: FormationShape::Grid,
        robots,
        spacing,
        offset: 0.2,
        heading: std::f64::consts::FRAC_PI_4,
        duration,
        ..GenerateOptions::default()
    };
    let scenario = generate(&options).map_err(|e| e.message)?;
    let runs = MIN_AGENT_STEPS
        .div_ceil((scenario.steps() * robots).max(1))
        .min(MAX_RUNS);
    let mut walls = Vec::with_capacity(runs);
    let mut record = None;
    for _ in 0..runs {
        let r =
            run(&scenario, ControllerKind::Pso, 1, &mut |_, _| true).map_err(|e| e.to_string())?;
        walls.push(r.summary.wall_time_s);
        record = Some(r);
    }
    let record = record.ok_or("no run")?;
    walls.sort_by(f64::total_cmp);
    let wall_s = walls[walls.len() / 2];
    let s = &record.summary;
    let agent_steps = (s.steps * s.robots).max(1) as f64;
    Ok(Figures {
        robots,
        spacing,
        runs,
        wall_s,
        real_time_factor: duration / wall_s,
        mean_us: s.solve_time_us.mean,
        p99_us: s.solve_time_us.p99,
        neighbours: s.messages.sent as f64 / agent_steps,
        peak_mib: peak_resident_mib().unwrap_or(f64::NAN),
    })
}

/// The process's peak resident memory (MiB), from `/proc/self/status` (`VmHWM`).
fn peak_resident_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

fn line(f: &Figures) -> String {
    format!(
        "{} {} {} {} {} {} {} {} {}",
        f.robots,
        f.spacing,
        f.runs,
        f.wall_s,
        f.real_time_factor,
        f.mean_us,
        f.p99_us,
        f.neighbours,
        f.peak_mib
    )
}

fn parse_line(text: &str) -> Option<Figures> {
    let v: Vec<f64> = text
        .split_whitespace()
        .map(str::parse)
        .collect::<Result<_, _>>()
        .ok()?;
    let [
        robots,
        spacing,
        runs,
        wall_s,
        real_time_factor,
        mean_us,
        p99_us,
        neighbours,
        peak_mib,
    ] = v[..]
    else {
        return None;
    };
    Some(Figures {
        robots: robots as usize,
        spacing,
        runs: runs as usize,
        wall_s,
        real_time_factor,
        mean_us,
        p99_us,
        neighbours,
        peak_mib,
    })
}

/// Runs the benchmark, each size in a child process with the same `--threads`; `Err` is a
/// message for the user.
pub fn bench_scale(a: &BenchScaleArgs, threads: Option<usize>) -> Result<(), String> {
    if !(a.duration.is_finite() && a.duration > 0.0) {
        return Err(format!(
            "--duration: a positive number of seconds, found {}",
            a.duration
        ));
    }
    if let Some(n) = a.one {
        let spacing = *a.spacing.first().ok_or("--spacing: one value")?;
        outln!("{}", line(&measure(n, spacing, a.duration)?));
        return Ok(());
    }
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this program: {e}"))?;
    let mut sizes = a.robots.clone();
    if a.large {
        sizes.push(10_000);
    }
    outln!(
        "PSO-DMPC defaults, generated grids (`mwmr-sim generate --formation grid`), {} s simulated, t_s = 25 ms, {} cores",
        a.duration,
        std::thread::available_parallelism().map_or(1, usize::from)
    );
    outln!(
        "| robots | spacing (m) | runs | wall (s, median run) | real-time factor | µs per agent-step (mean) | p99 | neighbours per robot | peak memory (MiB) | wall per robot-step (µs) |"
    );
    outln!("|---|---|---|---|---|---|---|---|---|---|");
    for &spacing in &a.spacing {
        for &n in &sizes {
            let out = Command::new(&exe)
                .args([
                    "bench-scale",
                    "--one",
                    &n.to_string(),
                    "--spacing",
                    &spacing.to_string(),
                ])
                .args(["--duration", &a.duration.to_string()])
                .args(threads.map(|n| format!("--threads={n}")))
                .output()
                .map_err(|e| format!("cannot run {}: {e}", exe.display()))?;
            let text = String::from_utf8_lossy(&out.stdout);
            let f = parse_line(text.trim()).ok_or_else(|| {
                format!(
                    "{n} robots at {spacing} m: {}",
                    String::from_utf8_lossy(&out.stderr).trim()
                )
            })?;
            let steps = (a.duration / 0.025).round().max(1.0);
            outln!(
                "| {} | {} | {} | {:.2} | {:.2}× | {:.0} | {:.0} | {:.1} | {:.0} | {:.1} |",
                f.robots,
                f.spacing,
                f.runs,
                f.wall_s,
                f.real_time_factor,
                f.mean_us,
                f.p99_us,
                f.neighbours,
                f.peak_mib,
                f.wall_s * 1e6 / (steps * f.robots as f64)
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_child_line_reads_back() {
        let f = Figures {
            robots: 16,
            spacing: 1.0,
            runs: 3,
            wall_s: 0.5,
            real_time_factor: 4.0,
            mean_us: 120.0,
            p99_us: 300.0,
            neighbours: 15.0,
            peak_mib: 30.5,
        };
        let g = parse_line(&line(&f)).expect("reads back");
        assert_eq!((g.robots, g.runs), (16, 3));
        assert!((g.peak_mib - 30.5).abs() < 1e-12);
        assert!(parse_line("1 2 3").is_none());
    }
}
