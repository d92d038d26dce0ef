//! Measurements behind the choices in `docs/paper-map.md` (run with `--ignored --nocapture`).
mod common;
use common::*;
use dmpc::reference::Reference;
use dmpc::{ControllerKind, run};

#[test]
#[ignore = "measurement, prints figures"]
fn diag_line() {
    let r = Reference::Line {
        start: [0.0, 0.0],
        velocity: [0.3, 0.4],
        heading: std::f64::consts::FRAC_PI_4,
    };
    let mut s = lone_leader(r, 4.0);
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

fn line_uncertain(seed: u64) -> dmpc::Scenario {
    let r = Reference::Line {
        start: [0.0, 0.0],
        velocity: [0.3, 0.4],
        heading: std::f64::consts::FRAC_PI_4,
    };
    let mut s = lone_leader(r, 4.0);
    s.plant = mwmr_model::PlantSettings::default();
    s.seed = seed;
    s
}

fn mean_rms(f: &dyn Fn(&mut dmpc::Scenario), seeds: &[u64]) -> (f64, f64) {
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

#[test]
#[ignore = "measurement, prints figures"]
fn compensator_gains() {
    use dmpc::CompensatorRate::*;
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

#[test]
#[ignore = "measurement, prints figures"]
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
