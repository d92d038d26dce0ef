//! The feedback seed ([`DmpcSettings::pso_feedback_seed`](crate::DmpcSettings::pso_feedback_seed)):
//! a plan that a proportional law towards the desired states (31) would follow, given to the
//! swarm as one particle.

use crate::problem::Problem;
use mwmr_model::{rotation, wrap_angle};
use nalgebra::{Vector2, Vector3};

/// The feedback seed's settings.
#[derive(Clone, Copy, Debug)]
pub(super) struct FeedbackLaw {
    /// Time constant `T` (s) of the proportional law.
    pub time: f64,
    /// Feed the desired states' own velocity forward.
    pub feedforward: bool,
    /// Band (m) beyond `R_obs` within which the law slides along obstacles; `0`: off.
    pub slide: f64,
}

impl FeedbackLaw {
    /// The plan into `u` (`4·N_p`): at each predicted step the world velocity
    /// `v = v_d + (x^d(k+s+1) − x(k+s|k)) / T` (`v_d` the desired states' velocity when fed
    /// forward), made wheel speeds `q̇* = J T(θ)ᵀ v`, and the torque that reaches them in one
    /// step through the model's inertia, viscous and friction terms, saturated and rolled out.
    pub fn plan(&self, problem: &Problem, feedforward: bool, u: &mut [f64]) {
        let model = problem.model();
        let p = model.params();
        let h = p.sample_time;
        let n = problem.horizon();
        let desired = problem.desired();
        let t = self.time.max(h);
        let mut x = *problem.initial_state();
        for s in 0..n {
            let d = desired[s];
            let (a, b) = if s == 0 {
                (0, 1.min(n - 1))
            } else {
                (s - 1, s)
            };
            let v_d = if a == b || !(feedforward && self.feedforward) {
                Vector3::zeros()
            } else {
                let dd = desired[b] - desired[a];
                Vector3::new(dd.x, dd.y, wrap_angle(dd.z)) / h
            };
            let e = Vector3::new(d.x - x.pose.x, d.y - x.pose.y, wrap_angle(d.z - x.pose.z));
            let mut v = v_d + e / t;
            if self.slide > 0.0 {
                slide_along_obstacles(problem, &x.pose.xy(), self.slide, t, &mut v);
            }
            let q_star = model.jacobian() * (rotation(x.pose.z).transpose() * v);
            let torque = model.saturate(&model.torque_towards(&x.wheel_speeds, &q_star, h));
            u[4 * s..4 * s + 4].copy_from_slice(torque.as_slice());
            x = model.predict_saturated(&x, &torque, problem.integrator());
        }
    }
}

/// Within `band` of an obstacle's penalty radius `R_obs` (margin included), removes the part of
/// the planar velocity `v` that points into the obstacle, so the seed slides along it instead of
/// stalling against it, and inside `R_obs` pushes out with time constant `t`.
fn slide_along_obstacles(
    problem: &Problem,
    p: &Vector2<f64>,
    band: f64,
    t: f64,
    v: &mut Vector3<f64>,
) {
    let r_obs = problem.weights().r_obs;
    for o in problem.obstacles() {
        let (c, normal) = o.clearance_and_normal(p);
        if c >= r_obs + band {
            continue;
        }
        let inward = v.x * normal.x + v.y * normal.y;
        if inward < 0.0 {
            v.x -= inward * normal.x;
            v.y -= inward * normal.y;
        }
        let push = ((r_obs - c) / t).max(0.0);
        v.x += push * normal.x;
        v.y += push * normal.y;
    }
}
