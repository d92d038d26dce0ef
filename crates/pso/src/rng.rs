//! Per-particle random streams: the reason results do not depend on thread count.
//!
//! Particle `i` of a solve with seed `s` draws every random number it ever needs (its initial
//! position and velocity, and `r1`, `r2` of (34) in every move) from its own Xoshiro256++ stream
//! (Blackman & Vigna 2021), seeded by SplitMix64 from `(s, i)`. No stream is shared, so the order
//! in which threads run particles cannot change any number.
//!
//! The generator is written out here (it is eight lines) rather than taken from `rand_xoshiro`,
//! because the streams are part of this crate's contract (bit reproducibility across dependency
//! updates), and a generator the compiler sees whole inlines into the move and draw loops.
//! A test checks the streams against `rand_xoshiro`'s, bit for bit.
//!
//! The `u64 → [0, 1)` conversion is done here too, and one `u64` yields two uniforms: `r1` from
//! the high 32 bits, `r2` from the low 32 bits (Xoshiro256++'s low bits are full quality, unlike
//! Xoshiro256+). A resolution of 2⁻³² is far finer than anything PSO's coefficients can notice,
//! and it halves the generator's share of a particle update.
//!
//! This is the portable generator; `rng_simd.rs` steps four streams side by side in AVX2
//! registers, with the same numbers.

/// One particle's stream: a Xoshiro256++ state.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Stream {
    s: [u64; 4],
}

impl Stream {
    /// The stream in state `s` (for the generator lanes, which step four at once).
    #[inline(always)]
    pub(crate) fn from_state(s: [u64; 4]) -> Self {
        Self { s }
    }

    /// The current state.
    #[inline(always)]
    pub(crate) fn state(&self) -> [u64; 4] {
        self.s
    }

    /// The next output, advancing the state.
    #[inline(always)]
    pub(crate) fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }
}

pub(crate) const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's output function (Steele, Lea & Flood 2014): a bijection on `u64` with full
/// avalanche.
#[inline]
pub(crate) fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(GOLDEN_GAMMA);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The stream of particle `index` in a solve seeded with `seed`.
///
/// Distinct indices give distinct 64-bit keys (both mixing steps are bijections); the key is
/// expanded into the 256-bit state by four steps of the SplitMix64 generator, the seeding its
/// authors recommend (and `rand_xoshiro`'s `seed_from_u64`).
#[inline]
pub(crate) fn particle_stream(seed: u64, index: usize) -> Stream {
    let key = splitmix64(seed ^ splitmix64(index as u64));
    // SplitMix64 the generator: state += γ, output mix(state); `splitmix64` adds γ itself.
    let word = |k: u64| splitmix64(key.wrapping_add(k.wrapping_mul(GOLDEN_GAMMA)));
    Stream {
        s: [word(0), word(1), word(2), word(3)],
    }
}

/// Fills row `i` of `rows` (`rows.len() / streams.len()` numbers each) with the next outputs of
/// `streams[i]`.
pub(crate) fn fill_rows(streams: &mut [Stream], rows: &mut [u64]) {
    if streams.is_empty() || rows.len() < streams.len() {
        return; // nothing to draw (every particle warm-started, or zero-length rows)
    }
    let d = rows.len() / streams.len();
    for (stream, row) in streams.iter_mut().zip(rows.chunks_exact_mut(d)) {
        row.iter_mut().for_each(|u| *u = stream.next_u64());
    }
}

/// `(r1[i], r2[i])`, the next [`uniform_pair`] of `streams[i]`: the `r1`, `r2` of a round of
/// moves with `r` per particle.
pub(crate) fn fill_pairs(streams: &mut [Stream], r1: &mut [f64], r2: &mut [f64]) {
    for (stream, (r1, r2)) in streams.iter_mut().zip(r1.iter_mut().zip(r2)) {
        (*r1, *r2) = uniform_pair(stream);
    }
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
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn streams_are_rand_xoshiro_seeded_from_the_particle_key() {
        for seed in [0, 1, 42, u64::MAX, 0x0123_4567_89AB_CDEF] {
            for index in [0, 1, 2, 49, 1000, usize::MAX] {
                let key = splitmix64(seed ^ splitmix64(index as u64));
                let mut reference = Xoshiro256PlusPlus::seed_from_u64(key);
                let mut ours = particle_stream(seed, index);
                for _ in 0..1000 {
                    assert_eq!(ours.next_u64(), reference.next_u64());
                }
            }
        }
    }

    #[test]
    fn uniforms_lie_in_the_half_open_unit_interval() {
        let mut s = particle_stream(7, 3);
        for _ in 0..10_000 {
            let (a, b) = uniform_pair(&mut s);
            assert!((0.0..1.0).contains(&a) && (0.0..1.0).contains(&b));
        }
        assert_eq!(split_uniforms(0), (0.0, 0.0));
        let top = split_uniforms(u64::MAX);
        assert!(top.0 < 1.0 && top.1 < 1.0 && top.0 > 1.0 - 1e-9);
    }

    #[test]
    fn streams_differ_between_particles_and_seeds() {
        let first = |seed, i| particle_stream(seed, i).next_u64();
        assert_ne!(first(1, 0), first(1, 1));
        assert_ne!(first(1, 0), first(2, 0));
        assert_eq!(first(5, 9), first(5, 9));
    }
}
