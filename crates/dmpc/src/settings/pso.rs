//! PSO-DMPC's search space ([`DmpcSettings::pso_basis`](super::DmpcSettings::pso_basis)).

use serde::{Deserialize, Serialize};

/// The coordinates of one step's torque that the swarm searches.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PsoBasis {
    /// Three body-frame generalised forces, `u = f_x [1,1,1,1] + f_y [−1,1,1,−1] +
    /// f_θ [−1,1,−1,1]`, each in the torque range: no null mode `[1,1,−1,−1]` that moves nothing.
    #[default]
    Body,
    /// The four wheel torques (the paper).
    Wheel,
}
