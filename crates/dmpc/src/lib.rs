//! Distributed model predictive control of mecanum-wheeled robot formations
//! (Zhang & Zhang, §2.2–§4).
//!
//! Every robot is an agent: it knows its own measured state, its formation offset, the obstacles,
//! the messages its neighbours within the detection range sent at the previous step and — the
//! leader alone — the reference trajectory. From these it solves its own finite-horizon problem
//! (26)–(33) ([`cost`]), with the PSO of Algorithm 2 or a baseline ([`controller`]), corrects the
//! applied torque with the double closed-loop compensator (39)–(42), and broadcasts its assumed
//! trajectory (24)–(25) ([`messages`]).

#![warn(missing_docs)]

pub mod agent;
pub mod compare;
pub mod compensator;
pub mod controller;
pub mod cost;
pub mod error;
pub mod formation;
pub mod messages;
pub mod metrics;
pub mod neighbours;
pub mod obstacle;
pub mod paper;
pub mod pid;
pub mod pso_dmpc;
pub mod reference;
pub mod run;
pub mod scenario;
pub mod settings;
pub mod sqp;

pub use agent::{Agent, AgentOutput};
pub use compensator::Compensator;
pub use controller::{Controller, Observation, Plan, SolveStats, SolveStatus};
pub use cost::Problem;
pub use error::DmpcError;
pub use formation::{Formation, FormationChange};
pub use messages::{AgentMessage, RobotId};
pub use metrics::{ConsensusStats, Rms, Summary, TimingStats};
pub use neighbours::NeighbourGrid;
pub use obstacle::Obstacle;
pub use pso_dmpc::PsoDmpc;
pub use reference::{PathSegment, Reference};
pub use run::{RunRecord, build_controller, run, run_with};
pub use scenario::{RobotSpec, Scenario, ScenarioError};
pub use settings::{CompensatorRate, CompensatorSettings, ControllerKind, DmpcSettings};
