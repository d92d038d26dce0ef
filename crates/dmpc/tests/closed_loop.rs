//! Closed-loop behaviour of PSO-DMPC: tracking, formation by consensus, collision avoidance.
//! Short runs with few robots; the bounds are physical facts about the task (distances in metres),
//! not values copied from a previous run.

mod common;

use common::{
    diagonal_line, exact_plant, example1, line_along_x, lone_leader, position_rms_after, robot,
};
use mwmr_dmpc::reference::Reference;
use mwmr_dmpc::{ControllerKind, Formation, Scenario, run};
use std::f64::consts::FRAC_PI_2;

fn go(s: &Scenario) -> mwmr_dmpc::RunRecord {
    run(s, ControllerKind::Pso, 3, &mut |_, _| true).expect("scenario is valid")
}

#[test]
fn lone_leader_tracks_a_line() {
    // 0.5 m/s along a diagonal, heading π/4 held; RMS position error after a 1 s transient
    // below 5 cm (the robot moves 1.25 cm per step).
    // Over several seeds; the heading as an RMS after the transient (a single sample of it
    // carries the optimizer's step-to-step noise).
    let s = lone_leader(diagonal_line(), 4.0);
    for seed in 0..6 {
        let rec = run(&s, ControllerKind::Pso, seed, &mut |_, _| true).expect("scenario is valid");
        let rms = position_rms_after(&rec, 1.0);
        assert!(rms < 0.05, "seed {seed}: RMS after transient {rms} m");
        let heading = heading_rms_after(&rec, 1.0);
        assert!(
            heading < HEADING_BOUND,
            "seed {seed}: heading RMS {heading} rad"
        );
    }
}

/// Heading RMS bound (rad); seeds 0–5 measure 0.040–0.054.
const HEADING_BOUND: f64 = 0.08;

/// RMS of the wrapped heading error of robot 0 over samples at `t >= t0`.
fn heading_rms_after(rec: &mwmr_dmpc::RunRecord, t0: f64) -> f64 {
    let (mut sum, mut n) = (0.0, 0.0);
    for (k, t) in rec.time.iter().enumerate() {
        if *t >= t0 {
            let e = mwmr_model::wrap_angle(rec.states[k][0].pose.z - rec.desired[k][0].z);
            sum += e * e;
            n += 1.0;
        }
    }
    (sum / n).sqrt()
}

#[test]
fn lone_leader_tracks_a_circle() {
    // Radius 2 m at 0.25 rad/s (0.5 m/s), heading along the tangent.
    let r = Reference::Circle {
        center: [0.0, 0.0],
        radius: 2.0,
        angular_rate: 0.25,
        phase: 0.0,
        heading_offset: FRAC_PI_2,
    };
    let rec = go(&lone_leader(r, 4.0));
    let rms = position_rms_after(&rec, 1.0);
    assert!(rms < 0.05, "RMS after transient {rms} m");
}

#[test]
fn followers_that_never_see_the_reference_reach_the_formation() {
    // Leader on a line; two followers start 0.4–0.6 m off their slots and only hear messages.
    let offsets = vec![[0.0, 0.0], [-0.7, 0.5], [-0.7, -0.5]];
    let s = Scenario {
        name: "triangle".into(),
        duration: 6.0,
        robots: vec![
            robot(1, [0.0, 0.0], 0.0, true),
            robot(2, [-1.2, 0.9], 0.0, false),
            robot(3, [-1.0, -1.0], 0.0, false),
        ],
        formation: Formation {
            offsets: offsets.clone(),
            changes: vec![],
        },
        reference: Some(line_along_x()),
        plant: exact_plant(),
        ..Scenario::default()
    };
    let rec = go(&s);
    assert!(rec.consensus_error[0] > 0.1, "starts out of formation");
    // Averaged over the last second (40 samples): PSO with 250 evaluations per solve leaves a
    // few centimetres of jitter on each robot.
    let tail = rec.time.len() - 40;
    for i in 1..3 {
        let mut sum = 0.0;
        for k in tail..rec.time.len() {
            let x = &rec.states[k];
            let rel = [x[i].pose.x - x[0].pose.x, x[i].pose.y - x[0].pose.y];
            sum += ((rel[0] - offsets[i][0]).powi(2) + (rel[1] - offsets[i][1]).powi(2)).sqrt();
        }
        let err = sum / 40.0;
        assert!(
            err < 0.1,
            "follower {i} is on average {err} m from its slot"
        );
    }
    let late: f64 = rec.consensus_error[tail..].iter().sum::<f64>() / 40.0;
    assert!(late < 0.02, "late consensus error {late} m²");
}

#[test]
fn head_on_crossing_keeps_the_safe_distance() {
    // The follower's slot is 1 m behind the leader, but it starts 4 m ahead of it: the two
    // drive straight at each other and must pass at no less than R_coll = 0.45 m.
    let s = Scenario {
        name: "head-on".into(),
        duration: 8.0,
        robots: vec![
            robot(1, [-2.0, 0.0], 0.0, true),
            robot(2, [2.0, 0.02], 0.0, false),
        ],
        formation: Formation {
            offsets: vec![[0.0, 0.0], [-1.0, 0.0]],
            changes: vec![],
        },
        reference: Some(Reference::Line {
            start: [-2.0, 0.0],
            velocity: [0.4, 0.0],
            heading: 0.0,
        }),
        plant: exact_plant(),
        ..Scenario::default()
    };
    // Over several seeds (the optimizer's random numbers): the penalty (32) is soft and the
    // neighbour's trajectory one step old, which `dmpc.safety_margin` covers.
    for seed in 0..6 {
        let rec = run(&s, ControllerKind::Pso, seed, &mut |_, _| true).expect("scenario is valid");
        let min = rec.summary.min_robot_distance.expect("two robots");
        assert!(
            min >= s.dmpc.r_coll,
            "seed {seed}: closest approach {min} m"
        );
        // They did pass: the follower ends behind the leader.
        let last = rec.states.last().expect("states");
        assert!(
            last[1].pose.x < last[0].pose.x,
            "seed {seed}: follower did not pass"
        );
    }
}

#[test]
fn a_formation_change_moves_the_followers_to_their_new_slots() {
    // Triangle until t = 1.5 s, then a column: each robot switches its own offset.
    let new = vec![[0.0, 0.0], [-0.6, 0.0], [-1.2, 0.0]];
    let s = Scenario {
        name: "reconfigure".into(),
        duration: 5.0,
        robots: vec![
            robot(1, [0.0, 0.0], 0.0, true),
            robot(2, [-0.7, 0.5], 0.0, false),
            robot(3, [-0.7, -0.5], 0.0, false),
        ],
        formation: Formation {
            offsets: vec![[0.0, 0.0], [-0.7, 0.5], [-0.7, -0.5]],
            changes: vec![mwmr_dmpc::FormationChange {
                time: 1.5,
                offsets: new.clone(),
            }],
        },
        reference: Some(line_along_x()),
        plant: exact_plant(),
        ..Scenario::default()
    };
    let rec = go(&s);
    // The recorded targets switch at 1.5 s.
    let k_switch = (1.5_f64 / 0.025).round() as usize;
    approx::assert_relative_eq!(rec.desired[k_switch][2].y, 0.0, epsilon = 1e-12);
    approx::assert_relative_eq!(rec.desired[k_switch - 1][2].y, -0.5, epsilon = 1e-12);
    let tail = rec.time.len() - 40;
    for i in 1..3 {
        let mut sum = 0.0;
        for k in tail..rec.time.len() {
            let x = &rec.states[k];
            let rel = [x[i].pose.x - x[0].pose.x, x[i].pose.y - x[0].pose.y];
            sum += ((rel[0] - new[i][0]).powi(2) + (rel[1] - new[i][1]).powi(2)).sqrt();
        }
        let err = sum / 40.0;
        assert!(
            err < 0.1,
            "follower {i} is on average {err} m from its new slot"
        );
    }
    assert!(rec.summary.min_robot_distance.expect("three robots") >= s.dmpc.r_coll);
}

/// Four robots in a 1 m square moving along Example 1's line (1.41 m/s, θ_r = π/4), started in
/// formation with the reference velocity, exact plant, no obstacles: nothing but the consensus
/// loop (31) can move them off their slots.
fn square_on_the_line(leader_gain: f64) -> Scenario {
    let offsets = example1::OFFSETS.to_vec();
    let heading = std::f64::consts::FRAC_PI_4;
    let robots = offsets
        .iter()
        .enumerate()
        .map(|(i, h)| mwmr_dmpc::RobotSpec {
            velocity: [1.0, 1.0],
            ..robot(i as u32 + 1, [2.0 + h[0], 2.0 + h[1]], heading, i == 0)
        })
        .collect();
    let mut s = Scenario {
        name: "square".into(),
        duration: 3.0,
        robots,
        formation: Formation {
            offsets,
            changes: vec![],
        },
        reference: Some(example1::reference()),
        plant: exact_plant(),
        ..Scenario::default()
    };
    s.compensator.enabled = false;
    s.dmpc.leader_gain = leader_gain;
    s
}

#[test]
fn a_square_of_four_keeps_its_common_heading() {
    // With the default leader gain the formation stays on the reference: RMS heading error below
    // 0.2 rad and RMS position error after 1 s below 0.1 m (a tenth of the side). With the
    // paper as printed (d_i = 1, its neighbour headings in (31), no relayed reference) the common
    // mode is barely anchored and the four headings drift together: at least twice the error.
    let rec = go(&square_on_the_line(
        mwmr_dmpc::DmpcSettings::default().leader_gain,
    ));
    let theta = rec.summary.rms.theta;
    let pos = position_rms_after(&rec, 1.0);
    let mut paper = square_on_the_line(1.0);
    mwmr_dmpc::Preset::Paper.apply(&mut paper);
    paper.compensator.enabled = false;
    let literal = go(&paper).summary.rms.theta;
    println!("default: θ {theta:.3} rad, position {pos:.3} m; d_i = 1: θ {literal:.3} rad");
    assert!(theta < 0.2, "RMS heading {theta} rad");
    assert!(pos < 0.1, "RMS position after 1 s {pos} m");
    assert!(
        literal > 2.0 * theta,
        "d_i = 1: {literal} rad vs default {theta} rad"
    );
}
