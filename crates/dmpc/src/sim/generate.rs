//! Scenarios of any size from a handful of choices: a formation shape, a number of robots, a
//! spacing, a reference, how the robots start and how many obstacles stand in the way.
//!
//! The formation's offsets are centred on the reference (their mean is zero). Robot 1, the
//! leader, holds the first slot: a corner of the grid, one end of the line, the apex of the
//! wedge, the first point of the circle. Every random draw (start displacements, random
//! formations, obstacles) comes from the generator's seed, which also becomes the scenario's.

use crate::formation::Formation;
use crate::obstacle::Obstacle;
use crate::reference::{PathSegment, Reference};
use crate::sim::scenario::{
    MAX_ROBOTS, RobotSpec, Scenario, ScenarioError, finite, non_negative, positive,
};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_1_SQRT_2, FRAC_PI_2, PI, TAU};

/// The shape of a generated formation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FormationShape {
    /// Rows and columns `spacing` apart, as square as the number allows.
    #[default]
    Grid,
    /// Side by side across the direction of travel, `spacing` apart.
    Line,
    /// A V opening backwards from the leader, neighbours on each arm `spacing` apart.
    Wedge,
    /// Evenly on a circle, neighbours `spacing` apart (chord).
    Circle,
    /// Uniformly at random in a square, no two closer than `spacing`.
    Random,
}

/// The reference of a generated scenario; every kind starts at the origin with heading
/// [`GenerateOptions::heading`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceKind {
    /// A straight line at constant speed.
    #[default]
    Line,
    /// A circle of [`GenerateOptions::turn_radius`], counter-clockwise.
    Circle,
    /// A straight stretch, a quarter turn left of [`GenerateOptions::turn_radius`], a straight
    /// stretch, a quarter turn right, and a final straight, sized to the duration.
    Path,
}

/// How the robots start.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StartKind {
    /// At rest.
    #[default]
    #[serde(alias = "at-rest")]
    AtRest,
    /// Moving with the reference's initial velocity.
    Moving,
}

/// Everything [`generate`] needs; `Default` is a 4 × 4 grid 1 m apart on a 0.5 m/s line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GenerateOptions {
    /// Scenario name; `None` makes one from the choices (e.g. `grid-16-1m-line`).
    pub name: Option<String>,
    /// Formation shape.
    pub formation: FormationShape,
    /// Number of robots, 1 to [`MAX_ROBOTS`].
    pub robots: usize,
    /// Distance between neighbouring slots (m).
    pub spacing: f64,
    /// Reference kind.
    pub reference: ReferenceKind,
    /// Reference speed (m/s), positive.
    pub speed: f64,
    /// Initial direction of travel and heading of the reference (rad).
    pub heading: f64,
    /// Radius of the circle and of the path's turns (m), positive.
    pub turn_radius: f64,
    /// How the robots start.
    pub start: StartKind,
    /// Distance of each robot's start from its slot (m), in a random direction.
    pub offset: f64,
    /// Each robot's initial heading minus the reference's (rad).
    pub heading_error: f64,
    /// Number of circular obstacles on the reference's path ahead of the formation.
    pub obstacles: usize,
    /// Radius of the obstacles (m).
    pub obstacle_radius: f64,
    /// Simulated duration (s).
    pub duration: f64,
    /// Seed of the generator's draws, and the scenario's seed.
    pub seed: u64,
}

impl Default for GenerateOptions {
    fn default() -> Self {
        Self {
            name: None,
            formation: FormationShape::Grid,
            robots: 16,
            spacing: 1.0,
            reference: ReferenceKind::Line,
            speed: 0.5,
            heading: 0.0,
            turn_radius: 10.0,
            start: StartKind::AtRest,
            offset: 0.0,
            heading_error: 0.0,
            obstacles: 0,
            obstacle_radius: 0.5,
            duration: 10.0,
            seed: 1,
        }
    }
}

fn bad(field: &str, reason: impl Into<String>) -> ScenarioError {
    ScenarioError::at_field(field, reason)
}

impl GenerateOptions {
    /// Checks every option on its own and the geometry they make together.
    ///
    /// ## Errors
    /// A [`ScenarioError`] naming the option (`robots`, `spacing`, `offset`, ...).
    pub fn validate(&self) -> Result<(), ScenarioError> {
        if self.robots == 0 || self.robots > MAX_ROBOTS {
            return Err(bad(
                "robots",
                format!("1 to {MAX_ROBOTS} robots, found {}", self.robots),
            ));
        }
        positive("spacing", self.spacing)?;
        positive("speed", self.speed)?;
        positive("turn_radius", self.turn_radius)?;
        positive("obstacle_radius", self.obstacle_radius)?;
        positive("duration", self.duration)?;
        non_negative("offset", self.offset)?;
        finite("heading", self.heading)?;
        finite("heading_error", self.heading_error)?;
        let r_coll = crate::settings::DmpcSettings::default().r_coll;
        if self.spacing <= r_coll {
            return Err(bad(
                "spacing",
                format!(
                    "more than the safe distance dmpc.r_coll = {r_coll} m, or the formation \
                     itself is a collision; found {} m",
                    self.spacing
                ),
            ));
        }
        // Two robots displaced towards each other must still start apart.
        if 2.0 * self.offset >= self.spacing {
            return Err(bad(
                "offset",
                format!(
                    "less than half the spacing ({} m) so that no two robots start on top of \
                     each other, found {} m",
                    self.spacing / 2.0,
                    self.offset
                ),
            ));
        }
        Ok(())
    }

    fn default_name(&self) -> String {
        let shape = match self.formation {
            FormationShape::Grid => "grid",
            FormationShape::Line => "line",
            FormationShape::Wedge => "wedge",
            FormationShape::Circle => "circle",
            FormationShape::Random => "random",
        };
        let reference = match self.reference {
            ReferenceKind::Line => "line",
            ReferenceKind::Circle => "circle",
            ReferenceKind::Path => "path",
        };
        let mut name = format!("{shape}-{}-{}m-{reference}", self.robots, self.spacing);
        if self.start == StartKind::Moving {
            name.push_str("-moving");
        }
        if self.obstacles > 0 {
            name.push_str(&format!("-{}obstacles", self.obstacles));
        }
        name
    }
}

/// The offsets of `o.formation` in the frame of the direction of travel (x forward, y left),
/// before centring.
fn slots(
    o: &GenerateOptions,
    rng: &mut Xoshiro256PlusPlus,
) -> Result<Vec<[f64; 2]>, ScenarioError> {
    let n = o.robots;
    let s = o.spacing;
    Ok(match o.formation {
        FormationShape::Grid => {
            let cols = (n as f64).sqrt().ceil() as usize;
            // The leader at the front-left corner, rows backwards, columns to the right.
            (0..n)
                .map(|k| [-((k / cols) as f64) * s, -((k % cols) as f64) * s])
                .collect()
        }
        FormationShape::Line => (0..n).map(|k| [0.0, -(k as f64) * s]).collect(),
        FormationShape::Wedge => (0..n)
            .map(|k| {
                let row = k.div_ceil(2) as f64;
                let side = if k % 2 == 1 { 1.0 } else { -1.0 };
                [-row * s * FRAC_1_SQRT_2, side * row * s * FRAC_1_SQRT_2]
            })
            .collect(),
        FormationShape::Circle => {
            if n == 1 {
                vec![[0.0, 0.0]]
            } else {
                let radius = s / (2.0 * (PI / n as f64).sin());
                (0..n)
                    .map(|k| {
                        let a = TAU * k as f64 / n as f64;
                        [radius * a.cos(), radius * a.sin()]
                    })
                    .collect()
            }
        }
        FormationShape::Random => {
            // Dart throwing in a square holding n discs of diameter `s` at about 35 % density.
            let side = s * (n as f64 / 0.35 * PI / 4.0).sqrt();
            let mut points: Vec<[f64; 2]> = Vec::with_capacity(n);
            let mut tries = 0usize;
            while points.len() < n {
                tries += 1;
                if tries > 1000 * n + 10_000 {
                    return Err(bad(
                        "robots",
                        format!("could not place {n} robots {s} m apart at random"),
                    ));
                }
                let p = [rng.random_range(0.0..side), rng.random_range(0.0..side)];
                let clear = points.iter().all(|q| (p[0] - q[0]).hypot(p[1] - q[1]) >= s);
                if clear {
                    points.push(p);
                }
            }
            points
        }
    })
}

fn reference(o: &GenerateOptions) -> Reference {
    let (c, s) = (o.heading.cos(), o.heading.sin());
    match o.reference {
        ReferenceKind::Line => Reference::Line {
            start: [0.0, 0.0],
            velocity: [o.speed * c, o.speed * s],
            heading: o.heading,
        },
        ReferenceKind::Circle => Reference::Circle {
            // The centre to the left of the start, so that the circle runs counter-clockwise
            // from the origin with the initial heading.
            center: [-o.turn_radius * s, o.turn_radius * c],
            radius: o.turn_radius,
            angular_rate: o.speed / o.turn_radius,
            phase: o.heading - FRAC_PI_2,
            heading_offset: FRAC_PI_2,
        },
        ReferenceKind::Path => {
            // Five pieces that together last a little longer than the run.
            let total = o.speed * o.duration * 1.05;
            let arc = o.turn_radius * FRAC_PI_2;
            let straight = ((total - 2.0 * arc) / 3.0).max(total / 6.0);
            Reference::Path {
                start: [0.0, 0.0],
                start_heading: o.heading,
                speed: o.speed,
                segments: vec![
                    PathSegment::Straight { length: straight },
                    PathSegment::Arc {
                        radius: o.turn_radius,
                        angle: FRAC_PI_2,
                    },
                    PathSegment::Straight { length: straight },
                    PathSegment::Arc {
                        radius: o.turn_radius,
                        angle: -FRAC_PI_2,
                    },
                    PathSegment::Straight {
                        length: straight.max(total),
                    },
                ],
            }
        }
    }
}

/// A scenario from `options`: valid (it passes [`Scenario::validate`]) whenever the options are.
///
/// ```
/// use mwmr_dmpc::sim::generate::{generate, GenerateOptions, FormationShape};
/// let s = generate(&GenerateOptions { formation: FormationShape::Wedge, robots: 7, ..Default::default() })?;
/// assert_eq!(s.robots.len(), 7);
/// assert!(s.robots[0].leader);
/// s.validate()?;
/// # Ok::<(), mwmr_dmpc::ScenarioError>(())
/// ```
///
/// ## Errors
/// A [`ScenarioError`] naming the option that makes no scenario (see
/// [`GenerateOptions::validate`]), or the scenario's own validation error.
pub fn generate(o: &GenerateOptions) -> Result<Scenario, ScenarioError> {
    o.validate()?;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(crate::seed::splitmix64(o.seed ^ 0x47454E));
    let local = slots(o, &mut rng)?;
    let n = local.len() as f64;
    let mean = local
        .iter()
        .fold([0.0, 0.0], |m, p| [m[0] + p[0] / n, m[1] + p[1] / n]);
    // Rotate the travel frame to the reference's initial heading.
    let (c, s) = (o.heading.cos(), o.heading.sin());
    let offsets: Vec<[f64; 2]> = local
        .iter()
        .map(|p| {
            let (x, y) = (p[0] - mean[0], p[1] - mean[1]);
            [c * x - s * y, s * x + c * y]
        })
        .collect();
    let reference = reference(o);
    let r0 = reference.pose(0.0);
    let v0 = reference.velocity(0.0);
    let robots = offsets
        .iter()
        .enumerate()
        .map(|(k, h)| {
            let a = rng.random_range(0.0..TAU);
            let (velocity, angular_velocity) = match o.start {
                StartKind::AtRest => ([0.0, 0.0], 0.0),
                StartKind::Moving => ([v0.x, v0.y], v0.z),
            };
            RobotSpec {
                id: k as u32 + 1,
                position: [
                    r0.x + h[0] + o.offset * a.cos(),
                    r0.y + h[1] + o.offset * a.sin(),
                ],
                heading: r0.z + o.heading_error,
                velocity,
                angular_velocity,
                leader: k == 0,
            }
        })
        .collect::<Vec<_>>();
    let obstacles = obstacles(o, &reference, &offsets, &robots, &mut rng)?;
    let scenario = Scenario {
        name: o.name.clone().unwrap_or_else(|| o.default_name()),
        duration: o.duration,
        seed: o.seed,
        robots,
        formation: Formation {
            offsets,
            changes: Vec::new(),
        },
        reference: Some(reference),
        obstacles,
        ..Scenario::default()
    };
    scenario.validate()?;
    Ok(scenario)
}

/// `o.obstacles` discs on the reference's path between 30 % and 90 % of the run, each within the
/// band the formation sweeps, none within reach of a start position.
fn obstacles(
    o: &GenerateOptions,
    reference: &Reference,
    offsets: &[[f64; 2]],
    robots: &[RobotSpec],
    rng: &mut Xoshiro256PlusPlus,
) -> Result<Vec<Obstacle>, ScenarioError> {
    let half_width = offsets.iter().map(|h| h[0].hypot(h[1])).fold(0.0, f64::max);
    let keep_off = o.obstacle_radius + 1.0;
    let mut out = Vec::with_capacity(o.obstacles);
    let mut tries = 0;
    while out.len() < o.obstacles && tries < 1000 * (o.obstacles + 1) {
        tries += 1;
        let t = o.duration * rng.random_range(0.3..0.9);
        let p = reference.pose(t);
        let lateral = rng.random_range(-half_width..=half_width);
        let center = [p.x - lateral * p.z.sin(), p.y + lateral * p.z.cos()];
        let clear_of_starts = robots
            .iter()
            .all(|r| (r.position[0] - center[0]).hypot(r.position[1] - center[1]) > keep_off);
        let clear_of_others = out.iter().all(|ob: &Obstacle| {
            let c = ob.center();
            (c.x - center[0]).hypot(c.y - center[1]) > 2.0 * o.obstacle_radius + o.spacing
        });
        if clear_of_starts && clear_of_others {
            out.push(Obstacle::Circle {
                center,
                radius: o.obstacle_radius,
            });
        }
    }
    if out.len() < o.obstacles {
        return Err(bad(
            "obstacles",
            format!(
                "room for {} obstacles of radius {} m on the path (between 30 % and 90 % of the \
                 run, clear of the starts and of one another); found room for {}: lengthen the \
                 duration or ask for fewer",
                o.obstacles,
                o.obstacle_radius,
                out.len()
            ),
        ));
    }
    Ok(out)
}

/// The scenario as a short TOML file: the generated sections only (every setting at its default),
/// headed by `comment` lines.
///
/// ## Errors
/// Only if the TOML serializer rejects a value, which it does not for a generated scenario.
pub fn to_compact_toml(scenario: &Scenario, comment: &str) -> Result<String, ScenarioError> {
    let err = |e: &dyn std::fmt::Display| {
        ScenarioError::general(format!("cannot write the scenario as TOML: {e}"))
    };
    let full = toml::Table::try_from(scenario).map_err(|e| err(&e))?;
    let mut table = toml::Table::new();
    for key in [
        "name",
        "duration",
        "seed",
        "robots",
        "formation",
        "reference",
        "obstacles",
    ] {
        if let Some(v) = full.get(key) {
            if matches!(v, toml::Value::Array(a) if a.is_empty()) {
                continue;
            }
            table.insert(key.to_owned(), v.clone());
        }
    }
    let body = toml::to_string(&table).map_err(|e| err(&e))?;
    let mut out = String::new();
    for line in comment.lines() {
        out.push_str("# ");
        out.push_str(line);
        out.push('\n');
    }
    out.push_str(&body);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all_shapes() -> [FormationShape; 5] {
        [
            FormationShape::Grid,
            FormationShape::Line,
            FormationShape::Wedge,
            FormationShape::Circle,
            FormationShape::Random,
        ]
    }

    fn nearest_neighbour(offsets: &[[f64; 2]]) -> Vec<f64> {
        offsets
            .iter()
            .enumerate()
            .map(|(i, p)| {
                offsets
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
                    .fold(f64::INFINITY, f64::min)
            })
            .collect()
    }

    #[test]
    fn every_shape_is_centred_and_spaced() {
        for formation in all_shapes() {
            for robots in [2, 4, 16, 63] {
                let o = GenerateOptions {
                    formation,
                    robots,
                    spacing: 1.5,
                    ..GenerateOptions::default()
                };
                let s = generate(&o).expect("valid");
                let h = &s.formation.offsets;
                let n = h.len() as f64;
                let mean = h
                    .iter()
                    .fold([0.0, 0.0], |m, p| [m[0] + p[0] / n, m[1] + p[1] / n]);
                assert!(
                    mean[0].abs() < 1e-9 && mean[1].abs() < 1e-9,
                    "{formation:?} {mean:?}"
                );
                let nn = nearest_neighbour(h);
                let min = nn.iter().copied().fold(f64::INFINITY, f64::min);
                assert!(min >= 1.5 - 1e-9, "{formation:?} {robots}: {min}");
                if formation != FormationShape::Random {
                    // Regular shapes: every robot has a neighbour exactly one spacing away.
                    for d in nn {
                        approx::assert_relative_eq!(d, 1.5, epsilon = 1e-9);
                    }
                }
            }
        }
    }

    #[test]
    fn starts_are_offset_from_the_slots_by_the_offset() {
        let o = GenerateOptions {
            offset: 0.2,
            heading: 0.7,
            start: StartKind::Moving,
            ..GenerateOptions::default()
        };
        let s = generate(&o).expect("valid");
        let r0 = s.reference.as_ref().expect("set").pose(0.0);
        for (r, h) in s.robots.iter().zip(&s.formation.offsets) {
            let d = (r.position[0] - r0.x - h[0]).hypot(r.position[1] - r0.y - h[1]);
            approx::assert_relative_eq!(d, 0.2, epsilon = 1e-12);
            approx::assert_relative_eq!(r.heading, 0.7, epsilon = 1e-15);
            approx::assert_relative_eq!(r.velocity[0], 0.5 * 0.7f64.cos(), epsilon = 1e-12);
        }
        assert_eq!(s.robots.iter().filter(|r| r.leader).count(), 1);
    }

    #[test]
    fn references_start_at_the_origin_with_the_heading() {
        for reference in [
            ReferenceKind::Line,
            ReferenceKind::Circle,
            ReferenceKind::Path,
        ] {
            let o = GenerateOptions {
                reference,
                heading: 1.0,
                ..GenerateOptions::default()
            };
            let r = super::reference(&o);
            let p = r.pose(0.0);
            assert!(
                p.x.abs() < 1e-12 && p.y.abs() < 1e-12,
                "{reference:?} {p:?}"
            );
            approx::assert_relative_eq!(p.z, 1.0, epsilon = 1e-12);
            let v = r.velocity(0.0);
            approx::assert_relative_eq!(v.x.hypot(v.y), 0.5, epsilon = 1e-9);
        }
    }

    #[test]
    fn obstacles_stand_clear_of_the_starts() {
        let o = GenerateOptions {
            obstacles: 3,
            robots: 9,
            duration: 20.0,
            ..GenerateOptions::default()
        };
        let s = generate(&o).expect("valid");
        assert_eq!(s.obstacles.len(), 3);
        for ob in &s.obstacles {
            for r in &s.robots {
                let p = nalgebra::Vector2::new(r.position[0], r.position[1]);
                assert!(ob.clearance(&p) > 1.0);
            }
        }
    }

    #[test]
    fn same_seed_same_scenario_and_a_round_trip_through_toml() {
        let o = GenerateOptions {
            formation: FormationShape::Random,
            offset: 0.1,
            obstacles: 2,
            ..GenerateOptions::default()
        };
        let a = generate(&o).expect("valid");
        assert_eq!(a, generate(&o).expect("valid"));
        let b = generate(&GenerateOptions {
            seed: 2,
            ..o.clone()
        })
        .expect("valid");
        assert_ne!(a.robots, b.robots);
        let text = to_compact_toml(&a, "generated").expect("toml");
        assert!(text.starts_with("# generated\n"));
        let back = Scenario::from_toml_str(&text, "gen.toml").expect("reads back");
        assert_eq!(back, a);
    }

    #[test]
    fn impossible_options_name_the_option() {
        let cases = [
            (
                GenerateOptions {
                    robots: 0,
                    ..Default::default()
                },
                "robots",
            ),
            (
                GenerateOptions {
                    spacing: -1.0,
                    ..Default::default()
                },
                "spacing",
            ),
            (
                GenerateOptions {
                    speed: f64::NAN,
                    ..Default::default()
                },
                "speed",
            ),
            (
                GenerateOptions {
                    offset: 0.5,
                    ..Default::default()
                },
                "offset",
            ),
            (
                GenerateOptions {
                    heading: f64::INFINITY,
                    ..Default::default()
                },
                "heading",
            ),
        ];
        for (o, field) in cases {
            let e = generate(&o).expect_err("invalid");
            assert_eq!(e.field(), Some(field), "{e}");
        }
        let e = generate(&GenerateOptions {
            spacing: 0.3,
            ..Default::default()
        })
        .expect_err("closer than R_coll");
        assert_eq!(e.field(), Some("spacing"));
        let e = generate(&GenerateOptions {
            obstacles: 50,
            duration: 2.0,
            ..Default::default()
        })
        .expect_err("no room");
        assert_eq!(e.field(), Some("obstacles"));
    }
}
