//! The paper's performance indices (§4, eqs (52)–(53)) and the run's safety and timing figures.
//!
//! Definitions (also in `docs/paper-map.md`, "§4 Metrics"), over the recorded samples
//! `k = 0..=N_t` (`N_t` = steps of the run) and robots `i = 1..M`:
//! - **RMS tracking error (52)**, per component `c ∈ {x, y, θ}`:
//!   `e_c = sqrt( (1 / ((N_t + 1)·M)) Σ_k Σ_i (x_i,c(k) − (x_r(t_k) + h_i(t_k))_c)² )`, the
//!   target being the robot's formation slot `x_r + h_i` (`h_i` with a zero heading component),
//!   the heading error wrapped to `(−π, π]`. The paper's `1/N_t` with the sum over robots would
//!   grow with `M`; we average over robots too.
//! - **Position consensus error (53)** at each sample:
//!   `e_h(k) = (1/M) Σ_i Σ_{j ∈ 𝒩_i(k)} ‖p_i − p_j − (h_i − h_j)‖²`, where `𝒩_i(k)` is the
//!   `R_det` graph of the true positions at `k`; summarised by its mean over samples, its final
//!   value and its maximum.
//! - **Distances and clearances**: every pair's centre distance and every robot's smallest
//!   clearance to an obstacle surface, at every sample, with their minima.
//! - **Safety violations**: the number of (sample, pair) with distance `< R_coll` plus the number
//!   of (sample, robot, obstacle) with clearance `< R_obs`.
//! - **Solve time** per agent-step (µs): mean, median, 99th percentile (nearest rank), maximum.

use serde::{Deserialize, Serialize};

/// RMS tracking errors (52).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Rms {
    /// Along x (m).
    pub x: f64,
    /// Along y (m).
    pub y: f64,
    /// Heading (rad).
    pub theta: f64,
}

/// Summary of the consensus error (53) over time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ConsensusStats {
    /// Mean over samples (m²).
    pub mean: f64,
    /// At the last sample (m²).
    #[serde(rename = "final")]
    pub final_: f64,
    /// Largest value (m²).
    pub max: f64,
}

/// How smooth and physical the applied commands were.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ControlStats {
    /// Mean over robots, wheels and steps `k ≥ 1` of `|τ_w(k) − τ_w(k−1)|` (N·m), the applied
    /// torques averaged over each period: the chatter a motor driver sees.
    pub mean_abs_torque_change: f64,
    /// Largest `|q̇_w|` of any robot's wheel at any sample (rad/s).
    pub max_wheel_speed: f64,
}

impl ControlStats {
    /// The statistics of `torques` `[N_t][M]` and the wheel speeds of `states` `[N_t + 1][M]`.
    pub fn of(torques: &[Vec<mwmr_model::Torque>], states: &[Vec<mwmr_model::State>]) -> Self {
        let (mut sum, mut n) = (0.0, 0usize);
        for pair in torques.windows(2) {
            for (a, b) in pair[0].iter().zip(&pair[1]) {
                sum += (b - a).abs().sum();
                n += 4;
            }
        }
        let max_wheel_speed = states
            .iter()
            .flatten()
            .map(|s| s.wheel_speeds.amax())
            .fold(0.0, f64::max);
        Self {
            mean_abs_torque_change: if n > 0 { sum / n as f64 } else { 0.0 },
            max_wheel_speed,
        }
    }
}

/// Timing statistics (µs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TimingStats {
    /// Mean.
    pub mean: f64,
    /// Median (nearest rank).
    pub p50: f64,
    /// 99th percentile (nearest rank).
    pub p99: f64,
    /// Maximum.
    pub max: f64,
}

impl TimingStats {
    /// Statistics of `samples` (sorted in place); all zero when empty.
    pub fn from_samples(samples: &mut [f64]) -> Self {
        if samples.is_empty() {
            return Self::default();
        }
        samples.sort_unstable_by(f64::total_cmp);
        let n = samples.len();
        let rank = |p: f64| samples[((p * n as f64).ceil() as usize).clamp(1, n) - 1];
        Self {
            mean: samples.iter().sum::<f64>() / n as f64,
            p50: rank(0.5),
            p99: rank(0.99),
            max: samples[n - 1],
        }
    }
}

/// The run's summary (JSON keys fixed by the run API).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Controller name (`pso`, `sqp`, `pid`).
    pub controller: String,
    /// The run's seed.
    pub seed: u64,
    /// Number of robots `M`.
    pub robots: usize,
    /// Number of steps `N_t`.
    pub steps: usize,
    /// RMS tracking errors (52).
    pub rms: Rms,
    /// Consensus error (53).
    pub consensus_error: ConsensusStats,
    /// Smallest distance between two robots (m); `None` with one robot.
    pub min_robot_distance: Option<f64>,
    /// Smallest clearance to an obstacle surface (m); `None` without obstacles.
    pub min_obstacle_clearance: Option<f64>,
    /// Safety violations (module doc).
    pub safety_violations: usize,
    /// Solves that fell back to the shifted previous plan.
    pub solver_fallbacks: usize,
    /// Smoothness of the applied torques and peak wheel speed.
    #[serde(default)]
    pub control: ControlStats,
    /// What the radio did (`[network]`).
    #[serde(default)]
    pub messages: crate::sim::network::MessageStats,
    /// Robots that failed (`[[failures]]`) or whose agent did not answer, with the step.
    #[serde(default)]
    pub failures: Vec<crate::sim::faults::FailureEvent>,
    /// The scenario's warnings from its validation: usable but questionable choices.
    #[serde(default)]
    pub warnings: Vec<String>,
    /// Solve time per agent-step (µs). Not deterministic.
    pub solve_time_us: TimingStats,
    /// Wall time of the whole run (s). Not deterministic.
    pub wall_time_s: f64,
}

/// Accumulates the RMS sums (52).
#[derive(Clone, Copy, Debug, Default)]
pub struct RmsAccumulator {
    sum: [f64; 3],
    count: usize,
}

impl RmsAccumulator {
    /// Adds one robot-sample error `(e_x, e_y, e_θ)` (θ already wrapped).
    pub fn add(&mut self, e: [f64; 3]) {
        for (s, v) in self.sum.iter_mut().zip(e) {
            *s += v * v;
        }
        self.count += 1;
    }

    /// The RMS values (zero with no samples).
    pub fn rms(&self) -> Rms {
        if self.count == 0 {
            return Rms::default();
        }
        let n = self.count as f64;
        Rms {
            x: (self.sum[0] / n).sqrt(),
            y: (self.sum[1] / n).sqrt(),
            theta: (self.sum[2] / n).sqrt(),
        }
    }
}

/// The consensus error (53) of one sample: `positions[i]`, `offsets[i]`, and `neighbours(i)`
/// the neighbour indices of `i`.
pub fn consensus_error<'a>(
    positions: &[[f64; 2]],
    offsets: &[[f64; 2]],
    mut neighbours: impl FnMut(usize) -> &'a [usize],
) -> f64 {
    let m = positions.len();
    if m == 0 {
        return 0.0;
    }
    let mut sum = 0.0;
    for i in 0..m {
        for &j in neighbours(i) {
            let ex = positions[i][0] - positions[j][0] - (offsets[i][0] - offsets[j][0]);
            let ey = positions[i][1] - positions[j][1] - (offsets[i][1] - offsets[j][1]);
            sum += ex * ex + ey * ey;
        }
    }
    sum / m as f64
}

/// Mean, last and maximum of a series (all zero when empty).
pub fn consensus_stats(series: &[f64]) -> ConsensusStats {
    if series.is_empty() {
        return ConsensusStats::default();
    }
    ConsensusStats {
        mean: series.iter().sum::<f64>() / series.len() as f64,
        final_: series[series.len() - 1],
        max: series.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_stats_average_every_wheels_change_and_take_the_fastest_wheel() {
        use mwmr_model::{Pose, State, Torque, WheelSpeeds};
        let t = |a: f64| Torque::new(a, -a, 0.0, 1.0);
        // two robots, three steps: robot 0 changes by (1, 1, 0, 0) twice, robot 1 not at all
        let torques = vec![
            vec![t(0.0), t(2.0)],
            vec![t(1.0), t(2.0)],
            vec![t(2.0), t(2.0)],
        ];
        let state = |q: f64| State::new(Pose::zeros(), WheelSpeeds::new(0.0, q, -2.0 * q, 0.0));
        let states = vec![vec![state(1.0), state(-3.0)]; 4];
        let c = ControlStats::of(&torques, &states);
        // Σ|Δτ| = 2 changes × 2 N·m; averaged over 2 steps × 2 robots × 4 wheels
        approx::assert_relative_eq!(c.mean_abs_torque_change, 4.0 / 16.0, epsilon = 1e-15);
        approx::assert_relative_eq!(c.max_wheel_speed, 6.0, epsilon = 1e-15);
        assert_eq!(ControlStats::of(&[], &[]), ControlStats::default());
    }
    use approx::assert_relative_eq;

    #[test]
    fn percentiles_by_nearest_rank() {
        let mut v: Vec<f64> = (1..=100).rev().map(f64::from).collect();
        let t = TimingStats::from_samples(&mut v);
        assert_relative_eq!(t.mean, 50.5);
        assert_relative_eq!(t.p50, 50.0);
        assert_relative_eq!(t.p99, 99.0);
        assert_relative_eq!(t.max, 100.0);
    }

    #[test]
    fn consensus_error_is_zero_in_formation_and_counts_each_ordered_pair() {
        let offsets = [[0.0, 0.0], [1.0, 0.0]];
        let all: [&[usize]; 2] = [&[1], &[0]];
        let exact = [[3.0, 3.0], [4.0, 3.0]];
        assert_relative_eq!(consensus_error(&exact, &offsets, |i| all[i]), 0.0);
        // 0.1 m off along y: each of the two ordered pairs contributes 0.01; divided by M = 2.
        let off = [[3.0, 3.0], [4.0, 3.1]];
        assert_relative_eq!(
            consensus_error(&off, &offsets, |i| all[i]),
            0.01,
            epsilon = 1e-12
        );
    }

    #[test]
    fn summary_serialises_final_key() {
        let s = ConsensusStats {
            mean: 1.0,
            final_: 2.0,
            max: 3.0,
        };
        let j = serde_json::to_string(&s).expect("serialisable");
        assert!(j.contains("\"final\":2.0"), "{j}");
    }

    #[test]
    fn rms_of_constant_error() {
        let mut a = RmsAccumulator::default();
        for _ in 0..10 {
            a.add([0.3, -0.4, 0.0]);
        }
        let r = a.rms();
        assert_relative_eq!(r.x, 0.3, epsilon = 1e-12);
        assert_relative_eq!(r.y, 0.4, epsilon = 1e-12);
    }
}
