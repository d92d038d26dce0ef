//! TEMPORARY: the fleet contract until `mwmr_dmpc::sim::fleet` lands.
#![allow(missing_docs, dead_code, clippy::all)]
use mwmr_dmpc::messages::{AgentMessage, RobotId};
use mwmr_dmpc::sim::run::RunRecord;
use mwmr_dmpc::{ControllerKind, Scenario, SimError};
use mwmr_model::State;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug)]
pub struct AgentInput<'a> {
    pub step: u64,
    pub state: &'a State,
    pub inbox: &'a [AgentMessage],
    pub sensed: &'a [SensedRobot],
}
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensedRobot {
    pub id: RobotId,
    pub position: [f64; 2],
}
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DriveCommand {
    pub feedforward: [f64; 4],
    pub target: State,
}
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AgentReply {
    pub command: DriveCommand,
    pub message: AgentMessage,
    pub solve_time_us: f64,
    pub fallback: bool,
}
pub trait Fleet {
    fn announce(&mut self, states: &[State]) -> Result<Vec<AgentMessage>, SimError>;
    fn step(
        &mut self,
        inputs: &[Option<AgentInput<'_>>],
        replies: &mut [Option<AgentReply>],
    ) -> Result<(), SimError>;
}
#[derive(Debug)]
pub struct RobotAgent;
impl RobotAgent {
    pub fn for_robot(_: &Scenario, _: usize, _: ControllerKind, _: u64) -> Result<Self, SimError> {
        Ok(RobotAgent)
    }
    pub fn announce(&mut self, _: &Scenario, _: &State) -> AgentMessage {
        AgentMessage::default()
    }
    pub fn answer(&mut self, _: &Scenario, _: &AgentInput<'_>) -> AgentReply {
        AgentReply::default()
    }
}
pub fn run_fleet(
    _: &Scenario,
    _: &str,
    _: u64,
    _: &mut dyn Fleet,
    _: &mut dyn FnMut(usize, usize) -> bool,
) -> Result<RunRecord, SimError> {
    Err(SimError::Interrupted)
}
