//! Plain settings structs with the paper's values as `Default` (§4, parameter paragraph).
//!
//! Every struct is `serde(default, deny_unknown_fields)`, so a scenario file names only what
//! differs from the paper. Each field's doc states its unit and default, and every value the paper
//! does not give is marked as our choice (see `docs/paper-map.md`).

mod pid;
mod pso;
mod sqp;

pub use pid::{PidPlan, PidSettings};
pub use pso::PsoBasis;
pub use sqp::SqpSettings;

use mwmr_model::Integrator;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Which controller drives the robots.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// PSO-DMPC, the paper's method (§3).
    #[default]
    Pso,
    /// SQP-DMPC baseline: the same problem solved by sequential quadratic programming.
    Sqp,
    /// PID baseline with the paper's gains.
    Pid,
}

impl ControllerKind {
    /// All controllers, in the order of the paper's tables' columns reversed (ours first).
    pub const ALL: [ControllerKind; 3] = [
        ControllerKind::Pso,
        ControllerKind::Sqp,
        ControllerKind::Pid,
    ];

    /// The lower-case name used on the command line, in TOML and in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            ControllerKind::Pso => "pso",
            ControllerKind::Sqp => "sqp",
            ControllerKind::Pid => "pid",
        }
    }
}

impl fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for ControllerKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "pso" => Ok(ControllerKind::Pso),
            "sqp" => Ok(ControllerKind::Sqp),
            "pid" => Ok(ControllerKind::Pid),
            other => Err(format!(
                "unknown controller `{other}`: expected one of pso, sqp, pid"
            )),
        }
    }
}

/// The finite-horizon problem (26)–(33) shared by PSO-DMPC and SQP-DMPC.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DmpcSettings {
    /// Prediction horizon `N_p` (steps). Paper: 7.
    pub horizon: usize,
    /// Diagonal of `Q` on the pose error `(x, y, θ)`. Paper: `Q = 10⁵ I`.
    pub q: [f64; 3],
    /// Diagonal of `R` on the wheel torques. Paper: `R = I`.
    pub r: [f64; 4],
    /// Collision penalty gain `K_coll` (eq (32)). Paper: 10⁷.
    pub k_coll: f64,
    /// Safe inter-robot distance `R_coll` (m, centre to centre); not in the paper, default 0.45
    /// (docs/paper-map.md).
    pub r_coll: f64,
    /// Obstacle penalty gain `K_obs` (eq (33)). Paper: 10⁷.
    pub k_obs: f64,
    /// Safe clearance `R_obs` (m) from a robot's centre to an obstacle's surface; not in the
    /// paper, default 0.3 (docs/paper-map.md).
    pub r_obs: f64,
    /// Weight of the terminal condition (29) as a penalty: the terminal error
    /// `‖x(k+N_p|k) − x^d(k+N_p)‖²_Q` is added this many times more (a PSO cannot hold an equality).
    pub terminal_weight: f64,
    /// Detection range `R_det` (m): robots farther apart do not hear each other. Paper: 5 m.
    pub detection_range: f64,
    /// Warm-start each solve from the previous solution shifted by one step (Algorithm 1:
    /// "initialized by using the previous predicted optimal control trajectories"). Default true.
    pub warm_start: bool,
    /// The prediction model's integrator `f(·)` of (25)/(27).
    pub integrator: Integrator,
    /// Use the reference at each predicted step, `x_r(k + s + 1)`, in the leader's desired state
    /// (31). The paper prints `x_r(k)` for every `s`, which makes the leader aim at where the
    /// reference *was*; default true (the leader knows the whole reference, Assumption 1).
    pub reference_preview: bool,
    /// The leader's gain `d_i` on the reference in (31) (followers have `d_i = 0`). Paper: 1;
    /// default 10, finite and positive (docs/paper-map.md, "Leader gain").
    pub leader_gain: f64,
    /// Margin (m) added to `R_coll` and `R_obs` where the penalties (32)–(33) start; not in the
    /// paper, default 0.05, `0` is the paper's (docs/paper-map.md, "Safety margin").
    pub safety_margin: f64,
    /// How a neighbour's assumed heading enters the desired state (31): `"hold"` (default) its
    /// `θ̂_j(k+1)` over the horizon, `"trajectory"` the paper's `θ̂_j(k+s+1)`
    /// (docs/paper-map.md, "Neighbour heading").
    pub neighbour_heading: NeighbourHeading,
    /// A follower's gain `d_f` on the reference estimate relayed hop by hop in the messages,
    /// added to (31) as the leader adds `d_i`. `0`: the paper (followers know only their
    /// neighbours' plans); default 10, finite, ≥ 0 (docs/paper-map.md, "Reference relay").
    pub reference_relay_gain: f64,
    /// PSO-DMPC only: the swarm's coordinates, `"body"` (default: three body-frame forces per
    /// step) or `"wheel"` (the paper's four torques) (docs/paper-map.md, "PSO search space").
    pub pso_basis: PsoBasis,
    /// PSO-DMPC only: move blocking, the number of blocks the horizon's inputs share; `0`
    /// (default) or `≥ horizon`: one input per step, as the paper.
    pub pso_blocks: usize,
    /// PSO-DMPC only: seed one particle with a feedback plan towards the desired states (31)
    /// (default true; docs/paper-map.md, "PSO search space").
    pub pso_feedback_seed: bool,
    /// PSO-DMPC only: time constant (s) of the feedback seed's proportional law; > 0, default 0.1.
    pub pso_feedback_time: f64,
    /// PSO-DMPC only: the feedback seed feeds the desired states' velocity forward, where the
    /// target carries the reference (default true).
    pub pso_feedback_feedforward: bool,
    /// PSO-DMPC only: band (m) beyond `R_obs` + margin within which the feedback seed slides
    /// along an obstacle instead of pushing into it; `0`: off, default 0.2.
    pub pso_feedback_slide: f64,
    /// PSO-DMPC only: depth (m) over which the kinks of the penalties (32)–(33) are smoothed
    /// (Huber); `0`: the paper's `K δ`, default 0.05. SQP-DMPC keeps the paper's penalties.
    pub pso_penalty_smoothing: f64,
    /// PSO-DMPC only: after the swarm, try three points between the warm start and its best
    /// and keep the lowest (default true; docs/paper-map.md, "PSO search space").
    pub pso_line_search: bool,
    /// PSO-DMPC only: weight `w_Δ` ((N·m)⁻²) of a term `w_Δ ‖u(k|k) − u(k−1|k−1)‖²` in the
    /// swarm's cost, which damps the swarm's step-to-step noise in the command; `0`: the
    /// paper's cost and the default (docs/paper-map.md, "PSO search space").
    pub pso_rate_weight: f64,
    /// PSO-DMPC only: Gauss–Newton steps that polish the swarm's best plan, each kept only if
    /// it lowers the cost; `0`: the paper (the swarm's best as it is), at most 20, default 1
    /// (docs/paper-map.md, "PSO search space").
    pub pso_refine_steps: usize,
    /// PSO-DMPC only: the polish's steps on a cold solve (no previous plan: a run's first
    /// step), where a step the line search cannot use is retried with Levenberg–Marquardt
    /// damping; `0`: as a warm solve, at most 20, default 20 (docs/paper-map.md, "PSO search
    /// space").
    pub pso_cold_refine_steps: usize,
    /// PSO-DMPC only, network faults only: within `R_coll` + margin + this band (m) of a late
    /// neighbour plan, the polish may not bring the plan closer to it than the swarm's plan;
    /// finite, ≥ 0, default 0.25 (docs/paper-map.md, "Faults").
    pub pso_late_polish_band: f64,
    /// PSO-DMPC only, network faults only: where the swarm's plan is within the band of a late
    /// neighbour plan, the polish runs only if the robot is within this distance (m) of its
    /// desired position `x^d(k+1)`: it sharpens formation keeping, and leaves a transient near a
    /// guess to the swarm; finite, ≥ 0, default 0.05 (docs/paper-map.md, "Faults").
    pub pso_late_polish_error: f64,
    /// PSO-DMPC only, network faults only: past its end, a late neighbour plan's positions in
    /// the collision terms (32) go on with the reference's motion from the plan's last step, as
    /// a robot in formation moves; `false` holds them at its last position, as SQP-DMPC does.
    /// Default true (docs/paper-map.md, "Faults").
    pub pso_late_tail_reference: bool,
    /// A neighbour whose freshest message is older than this many steps is no longer a
    /// formation neighbour (only with network faults; docs/scenarios.md, `[network]`). Default 10.
    pub message_timeout_steps: u32,
    /// A message read more than one step after it was built is shifted so that its assumed
    /// position now is where its sender is sensed (default true; docs/paper-map.md, "Faults").
    /// On the paper's network every message is one step old and this changes nothing.
    pub reanchor_stale_plans: bool,
    /// A re-anchored plan is also bent by the difference between its sender's sensed velocity
    /// (its last two sensed positions) and the plan's own velocity now, growing along the plan
    /// (default true; docs/paper-map.md, "Faults"). Only with `reanchor_stale_plans`.
    pub reanchor_velocity: bool,
    /// Time constant (s) of the smoothing of a sensed robot's velocity (from its last two
    /// sensed positions), used by the bend and by a robot sensed without a plan; `0` (default)
    /// takes it as measured. With `[sensing]` noise σ the raw estimate carries about
    /// `√2 σ / t_s` of noise (docs/paper-map.md, "Faults"). Finite, ≥ 0, ≤ 10.
    pub sensed_velocity_time: f64,
    /// Network faults only: a follower whose messages are late, carry no relayed reference yet
    /// and include none from a leader takes the reference from sensing: its neighbours' sensed
    /// slots `p_j − h_j` on average, moving at the mean sensed velocity of those nearer the
    /// leader's slot (default true; docs/paper-map.md, "Faults"). Only with
    /// `reference_relay_gain` > 0.
    pub sensed_reference: bool,
}

/// How a neighbour's assumed heading enters the desired state (31)
/// ([`DmpcSettings::neighbour_heading`]); positions always follow `p̂_j(k+s+1)`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NeighbourHeading {
    /// `θ̂_j(k+1|k)` held over the horizon: a neighbour's planned rotation is not a target.
    #[default]
    Hold,
    /// `θ̂_j(k+s+1|k)` at every predicted step, as the paper prints (31).
    Trajectory,
}

impl Default for DmpcSettings {
    fn default() -> Self {
        Self {
            horizon: 7,
            q: [1e5; 3],
            r: [1.0; 4],
            k_coll: 1e7,
            r_coll: 0.45,
            k_obs: 1e7,
            r_obs: 0.3,
            terminal_weight: 1.0,
            detection_range: 5.0,
            warm_start: true,
            integrator: Integrator::default(),
            reference_preview: true,
            leader_gain: 10.0,
            safety_margin: 0.05,
            neighbour_heading: NeighbourHeading::Hold,
            reference_relay_gain: 10.0,
            pso_basis: PsoBasis::Body,
            pso_blocks: 0,
            pso_feedback_seed: true,
            pso_feedback_time: 0.1,
            pso_feedback_feedforward: true,
            pso_feedback_slide: 0.2,
            pso_penalty_smoothing: 0.05,
            pso_line_search: true,
            pso_rate_weight: 0.0,
            pso_refine_steps: 1,
            pso_cold_refine_steps: 20,
            pso_late_polish_band: 0.25,
            pso_late_polish_error: 0.05,
            pso_late_tail_reference: true,
            message_timeout_steps: 10,
            reanchor_stale_plans: true,
            reanchor_velocity: true,
            sensed_velocity_time: 0.0,
            sensed_reference: true,
        }
    }
}

/// Where the compensator (39)–(42) runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CompensatorRate {
    /// Once per sampling period `t_s`, with the torque held over the period.
    Sample,
    /// At every plant sub-step within `t_s` (a faster inner loop on the robot).
    #[default]
    Substep,
}

/// The double closed-loop compensator (39)–(42).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CompensatorSettings {
    /// Switch; off gives `u_a = u*(k|k)`. Default on.
    pub enabled: bool,
    /// Diagonal of the outer-loop gain `K₁` (pose error → body velocity, 1/s). Paper: −10³ I₃,
    /// which saturates the motors for centimetre errors and measured 3.7× the tracking error of
    /// no compensation; our default −20 I₃ (see `docs/paper-map.md`, §3.3).
    pub k1: [f64; 3],
    /// Diagonal of the inner-loop gain `K₂` (wheel-speed error → torque, N·m·s/rad). Paper: −I₄;
    /// our default −0.3 I₄ (see `docs/paper-map.md`, §3.3).
    pub k2: [f64; 4],
    /// Where it runs.
    pub rate: CompensatorRate,
    /// The inner loop's desired wheel speed keeps only the plan's body velocity, `J J⁺ q̇_plan`,
    /// so it damps the null mode `[1, 1, −1, −1]` (wheels spinning against one another, which
    /// moves nothing) as the paper's `q̇* = J ẋ*_b` (40) does; `false` follows the plan's null
    /// mode, which nothing then holds (docs/paper-map.md, §3.3). Default true.
    pub damp_null_mode: bool,
}

impl Default for CompensatorSettings {
    fn default() -> Self {
        Self {
            enabled: true,
            k1: [-20.0; 3],
            k2: [-0.3; 4],
            rate: CompensatorRate::default(),
            damp_null_mode: true,
        }
    }
}
