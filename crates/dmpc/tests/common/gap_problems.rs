//! Recorded single-step problems in Example 1-like situations (paper §4.1: square formation of
//! side 1 m moving along `x_r = (2 + t, 2 + t)`, heading π/4, obstacles at (5.5, 3.5) and
//! (8, 10) of radius 1), shared by the `sqp_step` bench, the `optimality_gap` example and the
//! `sqp_step_damping` test.
//!
//! Each problem is one robot's view at one step: its measured state (near its formation slot,
//! moving with the formation), the neighbours' messages (assumed trajectories at the formation
//! velocity from slightly perturbed positions), the obstacles, and for the leader the reference.
//! A third of them put the robot within reach of obstacle 1, and some put a neighbour inside
//! `R_coll`, so the piecewise-linear penalties (32)–(33) are active.

pub use super::example1::{OFFSETS, obstacles, reference};
use mwmr_dmpc::{AgentMessage, Obstacle, Reference};
use mwmr_model::{Pose, RobotModel, State};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::FRAC_PI_4;

/// One recorded agent-step.
#[derive(Clone, Debug)]
pub struct Case {
    /// A label for tables.
    pub label: String,
    /// Robot id (1 = leader).
    pub id: u32,
    /// Step index.
    pub step: u64,
    /// Time (s).
    pub time: f64,
    /// Measured state.
    pub state: State,
    /// Own offset.
    pub offset: [f64; 2],
    /// The reference (leader only).
    pub reference: Option<Reference>,
    /// Neighbours' messages.
    pub inbox: Vec<AgentMessage>,
    /// Obstacles.
    pub obstacles: Vec<Obstacle>,
}

impl Case {
    /// The inbox as the observation lists it.
    pub fn inbox_refs(&self) -> Vec<&AgentMessage> {
        self.inbox.iter().collect()
    }

    /// The observation of this case, `inbox` being [`Self::inbox_refs`].
    pub fn observation<'a>(&'a self, inbox: &'a [&'a AgentMessage]) -> mwmr_dmpc::Observation<'a> {
        mwmr_dmpc::Observation {
            id: self.id,
            step: self.step,
            time: self.time,
            state: &self.state,
            offset: self.offset,
            reference: self.reference.as_ref(),
            inbox,
            obstacles: &self.obstacles,
        }
    }
}

fn uniform(rng: &mut Xoshiro256PlusPlus, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
}

/// A state at `pose` moving with world velocity `v`.
fn moving(model: &RobotModel, pose: Pose, v: [f64; 2], turn: f64) -> State {
    let w = model.wheel_speeds_for_world_velocity(
        pose.z,
        &mwmr_model::nalgebra::Vector3::new(v[0], v[1], turn),
    );
    State::new(pose, w)
}

/// The message of neighbour `j` at step `step`: `N_p + 1` states at the formation velocity from
/// `p` (heading π/4), zero controls.
fn message(
    model: &RobotModel,
    sender: u32,
    step: u64,
    p: [f64; 2],
    v: [f64; 2],
    horizon: usize,
) -> AgentMessage {
    let ts = model.params().sample_time;
    let states = (0..=horizon)
        .map(|s| {
            let t = s as f64 * ts;
            moving(
                model,
                Pose::new(p[0] + v[0] * t, p[1] + v[1] * t, FRAC_PI_4),
                v,
                0.0,
            )
            .to_array()
        })
        .collect();
    AgentMessage {
        sender,
        step,
        offset: OFFSETS[(sender - 1) as usize],
        controls: vec![[0.0; 4]; horizon],
        states,
        ..Default::default()
    }
}

/// `count` cases, deterministic in `seed`. Every case has three neighbours' messages and both
/// obstacles; one in three is the leader (with the reference).
pub fn cases(model: &RobotModel, horizon: usize, count: usize, seed: u64) -> Vec<Case> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let ts = model.params().sample_time;
    let r = reference();
    let mut out = Vec::with_capacity(count);
    for c in 0..count {
        let id = (c % 4) as u32 + 1;
        let near_obstacle = c % 3 == 1;
        let close_neighbour = c % 5 == 2;
        // Time: along the line, or where the formation passes obstacle 1 (around t ≈ 2.5 s).
        let t = if near_obstacle {
            uniform(&mut rng, 1.8, 2.8)
        } else {
            uniform(&mut rng, 0.5, 6.0)
        };
        let step = (t / ts).round() as u64;
        let time = step as f64 * ts;
        let centre = r.pose(time);
        let slot = |i: u32| {
            let h = OFFSETS[(i - 1) as usize];
            [centre.x + h[0], centre.y + h[1]]
        };
        let v = [
            1.0 + uniform(&mut rng, -0.2, 0.2),
            1.0 + uniform(&mut rng, -0.2, 0.2),
        ];
        let own = slot(id);
        let mut pos = [
            own[0] + uniform(&mut rng, -0.2, 0.2),
            own[1] + uniform(&mut rng, -0.2, 0.2),
        ];
        if near_obstacle {
            // Place the robot at clearance 0.15–0.5 m from obstacle 1, on the side it passes.
            let phi = uniform(&mut rng, -2.6, -1.6);
            let dist = 1.0 + uniform(&mut rng, 0.15, 0.5);
            pos = [5.5 + dist * phi.cos(), 3.5 + dist * phi.sin()];
        }
        let heading = FRAC_PI_4 + uniform(&mut rng, -0.3, 0.3);
        let state = moving(
            model,
            Pose::new(pos[0], pos[1], heading),
            v,
            uniform(&mut rng, -0.3, 0.3),
        );
        let mut inbox = Vec::new();
        for j in 1..=4u32 {
            if j == id {
                continue;
            }
            let mut p = slot(j);
            p[0] += uniform(&mut rng, -0.1, 0.1);
            p[1] += uniform(&mut rng, -0.1, 0.1);
            if close_neighbour && inbox.is_empty() {
                // A neighbour 0.35–0.45 m away: inside R_coll = 0.45 m.
                let phi = uniform(&mut rng, 0.0, std::f64::consts::TAU);
                let d = uniform(&mut rng, 0.35, 0.45);
                p = [pos[0] + d * phi.cos(), pos[1] + d * phi.sin()];
            }
            inbox.push(message(model, j, step, p, [1.0, 1.0], horizon));
        }
        let label = format!(
            "{}{}{}",
            if id == 1 { "leader" } else { "follower" },
            if near_obstacle { "+obstacle" } else { "" },
            if close_neighbour { "+close" } else { "" }
        );
        out.push(Case {
            label,
            id,
            step,
            time,
            state,
            offset: OFFSETS[(id - 1) as usize],
            reference: (id == 1).then(reference),
            inbox,
            obstacles: obstacles(),
        });
    }
    out
}
