//! The simulation harness: scenario files, the closed-loop run, its metrics (52)–(53),
//! comparisons over controllers and seeds, and the paper's tables.
//!
//! It depends on the controller library and never the reverse: a controller knows nothing of
//! scenario files or of the run loop.

pub mod animation;
pub mod compare;
pub mod error;
pub mod faults;
pub mod fleet;
pub mod generate;
pub mod metrics;
pub mod network;
pub mod paper;
pub mod run;
pub mod scenario;
pub mod threads;

pub use error::SimError;
pub use faults::{FailureEvent, FailureKind, FailureSpec, SensingSettings};
pub use fleet::{AgentInput, AgentReply, Fleet, MemoryFleet, RobotAgent, SensedRobot};
pub use metrics::{ConsensusStats, ControlStats, Rms, Summary, TimingStats};
pub use network::{MessageStats, NetworkSettings};
pub use run::{RunRecord, build_controller, run, run_fleet, run_with};
pub use scenario::{DMPC_PARTICLES, Preset, RobotSpec, Scenario, ScenarioError};
pub use threads::with_threads;
