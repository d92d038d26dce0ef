//! Failed robots (`[[failures]]`), noisy sensing (`[sensing]`) and agents that do not answer:
//! the others pass a crashed robot, a stopped robot's motors are off, a silent robot sends
//! nothing, and the summary names who failed when.

mod common;

use common::load_scenario;
use mwmr_dmpc::sim::fleet::{AgentInput, AgentReply, Fleet, MemoryFleet, RobotAgent};
use mwmr_dmpc::sim::run::run_fleet;
use mwmr_dmpc::{AgentMessage, ControllerKind, FailureKind, FailureSpec, RunRecord, SimError, run};
use mwmr_model::State;

fn fail(robot: u32, time: f64, kind: FailureKind) -> FailureSpec {
    FailureSpec { robot, time, kind }
}

#[test]
fn the_formation_passes_its_crashed_leader_without_a_violation() {
    // scenarios/faults/example1-crash.toml: the leader crashes at 4 s with MWMR-4 1.41 m behind
    // it on its line of travel.
    let s = load_scenario("faults/example1-crash");
    let r = run(&s, ControllerKind::Pso, 1, &mut |_, _| true).expect("runs");
    let f = &r.summary.failures;
    assert_eq!(f.len(), 1, "{f:?}");
    assert_eq!(
        (f[0].robot, f[0].step, f[0].kind.as_str()),
        (1, 160, "crash")
    );
    assert_eq!(r.summary.safety_violations, 0);
    let d = r.summary.min_robot_distance.expect("four robots");
    assert!(d >= s.dmpc.r_coll, "closest approach {d} m");
    // MWMR-4 really went past: it ends ahead of the crashed leader (which coasts on, off the
    // line) along the reference's direction (1, 1)/√2.
    let last = r.states.last().expect("states");
    let along = |x: &State| (x.pose.x + x.pose.y) / 2f64.sqrt();
    assert!(
        along(&last[3]) > along(&last[0]) + 0.5,
        "MWMR-4 {:?}, leader {:?}",
        last[3].pose,
        last[0].pose
    );
}

#[test]
fn a_stopped_robot_applies_no_torque_and_a_silent_one_sends_nothing() {
    let mut s = load_scenario("example1");
    s.duration = 1.0;
    let clean = run(&s, ControllerKind::Pid, 1, &mut |_, _| true).expect("runs");
    s.failures = vec![fail(2, 0.5, FailureKind::Stop)];
    let stopped = run(&s, ControllerKind::Pid, 1, &mut |_, _| true).expect("runs");
    for (k, row) in stopped.torques.iter().enumerate() {
        let zero = row[1].iter().all(|&u| u == 0.0);
        assert_eq!(zero, k >= 20, "step {k}: {:?}", row[1]);
    }
    // It keeps sending: the same transmissions as without the failure (all robots in range).
    assert_eq!(stopped.summary.messages.sent, clean.summary.messages.sent);

    s.failures = vec![fail(2, 0.5, FailureKind::Silent)];
    let silent = run(&s, ControllerKind::Pid, 1, &mut |_, _| true).expect("runs");
    // Its drive holds the last torque from step 20 on ...
    let held = silent.torques[20][1];
    assert!(held.iter().any(|&u| u != 0.0));
    assert!(silent.torques[20..].iter().all(|row| row[1] == held));
    // ... and from then on its three neighbours hear nothing from it.
    let steps = silent.torques.len() as u64;
    assert_eq!(
        clean.summary.messages.sent - silent.summary.messages.sent,
        3 * (steps - 20),
    );
    assert_eq!(silent.summary.failures[0].kind, "silent");
}

/// PID's run of `s` with seed 1.
fn pid_run(s: &mwmr_dmpc::Scenario) -> RunRecord {
    run(s, ControllerKind::Pid, 1, &mut |_, _| true).expect("runs")
}

/// Example 1 cut to `duration`: its exact run, and the scenario with 1 cm and 5 mrad of noise.
fn exact_then_noisy(duration: f64) -> (RunRecord, mwmr_dmpc::Scenario) {
    let mut s = load_scenario("example1");
    s.duration = duration;
    let exact = pid_run(&s);
    s.sensing.position_noise = 0.01;
    s.sensing.heading_noise = 0.005;
    (exact, s)
}

#[test]
fn noisy_sensing_is_seeded_and_moves_the_result() {
    let (exact, s) = exact_then_noisy(1.0);
    let (a, b) = (pid_run(&s), pid_run(&s));
    assert_eq!(a.states, b.states, "the same seed, the same draws");
    assert_ne!(a.states, exact.states);
    // 1 cm of noise moves the tracking error by about that much, not more.
    let (ra, re) = (a.summary.rms, exact.summary.rms);
    assert!(
        (ra.x - re.x).abs() < 0.02 && (ra.y - re.y).abs() < 0.02,
        "{ra:?} {re:?}"
    );
}

/// Mean distance (m) between each robot's position in `a` and in `b`, over every sample.
fn mean_position_gap(a: &RunRecord, b: &RunRecord) -> f64 {
    let (mut sum, mut n) = (0.0, 0);
    for (ra, rb) in a.states.iter().zip(&b.states) {
        for (sa, sb) in ra.iter().zip(rb) {
            sum += (sa.pose.xy() - sb.pose.xy()).norm();
            n += 1;
        }
    }
    sum / n as f64
}

#[test]
fn the_pose_filter_brings_a_noisy_run_closer_to_the_exact_one() {
    let (exact, mut s) = exact_then_noisy(3.0);
    let raw = pid_run(&s);
    s.sensing.pose_filter_time = 0.25;
    let filtered = pid_run(&s);
    let (gap_raw, gap_filtered) = (
        mean_position_gap(&raw, &exact),
        mean_position_gap(&filtered, &exact),
    );
    // The filter's estimate errs by 0.23 of the raw measurement (sim::faults), so the robots
    // stray well under the raw run's distance from the exact trajectories (0.45 of it here).
    assert!(
        gap_filtered < 0.6 * gap_raw,
        "filtered {gap_filtered} m, raw {gap_raw} m"
    );
}

/// A fleet whose agent at `index` stops answering from step `from` on, as a dead process would.
struct Deaf<'s> {
    inner: MemoryFleet<'s>,
    index: usize,
    from: u64,
}

impl Fleet for Deaf<'_> {
    fn announce(&mut self, states: &[State]) -> Result<Vec<AgentMessage>, SimError> {
        self.inner.announce(states)
    }

    fn step(
        &mut self,
        inputs: &[Option<AgentInput<'_>>],
        replies: &mut [Option<AgentReply>],
    ) -> Result<(), SimError> {
        self.inner.step(inputs, replies)?;
        if inputs[self.index].is_some_and(|i| i.step >= self.from) {
            replies[self.index] = None;
        }
        Ok(())
    }
}

#[test]
fn an_agent_that_stops_answering_is_named_and_the_run_goes_on() {
    let mut s = load_scenario("example1");
    s.duration = 1.0;
    let agents = (0..s.robots.len())
        .map(|i| RobotAgent::for_robot(&s, i, ControllerKind::Pid, 1).expect("agent"))
        .collect();
    let mut fleet = Deaf {
        inner: MemoryFleet::new(&s, agents),
        index: 3,
        from: 10,
    };
    let r = run_fleet(&s, "pid", 1, &mut fleet, &mut |_, _| true).expect("runs");
    assert_eq!(r.summary.messages.unanswered, 40 - 10);
    let f = &r.summary.failures;
    assert_eq!(f.len(), 1, "{f:?}");
    assert_eq!(
        (f[0].robot, f[0].step, f[0].kind.as_str()),
        (4, 10, "unanswered")
    );
    // The same run in memory is the run's own bits up to the failure.
    let clean = run(&s, ControllerKind::Pid, 1, &mut |_, _| true).expect("runs");
    assert_eq!(r.states[..=10], clean.states[..=10]);
}

#[test]
fn fault_values_out_of_their_domain_name_the_field() {
    let base = load_scenario("example1");
    type Mutation = Box<dyn Fn(&mut mwmr_dmpc::Scenario)>;
    let cases: [(&str, Mutation); 7] = [
        (
            "sensing.position_noise",
            Box::new(|s| s.sensing.position_noise = -0.1),
        ),
        (
            "sensing.pose_filter_time",
            Box::new(|s| s.sensing.pose_filter_time = -0.25),
        ),
        (
            "sensing.pose_filter_time",
            Box::new(|s| s.sensing.pose_filter_time = 1e9),
        ),
        (
            "sensing.heading_noise",
            Box::new(|s| s.sensing.heading_noise = f64::NAN),
        ),
        (
            "failures[0].robot",
            Box::new(|s| s.failures = vec![fail(99, 1.0, FailureKind::Stop)]),
        ),
        (
            "failures[0].time",
            Box::new(|s| s.failures = vec![fail(1, 13.0, FailureKind::Stop)]),
        ),
        (
            "failures[0].time",
            Box::new(|s| s.failures = vec![fail(1, -1.0, FailureKind::Crash)]),
        ),
    ];
    for (field, mutate) in cases {
        let mut s = base.clone();
        mutate(&mut s);
        let err = s.validate().expect_err(field);
        assert_eq!(err.field(), Some(field), "{}", err.message);
    }
    let text = "[[failures]]\nrobot = 1\ntime = 1.0\nkind = \"explode\"\n";
    let err = mwmr_dmpc::Scenario::from_toml_str(text, "f.toml").expect_err("unknown kind");
    assert!(err.to_string().contains("explode"), "{err}");
}
