//! What a robot transmits to its neighbours (paper Algorithm 1, lines 7–8; eqs (24)–(25)).
//!
//! A message is the *only* way a robot learns of another. It is built by the sender at the end
//! of its step `k − 1`, from that step's optimal plan, and is read by receivers at step `k`:
//! - `controls[s] = û(k + s | k)`, `s = 0..N_p` — the assumed control sequence (24): the previous
//!   optimum shifted by one step, with its last input repeated;
//! - `states[s] = x̂(k + s | k)`, `s = 0..=N_p` — the assumed state trajectory (25) that those
//!   controls produce from the sender's predicted state for step `k`.
//!
//! So a receiver never sees the sender's *current* state: only what the sender predicted one step
//! earlier. At `k = 0` (Algorithm 1, line 2) every robot announces its initial state with zero
//! controls. Messages are plain serde data so that they can cross process and machine boundaries
//! unchanged.

use serde::{Deserialize, Serialize};

/// Identifier of a robot (unique within a scenario).
pub type RobotId = u32;

/// One robot's broadcast for step `step`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AgentMessage {
    /// The sender's id.
    pub sender: RobotId,
    /// The step `k` at which the assumed trajectories start (built at step `k − 1`).
    pub step: u64,
    /// The sender's formation offset `h_j` (m) in force when it sent the message.
    pub offset: [f64; 2],
    /// Assumed controls `û_j(k + s | k)`, `s = 0..N_p` (N·m per wheel).
    pub controls: Vec<[f64; 4]>,
    /// Assumed states `x̂_j(k + s | k)`, `s = 0..=N_p`: `(x, y, θ, q̇1..q̇4)`.
    pub states: Vec<[f64; 7]>,
}

impl AgentMessage {
    /// The sender's assumed position `p̂_j(k + s | k)` (m), if `s` is within the horizon.
    pub fn position(&self, s: usize) -> Option<[f64; 2]> {
        self.states.get(s).map(|x| [x[0], x[1]])
    }

    /// The sender's assumed pose `(x, y, θ)` at `k + s`, if `s` is within the horizon.
    pub fn pose(&self, s: usize) -> Option<[f64; 3]> {
        self.states.get(s).map(|x| [x[0], x[1], x[2]])
    }
}
