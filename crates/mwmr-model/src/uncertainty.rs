//! Model uncertainties of (16)–(17) and how the paper's bounds are read.
//!
//! §4 gives `|a_ij|, |b_ij|, |c_ij|, |d_ij| < 0.1` for the entries of `ΔM`, `ΔJ`, `ΔH`, `ΔF`
//! (and prints `ΔM`, `ΔH` as 3×4: a misprint, they add to the 4×4 `M_n`, `H_n`). Read as
//! absolute values these bounds dwarf the nominal terms: `J⁺` has entries 0.0125 and 0.043, so
//! `ΔJ` could be several times `J⁺`; `M_n`'s largest entry is 0.0022 kg·m², so `ΔM` could be
//! fifty times `M_n` and `M_n + ΔM` is then mostly indefinite. [`UncertaintyMode::Relative`]
//! (default) reads the bound as a fraction of each nominal entry:
//!
//! `ΔX_ij = δ_ij |X_ij|`, `δ_ij ~ U(−bound, bound)` independent,
//!
//! so zero entries stay zero (`ΔH` stays diagonal, which keeps `H_n + ΔH` dissipative) and every
//! entry is off by less than 10 %. [`UncertaintyMode::Absolute`] is the literal reading
//! (`ΔX_ij = δ_ij`), kept to reproduce it; [`UncertaintyMode::None`] is the nominal plant.
//! Measured effects of each reading are in `docs/paper-map.md`, "§2.1 Model".
//!
//! * `ΔJ` (3×4) perturbs the forward kinematics (16): `ẋ = T(θ)(J⁺ + ΔJ) q̇`.
//! * `ΔM` (4×4) is drawn symmetric (a mass matrix is). If `M_n + ΔM` is not positive definite
//!   (never with relative bounds ≤ 0.1: `‖ΔM‖₂ ≤ 0.1 · max row sum of |M_n| = 3.8e-4 <
//!   λ_min(M_n) = J_w = 6.25e-4`), the draw is repeated, up to 100 times, and then halved until
//!   it is; every drawn entry still lies within its bound.
//! * `ΔH` (4×4) is drawn symmetric (it comes from a dissipation function (10)).
//! * `ΔF` (4) perturbs the friction level of each wheel: the plant's friction is
//!   `(f + ΔF_i) sgn(q̇_i)`, floored at zero. Read literally, `F(q̇) + ΔF` in (17) would be a
//!   constant torque bias that acts even at rest; that is a disturbance, which `u_d` already
//!   models, and it would make a robot at rest under zero torque move.
//!
//! Each quantity has its own random stream (one `jump` of Xoshiro256++ apart), so changing one
//! bound does not change the other draws.

use nalgebra::{Matrix3x4, Matrix4, Vector4};
use rand::distr::Open01;
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use crate::error::{ModelError, check};
use crate::params::MAX_MAGNITUDE;

/// Largest number of sinusoids per wheel in the disturbance profile.
pub const MAX_DISTURBANCE_COMPONENTS: usize = 8;

/// How the paper's bounds `|entries| < 0.1` are read (serde: `none`, `relative`, `absolute`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UncertaintyMode {
    /// Nominal plant: no `ΔJ`, `ΔM`, `ΔH`, `ΔF` and no disturbance `u_d`.
    None,
    /// Default: `ΔX_ij = δ_ij |X_ij|` with `|δ_ij| < bound` (a fraction of each nominal entry).
    #[default]
    Relative,
    /// The literal reading: `|ΔX_ij| < bound` in the units of `X`.
    Absolute,
}

/// Bounds of the uncertain terms and the disturbance profile. `Default` is §4's bounds in the
/// [`UncertaintyMode::Relative`] reading.
///
/// ```
/// use mwmr_model::{UncertaintyMode, UncertaintySettings};
/// let s = UncertaintySettings::default();
/// assert_eq!(s.mode, UncertaintyMode::Relative);
/// assert_eq!(s.disturbance_components, 3);
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UncertaintySettings {
    /// Reading of the bounds. Default [`UncertaintyMode::Relative`].
    pub mode: UncertaintyMode,
    /// Bound on the entries of `ΔJ` (16): a fraction of `|J⁺_ij|` (relative) or in m/rad
    /// (absolute). Default 0.1. In [0, 1) relative, [0, 1e9] absolute.
    pub kinematic_bound: f64,
    /// Bound on the entries of `ΔM` (17): a fraction of `|M_n,ij|` (relative) or in kg·m²
    /// (absolute). Default 0.1. In [0, 1) relative, [0, 1e9] absolute.
    pub mass_bound: f64,
    /// Bound on the entries of `ΔH` (17): a fraction of `|H_n,ij|` (relative) or absolute.
    /// Default 0.1. In [0, 1) relative, [0, 1e9] absolute.
    pub viscous_bound: f64,
    /// Bound on `ΔF_i` (17): a fraction of `f` (relative) or in N (absolute). Default 0.1.
    /// In [0, 1) relative, [0, 1e9] absolute.
    pub friction_bound: f64,
    /// Bound on each disturbance torque `|u_d,i(t)|`, N·m, in every mode but `none`
    /// (§4: `|e_ij| < 0.5`). Default 0.5. In [0, 1e9].
    pub disturbance_bound: f64,
    /// Sinusoids per wheel in `u_d`. Default 3. Must be in 1..=8.
    pub disturbance_components: usize,
    /// Lowest frequency of a disturbance sinusoid, Hz. Default 0.1. In [0, 1e9].
    pub disturbance_min_frequency: f64,
    /// Highest frequency of a disturbance sinusoid, Hz. Default 2.0 (a twentieth of the
    /// 40 Hz sampling rate). In [`disturbance_min_frequency`, 1e9].
    pub disturbance_max_frequency: f64,
}

impl Default for UncertaintySettings {
    fn default() -> Self {
        Self {
            mode: UncertaintyMode::Relative,
            kinematic_bound: 0.1,
            mass_bound: 0.1,
            viscous_bound: 0.1,
            friction_bound: 0.1,
            disturbance_bound: 0.5,
            disturbance_components: 3,
            disturbance_min_frequency: 0.1,
            disturbance_max_frequency: 2.0,
        }
    }
}

impl UncertaintySettings {
    /// Checks every field against its domain (see the field docs).
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] / [`ModelError::InvalidCount`] naming the first
    /// offending field (as `uncertainty.<field>`).
    pub fn validate(&self) -> Result<(), ModelError> {
        let relative = self.mode == UncertaintyMode::Relative;
        let (ok, expected): (fn(f64) -> bool, &'static str) = if relative {
            (
                |v| (0.0..1.0).contains(&v),
                "a finite value in [0, 1) in relative mode",
            )
        } else {
            (
                |v| (0.0..=MAX_MAGNITUDE).contains(&v),
                "a finite value in [0, 1e9]",
            )
        };
        check(
            "uncertainty.kinematic_bound",
            self.kinematic_bound,
            ok,
            expected,
        )?;
        check("uncertainty.mass_bound", self.mass_bound, ok, expected)?;
        check(
            "uncertainty.viscous_bound",
            self.viscous_bound,
            ok,
            expected,
        )?;
        check(
            "uncertainty.friction_bound",
            self.friction_bound,
            ok,
            expected,
        )?;
        check(
            "uncertainty.disturbance_bound",
            self.disturbance_bound,
            |v| (0.0..=MAX_MAGNITUDE).contains(&v),
            "a finite value in [0, 1e9] (N m)",
        )?;
        if !(1..=MAX_DISTURBANCE_COMPONENTS).contains(&self.disturbance_components) {
            return Err(ModelError::InvalidCount {
                field: "uncertainty.disturbance_components",
                value: self.disturbance_components,
                expected: "an integer in 1..=8",
            });
        }
        check(
            "uncertainty.disturbance_min_frequency",
            self.disturbance_min_frequency,
            |v| (0.0..=MAX_MAGNITUDE).contains(&v),
            "a finite value in [0, 1e9] (Hz)",
        )?;
        check(
            "uncertainty.disturbance_max_frequency",
            self.disturbance_max_frequency,
            |v| v >= self.disturbance_min_frequency && v <= MAX_MAGNITUDE,
            "a finite value in [disturbance_min_frequency, 1e9] (Hz)",
        )?;
        Ok(())
    }
}

/// A factor in (−1, 1), both ends excluded.
pub(crate) fn unit(rng: &mut impl Rng) -> f64 {
    let u: f64 = rng.sample(Open01);
    2.0 * u - 1.0
}

/// `δ ∈ (−bound, bound)` scaled by `|nominal|` (relative) or not (absolute).
fn perturb(rng: &mut impl Rng, mode: UncertaintyMode, bound: f64, nominal: f64) -> f64 {
    let d = unit(rng) * bound;
    match mode {
        UncertaintyMode::None => 0.0,
        UncertaintyMode::Relative => d * nominal.abs(),
        UncertaintyMode::Absolute => d,
    }
}

pub(crate) fn draw_kinematic(
    rng: &mut impl Rng,
    s: &UncertaintySettings,
    j_pinv: &Matrix3x4<f64>,
) -> Matrix3x4<f64> {
    j_pinv.map(|x| perturb(rng, s.mode, s.kinematic_bound, x))
}

pub(crate) fn draw_symmetric(
    rng: &mut impl Rng,
    mode: UncertaintyMode,
    bound: f64,
    nominal: &Matrix4<f64>,
) -> Matrix4<f64> {
    let mut d = Matrix4::zeros();
    for i in 0..4 {
        for j in i..4 {
            let v = perturb(rng, mode, bound, nominal[(i, j)]);
            d[(i, j)] = v;
            d[(j, i)] = v;
        }
    }
    d
}

/// `ΔM` such that `M_n + ΔM` is symmetric positive definite (see the module doc).
pub(crate) fn draw_mass(
    rng: &mut impl Rng,
    s: &UncertaintySettings,
    mass: &Matrix4<f64>,
) -> Matrix4<f64> {
    let mut d = Matrix4::zeros();
    for _ in 0..100 {
        d = draw_symmetric(rng, s.mode, s.mass_bound, mass);
        if (mass + d).cholesky().is_some() {
            return d;
        }
    }
    // M_n itself is SPD, so halving terminates (after at most ~1100 halvings d is zero).
    while (mass + d).cholesky().is_none() {
        d *= 0.5;
    }
    d
}

pub(crate) fn draw_friction(
    rng: &mut impl Rng,
    s: &UncertaintySettings,
    friction_force: f64,
) -> Vector4<f64> {
    Vector4::from_fn(|_, _| perturb(rng, s.mode, s.friction_bound, friction_force))
}
