//! The unknown input disturbance `u_d(t)` of (17).
//!
//! The paper bounds it (`|e_ij| < 0.5` N·m) and calls it time-varying, nothing more. Here each
//! wheel gets a sum of `n` sinusoids (default 3):
//!
//! `u_d,i(t) = Σ_k A_ik sin(2π ν_ik t + φ_ik)`,
//!
//! with `ν_ik ~ U[ν_min, ν_max)` (default 0.1–2 Hz, periods of 0.5–10 s or 20–400 control
//! steps: over one 7-step horizon of 0.175 s it changes little, as the compensator of §3.3
//! assumes, over a run it changes a lot), `φ_ik ~ U[0, 2π)`, and
//! amplitudes `A_ik = s_i w_ik / Σ_k w_ik · bound` with `w_ik ~ U(0, 1)` and a fill
//! `s_i ~ U[0.5, 1)`. So `|u_d,i(t)| ≤ Σ_k A_ik = s_i · bound < bound` at every `t`, and the
//! peak of each wheel lies between half the bound and the bound.

use nalgebra::Vector4;
use rand::distr::Open01;
use rand::{Rng, RngExt};

use crate::uncertainty::{MAX_DISTURBANCE_COMPONENTS, UncertaintyMode, UncertaintySettings};

const N: usize = MAX_DISTURBANCE_COMPONENTS;

/// A drawn disturbance profile; fixed size, evaluated without allocation.
#[derive(Clone, Debug, PartialEq)]
pub struct DisturbanceProfile {
    components: usize,
    amplitude: [[f64; N]; 4],
    angular_frequency: [[f64; N]; 4],
    phase: [[f64; N]; 4],
}

impl DisturbanceProfile {
    /// No disturbance.
    pub fn zero() -> Self {
        Self {
            components: 0,
            amplitude: [[0.0; N]; 4],
            angular_frequency: [[0.0; N]; 4],
            phase: [[0.0; N]; 4],
        }
    }

    /// Draws a profile (settings already validated).
    pub(crate) fn draw(rng: &mut impl Rng, s: &UncertaintySettings) -> Self {
        let mut p = Self::zero();
        if s.mode == UncertaintyMode::None {
            return p;
        }
        let n = s.disturbance_components.min(N);
        p.components = n;
        let tau = std::f64::consts::TAU;
        for i in 0..4 {
            let fill = 0.5 + 0.5 * rng.random::<f64>(); // [0.5, 1)
            let mut weights = [0.0; N];
            for w in weights.iter_mut().take(n) {
                *w = rng.sample(Open01);
            }
            let total: f64 = weights.iter().take(n).sum();
            for (k, w) in weights.iter().enumerate().take(n) {
                p.amplitude[i][k] = s.disturbance_bound * fill * w / total;
                let nu = s.disturbance_min_frequency
                    + (s.disturbance_max_frequency - s.disturbance_min_frequency)
                        * rng.random::<f64>();
                p.angular_frequency[i][k] = tau * nu;
                p.phase[i][k] = tau * rng.random::<f64>();
            }
        }
        p
    }

    /// `u_d(t)`, N·m.
    #[inline]
    pub fn at(&self, t: f64) -> Vector4<f64> {
        Vector4::from_fn(|i, _| {
            (0..self.components)
                .map(|k| {
                    self.amplitude[i][k]
                        * (self.angular_frequency[i][k] * t + self.phase[i][k]).sin()
                })
                .sum()
        })
    }

    /// `Σ_k A_ik` per wheel: the largest `|u_d,i(t)|` can reach.
    pub fn peak(&self) -> Vector4<f64> {
        Vector4::from_fn(|i, _| self.amplitude[i].iter().sum())
    }

    /// Number of sinusoids per wheel (0 for no disturbance).
    pub fn components(&self) -> usize {
        self.components
    }
}
