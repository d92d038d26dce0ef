//! Reference trajectories `x_r(t) = [x_r, y_r, θ_r]` (paper §2.2 and eqs (54)–(55)).
//!
//! Only the leader (`d_i = 1` in eq (19)) ever evaluates a [`Reference`]; the run loop hands it to
//! no other robot (Assumption 1). Three families cover the paper's examples:
//! - [`Reference::Line`]: `p(t) = start + velocity·t`, heading constant (eq (54));
//! - [`Reference::Circle`]: `p(t) = center + radius·(cos φ(t), sin φ(t))`, `φ(t) = phase +
//!   angular_rate·t`, heading `φ(t) + heading_offset` (eq (55) has `heading_offset = π/2`);
//! - [`Reference::Path`]: straight segments and circular arcs traversed at constant speed, heading
//!   along the tangent; the pose is held at the end of the path (Example 3's "irregular segmented
//!   trajectory containing two semicircles", which the paper does not give).

use mwmr_model::Pose;
use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_2;

/// One piece of a [`Reference::Path`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PathSegment {
    /// A straight segment of `length` metres along the current heading.
    Straight {
        /// Length (m), positive.
        length: f64,
    },
    /// A circular arc of `radius` metres turning by `angle` radians (positive: counter-clockwise).
    Arc {
        /// Radius (m), positive.
        radius: f64,
        /// Signed turning angle (rad), non-zero.
        angle: f64,
    },
}

impl PathSegment {
    /// Arc length of the segment (m).
    pub fn length(&self) -> f64 {
        match *self {
            PathSegment::Straight { length } => length,
            PathSegment::Arc { radius, angle } => radius * angle.abs(),
        }
    }
}

/// A reference trajectory for the formation centre. TOML: a table with `type = "line" |
/// "circle" | "path"` and that variant's fields (metres, seconds, radians).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Reference {
    /// `x_r = start + velocity·t`, `θ_r = heading` (eq (54): start (2, 2), velocity (1, 1), π/4).
    Line {
        /// Position at t = 0 (m).
        start: [f64; 2],
        /// Constant world-frame velocity (m/s).
        velocity: [f64; 2],
        /// Constant heading (rad).
        heading: f64,
    },
    /// Eq (55): centre (7.5, 7.5), radius 5, angular rate 0.035 rad/s, heading offset π/2.
    Circle {
        /// Centre (m).
        center: [f64; 2],
        /// Radius (m).
        radius: f64,
        /// Rate of the polar angle (rad/s); negative runs clockwise.
        angular_rate: f64,
        /// Polar angle at t = 0 (rad). Default 0.
        #[serde(default)]
        phase: f64,
        /// Heading minus polar angle (rad). Default π/2 (the tangent when running
        /// counter-clockwise), as in eq (55).
        #[serde(default = "default_heading_offset")]
        heading_offset: f64,
    },
    /// Straight segments and arcs at constant `speed`, heading along the tangent.
    Path {
        /// Position at t = 0 (m).
        start: [f64; 2],
        /// Heading at t = 0 (rad).
        start_heading: f64,
        /// Constant speed along the path (m/s), positive.
        speed: f64,
        /// The pieces, in order; at least one.
        segments: Vec<PathSegment>,
    },
}

fn default_heading_offset() -> f64 {
    FRAC_PI_2
}

impl Reference {
    /// The reference pose at time `t` (s). Headings are continuous in `t` (not wrapped).
    pub fn pose(&self, t: f64) -> Pose {
        match self {
            Reference::Line {
                start,
                velocity,
                heading,
            } => Pose::new(
                start[0] + velocity[0] * t,
                start[1] + velocity[1] * t,
                *heading,
            ),
            Reference::Circle {
                center,
                radius,
                angular_rate,
                phase,
                heading_offset,
            } => {
                let phi = phase + angular_rate * t;
                Pose::new(
                    center[0] + radius * phi.cos(),
                    center[1] + radius * phi.sin(),
                    phi + heading_offset,
                )
            }
            Reference::Path {
                start,
                start_heading,
                speed,
                segments,
            } => {
                let mut remaining = (speed * t).max(0.0);
                let (mut x, mut y, mut h) = (start[0], start[1], *start_heading);
                for seg in segments {
                    let len = seg.length();
                    let s = remaining.min(len);
                    match *seg {
                        PathSegment::Straight { .. } => {
                            x += s * h.cos();
                            y += s * h.sin();
                        }
                        PathSegment::Arc { radius, angle } => {
                            let turn = angle.signum() * s / radius;
                            // Centre of the arc lies to the left (ccw) or right (cw) of the heading.
                            let side = angle.signum();
                            let cx = x - side * radius * h.sin();
                            let cy = y + side * radius * h.cos();
                            let h1 = h + turn;
                            x = cx + side * radius * h1.sin();
                            y = cy - side * radius * h1.cos();
                            h = h1;
                        }
                    }
                    remaining -= s;
                    if remaining <= 0.0 {
                        break;
                    }
                }
                Pose::new(x, y, h)
            }
        }
    }

    /// The reference's world-frame velocity `(ẋ, ẏ, θ̇)` at time `t` (s); on a path, that of the
    /// segment reached at `t` (the start of the next one at a junction).
    pub fn velocity(&self, t: f64) -> Pose {
        match self {
            Reference::Line { velocity, .. } => Pose::new(velocity[0], velocity[1], 0.0),
            Reference::Circle {
                radius,
                angular_rate,
                phase,
                ..
            } => {
                let phi = phase + angular_rate * t;
                let v = radius * angular_rate;
                Pose::new(-v * phi.sin(), v * phi.cos(), *angular_rate)
            }
            Reference::Path {
                speed, segments, ..
            } => {
                let h = self.pose(t).z;
                let mut remaining = (speed * t).max(0.0);
                let mut rate = 0.0;
                for seg in segments {
                    let len = seg.length();
                    rate = match *seg {
                        PathSegment::Straight { .. } => 0.0,
                        PathSegment::Arc { radius, angle } => angle.signum() * speed / radius,
                    };
                    if remaining < len {
                        break;
                    }
                    remaining -= len;
                }
                Pose::new(speed * h.cos(), speed * h.sin(), rate)
            }
        }
    }

    /// Total duration (s) of a [`Reference::Path`] at its speed; `None` for unbounded references.
    pub fn path_duration(&self) -> Option<f64> {
        match self {
            Reference::Path {
                speed, segments, ..
            } => Some(segments.iter().map(PathSegment::length).sum::<f64>() / speed),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use std::f64::consts::{FRAC_PI_4, PI};

    #[test]
    fn velocity_is_the_derivative_of_the_pose() {
        let refs = [
            Reference::Line {
                start: [1.0, 2.0],
                velocity: [0.3, -0.4],
                heading: 0.2,
            },
            Reference::Circle {
                center: [7.5, 7.5],
                radius: 5.0,
                angular_rate: 0.035,
                phase: 0.3,
                heading_offset: PI / 2.0,
            },
            Reference::Path {
                start: [0.0, 0.0],
                start_heading: 0.5,
                speed: 0.8,
                segments: vec![
                    PathSegment::Straight { length: 2.0 },
                    PathSegment::Arc {
                        radius: 1.5,
                        angle: -FRAC_PI_4,
                    },
                    PathSegment::Straight { length: 3.0 },
                ],
            },
        ];
        let h = 1e-6;
        for r in &refs {
            for t in [0.3, 3.1, 4.0, 6.5] {
                let fd = (r.pose(t + h) - r.pose(t - h)) / (2.0 * h);
                assert_relative_eq!(r.velocity(t), fd, epsilon = 1e-6);
            }
        }
    }

    #[test]
    fn line_is_eq_54() {
        let r = Reference::Line {
            start: [2.0, 2.0],
            velocity: [1.0, 1.0],
            heading: FRAC_PI_4,
        };
        assert_relative_eq!(r.pose(3.0), Pose::new(5.0, 5.0, FRAC_PI_4), epsilon = 1e-12);
    }

    #[test]
    fn circle_is_eq_55() {
        let r = Reference::Circle {
            center: [7.5, 7.5],
            radius: 5.0,
            angular_rate: 0.035,
            phase: 0.0,
            heading_offset: FRAC_PI_2,
        };
        let t: f64 = 20.0;
        let expect = Pose::new(
            7.5 + 5.0 * (0.035 * t).cos(),
            7.5 + 5.0 * (0.035 * t).sin(),
            FRAC_PI_2 + 0.035 * t,
        );
        assert_relative_eq!(r.pose(t), expect, epsilon = 1e-12);
    }

    #[test]
    fn path_semicircle_ends_on_the_far_side() {
        // 1 m straight east, then a ccw semicircle of radius 2: ends 4 m north, heading west.
        let r = Reference::Path {
            start: [0.0, 0.0],
            start_heading: 0.0,
            speed: 0.5,
            segments: vec![
                PathSegment::Straight { length: 1.0 },
                PathSegment::Arc {
                    radius: 2.0,
                    angle: PI,
                },
            ],
        };
        let end = r.path_duration().unwrap_or(0.0);
        assert_relative_eq!(end, (1.0 + 2.0 * PI) / 0.5, epsilon = 1e-12);
        assert_relative_eq!(r.pose(end), Pose::new(1.0, 4.0, PI), epsilon = 1e-9);
        // Held after the end.
        assert_relative_eq!(r.pose(end + 10.0), Pose::new(1.0, 4.0, PI), epsilon = 1e-9);
        // Quarter of the arc: at the arc's east-most point.
        let t = (1.0 + PI) / 0.5;
        assert_relative_eq!(r.pose(t), Pose::new(3.0, 2.0, FRAC_PI_2), epsilon = 1e-9);
    }

    #[test]
    fn path_is_continuous() {
        let r = Reference::Path {
            start: [1.0, 1.0],
            start_heading: 0.3,
            speed: 1.0,
            segments: vec![
                PathSegment::Arc {
                    radius: 1.5,
                    angle: -PI,
                },
                PathSegment::Straight { length: 2.0 },
                PathSegment::Arc {
                    radius: 1.0,
                    angle: PI,
                },
            ],
        };
        let dt = 1e-4;
        let mut t = 0.0;
        while t < 10.0 {
            let a = r.pose(t);
            let b = r.pose(t + dt);
            assert!((a - b).norm() < 2.0 * dt * 1.0 + 1e-9, "jump at t = {t}");
            t += 0.01;
        }
    }
}
