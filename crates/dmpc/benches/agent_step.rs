//! One PSO-DMPC agent-step at a scenario's defaults: N_p = 7, 10 particles × 5 iterations,
//! three neighbours' messages, two obstacles (Example 1's). Also a 4-robot, 12 s closed-loop run.

#[path = "../tests/common/mod.rs"]
mod common;

use common::example1::{OFFSETS, obstacles, reference};
use criterion::{Criterion, criterion_group, criterion_main};
use mwmr_dmpc::{
    Agent, AgentMessage, ControllerKind, DmpcSettings, Observation, Obstacle, PsoDmpc, Reference,
    run,
};
use mwmr_model::{Pose, State, WheelSpeeds};
use std::hint::black_box;

fn message(sender: u32, x: f64, y: f64) -> AgentMessage {
    message_with_offset(sender, x, y, OFFSETS[(sender - 1) as usize])
}

fn message_with_offset(sender: u32, x: f64, y: f64, offset: [f64; 2]) -> AgentMessage {
    AgentMessage {
        sender,
        step: 10,
        offset,
        controls: vec![[0.5, 0.5, 0.5, 0.5]; 7],
        states: (0..8)
            .map(|s| {
                [
                    x + 0.025 * s as f64,
                    y + 0.025 * s as f64,
                    0.785,
                    10.0,
                    10.0,
                    10.0,
                    10.0,
                ]
            })
            .collect(),
        ..Default::default()
    }
}

/// The leader's view in Example 1 at t = 0.25 s: its state, the reference, its three
/// neighbours' messages and the obstacles.
struct LeaderView {
    state: State,
    reference: Reference,
    inbox: Vec<AgentMessage>,
    obstacles: Vec<Obstacle>,
}

impl LeaderView {
    fn new() -> Self {
        Self {
            state: State::new(Pose::new(2.25, 2.25, 0.8), WheelSpeeds::repeat(10.0)),
            reference: reference(),
            inbox: vec![
                message(2, 2.25, 3.2),
                message(3, 2.3, 1.7),
                message(4, 1.8, 1.3),
            ],
            obstacles: obstacles(),
        }
    }

    /// The same leader in a dense neighbourhood: 16 neighbours on a 1 m grid around it
    /// (offsets ±1 m and ±2 m in x and y), the case of a robot inside a large grid formation.
    fn dense() -> Self {
        let mut view = Self::new();
        view.inbox.clear();
        let mut sender = 2;
        for dx in [-2.0, -1.0, 1.0, 2.0] {
            for dy in [-2.0, -1.0, 1.0, 2.0] {
                let offset = [OFFSETS[0][0] + dx, OFFSETS[0][1] + dy];
                view.inbox
                    .push(message_with_offset(sender, 2.25 + dx, 2.25 + dy, offset));
                sender += 1;
            }
        }
        view
    }

    /// The view at `step`; `inbox` lists `self.inbox`.
    fn observation<'a>(&'a self, step: u64, inbox: &'a [&'a AgentMessage]) -> Observation<'a> {
        Observation {
            id: 1,
            step,
            time: 0.25,
            state: &self.state,
            offset: OFFSETS[0],
            reference: Some(&self.reference),
            inbox,
            obstacles: &self.obstacles,
        }
    }
}

fn agent_step(c: &mut Criterion) {
    for (name, view) in [
        ("pso_dmpc_agent_step", LeaderView::new()),
        ("pso_dmpc_agent_step_16_neighbours", LeaderView::dense()),
    ] {
        bench_agent(c, name, &view);
    }
}

fn bench_agent(c: &mut Criterion, name: &str, view: &LeaderView) {
    let model = common::model();
    let dmpc = DmpcSettings::default();
    let swarm = mwmr_dmpc::Scenario::default().pso;
    let controller = PsoDmpc::new(1, model.clone(), &dmpc, &swarm, 1).expect("valid");
    let mut agent = Agent::new(
        1,
        true,
        Box::new(controller),
        model,
        dmpc.integrator,
        dmpc.horizon,
    );
    let inbox: Vec<&AgentMessage> = view.inbox.iter().collect();
    let mut step = 10u64;
    c.bench_function(name, |b| {
        b.iter(|| {
            step += 1;
            black_box(agent.step(black_box(&view.observation(step, &inbox))))
        })
    });
}

/// Example 1 (`scenarios/example1.toml`: Tables 2 and 3, 12 s) closed loop.
fn example_run(c: &mut Criterion) {
    let scenario = common::load_scenario("example1");
    let mut group = c.benchmark_group("closed_loop");
    group.sample_size(10);
    group.bench_function("four_robots_12s", |b| {
        b.iter(|| run(&scenario, ControllerKind::Pso, 1, &mut |_, _| true).expect("valid"))
    });
    group.finish();
}

/// The parts: one cost evaluation (26) and one prediction step (27), to read the agent-step as
/// evaluations × per-evaluation time.
fn parts(c: &mut Criterion) {
    let model = common::model();
    let view = LeaderView::new();
    let u = mwmr_model::Torque::new(1.0, -2.0, 0.5, 3.0);
    c.bench_function("model_predict", |b| {
        b.iter(|| model.predict(black_box(&view.state), black_box(&u), dmpc_integrator()))
    });
    let mut problem = mwmr_dmpc::Problem::new(model, &DmpcSettings::default()).expect("valid");
    let inbox: Vec<&AgentMessage> = view.inbox.iter().collect();
    problem.update(&view.observation(10, &inbox));
    let x: Vec<f64> = (0..28).map(|i| ((i * 7) % 11) as f64 - 5.0).collect();
    c.bench_function("problem_cost", |b| b.iter(|| problem.cost(black_box(&x))));
}

fn dmpc_integrator() -> mwmr_model::Integrator {
    DmpcSettings::default().integrator
}

criterion_group!(benches, agent_step, parts, example_run);
criterion_main!(benches);
