//! The swarm's target-specific paths, behind five functions: a round's draws ([`fill_rows`],
//! [`fill_pairs`]), the initial swarm ([`draw_initial`]), a round's moves ([`move_rows`]) and
//! the `Gbest` scan ([`first_minimum_below`]).
//!
//! Where the processor has AVX2 (chosen at run time: the only place in the crate that asks),
//! these run four streams side by side in integer vectors (`rng_simd.rs`) and the moves
//! compiled for AVX2, twice the dimensions per instruction of baseline SSE2; elsewhere they
//! run `kernel.rs` and `rng.rs` as they are. The contract: every path gives the same bits, so
//! results depend neither on the processor nor on the thread count (no fused multiply-add is
//! ever formed, and the vector uniforms are exact). The test below checks it.

#[cfg(target_arch = "x86_64")]
use pulp::{NullaryFnOnce, x86::V3};

use super::bounds::Bounds;
#[cfg(target_arch = "x86_64")]
use super::bounds::{Limits, PerDim, Same};
use super::kernel::{self, MoveRows};
use crate::rng::{self, Stream, particle_stream};
#[cfg(target_arch = "x86_64")]
use crate::rng_simd::{FillPairs, FillRows, Lanes, TWO_POW_20, rows4, uniforms, with_exponent};

/// [`rng::fill_rows`]: row `i` of `rows` from `streams[i]`.
pub(crate) fn fill_rows(streams: &mut [Stream], rows: &mut [u64]) {
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = V3::try_new() {
        return simd.vectorize(FillRows {
            simd,
            streams,
            rows,
        });
    }
    rng::fill_rows(streams, rows);
}

/// [`rng::fill_pairs`]: `(r1[i], r2[i])` from `streams[i]`.
pub(crate) fn fill_pairs(streams: &mut [Stream], r1: &mut [f64], r2: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = V3::try_new() {
        return simd.vectorize(FillPairs {
            simd,
            streams,
            r1,
            r2,
        });
    }
    rng::fill_pairs(streams, r1, r2);
}

/// Algorithm 2 line 2 for particles `first..first + streams.len()`, none of them warm-started
/// (rows `x`, `v` of theirs): the same numbers as [`kernel::start_particle`] for each.
///
/// With AVX2, whole groups of four particles have their streams seeded side by side, and each
/// four draws of four particles are transposed into four rows of four dimensions; the rest are
/// drawn one by one, outside the vector context.
pub(crate) fn draw_initial(
    x: &mut [f64],
    v: &mut [f64],
    streams: &mut [Stream],
    bounds: &Bounds,
    seed: u64,
    first: usize,
) {
    let d = bounds.lower.len();
    #[cfg(target_arch = "x86_64")]
    let done = match V3::try_new() {
        Some(simd) => {
            let groups = 4 * (streams.len() / 4);
            simd.vectorize(DrawRows {
                simd,
                x: &mut x[..groups * d],
                v: &mut v[..groups * d],
                streams: &mut streams[..groups],
                bounds,
                seed,
                first,
            });
            groups
        }
        None => 0,
    };
    #[cfg(not(target_arch = "x86_64"))]
    let done = 0;
    let rows = x[done * d..].chunks_exact_mut(d);
    let rows = rows.zip(v[done * d..].chunks_exact_mut(d));
    for (i, ((x, v), stream)) in rows.zip(&mut streams[done..]).enumerate() {
        *stream = particle_stream(seed, first + done + i);
        kernel::initial_draw(x, v, bounds, stream);
    }
}

/// [`MoveRows::run`], compiled for AVX2 where the processor has it.
#[inline(always)]
pub(crate) fn move_rows(rows: MoveRows<'_>) {
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = V3::try_new() {
        return simd.vectorize(Moves(rows));
    }
    rows.run();
}

/// [`kernel::first_minimum_below`], its four scans in one AVX2 register where there is one.
#[inline]
pub(crate) fn first_minimum_below(costs: &[f64], bound: f64) -> Option<(usize, f64)> {
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = V3::try_new() {
        let scans = |chunks: &[[f64; 4]], bound| {
            simd.vectorize(FourScans {
                simd,
                chunks,
                bound,
            })
        };
        return kernel::first_minimum_below(costs, bound, scans);
    }
    kernel::first_minimum_below(costs, bound, kernel::four_scans)
}

/// [`MoveRows`] as an operation for the vector context.
#[cfg(target_arch = "x86_64")]
struct Moves<'a>(MoveRows<'a>);

#[cfg(target_arch = "x86_64")]
impl NullaryFnOnce for Moves<'_> {
    type Output = ();

    #[inline(always)]
    fn call(self) {
        self.0.run();
    }
}

/// The groups of four of [`draw_initial`].
#[cfg(target_arch = "x86_64")]
struct DrawRows<'a> {
    simd: V3,
    x: &'a mut [f64],
    v: &'a mut [f64],
    streams: &'a mut [Stream],
    bounds: &'a Bounds,
    seed: u64,
    first: usize,
}

#[cfg(target_arch = "x86_64")]
impl NullaryFnOnce for DrawRows<'_> {
    type Output = ();

    #[inline(always)]
    fn call(self) {
        let bounds = self.bounds;
        match bounds.same {
            Some(limit) => self.draw(Same(limit)),
            None => self.draw(PerDim::of(bounds)),
        }
    }
}

#[cfg(target_arch = "x86_64")]
impl DrawRows<'_> {
    #[inline(always)]
    fn draw(self, limits: impl Limits) {
        let (simd, d) = (self.simd, self.bounds.lower.len());
        let mut groups = self.streams.as_chunks_mut::<4>().0.iter_mut();
        let mut xs = self.x.chunks_exact_mut(4 * d);
        let mut vs = self.v.chunks_exact_mut(4 * d);
        for (g, (group, (x, v))) in (&mut groups).zip((&mut xs).zip(&mut vs)).enumerate() {
            let mut lanes = Lanes::seeded(simd, self.seed, self.first + 4 * g);
            let (mut x, mut v) = (rows4(x, d), rows4(v, d));
            lanes.rows(simd, d, |j, draws| {
                let l = limits.range(j..j + 4);
                for ((x, v), u) in x.iter_mut().zip(&mut v).zip(draws) {
                    place4(simd, &mut x[j..j + 4], &mut v[j..j + 4], l, u);
                }
            });
            lanes.last(simd, d, |j, draws| {
                let l = limits.range(j..j + 1);
                for ((x, v), u) in x.iter_mut().zip(&mut v).zip(draws) {
                    kernel::place(&mut x[j..=j], &mut v[j..=j], l, &[u]);
                }
            });
            lanes.store(simd, group);
        }
    }
}

/// [`kernel::place`] on four dimensions at once: the same numbers, lane by lane.
///
/// The uniforms are made without a conversion instruction: a 32-bit half `h` placed in the
/// low mantissa bits of `2²⁰` reads as `2²⁰ + h·2⁻³²`, and subtracting `2²⁰` leaves exactly
/// `a = h·2⁻³²`, which is what [`rng::split_uniforms`] gives; in `2²¹` it reads as `2²¹ + 2c`,
/// and subtracting `2²¹ + 1` leaves exactly `2c − 1` (both subtractions are exact by Sterbenz's
/// lemma: the operands are within a factor of two).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn place4(simd: V3, x: &mut [f64], v: &mut [f64], limits: impl Limits, draws: [u64; 4]) {
    use core::arch::x86_64::__m256d;
    use pulp::{cast, f64x4};
    let avx = simd.avx;
    let [l0, l1, l2, l3] = [limits.at(0), limits.at(1), limits.at(2), limits.at(3)];
    let lo: __m256d = cast(f64x4(l0.lo, l1.lo, l2.lo, l3.lo));
    let hi: __m256d = cast(f64x4(l0.hi, l1.hi, l2.hi, l3.hi));
    let width: __m256d = cast(f64x4(l0.width, l1.width, l2.width, l3.width));
    let vmax: __m256d = cast(f64x4(l0.vmax, l1.vmax, l2.vmax, l3.vmax));
    let splat = |x: f64| -> __m256d { cast(simd.splat_f64x4(x)) };
    let draws: pulp::u64x4 = cast(draws);
    let a = uniforms(simd, draws).0;
    let two_c = with_exponent(simd, draws, 2.0 * TWO_POW_20);
    let two_c_minus_one = avx._mm256_sub_pd(two_c, splat(2.0 * TWO_POW_20 + 1.0));
    // `clamp(lo + width·a, lo, hi)`. `lo + width·a` is never below `lo` (`width·a ≥ 0`; and
    // for `lo = −0` the sum is `+0`, which the clamp keeps too), so only `hi` can clamp it:
    // `min(hi, ·)` with the bound first is exactly `if · > hi { hi } else { · }`, signed zeros
    // included.
    let at = avx._mm256_add_pd(lo, avx._mm256_mul_pd(width, a));
    let xs: f64x4 = cast(avx._mm256_min_pd(hi, at));
    let vs: f64x4 = cast(avx._mm256_mul_pd(vmax, two_c_minus_one));
    x[..4].copy_from_slice(&cast::<_, [f64; 4]>(xs));
    v[..4].copy_from_slice(&cast::<_, [f64; 4]>(vs));
}

/// [`kernel::four_scans`] in one register: one compare and two selects per four costs.
#[cfg(target_arch = "x86_64")]
struct FourScans<'a> {
    simd: V3,
    chunks: &'a [[f64; 4]],
    bound: f64,
}

#[cfg(target_arch = "x86_64")]
impl NullaryFnOnce for FourScans<'_> {
    type Output = ([f64; 4], [u64; 4]);

    #[inline(always)]
    fn call(self) -> Self::Output {
        use pulp::{cast, u64x4};
        let simd = self.simd;
        let (mut best, mut at) = (
            simd.splat_f64x4(self.bound),
            simd.splat_u64x4(kernel::NO_INDEX as u64),
        );
        let (mut index, four) = (u64x4(0, 1, 2, 3), simd.splat_u64x4(4));
        for chunk in self.chunks {
            let c = cast(*chunk);
            let below = simd.cmp_lt_f64x4(c, best);
            best = simd.select_f64x4(below, c, best);
            at = simd.select_u64x4(below, index, at);
            index = simd.wrapping_add_u64x4(index, four);
        }
        (cast(best), cast(at))
    }
}

#[cfg(test)]
mod tests {
    use super::kernel::{MoveCoefficients, four_scans, initial_draw, move_particle};
    use super::*;
    use crate::options::RandomCoefficients;
    use crate::rng::split_uniforms;

    /// A deterministic spread of `n` numbers in `[lo, hi)`.
    fn spread(n: usize, salt: u64, lo: f64, hi: f64) -> Vec<f64> {
        let mut s = particle_stream(salt, 0);
        (0..n)
            .map(|_| lo + (hi - lo) * split_uniforms(s.next_u64()).0)
            .collect()
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    type Rows = (Vec<u64>, Vec<u64>, Vec<u64>, Vec<bool>);

    /// The dispatched draws, moves and scans give the same bits as the portable code, particle
    /// by particle (the parallel and sequential paths) and all at once in baseline code. On a
    /// processor without AVX2 both sides are the portable code.
    #[test]
    fn every_path_gives_the_portable_bits() {
        // Rows of 3 dimensions (no block of four), 11 (two blocks and three left over), 12,
        // 13 and 28; nine particles (two groups of four and one alone).
        for d in [3, 11, 12, 13, 28] {
            same_draws_and_moves(9, d);
        }
        same_scans();
    }

    fn same_draws_and_moves(n: usize, d: usize) {
        let uneven: Vec<f64> = (0..d).map(|j| 0.5 + 0.25 * j as f64).collect();
        for (lower, upper) in [(vec![-2.0; d], vec![3.0; d]), (vec![-1.5; d], uneven)] {
            let bounds = Bounds::new(&lower, &upper, 0.2).expect("valid bounds");
            let (x0, v0) = (spread(n * d, 1, -3.0, 4.0), spread(n * d, 2, -1.0, 1.0));
            let (p0, gbest) = (spread(n * d, 3, -2.0, 3.0), spread(d, 4, -2.0, 3.0));
            let fresh0: Vec<bool> = (0..n).map(|i| i % 3 == 0).collect();
            let streams: Vec<Stream> = (0..n).map(|i| particle_stream(8, i)).collect();
            for random in [
                RandomCoefficients::PerParticle,
                RandomCoefficients::PerDimension,
            ] {
                let k = MoveCoefficients {
                    w: 0.7,
                    c1: 2.0,
                    c2: 2.0,
                    random,
                };
                // Each particle alone, drawing from its stream.
                let (mut x, mut v, mut p, mut f) =
                    (x0.clone(), v0.clone(), p0.clone(), fresh0.clone());
                let mut alone = streams.clone();
                for (i, s) in alone.iter_mut().enumerate() {
                    let r = i * d..(i + 1) * d;
                    let (xi, vi, pi) = (&mut x[r.clone()], &mut v[r.clone()], &mut p[r]);
                    move_particle(xi, vi, pi, &mut f[i], &gbest, &bounds, k, s);
                }
                let moved: Rows = (bits(&x), bits(&v), bits(&p), f);
                // The whole swarm, its numbers drawn first, portably and dispatched.
                let draw = |wide: bool| {
                    let (mut pairs, mut draws) = (vec![0.0; 2 * n], vec![0; n * d]);
                    let mut together = streams.clone();
                    let (r1, r2) = pairs.split_at_mut(n);
                    match (random, wide) {
                        (RandomCoefficients::PerParticle, false) => {
                            rng::fill_pairs(&mut together, r1, r2);
                        }
                        (RandomCoefficients::PerParticle, true) => {
                            fill_pairs(&mut together, r1, r2);
                        }
                        (RandomCoefficients::PerDimension, false) => {
                            rng::fill_rows(&mut together, &mut draws);
                        }
                        (RandomCoefficients::PerDimension, true) => {
                            fill_rows(&mut together, &mut draws);
                        }
                    }
                    (pairs, draws, together)
                };
                let (pairs, draws, together) = draw(false);
                let (wide_pairs, wide_draws, wide_together) = draw(true);
                assert_eq!((bits(&pairs), &draws), (bits(&wide_pairs), &wide_draws));
                assert_eq!((&together, &wide_together), (&alone, &alone));
                let rows = |wide: bool| -> Rows {
                    let (mut x, mut v, mut p, mut f) =
                        (x0.clone(), v0.clone(), p0.clone(), fresh0.clone());
                    let op = MoveRows {
                        x: &mut x,
                        v: &mut v,
                        pbest: &mut p,
                        fresh: &mut f,
                        gbest: &gbest,
                        bounds: &bounds,
                        k,
                        pairs: &pairs,
                        draws: &draws,
                    };
                    if wide {
                        move_rows(op)
                    } else {
                        op.run()
                    }
                    (bits(&x), bits(&v), bits(&p), f)
                };
                for wide in [false, true] {
                    assert_eq!(rows(wide), moved, "d = {d}, wide: {wide}, {random:?}");
                }
            }
            // Initial draws of particles 2..2 + n: one particle at a time from its stream, and
            // dispatched.
            let (seed, first) = (8, 2);
            let (mut x, mut v) = (vec![0.0; n * d], vec![0.0; n * d]);
            let mut alone = streams.clone();
            for (i, s) in alone.iter_mut().enumerate() {
                let r = i * d..(i + 1) * d;
                *s = particle_stream(seed, first + i);
                initial_draw(&mut x[r.clone()], &mut v[r], &bounds, s);
            }
            let (mut xs, mut vs, mut together) =
                (vec![0.0; n * d], vec![0.0; n * d], streams.clone());
            draw_initial(&mut xs, &mut vs, &mut together, &bounds, seed, first);
            assert_eq!((bits(&xs), bits(&vs)), (bits(&x), bits(&v)), "d = {d}");
            assert_eq!(together, alone);
        }
    }

    fn same_scans() {
        // Few distinct values, so that ties are common, and +∞ (a cost that was NaN).
        let values = [3.0, 1.0, -0.0, 1.0, f64::INFINITY, -0.5, 0.0, -0.5];
        let mut s = particle_stream(99, 0);
        for n in 1..=23 {
            for _ in 0..200 {
                let costs: Vec<f64> = (0..n)
                    .map(|_| values[(s.next_u64() % 8) as usize])
                    .collect();
                for bound in [f64::INFINITY, 1.0, -0.5, -1.0, costs[0]] {
                    let portable = kernel::first_minimum_below(&costs, bound, four_scans);
                    let wide = first_minimum_below(&costs, bound);
                    let bits = |a: Option<(usize, f64)>| a.map(|(i, c)| (i, c.to_bits()));
                    assert_eq!(bits(wide), bits(portable), "{costs:?} below {bound}");
                }
            }
        }
    }
}
