//! What a robot can know: messages are one step old, never current, and only from robots
//! within `R_det`. A recording controller wraps PSO-DMPC and keeps every observation it gets.

mod common;

use common::{line_along_x, lone_leader_observation, robot};
use mwmr_dmpc::sim::run::run_with;
use mwmr_dmpc::{
    AgentMessage, Controller, DmpcError, Formation, Observation, Plan, PsoDmpc, Scenario,
    SolveStats,
};
use mwmr_model::{PlantSettings, RobotModel, State};
use std::sync::{Arc, Mutex};

#[derive(Clone, Debug)]
struct Seen {
    step: u64,
    state: State,
    inbox: Vec<AgentMessage>,
    plan: Plan,
    has_reference: bool,
}

#[derive(Debug)]
struct Recorder {
    inner: PsoDmpc,
    log: Arc<Mutex<Vec<Seen>>>,
}

impl Controller for Recorder {
    fn name(&self) -> &'static str {
        "recorder"
    }
    fn solve(&mut self, obs: &Observation<'_>, plan: &mut Plan) -> SolveStats {
        let stats = self.inner.solve(obs, plan);
        self.log.lock().expect("not poisoned").push(Seen {
            step: obs.step,
            state: *obs.state,
            inbox: obs.inbox.iter().map(|&m| m.clone()).collect(),
            plan: plan.clone(),
            has_reference: obs.reference.is_some(),
        });
        stats
    }
}

fn scenario(far: f64) -> Scenario {
    Scenario {
        name: "info".into(),
        duration: 0.5,
        robots: vec![
            robot(1, [0.0, 0.0], 0.0, true),
            robot(2, [-0.8, 0.6], 0.0, false),
            robot(3, [far, 0.0], 0.0, false),
        ],
        formation: Formation {
            offsets: vec![[0.0, 0.0], [-0.7, 0.5], [1.0, 0.0]],
            changes: vec![],
        },
        reference: Some(line_along_x()),
        // Model uncertainty and disturbance: the true state differs from any prediction.
        plant: PlantSettings::default(),
        ..Scenario::default()
    }
}

fn record(s: &Scenario) -> Vec<Vec<Seen>> {
    let logs: Vec<Arc<Mutex<Vec<Seen>>>> = (0..s.robots.len())
        .map(|_| Arc::new(Mutex::new(Vec::new())))
        .collect();
    let make = |i: usize,
                spec: &mwmr_dmpc::RobotSpec,
                model: RobotModel|
     -> Result<Box<dyn Controller>, DmpcError> {
        Ok(Box::new(Recorder {
            inner: PsoDmpc::new(spec.id, model, &s.dmpc, &s.pso, 9)?,
            log: Arc::clone(&logs[i]),
        }))
    };
    run_with(s, "recorder", 9, &make, &mut |_, _| true).expect("valid scenario");
    logs.iter()
        .map(|l| l.lock().expect("not poisoned").clone())
        .collect()
}

#[test]
fn messages_are_one_step_old_never_current() {
    let logs = record(&scenario(3.0));
    let steps = logs[0].len();
    assert_eq!(steps, 20);
    for k in 1..steps {
        for (i, log) in logs.iter().enumerate() {
            let seen = &log[k];
            assert_eq!(seen.step, k as u64);
            for msg in &seen.inbox {
                let j = (msg.sender - 1) as usize;
                assert_ne!(j, i, "a robot does not hear itself");
                assert_eq!(
                    msg.step, k as u64,
                    "assumed trajectory starts at the current step"
                );
                // It is what j predicted at k − 1 for step k: x*_j(k | k − 1) …
                let predicted = log_plan_state(&logs[j][k - 1].plan, 1);
                assert_eq!(
                    bits(&msg.states[0]),
                    bits(&predicted),
                    "message = previous prediction (bitwise)"
                );
                // … and (24): û_j(k + s | k) = u*_j(k + s | k − 1), last one repeated.
                let prev = &logs[j][k - 1].plan.controls;
                for s in 0..msg.controls.len() {
                    let u = prev[(s + 1).min(prev.len() - 1)];
                    assert_eq!(bits(&msg.controls[s]), bits(u.as_slice()));
                }
                // … and not j's true current state, which the uncertain plant moved elsewhere.
                let truth = logs[j][k].state.to_array();
                assert_ne!(
                    bits(&msg.states[0]),
                    bits(&truth),
                    "robot {i} must not see robot {j}'s state"
                );
            }
        }
    }
    // Only the leader is handed the reference.
    assert!(logs[0].iter().all(|s| s.has_reference));
    assert!(logs[1..].iter().flatten().all(|s| !s.has_reference));
}

/// Bit patterns: these comparisons are the bitwise contract of the message, not approximations.
fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn log_plan_state(plan: &Plan, s: usize) -> [f64; 7] {
    plan.states[s].to_array()
}

#[test]
fn first_step_hears_the_initial_announcements() {
    let logs = record(&scenario(3.0));
    for msg in &logs[0][0].inbox {
        assert_eq!(msg.step, 0);
        assert!(
            msg.controls
                .iter()
                .all(|u| u.iter().all(|v| v.abs() < 1e-300))
        );
        let j = (msg.sender - 1) as usize;
        assert_eq!(
            bits(&msg.states[0]),
            bits(&logs[j][0].state.to_array()),
            "x_j(0)"
        );
    }
    assert_eq!(logs[0][0].inbox.len(), 2);
}

#[test]
fn a_robot_outside_the_detection_range_is_not_heard() {
    // Robot 3 starts 6 m from robot 1 (R_det = 5 m) and 6.8 m from robot 2.
    let logs = record(&scenario(6.0));
    let senders =
        |i: usize, k: usize| -> Vec<u32> { logs[i][k].inbox.iter().map(|m| m.sender).collect() };
    assert_eq!(senders(0, 0), vec![2]);
    assert_eq!(senders(1, 0), vec![1]);
    assert!(senders(2, 0).is_empty(), "isolated robot hears nobody");
}

#[test]
fn a_solve_is_a_function_of_the_own_observation_only() {
    // Replaying robot 1's recorded observations (own state, own offset, inbox, reference) into a
    // fresh controller reproduces every plan of the closed-loop run bit for bit: nothing else —
    // no other robot's true state — entered its solves.
    let s = scenario(3.0);
    let logs = record(&s);
    let model = RobotModel::new(s.robot.clone()).expect("valid");
    let mut c = PsoDmpc::new(1, model, &s.dmpc, &s.pso, 9).expect("valid");
    let mut plan = Plan::default();
    let reference = s.reference.as_ref().expect("the leader's reference");
    for seen in &logs[0] {
        let inbox: Vec<&AgentMessage> = seen.inbox.iter().collect();
        let obs = Observation {
            time: seen.step as f64 * s.robot.sample_time,
            inbox: &inbox,
            ..lone_leader_observation(seen.step, &seen.state, reference, &[])
        };
        c.solve(&obs, &mut plan);
        assert_eq!(plan, seen.plan, "step {}", seen.step);
    }
}
