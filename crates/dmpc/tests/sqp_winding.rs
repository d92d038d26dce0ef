//! Regression: SQP-DMPC spun its robots (|ω| up to 128 rad/s, heading RMS 0.39 rad) and in
//! Example 2 drove MWMR-2 0.10 m into the obstacle, because one local descent from the paper's
//! random initial guess stays in that guess's *winding* of the wrapped heading error (a plan
//! turning ±2π over the horizon is a local minimum of (26)); the spinning robot then drifted into
//! the disc. The test: a lone robot on an exact plant passes a disc beside its line; it must not
//! turn at all. Fixed by also starting from the shifted previous solution and from zero torques and
//! keeping the lowest true cost (`SqpSettings::multi_start`).
#![deny(clippy::float_cmp)]

mod common;

use common::{lone_leader, model};
use mwmr_dmpc::reference::Reference;
use mwmr_dmpc::{ControllerKind, Obstacle, Scenario};

/// A disc whose surface the reference line `y = 0` passes at 0.25 m, inside `R_obs` = 0.3 m.
fn obstacle() -> Obstacle {
    Obstacle::Circle {
        center: [1.5, 0.55],
        radius: 0.3,
    }
}

fn line() -> Reference {
    Reference::Line {
        start: [0.0, 0.0],
        velocity: [0.5, 0.0],
        heading: 0.0,
    }
}

#[test]
fn sqp_passes_an_obstacle_beside_its_line_without_spinning() {
    let scenario = Scenario {
        name: "sqp-winding".into(),
        obstacles: vec![obstacle()],
        ..lone_leader(line(), 4.0)
    };
    let record = mwmr_dmpc::run(&scenario, ControllerKind::Sqp, 2, &mut |_, _| true).expect("runs");
    let model = model();
    let mut max_omega = 0.0_f64;
    let mut min_clearance = f64::INFINITY;
    for states in &record.states {
        let x = &states[0];
        max_omega = max_omega.max(model.body_velocity(&x.wheel_speeds).z.abs());
        min_clearance = min_clearance.min(obstacle().clearance(&x.pose.xy()));
    }
    // The line needs no turning at all (with `multi_start = false` this run spins at 24 rad/s,
    // heading RMS 0.061 rad); the penalty (33) keeps the robot near `R_obs` from the surface.
    assert!(max_omega < 1.0, "spins at {max_omega} rad/s");
    assert!(min_clearance > 0.25, "clearance {min_clearance}");
    assert!(
        record.summary.rms.theta < 0.01,
        "θ RMS {}",
        record.summary.rms.theta
    );
}
