//! Lost and late messages (`[network]`): with 20 % loss and three steps of delay, Example 1 keeps
//! its safe distances and tracks within 1.5× of the fault-free run, as does a long chain that learns
//! the formation's motion by sensing; the radio's counts add up.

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
fn a_long_chain_learns_the_formations_motion_by_sensing_before_the_relay_reaches_it() {
    // 15 followers in a row from the leader, 2 m apart: the relay reaches the far end in about
    // 8 hops of `delay_steps` + 1 = 4 steps, while the formation moves off at 0.5 m/s.
    let mut s = load_scenario("family/line-16-2m-line");
    s.duration = 2.0;
    let clean = run(&s, ControllerKind::Pso, 1, &mut |_, _| true).expect("runs");
    s.network.loss_probability = 0.2;
    s.network.delay_steps = 3;
    let ratio = |s: &mwmr_dmpc::Scenario| {
        let faulty = run(s, ControllerKind::Pso, 1, &mut |_, _| true).expect("runs");
        assert_eq!(faulty.summary.safety_violations, 0);
        let (a, b) = (faulty.summary.rms, clean.summary.rms);
        (a.x / b.x).max(a.y / b.y)
    };
    let sensing = ratio(&s);
    s.dmpc.sensed_reference = false;
    let relay_only = ratio(&s);
    assert!(sensing < 1.5, "RMS {sensing}× fault-free");
    assert!(
        relay_only > 1.5 * sensing,
        "{relay_only}× without it, {sensing}× with"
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

/// Every inbox a robot read, with its step.
type Inboxes = Vec<(u64, Vec<mwmr_dmpc::AgentMessage>)>;

/// PSO-DMPC that keeps every inbox it reads, asking for late plans as sent when `as_sent`.
#[derive(Debug)]
struct Recorder {
    inner: mwmr_dmpc::PsoDmpc,
    as_sent: bool,
    inboxes: std::sync::Arc<std::sync::Mutex<Inboxes>>,
}

impl mwmr_dmpc::Controller for Recorder {
    fn name(&self) -> &'static str {
        "recorder"
    }
    fn solve(
        &mut self,
        obs: &mwmr_dmpc::Observation<'_>,
        plan: &mut mwmr_dmpc::Plan,
    ) -> mwmr_dmpc::SolveStats {
        let inbox = obs.inbox.iter().map(|&m| m.clone()).collect();
        self.inboxes
            .lock()
            .expect("not poisoned")
            .push((obs.step, inbox));
        self.inner.solve(obs, plan)
    }
    fn avoids_late_plans_as_sent(&self) -> bool {
        self.as_sent
    }
}

#[test]
fn a_controller_that_asks_gets_each_late_plan_as_sent_beside_the_bent_one() {
    let mut s = load_scenario("example1");
    s.duration = 1.0;
    s.network.delay_steps = 3;
    let inboxes = |as_sent: bool| {
        let log = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let make = |_: usize, spec: &mwmr_dmpc::RobotSpec, model: mwmr_model::RobotModel| {
            let inner = mwmr_dmpc::PsoDmpc::new(spec.id, model, &s.dmpc, &s.pso, 1)?;
            let inboxes = std::sync::Arc::clone(&log);
            Ok(Box::new(Recorder {
                inner,
                as_sent,
                inboxes,
            }) as Box<dyn mwmr_dmpc::Controller>)
        };
        mwmr_dmpc::run_with(&s, "recorder", 1, &make, &mut |_, _| true).expect("runs");
        log.lock().expect("not poisoned").clone()
    };
    assert!(
        inboxes(false)
            .iter()
            .all(|(_, inbox)| inbox.iter().all(|m| !m.collision_only))
    );
    let (mut copies, mut bent) = (0, 0);
    for (now, inbox) in inboxes(true) {
        for copy in inbox.iter().filter(|m| m.collision_only) {
            copies += 1;
            // Beside it, the copy that enters (31): the same plan, bent from where its sender
            // is sensed now on, and identical up to now.
            let used = inbox
                .iter()
                .find(|m| !m.collision_only && m.sender == copy.sender)
                .expect("the bent copy");
            assert!(copy.is_stale(now) && used.step == copy.step);
            let i = (now - copy.step) as usize;
            assert_eq!(copy.states[..=i], used.states[..=i]);
            bent += usize::from(copy.states[i + 1..] != used.states[i + 1..]);
        }
    }
    assert!(copies > 0 && bent > 0, "{copies} copies, {bent} bent");
}

#[test]
fn near_a_late_plan_the_polish_runs_only_where_the_robot_keeps_formation() {
    // A leader at rest at the origin hears a neighbour whose plan holds 0.55 m north, on its
    // slot (offset (0, 0.55)): 0.05 m outside R_coll + margin, inside the 0.25 m band.
    use mwmr_dmpc::{
        AgentMessage, Controller, DmpcSettings, Observation, Plan, PsoDmpc, Reference,
    };
    use mwmr_model::{RobotModel, RobotParams, State};
    let s = load_scenario("example1");
    let model = RobotModel::new(RobotParams::default()).expect("valid");
    let state = State::default();
    let evaluations = |reference_x: f64, built_for: u64| {
        let mut c =
            PsoDmpc::new(1, model.clone(), &DmpcSettings::default(), &s.pso, 9).expect("valid");
        let reference = Reference::Line {
            start: [reference_x, 0.0],
            velocity: [0.0, 0.0],
            heading: 0.0,
        };
        let msg = AgentMessage {
            sender: 2,
            step: built_for,
            offset: [0.0, 0.55],
            states: vec![[0.0, 0.55, 0.0, 0.0, 0.0, 0.0, 0.0]; 8],
            controls: vec![[0.0; 4]; 7],
            ..AgentMessage::default()
        };
        let obs = Observation {
            id: 1,
            step: 3,
            time: 0.075,
            state: &state,
            offset: [0.0, 0.0],
            reference: Some(&reference),
            inbox: &[&msg],
            obstacles: &[],
        };
        c.solve(&obs, &mut Plan::default()).evaluations
    };
    // On its slot, the late plan does not stop the polish; 0.2 m off it (beyond 0.05 m) it does,
    // and with the same plan on time the polish runs again.
    let (kept, late_away, on_time_away) = (
        evaluations(0.0, 0),
        evaluations(0.2, 0),
        evaluations(0.2, 3),
    );
    assert!(late_away < kept, "{late_away} vs {kept}");
    assert!(late_away < on_time_away, "{late_away} vs {on_time_away}");
    // Left to the swarm, a solve costs the swarm's evaluations alone.
    assert_eq!(late_away, s.pso.particles * s.pso.iterations);
}
