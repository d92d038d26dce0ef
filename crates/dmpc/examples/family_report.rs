//! The "Beyond the paper" report: every scenario of `scenarios/family/` (and Examples 1–3) under
//! each controller over several seeds, with the PSO-DMPC targets checked against SQP-DMPC.
//!
//! `cargo run --release -p mwmr-dmpc --example family_report -- [--seeds N] [--sqp-seeds N]
//! [--controllers pso,sqp,pid] [--only a,b] [--preset paper]`
//!
//! Seeds are 1..=N (`--sqp-seeds` caps SQP-DMPC's, the slow one). `--only` keeps the scenarios
//! whose name contains one of the parts. Prints one markdown table (means over seeds; the
//! maxima are over seeds) and, per scenario, the PSO-DMPC targets that fail:
//! RMS x, y ≤ 1.5 × SQP + 0.02 m; RMS θ ≤ max(2 × SQP, 0.05 rad); |e_θ| ≤ 0.5 rad after 5 s;
//! no safety violation; mean solve ≤ 100 µs; mean |Δτ| ≤ 2 × SQP; peak wheel speed ≤ 1.5 × SQP,
//! both peaks over the seeds SQP-DMPC ran (a maximum grows with the number of runs).

use mwmr_dmpc::{ControllerKind, Preset, Scenario, run};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The figures of one run.
#[derive(Clone, Copy, Debug, Default)]
struct Figures {
    x: f64,
    y: f64,
    theta: f64,
    /// Largest |e_θ| at t ≥ 5 s (rad).
    late_heading: f64,
    torque_change: f64,
    wheel_speed: f64,
    solve_us: f64,
    violations: f64,
}

fn figures(scenario: &Scenario, kind: ControllerKind, seed: u64) -> Result<Figures, String> {
    let rec = run(scenario, kind, seed, &mut |_, _| true).map_err(|e| e.to_string())?;
    let s = &rec.summary;
    let late_heading = rec
        .time
        .iter()
        .zip(&rec.errors)
        .filter(|(t, _)| **t >= 5.0 - 1e-9)
        .flat_map(|(_, e)| e.iter().map(|p| p.z.abs()))
        .fold(0.0, f64::max);
    Ok(Figures {
        x: s.rms.x,
        y: s.rms.y,
        theta: s.rms.theta,
        late_heading,
        torque_change: s.control.mean_abs_torque_change,
        wheel_speed: s.control.max_wheel_speed,
        solve_us: s.solve_time_us.mean,
        violations: s.safety_violations as f64,
    })
}

/// Means over seeds, maxima for the late heading error and the wheel speed.
fn aggregate(runs: &[Figures]) -> Figures {
    let n = runs.len().max(1) as f64;
    let mean = |f: fn(&Figures) -> f64| runs.iter().map(f).sum::<f64>() / n;
    let max = |f: fn(&Figures) -> f64| runs.iter().map(f).fold(0.0, f64::max);
    Figures {
        x: mean(|r| r.x),
        y: mean(|r| r.y),
        theta: mean(|r| r.theta),
        late_heading: max(|r| r.late_heading),
        torque_change: mean(|r| r.torque_change),
        wheel_speed: max(|r| r.wheel_speed),
        solve_us: mean(|r| r.solve_us),
        violations: runs.iter().map(|r| r.violations).sum(),
    }
}

/// The PSO-DMPC targets that `pso` misses against `sqp`; `matched_wheel` is PSO-DMPC's peak
/// wheel speed over SQP-DMPC's seeds.
fn misses(pso: &Figures, sqp: Option<&Figures>, matched_wheel: f64) -> Vec<String> {
    let mut out = Vec::new();
    if pso.late_heading > 0.5 {
        out.push(format!("|e_θ|>5s {:.2}", pso.late_heading));
    }
    if pso.violations > 0.0 {
        out.push(format!("{} violations", pso.violations));
    }
    if pso.solve_us > 100.0 {
        out.push(format!("solve {:.0} µs", pso.solve_us));
    }
    if let Some(q) = sqp {
        if pso.x > 1.5 * q.x + 0.02 {
            out.push(format!("x {:.3} > {:.3}", pso.x, 1.5 * q.x + 0.02));
        }
        if pso.y > 1.5 * q.y + 0.02 {
            out.push(format!("y {:.3} > {:.3}", pso.y, 1.5 * q.y + 0.02));
        }
        let th = (2.0 * q.theta).max(0.05);
        if pso.theta > th {
            out.push(format!("θ {:.3} > {th:.3}", pso.theta));
        }
        if pso.torque_change > 2.0 * q.torque_change {
            out.push(format!(
                "|Δτ| {:.2}× SQP",
                pso.torque_change / q.torque_change
            ));
        }
        if matched_wheel > 1.5 * q.wheel_speed {
            out.push(format!("wheel {:.2}× SQP", matched_wheel / q.wheel_speed));
        }
    }
    out
}

struct Options {
    seeds: u64,
    sqp_seeds: u64,
    controllers: Vec<ControllerKind>,
    only: Vec<String>,
    preset: Option<Preset>,
}

fn parse(args: &[String]) -> Result<Options, String> {
    let mut o = Options {
        seeds: 20,
        sqp_seeds: 20,
        controllers: ControllerKind::ALL.to_vec(),
        only: Vec::new(),
        preset: None,
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = || it.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--seeds" => o.seeds = value()?.parse().map_err(|e| format!("--seeds: {e}"))?,
            "--sqp-seeds" => {
                o.sqp_seeds = value()?.parse().map_err(|e| format!("--sqp-seeds: {e}"))?;
            }
            "--controllers" => {
                o.controllers = value()?
                    .split(',')
                    .map(str::parse)
                    .collect::<Result<_, _>>()?;
            }
            "--only" => o.only = value()?.split(',').map(String::from).collect(),
            "--preset" => o.preset = Some(value()?.parse()?),
            other => return Err(format!("unknown argument `{other}`")),
        }
    }
    if o.seeds == 0 {
        return Err("--seeds: at least 1".into());
    }
    Ok(o)
}

fn scenarios(root: &Path, only: &[String]) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = (1..=3)
        .map(|k| root.join(format!("scenarios/example{k}.toml")))
        .collect();
    let mut family: Vec<PathBuf> = std::fs::read_dir(root.join("scenarios/family"))
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    family.retain(|p| p.extension().is_some_and(|e| e == "toml"));
    family.sort();
    files.extend(family);
    files.retain(|p| {
        let name = p.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
        only.is_empty() || only.iter().any(|o| name.contains(o.as_str()))
    });
    files
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let opts = match parse(&args) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    println!(
        "| scenario | controller | seeds | RMS x (m) | RMS y (m) | RMS θ (rad) | max \\|e_θ\\| after 5 s | mean \\|Δτ\\| (N·m) | max wheel speed (rad/s) | mean solve (µs) | violations | PSO-DMPC targets missed |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut failing = 0;
    for path in scenarios(&root, &opts.only) {
        let mut scenario = match Scenario::load(&path) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("error: {}", e.message);
                return ExitCode::from(2);
            }
        };
        if let Some(p) = opts.preset {
            p.apply(&mut scenario);
        }
        let mut rows = Vec::new();
        for &kind in &opts.controllers {
            let n = if kind == ControllerKind::Sqp {
                opts.sqp_seeds.min(opts.seeds)
            } else {
                opts.seeds
            };
            let mut runs = Vec::new();
            for seed in 1..=n {
                match figures(&scenario, kind, seed) {
                    Ok(f) => runs.push(f),
                    Err(e) => eprintln!("{} {kind} seed {seed}: {e}", scenario.name),
                }
            }
            eprintln!("{} {kind}: {} runs", scenario.name, runs.len());
            rows.push((kind, runs.len(), aggregate(&runs), runs));
        }
        let sqp = rows
            .iter()
            .find(|(k, ..)| *k == ControllerKind::Sqp)
            .map(|(_, n, f, _)| (*f, *n));
        for (kind, n, f, runs) in &rows {
            let missed = if *kind == ControllerKind::Pso {
                let matched = runs
                    .iter()
                    .take(sqp.map_or(runs.len(), |(_, n)| n))
                    .map(|r| r.wheel_speed)
                    .fold(0.0, f64::max);
                let m = misses(f, sqp.as_ref().map(|(f, _)| f), matched);
                failing += usize::from(!m.is_empty());
                if m.is_empty() {
                    "none".to_string()
                } else {
                    m.join("; ")
                }
            } else {
                String::new()
            };
            println!(
                "| {} | {kind} | {n} | {:.3} | {:.3} | {:.3} | {:.2} | {:.3} | {:.0} | {:.0} | {} | {missed} |",
                scenario.name,
                f.x,
                f.y,
                f.theta,
                f.late_heading,
                f.torque_change,
                f.wheel_speed,
                f.solve_us,
                f.violations
            );
        }
    }
    println!("\nscenarios where PSO-DMPC misses a target: {failing}");
    ExitCode::SUCCESS
}
