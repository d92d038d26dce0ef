//! Scenarios: everything a run needs, as a TOML file whose every section defaults to the paper.
//!
//! The format is documented in `docs/scenarios.md`. Here are the [`Scenario`] and its reading
//! and writing; [`Scenario::validate`] is in `validate.rs`, the [`ScenarioError`] in `error.rs`,
//! and the dotted paths of fields ([`FieldPath`]) with the search of a field's line in
//! `fields.rs`.

mod error;
mod fields;
mod lengths;
mod preset;
mod validate;

pub use error::{ScenarioError, ScenarioErrorDetail};
pub use fields::{FieldPath, FieldPathError, FieldSegment};
pub use preset::Preset;
pub(crate) use validate::{finite, non_negative, positive};

use crate::formation::Formation;
use crate::messages::RobotId;
use crate::obstacle::Obstacle;
use crate::reference::Reference;
use crate::settings::PidSettings;
use crate::settings::SqpSettings;
use crate::settings::{CompensatorSettings, ControllerKind, DmpcSettings};
use crate::sim::faults::{FailureSpec, SensingSettings};
use crate::sim::network::NetworkSettings;
use fields::{field_at, line_col, locate_field};
use mwmr_model::{PlantSettings, RobotParams};
use mwmr_pso::PsoOptions;
use serde::{Deserialize, Serialize};

/// One robot's initial condition (Tables 2, 5, 8).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Unique id.
    pub id: RobotId,
    /// Initial position (m, world frame).
    pub position: [f64; 2],
    /// Initial heading θ (rad).
    pub heading: f64,
    /// Initial world-frame velocity `(v_x, v_y)` (m/s). Default (0, 0).
    #[serde(default)]
    pub velocity: [f64; 2],
    /// Initial angular velocity ω (rad/s). Default 0.
    #[serde(default)]
    pub angular_velocity: f64,
    /// Whether this robot is the leader (`d_i = 1`), the only one that knows the reference.
    #[serde(default)]
    pub leader: bool,
}

/// A whole scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scenario {
    /// A short name used in outputs.
    pub name: String,
    /// A named set of settings under the file's own keys (`"paper"`: the paper as printed).
    pub preset: Option<Preset>,
    /// Simulated duration (s).
    pub duration: f64,
    /// Seed of every random draw (uncertainty, disturbance, optimizers).
    pub seed: u64,
    /// Controller used when none is given on the command line.
    pub controller: ControllerKind,
    /// Robot parameters (Table 1).
    pub robot: RobotParams,
    /// The plant: sub-steps, model uncertainty and input disturbance.
    pub plant: PlantSettings,
    /// The robots and their initial states.
    pub robots: Vec<RobotSpec>,
    /// The formation offsets and their schedule.
    pub formation: Formation,
    /// The reference trajectory of the formation centre (known to the leader only).
    pub reference: Option<Reference>,
    /// Static obstacles.
    pub obstacles: Vec<Obstacle>,
    /// The DMPC problem (26)–(33).
    pub dmpc: DmpcSettings,
    /// PSO options (Algorithm 2).
    pub pso: PsoOptions,
    /// SQP options (baseline).
    pub sqp: SqpSettings,
    /// PID gains (baseline).
    pub pid: PidSettings,
    /// The double closed-loop compensator (39)–(42).
    pub compensator: CompensatorSettings,
    /// Network faults (lost and late messages); off by default.
    pub network: NetworkSettings,
    /// Noise on the robots' measurements of their own poses; exact by default.
    pub sensing: SensingSettings,
    /// Robots that stop, fall silent or crash during the run; none by default.
    pub failures: Vec<FailureSpec>,
    /// The paper's table of RMS errors this scenario reproduces (4, 7 or 10), if any; `compare`
    /// prints the paper's numbers beside ours when it is set.
    pub paper_table: Option<u32>,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            name: String::from("scenario"),
            preset: None,
            duration: 20.0,
            seed: 0,
            controller: ControllerKind::default(),
            robot: RobotParams::default(),
            plant: PlantSettings::default(),
            robots: Vec::new(),
            formation: Formation::default(),
            reference: None,
            obstacles: Vec::new(),
            dmpc: DmpcSettings::default(),
            pso: PsoOptions {
                particles: DMPC_PARTICLES,
                ..PsoOptions::default()
            },
            sqp: SqpSettings::default(),
            pid: PidSettings::default(),
            compensator: CompensatorSettings::default(),
            network: NetworkSettings::default(),
            sensing: SensingSettings::default(),
            failures: Vec::new(),
            paper_table: None,
        }
    }
}

/// PSO-DMPC's swarm size where a scenario names none: 10 particles, where the paper (and
/// [`PsoOptions::default`]) has 50 (docs/paper-map.md, "Swarm size").
pub const DMPC_PARTICLES: usize = 10;

/// Largest number of sampling steps a scenario may ask for (`duration / t_s`); beyond it the
/// recorded time series would not fit in memory.
pub const MAX_STEPS: f64 = 4.0e6;
/// Largest accepted prediction horizon `N_p`.
pub const MAX_HORIZON: usize = 1000;
/// Largest accepted number of robots.
pub const MAX_ROBOTS: usize = 10_000;

impl Scenario {
    /// Parses and validates a scenario from TOML `text`; `origin` (a file name) is used in error
    /// messages.
    ///
    /// ```
    /// use mwmr_dmpc::Scenario;
    /// let text = r#"
    /// name = "two"
    /// [[robots]]
    /// id = 1
    /// position = [0.0, 0.0]
    /// heading = 0.0
    /// leader = true
    /// [[robots]]
    /// id = 2
    /// position = [1.0, 0.0]
    /// heading = 0.0
    /// [formation]
    /// offsets = [[-0.5, 0.0], [0.5, 0.0]]
    /// [reference]
    /// type = "line"
    /// start = [0.5, 0.0]
    /// velocity = [0.1, 0.0]
    /// heading = 0.0
    /// "#;
    /// let s = Scenario::from_toml_str(text, "two.toml").unwrap();
    /// assert_eq!(s.robots.len(), 2);
    /// assert_eq!(s.dmpc.horizon, 7); // the paper's value by default
    /// let err = Scenario::from_toml_str(&text.replace("heading = 0.0\nleader", "heading = \"x\"\nleader"), "two.toml").unwrap_err();
    /// assert!(err.message.starts_with("two.toml:6:"), "{}", err.message);
    /// assert_eq!(err.field(), Some("robots[0].heading"));
    /// ```
    ///
    /// # Errors
    /// A [`ScenarioError`] naming `origin`, the field, the line and column where known, and what
    /// was expected: malformed TOML, unknown keys, wrong types, and everything
    /// [`Scenario::validate`] rejects.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Scenario, ScenarioError> {
        Self::from_toml_str_with_warnings(text, origin).map(|(scenario, _)| scenario)
    }

    /// As [`Scenario::from_toml_str`], also returning the warnings of [`Scenario::validate`].
    ///
    /// # Errors
    /// As [`Scenario::from_toml_str`].
    pub fn from_toml_str_with_warnings(
        text: &str,
        origin: &str,
    ) -> Result<(Scenario, Vec<String>), ScenarioError> {
        let scenario: Scenario = match toml::from_str(text) {
            Ok(s) => {
                // The reader ignores the extra elements of a fixed-size array: say so instead.
                if let (Ok(file), Ok(read)) = (toml::from_str(text), toml::Value::try_from(&s)) {
                    lengths::check_lengths(&file, &read).map_err(|e| {
                        let pos = e.field().and_then(|f| locate_field(text, f));
                        e.located(origin, pos)
                    })?;
                }
                Self::with_preset_base(s, text).map_err(|e| e.located(origin, None))?
            }
            Err(e) => {
                let pos = e.span().map(|sp| line_col(text, sp.start));
                let field = pos
                    .and_then(|_| e.span())
                    .and_then(|sp| field_at(text, sp.start));
                let reason = e.message().trim().replace('\n', " ");
                let err = match field {
                    Some(f) => ScenarioError::at_field(f, reason),
                    None => ScenarioError::general(reason),
                };
                return Err(err.located(origin, pos));
            }
        };
        match scenario.validate() {
            Ok(warnings) => Ok((scenario, warnings)),
            Err(e) => {
                let pos = e
                    .detail
                    .field
                    .as_deref()
                    .and_then(|f| locate_field(text, f));
                Err(e.located(origin, pos))
            }
        }
    }

    /// A scenario that names a preset or a `[pso]` table, re-read with the defaults of
    /// [`Scenario::default`] (and the preset's values) under the file's keys: a table's missing
    /// keys take the scenario's defaults, not those of the table's own type.
    fn with_preset_base(scenario: Scenario, text: &str) -> Result<Scenario, ScenarioError> {
        let field = if scenario.preset.is_some() {
            "preset"
        } else {
            "pso"
        };
        let fail = |e: &dyn std::fmt::Display| {
            ScenarioError::at_field(field, format!("cannot apply the defaults: {e}"))
        };
        let file: toml::Value = toml::from_str(text).map_err(|e| fail(&e))?;
        if scenario.preset.is_none() && file.get("pso").is_none() {
            return Ok(scenario);
        }
        let tree = preset::defaults_under(scenario.preset, file).map_err(|e| fail(&e))?;
        tree.try_into().map_err(|e| fail(&e))
    }

    /// Reads, parses and validates the scenario file at `path`.
    ///
    /// # Errors
    /// The file cannot be read, or see [`Scenario::from_toml_str`].
    pub fn load(path: &std::path::Path) -> Result<Scenario, ScenarioError> {
        Self::load_with_warnings(path).map(|(scenario, _)| scenario)
    }

    /// As [`Scenario::load`], also returning the warnings of [`Scenario::validate`].
    ///
    /// # Errors
    /// As [`Scenario::load`].
    pub fn load_with_warnings(
        path: &std::path::Path,
    ) -> Result<(Scenario, Vec<String>), ScenarioError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| {
            ScenarioError::general(format!("cannot read the file: {e}")).located(&origin, None)
        })?;
        Self::from_toml_str_with_warnings(&text, &origin)
    }

    /// The scenario as TOML, which [`Scenario::from_toml_str`] reads back to an equal scenario.
    ///
    /// # Errors
    /// Only if the TOML serializer rejects a value, which it does not for a valid scenario.
    pub fn to_toml_string(&self) -> Result<String, ScenarioError> {
        toml::to_string(self)
            .map_err(|e| ScenarioError::general(format!("cannot write the scenario as TOML: {e}")))
    }

    /// Number of sampling steps of the run, `round(duration / t_s)`.
    pub fn steps(&self) -> usize {
        let n = (self.duration / self.robot.sample_time).round();
        if (0.0..=MAX_STEPS).contains(&n) {
            n as usize
        } else {
            0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use toml::Value;

    /// A bad value put at a path of example 1's tree is rejected with an error naming that very
    /// path, which reads back as the same [`FieldPath`]: errors and the Python bindings' paths
    /// share one notation.
    #[test]
    fn an_error_names_the_changed_field_as_a_field_path() {
        let file =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/example1.toml");
        let scenario = Scenario::load(&file).expect("example 1 loads");
        let tree = Value::try_from(&scenario).expect("a tree");
        for (path, value) in [
            ("duration", Value::Float(-1.0)),
            ("robot.sample_time", Value::Float(0.0)),
            ("dmpc.horizon", Value::Integer(0)),
            ("pso.particles", Value::Integer(0)),
            ("robots[1].id", Value::Integer(1)),
            ("robots[2].position[1]", Value::Float(f64::NAN)),
            ("robots[3].leader", Value::Boolean(true)),
            ("formation.offsets[1][0]", Value::Float(f64::INFINITY)),
            ("reference.heading", Value::Float(f64::NAN)),
            ("obstacles[1].radius", Value::Float(-1.0)),
            ("paper_table", Value::Integer(5)),
        ] {
            let field = FieldPath::parse(path).expect("a path");
            let mut bad = tree.clone();
            field
                .set(&mut bad, Some(value))
                .expect("the path is in the tree");
            let text = toml::to_string(&bad).expect("TOML");
            let err = Scenario::from_toml_str(&text, "bad.toml").expect_err(path);
            assert_eq!(err.field(), Some(path), "{}", err.message);
            let named = FieldPath::parse(err.field().unwrap_or_default()).expect("a path");
            assert_eq!(named.to_string(), path);
            assert!(err.line().is_some(), "{}", err.message);
        }
    }
}
