//! The paper's RMS tracking errors (52), Tables 4, 7 and 10, for comparison with our runs.
//!
//! The tables print the unit "m" for all three rows; the heading row `‖e_θ‖_RMS` is in rad.

use crate::settings::ControllerKind;
use crate::sim::metrics::Rms;
use serde::Serialize;

/// One of the paper's RMS tables.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PaperTable {
    /// The table number (4, 7 or 10).
    pub table: u32,
    /// The example it belongs to (1, 2 or 3).
    pub example: u32,
    /// RMS errors per controller (PID, SQP-MPC, PSO-MPC columns).
    pub rows: Vec<(ControllerKind, Rms)>,
}

impl PaperTable {
    /// The paper's RMS errors of `controller`.
    pub fn rms(&self, controller: ControllerKind) -> Option<Rms> {
        self.rows
            .iter()
            .find(|(c, _)| *c == controller)
            .map(|(_, r)| *r)
    }
}

const fn rms(x: f64, y: f64, theta: f64) -> Rms {
    Rms { x, y, theta }
}

/// Table `table` (4, 7 or 10) of the paper, or `None` for any other number.
///
/// ```
/// use mwmr_dmpc::{sim::paper::paper_table, ControllerKind};
/// let t = paper_table(4).unwrap();
/// assert_eq!(t.example, 1);
/// assert!(t.rms(ControllerKind::Pso).unwrap().x < t.rms(ControllerKind::Pid).unwrap().x);
/// ```
pub fn paper_table(table: u32) -> Option<PaperTable> {
    use ControllerKind::{Pid, Pso, Sqp};
    let (example, pid, sqp, pso) = match table {
        4 => (
            1,
            rms(0.1166, 0.1448, 0.0145),
            rms(0.1200, 0.1102, 0.0103),
            rms(0.0883, 0.0845, 0.0125),
        ),
        7 => (
            2,
            rms(0.0513, 0.0460, 0.1135),
            rms(0.0673, 0.0575, 0.0922),
            rms(0.0408, 0.0458, 0.0881),
        ),
        10 => (
            3,
            rms(0.1536, 0.0974, 0.1199),
            rms(0.1552, 0.1019, 0.1208),
            rms(0.1531, 0.0989, 0.1188),
        ),
        _ => return None,
    };
    Some(PaperTable {
        table,
        example,
        rows: vec![(Pid, pid), (Sqp, sqp), (Pso, pso)],
    })
}
