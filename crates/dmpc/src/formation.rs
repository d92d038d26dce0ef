//! Formation patterns `P^d = [p_1^d, …, p_M^d]` and their schedule (paper §2.2, eq (19)).
//!
//! An offset `h_i = [h_xi, h_yi, 0]` is expressed in the formation frame `X_f O_f Y_f`, whose
//! origin is the formation centre that the reference trajectory `x_r` describes. Eq (19) adds
//! `h_i` to world-frame states without a rotation, so the formation frame is parallel to the world
//! frame: offsets do not turn with the reference heading. That reading is also the only one the
//! information structure allows: a follower does not know `θ_r` (Assumption 1), so it could not
//! rotate its own offset.
//!
//! Offsets are listed in the order of the scenario's robots. A formation may change during a run
//! (Example 3 switches from a triangle to a rectangle): each robot switches its own `h_i` at the
//! scheduled time and announces it in its messages.

use serde::{Deserialize, Serialize};

/// A change of formation at `time` (s) to new `offsets` (m, one per robot).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FormationChange {
    /// Simulation time of the switch (s), non-negative.
    pub time: f64,
    /// The new offsets `h_i` (m), one per robot, in robot order.
    pub offsets: Vec<[f64; 2]>,
}

/// The formation: initial offsets and a schedule of changes (sorted by time).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Formation {
    /// Offsets `h_i` (m) from the formation centre, one per robot, in robot order.
    pub offsets: Vec<[f64; 2]>,
    /// Formation changes, in increasing time.
    #[serde(default)]
    pub changes: Vec<FormationChange>,
}

impl Formation {
    /// The offsets in force at time `t`: those of the last change with `time <= t`.
    pub fn offsets_at(&self, t: f64) -> &[[f64; 2]] {
        self.changes
            .iter()
            .rev()
            .find(|c| c.time <= t)
            .map_or(self.offsets.as_slice(), |c| c.offsets.as_slice())
    }

    /// Robot `index`'s offset at time `t`, or `None` if the index is out of range.
    pub fn offset_at(&self, index: usize, t: f64) -> Option<[f64; 2]> {
        self.offsets_at(t).get(index).copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedule_switches_at_the_given_time() {
        let f = Formation {
            offsets: vec![[0.0, 0.0], [1.0, 0.0]],
            changes: vec![FormationChange {
                time: 10.0,
                offsets: vec![[0.0, 1.0], [0.0, -1.0]],
            }],
        };
        assert_eq!(f.offset_at(1, 9.999), Some([1.0, 0.0]));
        assert_eq!(f.offset_at(1, 10.0), Some([0.0, -1.0]));
        assert_eq!(f.offset_at(2, 0.0), None);
    }
}
