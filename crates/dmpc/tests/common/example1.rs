//! The pieces of the paper's Example 1 (§4.1, `scenarios/example1.toml`): the square formation of
//! side 1 m, the line reference (54) and the two circular obstacles of Table 3.

use mwmr_dmpc::{Obstacle, Reference};
use std::f64::consts::FRAC_PI_4;

/// The square formation offsets of Example 1 (side 1 m), leader first.
pub const OFFSETS: [[f64; 2]; 4] = [[0.5, 0.5], [-0.5, 0.5], [0.5, -0.5], [-0.5, -0.5]];

/// Example 1's reference (54): `x_r = (2 + t, 2 + t)`, `θ_r = π/4`.
pub fn reference() -> Reference {
    Reference::Line {
        start: [2.0, 2.0],
        velocity: [1.0, 1.0],
        heading: FRAC_PI_4,
    }
}

/// Example 1's obstacles (Table 3).
pub fn obstacles() -> Vec<Obstacle> {
    vec![
        Obstacle::Circle {
            center: [5.5, 3.5],
            radius: 1.0,
        },
        Obstacle::Circle {
            center: [8.0, 10.0],
            radius: 1.0,
        },
    ]
}
