//! Lost and late messages (`[network]`): with 20 % loss and three steps of delay, Example 1 keeps
//! its safe distances and tracks within 1.5× of the fault-free run; the radio's counts add up.

mod common;

use common::load_scenario;
use mwmr_dmpc::{ControllerKind, run};

#[test]
fn example_1_with_lost_and_late_messages_keeps_its_distances() {
    let mut s = load_scenario("example1");
    s.duration = 4.0;
    let clean = run(&s, ControllerKind::Pso, 1, &mut |_, _| true).expect("runs");
    assert_eq!(clean.summary.messages.lost, 0);
    assert_eq!(clean.summary.messages.max_age_steps, 1);
    assert_eq!(
        clean.summary.messages.sent,
        clean.summary.messages.delivered
    );
    s.network.loss_probability = 0.2;
    s.network.delay_steps = 3;
    s.network.delay_jitter_steps = 1;
    let faulty = run(&s, ControllerKind::Pso, 1, &mut |_, _| true).expect("runs");
    let m = faulty.summary.messages;
    assert_eq!(
        m.sent, clean.summary.messages.sent,
        "the same graph at the same positions? {m:?}"
    );
    let loss = m.lost as f64 / m.sent as f64;
    assert!((loss - 0.2).abs() < 0.05, "loss rate {loss}");
    assert!(m.max_age_steps >= 4, "{m:?}");
    assert_eq!(faulty.summary.safety_violations, 0);
    let (a, b) = (faulty.summary.rms, clean.summary.rms);
    assert!(
        a.x <= 1.5 * b.x && a.y <= 1.5 * b.y,
        "RMS {a:?} against {b:?}"
    );
}

#[test]
fn network_values_out_of_their_domain_name_the_field() {
    use mwmr_dmpc::sim::scenario::FieldPath;
    use toml::Value;
    let tree = Value::try_from(load_scenario("example1")).expect("a tree");
    for (path, bad) in [
        ("network.loss_probability", Value::Float(1.5)),
        ("network.loss_probability", Value::Float(f64::NAN)),
        ("network.delay_steps", Value::Integer(-1)),
        ("network.delay_jitter_steps", Value::Integer(100_000)),
        ("dmpc.message_timeout_steps", Value::Integer(5000)),
    ] {
        let mut t = tree.clone();
        FieldPath::parse(path)
            .expect("a path")
            .set(&mut t, Some(bad))
            .expect("in the tree");
        let text = toml::to_string(&t).expect("TOML");
        let err = mwmr_dmpc::Scenario::from_toml_str(&text, "n.toml").expect_err(path);
        assert_eq!(err.field(), Some(path), "{}", err.message);
    }
}
