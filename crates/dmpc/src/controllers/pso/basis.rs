//! The swarm's coordinates `z` and the torque sequence `u` they stand for
//! ([`DmpcSettings::pso_basis`], [`DmpcSettings::pso_blocks`]).

use crate::settings::{DmpcSettings, PsoBasis};
use mwmr_model::{RobotModel, Torque};
use nalgebra::Vector4;

/// A basis of one step's torque (four wheels, or three body-frame forces) and move blocking.
#[derive(Clone, Debug)]
pub(super) struct Basis {
    /// `z` is `u` itself (the paper's wheel torques, one input per step).
    pub literal: bool,
    /// The first `k` columns span one step's torque.
    cols: [Vector4<f64>; 4],
    k: usize,
    /// `block_of[s]`: the block that holds step `s`'s input.
    block_of: Vec<usize>,
    /// Number of steps in each block.
    block_len: Vec<usize>,
}

impl Basis {
    pub fn new(settings: &DmpcSettings) -> Self {
        let n = settings.horizon;
        let blocks = if settings.pso_blocks == 0 || settings.pso_blocks >= n {
            n
        } else {
            settings.pso_blocks
        };
        let (cols, k) = match settings.pso_basis {
            PsoBasis::Wheel => (
                [
                    Vector4::new(1.0, 0.0, 0.0, 0.0),
                    Vector4::new(0.0, 1.0, 0.0, 0.0),
                    Vector4::new(0.0, 0.0, 1.0, 0.0),
                    Vector4::new(0.0, 0.0, 0.0, 1.0),
                ],
                4,
            ),
            PsoBasis::Body => (
                [
                    Vector4::new(1.0, 1.0, 1.0, 1.0),
                    Vector4::new(-1.0, 1.0, 1.0, -1.0),
                    Vector4::new(-1.0, 1.0, -1.0, 1.0),
                    Vector4::zeros(),
                ],
                3,
            ),
        };
        let block_of: Vec<usize> = (0..n).map(|s| s * blocks / n).collect();
        let mut block_len = vec![0; blocks];
        for &b in &block_of {
            block_len[b] += 1;
        }
        Self {
            literal: settings.pso_basis == PsoBasis::Wheel && blocks == n,
            cols,
            k,
            block_of,
            block_len,
        }
    }

    /// Number of swarm coordinates.
    pub fn dim(&self) -> usize {
        self.k * self.block_len.len()
    }

    /// The (unsaturated) torque of step `s` from `z`.
    #[inline(always)]
    pub fn torque(&self, z: &[f64], s: usize) -> Torque {
        let base = self.k * self.block_of[s];
        let mut t = Torque::zeros();
        for (c, col) in self.cols[..self.k].iter().enumerate() {
            t += col * z[base + c];
        }
        t
    }

    /// `u` (length `4·N_p`) from `z`, saturated.
    pub fn expand(&self, model: &RobotModel, z: &[f64], u: &mut [f64]) {
        for s in 0..self.block_of.len() {
            let t = model.saturate(&self.torque(z, s));
            u[4 * s..4 * s + 4].copy_from_slice(t.as_slice());
        }
    }

    /// The least-squares `z` of the torque sequence `u` (the columns are orthogonal; a block's
    /// steps averaged), clamped into `[lo, hi]`.
    pub fn project(&self, u: &[f64], z: &mut [f64], lo: f64, hi: f64) {
        let k = self.k;
        z.fill(0.0);
        for (s, &b) in self.block_of.iter().enumerate() {
            let t = Vector4::new(u[4 * s], u[4 * s + 1], u[4 * s + 2], u[4 * s + 3]);
            for (c, col) in self.cols[..k].iter().enumerate() {
                z[k * b + c] += col.dot(&t) / col.norm_squared();
            }
        }
        for (b, &len) in self.block_len.iter().enumerate() {
            for v in &mut z[k * b..k * (b + 1)] {
                *v = (*v / len as f64).clamp(lo, hi);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use mwmr_model::RobotParams;

    fn settings(basis: PsoBasis, blocks: usize) -> DmpcSettings {
        DmpcSettings {
            pso_basis: basis,
            pso_blocks: blocks,
            ..DmpcSettings::default()
        }
    }

    #[test]
    fn body_basis_has_no_null_mode_and_projects_back() {
        let b = Basis::new(&settings(PsoBasis::Body, 0));
        assert_eq!(b.dim(), 21);
        assert!(!b.literal);
        // every column is orthogonal to the null mode [1, 1, −1, −1]
        let null = Vector4::new(1.0, 1.0, -1.0, -1.0);
        for col in &b.cols[..3] {
            assert_relative_eq!(col.dot(&null), 0.0);
        }
        // z → u → z is the identity inside the box
        let z: Vec<f64> = (0..21).map(|i| 0.1 * (i as f64) - 1.0).collect();
        let model = RobotModel::new(RobotParams::default()).expect("valid");
        let mut u = vec![0.0; 28];
        b.expand(&model, &z, &mut u);
        let mut back = vec![0.0; 21];
        b.project(&u, &mut back, -5.0, 5.0);
        for (a, e) in back.iter().zip(&z) {
            assert_relative_eq!(*a, *e, epsilon = 1e-12);
        }
    }

    #[test]
    fn blocks_hold_one_input_each() {
        let b = Basis::new(&settings(PsoBasis::Wheel, 3));
        assert_eq!(b.dim(), 12);
        assert_eq!(b.block_of, vec![0, 0, 0, 1, 1, 2, 2]);
        let z: Vec<f64> = (0..12).map(f64::from).collect();
        assert_eq!(b.torque(&z, 1), b.torque(&z, 2));
        assert_relative_eq!(b.torque(&z, 3)[0], 4.0);
        assert!(Basis::new(&settings(PsoBasis::Wheel, 0)).literal);
        assert!(Basis::new(&settings(PsoBasis::Wheel, 7)).literal);
    }
}
