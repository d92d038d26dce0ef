//! Wheel-space dynamics with set-valued static friction, shared by the prediction model and the
//! plant.
//!
//! The wheel equation (13)/(17) is `M q̈ = u + u_d − K q̇ − R_w F(q̇)` with `K = H R_w²` and
//! `F_i = f_i sgn(q̇_i)`. Read literally, `sgn` makes a wheel at rest under a small torque
//! chatter: any step moves it, friction pushes it back past zero, and so on. Coulomb friction
//! is a set: `F_i = f_i sgn(q̇_i)` when the wheel turns and any `F_i ∈ [−f_i, f_i]` when it is
//! at rest. Two consequences are implemented here.
//!
//! **Time-stepping (implicit friction impulse).** Over a step `h` the friction impulse is taken
//! at the end-of-step velocity (Moreau's time-stepping). With the friction-free predictor
//! `v* = q̇ + h M⁻¹(u + u_d − K q̇)` the new speeds solve
//!
//! `M (v⁺ − v*) = −p`,  `p_i ∈ h f_i R_w Sgn(v⁺_i)`,
//!
//! which is the optimality condition of the strictly convex problem
//! `v⁺ = argmin ½‖v − v*‖²_M + Σ_i c_i |v_i|`, `c_i = h f_i R_w`. So the step is unique, it never
//! adds energy (the impulse is dissipative by construction), a wheel whose holding impulse
//! fits inside the friction cone stops exactly at zero and stays there (stiction), and friction
//! alone never carries a wheel through zero within a step (no chatter).
//!
//! **Coupling.** Friction acts per wheel, but `M` couples the wheels through the body: the
//! torque that holds wheel `i` at rest depends on what the other wheels do. A per-wheel test
//! "`|u_i| ≤ f R_w` ⇒ held" is therefore wrong in general; the problem above is solved for all
//! four wheels together. It is solved exactly: first the guess "every wheel keeps the sign of
//! `v*`" (one 4×4 product, the common case when the robot moves), otherwise the Karush–Kuhn–
//! Tucker conditions are checked for the sign patterns (each wheel resting, turning forward or
//! backward: at most 3⁴ = 81 patterns, each a product with a precomputed inverse of a principal
//! block of `M`), with coordinate descent as a last resort against round-off.
//!
//! **Continuous time.** The same problem with `h → 0` gives the accelerations at a state where
//! some wheels are exactly at rest: `q̈ = argmin ½‖a − a*‖²_M + Σ_{q̇_i = 0} f_i R_w |a_i|`, with
//! `a*` the acceleration when the resting wheels feel no friction. This is what
//! [`crate::RobotModel::wheel_accelerations`] (and so the plant's Runge–Kutta stages) uses.

use nalgebra::{Matrix4, Vector4};

use crate::error::ModelError;

/// `M`, its inverse, the inverses of all principal blocks, damping and friction of the wheels.
#[derive(Clone, Debug)]
pub(crate) struct WheelDynamics {
    /// Mass matrix `M` (kg·m²), symmetric positive definite.
    pub mass: Matrix4<f64>,
    /// `M⁻¹`.
    pub mass_inv: Matrix4<f64>,
    /// For each set `A` of wheels (bit `i` set when wheel `i` is in `A`): `M_AA⁻¹` embedded in
    /// a 4×4 matrix with zero rows and columns outside `A`. `block_inv[15] = M⁻¹`.
    block_inv: [Matrix4<f64>; 16],
    /// Viscous term `K = H R_w²` (N·m·s/rad).
    pub damping: Matrix4<f64>,
    /// The diagonal of `K` when `K` is diagonal (the nominal model, relative uncertainty).
    damping_diagonal: Option<Vector4<f64>>,
    /// Friction torque `f_i R_w` of each wheel (N·m), ≥ 0.
    pub friction: Vector4<f64>,
    /// `M⁻¹ (f R_w ∘ s)` for every sign vector `s ∈ {±1}⁴` (bit `i` set: `s_i = −1`): the
    /// velocity change per unit time that friction causes when every wheel keeps turning, so
    /// the fast path of a step costs one product with `M⁻¹` instead of two or three.
    friction_response: [Vector4<f64>; 16],
}

fn mask_diag(mask: usize) -> Vector4<f64> {
    Vector4::from_fn(|i, _| if mask & (1 << i) != 0 { 1.0 } else { 0.0 })
}

/// The sign vector with `−1` where bit `i` of `negative` is set, `+1` elsewhere.
fn signs(negative: usize) -> Vector4<f64> {
    Vector4::from_fn(|i, _| if negative & (1 << i) != 0 { -1.0 } else { 1.0 })
}

/// The sign pattern of `v` for [`WheelDynamics::friction_response`]: bit `i` set when the sign
/// bit of `v_i` is, and whether every wheel with friction (`c_i > 0`) has a non-zero speed.
/// Branch-free (sign bits and non-short-circuit `&`/`|`), so the four wheels vectorise.
#[inline(always)]
fn sign_mask(v: &Vector4<f64>, c: &Vector4<f64>) -> (usize, bool) {
    let mut negative = 0;
    let mut stopped = false;
    for i in 0..4 {
        negative |= ((v[i].to_bits() >> 63) as usize) << i;
        stopped |= (v[i] == 0.0) & (c[i] > 0.0);
    }
    (negative, !stopped)
}

/// `v_i s_i > 0` for every wheel with friction, `s` the pattern of `negative` (`v_i s_i` is
/// `v_i` with its sign bit flipped where `s_i = −1`: exact, and NaN fails the test).
#[inline(always)]
fn keeps_signs(v: &Vector4<f64>, c: &Vector4<f64>, negative: usize) -> bool {
    let mut ok = true;
    for i in 0..4 {
        let flip = (((negative >> i) & 1) as u64) << 63;
        let signed = f64::from_bits(v[i].to_bits() ^ flip);
        ok &= (signed > 0.0) | (c[i] <= 0.0);
    }
    ok
}

impl WheelDynamics {
    /// # Errors
    /// [`ModelError::NotPositiveDefinite`] if `mass` has no Cholesky factor.
    pub fn new(
        mass: Matrix4<f64>,
        damping: Matrix4<f64>,
        friction: Vector4<f64>,
        name: &'static str,
    ) -> Result<Self, ModelError> {
        let not_spd = ModelError::NotPositiveDefinite { matrix: name };
        let mass_inv = mass.cholesky().ok_or(not_spd.clone())?.inverse();
        let mut block_inv = [Matrix4::zeros(); 16];
        for (mask, slot) in block_inv.iter_mut().enumerate() {
            // P M P + (I − P) is block-diagonal [M_AA, I]; its inverse is [M_AA⁻¹, I].
            let p = Matrix4::from_diagonal(&mask_diag(mask));
            let reduced = p * mass * p + (Matrix4::identity() - p);
            let inv = reduced.cholesky().ok_or(not_spd.clone())?.inverse();
            *slot = p * inv * p;
        }
        let diagonal = Matrix4::from_diagonal(&damping.diagonal());
        let damping_diagonal = (damping == diagonal).then(|| damping.diagonal());
        let friction_response =
            std::array::from_fn(|negative| mass_inv * friction.component_mul(&signs(negative)));
        Ok(Self {
            mass,
            mass_inv,
            block_inv,
            damping,
            damping_diagonal,
            friction,
            friction_response,
        })
    }

    /// Wheel accelerations under the drive torque `u + u_d`, with the friction of resting
    /// wheels (`q̇_i == 0` exactly) chosen from its set (see the module doc).
    #[inline]
    pub fn accelerations(&self, q_dot: &Vector4<f64>, drive: &Vector4<f64>) -> Vector4<f64> {
        let mut g = drive - self.viscous(q_dot);
        let mut weights = Vector4::zeros();
        let mut resting = false;
        for i in 0..4 {
            let v = q_dot[i];
            if v > 0.0 {
                g[i] -= self.friction[i];
            } else if v < 0.0 {
                g[i] += self.friction[i];
            } else {
                // zero (or NaN, which then propagates as NaN through the solve)
                weights[i] = self.friction[i];
                resting = true;
            }
        }
        let a_star = self.mass_inv * g;
        if !resting {
            return a_star;
        }
        // M a* = g
        self.project(&a_star, &g, &weights)
    }

    /// Wheel speeds after a step `h` under the drive torque `u + u_d` held constant: explicit in
    /// the drive and viscous terms, implicit in the friction impulse (see the module doc).
    ///
    /// With the predictor `v* = q̇ + M⁻¹ g`, `g = h (u + u_d − K q̇)`, the step first tries the
    /// sign pattern of `q̇`, then that of `v*`: for a pattern `s` whose wheels all keep their
    /// sign, `v⁺ = v* − h M⁻¹ (f R_w ∘ s)` (the second product is precomputed per pattern).
    /// Any sign pattern consistent with its own solution is the unique minimiser. Only when both
    /// fail (a wheel stops, or friction reverses one) does the pattern search run.
    #[inline]
    pub fn velocity_step(
        &self,
        q_dot: &Vector4<f64>,
        drive: &Vector4<f64>,
        h: f64,
    ) -> Vector4<f64> {
        let g = (drive - self.viscous(q_dot)) * h;
        let c = self.friction * h;
        let v_star = q_dot + self.mass_inv * g;
        // Guess 1: every wheel keeps turning the way it turns.
        let (negative, strict) = sign_mask(q_dot, &c);
        if strict {
            let v = v_star - self.friction_response[negative] * h;
            if keeps_signs(&v, &c, negative) {
                return v;
            }
        }
        // Guess 2: every wheel turns the way the friction-free predictor says (a wheel that
        // reverses within the step under a large torque).
        let (negative_star, strict) = sign_mask(&v_star, &c);
        if strict && negative_star != negative {
            let v = v_star - self.friction_response[negative_star] * h;
            if keeps_signs(&v, &c, negative_star) {
                return v;
            }
        }
        let r = self.mass * q_dot + g; // = M v*
        self.project_slow(&v_star, &r, &c)
    }

    /// Viscous torque `K q̇` (a diagonal `K` multiplied component-wise).
    #[inline]
    fn viscous(&self, q_dot: &Vector4<f64>) -> Vector4<f64> {
        match &self.damping_diagonal {
            Some(k) => k.component_mul(q_dot),
            None => self.damping * q_dot,
        }
    }

    /// `argmin_x ½‖x − x*‖²_M + Σ c_i |x_i|`, given `x*` and `r = M x*`; `c ≥ 0`.
    fn project(&self, x_star: &Vector4<f64>, r: &Vector4<f64>, c: &Vector4<f64>) -> Vector4<f64> {
        // Guess: every wheel with friction keeps the sign of x*.
        let mut s = Vector4::zeros();
        let mut signs_known = true;
        for i in 0..4 {
            if c[i] > 0.0 {
                if x_star[i] > 0.0 {
                    s[i] = 1.0;
                } else if x_star[i] < 0.0 {
                    s[i] = -1.0;
                } else {
                    signs_known = false;
                }
            }
        }
        if signs_known {
            let x = x_star - self.mass_inv * c.component_mul(&s);
            if (0..4).all(|i| c[i] <= 0.0 || x[i] * s[i] > 0.0) {
                return x;
            }
        }
        self.project_slow(x_star, r, c)
    }

    #[cold]
    fn project_slow(
        &self,
        x_star: &Vector4<f64>,
        r: &Vector4<f64>,
        c: &Vector4<f64>,
    ) -> Vector4<f64> {
        let tol = 1e-10 * (r.amax() + c.amax()) + f64::MIN_POSITIVE;
        // First guess: the diagonal soft threshold (exact when M is diagonal).
        let mut digits = [0u8; 4];
        for i in 0..4 {
            if c[i] > 0.0 && r[i].abs() > c[i] {
                digits[i] = if r[i] > 0.0 { 1 } else { 2 };
            }
        }
        // Active-set iterations from that guess (a wheel whose computed speed has the wrong
        // sign is set to rest, a resting wheel whose holding impulse exceeds its friction is
        // set to slip the way the impulse pushes it): usually one or two patterns. Any
        // pattern that passes the checks is the minimiser (strict convexity), so the order in
        // which patterns are tried changes nothing but the time; a cycle ends in the
        // exhaustive search below.
        for _ in 0..8 {
            match self.try_pattern(&digits, r, c, tol) {
                Ok(x) => return x,
                Err(next) if next == digits => break,
                Err(next) => digits = next,
            }
        }
        for code in 0..81u32 {
            let mut k = code;
            let mut skip = false;
            for (i, d) in digits.iter_mut().enumerate() {
                *d = (k % 3) as u8;
                k /= 3;
                // wheels without friction are always free: only digit 0 stands for them
                skip |= c[i] <= 0.0 && *d != 0;
            }
            if skip {
                continue;
            }
            if let Ok(x) = self.try_pattern(&digits, r, c, tol) {
                return x;
            }
        }
        self.coordinate_descent(x_star, r, c)
    }

    /// Pattern digit per wheel: 0 = at rest (or free when `c_i = 0`), 1 = forward, 2 = backward.
    ///
    /// `Ok` with the minimiser if the pattern satisfies the optimality conditions, otherwise
    /// `Err` with the pattern an active-set step would try next (see `project_slow`).
    fn try_pattern(
        &self,
        digits: &[u8; 4],
        r: &Vector4<f64>,
        c: &Vector4<f64>,
        tol: f64,
    ) -> Result<Vector4<f64>, [u8; 4]> {
        let mut mask = 0usize;
        let mut s = Vector4::zeros();
        for i in 0..4 {
            match digits[i] {
                1 => s[i] = 1.0,
                2 => s[i] = -1.0,
                _ => {}
            }
            if digits[i] != 0 || c[i] <= 0.0 {
                mask |= 1 << i;
            }
        }
        let mut x = self.block_inv[mask] * (r - c.component_mul(&s));
        let p = r - self.mass * x;
        let x_tol = 1e-10 * x.amax();
        let mut next = *digits;
        let mut ok = true;
        for i in 0..4 {
            if mask & (1 << i) != 0 {
                if c[i] > 0.0 {
                    let signed = x[i] * s[i];
                    if signed < -x_tol || signed.is_nan() {
                        ok = false;
                        next[i] = 0;
                    } else if signed < 0.0 {
                        x[i] = 0.0; // round-off at a degenerate point
                    }
                }
            } else if p[i].abs() > c[i] + tol || p[i].is_nan() {
                ok = false;
                next[i] = if p[i] > 0.0 { 1 } else { 2 };
            }
        }
        if ok { Ok(x) } else { Err(next) }
    }

    /// Exact coordinate minimisation (soft threshold per wheel); converges for SPD `M`.
    fn coordinate_descent(
        &self,
        x_star: &Vector4<f64>,
        r: &Vector4<f64>,
        c: &Vector4<f64>,
    ) -> Vector4<f64> {
        let mut x = *x_star;
        for _ in 0..1000 {
            for i in 0..4 {
                let mii = self.mass[(i, i)];
                let grad = (self.mass.row(i) * x)[0] - r[i];
                let z = x[i] - grad / mii;
                let t = c[i] / mii;
                x[i] = z.signum() * (z.abs() - t).max(0.0);
            }
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn objective(
        w: &WheelDynamics,
        x: &Vector4<f64>,
        x_star: &Vector4<f64>,
        c: &Vector4<f64>,
    ) -> f64 {
        let d = x - x_star;
        0.5 * (d.transpose() * w.mass * d)[0] + c.dot(&x.abs())
    }

    /// The pattern search returns the minimiser: no worse than long coordinate descent and
    /// satisfying the optimality conditions, on random SPD matrices and inputs near zero.
    #[test]
    fn projection_is_the_convex_minimiser() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        for _ in 0..2000 {
            let a = Matrix4::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let mass = a * a.transpose() + Matrix4::identity() * 0.05;
            let w = WheelDynamics::new(mass, Matrix4::zeros(), Vector4::zeros(), "m").unwrap();
            let x_star = Vector4::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let c = Vector4::from_fn(|_, _| {
                if rng.random_range(0.0..1.0) < 0.2 {
                    0.0
                } else {
                    rng.random_range(0.0..0.5)
                }
            });
            let r = mass * x_star;
            let x = w.project(&x_star, &r, &c);
            // the step's own fast path (sign guess from the current speeds) agrees
            let wf = WheelDynamics::new(mass, Matrix4::zeros(), c, "m").unwrap();
            let q = Vector4::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let drive = Vector4::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let step = wf.velocity_step(&q, &drive, 1.0);
            let via = w.project(&(q + w.mass_inv * drive), &(mass * q + drive), &c);
            assert!((step - via).amax() < 1e-8, "{step} vs {via}");
            let cd = w.coordinate_descent(&x_star, &r, &c);
            let (fx, fcd) = (
                objective(&w, &x, &x_star, &c),
                objective(&w, &cd, &x_star, &c),
            );
            assert!(fx <= fcd + 1e-9 * (1.0 + fcd.abs()), "{fx} vs {fcd}");
            // KKT: p = M(x* − x) lies in c ∘ Sgn(x)
            let p = mass * (x_star - x);
            for i in 0..4 {
                if x[i] != 0.0 {
                    assert!(
                        (p[i] - c[i] * x[i].signum()).abs() < 1e-8,
                        "{i}: {p} {x} {c}"
                    );
                } else {
                    assert!(p[i].abs() <= c[i] + 1e-8);
                }
            }
        }
    }
}
