//! [`Scenario::validate`]: every value in its domain and the sections consistent with each
//! other (one offset per robot, one leader, no body overlapping another or an obstacle), with
//! warnings for choices that are usable but questionable (Assumption 2 broken at the start).

use super::error::ScenarioError;
use super::{MAX_HORIZON, MAX_ROBOTS, MAX_STEPS, Scenario};

/// Largest network delay, jitter or message timeout (steps): 25 s at the paper's t_s.
const MAX_DELAY_STEPS: u32 = 1000;

/// Largest PSO budget per agent-step (`particles × iterations`): a second or more per solve.
const MAX_EVALUATIONS: usize = 1_000_000;
/// Largest sensing noise (standard deviations): far beyond any sensor, short of absurd.
const MAX_POSITION_NOISE: f64 = 100.0;
const MAX_HEADING_NOISE: f64 = 10.0;
/// Longer than any run's memory would need (s).
const MAX_POSE_FILTER_TIME: f64 = 100.0;
use crate::messages::RobotId;
use crate::obstacle::Obstacle;
use crate::reference::{PathSegment, Reference};

impl Scenario {
    /// Checks every value and the consistency between sections; returns warnings about
    /// questionable but usable choices (a start that breaks Assumption 2, robots starting inside
    /// the safety margins, formation centres away from the origin, ...).
    ///
    /// # Errors
    /// The first problem found, naming the field by its dotted path.
    pub fn validate(&self) -> Result<Vec<String>, ScenarioError> {
        let mut warnings = Vec::new();
        positive("duration", self.duration)?;
        self.robot
            .validate()
            .map_err(|e| model_error("robot", &e))?;
        // The model itself, whose matrices must also be usable (positive definite).
        mwmr_model::RobotModel::new(self.robot.clone()).map_err(|e| model_error("robot", &e))?;
        self.plant
            .validate()
            .map_err(|e| model_error("plant", &e))?;
        self.pso.validate().map_err(|e| pso_error(&e))?;
        let evaluations = self.pso.particles.saturating_mul(self.pso.iterations);
        if evaluations > MAX_EVALUATIONS {
            return Err(ScenarioError::at_field(
                "pso.iterations",
                format!(
                    "at most {MAX_EVALUATIONS} evaluations per solve (pso.particles × pso.iterations), found {evaluations}"
                ),
            ));
        }
        let steps = self.duration / self.robot.sample_time;
        if !(steps.is_finite() && steps <= MAX_STEPS) {
            return Err(ScenarioError::at_field(
                "duration",
                format!(
                    "at most {MAX_STEPS} sampling periods (duration / robot.sample_time), found {steps}"
                ),
            ));
        }
        if steps < 1.0 {
            return Err(ScenarioError::at_field(
                "duration",
                format!(
                    "at least one sampling period ({} s), found {} s",
                    self.robot.sample_time, self.duration
                ),
            ));
        }
        self.validate_settings()?;
        self.validate_robots(&mut warnings)?;
        self.validate_faults()?;
        self.validate_formation(&mut warnings)?;
        self.validate_reference(&mut warnings)?;
        self.validate_obstacles(&mut warnings)?;
        if let Some(t) = self.paper_table
            && !matches!(t, 4 | 7 | 10)
        {
            return Err(ScenarioError::at_field(
                "paper_table",
                format!("4, 7 or 10 (the paper's RMS tables), found {t}"),
            ));
        }
        self.check_connectivity(&mut warnings);
        Ok(warnings)
    }

    fn validate_settings(&self) -> Result<(), ScenarioError> {
        let d = &self.dmpc;
        if d.horizon == 0 || d.horizon > MAX_HORIZON {
            return Err(ScenarioError::at_field(
                "dmpc.horizon",
                format!("an integer in 1..={MAX_HORIZON}, found {}", d.horizon),
            ));
        }
        for (i, v) in d.q.iter().enumerate() {
            non_negative(&format!("dmpc.q[{i}]"), *v)?;
        }
        for (i, v) in d.r.iter().enumerate() {
            non_negative(&format!("dmpc.r[{i}]"), *v)?;
        }
        non_negative("dmpc.k_coll", d.k_coll)?;
        non_negative("dmpc.k_obs", d.k_obs)?;
        positive("dmpc.r_coll", d.r_coll)?;
        positive("dmpc.r_obs", d.r_obs)?;
        non_negative("dmpc.safety_margin", d.safety_margin)?;
        positive("dmpc.leader_gain", d.leader_gain)?;
        non_negative("dmpc.reference_relay_gain", d.reference_relay_gain)?;
        positive("dmpc.pso_feedback_time", d.pso_feedback_time)?;
        non_negative("dmpc.pso_feedback_slide", d.pso_feedback_slide)?;
        non_negative("dmpc.pso_penalty_smoothing", d.pso_penalty_smoothing)?;
        non_negative("dmpc.pso_rate_weight", d.pso_rate_weight)?;
        non_negative("dmpc.pso_late_polish_band", d.pso_late_polish_band)?;
        non_negative("dmpc.pso_late_polish_error", d.pso_late_polish_error)?;
        non_negative("dmpc.sensed_velocity_time", d.sensed_velocity_time)?;
        within("dmpc.sensed_velocity_time", d.sensed_velocity_time, 10.0)?;
        for (field, steps) in [
            ("dmpc.pso_refine_steps", d.pso_refine_steps),
            ("dmpc.pso_cold_refine_steps", d.pso_cold_refine_steps),
        ] {
            if steps > crate::controllers::pso::MAX_REFINE_STEPS {
                return Err(ScenarioError::at_field(
                    field,
                    format!(
                        "at most {} Gauss–Newton steps, found {steps}",
                        crate::controllers::pso::MAX_REFINE_STEPS,
                    ),
                ));
            }
        }
        non_negative("dmpc.terminal_weight", d.terminal_weight)?;
        positive("dmpc.detection_range", d.detection_range)?;
        if d.detection_range <= d.r_coll + d.safety_margin {
            return Err(ScenarioError::at_field(
                "dmpc.detection_range",
                format!(
                    "more than dmpc.r_coll + dmpc.safety_margin = {} m (robots must hear each other before they are too close), found {}",
                    d.r_coll + d.safety_margin,
                    d.detection_range
                ),
            ));
        }
        let n = &self.network;
        if !(n.loss_probability.is_finite() && (0.0..=1.0).contains(&n.loss_probability)) {
            return Err(ScenarioError::at_field(
                "network.loss_probability",
                format!("a probability in [0, 1], found {}", n.loss_probability),
            ));
        }
        for (field, v) in [
            ("network.delay_steps", n.delay_steps),
            ("network.delay_jitter_steps", n.delay_jitter_steps),
            ("dmpc.message_timeout_steps", d.message_timeout_steps),
        ] {
            if v > MAX_DELAY_STEPS {
                return Err(ScenarioError::at_field(
                    field,
                    format!("at most {MAX_DELAY_STEPS} steps, found {v}"),
                ));
            }
        }
        self.sqp.validate().map_err(|e| dmpc_error("sqp", &e))?;
        self.pid.validate().map_err(|e| dmpc_error("pid", &e))?;
        for (i, v) in self.compensator.k1.iter().enumerate() {
            finite(&format!("compensator.k1[{i}]"), *v)?;
        }
        for (i, v) in self.compensator.k2.iter().enumerate() {
            finite(&format!("compensator.k2[{i}]"), *v)?;
        }
        Ok(())
    }

    fn validate_robots(&self, warnings: &mut Vec<String>) -> Result<(), ScenarioError> {
        if self.robots.is_empty() {
            return Err(ScenarioError::at_field(
                "robots",
                "at least one [[robots]] entry",
            ));
        }
        if self.robots.len() > MAX_ROBOTS {
            return Err(ScenarioError::at_field(
                "robots",
                format!("at most {MAX_ROBOTS} robots, found {}", self.robots.len()),
            ));
        }
        let mut leaders = Vec::new();
        for (i, r) in self.robots.iter().enumerate() {
            let f = |k: &str| format!("robots[{i}].{k}");
            within(&f("position[0]"), r.position[0], MAX_COORDINATE)?;
            within(&f("position[1]"), r.position[1], MAX_COORDINATE)?;
            within(&f("heading"), r.heading, MAX_ANGLE)?;
            within(&f("velocity[0]"), r.velocity[0], MAX_SPEED)?;
            within(&f("velocity[1]"), r.velocity[1], MAX_SPEED)?;
            within(&f("angular_velocity"), r.angular_velocity, MAX_SPEED)?;
            if let Some(j) = self.robots[..i].iter().position(|o| o.id == r.id) {
                return Err(ScenarioError::at_field(
                    f("id"),
                    format!("unique robot ids, found id {} also at robots[{j}]", r.id),
                ));
            }
            if r.leader {
                leaders.push(i);
            }
        }
        match leaders.as_slice() {
            [] => {
                return Err(ScenarioError::at_field(
                    "robots",
                    "exactly one robot with `leader = true`, found none",
                ));
            }
            [_] => {}
            [_, second, ..] => {
                return Err(ScenarioError::at_field(
                    format!("robots[{second}].leader"),
                    format!(
                        "exactly one robot with `leader = true`, found {} (robots {:?})",
                        leaders.len(),
                        leaders
                    ),
                ));
            }
        }
        // Two 2a × 2b bodies surely overlap when their centres are closer than the smaller
        // side (their inscribed discs intersect), whatever their headings.
        let body = 2.0 * self.robot.half_length.min(self.robot.half_width);
        for i in 0..self.robots.len() {
            for j in 0..i {
                let d = dist(self.robots[i].position, self.robots[j].position);
                if d < body {
                    return Err(ScenarioError::at_field(
                        format!("robots[{i}].position"),
                        format!(
                            "robots {} and {} {d:.3} m apart overlap: expected at least the body \
                             size {body:.3} m between centres",
                            self.robots[j].id, self.robots[i].id
                        ),
                    ));
                }
                if d < self.dmpc.r_coll {
                    warnings.push(format!(
                        "robots {} and {} start {d:.3} m apart, closer than dmpc.r_coll = {} m",
                        self.robots[j].id, self.robots[i].id, self.dmpc.r_coll
                    ));
                }
            }
        }
        Ok(())
    }

    fn validate_formation(&self, warnings: &mut Vec<String>) -> Result<(), ScenarioError> {
        let n = self.robots.len();
        check_offsets("formation.offsets", &self.formation.offsets, n, warnings)?;
        let mut last = f64::NEG_INFINITY;
        for (k, c) in self.formation.changes.iter().enumerate() {
            let field = format!("formation.changes[{k}].time");
            non_negative(&field, c.time)?;
            if c.time <= last {
                return Err(ScenarioError::at_field(
                    field,
                    format!(
                        "changes in strictly increasing time, found {} after {last}",
                        c.time
                    ),
                ));
            }
            last = c.time;
            if c.time > self.duration {
                warnings.push(format!(
                    "formation.changes[{k}] at {} s comes after the end of the run ({} s)",
                    c.time, self.duration
                ));
            }
            check_offsets(
                &format!("formation.changes[{k}].offsets"),
                &c.offsets,
                n,
                warnings,
            )?;
        }
        Ok(())
    }

    fn validate_reference(&self, warnings: &mut Vec<String>) -> Result<(), ScenarioError> {
        let Some(r) = &self.reference else {
            return Err(ScenarioError::at_field(
                "reference",
                "a [reference] table (type = \"line\", \"circle\" or \"path\")",
            ));
        };
        match r {
            Reference::Line {
                start,
                velocity,
                heading,
            } => {
                within_coordinate("reference.start[0]", start[0])?;
                within_coordinate("reference.start[1]", start[1])?;
                within_speed("reference.velocity[0]", velocity[0])?;
                within_speed("reference.velocity[1]", velocity[1])?;
                within("reference.heading", *heading, MAX_ANGLE)?;
            }
            Reference::Circle {
                center,
                radius,
                angular_rate,
                phase,
                heading_offset,
            } => {
                within_coordinate("reference.center[0]", center[0])?;
                within_coordinate("reference.center[1]", center[1])?;
                positive_within("reference.radius", *radius, MAX_COORDINATE)?;
                within_speed("reference.angular_rate", *angular_rate)?;
                within("reference.phase", *phase, MAX_ANGLE)?;
                within("reference.heading_offset", *heading_offset, MAX_ANGLE)?;
            }
            Reference::Path {
                start,
                start_heading,
                speed,
                segments,
            } => {
                within_coordinate("reference.start[0]", start[0])?;
                within_coordinate("reference.start[1]", start[1])?;
                within("reference.start_heading", *start_heading, MAX_ANGLE)?;
                positive_within("reference.speed", *speed, MAX_SPEED)?;
                if segments.is_empty() {
                    return Err(ScenarioError::at_field(
                        "reference.segments",
                        "at least one segment",
                    ));
                }
                for (k, seg) in segments.iter().enumerate() {
                    match *seg {
                        PathSegment::Straight { length } => {
                            let f = format!("reference.segments[{k}].length");
                            positive_within(&f, length, MAX_COORDINATE)?;
                        }
                        PathSegment::Arc { radius, angle } => {
                            let f = format!("reference.segments[{k}].radius");
                            positive_within(&f, radius, MAX_COORDINATE)?;
                            let f = format!("reference.segments[{k}].angle");
                            within(&f, angle, MAX_ANGLE)?;
                            if angle == 0.0 {
                                return Err(ScenarioError::at_field(f, "a non-zero angle (rad)"));
                            }
                        }
                    }
                }
                if let Some(t) = r.path_duration() {
                    if !t.is_finite() {
                        return Err(ScenarioError::at_field(
                            "reference.speed",
                            "a path whose length / speed is finite",
                        ));
                    }
                    if t < self.duration {
                        warnings.push(format!(
                            "the reference path ends at {t:.1} s, before the end of the run \
                             ({} s); its last pose is held",
                            self.duration
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    fn validate_obstacles(&self, warnings: &mut Vec<String>) -> Result<(), ScenarioError> {
        for (k, o) in self.obstacles.iter().enumerate() {
            let f = |s: &str| format!("obstacles[{k}].{s}");
            match *o {
                Obstacle::Circle { center, radius } => {
                    within(&f("center[0]"), center[0], MAX_COORDINATE)?;
                    within(&f("center[1]"), center[1], MAX_COORDINATE)?;
                    positive_within(&f("radius"), radius, MAX_COORDINATE)?;
                }
                Obstacle::Rectangle {
                    center,
                    length,
                    width,
                    angle,
                } => {
                    within(&f("center[0]"), center[0], MAX_COORDINATE)?;
                    within(&f("center[1]"), center[1], MAX_COORDINATE)?;
                    positive_within(&f("length"), length, MAX_COORDINATE)?;
                    positive_within(&f("width"), width, MAX_COORDINATE)?;
                    within(&f("angle"), angle, MAX_ANGLE)?;
                }
            }
        }
        // A body surely touches an obstacle when its centre is closer to the obstacle's surface
        // than half its smaller side; closer than R_obs it starts inside the safety margin.
        let half = self.robot.half_length.min(self.robot.half_width);
        for (i, r) in self.robots.iter().enumerate() {
            let p = nalgebra::Vector2::new(r.position[0], r.position[1]);
            for (k, o) in self.obstacles.iter().enumerate() {
                let c = o.clearance(&p);
                if c < half {
                    return Err(ScenarioError::at_field(
                        format!("robots[{i}].position"),
                        format!(
                            "robot {} starts {} obstacles[{k}] (clearance {c:.3} m): expected a \
                             clearance of at least half the body, {half:.3} m",
                            r.id,
                            if c < 0.0 { "inside" } else { "touching" }
                        ),
                    ));
                }
                if c < self.dmpc.r_obs {
                    warnings.push(format!(
                        "robot {} starts {c:.3} m from obstacles[{k}], inside dmpc.r_obs = {} m",
                        r.id, self.dmpc.r_obs
                    ));
                }
            }
        }
        Ok(())
    }

    /// Assumption 2: every robot hears the leader, directly or through others, within `R_det`.
    fn check_connectivity(&self, warnings: &mut Vec<String>) {
        let n = self.robots.len();
        let Some(leader) = self.robots.iter().position(|r| r.leader) else {
            return;
        };
        let mut reached = vec![false; n];
        reached[leader] = true;
        let mut queue = vec![leader];
        while let Some(i) = queue.pop() {
            let pi = self.robots[i].position;
            for (j, seen) in reached.iter_mut().enumerate() {
                if !*seen && dist(pi, self.robots[j].position) <= self.dmpc.detection_range {
                    *seen = true;
                    queue.push(j);
                }
            }
        }
        let cut: Vec<RobotId> = (0..n)
            .filter(|&j| !reached[j])
            .map(|j| self.robots[j].id)
            .collect();
        if !cut.is_empty() {
            warnings.push(format!(
                "Assumption 2 fails at the start: robots {cut:?} cannot hear the leader (robot {}), \
                 even through others, within dmpc.detection_range = {} m",
                self.robots[leader].id, self.dmpc.detection_range
            ));
        }
    }
}

impl Scenario {
    /// `[sensing]` and `[[failures]]` (after the robots, whose ids the failures name).
    fn validate_faults(&self) -> Result<(), ScenarioError> {
        let s = &self.sensing;
        non_negative("sensing.position_noise", s.position_noise)?;
        within(
            "sensing.position_noise",
            s.position_noise,
            MAX_POSITION_NOISE,
        )?;
        non_negative("sensing.heading_noise", s.heading_noise)?;
        within("sensing.heading_noise", s.heading_noise, MAX_HEADING_NOISE)?;
        non_negative("sensing.pose_filter_time", s.pose_filter_time)?;
        within(
            "sensing.pose_filter_time",
            s.pose_filter_time,
            MAX_POSE_FILTER_TIME,
        )?;
        for (i, f) in self.failures.iter().enumerate() {
            if !self.robots.iter().any(|r| r.id == f.robot) {
                return Err(ScenarioError::at_field(
                    format!("failures[{i}].robot"),
                    format!("the id of one of the scenario's robots, found {}", f.robot),
                ));
            }
            non_negative(&format!("failures[{i}].time"), f.time)?;
            if f.time > self.duration {
                return Err(ScenarioError::at_field(
                    format!("failures[{i}].time"),
                    format!(
                        "a time within the run (at most duration = {} s), found {} s",
                        self.duration, f.time
                    ),
                ));
            }
        }
        Ok(())
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn check_offsets(
    field: &str,
    offsets: &[[f64; 2]],
    n: usize,
    warnings: &mut Vec<String>,
) -> Result<(), ScenarioError> {
    if offsets.len() != n {
        return Err(ScenarioError::at_field(
            field,
            format!(
                "one offset per robot ({n}), found {} offsets",
                offsets.len()
            ),
        ));
    }
    for (i, o) in offsets.iter().enumerate() {
        within(&format!("{field}[{i}][0]"), o[0], MAX_COORDINATE)?;
        within(&format!("{field}[{i}][1]"), o[1], MAX_COORDINATE)?;
    }
    if n > 0 {
        let cx = offsets.iter().map(|o| o[0]).sum::<f64>() / n as f64;
        let cy = offsets.iter().map(|o| o[1]).sum::<f64>() / n as f64;
        if cx.hypot(cy) > 1e-6 {
            warnings.push(format!(
                "{field}: the centroid of the offsets is ({cx:.3}, {cy:.3}), not the origin; \
                 the reference then describes a point away from the formation's centre (§2.2)"
            ));
        }
    }
    Ok(())
}

pub(crate) fn finite(field: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ScenarioError::at_field(
            field,
            format!("a finite number, found {}", shown(v)),
        ))
    }
}

/// Largest coordinate (m) of a position, centre, start or offset, and largest radius, length or
/// width of a reference or an obstacle: beyond it the run's arithmetic loses the millimetres it
/// tracks (a circle of radius 1e300 ran to an infinite RMS).
pub(crate) const MAX_COORDINATE: f64 = 1e6;
/// Largest speed (m/s, rad/s) of an initial state or a reference.
pub(crate) const MAX_SPEED: f64 = 100.0;
/// Largest heading or angle (rad) of an initial state, a reference or an obstacle.
pub(crate) const MAX_ANGLE: f64 = 1e6;

/// `v` as a message shows it: in scientific notation when very large or small (`-1e308`, not
/// 309 digits).
fn shown(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e7).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// `v` finite with `|v| ≤ limit`.
pub(crate) fn within(field: &str, v: f64, limit: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v.abs() <= limit {
        Ok(())
    } else {
        Err(ScenarioError::at_field(
            field,
            format!("a finite number within ±{limit:e}, found {}", shown(v)),
        ))
    }
}

fn within_coordinate(field: &str, v: f64) -> Result<(), ScenarioError> {
    within(field, v, MAX_COORDINATE)
}

fn within_speed(field: &str, v: f64) -> Result<(), ScenarioError> {
    within(field, v, MAX_SPEED)
}

/// `v` finite with `0 < v ≤ limit`.
fn positive_within(field: &str, v: f64, limit: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v > 0.0 && v <= limit {
        Ok(())
    } else {
        Err(ScenarioError::at_field(
            field,
            format!("a finite number in (0, {limit:e}], found {}", shown(v)),
        ))
    }
}

pub(crate) fn positive(field: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::at_field(
            field,
            format!("a finite number > 0, found {}", shown(v)),
        ))
    }
}

pub(crate) fn non_negative(field: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::at_field(
            field,
            format!("a finite number >= 0, found {}", shown(v)),
        ))
    }
}

fn model_error(section: &str, e: &mwmr_model::ModelError) -> ScenarioError {
    use mwmr_model::ModelError;
    match e {
        ModelError::InvalidParameter {
            field,
            value,
            expected,
        } => ScenarioError::at_field(
            format!("{section}.{field}"),
            format!("{expected}, found {value}"),
        ),
        ModelError::InvalidCount {
            field,
            value,
            expected,
        } => ScenarioError::at_field(
            format!("{section}.{field}"),
            format!("{expected}, found {value}"),
        ),
        other => ScenarioError::at_field(section, other.to_string()),
    }
}

fn dmpc_error(section: &str, e: &crate::DmpcError) -> ScenarioError {
    match e {
        crate::DmpcError::InvalidSetting { field, expected } => {
            ScenarioError::at_field(*field, format!("expected {expected}"))
        }
        other => ScenarioError::at_field(section, other.to_string()),
    }
}

fn pso_error(e: &mwmr_pso::PsoError) -> ScenarioError {
    match e {
        mwmr_pso::PsoError::InvalidOption {
            field,
            expected,
            found,
        } => ScenarioError::at_field(format!("pso.{field}"), format!("{expected}, found {found}")),
        other => ScenarioError::at_field("pso", other.to_string()),
    }
}
