//! `sin` and `cos` of one angle together, for the prediction model's hot path.
//!
//! A predictive controller evaluates the prediction model (27) a few thousand times per step,
//! and every prediction step needs `T(θ)`; the C library's `sincos` was ≈ 17 % of a PSO-DMPC
//! agent-step. This is the classic fdlibm construction, specialised to the one case needed:
//! reduce `x` by the nearest multiple `k` of π/2 (Cody–Waite, with π/2 split so that `k·P1` is
//! exact for `|k| < 2²⁰`), evaluate fdlibm's minimax kernels `__kernel_sin` / `__kernel_cos` on
//! `[−π/4, π/4]`, and swap/negate by the quadrant `k mod 4`. Error: within 1 ulp of the
//! C library's result plus `|k| · 2⁻⁷⁰` of reduction error (test: `trig` unit tests, 10⁶ points).
//! Outside `|x| ≤ 2¹⁹` (≈ 5·10⁵ rad, far beyond any heading a run reaches) and for NaN/∞ it
//! defers to `f64::sin_cos`.
//!
//! The plant keeps the C library's `sin_cos`: only the controller's internal model uses this.

// The constants are written as fdlibm publishes them (more digits than a double holds).
#![allow(clippy::excessive_precision)]

/// π/2's leading 33 bits: `k · P1` is exact for `|k| < 2²⁰`.
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e+00;
/// π/2 − `PIO2_1`.
const PIO2_1T: f64 = 6.077_100_506_506_192_249_32e-11;
const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;
const LIMIT: f64 = 524_288.0; // 2¹⁹
/// 1.5·2⁵²: adding it rounds any `|v| < 2⁵¹` to an integer, kept in the low mantissa bits.
const SHIFTER: f64 = 6_755_399_441_055_744.0;

const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// fdlibm `__kernel_sin(x, 0, 0)`, `|x| ≤ π/4`.
#[inline(always)]
fn kernel_sin(x: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * x;
    x + v * (S1 + z * r)
}

/// fdlibm `__kernel_cos(x, 0)`, `|x| ≤ π/4`.
#[inline(always)]
fn kernel_cos(x: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + z * r)
}

/// `(sin x, cos x)`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() > LIMIT {
        return x.sin_cos();
    }
    // Round x·2/π to the nearest integer by adding and subtracting 1.5·2⁵² (no `roundsd`
    // in baseline x86-64; `f64::round` would be a library call). The integer then sits in
    // the low mantissa bits of `t`: its residue mod 4 is the quadrant.
    let t = x * TWO_OVER_PI + SHIFTER;
    let k = t - SHIFTER;
    let r = (x - k * PIO2_1) - k * PIO2_1T;
    let (s, c) = (kernel_sin(r), kernel_cos(r));
    match t.to_bits() & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic spread of test angles (SplitMix64 → [−range, range]).
    fn angles(n: usize, range: f64, seed: u64) -> impl Iterator<Item = f64> {
        let mut z = seed;
        (0..n).map(move |_| {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            x ^= x >> 31;
            ((x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * range
        })
    }

    /// Absolute error against the C library, in units of 2⁻⁵³ (half an ulp of 1).
    fn worst_error(xs: impl Iterator<Item = f64>) -> f64 {
        let mut worst: f64 = 0.0;
        for x in xs {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
        }
        worst / f64::EPSILON * 2.0
    }

    #[test]
    fn agrees_with_the_c_library_to_an_ulp_for_headings() {
        // Headings of a run: a few turns either way, and small angles near 0.
        assert!(worst_error(angles(400_000, 20.0, 1)) <= 2.0);
        assert!(worst_error(angles(200_000, 1e-3, 2)) <= 2.0);
        assert!(worst_error(angles(200_000, 4.0, 3)) <= 2.0);
    }

    #[test]
    fn agrees_far_from_zero_within_the_reduction_error() {
        // |k| up to ≈ 3·10⁵: reduction error |k|·2⁻⁷⁰ ≈ 3·10⁻¹⁶ on top of the kernel's.
        assert!(worst_error(angles(200_000, LIMIT, 4)) <= 8.0);
    }

    #[test]
    fn quadrant_boundaries_and_exact_values() {
        for k in -40..=40 {
            let x = f64::from(k) * std::f64::consts::FRAC_PI_2;
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            assert!((s - s0).abs() <= 4.0 * f64::EPSILON, "{k}: {s} vs {s0}");
            assert!((c - c0).abs() <= 4.0 * f64::EPSILON, "{k}: {c} vs {c0}");
        }
        let (s, c) = sin_cos(0.0);
        assert!(s.abs() < f64::MIN_POSITIVE && (c - 1.0).abs() < f64::EPSILON);
    }

    #[test]
    fn defers_outside_the_range_and_for_non_finite_input() {
        for x in [1e6, -3e7, 1e300] {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            assert_eq!((s.to_bits(), c.to_bits()), (s0.to_bits(), c0.to_bits()));
        }
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(f64::INFINITY);
        assert!(s.is_nan() && c.is_nan());
    }

    #[test]
    fn pythagoras_holds_to_round_off() {
        for x in angles(100_000, 100.0, 5) {
            let (s, c) = sin_cos(x);
            assert!((s * s + c * c - 1.0).abs() <= 4.0 * f64::EPSILON, "{x}");
        }
    }
}
