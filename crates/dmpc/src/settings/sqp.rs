//! Settings of the SQP-DMPC baseline.

use crate::error::DmpcError;
use serde::{Deserialize, Serialize};

/// Settings of the SQP optimizer (paper §4: random initial guess in the torque box,
/// `I_max = 30`, termination `ε = 10⁻²⁰`, which is below double precision; see `tolerance`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SqpSettings {
    /// Maximum SQP iterations `I_max`. Paper: 30.
    pub max_iterations: usize,
    /// Termination tolerance on the predicted and the accepted relative cost decrease and on the
    /// relative step. The paper's 10⁻²⁰ is below double precision (a cost of 10³ cannot change by
    /// less than about 10⁻¹³); our choice 10⁻⁸.
    pub tolerance: f64,
    /// Start from the shifted previous solution instead of a random guess in the torque box
    /// (the paper's initial guess). Default false, as in the paper.
    pub warm_start: bool,
    /// Distance (m) beyond `R_coll`/`R_obs` within which a collision or obstacle term joins the
    /// QP's working set (see the module docs). Default 0.25: more than a robot moves over the
    /// horizon between two iterations in practice.
    pub penalty_margin: f64,
    /// With network faults, also avoid each late plan as sent (re-anchored at its sender's
    /// sensed position, not bent to its velocity), beside the bent copy: SQP-DMPC's plans sit on
    /// the penalty's edge of whichever guess they get. Default true; no effect on the paper's
    /// network (docs/paper-map.md, "Faults").
    pub late_plan_as_sent: bool,
    /// Armijo constant `σ` of the line search. Default 10⁻⁴.
    pub armijo: f64,
    /// Maximum halvings of the step in the line search. Default 12.
    pub max_backtracks: usize,
    /// Iteration limit of each clarabel QP solve. Default 50 (clarabel's own default is 200;
    /// these small QPs take 8–15).
    pub qp_max_iterations: u32,
    /// Also run from the shifted previous solution and from zero torques, keeping the lowest true
    /// cost (26). Default true (docs/paper-map.md, §4 "initial guess").
    pub multi_start: bool,
}

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            max_iterations: 30,
            tolerance: 1e-8,
            warm_start: false,
            penalty_margin: 0.25,
            late_plan_as_sent: true,
            armijo: 1e-4,
            max_backtracks: 12,
            qp_max_iterations: 50,
            multi_start: true,
        }
    }
}

impl SqpSettings {
    /// Checks every field.
    ///
    /// ## Errors
    /// [`DmpcError::InvalidSetting`] naming the first bad field.
    pub fn validate(&self) -> Result<(), DmpcError> {
        let bad = |field, expected| Err(DmpcError::InvalidSetting { field, expected });
        if self.max_iterations == 0 {
            return bad("sqp.max_iterations", "at least one iteration");
        }
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return bad("sqp.tolerance", "a finite value ≥ 0");
        }
        if !(self.penalty_margin.is_finite() && self.penalty_margin >= 0.0) {
            return bad("sqp.penalty_margin", "a finite distance ≥ 0 (m)");
        }
        if !(self.armijo > 0.0 && self.armijo < 1.0) {
            return bad("sqp.armijo", "a value in (0, 1)");
        }
        if self.qp_max_iterations == 0 {
            return bad("sqp.qp_max_iterations", "at least one iteration");
        }

        Ok(())
    }
}
