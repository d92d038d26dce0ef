//! `docs/scenarios.md` documents every key a scenario can hold: the keys of a scenario with
//! every section, both obstacle shapes, a path reference and a formation change, written back
//! by `to_toml_string`, must all appear in it.

mod common;

use common::{load_scenario, repo_root};
use mwmr_dmpc::Obstacle;

fn keys(v: &toml::Value, out: &mut Vec<String>) {
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                out.push(k.clone());
                keys(v, out);
            }
        }
        toml::Value::Array(a) => a.iter().for_each(|v| keys(v, out)),
        _ => {}
    }
}

#[test]
fn every_key_is_documented() {
    let mut s = load_scenario("example3");
    s.obstacles.push(Obstacle::Circle {
        center: [20.0, 20.0],
        radius: 1.0,
    });
    s.failures.push(mwmr_dmpc::FailureSpec {
        robot: s.robots[0].id,
        time: 1.0,
        kind: mwmr_dmpc::FailureKind::Stop,
    });
    let text = s.to_toml_string().expect("toml");
    let value: toml::Value = toml::from_str(&text).expect("reads back");
    let mut all = Vec::new();
    keys(&value, &mut all);
    let doc =
        std::fs::read_to_string(repo_root().join("docs/scenarios.md")).expect("docs/scenarios.md");
    let missing: Vec<&String> = all
        .iter()
        .filter(|k| {
            ![
                format!("`{k}`"),
                format!(".{k}`"),
                format!("`{k}."),
                format!("[{k}]"),
                format!("[[{k}]]"),
            ]
            .iter()
            .any(|p| doc.contains(p.as_str()))
        })
        .collect();
    assert!(missing.is_empty(), "undocumented keys: {missing:?}");
}

/// The "Presets" table lists exactly the keys each preset sets.
#[test]
fn the_presets_table_lists_what_each_preset_sets() {
    let doc =
        std::fs::read_to_string(repo_root().join("docs/scenarios.md")).expect("docs/scenarios.md");
    let section = doc
        .split("## Presets")
        .nth(1)
        .and_then(|s| s.split("\n## ").next())
        .expect("a Presets section");
    let listed: Vec<&str> = section
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        .collect();
    for preset in mwmr_dmpc::Preset::ALL {
        let mut fields = preset.fields();
        fields.sort();
        let mut table: Vec<String> = listed.iter().map(|s| s.to_string()).collect();
        table.sort();
        assert_eq!(
            table, fields,
            "docs/scenarios.md's table for preset {preset}"
        );
    }
}
