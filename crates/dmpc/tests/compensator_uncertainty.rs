//! The double closed-loop compensator (39)–(42) lowers the tracking error under the model
//! uncertainty and input disturbance of §4, compared with no compensation, over several seeds.

mod common;

use common::{diagonal_line, lone_leader, position_rms_after};
use mwmr_dmpc::{ControllerKind, run};
use mwmr_model::PlantSettings;

fn rms(seed: u64, enabled: bool) -> f64 {
    let mut s = lone_leader(diagonal_line(), 3.0);
    s.plant = PlantSettings::default();
    s.compensator.enabled = enabled;
    let rec = run(&s, ControllerKind::Pso, seed, &mut |_, _| true).expect("valid");
    position_rms_after(&rec, 1.0)
}

#[test]
fn compensation_lowers_the_tracking_error_under_uncertainty() {
    let seeds = [21, 22, 23, 24, 25, 26];
    let on: f64 = seeds.iter().map(|&s| rms(s, true)).sum::<f64>() / seeds.len() as f64;
    let off: f64 = seeds.iter().map(|&s| rms(s, false)).sum::<f64>() / seeds.len() as f64;
    // Measured: 0.0109 m with, 0.0126 m without (PSO-DMPC's defaults; its feedback seed already
    // tracks well, so the compensator's share is smaller than with the paper's search).
    assert!(on < 0.9 * off, "with {on:.4} m, without {off:.4} m");
}
