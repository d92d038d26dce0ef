//! Standard box-bounded test problems with known optima, for tests, benches and comparisons.
//!
//! Each function's global minimum is 0; [`Shifted`] moves the optimum away from the origin
//! (`f(x − shift)`), so an optimiser cannot profit from a bias towards the centre of the box.

use crate::objective::Objective;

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

/// The shift the crate's tests, examples and benchmarks use: `amplitude · sin(1.3 j + 0.7)` in
/// dimension `j` (irregular, inside the usual boxes for `amplitude` up to 1.5; the pyswarms
/// comparison script under `benches/` uses the same formula).
#[must_use]
pub fn standard_shift(dim: usize, amplitude: f64) -> Vec<f64> {
    (0..dim)
        .map(|j| amplitude * (1.3 * j as f64 + 0.7).sin())
        .collect()
}

/// One problem of [`standard_suite`].
pub struct SuiteProblem {
    /// `sphere`, `sphere_shifted`, `rosenbrock`, … (the names the comparison tables print).
    pub name: &'static str,
    /// The function.
    pub objective: Box<dyn Objective>,
    /// The box is `[−half_width, half_width]` in every dimension.
    pub half_width: f64,
}

impl std::fmt::Debug for SuiteProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SuiteProblem")
            .field("name", &self.name)
            .field("half_width", &self.half_width)
            .finish_non_exhaustive()
    }
}

/// The six problems of the quality and comparison runs in `dim` dimensions: sphere and
/// Rastrigin on `[−5.12, 5.12]`, Rosenbrock on `[−2.048, 2.048]`, each as is and shifted by
/// [`standard_shift`] (amplitude 1.5, Rosenbrock 0.5).
#[must_use]
pub fn standard_suite(dim: usize) -> Vec<SuiteProblem> {
    let problem = |name, objective: Box<dyn Objective>, half_width| SuiteProblem {
        name,
        objective,
        half_width,
    };
    let shifted = |f: fn(&[f64]) -> f64, amplitude| -> Box<dyn Objective> {
        Box::new(Shifted {
            f,
            shift: standard_shift(dim, amplitude),
        })
    };
    vec![
        problem("sphere", Box::new(sphere), 5.12),
        problem("sphere_shifted", shifted(sphere, 1.5), 5.12),
        problem("rosenbrock", Box::new(rosenbrock), 2.048),
        problem("rosenbrock_shifted", shifted(rosenbrock, 0.5), 2.048),
        problem("rastrigin", Box::new(rastrigin), 5.12),
        problem("rastrigin_shifted", shifted(rastrigin, 1.5), 5.12),
    ]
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
