//! One PSO-DMPC agent-step with the paper's settings: N_p = 7, 50 particles × 5 iterations,
//! three neighbours' messages, two obstacles (Example 1's). Also a 4-robot, 12 s closed-loop run.

use criterion::{Criterion, criterion_group, criterion_main};
use mwmr_dmpc::reference::Reference;
use mwmr_dmpc::{
    Agent, AgentMessage, Compensator, ControllerKind, DmpcSettings, Formation, Observation,
    Obstacle, PsoDmpc, RobotSpec, Scenario, run,
};
use mwmr_model::{Pose, RobotModel, RobotParams, State, WheelSpeeds};
use std::hint::black_box;

fn message(sender: u32, x: f64, y: f64, offset: [f64; 2]) -> AgentMessage {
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
    }
}

fn agent_step(c: &mut Criterion) {
    let model = RobotModel::new(RobotParams::default()).expect("paper parameters");
    let dmpc = DmpcSettings::default();
    let controller =
        PsoDmpc::new(1, model.clone(), &dmpc, &mwmr_pso::PsoOptions::default(), 1).expect("valid");
    let compensator =
        Compensator::new(model.clone(), &Default::default()).expect("valid compensator");
    let mut agent = Agent::new(
        1,
        true,
        Box::new(controller),
        compensator,
        model,
        dmpc.integrator,
        dmpc.horizon,
    );
    let reference = Reference::Line {
        start: [2.0, 2.0],
        velocity: [1.0, 1.0],
        heading: std::f64::consts::FRAC_PI_4,
    };
    let inbox = vec![
        message(2, 2.25, 3.2, [-0.5, 0.5]),
        message(3, 2.3, 1.7, [0.5, -0.5]),
        message(4, 1.8, 1.3, [-0.5, -0.5]),
    ];
    let obstacles = vec![
        Obstacle::Circle {
            center: [5.5, 3.5],
            radius: 1.0,
        },
        Obstacle::Circle {
            center: [8.0, 10.0],
            radius: 1.0,
        },
    ];
    let state = State::new(Pose::new(2.25, 2.25, 0.8), WheelSpeeds::repeat(10.0));
    let mut step = 10u64;
    c.bench_function("pso_dmpc_agent_step", |b| {
        b.iter(|| {
            step += 1;
            let obs = Observation {
                id: 1,
                step,
                time: 0.25,
                state: &state,
                offset: [0.5, 0.5],
                reference: Some(&reference),
                inbox: &inbox,
                obstacles: &obstacles,
            };
            black_box(agent.step(black_box(&obs)))
        })
    });
}

fn example_run(c: &mut Criterion) {
    let spec = |id: u32, y: f64, leader: bool| RobotSpec {
        id,
        position: [2.0, y],
        heading: std::f64::consts::FRAC_PI_3,
        velocity: [1.0, 1.0],
        angular_velocity: std::f64::consts::FRAC_PI_4,
        leader,
    };
    let scenario = Scenario {
        name: "example-1".into(),
        duration: 12.0,
        robots: vec![
            spec(1, 2.0, true),
            spec(2, 3.0, false),
            spec(3, 1.5, false),
            spec(4, 1.0, false),
        ],
        formation: Formation {
            offsets: vec![[0.5, 0.5], [-0.5, 0.5], [0.5, -0.5], [-0.5, -0.5]],
            changes: vec![],
        },
        reference: Some(Reference::Line {
            start: [2.0, 2.0],
            velocity: [1.0, 1.0],
            heading: std::f64::consts::FRAC_PI_4,
        }),
        obstacles: vec![
            Obstacle::Circle {
                center: [5.5, 3.5],
                radius: 1.0,
            },
            Obstacle::Circle {
                center: [8.0, 10.0],
                radius: 1.0,
            },
        ],
        ..Scenario::default()
    };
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
    let model = RobotModel::new(RobotParams::default()).expect("paper parameters");
    let state = State::new(Pose::new(2.25, 2.25, 0.8), WheelSpeeds::repeat(10.0));
    let u = mwmr_model::Torque::new(1.0, -2.0, 0.5, 3.0);
    c.bench_function("model_predict", |b| {
        b.iter(|| model.predict(black_box(&state), black_box(&u), dmpc_integrator()))
    });
    let mut problem = mwmr_dmpc::Problem::new(model, &DmpcSettings::default()).expect("valid");
    let reference = Reference::Line {
        start: [2.0, 2.0],
        velocity: [1.0, 1.0],
        heading: std::f64::consts::FRAC_PI_4,
    };
    let inbox = vec![
        message(2, 2.25, 3.2, [-0.5, 0.5]),
        message(3, 2.3, 1.7, [0.5, -0.5]),
        message(4, 1.8, 1.3, [-0.5, -0.5]),
    ];
    let obstacles = vec![
        Obstacle::Circle {
            center: [5.5, 3.5],
            radius: 1.0,
        },
        Obstacle::Circle {
            center: [8.0, 10.0],
            radius: 1.0,
        },
    ];
    problem.update(&Observation {
        id: 1,
        step: 10,
        time: 0.25,
        state: &state,
        offset: [0.5, 0.5],
        reference: Some(&reference),
        inbox: &inbox,
        obstacles: &obstacles,
    });
    let x: Vec<f64> = (0..28).map(|i| ((i * 7) % 11) as f64 - 5.0).collect();
    c.bench_function("problem_cost", |b| b.iter(|| problem.cost(black_box(&x))));
}

fn dmpc_integrator() -> mwmr_model::Integrator {
    DmpcSettings::default().integrator
}

criterion_group!(benches, agent_step, parts, example_run);
criterion_main!(benches);
