//! Scenario builders shared by the closed-loop tests.
#![allow(dead_code)]

use mwmr_dmpc::reference::Reference;
use mwmr_dmpc::{Formation, RobotSpec, Scenario};
use mwmr_model::{PlantSettings, UncertaintyMode, UncertaintySettings};

/// A robot at `position` with `heading`, at rest.
pub fn robot(id: u32, position: [f64; 2], heading: f64, leader: bool) -> RobotSpec {
    RobotSpec {
        id,
        position,
        heading,
        velocity: [0.0, 0.0],
        angular_velocity: 0.0,
        leader,
    }
}

/// A plant without uncertainty or disturbance.
pub fn exact_plant() -> PlantSettings {
    PlantSettings {
        uncertainty: UncertaintySettings {
            mode: UncertaintyMode::None,
            ..UncertaintySettings::default()
        },
        ..PlantSettings::default()
    }
}

/// One leader alone on `reference`, starting at the reference's initial pose, exact plant.
pub fn lone_leader(reference: Reference, duration: f64) -> Scenario {
    let p = reference.pose(0.0);
    Scenario {
        name: "lone-leader".into(),
        duration,
        robots: vec![robot(1, [p.x, p.y], p.z, true)],
        formation: Formation {
            offsets: vec![[0.0, 0.0]],
            changes: vec![],
        },
        reference: Some(reference),
        plant: exact_plant(),
        ..Scenario::default()
    }
}

/// RMS position error (m) against `desired` over samples with `t >= from`.
pub fn position_rms_after(record: &mwmr_dmpc::RunRecord, from: f64) -> f64 {
    let mut sum = 0.0;
    let mut n = 0usize;
    for (k, t) in record.time.iter().enumerate() {
        if *t + 1e-9 < from {
            continue;
        }
        for (x, d) in record.states[k].iter().zip(&record.desired[k]) {
            sum += (x.pose.x - d.x).powi(2) + (x.pose.y - d.y).powi(2);
            n += 1;
        }
    }
    (sum / n.max(1) as f64).sqrt()
}
