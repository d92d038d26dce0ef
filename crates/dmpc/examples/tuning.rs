//! Measurements behind the choices in `docs/paper-map.md`: the compensator gains, the DMPC
//! choices (terminal weight, warm start, reference preview) on one leader, and Example 1's
//! formation wobble with the paper's leader gain `d_i = 1`. They print tables, not verdicts: the
//! behaviour they rely on (messages are read at the step they start) is `tests/information.rs`'s.
//!
//! `cargo run --release -p mwmr-dmpc --example tuning -- <which>...`
//!
//! Each `<which>` runs every measurement whose name contains it (`wobble_` runs all the wobble
//! ones; `all` runs every one); without one it lists them. Runs are deterministic. Environment:
//! `COMP` (set: `diag_line` with the compensator on), `SEEDS=<n>` (seeds 1..=n), `EXAMPLES`,
//! `KINDS`, `GAINS` (comma-separated lists), `ONLY` (a part of a `wobble_variants` label).

#[path = "../tests/common/mod.rs"]
mod common;

use common::{diagonal_line, exact_plant, load_scenario, lone_leader, position_rms_after};
use mwmr_dmpc::{
    Controller, ControllerKind, Observation, Plan, PsoDmpc, Reference, Scenario, SolveStats, run,
};
use mwmr_model::RobotModel;
use std::process::ExitCode;
use std::sync::{Arc, Mutex};

/// Every measurement by name, in the order `all` runs them.
const MEASUREMENTS: &[(&str, fn())] = &[
    ("diag_line", diag_line),
    ("compensator_gains", compensator_gains),
    ("dmpc_choices", dmpc_choices),
    ("wobble_perfect_information", wobble_perfect_information),
    ("wobble_message_accuracy", wobble_message_accuracy),
    ("wobble_variants", wobble_variants),
    ("wobble_modes", wobble_modes),
    ("wobble_leader_gain", wobble_leader_gain),
];

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let chosen: Vec<&(&str, fn())> = MEASUREMENTS
        .iter()
        .filter(|(name, _)| args.iter().any(|a| a == "all" || name.contains(a.as_str())))
        .collect();
    if chosen.is_empty() {
        eprintln!("usage: tuning <which>... (a part of a name, or all); measurements:");
        for (name, _) in MEASUREMENTS {
            eprintln!("  {name}");
        }
        return ExitCode::from(2);
    }
    for (name, measure) in chosen {
        println!("## {name}");
        measure();
    }
    ExitCode::SUCCESS
}

fn diag_line() {
    let mut s = lone_leader(diagonal_line(), 4.0);
    s.compensator.enabled = std::env::var("COMP").is_ok();
    let rec = run(&s, ControllerKind::Pso, 3, &mut |_, _| true).unwrap();
    for k in (0..rec.time.len()).step_by(10) {
        let x = rec.states[k][0];
        let d = rec.desired[k][0];
        println!(
            "t={:.2} ex={:+.4} ey={:+.4} eth={:+.4} v={:?}",
            rec.time[k],
            x.pose.x - d.x,
            x.pose.y - d.y,
            x.pose.z - d.z,
            x.wheel_speeds.as_slice()
        );
    }
    println!("{:?}", rec.summary);
}

fn line_uncertain(seed: u64) -> Scenario {
    let mut s = lone_leader(diagonal_line(), 4.0);
    s.plant = mwmr_model::PlantSettings::default();
    s.seed = seed;
    s
}

fn mean_rms(f: &dyn Fn(&mut Scenario), seeds: &[u64]) -> (f64, f64) {
    let mut pos = 0.0;
    let mut th = 0.0;
    for &seed in seeds {
        let mut s = line_uncertain(seed);
        f(&mut s);
        let rec = run(&s, ControllerKind::Pso, seed, &mut |_, _| true).unwrap();
        pos += position_rms_after(&rec, 1.0);
        th += rec.summary.rms.theta;
    }
    (pos / seeds.len() as f64, th / seeds.len() as f64)
}

fn compensator_gains() {
    use mwmr_dmpc::CompensatorRate::*;
    let seeds = [1, 2, 3, 4, 5, 6];
    let (p, t) = mean_rms(&|s| s.compensator.enabled = false, &seeds);
    println!("off: pos {p:.4} m, theta {t:.4}");
    for rate in [Substep, Sample] {
        for k1 in [-1000.0, -100.0, -20.0, -5.0, -1.0, 0.0] {
            for k2 in [-1.0, -0.3, -0.1] {
                let (p, t) = mean_rms(
                    &|s| {
                        s.compensator.k1 = [k1; 3];
                        s.compensator.k2 = [k2; 4];
                        s.compensator.rate = rate;
                    },
                    &seeds,
                );
                println!("{rate:?} k1 {k1} k2 {k2}: pos {p:.4} m, theta {t:.4}");
            }
        }
    }
}

fn dmpc_choices() {
    let seeds = [1, 2, 3, 4, 5, 6];
    for comp in [false, true] {
        for w in [0.0, 1.0, 5.0, 20.0] {
            let (p, t) = mean_rms(
                &|s| {
                    s.compensator.enabled = comp;
                    s.dmpc.terminal_weight = w;
                },
                &seeds,
            );
            println!("comp {comp} terminal {w}: pos {p:.4} theta {t:.4}");
        }
        for warm in [true, false] {
            let (p, t) = mean_rms(
                &|s| {
                    s.compensator.enabled = comp;
                    s.dmpc.warm_start = warm;
                },
                &seeds,
            );
            println!("comp {comp} warm {warm}: pos {p:.4} theta {t:.4}");
        }
        for pre in [true, false] {
            let (p, t) = mean_rms(
                &|s| {
                    s.compensator.enabled = comp;
                    s.dmpc.reference_preview = pre;
                },
                &seeds,
            );
            println!("comp {comp} preview {pre}: pos {p:.4} theta {t:.4}");
        }
    }
}

// Example 1's formation wobble with the paper's leader gain d_i = 1: diagnosis and the leader
// gain (docs/paper-map.md, "Leader gain d_i in (31)").

/// PSO-DMPC that is handed the reference and no messages: every robot tracks `x_r + h_i` itself
/// (perfect information, no consensus, no collision terms).
#[derive(Debug)]
struct Oracle {
    inner: PsoDmpc,
    reference: Reference,
}

impl Controller for Oracle {
    fn name(&self) -> &'static str {
        "oracle"
    }
    fn solve(&mut self, obs: &Observation<'_>, plan: &mut Plan) -> SolveStats {
        let o = Observation {
            reference: Some(&self.reference),
            inbox: &[],
            ..*obs
        };
        self.inner.solve(&o, plan)
    }
}

/// PSO-DMPC that logs every message it receives: `(step read, message)`.
#[derive(Debug)]
struct Logger {
    inner: PsoDmpc,
    log: Arc<Mutex<Vec<(u64, mwmr_dmpc::AgentMessage)>>>,
}

impl Controller for Logger {
    fn name(&self) -> &'static str {
        "logger"
    }
    fn solve(&mut self, obs: &Observation<'_>, plan: &mut Plan) -> SolveStats {
        let mut log = self.log.lock().expect("not poisoned");
        for m in obs.inbox {
            log.push((obs.step, (*m).clone()));
        }
        drop(log);
        self.inner.solve(obs, plan)
    }
}

fn pso(s: &Scenario, id: u32, model: RobotModel, seed: u64) -> PsoDmpc {
    PsoDmpc::new(id, model, &s.dmpc, &s.pso, seed).expect("valid settings")
}

fn print_summary(label: &str, rec: &mwmr_dmpc::RunRecord) {
    let r = rec.summary.rms;
    let max_w = rec
        .states
        .iter()
        .flatten()
        .map(|x| common::model().body_velocity(&x.wheel_speeds).z.abs())
        .fold(0.0, f64::max);
    println!(
        "{label:<40} rms x {:.3} y {:.3} θ {:.3}  pos-after-1s {:.3}  e_h mean {:.4}  max|ω| {:.1}",
        r.x,
        r.y,
        r.theta,
        position_rms_after(rec, 1.0),
        rec.summary.consensus_error.mean,
        max_w
    );
}

fn wobble_perfect_information() {
    let mut s = load_scenario("example1");
    let rec = run(&s, ControllerKind::Pso, 1, &mut |_, _| true).unwrap();
    print_summary("example1 default", &rec);
    s.dmpc.leader_gain = 1.0;
    let rec = run(&s, ControllerKind::Pso, 1, &mut |_, _| true).unwrap();
    print_summary("example1 paper d_i = 1", &rec);
    let reference = s.reference.clone().expect("has a reference");
    let make = |_: usize, spec: &mwmr_dmpc::RobotSpec, model: RobotModel| {
        Ok(Box::new(Oracle {
            inner: pso(&s, spec.id, model, 1),
            reference: reference.clone(),
        }) as Box<dyn Controller>)
    };
    let rec = mwmr_dmpc::run_with(&s, "oracle", 1, &make, &mut |_, _| true).unwrap();
    print_summary("example1 every robot sees x_r + h_i", &rec);
    let mut open = s.clone();
    open.obstacles.clear();
    let make = |_: usize, spec: &mwmr_dmpc::RobotSpec, model: RobotModel| {
        Ok(Box::new(Oracle {
            inner: pso(&open, spec.id, model, 1),
            reference: reference.clone(),
        }) as Box<dyn Controller>)
    };
    let rec = mwmr_dmpc::run_with(&open, "oracle", 1, &make, &mut |_, _| true).unwrap();
    print_summary("  same, no obstacles", &rec);
    let mut alone = s.clone();
    alone.robots.truncate(1);
    alone.formation.offsets = vec![[0.0, 0.0]];
    let rec = run(&alone, ControllerKind::Pso, 1, &mut |_, _| true).unwrap();
    print_summary("example1 leader alone, offset 0", &rec);
}

fn wobble_message_accuracy() {
    let mut s = load_scenario("example1");
    s.dmpc.leader_gain = 1.0;
    let log = Arc::new(Mutex::new(Vec::new()));
    let make = |_: usize, spec: &mwmr_dmpc::RobotSpec, model: RobotModel| {
        Ok(Box::new(Logger {
            inner: pso(&s, spec.id, model, 1),
            log: log.clone(),
        }) as Box<dyn Controller>)
    };
    let rec = mwmr_dmpc::run_with(&s, "logger", 1, &make, &mut |_, _| true).unwrap();
    print_summary("example1 d_i = 1 (logged)", &rec);
    let log = log.lock().unwrap();
    // RMS of x̂_j(k+s|k) − x_j(k+s) (true) by s, and the same against x_j(k+s±1) (misindexing).
    for shift in [-1i64, 0, 1] {
        let mut sum = [[0.0; 3]; 8];
        let mut n = [0usize; 8];
        for (read, m) in log.iter() {
            assert_eq!(m.step, *read, "a message is read at the step it starts");
            let j = rec.robot_ids.iter().position(|&id| id == m.sender).unwrap();
            for (s_, x) in m.states.iter().enumerate() {
                let k = m.step as i64 + s_ as i64 + shift;
                if k < 0 || k as usize >= rec.states.len() {
                    continue;
                }
                let t = rec.states[k as usize][j].pose;
                sum[s_][0] += (x[0] - t.x).powi(2);
                sum[s_][1] += (x[1] - t.y).powi(2);
                sum[s_][2] += mwmr_model::wrap_angle(x[2] - t.z).powi(2);
                n[s_] += 1;
            }
        }
        for s_ in 0..8 {
            let k = n[s_].max(1) as f64;
            println!(
                "shift {shift:+} s {s_}: rms x {:.4} y {:.4} θ {:.4}",
                (sum[s_][0] / k).sqrt(),
                (sum[s_][1] / k).sqrt(),
                (sum[s_][2] / k).sqrt()
            );
        }
    }
}

fn mean_example(
    name: &str,
    kind: ControllerKind,
    f: &dyn Fn(&mut Scenario),
    seeds: &[u64],
) -> [f64; 5] {
    let mut acc = [0.0; 5];
    for &seed in seeds {
        let mut s = load_scenario(name);
        f(&mut s);
        let rec = run(&s, kind, seed, &mut |_, _| true).unwrap();
        let r = rec.summary.rms;
        let w = rec
            .states
            .iter()
            .flatten()
            .map(|x| common::model().body_velocity(&x.wheel_speeds).z.abs())
            .fold(0.0, f64::max);
        for (a, v) in acc
            .iter_mut()
            .zip([r.x, r.y, r.theta, rec.summary.consensus_error.mean, w])
        {
            *a += v / seeds.len() as f64;
        }
    }
    acc
}

fn print_row(label: &str, a: [f64; 5]) {
    println!(
        "{label:<44} x {:.3} y {:.3} θ {:.3} e_h {:.4} max|ω| {:.1}",
        a[0], a[1], a[2], a[3], a[4]
    );
}

fn wobble_variants() {
    let seeds: Vec<u64> = std::env::var("SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .map_or(vec![1, 2, 3], |n: u64| (1..=n).collect());
    let names: Vec<String> = std::env::var("EXAMPLES").map_or(vec!["example1".into()], |v| {
        v.split(',').map(String::from).collect()
    });
    type Variant = (&'static str, Box<dyn Fn(&mut Scenario)>);
    let variants: Vec<Variant> = vec![
        (
            "literal",
            Box::new(|s: &mut Scenario| s.dmpc.leader_gain = 1.0),
        ),
        (
            "d_i = 1, no obstacles",
            Box::new(|s: &mut Scenario| {
                s.dmpc.leader_gain = 1.0;
                s.obstacles.clear();
            }),
        ),
        (
            "d_i = 1, exact plant",
            Box::new(|s: &mut Scenario| {
                s.dmpc.leader_gain = 1.0;
                s.plant = exact_plant();
            }),
        ),
        (
            "leader gain 3",
            Box::new(|s: &mut Scenario| s.dmpc.leader_gain = 3.0),
        ),
        (
            "leader gain 10",
            Box::new(|s: &mut Scenario| s.dmpc.leader_gain = 10.0),
        ),
        (
            "leader gain 30",
            Box::new(|s: &mut Scenario| s.dmpc.leader_gain = 30.0),
        ),
        (
            "leader gain 100",
            Box::new(|s: &mut Scenario| s.dmpc.leader_gain = 100.0),
        ),
        (
            "leader gain 1e3",
            Box::new(|s: &mut Scenario| s.dmpc.leader_gain = 1e3),
        ),
        (
            "leader gain 1e6",
            Box::new(|s: &mut Scenario| s.dmpc.leader_gain = 1e6),
        ),
        (
            "d_i = 1, θ weight 0 (no heading consensus)",
            Box::new(|s: &mut Scenario| {
                s.dmpc.leader_gain = 1.0;
                s.dmpc.q[2] = 0.0;
            }),
        ),
    ];
    let only = std::env::var("ONLY").ok();
    for name in &names {
        for (label, f) in &variants {
            if only.as_deref().is_some_and(|o| !label.contains(o)) {
                continue;
            }
            print_row(
                &format!("{name} {label}"),
                mean_example(name, ControllerKind::Pso, f.as_ref(), &seeds),
            );
        }
    }
}

/// Example 1 started exactly in formation on the reference with its velocity, exact plant, no
/// obstacles, compensator off: any wobble is made by the consensus loop itself.
fn clean_start() -> Scenario {
    let mut s = load_scenario("example1");
    s.obstacles.clear();
    s.plant = exact_plant();
    s.compensator.enabled = false;
    let r = s.reference.clone().unwrap();
    let p = r.pose(0.0);
    for (spec, h) in s.robots.iter_mut().zip(s.formation.offsets.clone()) {
        spec.position = [p.x + h[0], p.y + h[1]];
        spec.heading = p.z;
        spec.velocity = [1.0, 1.0];
        spec.angular_velocity = 0.0;
    }
    s
}

/// RMS of the heading error's common mode (mean over robots) and of its differential part, and
/// the same for the position error (norm), over samples with t >= from.
fn modes(rec: &mwmr_dmpc::RunRecord, from: f64) -> [f64; 4] {
    let mut acc = [0.0; 4];
    let mut n = 0.0;
    for (k, t) in rec.time.iter().enumerate() {
        if *t + 1e-9 < from {
            continue;
        }
        let m = rec.states[k].len() as f64;
        let errs: Vec<[f64; 3]> = rec.states[k]
            .iter()
            .zip(&rec.desired[k])
            .map(|(x, d)| {
                [
                    x.pose.x - d.x,
                    x.pose.y - d.y,
                    mwmr_model::wrap_angle(x.pose.z - d.z),
                ]
            })
            .collect();
        let mean: Vec<f64> = (0..3)
            .map(|c| errs.iter().map(|e| e[c]).sum::<f64>() / m)
            .collect();
        acc[0] += mean[2].powi(2);
        acc[2] += mean[0].powi(2) + mean[1].powi(2);
        for e in &errs {
            acc[1] += (e[2] - mean[2]).powi(2) / m;
            acc[3] += ((e[0] - mean[0]).powi(2) + (e[1] - mean[1]).powi(2)) / m;
        }
        n += 1.0;
    }
    acc.map(|a| (a / n).sqrt())
}

fn wobble_modes() {
    let literal = |mut s: Scenario| {
        s.dmpc.leader_gain = 1.0;
        s
    };
    let cases: Vec<(&str, Scenario)> = vec![
        ("example1 d_i = 1", literal(load_scenario("example1"))),
        ("example1 default", load_scenario("example1")),
        ("clean start d_i = 1", literal(clean_start())),
        ("clean start, leader gain 10", {
            let mut s = clean_start();
            s.dmpc.leader_gain = 10.0;
            s
        }),
        ("clean start, 2 robots, d_i = 1", {
            let mut s = literal(clean_start());
            s.robots.truncate(2);
            s.formation.offsets.truncate(2);
            s
        }),
        ("clean start, 2 robots, leader gain 10", {
            let mut s = clean_start();
            s.robots.truncate(2);
            s.formation.offsets.truncate(2);
            s.dmpc.leader_gain = 10.0;
            s
        }),
    ];
    for (label, s) in &cases {
        for kind in [ControllerKind::Pso, ControllerKind::Sqp] {
            let rec = run(s, kind, 1, &mut |_, _| true).unwrap();
            let [tc, td, pc, pd] = modes(&rec, 1.0);
            print_summary(&format!("{label} {kind}"), &rec);
            println!(
                "    after 1 s: θ common {tc:.3} differential {td:.3}; position common {pc:.3} differential {pd:.3}"
            );
        }
    }
    // Growth from the clean start: heading common mode per 0.5 s window.
    let rec = run(
        &literal(clean_start()),
        ControllerKind::Sqp,
        1,
        &mut |_, _| true,
    )
    .unwrap();
    for w in 0..24 {
        let (a, b) = (w * 20, (w + 1) * 20);
        let mut mx: f64 = 0.0;
        for k in a..b {
            let m = rec.states[k].len() as f64;
            let c = rec.states[k]
                .iter()
                .zip(&rec.desired[k])
                .map(|(x, d)| mwmr_model::wrap_angle(x.pose.z - d.z))
                .sum::<f64>()
                / m;
            mx = mx.max(c.abs());
        }
        println!(
            "  sqp clean d_i = 1 t {:.1}-{:.1}: max |θ common| {mx:.4}",
            a as f64 * 0.025,
            b as f64 * 0.025
        );
    }
}

fn wobble_leader_gain() {
    let seeds: Vec<u64> = std::env::var("SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .map_or(vec![1, 2, 3, 4, 5, 6], |n: u64| (1..=n).collect());
    let names: Vec<String> = std::env::var("EXAMPLES")
        .map_or(vec!["example1".into(), "example2".into()], |v| {
            v.split(',').map(String::from).collect()
        });
    let kinds: Vec<ControllerKind> =
        std::env::var("KINDS").map_or(vec![ControllerKind::Pso], |v| {
            v.split(',')
                .map(|k| k.parse().expect("pso, sqp or pid"))
                .collect()
        });
    let gains: Vec<f64> = std::env::var("GAINS").map_or(vec![1.0, 3.0, 10.0, 30.0], |v| {
        v.split(',').map(|g| g.parse().expect("a number")).collect()
    });
    for name in &names {
        for &kind in &kinds {
            for &d in &gains {
                let a = mean_example(name, kind, &|s| s.dmpc.leader_gain = d, &seeds);
                print_row(&format!("{name} {kind} d = {d}"), a);
            }
        }
    }
}
