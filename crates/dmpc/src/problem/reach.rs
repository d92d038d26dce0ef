//! How far a robot can move over the horizon from its current wheel speeds, whatever torques it
//! applies: the bound that lets a solve skip obstacles and neighbours out of reach (exactly: the
//! skipped terms are zero for every decision).

use mwmr_model::{Integrator, RobotModel};
use nalgebra::Vector4;

/// A bound on how far the robot can move within the horizon, whatever the torques in the box.
///
/// The wheel step (see `mwmr_model::friction`) is `q̇⁺ = A q̇ + M⁻¹(h u − p)` with
/// `A = I − h M⁻¹ K`, `K = H R_w²`, and a friction impulse `|p_i| ≤ h f R_w`; it is linear in
/// `(q̇₀, u, p)`, so the planar body velocity after `s` steps, `B q̇_s` (`B` the first two rows
/// of `J⁺`), obeys
///
/// `‖B q̇_s‖ ≤ ‖B Aˢ q̇₀‖ + Σ_{j<s} G_j`,  `G_j = max_{u ∈ box} ‖B Aʲ M⁻¹ u‖ h + Σ_i h f R_w ‖B Aʲ M⁻¹ e_i‖`
///
/// (the maximum of a norm over the box is at one of its 16 vertices). The rotation `T(θ)`
/// preserves lengths, so the position moves by at most `h ‖B q̇‖` per step (with `q̇_{s+1}`
/// for semi-implicit Euler, `q̇_s` for explicit), and the signed distance to an obstacle,
/// being 1-Lipschitz, changes by at most the distance moved. An obstacle (or a neighbour's
/// position at step `s`) farther than `R_obs` (`R_coll`) plus that reach from the start can
/// give no penalty in this solve; a margin covers round-off in the rollout.
#[derive(Clone, Debug)]
pub(super) struct Reach {
    /// `B Aʲ`, `j = 0..=N_p`.
    pub(super) b_a: Vec<nalgebra::Matrix2x4<f64>>,
    /// `G_j`, `j = 0..N_p`.
    pub(super) growth: Vec<f64>,
    /// Cumulative bound on `‖p(k+s|k) − p(k)‖`, `s = 0..=N_p`, for the current solve.
    pub(super) distance: Vec<f64>,
}

/// Absolute slack (m) added to the reach bound and the radii before an obstacle or a
/// neighbour is skipped: far above the round-off of a 7-step rollout, far below any radius.
pub(super) const REACH_MARGIN: f64 = 1e-6;

impl Reach {
    pub(super) fn new(model: &RobotModel, horizon: usize) -> Self {
        let p = model.params();
        let h = p.sample_time;
        let minv = *model.mass_matrix_inv();
        let k = model.viscous_matrix() * (p.wheel_radius * p.wheel_radius);
        let a = nalgebra::Matrix4::identity() - minv * k * h;
        let b = model.jacobian_pinv().fixed_rows::<2>(0).into_owned();
        let friction = model.friction_force() * p.wheel_radius * h;
        let (lo, hi) = (p.torque_min, p.torque_max);
        let mut b_a = Vec::with_capacity(horizon + 1);
        let mut growth = Vec::with_capacity(horizon);
        let mut power = b;
        for j in 0..=horizon {
            b_a.push(power);
            if j < horizon {
                let g = power * minv;
                let drive = (0..16)
                    .map(|v| {
                        let u = Vector4::from_fn(|i, _| if v & (1 << i) != 0 { hi } else { lo });
                        (g * u).norm()
                    })
                    .fold(0.0, f64::max);
                let impulse: f64 = (0..4).map(|i| g.column(i).norm()).sum();
                // relative slack for the round-off of these products themselves
                growth.push((drive * h + impulse * friction) * (1.0 + 1e-9));
            }
            power *= a;
        }
        Self {
            b_a,
            growth,
            distance: vec![0.0; horizon + 1],
        }
    }

    /// Fills `distance` for a solve from wheel speeds `q0` (a NaN bound skips nothing).
    pub(super) fn update(&mut self, q0: &Vector4<f64>, integrator: Integrator, h: f64) {
        let n = self.growth.len();
        let speed = |s: usize, growth: f64| (self.b_a[s] * q0).norm() + growth;
        let mut grown = 0.0; // Σ_{j<s} G_j
        let mut previous = speed(0, 0.0);
        self.distance[0] = 0.0;
        for s in 0..n {
            grown += self.growth[s];
            let next = speed(s + 1, grown);
            let moving = match integrator {
                Integrator::ExplicitEuler => previous,
                Integrator::SemiImplicitEuler => next,
            };
            self.distance[s + 1] = self.distance[s] + h * moving * (1.0 + 1e-9);
            previous = next;
        }
    }
}
