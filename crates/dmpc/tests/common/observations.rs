//! What a controller is handed at one step, for tests that call controllers directly.

use mwmr_dmpc::{Observation, Obstacle, Reference};
use mwmr_model::{RobotParams, State};

/// What robot 1 observes as a leader alone at offset 0: its `state` at `step` (time `step · t_s`
/// with Table 1's `t_s`), the `reference`, the `obstacles`, and no messages. Tests that need an
/// inbox, another time or another offset override the field (`Observation { inbox, ..obs }`).
pub fn lone_leader_observation<'a>(
    step: u64,
    state: &'a State,
    reference: &'a Reference,
    obstacles: &'a [Obstacle],
) -> Observation<'a> {
    Observation {
        id: 1,
        step,
        time: step as f64 * RobotParams::default().sample_time,
        state,
        offset: [0.0, 0.0],
        reference: Some(reference),
        inbox: &[],
        obstacles,
    }
}
