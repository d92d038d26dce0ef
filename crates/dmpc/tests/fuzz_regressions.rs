//! What the scenario fuzz harness found (docs/testing.md), one test each: absurd but finite
//! values that passed validation and then failed late or ran to an infinite RMS, extra array
//! elements that were dropped without a word (also under a preset, where the error named the
//! preset and no file).

mod common;

use common::example_path;
use mwmr_dmpc::Scenario;

fn example(n: u32) -> String {
    std::fs::read_to_string(example_path(n)).expect("example file")
}

fn rejected(text: &str) -> mwmr_dmpc::ScenarioError {
    Scenario::from_toml_str(text, "bad.toml").expect_err("rejected")
}

/// The TOML reader fills `[f64; 2]` from the first two elements and ignored the third.
#[test]
fn a_fixed_size_array_with_extra_elements_is_an_error_naming_it() {
    let text = example(2).replacen("velocity = [1.0, 1.0]", "velocity = [1.0, 1.0, 5.0]", 1);
    let e = rejected(&text);
    assert_eq!(e.field(), Some("robots[0].velocity"), "{}", e.message);
    assert!(
        e.line().is_some() && e.message.contains("2 elements"),
        "{}",
        e.message
    );
}

/// A positive but denormal wheel radius made the mass matrix not positive definite: the run
/// failed when the controllers were built, with no field named.
#[test]
fn a_denormal_wheel_radius_is_rejected_at_validation() {
    let e = rejected(&format!("{}\n[robot]\nwheel_radius = 1e-320\n", example(3)));
    assert_eq!(e.field(), Some("robot.wheel_radius"), "{}", e.message);
}

/// `dmpc.leader_gain ≤ 0` passed validation and failed only when the problem was built.
#[test]
fn a_non_positive_leader_gain_is_rejected_at_validation() {
    let e = rejected(&format!("{}\n[dmpc]\nleader_gain = 0.0\n", example(1)));
    assert_eq!(e.field(), Some("dmpc.leader_gain"), "{}", e.message);
}

/// A circle of radius 1e300, or a disturbance of 5e299 N·m, ran to exit 0 with an infinite RMS.
#[test]
fn huge_reference_radii_and_disturbances_are_rejected() {
    let e = rejected(&example(2).replace("radius = 5.0", "radius = 1e300"));
    assert_eq!(e.field(), Some("reference.radius"), "{}", e.message);
    let text = format!(
        "{}\n[plant.uncertainty]\ndisturbance_bound = 5e299\n",
        example(1)
    );
    let e = rejected(&text);
    assert_eq!(
        e.field(),
        Some("plant.uncertainty.disturbance_bound"),
        "{}",
        e.message
    );
}

/// With a preset, the file is read twice, and the second reading rejected the extra element
/// with an error about `preset` that had no file name.
#[test]
fn with_a_preset_the_extra_element_is_named_too() {
    let text = format!("preset = \"paper\"\n{}", example(2)).replacen(
        "velocity = [1.0, 1.0]",
        "velocity = [1.0, 1.0, 5.0]",
        1,
    );
    let e = rejected(&text);
    assert_eq!(e.field(), Some("robots[0].velocity"), "{}", e.message);
    assert!(e.message.starts_with("bad.toml:"), "{}", e.message);
}
