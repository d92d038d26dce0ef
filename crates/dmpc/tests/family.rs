//! The scenario family of `scenarios/family/` (written by `scripts/family`): every file loads and
//! validates; a short run of the 4 × 4 grid keeps the headings, the case whose headings spun
//! full turns while a neighbour's planned rotation was a target in (31); and short runs of seven
//! shapes meet the PSO-DMPC targets against SQP-DMPC on the same runs.

mod common;

use common::{load_scenario, repo_root};
use mwmr_dmpc::{ControllerKind, NeighbourHeading, PsoBasis, run};

#[test]
fn every_family_scenario_loads_and_validates() {
    let dir = repo_root().join("scenarios/family");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).expect("scenarios/family exists") {
        let path = entry.expect("readable").path();
        if path.extension().is_some_and(|e| e == "toml") {
            let s = mwmr_dmpc::Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(matches!(s.robots.len(), 4 | 16 | 64), "{}", path.display());
            n += 1;
        }
    }
    assert!(n >= 30, "{n} family scenarios");
}

/// Largest |e_θ| (rad) over the run.
fn max_heading_error(scenario: &mwmr_dmpc::Scenario) -> f64 {
    let record = run(scenario, ControllerKind::Pso, 1, &mut |_, _| true).expect("runs");
    assert_eq!(record.summary.safety_violations, 0);
    record
        .errors
        .iter()
        .flatten()
        .map(|e| e.z.abs())
        .fold(0.0, f64::max)
}

#[test]
fn heading_spin_grid_of_16_keeps_its_headings() {
    // The paper's search without the relayed reference, where the cause shows alone.
    let mut s = load_scenario("family/grid-16-1m-line");
    s.duration = 2.0;
    s.dmpc.reference_relay_gain = 0.0;
    s.dmpc.pso_basis = PsoBasis::Wheel;
    s.dmpc.pso_feedback_seed = false;
    s.dmpc.pso_penalty_smoothing = 0.0;
    let hold = max_heading_error(&s);
    assert!(
        hold < 0.6,
        "max |e_θ| {hold} rad with neighbour_heading = hold"
    );
    // The paper's (31) on the same start: the common rotation takes over within two seconds.
    s.dmpc.neighbour_heading = NeighbourHeading::Trajectory;
    let trajectory = max_heading_error(&s);
    assert!(
        trajectory > 1.0,
        "max |e_θ| {trajectory} rad with the paper's (31)"
    );
    // With the defaults every follower also hears the reference, which anchors the common
    // rotation even with the paper's neighbour headings.
    let mut d = load_scenario("family/grid-16-1m-line");
    d.duration = 2.0;
    d.dmpc.neighbour_heading = NeighbourHeading::Trajectory;
    let relayed = max_heading_error(&d);
    assert!(
        relayed < 0.6,
        "max |e_θ| {relayed} rad with the relay and the paper's (31)"
    );
}

/// The targets against SQP-DMPC on the same short run: RMS x, y ≤ 1.5 × SQP + 0.02 m,
/// RMS θ ≤ max(2 × SQP, 0.05 rad), no violation, mean |Δτ| ≤ 2 × SQP + 0.02 N·m.
#[test]
fn family_shapes_on_short_runs_track_as_sqp_dmpc_does() {
    for name in [
        "grid-4-1m-line",
        "line-4-1m-line",
        "wedge-4-2m-line",
        "circle-4-1m-line",
        "wedge-16-1.5m-obstacles",
        "grid-16-1.5m-path",
        "wedge-16-1.5m-moving",
    ] {
        let mut s = load_scenario(&format!("family/{name}"));
        s.duration = 3.0;
        let pso = run(&s, ControllerKind::Pso, 1, &mut |_, _| true).expect("runs");
        let sqp = run(&s, ControllerKind::Sqp, 1, &mut |_, _| true).expect("runs");
        let (p, q) = (&pso.summary, &sqp.summary);
        assert_eq!(p.safety_violations, 0, "{name}");
        assert!(
            p.rms.x <= 1.5 * q.rms.x + 0.02,
            "{name}: x {} against {}",
            p.rms.x,
            q.rms.x
        );
        assert!(
            p.rms.y <= 1.5 * q.rms.y + 0.02,
            "{name}: y {} against {}",
            p.rms.y,
            q.rms.y
        );
        assert!(
            p.rms.theta <= (2.0 * q.rms.theta).max(0.05),
            "{name}: θ {} against {}",
            p.rms.theta,
            q.rms.theta
        );
        let (dp, dq) = (
            p.control.mean_abs_torque_change,
            q.control.mean_abs_torque_change,
        );
        assert!(dp <= 2.0 * dq + 0.02, "{name}: |Δτ| {dp} against {dq}");
    }
}
