//! Faults of the robots themselves: noisy sensing (`[sensing]`) and failures (`[[failures]]`),
//! all off by default and seeded by the run's seed.
//!
//! - **Sensing.** A robot measures its own pose with Gaussian noise of standard deviation
//!   `position_noise` (m, each axis) and `heading_noise` (rad), drawn once per (robot, step) and
//!   held over the period, so its on-board drive loop sees the same error as its planner. Wheel
//!   speeds (encoders) are exact. A robot within `R_det` of another senses its position with that
//!   robot's draw of the step (one error per robot and step). With `pose_filter_time` > 0 each
//!   robot plans and drives from a [`PoseFilter`]'s estimate instead of the raw measurement.
//! - **Failures**, from the first sample at or after `time`: `stop` turns the motors off (zero
//!   torque) while the agent keeps planning and sending; `silent` stops the agent (no plan, no
//!   message) while the drive holds the last feed-forward torque; `crash` is both. Robots that
//!   sense a robot without a plan avoid it as an obstacle where it stands
//!   ([`crate::sim::fleet::RobotAgent::answer`]). When the leader fails its last relayed
//!   reference estimate lives on in the followers' messages, extrapolated at its last rate
//!   ([`crate::messages::AgentMessage::reference_at`]): they hold the reference's last motion.

use crate::messages::RobotId;
use crate::seed::{sensing_draw, splitmix64};
use mwmr_model::{Pose, pose_error, rotation};
use serde::{Deserialize, Serialize};

/// Noise on each robot's measurement of its own pose; exact by default.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensingSettings {
    /// Standard deviation of the position error on each axis (m).
    pub position_noise: f64,
    /// Standard deviation of the heading error (rad).
    pub heading_noise: f64,
    /// Time constant (s) of each robot's pose filter ([`PoseFilter`]); 0 takes each measurement
    /// as it is.
    pub pose_filter_time: f64,
}

impl SensingSettings {
    /// Whether measurements are exact (the paper's).
    pub fn is_exact(&self) -> bool {
        self.position_noise <= 0.0 && self.heading_noise <= 0.0
    }

    /// The pose error `(e_x, e_y, e_θ)` of the robot at `index` at `step` in a run seeded with
    /// `seed`: three independent Gaussian draws (Box–Muller) scaled by the deviations.
    pub fn error(&self, seed: u64, step: u64, index: usize) -> [f64; 3] {
        let d = sensing_draw(seed, step, index);
        let (a, b) = gaussian_pair(d, splitmix64(d));
        let (c, _) = gaussian_pair(splitmix64(d ^ 1), splitmix64(d ^ 2));
        [
            a * self.position_noise,
            b * self.position_noise,
            c * self.heading_noise,
        ]
    }
}

/// A robot's estimate of its own pose under noisy sensing (`sensing.pose_filter_time` > 0): a
/// complementary filter that carries the last estimate forward by the wheel odometry's increment
/// (exact, as the encoders are) and moves it the fraction `gain` of the way to each measurement.
/// Its error tends to a deviation of `√(gain / (2 − gain))` times the measurement's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct PoseFilter {
    estimate: Option<Pose>,
    gain: f64,
}

impl PoseFilter {
    /// A filter of time constant `time` (s > 0) sampled every `t_s` s.
    pub fn new(time: f64, t_s: f64) -> Self {
        Self {
            estimate: None,
            gain: -(-t_s / time).exp_m1(),
        }
    }

    /// The estimate after the odometry `increment` (the pose change in the previous pose's body
    /// frame, [`odometry_increment`]) and the measurement `measured`; the first measurement is
    /// taken as it is.
    pub fn update(&mut self, increment: &Pose, measured: &Pose) -> Pose {
        let estimate = match self.estimate {
            None => *measured,
            Some(last) => {
                let predicted = last + rotation(last.z) * increment;
                let innovation = pose_error(measured, &predicted);
                predicted + self.gain * innovation
            }
        };
        self.estimate = Some(estimate);
        estimate
    }
}

/// The pose change from `from` to `to` in `from`'s body frame: what ideal wheel odometry reports.
pub(crate) fn odometry_increment(from: &Pose, to: &Pose) -> Pose {
    rotation(from.z).transpose() * (to - from)
}

/// Two independent standard normal draws from two 64-bit draws (Box–Muller).
fn gaussian_pair(a: u64, b: u64) -> (f64, f64) {
    let unit = |v: u64| (v >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    // u1 in (0, 1] so that its logarithm is finite.
    let u1 = 1.0 - unit(a);
    let u2 = unit(b);
    let r = (-2.0 * u1.ln()).sqrt();
    let phi = std::f64::consts::TAU * u2;
    (r * phi.cos(), r * phi.sin())
}

/// How a robot fails.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureKind {
    /// Motors off; the agent keeps planning and sending.
    Stop,
    /// The agent stops: no plan, no message; the drive holds its last torque.
    Silent,
    /// Both: motors off and nothing sent.
    Crash,
}

impl FailureKind {
    /// Whether the motors are off.
    pub fn motors_off(self) -> bool {
        matches!(self, Self::Stop | Self::Crash)
    }

    /// Whether the agent no longer plans or sends.
    pub fn mute(self) -> bool {
        matches!(self, Self::Silent | Self::Crash)
    }
}

/// One scheduled failure (`[[failures]]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FailureSpec {
    /// The failing robot's id.
    pub robot: RobotId,
    /// When it fails (s).
    pub time: f64,
    /// How it fails.
    pub kind: FailureKind,
}

/// What happened to a robot during a run, in the summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FailureEvent {
    /// The robot's id.
    pub robot: RobotId,
    /// The first step it affected.
    pub step: usize,
    /// That step's time (s).
    pub time: f64,
    /// `stop`, `silent`, `crash` (scheduled) or `unanswered` (its agent gave no answer in time;
    /// recorded at the first such step).
    pub kind: String,
}

/// A robot's fault state on the world's side.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct FaultState {
    pub motors_off: bool,
    pub mute: bool,
    pub unanswered: bool,
}

impl FaultState {
    /// Whether the robot is out of service: its errors leave the RMS, and only violations that
    /// involve a robot still in service count.
    pub fn failed(&self) -> bool {
        self.motors_off || self.mute || self.unanswered
    }
}

/// The failures taking effect at sample `step` (time `t`, period `t_s`), as `(robot index,
/// kind)`: those with `time` in `(t − t_s, t]` (at `step` 0: `time ≤ 0`).
pub(crate) fn failures_at<'a>(
    failures: &'a [FailureSpec],
    index_of: impl Fn(RobotId) -> Option<usize> + 'a,
    step: usize,
    t_s: f64,
) -> impl Iterator<Item = (usize, FailureKind)> + 'a {
    failures.iter().filter_map(move |f| {
        let first = (f.time / t_s - 1e-9).ceil().max(0.0) as usize;
        (first == step)
            .then(|| index_of(f.robot))
            .flatten()
            .map(|i| (i, f.kind))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_noise_has_the_stated_deviation() {
        let s = SensingSettings {
            position_noise: 0.01,
            heading_noise: 0.005,
            pose_filter_time: 0.0,
        };
        let n = 20_000;
        let mut sum = [0.0; 3];
        let mut sq = [0.0; 3];
        for k in 0..n {
            let e = s.error(7, k, 3);
            for a in 0..3 {
                sum[a] += e[a];
                sq[a] += e[a] * e[a];
            }
        }
        for (a, sd) in [(0, 0.01), (1, 0.01), (2, 0.005)] {
            let mean = sum[a] / n as f64;
            let std = (sq[a] / n as f64 - mean * mean).sqrt();
            // Standard errors: mean sd/√n ≈ 0.7 % of sd, std ≈ 0.5 % of sd.
            assert!(mean.abs() < 0.03 * sd, "axis {a}: mean {mean}");
            assert!((std / sd - 1.0).abs() < 0.03, "axis {a}: std {std}");
        }
    }

    #[test]
    fn a_failure_takes_effect_at_the_first_sample_at_or_after_its_time() {
        let f = [FailureSpec {
            robot: 5,
            time: 0.1,
            kind: FailureKind::Crash,
        }];
        let index = |id| (id == 5).then_some(2);
        let at = |k| failures_at(&f, index, k, 0.025).collect::<Vec<_>>();
        assert!(at(3).is_empty());
        assert_eq!(at(4), vec![(2, FailureKind::Crash)]);
        assert!(at(5).is_empty());
    }

    /// A robot turning at 1 rad/s while it drives at 0.5 m/s, its heading crossing ±π.
    fn turning_pose(k: u64) -> Pose {
        let t = k as f64 * 0.025;
        Pose::new(
            0.5 * t.cos(),
            0.5 * t.sin(),
            mwmr_model::wrap_angle(2.5 + t),
        )
    }

    #[test]
    fn the_pose_filter_follows_exact_measurements_exactly() {
        let mut f = PoseFilter::new(0.25, 0.025);
        for k in 0..400 {
            let last = turning_pose(k.max(1) - 1);
            let now = turning_pose(k);
            let e = pose_error(&f.update(&odometry_increment(&last, &now), &now), &now);
            assert!(e.norm() < 1e-12, "step {k}: {e:?}");
        }
    }

    #[test]
    fn the_pose_filter_cuts_the_noise_as_its_gain_says() {
        let s = SensingSettings {
            position_noise: 0.01,
            heading_noise: 0.005,
            pose_filter_time: 0.25,
        };
        let mut f = PoseFilter::new(s.pose_filter_time, 0.025);
        // gain = 1 − e^(−0.1): the error's deviation is √(gain / (2 − gain)) = 0.2294 of the
        // measurement's (an AR(1) process), with the heading's small effect on the increment.
        let gain = 1.0 - (-0.1f64).exp();
        let ratio = (gain / (2.0 - gain)).sqrt();
        let (n, skip) = (40_000u64, 200);
        let mut sq = [0.0; 3];
        for k in 0..n {
            let last = turning_pose(k.max(1) - 1);
            let now = turning_pose(k);
            let measured = now + Pose::from(s.error(3, k, 1));
            let e = pose_error(&f.update(&odometry_increment(&last, &now), &measured), &now);
            if k >= skip {
                for a in 0..3 {
                    sq[a] += e[a] * e[a];
                }
            }
        }
        for (a, sd) in [(0, 0.01), (1, 0.01), (2, 0.005)] {
            let std = (sq[a] / (n - skip) as f64).sqrt();
            // Correlated samples (about 20 steps each): a 5 % band is several standard errors.
            assert!(
                (std / (ratio * sd) - 1.0).abs() < 0.05,
                "axis {a}: {std} against {}",
                ratio * sd
            );
        }
    }
}
