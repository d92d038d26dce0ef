//! Scenarios: everything a run needs, as a TOML file whose every section defaults to the paper.
//!
//! The format is documented in `docs/scenarios.md`.

use crate::formation::Formation;
use crate::messages::RobotId;
use crate::obstacle::Obstacle;
use crate::reference::{PathSegment, Reference};
use crate::settings::PidSettings;
use crate::settings::SqpSettings;
use crate::settings::{CompensatorSettings, ControllerKind, DmpcSettings};
use mwmr_model::{PlantSettings, RobotParams};
use mwmr_pso::PsoOptions;
use serde::{Deserialize, Serialize};

/// One robot's initial condition (Tables 2, 5, 8).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Unique id.
    pub id: RobotId,
    /// Initial position (m, world frame).
    pub position: [f64; 2],
    /// Initial heading θ (rad).
    pub heading: f64,
    /// Initial world-frame velocity `(v_x, v_y)` (m/s). Default (0, 0).
    #[serde(default)]
    pub velocity: [f64; 2],
    /// Initial angular velocity ω (rad/s). Default 0.
    #[serde(default)]
    pub angular_velocity: f64,
    /// Whether this robot is the leader (`d_i = 1`), the only one that knows the reference.
    #[serde(default)]
    pub leader: bool,
}

/// A whole scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scenario {
    /// A short name used in outputs.
    pub name: String,
    /// Simulated duration (s).
    pub duration: f64,
    /// Seed of every random draw (uncertainty, disturbance, optimizers).
    pub seed: u64,
    /// Controller used when none is given on the command line.
    pub controller: ControllerKind,
    /// Robot parameters (Table 1).
    pub robot: RobotParams,
    /// The plant: sub-steps, model uncertainty and input disturbance.
    pub plant: PlantSettings,
    /// The robots and their initial states.
    pub robots: Vec<RobotSpec>,
    /// The formation offsets and their schedule.
    pub formation: Formation,
    /// The reference trajectory of the formation centre (known to the leader only).
    pub reference: Option<Reference>,
    /// Static obstacles.
    pub obstacles: Vec<Obstacle>,
    /// The DMPC problem (26)–(33).
    pub dmpc: DmpcSettings,
    /// PSO options (Algorithm 2).
    pub pso: PsoOptions,
    /// SQP options (baseline).
    pub sqp: SqpSettings,
    /// PID gains (baseline).
    pub pid: PidSettings,
    /// The double closed-loop compensator (39)–(42).
    pub compensator: CompensatorSettings,
    /// The paper's table of RMS errors this scenario reproduces (4, 7 or 10), if any; `compare`
    /// prints the paper's numbers beside ours when it is set.
    pub paper_table: Option<u32>,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            name: String::from("scenario"),
            duration: 20.0,
            seed: 0,
            controller: ControllerKind::default(),
            robot: RobotParams::default(),
            plant: PlantSettings::default(),
            robots: Vec::new(),
            formation: Formation::default(),
            reference: None,
            obstacles: Vec::new(),
            dmpc: DmpcSettings::default(),
            pso: PsoOptions::default(),
            sqp: SqpSettings::default(),
            pid: PidSettings::default(),
            compensator: CompensatorSettings::default(),
            paper_table: None,
        }
    }
}

/// A scenario that could not be loaded: which file, which field, what was expected.
///
/// The location details are boxed so that the error stays small inside [`crate::DmpcError`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct ScenarioError {
    /// The full human-readable message: `origin:line:col: field `path`: reason`, with the parts
    /// that are known.
    pub message: String,
    /// Where and what, as separate parts.
    pub detail: Box<ScenarioErrorDetail>,
}

/// The parts of a [`ScenarioError`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ScenarioErrorDetail {
    /// Where the scenario came from (a file path, or e.g. `<string>`), when known.
    pub origin: Option<String>,
    /// The dotted path of the offending field (`dmpc.horizon`, `robots[2].position`), when known.
    pub field: Option<String>,
    /// 1-based line of the offending text, when known.
    pub line: Option<usize>,
    /// 1-based column (in characters) of the offending text, when known.
    pub column: Option<usize>,
    /// What was wrong and what was expected, without the location.
    pub reason: String,
}

impl ScenarioError {
    /// An error about `field` (a dotted path), without a location yet.
    pub fn at_field(field: impl Into<String>, reason: impl Into<String>) -> Self {
        let field = field.into();
        let reason = reason.into();
        Self {
            message: format!("field `{field}`: {reason}"),
            detail: Box::new(ScenarioErrorDetail {
                field: Some(field),
                reason,
                ..ScenarioErrorDetail::default()
            }),
        }
    }

    /// An error about the scenario as a whole.
    pub fn general(reason: impl Into<String>) -> Self {
        let reason = reason.into();
        Self {
            message: reason.clone(),
            detail: Box::new(ScenarioErrorDetail {
                reason,
                ..ScenarioErrorDetail::default()
            }),
        }
    }

    /// The dotted path of the offending field, when known.
    pub fn field(&self) -> Option<&str> {
        self.detail.field.as_deref()
    }

    /// The 1-based line of the offending text, when known.
    pub fn line(&self) -> Option<usize> {
        self.detail.line
    }

    /// Sets the origin and location and rebuilds `message` as
    /// `origin:line:col: field `x`: reason`.
    fn located(mut self, origin: &str, line: Option<(usize, usize)>) -> Self {
        let d = &mut self.detail;
        d.origin = Some(origin.to_owned());
        if let Some((l, c)) = line {
            d.line = Some(l);
            d.column = Some(c);
        }
        let mut m = String::from(origin);
        if let Some(l) = d.line {
            m.push_str(&format!(":{l}"));
            if let Some(c) = d.column {
                m.push_str(&format!(":{c}"));
            }
        }
        m.push_str(": ");
        if let Some(f) = &d.field {
            m.push_str(&format!("field `{f}`: "));
        }
        m.push_str(&d.reason);
        self.message = m;
        self
    }
}

/// Largest number of sampling steps a scenario may ask for (`duration / t_s`); beyond it the
/// recorded time series would not fit in memory.
pub const MAX_STEPS: f64 = 4.0e6;
/// Largest accepted prediction horizon `N_p`.
pub const MAX_HORIZON: usize = 1000;
/// Largest accepted number of robots.
pub const MAX_ROBOTS: usize = 1000;

impl Scenario {
    /// Parses and validates a scenario from TOML `text`; `origin` (a file name) is used in error
    /// messages.
    ///
    /// ```
    /// use mwmr_dmpc::Scenario;
    /// let text = r#"
    /// name = "two"
    /// [[robots]]
    /// id = 1
    /// position = [0.0, 0.0]
    /// heading = 0.0
    /// leader = true
    /// [[robots]]
    /// id = 2
    /// position = [1.0, 0.0]
    /// heading = 0.0
    /// [formation]
    /// offsets = [[-0.5, 0.0], [0.5, 0.0]]
    /// [reference]
    /// type = "line"
    /// start = [0.5, 0.0]
    /// velocity = [0.1, 0.0]
    /// heading = 0.0
    /// "#;
    /// let s = Scenario::from_toml_str(text, "two.toml").unwrap();
    /// assert_eq!(s.robots.len(), 2);
    /// assert_eq!(s.dmpc.horizon, 7); // the paper's value by default
    /// let err = Scenario::from_toml_str(&text.replace("heading = 0.0\nleader", "heading = \"x\"\nleader"), "two.toml").unwrap_err();
    /// assert!(err.message.starts_with("two.toml:6:"), "{}", err.message);
    /// assert_eq!(err.field(), Some("robots[0].heading"));
    /// ```
    ///
    /// # Errors
    /// A [`ScenarioError`] naming `origin`, the field, the line and column where known, and what
    /// was expected: malformed TOML, unknown keys, wrong types, and everything
    /// [`Scenario::validate`] rejects.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Scenario, ScenarioError> {
        Self::from_toml_str_with_warnings(text, origin).map(|(scenario, _)| scenario)
    }

    /// As [`Scenario::from_toml_str`], also returning the warnings of [`Scenario::validate`].
    ///
    /// # Errors
    /// As [`Scenario::from_toml_str`].
    pub fn from_toml_str_with_warnings(
        text: &str,
        origin: &str,
    ) -> Result<(Scenario, Vec<String>), ScenarioError> {
        let scenario: Scenario = match toml::from_str(text) {
            Ok(s) => s,
            Err(e) => {
                let pos = e.span().map(|sp| line_col(text, sp.start));
                let field = pos
                    .and_then(|_| e.span())
                    .and_then(|sp| field_at(text, sp.start));
                let reason = e.message().trim().replace('\n', " ");
                let err = match field {
                    Some(f) => ScenarioError::at_field(f, reason),
                    None => ScenarioError::general(reason),
                };
                return Err(err.located(origin, pos));
            }
        };
        match scenario.validate() {
            Ok(warnings) => Ok((scenario, warnings)),
            Err(e) => {
                let pos = e
                    .detail
                    .field
                    .as_deref()
                    .and_then(|f| locate_field(text, f));
                Err(e.located(origin, pos))
            }
        }
    }

    /// Reads, parses and validates the scenario file at `path`.
    ///
    /// # Errors
    /// The file cannot be read, or see [`Scenario::from_toml_str`].
    pub fn load(path: &std::path::Path) -> Result<Scenario, ScenarioError> {
        Self::load_with_warnings(path).map(|(scenario, _)| scenario)
    }

    /// As [`Scenario::load`], also returning the warnings of [`Scenario::validate`].
    ///
    /// # Errors
    /// As [`Scenario::load`].
    pub fn load_with_warnings(
        path: &std::path::Path,
    ) -> Result<(Scenario, Vec<String>), ScenarioError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| {
            ScenarioError::general(format!("cannot read the file: {e}")).located(&origin, None)
        })?;
        Self::from_toml_str_with_warnings(&text, &origin)
    }

    /// The scenario as TOML, which [`Scenario::from_toml_str`] reads back to an equal scenario.
    ///
    /// # Errors
    /// Only if the TOML serializer rejects a value, which it does not for a valid scenario.
    pub fn to_toml_string(&self) -> Result<String, ScenarioError> {
        toml::to_string(self)
            .map_err(|e| ScenarioError::general(format!("cannot write the scenario as TOML: {e}")))
    }

    /// Number of sampling steps of the run, `round(duration / t_s)`.
    pub fn steps(&self) -> usize {
        let n = (self.duration / self.robot.sample_time).round();
        if (0.0..=MAX_STEPS).contains(&n) {
            n as usize
        } else {
            0
        }
    }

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
        self.plant
            .validate()
            .map_err(|e| model_error("plant", &e))?;
        self.pso.validate().map_err(|e| pso_error(&e))?;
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
        non_negative("dmpc.terminal_weight", d.terminal_weight)?;
        positive("dmpc.detection_range", d.detection_range)?;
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
            finite(&f("position[0]"), r.position[0])?;
            finite(&f("position[1]"), r.position[1])?;
            finite(&f("heading"), r.heading)?;
            finite(&f("velocity[0]"), r.velocity[0])?;
            finite(&f("velocity[1]"), r.velocity[1])?;
            finite(&f("angular_velocity"), r.angular_velocity)?;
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
                finite("reference.start[0]", start[0])?;
                finite("reference.start[1]", start[1])?;
                finite("reference.velocity[0]", velocity[0])?;
                finite("reference.velocity[1]", velocity[1])?;
                finite("reference.heading", *heading)?;
            }
            Reference::Circle {
                center,
                radius,
                angular_rate,
                phase,
                heading_offset,
            } => {
                finite("reference.center[0]", center[0])?;
                finite("reference.center[1]", center[1])?;
                positive("reference.radius", *radius)?;
                finite("reference.angular_rate", *angular_rate)?;
                finite("reference.phase", *phase)?;
                finite("reference.heading_offset", *heading_offset)?;
            }
            Reference::Path {
                start,
                start_heading,
                speed,
                segments,
            } => {
                finite("reference.start[0]", start[0])?;
                finite("reference.start[1]", start[1])?;
                finite("reference.start_heading", *start_heading)?;
                positive("reference.speed", *speed)?;
                if segments.is_empty() {
                    return Err(ScenarioError::at_field(
                        "reference.segments",
                        "at least one segment",
                    ));
                }
                for (k, seg) in segments.iter().enumerate() {
                    match *seg {
                        PathSegment::Straight { length } => {
                            positive(&format!("reference.segments[{k}].length"), length)?;
                        }
                        PathSegment::Arc { radius, angle } => {
                            positive(&format!("reference.segments[{k}].radius"), radius)?;
                            let f = format!("reference.segments[{k}].angle");
                            finite(&f, angle)?;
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
                    finite(&f("center[0]"), center[0])?;
                    finite(&f("center[1]"), center[1])?;
                    positive(&f("radius"), radius)?;
                }
                Obstacle::Rectangle {
                    center,
                    length,
                    width,
                    angle,
                } => {
                    finite(&f("center[0]"), center[0])?;
                    finite(&f("center[1]"), center[1])?;
                    positive(&f("length"), length)?;
                    positive(&f("width"), width)?;
                    finite(&f("angle"), angle)?;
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
        finite(&format!("{field}[{i}][0]"), o[0])?;
        finite(&format!("{field}[{i}][1]"), o[1])?;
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

fn finite(field: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ScenarioError::at_field(
            field,
            format!("a finite number, found {v}"),
        ))
    }
}

fn positive(field: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::at_field(
            field,
            format!("a finite number > 0, found {v}"),
        ))
    }
}

fn non_negative(field: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::at_field(
            field,
            format!("a finite number >= 0, found {v}"),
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

/// 1-based (line, column) of byte offset `pos` in `text` (columns count characters).
fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let bytes = text.as_bytes();
    let pos = pos.min(bytes.len());
    let before = &bytes[..pos];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    let col = String::from_utf8_lossy(&before[start..]).chars().count() + 1;
    (line, col)
}

/// A table header line: `[name]` or `[[name]]` (ignoring comments).
fn header(line: &str) -> Option<(bool, String)> {
    let t = line.split('#').next().unwrap_or("").trim();
    if let Some(inner) = t.strip_prefix("[[").and_then(|r| r.strip_suffix("]]")) {
        Some((true, inner.trim().to_owned()))
    } else {
        t.strip_prefix('[')
            .and_then(|r| r.strip_suffix(']'))
            .map(|inner| (false, inner.trim().to_owned()))
    }
}

/// The key of a `key = value` line.
fn key_of(line: &str) -> Option<&str> {
    let t = line.trim_start();
    if t.starts_with('#') || t.starts_with('[') {
        return None;
    }
    let (k, _) = t.split_once('=')?;
    let k = k.trim().trim_matches('"');
    (!k.is_empty()).then_some(k)
}

/// A best-effort dotted path of the field at byte offset `pos`: the enclosing table header
/// (with the index of arrays of tables) and the key on that line.
fn field_at(text: &str, pos: usize) -> Option<String> {
    let (line_no, _) = line_col(text, pos);
    let mut table = String::new();
    let mut counts: Vec<(String, usize)> = Vec::new();
    let mut key = None;
    for (n, line) in text.lines().enumerate() {
        if n + 1 > line_no {
            break;
        }
        if let Some((array, name)) = header(line) {
            if array {
                let idx = match counts.iter_mut().find(|(k, _)| *k == name) {
                    Some((_, c)) => {
                        *c += 1;
                        *c - 1
                    }
                    None => {
                        counts.push((name.clone(), 1));
                        0
                    }
                };
                table = format!("{name}[{idx}]");
            } else {
                table = name;
            }
            key = None;
        } else if n + 1 == line_no {
            key = key_of(line).map(str::to_owned);
        }
    }
    match (table.is_empty(), key) {
        (true, Some(k)) => Some(k),
        (false, Some(k)) => Some(format!("{table}.{k}")),
        (false, None) => Some(table),
        (true, None) => None,
    }
}

/// Best-effort (line, column) of the dotted `field` in `text`: the line of its key within its
/// table, or the table header, or nothing.
fn locate_field(text: &str, field: &str) -> Option<(usize, usize)> {
    // Split `robots[2].position[0]` into table `robots`, index 2 and key `position`.
    let mut best = None;
    let mut table = String::new();
    let mut counts: Vec<(String, usize)> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if let Some((array, name)) = header(line) {
            table = if array {
                let idx = match counts.iter_mut().find(|(k, _)| *k == name) {
                    Some((_, c)) => {
                        *c += 1;
                        *c - 1
                    }
                    None => {
                        counts.push((name.clone(), 1));
                        0
                    }
                };
                format!("{name}[{idx}]")
            } else {
                name
            };
            if field == table || field.starts_with(&format!("{table}.")) && best.is_none() {
                best = Some((n + 1, 1));
            }
        } else if let Some(k) = key_of(line) {
            let path = if table.is_empty() {
                k.to_owned()
            } else {
                format!("{table}.{k}")
            };
            let matches = field == path
                || field
                    .strip_prefix(path.as_str())
                    .is_some_and(|rest| rest.starts_with('[') || rest.starts_with('.'));
            if matches {
                let col = line.len() - line.trim_start().len() + 1;
                return Some((n + 1, col));
            }
        }
    }
    best
}
