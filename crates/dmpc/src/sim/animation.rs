//! An animation of a run: one self-contained HTML page (no network: the player's script and
//! style are inline) that plays the robots, their trails and formation slots, the obstacles, the
//! reference, the neighbour links within `R_det` and the `R_coll` rings over time in a canvas.
//!
//! The recorded states are decimated to a display rate ([`AnimationOptions::frame_interval`],
//! 0.05 s of simulated time by default, i.e. 20 frames per simulated second) and stored as
//! little-endian `f32` typed arrays in base64 (the statistics as `f64`); the player
//! interpolates between frames. What the
//! player shows beside the picture comes from every recorded sample, not only the frames:
//! - the RMS (52) so far, over all robots and samples up to the frame;
//! - the smallest robot distance at the frame and so far;
//! - the violations so far, counted as the run's summary counts them (a pair closer than
//!   `R_coll`, a robot closer than `R_obs` to an obstacle surface, per sample);
//! - per robot and frame, whether it was in a violation at any sample since the previous frame
//!   (its ring turns red), so a short violation between two frames is not lost.
//!
//! Rings are drawn with radius `R_coll / 2`, so that two rings overlap exactly when the robots
//! are closer than `R_coll`.
//!
//! The page exposes `window.mwmrPlayer` (`seek(t)`, `state(i)`, `robotScreenPosition(i)`,
//! `worldToScreen(x, y)`, `pixel(x, y)`, `stats()`, …; see `animation/player.js`), which the
//! browser test uses.

mod base64;

use crate::sim::error::SimError;
use crate::sim::metrics::RmsAccumulator;
use crate::sim::run::RunRecord;
use crate::sim::scenario::{Scenario, ScenarioError};
use serde::Serialize;

const TEMPLATE: &str = include_str!("animation/player.html");
const SCRIPT: &str = include_str!("animation/player.js");
const STYLE: &str = include_str!("animation/player.css");

/// How the run is turned into frames.
#[derive(Clone, Debug, PartialEq)]
pub struct AnimationOptions {
    /// Simulated time between two frames (s); rounded to a whole number of sampling periods, at
    /// least one. Default 0.05 (20 frames per simulated second).
    pub frame_interval: f64,
}

impl Default for AnimationOptions {
    fn default() -> Self {
        Self {
            frame_interval: 0.05,
        }
    }
}

/// The data of an animation, ready to be written as a page with [`Animation::to_html`].
#[derive(Clone, Debug)]
pub struct Animation {
    title: String,
    payload: String,
    frames: usize,
}

/// What the page reads (its `mwmr-data` script element).
#[derive(Serialize)]
struct Payload<'a> {
    version: u32,
    name: &'a str,
    controller: &'a str,
    seed: u64,
    ids: &'a [crate::messages::RobotId],
    leader: Option<usize>,
    robots: usize,
    frames: usize,
    duration: f64,
    sample_time: f64,
    /// Frame times (s), `[frames]`.
    times: Vec<f64>,
    /// Recorded sample index of each frame, `[frames]`.
    samples: Vec<usize>,
    /// Half length and half width of a robot body (m).
    body: [f64; 2],
    r_coll: f64,
    r_obs: f64,
    r_det: f64,
    obstacles: &'a [crate::obstacle::Obstacle],
    /// The reference position at the frame times, `[x0, y0, x1, y1, …]` (m).
    reference: Vec<f64>,
    /// `[x_min, x_max, y_min, y_max]` of everything drawn (m).
    bounds: [f64; 4],
    /// base64 `f32` `[frames][robots][x, y, θ]`.
    poses: String,
    /// base64 `f32` `[frames][robots][x, y]`: the tracking targets (formation slots).
    slots: String,
    /// base64 `u8` `[frames][robots]`: bit 0 a robot closer than `R_coll`, bit 1 an obstacle
    /// closer than `R_obs`, at any sample since the previous frame.
    flags: String,
    /// base64 `f64` `[frames][rms x, rms y, rms θ, min distance now, min distance so far,
    /// violations so far]` (`NaN` for a distance without pairs): exact, and few.
    stats: String,
}

/// Number of `f64` per frame in `stats`.
const STATS: usize = 6;

fn rounded(v: f64, decimals: i32) -> f64 {
    let s = 10f64.powi(decimals);
    (v * s).round() / s
}

fn mismatch(what: &str) -> SimError {
    SimError::Scenario(ScenarioError::general(format!(
        "the run record does not match the scenario: {what}"
    )))
}

impl Animation {
    /// The animation of `record`, a run of `scenario`.
    ///
    /// ## Errors
    /// [`SimError::Scenario`] naming `frame_interval` when it is not a positive number, or
    /// saying what does not match when `record` is not a run of `scenario` (other robot
    /// count, series of other lengths).
    ///
    /// ```
    /// use mwmr_dmpc::sim::animation::{Animation, AnimationOptions};
    /// # use mwmr_dmpc::{RobotSpec, Scenario, ControllerKind, Formation, run};
    /// # use mwmr_dmpc::reference::Reference;
    /// # let scenario = Scenario {
    /// #     duration: 0.5,
    /// #     robots: vec![RobotSpec { id: 1, position: [0.0, 0.0], heading: 0.0,
    /// #         velocity: [0.0, 0.0], angular_velocity: 0.0, leader: true }],
    /// #     formation: Formation { offsets: vec![[0.0, 0.0]], changes: vec![] },
    /// #     reference: Some(Reference::Line { start: [0.0, 0.0], velocity: [0.2, 0.0],
    /// #         heading: 0.0 }),
    /// #     ..Scenario::default()
    /// # };
    /// let record = run(&scenario, ControllerKind::Pid, 1, &mut |_, _| true)?;
    /// // 20 steps of 0.025 s, a frame every 2 steps: 11 frames.
    /// let animation = Animation::new(&scenario, &record, &AnimationOptions::default())?;
    /// assert_eq!(animation.frames(), 11);
    /// let html = animation.to_html();
    /// assert!(html.starts_with("<!DOCTYPE html>") && !html.contains("http"));
    /// # Ok::<(), mwmr_dmpc::SimError>(())
    /// ```
    pub fn new(
        scenario: &Scenario,
        record: &RunRecord,
        options: &AnimationOptions,
    ) -> Result<Animation, SimError> {
        let t_s = scenario.robot.sample_time;
        if !(options.frame_interval.is_finite() && options.frame_interval > 0.0) {
            return Err(SimError::Scenario(ScenarioError::at_field(
                "frame_interval",
                format!(
                    "a positive number of seconds, found {}",
                    options.frame_interval
                ),
            )));
        }
        let m = scenario.robots.len();
        let samples = record.time.len();
        if record.robot_ids.len() != m {
            return Err(mismatch(&format!(
                "{} robots recorded, {m} in the scenario",
                record.robot_ids.len()
            )));
        }
        if samples == 0 {
            return Err(mismatch("no samples recorded"));
        }
        fn rows_ok<T>(len: usize, samples: usize, rows: &[Vec<T>]) -> bool {
            rows.len() == samples && rows.iter().all(|r| r.len() == len)
        }
        if !(rows_ok(m, samples, &record.states)
            && rows_ok(m, samples, &record.desired)
            && rows_ok(m, samples, &record.errors)
            && rows_ok(m, samples, &record.clearances)
            && rows_ok(m, samples, &record.nearest)
            && record.close_pairs.len() == samples)
        {
            return Err(mismatch("series of different lengths"));
        }

        let stride = if t_s.is_finite() && t_s > 0.0 {
            ((options.frame_interval / t_s).round() as usize).max(1)
        } else {
            1
        };
        let mut frame_samples: Vec<usize> = (0..samples).step_by(stride).collect();
        if frame_samples.last() != Some(&(samples - 1)) {
            frame_samples.push(samples - 1);
        }
        let frames = frame_samples.len();

        let (r_coll, r_obs) = (scenario.dmpc.r_coll, scenario.dmpc.r_obs);
        let has_obstacles = !scenario.obstacles.is_empty();
        let mut poses = Vec::with_capacity(frames * m * 3 * 4);
        let mut slots = Vec::with_capacity(frames * m * 2 * 4);
        let mut flags = vec![0u8; frames * m];
        let mut stats = Vec::with_capacity(frames * STATS * 8);
        let mut rms = RmsAccumulator::default();
        let mut min_so_far = f64::INFINITY;
        let mut violations = 0usize;
        let mut k = 0;
        for (f, &last) in frame_samples.iter().enumerate() {
            let frame_flags = &mut flags[f * m..(f + 1) * m];
            let mut min_now = f64::INFINITY;
            // Every sample since the previous frame: what the frame's statistics and rings say.
            while k <= last {
                for e in &record.errors[k] {
                    rms.add([e.x, e.y, e.z]);
                }
                min_now = f64::INFINITY;
                for (i, &d) in record.nearest[k].iter().enumerate() {
                    min_now = min_now.min(d);
                    if d < r_coll {
                        frame_flags[i] |= 1;
                    }
                }
                violations += record.close_pairs[k];
                min_so_far = min_so_far.min(min_now);
                if has_obstacles {
                    for (i, &c) in record.clearances[k].iter().enumerate() {
                        if c < r_obs {
                            violations += 1;
                            frame_flags[i] |= 2;
                        }
                    }
                }
                k += 1;
            }
            for s in &record.states[last] {
                for v in [s.pose.x, s.pose.y, s.pose.z] {
                    poses.extend_from_slice(&(v as f32).to_le_bytes());
                }
            }
            for d in &record.desired[last] {
                for v in [d.x, d.y] {
                    slots.extend_from_slice(&(v as f32).to_le_bytes());
                }
            }
            let r = rms.rms();
            let finite_or_nan = |v: f64| if v.is_finite() { v } else { f64::NAN };
            for v in [
                r.x,
                r.y,
                r.theta,
                finite_or_nan(min_now),
                finite_or_nan(min_so_far),
                violations as f64,
            ] {
                stats.extend_from_slice(&v.to_le_bytes());
            }
        }

        let times: Vec<f64> = frame_samples
            .iter()
            .map(|&k| rounded(record.time[k], 6))
            .collect();
        let mut reference = Vec::with_capacity(frames * 2);
        if let Some(r) = &scenario.reference {
            for &t in &times {
                let p = r.pose(t);
                reference.extend([rounded(p.x, 4), rounded(p.y, 4)]);
            }
        }
        let bounds = bounds(scenario, record, &frame_samples, &reference);
        let payload = Payload {
            version: 1,
            name: &scenario.name,
            controller: &record.summary.controller,
            seed: record.summary.seed,
            ids: &record.robot_ids,
            leader: scenario.robots.iter().position(|r| r.leader),
            robots: m,
            frames,
            duration: times.last().copied().unwrap_or(0.0),
            sample_time: t_s,
            times,
            samples: frame_samples,
            body: [scenario.robot.half_length, scenario.robot.half_width],
            r_coll,
            r_obs,
            r_det: scenario.dmpc.detection_range,
            obstacles: &scenario.obstacles,
            reference,
            bounds,
            poses: base64::encode(&poses),
            slots: base64::encode(&slots),
            flags: base64::encode(&flags),
            stats: base64::encode(&stats),
        };
        let json = serde_json::to_string(&payload).map_err(|e| {
            SimError::Scenario(ScenarioError::general(format!(
                "cannot write the animation data: {e}"
            )))
        })?;
        Ok(Animation {
            title: format!(
                "{} · {} · seed {}",
                scenario.name, record.summary.controller, record.summary.seed
            ),
            // A `<` could end the script element the data sits in; in JSON it only occurs
            // inside strings, where `\u003c` reads back as the same character.
            payload: json.replace('<', "\\u003c"),
            frames,
        })
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// The page: one HTML document with its data, script and style inline.
    pub fn to_html(&self) -> String {
        fill(
            TEMPLATE,
            &[
                ("{{TITLE}}", &escape_html(&self.title)),
                ("{{STYLE}}", STYLE),
                ("{{DATA}}", &self.payload),
                ("{{SCRIPT}}", SCRIPT),
            ],
        )
    }
}

/// The page of `record` with the default [`AnimationOptions`]: what `mwmr-sim run --out` writes
/// as `animation.html` and Python's `Run.to_html` writes.
///
/// ## Errors
/// As [`Animation::new`].
pub fn animation_html(scenario: &Scenario, record: &RunRecord) -> Result<String, SimError> {
    Animation::new(scenario, record, &AnimationOptions::default()).map(|a| a.to_html())
}

/// The extent of the robots over the frames, the slots, the obstacles and the reference.
fn bounds(
    scenario: &Scenario,
    record: &RunRecord,
    frames: &[usize],
    reference: &[f64],
) -> [f64; 4] {
    let mut b = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut add = |x: f64, y: f64, margin: f64| {
        if x.is_finite() && y.is_finite() {
            b[0] = b[0].min(x - margin);
            b[1] = b[1].max(x + margin);
            b[2] = b[2].min(y - margin);
            b[3] = b[3].max(y + margin);
        }
    };
    let robot = scenario
        .robot
        .half_length
        .hypot(scenario.robot.half_width)
        .max(0.5 * scenario.dmpc.r_coll);
    for &k in frames {
        for s in &record.states[k] {
            add(s.pose.x, s.pose.y, robot);
        }
        for d in &record.desired[k] {
            add(d.x, d.y, robot);
        }
    }
    for p in reference.chunks_exact(2) {
        add(p[0], p[1], 0.0);
    }
    for o in &scenario.obstacles {
        let c = o.center();
        let extent = match *o {
            crate::obstacle::Obstacle::Circle { radius, .. } => radius,
            crate::obstacle::Obstacle::Rectangle { length, width, .. } => 0.5 * length.hypot(width),
        };
        add(c.x, c.y, extent + scenario.dmpc.r_obs);
    }
    if !(b[0].is_finite() && b[2].is_finite()) {
        return [-1.0, 1.0, -1.0, 1.0];
    }
    b
}

/// `template` with each marker replaced once, in order; inserted text is never searched again.
fn fill(template: &str, parts: &[(&str, &str)]) -> String {
    let extra: usize = parts.iter().map(|(_, v)| v.len()).sum();
    let mut out = String::with_capacity(template.len() + extra);
    let mut rest = template;
    for (marker, value) in parts {
        // Every marker is in the template (a test checks it); a missing one is left out.
        if let Some(i) = rest.find(marker) {
            out.push_str(&rest[..i]);
            out.push_str(value);
            rest = &rest[i + marker.len()..];
        }
    }
    out.push_str(rest);
    out
}

fn escape_html(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fill_replaces_markers_in_order_and_not_inside_inserted_text() {
        let out = fill("a{{A}}b{{B}}c", &[("{{A}}", "{{B}}"), ("{{B}}", "x")]);
        assert_eq!(out, "a{{B}}bxc");
    }

    #[test]
    fn html_is_escaped() {
        assert_eq!(escape_html("<a & \"b\">"), "&lt;a &amp; &quot;b&quot;&gt;");
    }
}
