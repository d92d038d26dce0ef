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

/// One particle's stream: a Xoshiro256++ state.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Stream {
    s: [u64; 4],
}

impl Stream {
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

const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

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
/// `streams[i]`: the same numbers as drawing them stream by stream. Where the processor has
/// AVX2, four streams step side by side in 4-wide integer vectors, in under half the
/// instructions (with AVX-512VL's operations where there are, [`LaneOps`]).
pub(crate) fn fill_rows(streams: &mut [Stream], rows: &mut [u64]) {
    if streams.is_empty() || rows.len() < streams.len() {
        return; // nothing to draw (every particle warm-started, or zero-length rows)
    }
    let d = rows.len() / streams.len();
    let op = FillRows { streams, rows, d };
    #[cfg(target_arch = "x86_64")]
    let op = match with_widest_lanes(op) {
        Ok(()) => return,
        Err(op) => op,
    };
    fill_rows_one_by_one(op.streams, op.rows, d);
}

fn fill_rows_one_by_one(streams: &mut [Stream], rows: &mut [u64], d: usize) {
    for (stream, row) in streams.iter_mut().zip(rows.chunks_exact_mut(d)) {
        row.iter_mut().for_each(|u| *u = stream.next_u64());
    }
}

/// `(r1[i], r2[i])`, the next [`uniform_pair`] of `streams[i]` (the `r1`, `r2` of a round of
/// moves with `r` per particle); four streams side by side where the processor has AVX2, with
/// AVX-512VL's generator operations where there are.
pub(crate) fn fill_pairs(streams: &mut [Stream], r1: &mut [f64], r2: &mut [f64]) {
    let op = FillPairs { streams, r1, r2 };
    #[cfg(target_arch = "x86_64")]
    let op = match with_widest_lanes(op) {
        Ok(()) => return,
        Err(op) => op,
    };
    fill_pairs_one_by_one(op.streams, op.r1, op.r2);
}

fn fill_pairs_one_by_one(streams: &mut [Stream], r1: &mut [f64], r2: &mut [f64]) {
    for (stream, (r1, r2)) in streams.iter_mut().zip(r1.iter_mut().zip(r2)) {
        (*r1, *r2) = uniform_pair(stream);
    }
}

/// [`fill_pairs`] four streams at a time. `r1` and `r2` are separate arrays so that a group's
/// two vectors are stored as they are, without shuffling them into pairs (and without two
/// adjacent 256-bit stores, which LLVM merges into one 512-bit store when compiling for
/// AVX-512: that slowed the whole solve).
struct FillPairs<'a> {
    streams: &'a mut [Stream],
    r1: &'a mut [f64],
    r2: &'a mut [f64],
}

#[cfg(target_arch = "x86_64")]
impl LanesOp for FillPairs<'_> {
    type Output = ();

    #[inline(always)]
    fn run<L: LaneOps>(self, simd: L) {
        let (groups, rest) = self.streams.as_chunks_mut::<4>();
        let (r1s, last1) = self.r1.as_chunks_mut::<4>();
        let (r2s, last2) = self.r2.as_chunks_mut::<4>();
        for (g, (r1, r2)) in groups.iter_mut().zip(r1s.iter_mut().zip(r2s)) {
            let mut lanes = Lanes::load(simd, g);
            let (a, b) = uniforms(simd.v3(), lanes.next(simd));
            (*r1, *r2) = (pulp::cast(a), pulp::cast(b));
            lanes.store(simd, g);
        }
        fill_pairs_one_by_one(rest, last1, last2);
    }
}

/// [`fill_rows`] four streams at a time: lane `k` of each vector is stream `k` of a group of
/// four.
struct FillRows<'a> {
    streams: &'a mut [Stream],
    rows: &'a mut [u64],
    d: usize,
}

#[cfg(target_arch = "x86_64")]
impl LanesOp for FillRows<'_> {
    type Output = ();

    #[inline(always)]
    fn run<L: LaneOps>(self, simd: L) {
        let d = self.d;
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
        let rest = &mut self.streams[done..];
        fill_rows_one_by_one(rest, blocks.into_remainder(), d);
    }
}

/// An operation on groups of four streams side by side, for [`with_widest_lanes`]: `run` is
/// compiled for the instructions of `L`.
#[cfg(target_arch = "x86_64")]
pub(crate) trait LanesOp {
    type Output;
    fn run<L: LaneOps>(self, lanes: L) -> Self::Output;
}

/// Runs `op` with the widest generator lanes the processor has (AVX-512VL's operations on
/// 256-bit registers, else AVX2's); `op` back, not run, on a processor without AVX2.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) fn with_widest_lanes<O: LanesOp>(op: O) -> Result<O::Output, O> {
    if let Some(simd) = pulp::x86::V4::try_new() {
        return Ok(pulp::Simd::vectorize(simd, InLanes(op, simd)));
    }
    if let Some(simd) = pulp::x86::V3::try_new() {
        return Ok(pulp::Simd::vectorize(simd, InLanes(op, simd)));
    }
    Err(op)
}

/// A [`LanesOp`] with its lanes, as pulp's operation.
#[cfg(target_arch = "x86_64")]
pub(crate) struct InLanes<O, L>(pub(crate) O, pub(crate) L);

#[cfg(target_arch = "x86_64")]
impl<O: LanesOp, L: LaneOps> pulp::WithSimd for InLanes<O, L> {
    type Output = O::Output;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> O::Output {
        self.0.run(self.1)
    }
}

/// The four rows of `block` (`4 × d` elements).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) fn rows4<T>(block: &mut [T], d: usize) -> [&mut [T]; 4] {
    let (r0, rest) = block.split_at_mut(d);
    let (r1, rest) = rest.split_at_mut(d);
    let (r2, r3) = rest.split_at_mut(d);
    [r0, r1, r2, &mut r3[..d]]
}

#[cfg(target_arch = "x86_64")]
pub(crate) use lanes::{LaneOps, Lanes, TWO_POW_20, uniforms, with_exponent};

/// Four streams stepped side by side in AVX2 registers.
#[cfg(target_arch = "x86_64")]
mod lanes {
    use core::arch::x86_64::{__m256d, __m256i};

    use pulp::{cast, u64x4, x86::V3, x86::V4};

    use super::{GOLDEN_GAMMA, Stream};

    /// A group of four streams: lane `k` of `s[w]` is word `w` of stream `k`'s state.
    #[derive(Clone, Copy)]
    pub(crate) struct Lanes {
        s: [u64x4; 4],
    }

    impl Lanes {
        /// The group `g`, side by side.
        #[inline(always)]
        pub(crate) fn load(simd: impl LaneOps, g: &[Stream; 4]) -> Self {
            let simd = simd.v3();
            Self {
                s: transpose(simd, g.each_ref().map(|s| cast(s.s))),
            }
        }

        /// Writes the group back, one stream per element of `g`.
        #[inline(always)]
        pub(crate) fn store(self, simd: impl LaneOps, g: &mut [Stream; 4]) {
            let simd = simd.v3();
            for (stream, s) in g.iter_mut().zip(transpose(simd, self.s)) {
                stream.s = cast(s);
            }
        }

        /// The streams of particles `first..first + 4` of a solve seeded with `seed`: the same
        /// states as [`particle_stream`](super::particle_stream) gives each.
        #[inline(always)]
        pub(crate) fn seeded<L: LaneOps>(ops: L, seed: u64, first: usize) -> Self {
            let simd = ops.v3();
            let first = first as u64;
            let index = u64x4(
                first,
                first.wrapping_add(1),
                first.wrapping_add(2),
                first.wrapping_add(3),
            );
            let key = splitmix64(
                ops,
                simd.xor_u64x4(simd.splat_u64x4(seed), splitmix64(ops, index)),
            );
            // SplitMix64 the generator from `key`, as `particle_stream` expands it.
            // (`key + k·γ` modulo 2⁶⁴, `γ` added `k` times.)
            let gamma = simd.splat_u64x4(GOLDEN_GAMMA);
            let w0 = key;
            let w1 = simd.wrapping_add_u64x4(w0, gamma);
            let w2 = simd.wrapping_add_u64x4(w1, gamma);
            let w3 = simd.wrapping_add_u64x4(w2, gamma);
            Self {
                s: [
                    splitmix64(ops, w0),
                    splitmix64(ops, w1),
                    splitmix64(ops, w2),
                    splitmix64(ops, w3),
                ],
            }
        }

        /// The next output of each stream, advancing them.
        #[inline(always)]
        pub(crate) fn next(&mut self, ops: impl LaneOps) -> u64x4 {
            ops.step(&mut self.s)
        }

        /// Draws `d` numbers from each stream, four at a time: `f(j, rows)` receives row `k`
        /// = stream `k`'s draws `j..j + 4`, for `j = 0, 4, …` while `j + 4 ≤ d`. The rest are
        /// left to [`last`](Self::last).
        #[inline(always)]
        pub(crate) fn rows<L: LaneOps>(
            &mut self,
            ops: L,
            d: usize,
            mut f: impl FnMut(usize, [[u64; 4]; 4]),
        ) {
            for j in (0..d / 4).map(|b| 4 * b) {
                let steps = [
                    self.next(ops),
                    self.next(ops),
                    self.next(ops),
                    self.next(ops),
                ];
                f(j, transpose(ops.v3(), steps).map(cast));
            }
        }

        /// The draws [`rows`](Self::rows) leaves: `f(j, draws)` with stream `k`'s draw `j` in
        /// `draws[k]`, for `j` from `4·⌊d/4⌋` to `d − 1`.
        #[inline(always)]
        pub(crate) fn last(
            &mut self,
            ops: impl LaneOps,
            d: usize,
            mut f: impl FnMut(usize, [u64; 4]),
        ) {
            for j in 4 * (d / 4)..d {
                f(j, cast(self.next(ops)));
            }
        }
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

    /// [`split_uniforms`](super::split_uniforms) of each lane, `(r1, r2)`: `(2²⁰ + h·2⁻³²) − 2²⁰`
    /// is exactly `h·2⁻³²` (Sterbenz's lemma: the operands are within a factor of two), without
    /// a conversion instruction.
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

    /// `(x << L) | (x >> R)`, `R = 64 − L` (AVX2 has no 64-bit rotate).
    #[inline(always)]
    fn rotate_left<const L: i32, const R: i32>(simd: V3, x: u64x4) -> u64x4 {
        simd.or_u64x4(simd.shl_const_u64x4::<L>(x), simd.shr_const_u64x4::<R>(x))
    }

    /// [`super::splitmix64`] in each lane.
    #[inline(always)]
    fn splitmix64(ops: impl LaneOps, z: u64x4) -> u64x4 {
        let simd = ops.v3();
        let z = simd.wrapping_add_u64x4(z, simd.splat_u64x4(GOLDEN_GAMMA));
        let z = ops.mul(
            simd.xor_u64x4(z, simd.shr_const_u64x4::<30>(z)),
            0xBF58_476D_1CE4_E5B9,
        );
        let z = ops.mul(
            simd.xor_u64x4(z, simd.shr_const_u64x4::<27>(z)),
            0x94D0_49BB_1331_11EB,
        );
        simd.xor_u64x4(z, simd.shr_const_u64x4::<31>(z))
    }

    /// The integer operations of the generator lanes: in AVX2 ([`V3`]), or on a processor with
    /// AVX-512 ([`V4`]) with its rotate, three-way xor and 64-bit multiply on the same 256-bit
    /// registers (a Xoshiro256++ step in 9 operations instead of 16). The same bits either way.
    /// (Only 256-bit registers: 512-bit arithmetic slowed a latency-bound objective running
    /// between the optimiser's rounds by 9 %, see docs/benchmarks.md.)
    pub(crate) trait LaneOps: pulp::Simd + Copy {
        /// The AVX2 operations, for everything else.
        fn v3(self) -> V3;
        /// One Xoshiro256++ step of each lane of the state `s`: its output.
        fn step(self, s: &mut [u64x4; 4]) -> u64x4;
        /// `z · c` modulo 2⁶⁴ in each lane.
        fn mul(self, z: u64x4, c: u64) -> u64x4;
    }

    impl LaneOps for V3 {
        #[inline(always)]
        fn v3(self) -> V3 {
            self
        }

        #[inline(always)]
        fn step(self, s: &mut [u64x4; 4]) -> u64x4 {
            let simd = self;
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

        /// From 32 × 32 → 64-bit products (AVX2 has no 64-bit multiply):
        /// `lo(z)·lo(c) + (hi(z)·lo(c) + lo(z)·hi(c)) · 2³²`.
        #[inline(always)]
        fn mul(self, z: u64x4, c: u64) -> u64x4 {
            let simd = self;
            let (lo, hi) = (simd.splat_u64x4(c & 0xFFFF_FFFF), simd.splat_u64x4(c >> 32));
            let cross = simd.wrapping_add_u64x4(
                product(simd, simd.shr_const_u64x4::<32>(z), lo),
                product(simd, z, hi),
            );
            simd.wrapping_add_u64x4(product(simd, z, lo), simd.shl_const_u64x4::<32>(cross))
        }
    }

    impl LaneOps for V4 {
        #[inline(always)]
        fn v3(self) -> V3 {
            *self
        }

        #[inline(always)]
        fn step(self, s: &mut [u64x4; 4]) -> u64x4 {
            let (f, add) = (self.avx512f, |a, b| self.wrapping_add_u64x4(a, b));
            let [s0, s1, s2, s3]: [__m256i; 4] = s.map(cast);
            let sum: __m256i = cast(add(cast(s0), cast(s3)));
            let result = add(cast(f._mm256_rol_epi64::<23>(sum)), cast(s0));
            let t = self.avx2._mm256_slli_epi64::<17>(s1);
            // 0x96 is the three-way xor `a ^ b ^ c`. The AVX2 step's
            // `s2 ^= s0; s3 ^= s1; s1 ^= s2; s0 ^= s3; s2 ^= t; s3 = rotl(s3, 45)`:
            let n1 = f._mm256_ternarylogic_epi64::<0x96>(s1, s2, s0);
            let n0 = f._mm256_ternarylogic_epi64::<0x96>(s0, s3, s1);
            let n2 = f._mm256_ternarylogic_epi64::<0x96>(s2, s0, t);
            let n3 = f._mm256_rol_epi64::<45>(self.avx2._mm256_xor_si256(s3, s1));
            *s = [n0, n1, n2, n3].map(cast);
            result
        }

        #[inline(always)]
        fn mul(self, z: u64x4, c: u64) -> u64x4 {
            let c: __m256i = cast(self.splat_u64x4(c));
            cast(self.avx512dq._mm256_mullo_epi64(cast(z), c))
        }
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
    fn rows_hold_each_streams_own_numbers() {
        // 7 streams: one group of four side by side, three one by one.
        let streams: Vec<Stream> = (0..7).map(|i| particle_stream(11, i)).collect();
        let (mut together, mut alone) = (streams.clone(), streams);
        let mut rows = vec![0; 7 * 30];
        fill_rows(&mut together, &mut rows);
        for (stream, row) in alone.iter_mut().zip(rows.chunks_exact(30)) {
            for &u in row {
                assert_eq!(u, stream.next_u64());
            }
        }
        assert_eq!(together, alone);
    }

    #[test]
    fn pairs_are_each_streams_own_uniform_pairs() {
        // 7 streams: one group of four side by side, three one by one; three rounds.
        let streams: Vec<Stream> = (0..7).map(|i| particle_stream(12, i)).collect();
        let (mut together, mut alone) = (streams.clone(), streams);
        let (mut r1s, mut r2s) = ([0.0; 7], [0.0; 7]);
        for _ in 0..3 {
            fill_pairs(&mut together, &mut r1s, &mut r2s);
            for (stream, pair) in alone.iter_mut().zip(r1s.iter().zip(&r2s)) {
                let (r1, r2) = uniform_pair(stream);
                assert_eq!(
                    (pair.0.to_bits(), pair.1.to_bits()),
                    (r1.to_bits(), r2.to_bits())
                );
            }
        }
        assert_eq!(together, alone);
        // The extremes of both halves.
        #[cfg(target_arch = "x86_64")]
        if let Some(simd) = pulp::x86::V3::try_new() {
            let u = [0, u64::MAX, 0xFFFF_FFFF, 0xFFFF_FFFF_0000_0000];
            let (a, b) = simd.vectorize(|| lanes::uniforms(simd, pulp::cast(u)));
            let (a, b): ([f64; 4], [f64; 4]) = (pulp::cast(a), pulp::cast(b));
            for ((a, b), u) in a.into_iter().zip(b).zip(u) {
                let (r1, r2) = split_uniforms(u);
                assert_eq!((a.to_bits(), b.to_bits()), (r1.to_bits(), r2.to_bits()));
            }
        }
    }

    /// Both lane implementations (AVX2, and AVX-512VL where the processor has it) seed,
    /// step and fill rows exactly as the scalar streams do.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn both_lane_implementations_are_the_scalar_generator() {
        fn check<L: LaneOps>(ops: L) {
            for (seed, first) in [(0, 0), (3, 17), (u64::MAX, usize::MAX - 3)] {
                let mut alone: [Stream; 4] =
                    std::array::from_fn(|k| particle_stream(seed, first + k));
                let mut lanes = ops.vectorize(|| Lanes::seeded(ops, seed, first));
                for _ in 0..200 {
                    let got: [u64; 4] = pulp::cast(ops.vectorize(|| lanes.next(ops)));
                    assert_eq!(got, alone.each_mut().map(|s| s.next_u64()));
                }
                let mut stored = alone.clone();
                lanes.store(ops, &mut stored);
                assert_eq!(stored, alone);
            }
            let streams: Vec<Stream> = (0..7).map(|i| particle_stream(13, i)).collect();
            let (mut together, mut alone) = (streams.clone(), streams);
            let mut rows = vec![0; 7 * 30];
            let op = FillRows {
                streams: &mut together,
                rows: &mut rows,
                d: 30,
            };
            ops.vectorize(InLanes(op, ops));
            for (stream, row) in alone.iter_mut().zip(rows.chunks_exact(30)) {
                assert!(row.iter().all(|&u| u == stream.next_u64()));
            }
            assert_eq!(together, alone);
        }
        if let Some(simd) = pulp::x86::V3::try_new() {
            check(simd);
        }
        if let Some(simd) = pulp::x86::V4::try_new() {
            check(simd);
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
