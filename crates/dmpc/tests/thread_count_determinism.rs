//! Results must be bitwise identical for any rayon pool size (the run solves agents in parallel).

mod common;

use common::robot;
use mwmr_dmpc::reference::Reference;
use mwmr_dmpc::{ControllerKind, Formation, Obstacle, Scenario, run};

fn scenario() -> Scenario {
    Scenario {
        name: "det".into(),
        duration: 1.0,
        robots: vec![
            robot(1, [0.0, 0.0], 0.3, true),
            robot(2, [-0.8, 0.7], 0.0, false),
            robot(3, [-0.9, -0.6], 0.0, false),
            robot(4, [-1.5, 0.0], 0.0, false),
        ],
        formation: Formation {
            offsets: vec![[0.0, 0.0], [-0.7, 0.5], [-0.7, -0.5], [-1.4, 0.0]],
            changes: vec![],
        },
        reference: Some(Reference::Line {
            start: [0.0, 0.0],
            velocity: [0.5, 0.2],
            heading: 0.2,
        }),
        obstacles: vec![Obstacle::Circle {
            center: [0.6, 0.0],
            radius: 0.2,
        }],
        ..Scenario::default()
    }
}

fn in_pool(threads: usize) -> mwmr_dmpc::RunRecord {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    pool.install(|| run(&scenario(), ControllerKind::Pso, 11, &mut |_, _| true))
        .expect("valid scenario")
}

#[test]
fn states_are_bitwise_equal_for_one_and_two_threads() {
    let a = in_pool(1);
    let b = in_pool(2);
    assert_eq!(a.states.len(), 41);
    for (sa, sb) in a.states.iter().zip(&b.states) {
        for (x, y) in sa.iter().zip(sb) {
            let (x, y) = (x.to_array(), y.to_array());
            for (u, v) in x.iter().zip(&y) {
                assert_eq!(u.to_bits(), v.to_bits());
            }
        }
    }
    for (ta, tb) in a.torques.iter().flatten().zip(b.torques.iter().flatten()) {
        for w in 0..4 {
            assert_eq!(ta[w].to_bits(), tb[w].to_bits());
        }
    }
    assert_eq!(a.summary.rms, b.summary.rms);
    assert_eq!(a.summary.consensus_error, b.summary.consensus_error);
    assert_eq!(a.consensus_error, b.consensus_error);
}

#[test]
fn a_different_seed_gives_a_different_run() {
    let a = in_pool(2);
    let b = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool")
        .install(|| run(&scenario(), ControllerKind::Pso, 12, &mut |_, _| true))
        .expect("valid");
    assert_ne!(a.states.last(), b.states.last());
}
