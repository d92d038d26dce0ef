//! Four of [`rng`](crate::rng)'s streams stepped side by side in AVX2 registers: the same
//! numbers as stepping each alone, in under half the instructions.
//!
//! Lane `k` of each 4 × 64-bit vector is stream `k` of a group of four. AVX2 has no 64-bit
//! rotate or multiply, so both are built from shifts and 32 × 32 → 64-bit products; uniforms are
//! made by placing a 32-bit half in the mantissa of a power of two and subtracting it, which is
//! exact (no conversion instruction). Every function here takes the [`V3`] token, which proves
//! that the processor has AVX2; the crate chooses the path at run time in
//! `swarm/kernel_simd.rs` and nowhere else.

use core::arch::x86_64::{__m256d, __m256i};

use pulp::{NullaryFnOnce, cast, u64x4, x86::V3};

use crate::rng::{self, GOLDEN_GAMMA, Stream};

/// A group of four streams: lane `k` of `s[w]` is word `w` of stream `k`'s state.
#[derive(Clone, Copy)]
pub(crate) struct Lanes {
    s: [u64x4; 4],
}

impl Lanes {
    /// The group `g`, side by side.
    #[inline(always)]
    pub(crate) fn load(simd: V3, g: &[Stream; 4]) -> Self {
        Self {
            s: transpose(simd, g.each_ref().map(|s| cast(s.state()))),
        }
    }

    /// Writes the group back, one stream per element of `g`.
    #[inline(always)]
    pub(crate) fn store(self, simd: V3, g: &mut [Stream; 4]) {
        for (stream, s) in g.iter_mut().zip(transpose(simd, self.s)) {
            *stream = Stream::from_state(cast(s));
        }
    }

    /// The streams of particles `first..first + 4` of a solve seeded with `seed`: the same
    /// states as [`particle_stream`](rng::particle_stream) gives each.
    #[inline(always)]
    pub(crate) fn seeded(simd: V3, seed: u64, first: usize) -> Self {
        let first = first as u64;
        let index = u64x4(
            first,
            first.wrapping_add(1),
            first.wrapping_add(2),
            first.wrapping_add(3),
        );
        let key = splitmix64(
            simd,
            simd.xor_u64x4(simd.splat_u64x4(seed), splitmix64(simd, index)),
        );
        // SplitMix64 the generator from `key`, as `particle_stream` expands it.
        // (`key + k·γ` modulo 2⁶⁴, `γ` added `k` times.)
        let gamma = simd.splat_u64x4(GOLDEN_GAMMA);
        let w0 = key;
        let w1 = simd.wrapping_add_u64x4(w0, gamma);
        let w2 = simd.wrapping_add_u64x4(w1, gamma);
        let w3 = simd.wrapping_add_u64x4(w2, gamma);
        // (Not `array::map`: it is not inlined, so its closure would be compiled without AVX2.)
        Self {
            s: [
                splitmix64(simd, w0),
                splitmix64(simd, w1),
                splitmix64(simd, w2),
                splitmix64(simd, w3),
            ],
        }
    }

    /// The next output of each stream, advancing them.
    #[inline(always)]
    pub(crate) fn next(&mut self, simd: V3) -> u64x4 {
        step(simd, &mut self.s)
    }

    /// Draws `d` numbers from each stream, four at a time: `f(j, rows)` receives row `k`
    /// = stream `k`'s draws `j..j + 4`, for `j = 0, 4, …` while `j + 4 ≤ d`. The rest are
    /// left to [`last`](Self::last).
    #[inline(always)]
    pub(crate) fn rows(&mut self, simd: V3, d: usize, mut f: impl FnMut(usize, [[u64; 4]; 4])) {
        for j in (0..d / 4).map(|b| 4 * b) {
            let steps = [
                self.next(simd),
                self.next(simd),
                self.next(simd),
                self.next(simd),
            ];
            f(j, transpose(simd, steps).map(cast));
        }
    }

    /// The draws [`rows`](Self::rows) leaves: `f(j, draws)` with stream `k`'s draw `j` in
    /// `draws[k]`, for `j` from `4·⌊d/4⌋` to `d − 1`.
    #[inline(always)]
    pub(crate) fn last(&mut self, simd: V3, d: usize, mut f: impl FnMut(usize, [u64; 4])) {
        for j in 4 * (d / 4)..d {
            f(j, cast(self.next(simd)));
        }
    }
}

/// [`rng::fill_rows`] four streams at a time, the streams left over one by one.
pub(crate) struct FillRows<'a> {
    pub(crate) simd: V3,
    pub(crate) streams: &'a mut [Stream],
    pub(crate) rows: &'a mut [u64],
}

impl NullaryFnOnce for FillRows<'_> {
    type Output = ();

    #[inline(always)]
    fn call(self) {
        let simd = self.simd;
        if self.streams.is_empty() || self.rows.len() < self.streams.len() {
            return; // nothing to draw (every particle warm-started, or zero-length rows)
        }
        let d = self.rows.len() / self.streams.len();
        let mut groups = self.streams.as_chunks_mut::<4>().0.iter_mut();
        let mut blocks = self.rows.chunks_exact_mut(4 * d);
        for (g, block) in (&mut groups).zip(&mut blocks) {
            let mut lanes = Lanes::load(simd, g);
            let mut rows = rows4(block, d);
            lanes.rows(simd, d, |j, u| {
                for (row, u) in rows.iter_mut().zip(u) {
                    row[j..j + 4].copy_from_slice(&u);
                }
            });
            lanes.last(simd, d, |j, u| {
                for (row, u) in rows.iter_mut().zip(u) {
                    row[j] = u;
                }
            });
            lanes.store(simd, g);
        }
        let done = 4 * (self.streams.len() / 4);
        rng::fill_rows(&mut self.streams[done..], blocks.into_remainder());
    }
}

/// [`rng::fill_pairs`] four streams at a time, the streams left over one by one. `r1` and `r2`
/// are separate arrays so that a group's two vectors are stored as they are, without shuffling
/// them into pairs.
pub(crate) struct FillPairs<'a> {
    pub(crate) simd: V3,
    pub(crate) streams: &'a mut [Stream],
    pub(crate) r1: &'a mut [f64],
    pub(crate) r2: &'a mut [f64],
}

impl NullaryFnOnce for FillPairs<'_> {
    type Output = ();

    #[inline(always)]
    fn call(self) {
        let simd = self.simd;
        let (groups, rest) = self.streams.as_chunks_mut::<4>();
        let (r1s, last1) = self.r1.as_chunks_mut::<4>();
        let (r2s, last2) = self.r2.as_chunks_mut::<4>();
        for (g, (r1, r2)) in groups.iter_mut().zip(r1s.iter_mut().zip(r2s)) {
            let mut lanes = Lanes::load(simd, g);
            let (a, b) = uniforms(simd, lanes.next(simd));
            (*r1, *r2) = (cast(a), cast(b));
            lanes.store(simd, g);
        }
        rng::fill_pairs(rest, last1, last2);
    }
}

/// The four rows of `block` (`4 × d` elements).
#[inline(always)]
pub(crate) fn rows4<T>(block: &mut [T], d: usize) -> [&mut [T]; 4] {
    let (r0, rest) = block.split_at_mut(d);
    let (r1, rest) = rest.split_at_mut(d);
    let (r2, r3) = rest.split_at_mut(d);
    [r0, r1, r2, &mut r3[..d]]
}

/// The double whose high 32 bits are those of `e` and whose low 32 bits are those of each
/// lane of `bits`: for `e = 2ᵏ` with `k ≥ 0` and a low half `h`, `2ᵏ + h·2ᵏ⁻⁵²`.
#[inline(always)]
pub(crate) fn with_exponent(simd: V3, bits: u64x4, e: f64) -> __m256d {
    let e: __m256i = cast(simd.splat_f64x4(e));
    // 0b1010_1010 takes the odd (high) 32-bit words from `e`.
    cast(simd.avx2._mm256_blend_epi32::<0b1010_1010>(cast(bits), e))
}

/// `2²⁰`: a 32-bit half `h` in its low mantissa bits reads as `2²⁰ + h·2⁻³²`.
pub(crate) const TWO_POW_20: f64 = 1_048_576.0;

/// [`split_uniforms`](rng::split_uniforms) of each lane, `(r1, r2)`: `(2²⁰ + h·2⁻³²) − 2²⁰`
/// is exactly `h·2⁻³²` (Sterbenz's lemma: the operands are within a factor of two).
#[inline(always)]
pub(crate) fn uniforms(simd: V3, u: u64x4) -> (__m256d, __m256d) {
    let avx = simd.avx;
    let offset: __m256d = cast(simd.splat_f64x4(TWO_POW_20));
    let high = with_exponent(simd, simd.shr_const_u64x4::<32>(u), TWO_POW_20);
    let low = with_exponent(simd, u, TWO_POW_20);
    (
        avx._mm256_sub_pd(high, offset),
        avx._mm256_sub_pd(low, offset),
    )
}

/// One Xoshiro256++ step of each lane of the state `s`: its output.
#[inline(always)]
fn step(simd: V3, s: &mut [u64x4; 4]) -> u64x4 {
    let [s0, s1, s2, s3] = s;
    let sum = simd.wrapping_add_u64x4(*s0, *s3);
    let result = simd.wrapping_add_u64x4(rotate_left::<23, 41>(simd, sum), *s0);
    let t = simd.shl_const_u64x4::<17>(*s1);
    *s2 = simd.xor_u64x4(*s2, *s0);
    *s3 = simd.xor_u64x4(*s3, *s1);
    *s1 = simd.xor_u64x4(*s1, *s2);
    *s0 = simd.xor_u64x4(*s0, *s3);
    *s2 = simd.xor_u64x4(*s2, t);
    *s3 = rotate_left::<45, 19>(simd, *s3);
    result
}

/// `(x << L) | (x >> R)`, `R = 64 − L`.
#[inline(always)]
fn rotate_left<const L: i32, const R: i32>(simd: V3, x: u64x4) -> u64x4 {
    simd.or_u64x4(simd.shl_const_u64x4::<L>(x), simd.shr_const_u64x4::<R>(x))
}

/// [`rng::splitmix64`] in each lane.
#[inline(always)]
fn splitmix64(simd: V3, z: u64x4) -> u64x4 {
    let z = simd.wrapping_add_u64x4(z, simd.splat_u64x4(GOLDEN_GAMMA));
    let z = mul(
        simd,
        simd.xor_u64x4(z, simd.shr_const_u64x4::<30>(z)),
        0xBF58_476D_1CE4_E5B9,
    );
    let z = mul(
        simd,
        simd.xor_u64x4(z, simd.shr_const_u64x4::<27>(z)),
        0x94D0_49BB_1331_11EB,
    );
    simd.xor_u64x4(z, simd.shr_const_u64x4::<31>(z))
}

/// `z · c` modulo 2⁶⁴ in each lane: `lo(z)·lo(c) + (hi(z)·lo(c) + lo(z)·hi(c)) · 2³²`.
#[inline(always)]
fn mul(simd: V3, z: u64x4, c: u64) -> u64x4 {
    let (lo, hi) = (simd.splat_u64x4(c & 0xFFFF_FFFF), simd.splat_u64x4(c >> 32));
    let cross = simd.wrapping_add_u64x4(
        product(simd, simd.shr_const_u64x4::<32>(z), lo),
        product(simd, z, hi),
    );
    simd.wrapping_add_u64x4(product(simd, z, lo), simd.shl_const_u64x4::<32>(cross))
}

/// The 64-bit products of the low 32 bits of each lane.
#[inline(always)]
fn product(simd: V3, a: u64x4, b: u64x4) -> u64x4 {
    cast(simd.avx2._mm256_mul_epu32(cast(a), cast(b)))
}

/// The 4 × 4 transpose: lane `k` of row `r` to lane `r` of row `k`.
#[inline(always)]
fn transpose(simd: V3, rows: [u64x4; 4]) -> [u64x4; 4] {
    let avx2 = simd.avx2;
    let [a, b, c, d]: [__m256i; 4] = rows.map(cast);
    let (ab_even, ab_odd) = (
        avx2._mm256_unpacklo_epi64(a, b),
        avx2._mm256_unpackhi_epi64(a, b),
    );
    let (cd_even, cd_odd) = (
        avx2._mm256_unpacklo_epi64(c, d),
        avx2._mm256_unpackhi_epi64(c, d),
    );
    [
        avx2._mm256_permute2x128_si256::<0x20>(ab_even, cd_even),
        avx2._mm256_permute2x128_si256::<0x20>(ab_odd, cd_odd),
        avx2._mm256_permute2x128_si256::<0x31>(ab_even, cd_even),
        avx2._mm256_permute2x128_si256::<0x31>(ab_odd, cd_odd),
    ]
    .map(cast)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{particle_stream, split_uniforms, uniform_pair};

    /// The lanes seed, step, fill rows and pairs and make uniforms exactly as the scalar
    /// streams do (on a processor without AVX2 there is nothing to compare).
    #[test]
    fn lanes_are_the_scalar_generator() {
        let Some(simd) = V3::try_new() else {
            return;
        };
        for (seed, first) in [(0, 0), (3, 17), (u64::MAX, usize::MAX - 3)] {
            let mut alone: [Stream; 4] = std::array::from_fn(|k| particle_stream(seed, first + k));
            let mut lanes = simd.vectorize(|| Lanes::seeded(simd, seed, first));
            for _ in 0..200 {
                let got: [u64; 4] = cast(simd.vectorize(|| lanes.next(simd)));
                assert_eq!(got, alone.each_mut().map(|s| s.next_u64()));
            }
            let mut stored = alone.clone();
            lanes.store(simd, &mut stored);
            assert_eq!(stored, alone);
        }
        // 7 streams: one group of four side by side, three one by one; rows of 30 (seven
        // blocks of four and two left over); three rounds of pairs.
        let streams: Vec<Stream> = (0..7).map(|i| particle_stream(13, i)).collect();
        let (mut together, mut alone) = (streams.clone(), streams);
        let mut rows = vec![0; 7 * 30];
        simd.vectorize(FillRows {
            simd,
            streams: &mut together,
            rows: &mut rows,
        });
        for (stream, row) in alone.iter_mut().zip(rows.chunks_exact(30)) {
            assert!(row.iter().all(|&u| u == stream.next_u64()));
        }
        let (mut r1, mut r2) = ([0.0; 7], [0.0; 7]);
        for _ in 0..3 {
            simd.vectorize(FillPairs {
                simd,
                streams: &mut together,
                r1: &mut r1,
                r2: &mut r2,
            });
            for (stream, pair) in alone.iter_mut().zip(r1.iter().zip(&r2)) {
                let (a, b) = uniform_pair(stream);
                assert_eq!(
                    (pair.0.to_bits(), pair.1.to_bits()),
                    (a.to_bits(), b.to_bits())
                );
            }
        }
        assert_eq!(together, alone);
        // The extremes of both halves.
        let u = [0, u64::MAX, 0xFFFF_FFFF, 0xFFFF_FFFF_0000_0000];
        let (a, b) = simd.vectorize(|| uniforms(simd, cast(u)));
        let (a, b): ([f64; 4], [f64; 4]) = (cast(a), cast(b));
        for ((a, b), u) in a.into_iter().zip(b).zip(u) {
            let (r1, r2) = split_uniforms(u);
            assert_eq!((a.to_bits(), b.to_bits()), (r1.to_bits(), r2.to_bits()));
        }
    }
}
