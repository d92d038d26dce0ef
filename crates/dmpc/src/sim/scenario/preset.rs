//! Presets: named sets of settings. `preset = "paper"` gives every literal choice of the paper
//! where our defaults differ (docs/scenarios.md, "Presets"; docs/paper-map.md says why each
//! default differs).
//!
//! In a file the preset is the base: keys the file sets win. Applied afterwards
//! ([`Preset::apply`], `mwmr-sim run --preset`, Python's `Scenario.preset`), it overwrites.

use super::Scenario;
use crate::settings::{NeighbourHeading, PsoBasis};
use mwmr_pso::GbestUpdate;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
use toml::Value;

/// A named set of settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// The paper as printed.
    Paper,
}

impl Preset {
    /// Every preset.
    pub const ALL: [Preset; 1] = [Preset::Paper];

    /// The name used in TOML, on the command line and in Python.
    pub fn as_str(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
        }
    }

    /// Sets the preset's values in `scenario`, and `scenario.preset`.
    pub fn apply(self, scenario: &mut Scenario) {
        match self {
            Preset::Paper => {
                let d = &mut scenario.dmpc;
                d.leader_gain = 1.0;
                d.reference_preview = false;
                d.neighbour_heading = NeighbourHeading::Trajectory;
                d.reference_relay_gain = 0.0;
                d.safety_margin = 0.0;
                d.warm_start = false;
                d.pso_basis = PsoBasis::Wheel;
                d.pso_blocks = 0;
                d.pso_feedback_seed = false;
                d.pso_penalty_smoothing = 0.0;
                d.pso_line_search = false;
                d.pso_rate_weight = 0.0;
                d.pso_refine_steps = 0;
                d.pso_cold_refine_steps = 0;
                scenario.pso.particles = 50;
                scenario.pso.gbest_update = GbestUpdate::Sequential;
                scenario.pso.parallel = false;
                scenario.compensator.k1 = [-1e3; 3];
                scenario.compensator.k2 = [-1.0; 4];
                scenario.sqp.multi_start = false;
                scenario.pid.feedforward = false;
            }
        }
        scenario.preset = Some(self);
    }

    /// The dotted paths of the fields the preset sets, for the docs and tests.
    pub fn fields(self) -> Vec<String> {
        let plain = Scenario {
            preset: Some(self),
            ..Scenario::default()
        };
        let mut set = plain.clone();
        self.apply(&mut set);
        let (Ok(a), Ok(b)) = (Value::try_from(&plain), Value::try_from(&set)) else {
            return Vec::new();
        };
        let mut out = Vec::new();
        differences("", &a, &b, &mut out);
        out
    }
}

/// `file` (a scenario's TOML tree) laid over the default scenario with `preset` applied: the
/// file's keys win.
pub(super) fn defaults_under(
    preset: Option<Preset>,
    file: Value,
) -> Result<Value, toml::ser::Error> {
    let mut base = Scenario::default();
    if let Some(preset) = preset {
        preset.apply(&mut base);
    }
    let mut tree = Value::try_from(&base)?;
    overlay(&mut tree, file);
    Ok(tree)
}

/// Lays `top` over `base`: tables merge key by key, anything else replaces.
fn overlay(base: &mut Value, top: Value) {
    match (base, top) {
        (Value::Table(b), Value::Table(t)) => {
            for (k, v) in t {
                match b.get_mut(&k) {
                    Some(slot) => overlay(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

fn differences(prefix: &str, a: &Value, b: &Value, out: &mut Vec<String>) {
    match (a, b) {
        (Value::Table(x), Value::Table(y)) => {
            for (k, v) in y {
                let path = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                match x.get(k) {
                    Some(u) => differences(&path, u, v, out),
                    None => out.push(path),
                }
            }
        }
        _ if a != b => out.push(prefix.to_string()),
        _ => {}
    }
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Preset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Preset::ALL
            .into_iter()
            .find(|p| p.as_str() == s)
            .ok_or_else(|| format!("unknown preset `{s}`: expected paper"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    const TWO: &str = r#"
[[robots]]
id = 1
position = [0.0, 0.0]
heading = 0.0
leader = true
[formation]
offsets = [[0.0, 0.0]]
[reference]
type = "line"
start = [0.0, 0.0]
velocity = [0.1, 0.0]
heading = 0.0
"#;

    #[test]
    fn the_paper_preset_is_the_base_of_a_file_and_the_files_keys_win() {
        let text = format!("preset = \"paper\"\n{TWO}\n[dmpc]\nleader_gain = 3.0\n");
        let s = Scenario::from_toml_str(&text, "p.toml").expect("valid");
        assert_eq!(s.preset, Some(Preset::Paper));
        assert_relative_eq!(s.dmpc.leader_gain, 3.0);
        assert_relative_eq!(s.dmpc.reference_relay_gain, 0.0);
        assert_eq!(s.dmpc.neighbour_heading, NeighbourHeading::Trajectory);
        for k in s.compensator.k1 {
            assert_relative_eq!(k, -1e3);
        }
        // written out and read back: the same scenario
        let again =
            Scenario::from_toml_str(&s.to_toml_string().expect("toml"), "q.toml").expect("valid");
        assert_eq!(again, s);
        // applied afterwards it overwrites
        let mut t = s.clone();
        Preset::Paper.apply(&mut t);
        assert_relative_eq!(t.dmpc.leader_gain, 1.0);
        let plain = Scenario::from_toml_str(TWO, "d.toml").expect("valid");
        assert_eq!(plain.preset, None);
        assert_relative_eq!(plain.dmpc.reference_relay_gain, 10.0);
    }

    #[test]
    fn the_paper_presets_fields_are_listed_and_an_unknown_preset_names_the_field() {
        let fields = Preset::Paper.fields();
        for f in [
            "dmpc.leader_gain",
            "dmpc.reference_relay_gain",
            "compensator.k1",
            "pso.gbest_update",
        ] {
            assert!(fields.iter().any(|x| x == f), "{f} in {fields:?}");
        }
        assert!(!fields.iter().any(|x| x == "preset"));
        let err = Scenario::from_toml_str(&format!("preset = \"papr\"\n{TWO}"), "p.toml")
            .expect_err("unknown");
        assert_eq!(err.field(), Some("preset"), "{}", err.message);
        assert!("paper".parse::<Preset>().is_ok());
        assert!(
            "x".parse::<Preset>()
                .unwrap_err()
                .contains("expected paper")
        );
    }
}
