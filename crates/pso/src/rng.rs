//! Per-particle random streams: the reason results do not depend on thread count.
//!
//! Particle `i` of a solve with seed `s` draws every random number it ever needs (its initial
//! position and velocity, and `r1`, `r2` of (34) in every move) from its own Xoshiro256++ stream,
//! seeded by SplitMix64 from `(s, i)`. No stream is shared, so the order in which threads run
//! particles cannot change any number.
//!
//! The `u64 → [0, 1)` conversion is done here rather than through `rand`'s distributions so that
//! the mapping is part of this crate's contract (bit reproducibility across dependency updates)
//! and so one `u64` yields two uniforms: `r1` from the high 32 bits, `r2` from the low 32 bits
//! (Xoshiro256++'s low bits are full quality, unlike Xoshiro256+). A resolution of 2⁻³² is far
//! finer than anything PSO's coefficients can notice, and it halves the generator's share of a
//! particle update, which is most of the optimiser's own cost.

use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// One particle's stream.
pub(crate) type Stream = Xoshiro256PlusPlus;

/// SplitMix64's output function (Steele, Lea & Flood 2014): a bijection on `u64` with full
/// avalanche.
#[inline]
pub(crate) fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The stream of particle `index` in a solve seeded with `seed`.
///
/// Distinct indices give distinct 64-bit keys (both mixing steps are bijections), which
/// `seed_from_u64` expands with SplitMix64 into a 256-bit Xoshiro state.
#[inline]
pub(crate) fn particle_stream(seed: u64, index: usize) -> Stream {
    Stream::seed_from_u64(splitmix64(seed ^ splitmix64(index as u64)))
}

const TWO_POW_M32: f64 = 1.0 / 4_294_967_296.0;

/// Two independent uniforms in `[0, 1)` with 32-bit resolution from one draw.
#[inline(always)]
pub(crate) fn uniform_pair(stream: &mut Stream) -> (f64, f64) {
    split_uniforms(stream.next_u64())
}

/// The two uniforms of one draw `u`: `r1` from the high half, `r2` from the low half.
///
/// Each half goes through `i32` (`h − 2³¹`, then `+ 2³¹` in `f64`, exact): packed
/// `i32 → f64` conversion exists in baseline SSE2, so the move loop vectorises, whereas
/// `u64 → f64` is a multi-instruction scalar sequence without AVX-512.
#[inline(always)]
pub(crate) fn split_uniforms(u: u64) -> (f64, f64) {
    let to_unit = |h: u32| (f64::from((h ^ 0x8000_0000) as i32) + 2_147_483_648.0) * TWO_POW_M32;
    (to_unit((u >> 32) as u32), to_unit(u as u32))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniforms_lie_in_the_half_open_unit_interval() {
        let mut s = particle_stream(7, 3);
        for _ in 0..10_000 {
            let (a, b) = uniform_pair(&mut s);
            assert!((0.0..1.0).contains(&a) && (0.0..1.0).contains(&b));
        }
    }

    #[test]
    fn streams_differ_between_particles_and_seeds() {
        let first = |seed, i| particle_stream(seed, i).next_u64();
        assert_ne!(first(1, 0), first(1, 1));
        assert_ne!(first(1, 0), first(2, 0));
        assert_eq!(first(5, 9), first(5, 9));
    }
}
