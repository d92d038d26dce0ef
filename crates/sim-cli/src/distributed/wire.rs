//! What crosses the wire between the world and the agents, and how.
//!
//! Two owned enums, [`ToAgent`] and [`FromAgent`], encoded as JSON with serde_json's
//! `float_roundtrip` feature (enabled in the workspace), which reads back every finite `f64`
//! bit for bit: the run over Zenoh must equal the in-memory run. JSON keeps the messages
//! readable with any Zenoh tool (`z_sub -k 'mwmr/**'`) at a cost measured in docs/benchmarks.md.
//! A non-finite number (a diverging robot) has no JSON form; it fails to decode and the run
//! stops with an error naming the robot.
//!
//! Key expressions: the world publishes to robot `i` on `mwmr/to/<id>` and hears every agent on
//! `mwmr/from/*`; liveliness tokens `mwmr/alive/world` and `mwmr/alive/robot/<id>` tell each side
//! when the other has gone.

use mwmr_dmpc::messages::{AgentMessage, RobotId};
use mwmr_dmpc::sim::fleet::{AgentReply, SensedRobot};
use mwmr_dmpc::{ControllerKind, Preset, Scenario};
use mwmr_model::State;
use serde::{Deserialize, Serialize};

/// Bumped whenever [`ToAgent`] or [`FromAgent`] change shape.
pub const PROTOCOL: u32 = 1;

/// The world's liveliness token.
pub const WORLD_ALIVE: &str = "mwmr/alive/world";
/// Every agent's messages to the world.
pub const FROM_AGENTS: &str = "mwmr/from/*";
/// Every agent's liveliness token.
pub const AGENTS_ALIVE: &str = "mwmr/alive/robot/*";

/// Where the world publishes to robot `id`.
pub fn to_agent(id: RobotId) -> String {
    format!("mwmr/to/{id}")
}

/// Where robot `id`'s agent publishes.
pub fn from_agent(id: RobotId) -> String {
    format!("mwmr/from/{id}")
}

/// Robot `id`'s liveliness token.
pub fn agent_alive(id: RobotId) -> String {
    format!("mwmr/alive/robot/{id}")
}

/// The robot id at the end of a key expression (`mwmr/alive/robot/3` → 3).
pub fn id_of_key(key: &str) -> Option<RobotId> {
    key.rsplit('/').next()?.parse().ok()
}

/// One step's input to one agent: what its robot measures and receives at step `step`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepInput {
    /// The step `k`.
    pub step: u64,
    /// The robot's sampled state `x_i(k)`.
    pub state: State,
    /// The messages delivered to it for step `k`.
    pub inbox: Vec<AgentMessage>,
    /// The robots its sensors see at step `k`.
    pub sensed: Vec<SensedRobot>,
}

/// From the world to one agent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ToAgent {
    /// The answer to [`FromAgent::Hello`]: how to run, and the hash of the scenario the world
    /// runs (after `preset`), which the agent's own must equal.
    Welcome {
        /// The agent it is for (`whom` of its `Hello`): another agent of the same robot, which
        /// hears it too, ignores it.
        whom: String,
        /// The controller of every robot.
        controller: ControllerKind,
        /// The run's seed.
        seed: u64,
        /// A preset the world applied over the file.
        preset: Option<Preset>,
        /// [`scenario_hash`] of the world's scenario.
        scenario_hash: String,
    },
    /// The world will not run with this agent; the reason is for its user.
    Reject {
        /// The agent it is for (`whom` of its `Hello`).
        whom: String,
        /// Why.
        reason: String,
    },
    /// Announce the initial state (Algorithm 1, line 2).
    Announce {
        /// `x_i(0)`.
        state: State,
    },
    /// Answer step `k`.
    Step(StepInput),
    /// The run is over: exit.
    Stop,
}

/// From one agent to the world.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum FromAgent {
    /// "I am robot `robot`'s agent": sent until a [`ToAgent::Welcome`] comes.
    Hello {
        /// The robot.
        robot: RobotId,
        /// [`PROTOCOL`] of the agent's build.
        protocol: u32,
        /// The agent's host name and process id, for messages.
        whom: String,
    },
    /// The agent has loaded the scenario and built its controller.
    Ready {
        /// The robot.
        robot: RobotId,
        /// [`scenario_hash`] of the agent's scenario (after the world's preset).
        scenario_hash: String,
    },
    /// The agent could not start (its scenario disagrees, its settings fail); it exits.
    Failed {
        /// The robot.
        robot: RobotId,
        /// Why, as the agent printed it.
        reason: String,
    },
    /// The answer to [`ToAgent::Announce`].
    Announced {
        /// The robot.
        robot: RobotId,
        /// Its `k = 0` message.
        message: AgentMessage,
    },
    /// The answer to step `step`.
    Reply {
        /// The robot.
        robot: RobotId,
        /// The step answered.
        step: u64,
        /// The reply.
        reply: AgentReply,
    },
}

impl FromAgent {
    /// The robot that sent it.
    pub fn robot(&self) -> RobotId {
        match self {
            FromAgent::Hello { robot, .. }
            | FromAgent::Ready { robot, .. }
            | FromAgent::Failed { robot, .. }
            | FromAgent::Announced { robot, .. }
            | FromAgent::Reply { robot, .. } => *robot,
        }
    }
}

/// Encodes a message for the wire.
///
/// ## Errors
/// Never for these types in practice (serde_json fails only on maps with non-string keys); a
/// non-finite number is written as `null` and fails at [`decode`].
pub fn encode<T: Serialize + ?Sized>(message: &T) -> Result<Vec<u8>, String> {
    serde_json::to_vec(message).map_err(|e| format!("encoding a message: {e}"))
}

/// Decodes a message from the wire.
///
/// ## Errors
/// Bytes that are not a message of this protocol.
pub fn decode<'a, T: Deserialize<'a>>(bytes: &'a [u8]) -> Result<T, String> {
    serde_json::from_slice(bytes).map_err(|e| format!("a message that does not decode: {e}"))
}

/// The robot a message that does not decode comes from, if its JSON names one: a reply with a
/// non-finite number (written as `null`) still says whose it is.
pub fn claimed_robot(bytes: &[u8]) -> Option<RobotId> {
    let v: serde_json::Value = serde_json::from_slice(bytes).ok()?;
    let robot = v.as_object()?.values().next()?.get("robot")?.as_u64()?;
    RobotId::try_from(robot).ok()
}

/// A stable hash of everything in a scenario (64-bit FNV-1a over its JSON form, as 16 hex
/// digits): the same on every machine and build, unlike `std`'s hasher. Two files that load to
/// the same scenario, whatever their layout, hash the same.
pub fn scenario_hash(scenario: &Scenario) -> String {
    let text = serde_json::to_vec(scenario).unwrap_or_default();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use mwmr_model::{Pose, WheelSpeeds};

    /// Finite doubles from every corner of the format (subnormals, huge, tiny, negative zero)
    /// from a fixed xorshift sequence of bit patterns.
    fn doubles(n: usize) -> Vec<f64> {
        let mut s: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut out = vec![
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            -f64::MAX,
            0.1,
        ];
        while out.len() < n {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let v = f64::from_bits(s);
            if v.is_finite() {
                out.push(v);
            }
        }
        out
    }

    #[test]
    fn every_finite_double_round_trips_bit_for_bit() {
        let v = doubles(20_000);
        let message = AgentMessage {
            sender: 3,
            step: 17,
            offset: [v[0], v[1]],
            controls: v[2..402]
                .chunks(4)
                .map(|c| [c[0], c[1], c[2], c[3]])
                .collect(),
            states: v[402..1102]
                .chunks(7)
                .map(|c| [c[0], c[1], c[2], c[3], c[4], c[5], c[6]])
                .collect(),
            reference: v[1102..1402]
                .chunks(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect(),
            hops: 2,
            collision_only: false,
        };
        let state = State::new(
            Pose::new(v[1402], v[1403], v[1404]),
            WheelSpeeds::new(v[1405], v[1406], v[1407], v[1408]),
        );
        let input = ToAgent::Step(StepInput {
            step: 17,
            state,
            inbox: vec![message.clone(), message],
            sensed: Vec::new(),
        });
        let back: ToAgent = decode(&encode(&input).expect("encodes")).expect("decodes");
        let bits = |m: &ToAgent| format!("{m:?}");
        assert_eq!(bits(&back), bits(&input));
        // Debug prints the shortest decimal that reads back to the same double, so also compare
        // the bits themselves.
        let all: Vec<u64> = v[1409..].iter().map(|x| x.to_bits()).collect();
        let back: Vec<f64> = decode(&encode(&v[1409..]).expect("encodes")).expect("decodes");
        assert_eq!(back.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), all);
    }

    #[test]
    fn a_non_finite_number_fails_to_decode_but_names_its_robot() {
        let reply = FromAgent::Reply {
            robot: 3,
            step: 12,
            reply: AgentReply {
                command: Default::default(),
                message: AgentMessage::default(),
                solve_time_us: f64::NAN,
                fallback: false,
            },
        };
        let bytes = encode(&reply).expect("encodes");
        assert!(decode::<FromAgent>(&bytes).is_err());
        assert_eq!(claimed_robot(&bytes), Some(3));
        assert_eq!(claimed_robot(b"not json"), None);
        assert_eq!(claimed_robot(br#"{"Reply": {"step": 1}}"#), None);
    }

    #[test]
    fn the_hash_sees_any_change_and_ignores_layout() {
        let a = Scenario::default();
        let mut b = a.clone();
        assert_eq!(scenario_hash(&a), scenario_hash(&b));
        b.dmpc.horizon += 1;
        assert_ne!(scenario_hash(&a), scenario_hash(&b));
        assert_eq!(scenario_hash(&a).len(), 16);
    }

    #[test]
    fn ids_come_from_the_last_key_segment() {
        assert_eq!(id_of_key(&agent_alive(12)), Some(12));
        assert_eq!(id_of_key(&from_agent(7)), Some(7));
        assert_eq!(id_of_key("mwmr/from/x"), None);
    }
}
