//! `run --transport`: where the robots' agents run. The options exist in every build, so that a
//! build without the `zenoh` feature can say what it lacks instead of "unknown option".

use mwmr_dmpc::messages::RobotId;

/// Where the agents run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Transport {
    /// In this process: the in-memory fleet (the default).
    #[default]
    Memory,
    /// One `mwmr-sim agent` process per robot over Zenoh; the plants, the radio and the record
    /// stay in this process (needs the `zenoh` feature).
    Zenoh,
}

/// The options of `--transport zenoh` (README, "Distribution").
#[derive(Clone, Debug, clap::Args)]
pub struct ZenohArgs {
    /// A robot whose reply has not come this many milliseconds after the step's samples went
    /// out is counted as a lost message and its drive holds its torque for the step.
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(1..=3_600_000))]
    pub step_timeout_ms: u64,
    /// Endpoint the world listens on, tcp/HOST:PORT (repeatable; default: a free port on
    /// 127.0.0.1). Use tcp/0.0.0.0:PORT for agents on other machines.
    #[arg(long)]
    pub listen: Vec<String>,
    /// Endpoint the world connects to, tcp/HOST:PORT (repeatable), e.g. a zenoh router that
    /// the agents reach too.
    #[arg(long)]
    pub connect: Vec<String>,
    /// Robots whose agents are started by hand (`mwmr-sim agent`, comma-separated ids); the
    /// others are spawned here.
    #[arg(long, value_delimiter = ',')]
    pub external: Vec<RobotId>,
    /// How long to wait for every agent to join (s).
    #[arg(long, default_value_t = 120, value_parser = clap::value_parser!(u64).range(1..=86_400))]
    pub join_timeout_s: u64,
}

impl ZenohArgs {
    /// The first option given that only `--transport zenoh` reads, if any.
    pub fn zenoh_only_option(&self) -> Option<&'static str> {
        if !self.listen.is_empty() {
            Some("--listen")
        } else if !self.connect.is_empty() {
            Some("--connect")
        } else if !self.external.is_empty() {
            Some("--external")
        } else {
            None
        }
    }
}
