//! The working set of penalty terms (32)–(33): the collision and obstacle terms of the horizon
//! within [`SqpSettings::penalty_margin`] of their radius, each with what the QP needs of its
//! distance at the rollout: value, gradient (the row `∇dᵀ G` of the QP) and curvature (for the
//! Hessian). See the module docs, "The SQP iteration".
//!
//! [`SqpSettings::penalty_margin`]: crate::settings::SqpSettings::penalty_margin

use super::linearization::Rollout;
use crate::obstacle::Obstacle;
use crate::problem::{Problem, Weights};
use mwmr_model::nalgebra::Vector2;

/// One collision or obstacle term of the working set: `K (R − d)` when `d ≤ R`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Term {
    pub(super) gain: f64,
    pub(super) radius: f64,
    pub(super) distance: f64,
    /// Prediction step `s` of the term (its position is `p(k+s+1)`).
    pub(super) step: usize,
    /// Index of the term among all `N_p·(neighbours + obstacles)` (for its multiplier).
    pub(super) key: usize,
    /// Tangent `t̂` and curvature `κ` of the distance: `∇²_p d = κ t̂ t̂ᵀ`.
    pub(super) tangent: Vector2<f64>,
    pub(super) curvature: f64,
    /// Unit normal `∇_p d` (the gradient of the distance).
    pub(super) normal: Vector2<f64>,
}

/// The terms of the working set and their rows of the QP.
#[derive(Clone, Debug, Default)]
pub(super) struct WorkingSet {
    pub(super) terms: Vec<Term>,
    /// Row `i` of the working set: `∇d_iᵀ ∂p/∂u` at `[i·4N_p ..]`.
    pub(super) rows: Vec<f64>,
}

impl WorkingSet {
    /// Collects the terms with `d ≤ R + margin` at the rollout's positions `p(k+s+1)`, by step,
    /// neighbours before obstacles.
    pub(super) fn collect(&mut self, problem: &Problem, rollout: &Rollout, margin: f64) {
        let n = problem.horizon();
        let Weights {
            k_coll,
            r_coll,
            k_obs,
            r_obs,
            ..
        } = problem.weights();
        self.terms.clear();
        self.rows.clear();
        for s in 0..n {
            let p = rollout.states[s + 1].pose.xy();
            let nn = problem.neighbour_count();
            let per_step = nn + problem.obstacles().len();
            let mut add = |key: usize,
                           gain: f64,
                           radius: f64,
                           distance: f64,
                           normal: Vector2<f64>,
                           curvature: f64| {
                self.terms.push(Term {
                    gain,
                    radius,
                    distance,
                    step: s,
                    key,
                    tangent: Vector2::new(-normal.y, normal.x),
                    curvature,
                    normal,
                });
                for t in 0..n {
                    for c in 0..4 {
                        let v = if t <= s {
                            let g = &rollout.sens[s * n + t];
                            normal.x * g[(0, c)] + normal.y * g[(1, c)]
                        } else {
                            0.0
                        };
                        self.rows.push(v);
                    }
                }
            };
            for j in 0..problem.neighbour_count() {
                let d = p - problem.neighbour_position(s, j);
                let dist = d.norm();
                if dist <= r_coll + margin {
                    let normal = if dist > 0.0 {
                        d / dist
                    } else {
                        Vector2::new(1.0, 0.0)
                    };
                    let curvature = if dist > 1e-6 { 1.0 / dist } else { 0.0 };
                    add(s * per_step + j, k_coll, r_coll, dist, normal, curvature);
                }
            }
            for (index, o) in problem.obstacles().iter().enumerate() {
                let (c, normal) = o.clearance_and_normal(&p);
                if c <= r_obs + margin {
                    let curvature = obstacle_curvature(o, &p, &normal);
                    add(
                        s * per_step + nn + index,
                        k_obs,
                        r_obs,
                        c,
                        normal,
                        curvature,
                    );
                }
            }
        }
    }
}

/// The curvature `κ` of an obstacle's clearance at `p` across its normal `n`, so that
/// `∇²_p d = κ t̂ t̂ᵀ` with `t̂ ⟂ n`: for the distance `‖p − c(p)‖` to a convex set's closest
/// point `c(p)`, `κ = (1 − ∂(t̂ᵀc)/∂(t̂ᵀp)) / d` (a circle of radius `r`: `1/(d + r)`; a
/// rectangle: 0 beside an edge, `1/d` off a corner). Zero inside or on the surface, where the
/// penalty is not smooth anyway.
pub(super) fn obstacle_curvature(o: &Obstacle, p: &Vector2<f64>, normal: &Vector2<f64>) -> f64 {
    let c = o.clearance(p);
    if c.is_nan() || c <= 1e-6 {
        return 0.0;
    }
    let t = Vector2::new(-normal.y, normal.x);
    let h = 1e-6 * c.max(1e-3);
    let slide = t.dot(&(o.closest_point(&(p + t * h)) - o.closest_point(&(p - t * h)))) / (2.0 * h);
    ((1.0 - slide) / c).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::obstacle_curvature;
    use crate::obstacle::Obstacle;
    use mwmr_model::nalgebra::Vector2;

    /// Second difference of the clearance along the tangent at `p`.
    fn fd_curvature(o: &Obstacle, p: Vector2<f64>) -> f64 {
        let (_, n) = o.clearance_and_normal(&p);
        let t = Vector2::new(-n.y, n.x);
        let h = 1e-4;
        (o.clearance(&(p + t * h)) - 2.0 * o.clearance(&p) + o.clearance(&(p - t * h))) / (h * h)
    }

    #[test]
    fn obstacle_curvature_is_the_clearance_hessian_across_the_normal() {
        let circle = Obstacle::Circle {
            center: [1.0, 2.0],
            radius: 0.5,
        };
        let p = Vector2::new(1.9, 2.4);
        let (d, n) = circle.clearance_and_normal(&p);
        let k = obstacle_curvature(&circle, &p, &n);
        // A circle of radius r: 1/(d + r).
        approx::assert_relative_eq!(k, 1.0 / (d + 0.5), max_relative = 1e-6);
        approx::assert_relative_eq!(k, fd_curvature(&circle, p), max_relative = 1e-4);

        let rect = Obstacle::Rectangle {
            center: [0.0, 0.0],
            length: 2.0,
            width: 1.0,
            angle: 0.3,
        };
        // Beside an edge (straight boundary): zero; off a corner: 1/d.
        let (r, u) = (0.3_f64.cos(), 0.3_f64.sin());
        let local = |x: f64, y: f64| Vector2::new(r * x - u * y, u * x + r * y);
        let beside = local(0.2, 0.9);
        let (_, n) = rect.clearance_and_normal(&beside);
        assert!(obstacle_curvature(&rect, &beside, &n).abs() <= 1e-6);
        let corner = local(1.3, 0.8);
        let (d, n) = rect.clearance_and_normal(&corner);
        approx::assert_relative_eq!(
            obstacle_curvature(&rect, &corner, &n),
            1.0 / d,
            max_relative = 1e-6
        );
        approx::assert_relative_eq!(
            obstacle_curvature(&rect, &corner, &n),
            fd_curvature(&rect, corner),
            max_relative = 1e-4
        );
        // Inside: no curvature (the penalty is not smooth there).
        let inside = Vector2::new(1.1, 2.0);
        let (_, n) = circle.clearance_and_normal(&inside);
        assert!(obstacle_curvature(&circle, &inside, &n).abs() <= 0.0);
    }
}
