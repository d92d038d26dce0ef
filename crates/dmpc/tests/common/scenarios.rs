//! Scenario builders for the closed-loop tests, the reference lines they share, the example files
//! under `scenarios/`, and a score of a run.

use mwmr_dmpc::{Formation, Reference, RobotSpec, RunRecord, Scenario};
use mwmr_model::{PlantSettings, UncertaintyMode, UncertaintySettings};
use std::path::PathBuf;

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

/// 0.5 m/s from the origin along the diagonal `(0.3, 0.4) t`, heading π/4 held.
pub fn diagonal_line() -> Reference {
    Reference::Line {
        start: [0.0, 0.0],
        velocity: [0.3, 0.4],
        heading: std::f64::consts::FRAC_PI_4,
    }
}

/// 0.3 m/s from the origin along `x`, heading 0.
pub fn line_along_x() -> Reference {
    Reference::Line {
        start: [0.0, 0.0],
        velocity: [0.3, 0.0],
        heading: 0.0,
    }
}

/// RMS position error (m) against `desired` over samples with `t >= from`.
pub fn position_rms_after(record: &RunRecord, from: f64) -> f64 {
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

/// The workspace root (where `scenarios/` and `docs/` are).
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The scenario file `scenarios/<name>.toml`.
pub fn scenario_path(name: &str) -> PathBuf {
    repo_root().join("scenarios").join(format!("{name}.toml"))
}

/// The paper's example `n` (1–3): `scenarios/example<n>.toml`.
pub fn example_path(n: u32) -> PathBuf {
    scenario_path(&format!("example{n}"))
}

/// `scenarios/<name>.toml`, loaded; panics with the loader's message if it does not load.
pub fn load_scenario(name: &str) -> Scenario {
    let path = scenario_path(name);
    Scenario::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}
