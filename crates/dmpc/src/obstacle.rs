//! Static obstacles of the environment (paper §2.2, Definition 1, eqs (23) and (33)).
//!
//! The obstacle cost (33) and the safety condition (23) are written with `p_l^o`, "the closest
//! position of obstacle l". We therefore measure everything against the obstacle's *boundary*:
//! [`Obstacle::clearance`] is the signed distance from a point to the obstacle's surface (negative
//! inside), and [`Obstacle::closest_point`] the boundary point nearest to it. `R_obs` is then a
//! safety margin from the surface, which is what Figure 4 of the paper draws (the critical
//! distance measured outside the obstacle radius `R_o`).
//!
//! Rectangles follow Table 9 of the paper: a centre, a `length` along the rectangle's own x-axis
//! and a `width` along its own y-axis; `angle` (rad, default 0) rotates that frame
//! counter-clockwise from the world x-axis.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// A static obstacle. TOML: `{ shape = "circle", center = [x, y], radius = r }` or
/// `{ shape = "rectangle", center = [x, y], length = l, width = w, angle = 0.0 }` (metres, rad).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum Obstacle {
    /// A disc of radius `radius` (m) around `center` (m).
    Circle {
        /// Centre in the world frame (m).
        center: [f64; 2],
        /// Radius `R_o` (m).
        radius: f64,
    },
    /// A rectangle: `length` along its own x-axis, `width` along its own y-axis.
    Rectangle {
        /// Centre in the world frame (m).
        center: [f64; 2],
        /// Extent along the rectangle's own x-axis (m).
        length: f64,
        /// Extent along the rectangle's own y-axis (m).
        width: f64,
        /// Counter-clockwise rotation of the rectangle from the world x-axis (rad).
        #[serde(default)]
        angle: f64,
    },
}

impl Obstacle {
    /// The obstacle's centre in the world frame.
    pub fn center(&self) -> Vector2<f64> {
        match self {
            Obstacle::Circle { center, .. } | Obstacle::Rectangle { center, .. } => {
                Vector2::new(center[0], center[1])
            }
        }
    }

    /// Signed distance (m) from `p` to the obstacle's boundary: positive outside, zero on the
    /// boundary, negative inside (minus the depth of penetration).
    pub fn clearance(&self, p: &Vector2<f64>) -> f64 {
        match *self {
            Obstacle::Circle { center, radius } => {
                (p - Vector2::new(center[0], center[1])).norm() - radius
            }
            Obstacle::Rectangle {
                center,
                length,
                width,
                angle,
            } => {
                let local = to_local(p, center, angle);
                let q = Vector2::new(local.x.abs() - 0.5 * length, local.y.abs() - 0.5 * width);
                let outside = Vector2::new(q.x.max(0.0), q.y.max(0.0)).norm();
                let inside = q.x.max(q.y).min(0.0);
                outside + inside
            }
        }
    }

    /// The point of the obstacle's boundary closest to `p` (`p_l^o` of eqs (23) and (33)).
    pub fn closest_point(&self, p: &Vector2<f64>) -> Vector2<f64> {
        match *self {
            Obstacle::Circle { center, radius } => {
                let c = Vector2::new(center[0], center[1]);
                let d = p - c;
                let n = d.norm();
                if n > 0.0 {
                    c + d * (radius / n)
                } else {
                    c + Vector2::new(radius, 0.0)
                }
            }
            Obstacle::Rectangle {
                center,
                length,
                width,
                angle,
            } => {
                let local = to_local(p, center, angle);
                let (hx, hy) = (0.5 * length, 0.5 * width);
                let mut c = Vector2::new(local.x.clamp(-hx, hx), local.y.clamp(-hy, hy));
                if local.x.abs() <= hx && local.y.abs() <= hy {
                    // Inside: project onto the nearest side.
                    if hx - local.x.abs() < hy - local.y.abs() {
                        c.x = hx.copysign(local.x);
                    } else {
                        c.y = hy.copysign(local.y);
                    }
                }
                from_local(&c, center, angle)
            }
        }
    }

    /// Signed clearance from `p` to the surface and its gradient (the outward unit normal).
    pub fn clearance_and_normal(&self, p: &Vector2<f64>) -> (f64, Vector2<f64>) {
        let c = self.clearance(p);
        let d = p - self.closest_point(p);
        let n = d.norm();
        if n > 1e-9 {
            // Outside the normal points away from the boundary point, inside towards it.
            let unit = d / n;
            return (c, if c >= 0.0 { unit } else { -unit });
        }
        // On the boundary: central differences of the clearance, then the direction from the centre.
        let h = 1e-6;
        let gx = self.clearance(&(p + Vector2::new(h, 0.0)))
            - self.clearance(&(p - Vector2::new(h, 0.0)));
        let gy = self.clearance(&(p + Vector2::new(0.0, h)))
            - self.clearance(&(p - Vector2::new(0.0, h)));
        let g = Vector2::new(gx, gy);
        if g.norm() > 0.0 {
            return (c, g.normalize());
        }
        let r = p - self.center();
        if r.norm() > 0.0 {
            (c, r.normalize())
        } else {
            (c, Vector2::new(1.0, 0.0))
        }
    }
}

fn to_local(p: &Vector2<f64>, center: [f64; 2], angle: f64) -> Vector2<f64> {
    let d = p - Vector2::new(center[0], center[1]);
    let (s, c) = angle.sin_cos();
    Vector2::new(c * d.x + s * d.y, -s * d.x + c * d.y)
}

fn from_local(l: &Vector2<f64>, center: [f64; 2], angle: f64) -> Vector2<f64> {
    let (s, c) = angle.sin_cos();
    Vector2::new(center[0] + c * l.x - s * l.y, center[1] + s * l.x + c * l.y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn circle_clearance_is_distance_minus_radius() {
        let o = Obstacle::Circle {
            center: [5.5, 3.5],
            radius: 1.0,
        };
        assert_relative_eq!(o.clearance(&Vector2::new(8.5, 7.5)), 4.0, epsilon = 1e-12);
        assert_relative_eq!(o.clearance(&Vector2::new(5.5, 3.5)), -1.0, epsilon = 1e-12);
        let cp = o.closest_point(&Vector2::new(8.5, 7.5));
        assert_relative_eq!(cp, Vector2::new(5.5 + 0.6, 3.5 + 0.8), epsilon = 1e-12);
    }

    #[test]
    fn rectangle_clearance_outside_inside_and_corner() {
        // Table 9, obstacle 1: centre (5.3, 4), length 1 (x), width 5 (y).
        let o = Obstacle::Rectangle {
            center: [5.3, 4.0],
            length: 1.0,
            width: 5.0,
            angle: 0.0,
        };
        assert_relative_eq!(o.clearance(&Vector2::new(7.8, 4.0)), 2.0, epsilon = 1e-12);
        assert_relative_eq!(o.clearance(&Vector2::new(5.3, 7.5)), 1.0, epsilon = 1e-12);
        // Corner at (5.8, 6.5): a point 3-4-5 away from it.
        assert_relative_eq!(o.clearance(&Vector2::new(8.8, 10.5)), 5.0, epsilon = 1e-12);
        assert_relative_eq!(o.clearance(&Vector2::new(5.4, 4.0)), -0.4, epsilon = 1e-12);
        let cp = o.closest_point(&Vector2::new(5.4, 4.0));
        assert_relative_eq!(cp, Vector2::new(5.8, 4.0), epsilon = 1e-12);
    }

    #[test]
    fn rotated_rectangle_matches_unrotated_in_its_frame() {
        let angle = 0.7_f64;
        let o = Obstacle::Rectangle {
            center: [1.0, -2.0],
            length: 4.0,
            width: 1.0,
            angle,
        };
        let axis = Vector2::new(angle.cos(), angle.sin());
        // 3 m along its own x-axis from the centre: 1 m past the short side.
        let p = Vector2::new(1.0, -2.0) + axis * 3.0;
        assert_relative_eq!(o.clearance(&p), 1.0, epsilon = 1e-12);
        let cp = o.closest_point(&p);
        assert_relative_eq!((cp - p).norm(), 1.0, epsilon = 1e-12);
    }
}
