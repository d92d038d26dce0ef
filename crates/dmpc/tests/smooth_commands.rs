//! PSO-DMPC's commands: the wheels' null mode damped by the compensator, and the swarm's
//! step-to-step noise taken out by the Gauss–Newton polish: issue 15's |Δτ| and peak wheel speed.

mod common;

use common::load_scenario;
use mwmr_dmpc::{ControllerKind, Scenario, run};

fn control(s: &Scenario, seed: u64) -> (f64, f64, f64, f64) {
    let r = run(s, ControllerKind::Pso, seed, &mut |_, _| true).expect("runs");
    let c = &r.summary.control;
    assert_eq!(r.summary.safety_violations, 0);
    (
        c.mean_abs_torque_change,
        c.max_wheel_speed,
        r.summary.rms.x,
        r.summary.rms.y,
    )
}

#[test]
fn wheels_spinning_against_one_another_are_damped_not_followed() {
    // Seed 11 of the moving grid: robot 14's wheels drift into the null mode [1, 1, −1, −1]
    // (which moves nothing and which no cost sees) when the compensator follows the plan's
    // wheel speeds whole; ~171 rad/s by 5 s at a body speed of 0.5 m/s (≈ 20 rad/s of wheel).
    let mut s = load_scenario("family/grid-16-1.5m-moving");
    s.duration = 5.0;
    let (_, damped, x, y) = control(&s, 11);
    s.compensator.damp_null_mode = false;
    let (_, followed, x0, y0) = control(&s, 11);
    assert!(
        followed > 120.0,
        "followed: peak wheel speed {followed} rad/s"
    );
    assert!(damped < 60.0, "damped: peak wheel speed {damped} rad/s");
    // Both track to millimetres; the damping costs at most a millimetre or two.
    assert!(
        x < 1.2 * x0 + 0.002 && y < 1.2 * y0 + 0.002,
        "RMS {x}, {y} against {x0}, {y0}"
    );
}

#[test]
fn the_polish_smooths_the_swarms_commands_and_tracks_closer() {
    // Example 1's first 4 s, seeds 1–2: the swarm alone leaves noise in every plan (its best of
    // 10 × 5 is far from the floor of the basin); one Gauss–Newton step takes the plan near the
    // problem's optimum, so consecutive plans agree: mean |Δτ| 0.31 → 0.23 N·m per step.
    let mut s = load_scenario("example1");
    s.duration = 4.0;
    let mean = |s: &Scenario| {
        let runs: Vec<_> = (1..=2).map(|seed| control(s, seed)).collect();
        let m = |f: fn(&(f64, f64, f64, f64)) -> f64| runs.iter().map(f).sum::<f64>() / 2.0;
        (m(|r| r.0), m(|r| r.2), m(|r| r.3))
    };
    assert!(s.dmpc.pso_refine_steps > 0);
    let (smooth, x, y) = mean(&s);
    s.dmpc.pso_refine_steps = 0;
    let (rough, x0, y0) = mean(&s);
    assert!(smooth < 0.8 * rough, "|Δτ| {smooth} polished, {rough} not");
    assert!(x < x0 && y < y0, "RMS {x}, {y} against {x0}, {y0}");
}
