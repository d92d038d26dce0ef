//! Unit tests of the problem (26)–(33).

use super::*;
use crate::messages::AgentMessage;
use crate::reference::Reference;
use approx::assert_relative_eq;
use mwmr_model::RobotParams;

fn problem() -> Problem {
    let model = RobotModel::new(RobotParams::default()).expect("paper parameters are valid");
    Problem::new(model, &DmpcSettings::default()).expect("default settings are valid")
}

fn problem_with_leader_gain(d: f64) -> Problem {
    let model = RobotModel::new(RobotParams::default()).expect("paper parameters are valid");
    let settings = DmpcSettings {
        leader_gain: d,
        ..DmpcSettings::default()
    };
    Problem::new(model, &settings).expect("valid settings")
}

#[test]
fn leader_gain_must_be_finite_and_positive() {
    let model = RobotModel::new(RobotParams::default()).expect("paper parameters are valid");
    for d in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let settings = DmpcSettings {
            leader_gain: d,
            ..DmpcSettings::default()
        };
        assert!(Problem::new(model.clone(), &settings).is_err(), "d = {d}");
    }
}

#[test]
fn leader_gain_weights_the_reference_in_eq_31() {
    // A leader at rest with one neighbour 1 m east of its slot and the reference at its slot:
    // x^d = (x̂_j + h_i − h_j + d (x_r + h_i)) / (1 + d), i.e. 1/(1 + d) of the way east.
    let msg = AgentMessage {
        sender: 2,
        step: 0,
        offset: [0.0, 0.0],
        controls: vec![[0.0; 4]; 7],
        states: vec![[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]; 8],
        ..Default::default()
    };
    let reference = Reference::Line {
        start: [0.0, 0.0],
        velocity: [0.0, 0.0],
        heading: 0.0,
    };
    let state = State::default();
    let obs = Observation {
        id: 1,
        step: 0,
        time: 0.0,
        state: &state,
        offset: [0.0, 0.0],
        reference: Some(&reference),
        inbox: &[&msg],
        obstacles: &[],
    };
    for d in [1.0, 10.0] {
        let mut p = problem_with_leader_gain(d);
        p.update(&obs);
        for s in 0..7 {
            assert_relative_eq!(
                p.desired()[s],
                Pose::new(1.0 / (1.0 + d), 0.0, 0.0),
                epsilon = 1e-12
            );
        }
    }
}

#[test]
fn desired_state_is_eq_31_average() {
    // A leader with the paper's d_i = 1 and one neighbour: x^d = ½ (x̂_j + h_i − h_j + x_r + h_i).
    let mut p = problem_with_leader_gain(1.0);
    let state = State::default();
    let msg = AgentMessage {
        sender: 2,
        step: 0,
        offset: [1.0, 0.0],
        controls: vec![[0.0; 4]; 7],
        states: (0..8)
            .map(|s| [s as f64, 2.0, 0.2, 0.0, 0.0, 0.0, 0.0])
            .collect(),
        ..Default::default()
    };
    let reference = Reference::Line {
        start: [0.0, 0.0],
        velocity: [0.0, 0.0],
        heading: 0.0,
    };
    let obs = Observation {
        id: 1,
        step: 0,
        time: 0.0,
        state: &state,
        offset: [0.0, 1.0],
        reference: Some(&reference),
        inbox: &[&msg],
        obstacles: &[],
    };
    p.update(&obs);
    for s in 0..7 {
        let xj = (s + 1) as f64;
        let expect = Pose::new(0.5 * (xj - 1.0), 0.5 * (2.0 + 1.0 + 1.0), 0.1);
        assert_relative_eq!(p.desired()[s], expect, epsilon = 1e-12);
    }
}

#[test]
fn zero_controls_at_desired_cost_only_terminal_free() {
    // A robot at rest exactly at its (held) desired pose with zero torque costs nothing.
    let mut p = problem();
    let state = State::default();
    let obs = Observation {
        id: 1,
        step: 0,
        time: 0.0,
        state: &state,
        offset: [0.0, 0.0],
        reference: None,
        inbox: &[],
        obstacles: &[],
    };
    p.update(&obs);
    let u = vec![0.0; p.dim()];
    assert_relative_eq!(p.cost(&u), 0.0, epsilon = 1e-12);
}

/// Random torque sequences, box vertices among them, from fast and slow states: the
/// robot never ends farther from its start than the reach bound of the solve.
#[test]
fn reach_bounds_every_rollout() {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
    for integrator in [Integrator::SemiImplicitEuler, Integrator::ExplicitEuler] {
        let model = RobotModel::new(RobotParams::default()).expect("valid");
        let settings = DmpcSettings {
            integrator,
            ..DmpcSettings::default()
        };
        let mut p = Problem::new(model, &settings).expect("valid");
        let mut states = vec![State::default(); p.horizon() + 1];
        let mut tightest = f64::INFINITY;
        for trial in 0..400 {
            let scale = [0.0, 1.0, 30.0, 100.0][trial % 4];
            let state = State::new(
                Pose::new(1.0, -2.0, rng.random_range(-4.0..4.0)),
                Vector4::from_fn(|_, _| scale * rng.random_range(-1.0..1.0)),
            );
            let obs = Observation {
                id: 1,
                step: 0,
                time: 0.0,
                state: &state,
                offset: [0.0, 0.0],
                reference: None,
                inbox: &[],
                obstacles: &[],
            };
            p.update(&obs);
            let u: Vec<f64> = (0..p.dim())
                .map(|_| match trial % 3 {
                    0 => rng.random_range(-5.0..5.0),
                    _ => [-5.0, 5.0][rng.random_range(0..2usize)],
                })
                .collect();
            p.rollout(&u, &mut states);
            for (s, x) in states.iter().enumerate() {
                let moved = (x.pose.xy() - state.pose.xy()).norm();
                let bound = p.reach.distance[s];
                assert!(moved <= bound, "step {s}: moved {moved} > bound {bound}");
                if s == p.horizon() {
                    tightest = tightest.min(bound / moved.max(1e-12));
                }
            }
        }
        // and the bound is not vacuous: within a factor of a few of what full torque does
        assert!(tightest < 3.0, "{tightest}");
    }
}

/// The cost with out-of-reach obstacles and neighbours skipped equals (26) summed over all
/// of them, recomputed here from the rollout and the clearance of every obstacle.
#[test]
fn skipped_penalties_match_the_full_sum() {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(8);
    let mut p = problem();
    let Weights {
        q,
        r,
        k_coll,
        r_coll,
        k_obs,
        r_obs,
        terminal: w_t,
    } = p.weights();
    let state = State::new(Pose::new(0.0, 0.0, 0.3), Vector4::repeat(12.0));
    let obstacles = [
        Obstacle::Circle {
            center: [0.9, 0.2],
            radius: 0.5,
        },
        Obstacle::Circle {
            center: [6.0, 0.0],
            radius: 1.0,
        },
        Obstacle::Rectangle {
            center: [0.0, 1.0],
            length: 2.0,
            width: 0.6,
            angle: 0.3,
        },
        Obstacle::Rectangle {
            center: [-9.0, 4.0],
            length: 1.0,
            width: 1.0,
            angle: 0.0,
        },
    ];
    let message = |sender, x: f64, y: f64| AgentMessage {
        sender,
        step: 0,
        offset: [0.0, 0.0],
        controls: vec![[0.0; 4]; 7],
        states: (0..8)
            .map(|s| [x + 0.05 * s as f64, y, 0.0, 0.0, 0.0, 0.0, 0.0])
            .collect(),
        ..Default::default()
    };
    let inbox = [
        message(2, 0.3, 0.1),
        message(3, -0.6, 0.0),
        message(4, 5.0, 5.0),
    ];
    let inbox: Vec<&AgentMessage> = inbox.iter().collect();
    let obs = Observation {
        id: 1,
        step: 0,
        time: 0.0,
        state: &state,
        offset: [0.0, 0.0],
        reference: None,
        inbox: &inbox,
        obstacles: &obstacles,
    };
    p.update(&obs);
    assert!(
        p.active_obstacles.len() < obstacles.len(),
        "some are out of reach"
    );
    let mut states = vec![State::default(); p.horizon() + 1];
    let mut penalised = 0;
    for _ in 0..300 {
        let u: Vec<f64> = (0..p.dim()).map(|_| rng.random_range(-5.0..5.0)).collect();
        p.rollout(&u, &mut states);
        let mut full = 0.0;
        let mut penalties = 0.0;
        for s in 0..p.horizon() {
            let x = &states[s + 1];
            let e = p.pose_error(&x.pose, s);
            let tracking = e.dot(&q.component_mul(&e));
            full += tracking * if s + 1 == p.horizon() { 1.0 + w_t } else { 1.0 };
            let t = p.torque(&u, s);
            full += t.dot(&r.component_mul(&t));
            let pos = x.pose.xy();
            for j in 0..p.neighbour_count() {
                let d = (pos - p.neighbour_position(s, j)).norm();
                if d <= r_coll {
                    penalties += k_coll * (r_coll - d);
                }
            }
            for o in &obstacles {
                let c = o.clearance(&pos);
                if c <= r_obs {
                    penalties += k_obs * (r_obs - c);
                }
            }
        }
        penalised += usize::from(penalties > 0.0);
        assert_relative_eq!(p.cost(&u), full + penalties, max_relative = 1e-12);
    }
    assert!(
        penalised > 30,
        "the near obstacles and neighbours are hit: {penalised}"
    );
}

#[test]
fn penalties_are_linear_inside_the_radius() {
    let mut p = problem();
    let state = State::default();
    let obstacle = Obstacle::Circle {
        center: [1.0, 0.0],
        radius: 0.8,
    };
    let obs = Observation {
        id: 1,
        step: 0,
        time: 0.0,
        state: &state,
        offset: [0.0, 0.0],
        reference: None,
        inbox: &[],
        obstacles: std::slice::from_ref(&obstacle),
    };
    p.update(&obs);
    // Clearance 0.2 < R_obs + margin = 0.3 + 0.05: K_obs · 0.15.
    assert_relative_eq!(
        p.obstacle_penalty(&Vector2::new(0.0, 0.0)),
        1e7 * 0.15,
        epsilon = 1e-6
    );
    // Clearance 0.4: outside.
    assert_relative_eq!(p.obstacle_penalty(&Vector2::new(-0.2, 0.0)), 0.0);
    // Clearance 0.33: inside the margin only.
    assert_relative_eq!(
        p.obstacle_penalty(&Vector2::new(-0.13, 0.0)),
        1e7 * 0.02,
        epsilon = 1e-3
    );
}

#[test]
fn smoothed_penalties_have_no_kink_and_join_the_linear_part() {
    let mut p = problem();
    p.set_penalty_smoothing(0.05);
    let state = State::default();
    let obstacle = Obstacle::Circle {
        center: [1.0, 0.0],
        radius: 0.8,
    };
    let obs = Observation {
        id: 1,
        step: 0,
        time: 0.0,
        state: &state,
        offset: [0.0, 0.0],
        reference: None,
        inbox: &[],
        obstacles: std::slice::from_ref(&obstacle),
    };
    p.update(&obs);
    // R_obs + margin = 0.35 m. Depth δ = 0.15 > w: K (δ − w/2).
    assert_relative_eq!(
        p.obstacle_penalty(&Vector2::new(0.0, 0.0)),
        1e7 * 0.125,
        epsilon = 1e-6
    );
    // δ = 0.02 < w: K δ² / (2w).
    assert_relative_eq!(
        p.obstacle_penalty(&Vector2::new(-0.13, 0.0)),
        1e7 * 0.02 * 0.02 / 0.1,
        epsilon = 1e-3
    );
    // the slope just inside the radius is ~0 instead of K
    let at = |x: f64| p.obstacle_penalty(&Vector2::new(x, 0.0));
    let slope = (at(-0.1499) - at(-0.15)) / 1e-4;
    assert!(slope.abs() < 1e7 * 0.01, "slope {slope}");
}

/// The common translation of large formations: with the paper's (31) a follower's target is
/// only its neighbours' plans, so the formation's translation is anchored through the leader
/// alone and drifts as a group. The reference relayed in the messages (`d_f`) pulls every
/// follower's target towards its own slot.
#[test]
fn translation_drift_follower_target_anchored_by_relayed_reference() {
    // the neighbour (offset 0) plans to drift at +0.1 m per step in y; the reference stays at
    // the origin, relayed from the leader
    let msg = AgentMessage {
        sender: 2,
        step: 0,
        offset: [0.0, 0.0],
        controls: vec![[0.0; 4]; 7],
        states: (0..8)
            .map(|s| [0.0, 0.1 * s as f64, 0.0, 0.0, 0.0, 0.0, 0.0])
            .collect(),
        reference: vec![[0.0, 0.0, 0.0]; 8],
        hops: 0,
        collision_only: false,
    };
    let state = State::default();
    let obs = Observation {
        id: 1,
        step: 0,
        time: 0.0,
        state: &state,
        offset: [0.0, 0.0],
        reference: None,
        inbox: &[&msg],
        obstacles: &[],
    };
    let model = RobotModel::new(RobotParams::default()).expect("valid");
    for gain in [0.0, 3.0] {
        let settings = DmpcSettings {
            reference_relay_gain: gain,
            ..DmpcSettings::default()
        };
        let mut p = Problem::new(model.clone(), &settings).expect("valid");
        p.update(&obs);
        assert_eq!(p.anchored(), gain > 0.0);
        for s in 0..7 {
            // (0.1 (s + 1) + d_f · 0) / (1 + d_f)
            let expect = 0.1 * (s + 1) as f64 / (1.0 + gain);
            assert_relative_eq!(p.desired()[s].y, expect, epsilon = 1e-12);
        }
    }
    // beyond the relayed samples the estimate is extrapolated at a constant rate
    let moving = AgentMessage {
        step: 3,
        reference: vec![[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]],
        ..Default::default()
    };
    let r = moving.reference_at(4, 2).expect("has an estimate");
    assert_relative_eq!(r[0], 0.3, epsilon = 1e-12);
    assert!(AgentMessage::default().reference_at(0, 0).is_none());
}

/// The heading spin of large formations (a 4 × 4 grid's headings turned full circles under
/// PSO-DMPC): with the paper's `"trajectory"`, a neighbour's *planned* rotation becomes this
/// robot's target over the horizon, its plan copies it and sends it back, and the formation's
/// common rotation sustains itself; `"hold"` takes the neighbour's heading at `k+1` only.
#[test]
fn heading_spin_neighbour_planned_rotation_is_not_a_target_with_hold() {
    let msg = AgentMessage {
        sender: 2,
        step: 0,
        offset: [1.0, 0.0],
        controls: vec![[0.0; 4]; 7],
        // rotating at 0.1 rad per step in the neighbour's plan
        states: (0..8)
            .map(|s| [1.0, 0.0, 0.1 * s as f64, 0.0, 0.0, 0.0, 0.0])
            .collect(),
        ..Default::default()
    };
    let state = State::default();
    let obs = Observation {
        id: 1,
        step: 0,
        time: 0.0,
        state: &state,
        offset: [0.0, 0.0],
        reference: None,
        inbox: &[&msg],
        obstacles: &[],
    };
    let model = RobotModel::new(RobotParams::default()).expect("valid");
    for (mode, slope) in [
        (NeighbourHeading::Trajectory, 0.1),
        (NeighbourHeading::Hold, 0.0),
    ] {
        let settings = DmpcSettings {
            neighbour_heading: mode,
            ..DmpcSettings::default()
        };
        let mut p = Problem::new(model.clone(), &settings).expect("valid");
        p.update(&obs);
        for s in 0..7 {
            let expect_theta = 0.1 + slope * s as f64;
            assert_relative_eq!(p.desired()[s].z, expect_theta, epsilon = 1e-12);
            // positions still follow the neighbour's trajectory (here: at rest)
            assert_relative_eq!(p.desired()[s].x, 0.0, epsilon = 1e-12);
        }
    }
}

#[test]
fn the_rate_term_is_the_first_commands_squared_change_and_off_by_default() {
    let mut p = problem();
    let u: Vec<f64> = (0..p.dim()).map(|i| 0.1 * (i % 5) as f64 - 0.2).collect();
    let plain = p.breakdown(&u);
    assert_relative_eq!(plain.rate, 0.0);
    let previous = Torque::new(1.0, -1.0, 0.5, 0.0);
    p.set_rate_term(200.0, previous);
    let with = p.breakdown(&u);
    let change = Torque::new(u[0], u[1], u[2], u[3]) - previous;
    assert_relative_eq!(with.rate, 200.0 * change.norm_squared(), epsilon = 1e-12);
    assert_relative_eq!(with.total(), plain.total() + with.rate, epsilon = 1e-9);
    assert_relative_eq!(p.cost(&u), with.total(), epsilon = 1e-9);
}

/// The observation of robot 1 at rest at the origin (offset 0, no obstacles) at `step`.
fn at_origin<'a>(
    state: &'a State,
    step: u64,
    reference: Option<&'a Reference>,
    inbox: &'a [&'a AgentMessage],
) -> Observation<'a> {
    Observation {
        id: 1,
        step,
        time: step as f64 * RobotParams::default().sample_time,
        state,
        offset: [0.0, 0.0],
        reference,
        inbox,
        obstacles: &[],
    }
}

#[test]
fn a_collision_only_copy_is_avoided_but_is_no_formation_neighbour() {
    // A follower at rest at the origin hears one plan 1 m east; a copy kept for collisions only
    // sits 0.3 m east, inside R_coll + margin (0.5 m).
    let plan_at = |x: f64, collision_only: bool| AgentMessage {
        sender: 2,
        step: 0,
        states: vec![[x, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]; 8],
        controls: vec![[0.0; 4]; 7],
        collision_only,
        ..Default::default()
    };
    let (far, near) = (plan_at(1.0, false), plan_at(0.3, true));
    let state = State::default();
    let zero = vec![0.0; 28];
    let solve = |inbox: &[&AgentMessage]| {
        let mut p = problem();
        p.update(&at_origin(&state, 0, None, inbox));
        (p.desired()[0], p.breakdown(&zero).collision)
    };
    let (alone, no_penalty) = solve(&[&far]);
    let (with_copy, penalty) = solve(&[&far, &near]);
    // (31) averages the formation plans only: the target stays 1 m east.
    assert_eq!(alone, with_copy);
    assert_relative_eq!(alone.x, 1.0, epsilon = 1e-12);
    assert_relative_eq!(no_penalty, 0.0, epsilon = 1e-15);
    // Seven steps 0.2 m inside the radius: K_coll · 0.2 each.
    let k = DmpcSettings::default().k_coll;
    assert_relative_eq!(penalty, 7.0 * k * 0.2, max_relative = 1e-9);
}

#[test]
fn the_late_clearance_measures_a_plan_against_late_positions_within_reach() {
    // A robot at rest at the origin holds still (zero torques); a neighbour's plan holds 0.52 m
    // east, 0.02 m outside R_coll + margin (0.5 m).
    let msg = AgentMessage {
        sender: 2,
        step: 0,
        states: vec![[0.52, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]; 8],
        controls: vec![[0.0; 4]; 7],
        ..Default::default()
    };
    let far = AgentMessage {
        states: vec![[3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]; 8],
        ..msg.clone()
    };
    let state = State::default();
    let zero = vec![0.0; 28];
    let clearance = |m: &AgentMessage, step: u64| {
        let mut p = problem();
        p.update(&at_origin(&state, step, None, &[m]));
        p.late_clearance(&zero)
    };
    // Read at the step it was built for, it is on time: no late position.
    assert!(clearance(&msg, 0).is_infinite());
    // Read three steps late: 0.02 m.
    assert_relative_eq!(clearance(&msg, 3), 0.02, epsilon = 1e-12);
    // A late plan 3 m away is out of this solve's reach.
    assert!(clearance(&far, 3).is_infinite());
}

#[test]
fn past_its_end_a_late_plan_moves_on_with_the_reference_or_is_held() {
    // A leader at the origin whose reference runs east at 1 m/s hears a plan that ends, 3 steps
    // late, 0.6 m north; its last 3 collision positions are past the end.
    let msg = AgentMessage {
        sender: 2,
        step: 0,
        states: vec![[0.0, 0.6, 0.0, 0.0, 0.0, 0.0, 0.0]; 8],
        controls: vec![[0.0; 4]; 7],
        ..Default::default()
    };
    let reference = Reference::Line {
        start: [0.0, 0.0],
        velocity: [1.0, 0.0],
        heading: 0.0,
    };
    let state = State::default();
    let positions = |on: bool| {
        let mut p = problem();
        p.set_late_tail_reference(on);
        p.update(&at_origin(&state, 3, Some(&reference), &[&msg]));
        p.neighbour_positions.clone()
    };
    let (held, moved) = (positions(false), positions(true));
    let ts = RobotParams::default().sample_time;
    for s in 0..7 {
        assert_relative_eq!(held[s].x, 0.0, epsilon = 1e-12);
        // x(k+s+1) is step 4 + s; the plan ends at step 7.
        let past = (4 + s).saturating_sub(7) as f64;
        assert_relative_eq!(moved[s].x, past * ts, epsilon = 1e-12);
        assert_relative_eq!(moved[s].y, 0.6, epsilon = 1e-12);
    }
}
