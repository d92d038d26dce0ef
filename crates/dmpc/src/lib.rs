//! Distributed model predictive control of mecanum-wheeled robot formations
//! (Zhang & Zhang, §2.2–§4).
//!
//! Two layers, the arrows pointing one way (`sim` → controllers → `mwmr_model`, `mwmr_pso`):
//!
//! * **The controller library.** Every robot is an [`Agent`]: it knows its own measured state,
//!   its formation offset, the obstacles, the messages its neighbours within the detection range
//!   sent at the previous step and — the leader alone — the reference. From these it solves its
//!   own finite-horizon problem (26)–(33) ([`problem`]) with the PSO of Algorithm 2 or a baseline
//!   ([`controllers`]), corrects the applied torque with the double closed-loop compensator
//!   (39)–(42) ([`compensator`]), and broadcasts its assumed trajectory (24)–(25) ([`messages`]).
//!   Nothing here reads a scenario file or another robot's state.
//! * **The simulation harness** ([`sim`]): scenario files, the closed-loop run of every agent
//!   against its uncertain plant, the metrics (52)–(53), comparisons and the paper's tables.

#![warn(missing_docs)]

pub mod agent;
pub mod compensator;
pub mod controller;
pub mod controllers;
pub mod error;
pub mod formation;
pub mod messages;
pub mod neighbours;
pub mod obstacle;
pub mod problem;
pub mod reference;
pub mod seed;
pub mod settings;
pub mod sim;

pub use agent::{Agent, AgentOutput};
pub use compensator::Compensator;
pub use controller::{Controller, Observation, Plan, SolveStats, SolveStatus};
pub use controllers::{PidController, PsoDmpc, SqpController};
pub use error::DmpcError;
pub use formation::{Formation, FormationChange};
pub use messages::{AgentMessage, RobotId};
pub use neighbours::NeighbourGrid;
pub use obstacle::Obstacle;
pub use problem::Problem;
pub use reference::{PathSegment, Reference};
pub use settings::{
    CompensatorRate, CompensatorSettings, ControllerKind, DmpcSettings, NeighbourHeading, PidPlan,
    PidSettings, PsoBasis, SqpSettings,
};
pub use sim::{
    ConsensusStats, DMPC_PARTICLES, FailureKind, FailureSpec, Preset, Rms, RobotSpec, RunRecord,
    Scenario, ScenarioError, SimError, Summary, TimingStats, build_controller, run, run_with,
};
