//! The controller interface: what every robot's controller sees and what it returns.
//!
//! A [`Controller`] is one robot's decision maker. It is handed an [`Observation`] holding only
//! what that robot can know (its own measured state, its own offset, the obstacles, the messages
//! received from neighbours at the previous step, and — for the leader alone — the reference),
//! and fills a [`Plan`]: the optimal control sequence `u*(k+s|k)` and the predicted states
//! `x*(k+s|k)` it expects them to produce. The agent around it turns the plan into the message
//! (24)–(25) for the neighbours and into the compensated torque (39)–(42).
//!
//! PSO-DMPC, SQP-DMPC and PID all implement this trait; nothing in it depends on the run loop, so
//! a controller can run in its own process with messages arriving over a network.

use crate::messages::{AgentMessage, RobotId};
use crate::obstacle::Obstacle;
use crate::reference::Reference;
use mwmr_model::{State, Torque};

/// Everything robot `id` knows at step `k`.
#[derive(Clone, Copy, Debug)]
pub struct Observation<'a> {
    /// This robot's id.
    pub id: RobotId,
    /// The step index `k`.
    pub step: u64,
    /// The time `k·t_s` (s).
    pub time: f64,
    /// The robot's own measured state `x_i(k)`.
    pub state: &'a State,
    /// The robot's own formation offset `h_i` in force now (m).
    pub offset: [f64; 2],
    /// The reference trajectory: `Some` for the leader only (Assumption 1).
    pub reference: Option<&'a Reference>,
    /// Messages received from robots within `R_det`, sent at step `k − 1` (at `k = 0`: the
    /// neighbours' initial announcements).
    pub inbox: &'a [&'a AgentMessage],
    /// The known static obstacles.
    pub obstacles: &'a [Obstacle],
}

/// A controller's plan over the horizon. Buffers are reused from step to step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Plan {
    /// `u*(k+s|k)`, `s = 0..N_p` (saturated torques, N·m).
    pub controls: Vec<Torque>,
    /// `x*(k+s|k)`, `s = 0..=N_p`; `states[0]` is the measured `x(k)`.
    pub states: Vec<State>,
}

impl Plan {
    /// The first control `u*(k|k)`, or zero torque for an empty plan.
    pub fn first_control(&self) -> Torque {
        self.controls.first().copied().unwrap_or_else(Torque::zeros)
    }
}

/// The assumed control sequence (24) from a previous one, flat (`4·N_p` torques): `shifted[s] =
/// previous[s + 1]`, the last input repeated. Slices shorter than one input are left unchanged.
pub fn shift_controls(previous: &[f64], shifted: &mut [f64]) {
    let n = previous.len();
    if n < 4 {
        return;
    }
    shifted[..n - 4].copy_from_slice(&previous[4..]);
    shifted[n - 4..].copy_from_slice(&previous[n - 4..]);
}

/// How a solve ended. A solver that stopped at its budget is an outcome, not an error.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SolveStatus {
    /// A convergence test was met.
    Converged,
    /// The iteration budget was used up (PSO always ends here: it has a fixed budget).
    #[default]
    MaxIterations,
    /// The solver failed or did not improve, and the shifted previous plan was used instead.
    Fallback,
}

/// What a solve reports besides the plan.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveStats {
    /// How the solve ended.
    pub status: SolveStatus,
    /// Objective evaluations (PSO) or iterations (SQP) spent.
    pub evaluations: usize,
    /// The cost (26) of the returned plan (`NaN` for controllers without one, such as PID).
    pub cost: f64,
}

/// One robot's controller. Implementations must not read anything but the observation.
pub trait Controller: Send + std::fmt::Debug {
    /// A short name for logs and tables (`"pso"`, `"sqp"`, `"pid"`).
    fn name(&self) -> &'static str;

    /// Computes this step's plan into `plan` (whose buffers are reused) from `obs`.
    fn solve(&mut self, obs: &Observation<'_>, plan: &mut Plan) -> SolveStats;

    /// Whether its collision terms should also avoid each late plan as sent (re-anchored, not
    /// bent to its sender's sensed velocity), beside the bent copy that enters (31). Default no.
    fn avoids_late_plans_as_sent(&self) -> bool {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shift_repeats_the_last_input() {
        let prev: Vec<f64> = (0..12).map(f64::from).collect();
        let mut out = vec![0.0; 12];
        shift_controls(&prev, &mut out);
        let expect = [
            4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 8.0, 9.0, 10.0, 11.0,
        ];
        for (a, b) in out.iter().zip(expect) {
            approx::assert_relative_eq!(*a, b);
        }
        let one = [1.0, 2.0, 3.0, 4.0];
        let mut o = [0.0; 4];
        shift_controls(&one, &mut o);
        for (a, b) in o.iter().zip(one) {
            approx::assert_relative_eq!(*a, b);
        }
    }
}
