//! Who hears whom: the time-varying communication graph `G(t)` of §2.2 (robots within `R_det`).
//!
//! Robot `j` is a neighbour of robot `i` (`j ∈ 𝒩_i`) when `‖p_i − p_j‖ ≤ R_det`, `j ≠ i`; the
//! relation is symmetric. The graph is found by space, not by scanning every pair: positions are
//! binned into a uniform grid of square cells of side `R_det`, so every neighbour of a robot lies
//! in its own cell or one of the eight around it. Building the grid sorts the robots by cell
//! (`O(M log M)`); a query looks at nine cells by binary search, so its cost depends on the local
//! density, not on the swarm size `M`. Buffers are reused from one rebuild to the next.
//!
//! **Delivery rule.** The run loop models the physical medium: a message sent at the end of step
//! `k` reaches every robot that is within `R_det` of the sender at the time of sending, judged by
//! the *true* positions `p(k)` of sender and receiver (the medium does not know what anyone
//! predicts). It is read at step `k + 1`.
//!
//! ```
//! use mwmr_dmpc::neighbours::NeighbourGrid;
//! let positions = [[0.0, 0.0], [4.0, 0.0], [10.0, 0.0]];
//! let mut grid = NeighbourGrid::new(5.0)?;
//! grid.rebuild(&positions);
//! let mut out = Vec::new();
//! grid.neighbours_into(0, &positions, &mut out);
//! assert_eq!(out, vec![1]);
//! grid.neighbours_into(2, &positions, &mut out);
//! assert!(out.is_empty());
//! # Ok::<(), mwmr_dmpc::DmpcError>(())
//! ```

use crate::error::DmpcError;

/// A uniform grid over the robots' positions with cell side `R_det`.
#[derive(Clone, Debug)]
pub struct NeighbourGrid {
    range: f64,
    /// `(cell x, cell y, robot index)`, sorted.
    cells: Vec<(i64, i64, usize)>,
}

impl NeighbourGrid {
    /// A grid for detection range `range` (m).
    ///
    /// ## Errors
    /// [`DmpcError::InvalidSetting`] unless `range` is positive (it may be `+∞`: everyone hears
    /// everyone).
    pub fn new(range: f64) -> Result<Self, DmpcError> {
        if range.is_nan() || range <= 0.0 {
            return Err(DmpcError::InvalidSetting {
                field: "dmpc.detection_range",
                expected: "a positive distance in metres",
            });
        }
        Ok(Self {
            range,
            cells: Vec::new(),
        })
    }

    /// The detection range `R_det` (m).
    pub fn range(&self) -> f64 {
        self.range
    }

    fn cell(&self, p: [f64; 2]) -> (i64, i64) {
        // `as` saturates (NaN → 0): a non-finite position lands in some cell and then fails
        // the distance test, so it hears nobody.
        (
            (p[0] / self.range).floor() as i64,
            (p[1] / self.range).floor() as i64,
        )
    }

    /// Bins `positions` (robot `i` at `positions[i]`). Reuses the buffer.
    pub fn rebuild(&mut self, positions: &[[f64; 2]]) {
        self.cells.clear();
        for (i, p) in positions.iter().enumerate() {
            let (cx, cy) = self.cell(*p);
            self.cells.push((cx, cy, i));
        }
        self.cells.sort_unstable();
    }

    /// Writes the neighbours of robot `i` (indices into `positions`, the same slice given to
    /// [`rebuild`](Self::rebuild)), in increasing index order, into `out` (cleared first).
    pub fn neighbours_into(&self, i: usize, positions: &[[f64; 2]], out: &mut Vec<usize>) {
        out.clear();
        let Some(&pi) = positions.get(i) else {
            return;
        };
        let (cx, cy) = self.cell(pi);
        let r2 = self.range * self.range;
        for dx in -1..=1_i64 {
            let x = cx.saturating_add(dx);
            // Rows of cells (x, cy-1..=cy+1) are contiguous in the sorted list.
            let lo = self
                .cells
                .partition_point(|&(a, b, _)| (a, b) < (x, cy.saturating_sub(1)));
            let hi = self
                .cells
                .partition_point(|&(a, b, _)| (a, b) <= (x, cy.saturating_add(1)));
            for &(_, _, j) in &self.cells[lo..hi] {
                if j == i {
                    continue;
                }
                let pj = positions[j];
                let d2 = (pi[0] - pj[0]).powi(2) + (pi[1] - pj[1]).powi(2);
                if d2 <= r2 {
                    out.push(j);
                }
            }
        }
        // Saturated cell indices at the extremes can repeat a row.
        out.sort_unstable();
        out.dedup();
    }
}

/// The neighbours of robot `i` by checking every robot (the reference the grid is tested
/// against; `O(M)` per query).
pub fn brute_force_neighbours(i: usize, positions: &[[f64; 2]], range: f64) -> Vec<usize> {
    let pi = positions[i];
    (0..positions.len())
        .filter(|&j| {
            j != i && {
                let pj = positions[j];
                (pi[0] - pj[0]).powi(2) + (pi[1] - pj[1]).powi(2) <= range * range
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn rejects_non_positive_range() {
        assert!(NeighbourGrid::new(0.0).is_err());
        assert!(NeighbourGrid::new(-1.0).is_err());
        assert!(NeighbourGrid::new(f64::NAN).is_err());
        assert!(NeighbourGrid::new(f64::INFINITY).is_ok());
    }

    #[test]
    fn just_outside_the_range_is_not_a_neighbour() {
        let positions = [[0.0, 0.0], [3.0, 4.0], [3.0, 4.000_001], [-3.0, -4.0]];
        let mut g = NeighbourGrid::new(5.0).expect("valid range");
        g.rebuild(&positions[..2]);
        let mut out = Vec::new();
        g.neighbours_into(0, &positions[..2], &mut out);
        assert_eq!(out, vec![1], "exactly at R_det hears");
        let far = [[0.0, 0.0], [3.0, 4.000_001]];
        g.rebuild(&far);
        g.neighbours_into(0, &far, &mut out);
        assert!(out.is_empty(), "just beyond R_det does not hear");
        g.rebuild(&positions);
        g.neighbours_into(0, &positions, &mut out);
        assert_eq!(out, vec![1, 3]);
    }

    #[test]
    fn non_finite_position_hears_nobody() {
        let positions = [[0.0, 0.0], [f64::NAN, 0.0]];
        let mut g = NeighbourGrid::new(5.0).expect("valid range");
        g.rebuild(&positions);
        let mut out = Vec::new();
        g.neighbours_into(0, &positions, &mut out);
        assert!(out.is_empty());
        g.neighbours_into(1, &positions, &mut out);
        assert!(out.is_empty());
    }

    proptest! {
        #[test]
        fn grid_equals_brute_force(
            pts in prop::collection::vec((-30.0..30.0f64, -30.0..30.0f64), 1..80),
            range in 0.5..8.0f64,
        ) {
            let positions: Vec<[f64; 2]> = pts.iter().map(|&(x, y)| [x, y]).collect();
            let mut g = NeighbourGrid::new(range).expect("valid range");
            g.rebuild(&positions);
            let mut out = Vec::new();
            for i in 0..positions.len() {
                g.neighbours_into(i, &positions, &mut out);
                prop_assert_eq!(&out, &brute_force_neighbours(i, &positions, range));
            }
        }
    }
}
