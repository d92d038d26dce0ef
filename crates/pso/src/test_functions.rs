//! Standard box-bounded test problems with known optima, for tests, benches and comparisons.
//!
//! Each function's global minimum is 0; [`Shifted`] moves the optimum away from the origin
//! (`f(x − shift)`), so an optimiser cannot profit from a bias towards the centre of the box.

use crate::Objective;

/// Sphere `Σ x_j²`; minimum 0 at the origin. Usual box `[−5.12, 5.12]^D`.
#[must_use]
pub fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

/// Rosenbrock `Σ 100 (x_{j+1} − x_j²)² + (1 − x_j)²`; minimum 0 at `(1, …, 1)`.
/// Usual box `[−5, 10]^D` (here usually `[−2.048, 2.048]^D`).
#[must_use]
pub fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2)
        .map(|w| {
            let (a, b) = (w[0], w[1]);
            100.0 * (b - a * a) * (b - a * a) + (1.0 - a) * (1.0 - a)
        })
        .sum()
}

/// Rastrigin `10 D + Σ (x_j² − 10 cos 2π x_j)`; minimum 0 at the origin, a local minimum
/// near every integer point. Usual box `[−5.12, 5.12]^D`.
#[must_use]
pub fn rastrigin(x: &[f64]) -> f64 {
    x.iter()
        .map(|v| v * v - 10.0 * (std::f64::consts::TAU * v).cos() + 10.0)
        .sum()
}

/// `f(x − shift)`: the function `f` with its optimum moved by `shift`.
///
/// Holds a scratch-free evaluation for dimensions up to 64 (on the stack); larger problems
/// allocate per call, which is fine for tests but not for benches.
#[derive(Clone, Debug)]
pub struct Shifted<F> {
    /// The unshifted function.
    pub f: F,
    /// Where the optimum of `f` at the origin (or at `1` for Rosenbrock) moves by.
    pub shift: Vec<f64>,
}

impl<F: Fn(&[f64]) -> f64 + Sync> Objective for Shifted<F> {
    fn cost(&self, x: &[f64]) -> f64 {
        let mut buf = [0.0; 64];
        if x.len() <= buf.len() {
            for ((b, xi), s) in buf.iter_mut().zip(x).zip(&self.shift) {
                *b = xi - s;
            }
            (self.f)(&buf[..x.len()])
        } else {
            let y: Vec<f64> = x.iter().zip(&self.shift).map(|(a, s)| a - s).collect();
            (self.f)(&y)
        }
    }
}
