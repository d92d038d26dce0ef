//! The swarm workspace [`Pso`] and Algorithm 2 itself.
//!
//! Layout: every per-particle quantity is one contiguous row-major `Vec<f64>` of
//! `particles × dim` (positions, velocities, personal bests), plus one `Vec` of per-particle
//! scalars each. All of it, the per-particle random streams and the [`Solution`] are allocated
//! in [`Pso::new`] and reused by every solve; a solve allocates nothing.

use std::ops::Range;

use rayon::prelude::*;

use crate::objective::sanitize;
use crate::options::{GbestUpdate, PsoOptions, RandomCoefficients};
#[cfg(target_arch = "x86_64")]
use crate::rng::{
    LaneOps, Lanes, LanesOp, TWO_POW_20, rows4, uniforms, with_exponent, with_widest_lanes,
};
use crate::rng::{Stream, fill_pairs, fill_rows, particle_stream, split_uniforms, uniform_pair};
use crate::{BatchObjective, Objective, PsoError};

/// Why a solve stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// All `iterations` rounds ran and at least one evaluation was finite.
    MaxIterations,
    /// All `iterations` rounds ran but every evaluation was NaN or ±∞: `best_cost` is `+∞` and
    /// `best_position` is the first particle's initial position (a point of the box, nothing more).
    NoFiniteCost,
}

/// The result of a solve, owned by the [`Pso`] workspace and overwritten by the next solve.
#[derive(Clone, Debug)]
pub struct Solution {
    /// `Gbest(Nc_max)`: the best point evaluated, inside the bounds.
    pub best_position: Vec<f64>,
    /// Its cost (after [sanitising](crate::objective::sanitize): `+∞` if no cost was finite).
    pub best_cost: f64,
    /// Objective evaluations made: always `particles × iterations`.
    pub evaluations: usize,
    /// `J(Gbest)` after each evaluation round; `iterations` entries, never increasing.
    pub history: Vec<f64>,
    /// Why the solve stopped.
    pub status: Status,
}

/// Box bounds and the per-dimension velocity limits derived from them (`vmin = −vmax` and the
/// widths are stored, not recomputed in every move and draw).
#[derive(Debug)]
struct Bounds {
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// `upper − lower`.
    width: Vec<f64>,
    vmax: Vec<f64>,
    vmin: Vec<f64>,
    /// The limits shared by every dimension, if the box has the same bounds in all of them
    /// (the DMPC agent's input box does): moves and draws then keep them in registers instead
    /// of loading four numbers per dimension. The same numbers either way.
    same: Option<Limit>,
}

/// One dimension's limits: the box `[lo, hi]`, its width and the velocity limits (37).
#[derive(Clone, Copy, Debug)]
struct Limit {
    lo: f64,
    hi: f64,
    width: f64,
    vmin: f64,
    vmax: f64,
}

/// The limits of a run of dimensions, [`Same`] for all or [`PerDim`].
trait Limits: Copy {
    /// The limits of dimensions `range` (of those this covers).
    fn range(self, range: Range<usize>) -> Self;
    /// The limits of the `j`-th dimension covered.
    fn at(&self, j: usize) -> Limit;
}

/// One [`Limit`] for every dimension.
#[derive(Clone, Copy)]
struct Same(Limit);

impl Limits for Same {
    #[inline(always)]
    fn range(self, _: Range<usize>) -> Self {
        self
    }
    #[inline(always)]
    fn at(&self, _: usize) -> Limit {
        self.0
    }
}

/// A [`Limit`] per dimension, read from [`Bounds`]' vectors.
#[derive(Clone, Copy)]
struct PerDim<'a> {
    lo: &'a [f64],
    hi: &'a [f64],
    width: &'a [f64],
    vmin: &'a [f64],
    vmax: &'a [f64],
}

impl<'a> PerDim<'a> {
    fn of(b: &'a Bounds) -> Self {
        Self {
            lo: &b.lower,
            hi: &b.upper,
            width: &b.width,
            vmin: &b.vmin,
            vmax: &b.vmax,
        }
    }
}

impl<'a> Limits for PerDim<'a> {
    #[inline(always)]
    fn range(self, r: Range<usize>) -> Self {
        let len = r.len();
        let cut = |s: &'a [f64]| -> &'a [f64] { &s[r.clone()][..len] };
        Self {
            lo: cut(self.lo),
            hi: cut(self.hi),
            width: cut(self.width),
            vmin: cut(self.vmin),
            vmax: cut(self.vmax),
        }
    }
    #[inline(always)]
    fn at(&self, j: usize) -> Limit {
        Limit {
            lo: self.lo[j],
            hi: self.hi[j],
            width: self.width[j],
            vmin: self.vmin[j],
            vmax: self.vmax[j],
        }
    }
}

impl Bounds {
    fn new(lower: &[f64], upper: &[f64], velocity_limit: f64) -> Result<Self, PsoError> {
        check_bounds(lower, upper)?;
        let n = lower.len();
        let mut b = Self {
            lower: lower.to_vec(),
            upper: upper.to_vec(),
            width: vec![0.0; n],
            vmax: vec![0.0; n],
            vmin: vec![0.0; n],
            same: None,
        };
        b.derive(velocity_limit);
        Ok(b)
    }

    /// Recomputes the widths and velocity limits from `lower`, `upper` and the option.
    fn derive(&mut self, velocity_limit: f64) {
        let dims = self.lower.iter().zip(&self.upper);
        let derived = self
            .width
            .iter_mut()
            .zip(&mut self.vmax)
            .zip(&mut self.vmin);
        for ((l, u), ((w, vmax), vmin)) in dims.zip(derived) {
            *w = u - l;
            *vmax = velocity_limit * *w;
            *vmin = -*vmax;
        }
        let (lo, hi) = (self.lower[0], self.upper[0]);
        // Equal bounds give equal derived limits: they are computed by the same operations.
        let same = |v: &[f64], x: f64| v.iter().all(|y| y.to_bits() == x.to_bits());
        self.same = (same(&self.lower, lo) && same(&self.upper, hi)).then(|| Limit {
            lo,
            hi,
            width: self.width[0],
            vmin: self.vmin[0],
            vmax: self.vmax[0],
        });
    }
}

fn check_bounds(lower: &[f64], upper: &[f64]) -> Result<(), PsoError> {
    if lower.is_empty() && upper.is_empty() {
        return Err(PsoError::EmptyBounds);
    }
    if upper.len() != lower.len() {
        return Err(PsoError::BoundsLength {
            field: "upper",
            expected: lower.len(),
            found: upper.len(),
        });
    }
    for (index, (&l, &u)) in lower.iter().zip(upper).enumerate() {
        if !l.is_finite() {
            return Err(PsoError::NonFiniteBound {
                field: "lower",
                index,
                value: l,
            });
        }
        if !u.is_finite() {
            return Err(PsoError::NonFiniteBound {
                field: "upper",
                index,
                value: u,
            });
        }
        if l > u || !(u - l).is_finite() {
            return Err(PsoError::InvertedBounds {
                index,
                lower: l,
                upper: u,
            });
        }
    }
    Ok(())
}

/// The scalars of one move, (34) with `w` from (36).
#[derive(Clone, Copy)]
struct MoveCoefficients {
    w: f64,
    c1: f64,
    c2: f64,
    random: RandomCoefficients,
}

/// Dimensions moved per block: the random draws of a block go to a stack buffer first, so
/// the arithmetic loop has no serial dependency and compiles to packed SIMD.
const BLOCK: usize = 32;

/// Moves one particle: velocity (34) clamped by (37), then position (35) clamped by (38).
/// `r1`, `r2` come from the particle's own stream (see the `rng` module): per dimension, one
/// draw per dimension (`r1` from its high half, `r2` from its low half); per particle, one
/// draw per move.
///
/// If `fresh` (the last evaluation improved on `Pbest_i`, whose row has not been written yet:
/// see [`update_pbest`]), the move writes the position it leaves into the `pbest` row as it
/// goes, and clears `fresh`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn move_particle(
    x: &mut [f64],
    v: &mut [f64],
    pbest: &mut [f64],
    fresh: &mut bool,
    gbest: &[f64],
    bounds: &Bounds,
    k: MoveCoefficients,
    stream: &mut Stream,
) {
    match bounds.same {
        Some(limit) => move_within(x, v, pbest, fresh, gbest, Same(limit), k, stream),
        None => move_within(x, v, pbest, fresh, gbest, PerDim::of(bounds), k, stream),
    }
}

/// [`move_particle`] within `limits`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn move_within(
    x: &mut [f64],
    v: &mut [f64],
    pbest: &mut [f64],
    fresh: &mut bool,
    gbest: &[f64],
    bounds: impl Limits,
    k: MoveCoefficients,
    stream: &mut Stream,
) {
    let n = x.len();
    let write = std::mem::take(fresh);
    match k.random {
        RandomCoefficients::PerDimension => draw_blocks(n, stream, |range, draws| {
            let r = |j: usize| split_uniforms(draws[j]);
            move_block(x, v, pbest, write, gbest, bounds, k, range, r);
        }),
        RandomCoefficients::PerParticle => {
            let (r1, r2) = uniform_pair(stream);
            move_block(x, v, pbest, write, gbest, bounds, k, 0..n, |_| (r1, r2));
        }
    }
}

/// The moves of a whole swarm whose random numbers are already drawn (`pairs[i]` is particle
/// `i`'s `(r1, r2)`, or row `i` of `draws` its draws per dimension), as one operation for
/// [`dispatch`]: compiled for AVX2 where there is one instead of baseline SSE2, twice the
/// dimensions per instruction.
/// The numbers are the same either way: Rust never fuses a multiply and an add, and packed
/// operations round exactly as scalar ones. (The generators stay in baseline code: they are
/// scalar integer work, which wider vectors do not speed up and LLVM's vectoriser slows down.)
struct MoveRows<'a> {
    x: &'a mut [f64],
    v: &'a mut [f64],
    pbest: &'a mut [f64],
    fresh: &'a mut [bool],
    gbest: &'a [f64],
    bounds: &'a Bounds,
    k: MoveCoefficients,
    /// `r1` of particle `i` at `pairs[i]`, `r2` at `pairs[n + i]` (`n` particles).
    pairs: &'a [f64],
    draws: &'a [u64],
}

/// An operation on the swarm's rows within the box's [`Limits`], for [`dispatch`].
trait RowsOp<'a> {
    fn bounds(&self) -> &'a Bounds;
    fn run(self, limits: impl Limits);
}

/// Runs `op` compiled for AVX2 where the processor has it (baseline code otherwise), with the
/// limits in registers if the box has the same bounds in every dimension.
#[inline(always)]
fn dispatch<'a>(op: impl RowsOp<'a>) {
    // AVX2 at most, not pulp's widest: compiled for AVX-512, LLVM vectorises the moves in
    // 512-bit registers, which slowed a latency-bound objective evaluated between the rounds
    // (docs/benchmarks.md).
    #[cfg(target_arch = "x86_64")]
    match pulp::x86::V3::try_new() {
        Some(simd) => pulp::Simd::vectorize(simd, Dispatched(op)),
        None => pulp::Simd::vectorize(pulp::Scalar::new(), Dispatched(op)),
    }
    #[cfg(not(target_arch = "x86_64"))]
    pulp::Arch::new().dispatch(Dispatched(op));
}

/// A [`RowsOp`] as pulp's operation.
struct Dispatched<T>(T);

impl<'a, T: RowsOp<'a>> pulp::WithSimd for Dispatched<T> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let bounds = self.0.bounds();
        match bounds.same {
            Some(limit) => self.0.run(Same(limit)),
            None => self.0.run(PerDim::of(bounds)),
        }
    }
}

impl<'a> RowsOp<'a> for MoveRows<'a> {
    fn bounds(&self) -> &'a Bounds {
        self.bounds
    }

    #[inline(always)]
    fn run(self, limits: impl Limits) {
        self.rows::<0>(limits);
    }
}

/// [`MoveRows`] whose rows are known to have `D` dimensions: the same operation, compiled for
/// that length (see [`Pso::move_all`]).
struct MoveRowsOf<'a, const D: usize>(MoveRows<'a>);

impl<'a, const D: usize> RowsOp<'a> for MoveRowsOf<'a, D> {
    fn bounds(&self) -> &'a Bounds {
        self.0.bounds
    }

    #[inline(always)]
    fn run(self, limits: impl Limits) {
        self.0.rows::<D>(limits);
    }
}

impl MoveRows<'_> {
    /// The moves of rows of `D` dimensions, or of `gbest.len()` if `D = 0`.
    #[inline(always)]
    fn rows<const D: usize>(self, limits: impl Limits) {
        let d = if D == 0 { self.gbest.len() } else { D };
        debug_assert_eq!(d, self.gbest.len(), "rows of {D} dimensions expected");
        let rows = self.x.chunks_exact_mut(d).zip(self.v.chunks_exact_mut(d));
        let (r1s, r2s) = self.pairs.split_at(self.fresh.len());
        let bests = self.pbest.chunks_exact_mut(d).zip(self.fresh.iter_mut());
        let pairs = r1s.iter().zip(r2s);
        let draws = pairs.zip(self.draws.chunks_exact(d));
        for (((x, v), (p, fresh)), ((&r1, &r2), row)) in rows.zip(bests).zip(draws) {
            let (write, g, k) = (std::mem::take(fresh), self.gbest, self.k);
            match k.random {
                RandomCoefficients::PerParticle => {
                    move_block(x, v, p, write, g, limits, k, 0..d, |_| (r1, r2));
                }
                RandomCoefficients::PerDimension => {
                    let row = &row[..d];
                    let r = |j: usize| split_uniforms(row[j]);
                    move_block(x, v, p, write, g, limits, k, 0..d, r);
                }
            }
        }
    }
}

/// Algorithm 2 line 2 for particles `first..` (none of them warm-started, a multiple of four:
/// see [`Pso::start_all`]), four at a time in AVX2 registers (the generator with AVX-512VL's
/// operations where there are, [`LaneOps`]): their streams are seeded side by side
/// ([`Lanes::seeded`]), and each four draws of four particles are transposed into four rows of
/// four dimensions, whose arithmetic is then that of [`place`] on four dimensions at once. The
/// same numbers as [`start_particle`] for each.
#[cfg(target_arch = "x86_64")]
struct DrawRows<'a> {
    x: &'a mut [f64],
    v: &'a mut [f64],
    streams: &'a mut [Stream],
    bounds: &'a Bounds,
    seed: u64,
    first: usize,
}

#[cfg(target_arch = "x86_64")]
impl LanesOp for DrawRows<'_> {
    type Output = ();

    #[inline(always)]
    fn run<L: LaneOps>(self, simd: L) {
        let bounds = self.bounds;
        match bounds.same {
            Some(limit) => self.draw(simd, Same(limit)),
            None => self.draw(simd, PerDim::of(bounds)),
        }
    }
}

#[cfg(target_arch = "x86_64")]
impl DrawRows<'_> {
    #[inline(always)]
    fn draw(self, simd: impl LaneOps, limits: impl Limits) {
        let d = self.bounds.lower.len();
        let mut groups = self.streams.as_chunks_mut::<4>().0.iter_mut();
        let mut xs = self.x.chunks_exact_mut(4 * d);
        let mut vs = self.v.chunks_exact_mut(4 * d);
        for (g, (group, (x, v))) in (&mut groups).zip((&mut xs).zip(&mut vs)).enumerate() {
            let mut lanes = Lanes::seeded(simd, self.seed, self.first + 4 * g);
            let (mut x, mut v) = (rows4(x, d), rows4(v, d));
            lanes.rows(simd, d, |j, draws| {
                let l = limits.range(j..j + 4);
                for ((x, v), u) in x.iter_mut().zip(&mut v).zip(draws) {
                    place4(simd.v3(), &mut x[j..j + 4], &mut v[j..j + 4], l, u);
                }
            });
            lanes.last(simd, d, |j, draws| {
                let l = limits.range(j..j + 1);
                for ((x, v), u) in x.iter_mut().zip(&mut v).zip(draws) {
                    place(&mut x[j..=j], &mut v[j..=j], l, &[u]);
                }
            });
            lanes.store(simd, group);
        }
    }
}

/// [`place`] on four dimensions at once with AVX2: the same numbers, lane by lane.
///
/// The uniforms are made without a conversion instruction: a 32-bit half `h` placed in the
/// low mantissa bits of `2²⁰` reads as `2²⁰ + h·2⁻³²`, and subtracting `2²⁰` leaves exactly
/// `a = h·2⁻³²`, which is what [`split_uniforms`] gives; in `2²¹` it reads as `2²¹ + 2c`, and
/// subtracting `2²¹ + 1` leaves exactly `2c − 1` (both subtractions are exact by Sterbenz's
/// lemma: the operands are within a factor of two). Five vector operations for both uniforms
/// instead of thirteen: this loop is bound by the three vector ports.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn place4(simd: pulp::x86::V3, x: &mut [f64], v: &mut [f64], limits: impl Limits, draws: [u64; 4]) {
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
    // In `2²¹` a low half reads as `2²¹ + 2c`; `− (2²¹ + 1)` leaves exactly `2c − 1`.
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

/// The arithmetic of a move over dimensions `range`; `r(j)` gives `(r1, r2)` for the `j`-th
/// dimension of the range. `write`: `Pbest_i` is the current position, to be stored in the
/// `pbest` row as the move goes (`p − x` is then `+0`, as reading the row back would give).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn move_block(
    x: &mut [f64],
    v: &mut [f64],
    pbest: &mut [f64],
    write: bool,
    gbest: &[f64],
    bounds: impl Limits,
    k: MoveCoefficients,
    range: Range<usize>,
    r: impl Fn(usize) -> (f64, f64),
) {
    let len = range.len();
    let x = &mut x[range.clone()];
    let v = &mut v[range.clone()];
    let (p, g) = (&mut pbest[range.clone()], &gbest[range.clone()]);
    let limits = bounds.range(range);
    let (x, v, p, g) = (&mut x[..len], &mut v[..len], &mut p[..len], &g[..len]);
    // `write` is the same for the whole loop, which the compiler compiles twice: one branch per
    // particle. With `write`, `Pbest_i` is `x_i`, so the pull towards it, `c1·r1·(p − x)`, is
    // exactly `+0` (`x` is finite and `c1·r1 ≥ 0`) and is not computed.
    for j in 0..len {
        let (r1, r2) = r(j);
        let xj = x[j];
        let toward_pbest = if write {
            p[j] = xj;
            0.0
        } else {
            k.c1 * r1 * (p[j] - xj)
        };
        let vj = k.w * v[j] + toward_pbest + k.c2 * r2 * (g[j] - xj);
        let l = limits.at(j);
        let vj = clamp(vj, l.vmin, l.vmax);
        v[j] = vj;
        x[j] = clamp(xj + vj, l.lo, l.hi);
    }
}

/// Algorithm 2 line 2 for one particle: position uniform in the box, velocity uniform in
/// `[−v_max, v_max]`, one draw per dimension.
#[inline(always)]
fn initial_draw(x: &mut [f64], v: &mut [f64], b: &Bounds, stream: &mut Stream) {
    match b.same {
        Some(limit) => draw_within(x, v, Same(limit), stream),
        None => draw_within(x, v, PerDim::of(b), stream),
    }
}

/// [`initial_draw`] within `limits`.
#[inline(always)]
fn draw_within(x: &mut [f64], v: &mut [f64], limits: impl Limits, stream: &mut Stream) {
    draw_blocks(x.len(), stream, |range, draws| {
        let limits = limits.range(range.clone());
        place(&mut x[range.clone()], &mut v[range], limits, draws);
    });
}

/// The arithmetic of an initial draw: `x[j]`, `v[j]` from `draws[j]` within `limits`.
#[inline(always)]
fn place(x: &mut [f64], v: &mut [f64], limits: impl Limits, draws: &[u64]) {
    let len = draws.len();
    let (x, v) = (&mut x[..len], &mut v[..len]);
    for j in 0..len {
        let (a, c) = split_uniforms(draws[j]);
        let l = limits.at(j);
        // The clamp: l + (u − l)·a can round up past u.
        x[j] = clamp(l.lo + l.width * a, l.lo, l.hi);
        v[j] = l.vmax * (2.0 * c - 1.0);
    }
}

/// Visits dimensions `0..n` in blocks of at most [`BLOCK`], handing `f` each block's range and
/// one fresh draw per dimension of it. The draws go to a stack buffer first, so that the
/// block's arithmetic has no serial dependency on the generator and vectorises.
#[inline(always)]
fn draw_blocks(n: usize, stream: &mut Stream, mut f: impl FnMut(Range<usize>, &[u64])) {
    let mut buffer = [0u64; BLOCK];
    let mut start = 0;
    while start < n {
        let end = (start + BLOCK).min(n);
        let draws = &mut buffer[..end - start];
        for d in draws.iter_mut() {
            *d = stream.next_u64();
        }
        f(start..end, draws);
        start = end;
    }
}

/// `min(max(v, lo), hi)` for numbers known not to be NaN (everything in a move is finite:
/// bounds are checked and costs never enter it). `f64::max`/`min` must handle NaN, which costs
/// a compare-and-blend chain per call; these compile to single `maxsd`/`minsd`, and this clamp
/// was most of a particle update's time before.
#[inline(always)]
fn clamp(v: f64, lo: f64, hi: f64) -> f64 {
    let v = if v < lo { lo } else { v };
    if v > hi { hi } else { v }
}

/// Personal-best update of Algorithm 2 lines 5–8 / 15–18 (`first`: round 1 sets it outright,
/// so a stale best from a previous solve can never survive, even when every cost is `+∞`).
///
/// Only the cost is stored here; `fresh` records that `Pbest_i` is now the particle's current
/// position. The row itself is written by the particle's next move, which reads the position
/// anyway ([`move_particle`]), and `Gbest` is copied from the position row meanwhile
/// ([`Pso::update_gbest_from_all`]). A separate copy of the row after every improving
/// evaluation was a tenth of a short solve's own time.
#[inline(always)]
fn update_pbest(cost: f64, pbest_cost: &mut f64, fresh: &mut bool, first: bool) {
    // Without branches: early rounds improve about every other particle at random, which no
    // predictor learns.
    let better = first | (cost < *pbest_cost);
    *pbest_cost = if better { cost } else { *pbest_cost };
    *fresh |= better;
}

/// The first index of the lowest of `costs` (none NaN) and that cost, if it is below `bound`:
/// what a scan that takes each cost below the best so far gives.
///
/// Four scans side by side, over indices `≡ k (mod 4)`; each keeps its earliest lowest, and
/// the earliest of the lowest of those is the answer. One scan is a chain of dependent
/// compares through the whole swarm; four independent ones run four times as fast, and with
/// AVX2 they are one compare and two selects per four costs.
#[inline]
fn first_minimum_below(costs: &[f64], bound: f64) -> Option<(usize, f64)> {
    let (chunks, rest) = costs.as_chunks::<4>();
    #[cfg(target_arch = "x86_64")]
    let (mut best, mut at) = match pulp::x86::V3::try_new() {
        Some(simd) => pulp::Simd::vectorize(
            simd,
            FourScans {
                simd,
                chunks,
                bound,
            },
        ),
        None => four_scans(chunks, bound),
    };
    #[cfg(not(target_arch = "x86_64"))]
    let (mut best, mut at) = four_scans(chunks, bound);
    for (k, &c) in rest.iter().enumerate() {
        if c < best[k] {
            (best[k], at[k]) = (c, (4 * chunks.len() + k) as u64);
        }
    }
    let mut answer = None::<(usize, f64)>;
    for (i, c) in at.into_iter().zip(best) {
        let i = i as usize;
        // Lower, or as low and earlier.
        let earlier_or_lower = |(j, b): (usize, f64)| c < b || (c <= b && i < j);
        if i != NO_INDEX && answer.is_none_or(earlier_or_lower) {
            answer = Some((i, c));
        }
    }
    answer
}

/// No cost below the bound yet.
const NO_INDEX: usize = usize::MAX;

/// The four scans of [`first_minimum_below`] over whole chunks: each scan's lowest cost and its
/// index (`NO_INDEX` if none is below `bound`).
#[inline(always)]
fn four_scans(chunks: &[[f64; 4]], bound: f64) -> ([f64; 4], [u64; 4]) {
    let (mut best, mut at) = ([bound; 4], [NO_INDEX as u64; 4]);
    for (i, chunk) in chunks.iter().enumerate() {
        for k in 0..4 {
            let below = chunk[k] < best[k];
            best[k] = if below { chunk[k] } else { best[k] };
            at[k] = if below { (4 * i + k) as u64 } else { at[k] };
        }
    }
    (best, at)
}

/// [`four_scans`] in AVX2 registers.
#[cfg(target_arch = "x86_64")]
struct FourScans<'a> {
    simd: pulp::x86::V3,
    chunks: &'a [[f64; 4]],
    bound: f64,
}

#[cfg(target_arch = "x86_64")]
impl pulp::WithSimd for FourScans<'_> {
    type Output = ([f64; 4], [u64; 4]);

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> Self::Output {
        use pulp::{cast, u64x4};
        let simd = self.simd;
        let (mut best, mut at) = (
            simd.splat_f64x4(self.bound),
            simd.splat_u64x4(NO_INDEX as u64),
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

/// Where a solve starts: its seed and the caller's warm starts (already checked).
#[derive(Clone, Copy)]
struct Start<'a> {
    seed: u64,
    warm_starts: &'a [&'a [f64]],
}

/// Algorithm 2 line 2 for particle `i`: seeds its stream; places warm start `i` (clamped into
/// the box, zero velocity) if there is one, else draws the position uniformly in the box and
/// the velocity in `[−v_max, v_max]`.
#[inline(always)]
fn start_particle(
    i: usize,
    x: &mut [f64],
    v: &mut [f64],
    stream: &mut Stream,
    b: &Bounds,
    start: Start<'_>,
) {
    *stream = particle_stream(start.seed, i);
    if let Some(w) = start.warm_starts.get(i) {
        place_warm(x, v, w, b);
    } else {
        initial_draw(x, v, b, stream);
    }
}

/// A warm start `w`, clamped into the box, with zero velocity.
fn place_warm(x: &mut [f64], v: &mut [f64], w: &[f64], b: &Bounds) {
    for (j, x) in x.iter_mut().enumerate() {
        *x = w[j].max(b.lower[j]).min(b.upper[j]);
    }
    v.fill(0.0);
}

/// What a particle does before its evaluation in a round.
#[derive(Clone, Copy)]
enum Prelude<'a> {
    /// Round 1: start ([`start_particle`]).
    Start(Start<'a>),
    /// Later rounds: move towards the previous round's `Gbest`.
    Move(MoveCoefficients),
}

/// One particle's share of a synchronous round: start or move, evaluate, update `Pbest_i`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn particle_round<O: Objective + ?Sized>(
    i: usize,
    x: &mut [f64],
    v: &mut [f64],
    pbest: &mut [f64],
    pbest_cost: &mut f64,
    fresh: &mut bool,
    stream: &mut Stream,
    prelude: Prelude<'_>,
    gbest: &[f64],
    bounds: &Bounds,
    objective: &O,
) {
    let first = match prelude {
        Prelude::Start(start) => {
            start_particle(i, x, v, stream, bounds, start);
            true
        }
        Prelude::Move(k) => {
            move_particle(x, v, pbest, fresh, gbest, bounds, k, stream);
            false
        }
    };
    let c = sanitize(objective.cost(x));
    update_pbest(c, pbest_cost, fresh, first);
}

/// The swarm's workspace: allocated once in [`new`](Self::new), reused by every solve; no
/// allocation per iteration or per solve.
///
/// Memory: `4 × particles × dim` 8-byte numbers (positions, velocities, personal bests and a
/// round's draws), `7 × dim + 4 × particles` more, `particles` 32-byte random streams and flags,
/// and `iterations` history entries — about 48 KiB for the paper's 50 particles in 28-D.
#[derive(Debug)]
pub struct Pso {
    options: PsoOptions,
    dim: usize,
    bounds: Bounds,
    /// Positions `x_i`, row-major `particles × dim`.
    x: Vec<f64>,
    /// Velocities `v_i`, same layout.
    v: Vec<f64>,
    /// Personal bests `Pbest_i`, same layout (row `i` is stale while `fresh[i]`).
    pbest: Vec<f64>,
    /// `J(Pbest_i)`.
    pbest_cost: Vec<f64>,
    /// `Pbest_i` is `x_i`, and its row is written at the particle's next move
    /// ([`update_pbest`]).
    fresh: Vec<bool>,
    /// Costs of the current positions (scratch for the batch path).
    cost: Vec<f64>,
    /// `Gbest` (kept apart from `pbest` so moves can read it while rows are written).
    gbest: Vec<f64>,
    gbest_cost: f64,
    streams: Vec<Stream>,
    /// Draws made for a round of serial moves with `r` per dimension (`particles × dim`),
    /// before their arithmetic is dispatched ([`MoveRows`]).
    draws: Vec<u64>,
    /// Each particle's `(r1, r2)` for a round of serial moves, likewise: the `r1` of all, then
    /// the `r2` of all.
    pairs: Vec<f64>,
    solution: Solution,
}

impl Pso {
    /// A workspace for the box `lower ≤ x ≤ upper` (one entry per dimension).
    ///
    /// # Errors
    /// Invalid `options` (see [`PsoOptions::validate`]), empty bounds, bounds of different
    /// lengths, non-finite bounds, or `lower[j] > upper[j]`.
    pub fn new(lower: &[f64], upper: &[f64], options: PsoOptions) -> Result<Self, PsoError> {
        options.validate()?;
        let bounds = Bounds::new(lower, upper, options.velocity_limit)?;
        let dim = lower.len();
        let n = options.particles;
        Ok(Self {
            dim,
            bounds,
            x: vec![0.0; n * dim],
            v: vec![0.0; n * dim],
            pbest: vec![0.0; n * dim],
            pbest_cost: vec![f64::INFINITY; n],
            fresh: vec![false; n],
            cost: vec![f64::INFINITY; n],
            gbest: vec![0.0; dim],
            gbest_cost: f64::INFINITY,
            streams: (0..n).map(|i| particle_stream(0, i)).collect(),
            draws: vec![0; n * dim],
            pairs: vec![0.0; 2 * n],
            solution: Solution {
                best_position: vec![0.0; dim],
                best_cost: f64::INFINITY,
                evaluations: 0,
                history: Vec::with_capacity(options.iterations),
                status: Status::MaxIterations,
            },
            options,
        })
    }

    /// The problem's dimension `D`.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The options the workspace was built with.
    #[must_use]
    pub fn options(&self) -> &PsoOptions {
        &self.options
    }

    /// The current lower bounds.
    #[must_use]
    pub fn lower(&self) -> &[f64] {
        &self.bounds.lower
    }

    /// The current upper bounds.
    #[must_use]
    pub fn upper(&self) -> &[f64] {
        &self.bounds.upper
    }

    /// The last solve's result (meaningless before the first solve).
    #[must_use]
    pub fn solution(&self) -> &Solution {
        &self.solution
    }

    /// Replaces the box (same dimension), e.g. when a controller's input limits change.
    /// Does not allocate.
    ///
    /// # Errors
    /// Bounds of a length other than [`dim`](Self::dim), non-finite, or `lower[j] > upper[j]`;
    /// the workspace is unchanged on error.
    pub fn set_bounds(&mut self, lower: &[f64], upper: &[f64]) -> Result<(), PsoError> {
        if lower.len() != self.dim {
            return Err(PsoError::BoundsLength {
                field: "lower",
                expected: self.dim,
                found: lower.len(),
            });
        }
        check_bounds(lower, upper)?;
        let b = &mut self.bounds;
        b.lower.copy_from_slice(lower);
        b.upper.copy_from_slice(upper);
        b.derive(self.options.velocity_limit);
        Ok(())
    }

    /// Replaces the options, reallocating only if `particles` or `iterations` grow.
    ///
    /// # Errors
    /// Invalid options (see [`PsoOptions::validate`]); the workspace is unchanged on error.
    pub fn set_options(&mut self, options: PsoOptions) -> Result<(), PsoError> {
        options.validate()?;
        let (n, d) = (options.particles, self.dim);
        self.x.resize(n * d, 0.0);
        self.v.resize(n * d, 0.0);
        self.pbest.resize(n * d, 0.0);
        self.pbest_cost.resize(n, f64::INFINITY);
        self.fresh.resize(n, false);
        self.cost.resize(n, f64::INFINITY);
        self.streams.resize_with(n, || particle_stream(0, 0));
        self.draws.resize(n * d, 0);
        self.pairs.resize(2 * n, 0.0);
        let h = &mut self.solution.history;
        h.reserve(options.iterations.saturating_sub(h.len()));
        self.bounds.derive(options.velocity_limit);
        self.options = options;
        Ok(())
    }

    /// Minimises `objective` over the box: Algorithm 2 with (34)–(38).
    ///
    /// `warm_starts`: zero or more initial candidates, each of length [`dim`](Self::dim) and
    /// clamped into the box; they replace the first particles (with zero initial velocity),
    /// the rest are drawn uniformly in the box. A warm start is evaluated in round 1, so the
    /// result is never worse than the best of them. `seed` fixes all of the solve's
    /// randomness: the same inputs and seed give the bit-identical [`Solution`] whatever the
    /// thread count or the `parallel` switch.
    ///
    /// ```
    /// use mwmr_pso::{Pso, PsoOptions};
    /// let sphere = |x: &[f64]| x.iter().map(|v| (v - 1.0) * (v - 1.0)).sum::<f64>();
    /// let options = PsoOptions { iterations: 60, ..PsoOptions::default() };
    /// let mut pso = Pso::new(&[-5.0; 4], &[5.0; 4], options)?;
    /// let solution = pso.minimize(&sphere, &[], 42)?;
    /// assert!(solution.best_cost < 1e-3);
    /// assert_eq!(solution.evaluations, 50 * 60);
    /// # Ok::<(), mwmr_pso::PsoError>(())
    /// ```
    ///
    /// # Errors
    /// A warm start of the wrong length or containing NaN, or more warm starts than particles.
    pub fn minimize<O: Objective + ?Sized>(
        &mut self,
        objective: &O,
        warm_starts: &[&[f64]],
        seed: u64,
    ) -> Result<&Solution, PsoError> {
        self.initialise(warm_starts)?;
        let start = Start { seed, warm_starts };
        match (self.options.gbest_update, self.options.parallel) {
            // All rounds inside one job on the pool: each round's fork then starts from a worker
            // thread, instead of a caller outside the pool waking a worker and sleeping on a
            // latch every round (a few µs each, more than a 50-particle round of a fast objective).
            (GbestUpdate::Synchronous, true) => {
                rayon::scope(|_| self.run_parallel(objective, start));
            }
            (GbestUpdate::Synchronous, false) => {
                self.start_all(start);
                self.run_synchronous(&mut PointEval(objective));
            }
            (GbestUpdate::Sequential, _) => {
                self.start_all(start);
                self.run_sequential(&mut PointEval(objective));
            }
        }
        Ok(self.finish())
    }

    /// As [`minimize`](Self::minimize), with an objective that evaluates many points per call
    /// (see [`BatchObjective`] for the shapes it receives). `options.parallel` is ignored.
    /// Gives the same result as `minimize` for the same cost function and seed.
    ///
    /// # Errors
    /// As [`minimize`](Self::minimize).
    pub fn minimize_batch<B: BatchObjective + ?Sized>(
        &mut self,
        objective: &mut B,
        warm_starts: &[&[f64]],
        seed: u64,
    ) -> Result<&Solution, PsoError> {
        self.initialise(warm_starts)?;
        self.start_all(Start { seed, warm_starts });
        let mut eval = BatchEval(objective);
        match self.options.gbest_update {
            GbestUpdate::Synchronous => self.run_synchronous(&mut eval),
            GbestUpdate::Sequential => self.run_sequential(&mut eval),
        }
        Ok(self.finish())
    }

    /// Checks the warm starts before touching state, then resets `Gbest` and the history. The
    /// particles themselves start in their first round ([`start_particle`]).
    fn initialise(&mut self, warm_starts: &[&[f64]]) -> Result<(), PsoError> {
        let (n, d) = (self.options.particles, self.dim);
        if warm_starts.len() > n {
            return Err(PsoError::TooManyWarmStarts {
                expected: n,
                found: warm_starts.len(),
            });
        }
        for (index, w) in warm_starts.iter().enumerate() {
            if w.len() != d {
                return Err(PsoError::WarmStartLength {
                    index,
                    expected: d,
                    found: w.len(),
                });
            }
            if let Some(component) = w.iter().position(|c| c.is_nan()) {
                return Err(PsoError::WarmStartNaN { index, component });
            }
        }
        self.gbest_cost = f64::INFINITY;
        self.solution.history.clear();
        Ok(())
    }

    /// Algorithm 2 line 2 for every particle at once (the paths that evaluate whole rounds):
    /// the warm starts, then the drawn particles four at a time ([`DrawRows`]). The same
    /// numbers as [`start_particle`] for each.
    fn start_all(&mut self, start: Start<'_>) {
        let (d, b) = (self.dim, &self.bounds);
        let warm = start.warm_starts.len();
        let rows = self.x.chunks_exact_mut(d).zip(self.v.chunks_exact_mut(d));
        for (i, ((x, v), stream)) in rows.zip(&mut self.streams).enumerate().take(warm) {
            *stream = particle_stream(start.seed, i);
            place_warm(x, v, start.warm_starts[i], b);
        }
        let (x, v) = (&mut self.x[warm * d..], &mut self.v[warm * d..]);
        let streams = &mut self.streams[warm..];
        let (seed, first) = (start.seed, warm);
        // Whole groups of four side by side where the processor has AVX2; the rest one by one,
        // outside the vector context (compiled for AVX-512, the scalar draws became 512-bit
        // code).
        #[cfg(target_arch = "x86_64")]
        let done = {
            let groups = 4 * (streams.len() / 4);
            let op = DrawRows {
                x: &mut x[..groups * d],
                v: &mut v[..groups * d],
                streams: &mut streams[..groups],
                bounds: b,
                seed,
                first,
            };
            if with_widest_lanes(op).is_ok() {
                groups
            } else {
                0
            }
        };
        #[cfg(not(target_arch = "x86_64"))]
        let done = 0;
        let rows = x[done * d..].chunks_exact_mut(d);
        let rows = rows.zip(v[done * d..].chunks_exact_mut(d));
        for (i, ((x, v), stream)) in rows.zip(&mut streams[done..]).enumerate() {
            *stream = particle_stream(seed, first + done + i);
            initial_draw(x, v, b, stream);
        }
    }

    /// Algorithm 2 line 10 / 19 for a whole round: `Gbest` from the personal bests (the lowest
    /// index wins ties, so the choice does not depend on evaluation order). In round 1 it is
    /// set outright, to particle 0 if every cost is `+∞`.
    fn update_gbest_from_all(&mut self, first: bool) {
        let c0 = self.pbest_cost[0];
        let best = if first {
            Some(first_minimum_below(&self.pbest_cost, c0).unwrap_or((0, c0)))
        } else {
            first_minimum_below(&self.pbest_cost, self.gbest_cost)
        };
        if let Some((i, best_cost)) = best {
            let d = self.dim;
            let rows = if self.fresh[i] { &self.x } else { &self.pbest };
            self.gbest.copy_from_slice(&rows[i * d..(i + 1) * d]);
            self.gbest_cost = best_cost;
        }
    }

    fn coefficients(&self, nc: usize) -> MoveCoefficients {
        MoveCoefficients {
            w: self.options.inertia(nc),
            c1: self.options.c1,
            c2: self.options.c2,
            random: self.options.random_coefficients,
        }
    }

    /// Moves every particle towards the current `Gbest` (the move after round `nc`): the draws
    /// first, then the arithmetic, dispatched ([`MoveRows`]). The same numbers as
    /// [`move_particle`] for each.
    fn move_all(&mut self, nc: usize) {
        let k = self.coefficients(nc);
        match k.random {
            RandomCoefficients::PerParticle => {
                let (r1, r2) = self.pairs.split_at_mut(self.streams.len());
                fill_pairs(&mut self.streams, r1, r2);
            }
            RandomCoefficients::PerDimension => fill_rows(&mut self.streams, &mut self.draws),
        }
        let rows = MoveRows {
            x: &mut self.x,
            v: &mut self.v,
            pbest: &mut self.pbest,
            fresh: &mut self.fresh,
            gbest: &self.gbest,
            bounds: &self.bounds,
            k,
            pairs: &self.pairs,
            draws: &self.draws,
        };
        // Rows of `4·n` dimensions, `n ≤ 12` (the DMPC agent's: four wheel torques for each
        // step of its horizon), with `r` per particle, are moved by code compiled for their
        // length: straight-line vector code, where a loop over a row of unknown length spends a
        // counter, a compare and a branch on every four dimensions and checks for a remainder
        // (28 dimensions: 9–14 % fewer instructions per solve). Each length is its own dispatched
        // function: inlined into one, LLVM no longer unrolled them.
        macro_rules! by_length {
            ($($d:literal)*) => {
                match (self.dim, k.random) {
                    $(($d, RandomCoefficients::PerParticle) => dispatch(MoveRowsOf::<$d>(rows)),)*
                    _ => dispatch(rows),
                }
            };
        }
        by_length!(4 8 12 16 20 24 28 32 36 40 44 48);
    }

    /// Evaluates every particle and updates the personal bests.
    fn evaluate_all<E: Evaluate>(&mut self, eval: &mut E, first: bool) {
        let d = self.dim;
        eval.all(&self.x, d, &mut self.cost);
        let bests = self.pbest_cost.iter_mut().zip(&mut self.fresh);
        for (c, (pc, fresh)) in self.cost.iter_mut().zip(bests) {
            *c = sanitize(*c);
            update_pbest(*c, pc, fresh, first);
        }
    }

    /// Synchronous `Gbest`: evaluate the round, then refresh `Gbest`, then move everyone.
    fn run_synchronous<E: Evaluate>(&mut self, eval: &mut E) {
        for nc in 1..=self.options.iterations {
            if nc > 1 {
                self.move_all(nc - 1);
            }
            self.evaluate_all(eval, nc == 1);
            self.update_gbest_from_all(nc == 1);
            self.solution.history.push(self.gbest_cost);
        }
    }

    /// The rounds of [`run_synchronous`](Self::run_synchronous) with each particle's start or
    /// move, evaluation and personal-best update fused into one task on rayon's current pool
    /// ([`particle_round`]). Every task touches only its own rows and stream and reads the
    /// previous round's `Gbest`, so the result is bit-identical to the serial path.
    ///
    /// (The serial path does not fuse: moving everyone, then evaluating everyone, was measured
    /// faster — back-to-back evaluations of a latency-bound objective overlap in the processor,
    /// and a move between them breaks that overlap.)
    fn run_parallel<O: Objective + ?Sized>(&mut self, objective: &O, start: Start<'_>) {
        let d = self.dim;
        let min_len = self
            .options
            .particles
            .div_ceil(4 * rayon::current_num_threads());
        for nc in 1..=self.options.iterations {
            let prelude = if nc == 1 {
                Prelude::Start(start)
            } else {
                Prelude::Move(self.coefficients(nc - 1))
            };
            let (gbest, bounds) = (&self.gbest, &self.bounds);
            (
                self.x.par_chunks_exact_mut(d),
                self.v.par_chunks_exact_mut(d),
                self.pbest.par_chunks_exact_mut(d),
                self.pbest_cost.par_iter_mut(),
                self.fresh.par_iter_mut(),
                self.streams.par_iter_mut(),
            )
                .into_par_iter()
                .enumerate()
                .with_min_len(min_len)
                .for_each(|(i, (x, v, p, pc, fresh, s))| {
                    particle_round(i, x, v, p, pc, fresh, s, prelude, gbest, bounds, objective);
                });
            self.update_gbest_from_all(nc == 1);
            self.solution.history.push(self.gbest_cost);
        }
    }

    /// Algorithm 2 as printed. Round 1 (lines 3–10): evaluate all, then `Gbest(1)`; every
    /// particle then makes its first move towards `Gbest(1)` (the pseudo-code omits this move,
    /// which would leave round 2 re-evaluating round 1's points). Rounds `nc ≥ 2`
    /// (lines 13–30): per particle, evaluate, update `Pbest_i`, update `Gbest` at once, then
    /// move by (34)–(38) — skipped in the last round, whose moves would never be evaluated.
    fn run_sequential<E: Evaluate>(&mut self, eval: &mut E) {
        let (n, d, iterations) = (self.options.particles, self.dim, self.options.iterations);
        self.evaluate_all(eval, true);
        self.update_gbest_from_all(true);
        self.solution.history.push(self.gbest_cost);
        if iterations > 1 {
            self.move_all(1);
        }
        for nc in 2..=iterations {
            let k = self.coefficients(nc);
            for i in 0..n {
                let rows = i * d..(i + 1) * d;
                let c = sanitize(eval.one(&self.x[rows.clone()]));
                let (x, p) = (&mut self.x[rows.clone()], &mut self.pbest[rows]);
                let fresh = &mut self.fresh[i];
                update_pbest(c, &mut self.pbest_cost[i], fresh, false);
                if c < self.gbest_cost {
                    self.gbest.copy_from_slice(x);
                    self.gbest_cost = c;
                }
                if nc < iterations {
                    let v = &mut self.v[i * d..(i + 1) * d];
                    let (b, s) = (&self.bounds, &mut self.streams[i]);
                    move_particle(x, v, p, fresh, &self.gbest, b, k, s);
                }
            }
            self.solution.history.push(self.gbest_cost);
        }
    }

    fn finish(&mut self) -> &Solution {
        let s = &mut self.solution;
        s.best_position.copy_from_slice(&self.gbest);
        s.best_cost = self.gbest_cost;
        s.evaluations = self.options.particles * self.options.iterations;
        s.status = if self.gbest_cost.is_finite() {
            Status::MaxIterations
        } else {
            Status::NoFiniteCost
        };
        &self.solution
    }
}

/// How the serial paths evaluate points: one at a time or a block of rows.
trait Evaluate {
    fn all(&mut self, x: &[f64], dim: usize, costs: &mut [f64]);
    fn one(&mut self, x: &[f64]) -> f64;
}

struct PointEval<'a, O: ?Sized>(&'a O);

impl<O: Objective + ?Sized> Evaluate for PointEval<'_, O> {
    #[inline]
    fn all(&mut self, x: &[f64], dim: usize, costs: &mut [f64]) {
        for (row, c) in x.chunks_exact(dim).zip(costs) {
            *c = self.0.cost(row);
        }
    }
    #[inline]
    fn one(&mut self, x: &[f64]) -> f64 {
        self.0.cost(x)
    }
}

struct BatchEval<'a, B: ?Sized>(&'a mut B);

impl<B: BatchObjective + ?Sized> Evaluate for BatchEval<'_, B> {
    fn all(&mut self, x: &[f64], dim: usize, costs: &mut [f64]) {
        self.0.cost_batch(x, dim, costs);
    }
    fn one(&mut self, x: &[f64]) -> f64 {
        let mut c = [f64::INFINITY];
        self.0.cost_batch(x, x.len(), &mut c);
        c[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[cfg(target_arch = "x86_64")]
    use crate::rng::InLanes;

    /// [`DrawRows`] run with one of the lane implementations.
    #[cfg(target_arch = "x86_64")]
    type DrawGroups<'a> = dyn Fn(DrawRows<'_>) + 'a;
    type Rows = (Vec<u64>, Vec<u64>, Vec<u64>, Vec<bool>);

    /// The scan `first_minimum_below` stands for.
    fn scan(costs: &[f64], bound: f64) -> Option<(usize, f64)> {
        let mut best = None;
        let mut best_cost = bound;
        for (i, &c) in costs.iter().enumerate() {
            if c < best_cost {
                (best, best_cost) = (Some(i), c);
            }
        }
        best.map(|i| (i, best_cost))
    }

    #[test]
    fn four_scans_find_what_one_scan_finds() {
        // Few distinct values, so that ties are common, and +∞ (a cost that was NaN).
        let values = [3.0, 1.0, -0.0, 1.0, f64::INFINITY, -0.5, 0.0, -0.5];
        let mut s = particle_stream(99, 0);
        for n in 1..=23 {
            for _ in 0..200 {
                let costs: Vec<f64> = (0..n)
                    .map(|_| values[(s.next_u64() % 8) as usize])
                    .collect();
                for bound in [f64::INFINITY, 1.0, -0.5, -1.0, costs[0]] {
                    let got = first_minimum_below(&costs, bound);
                    assert_eq!(got, scan(&costs, bound), "{costs:?} below {bound}");
                    // The scalar scans (no AVX2) give the AVX2 ones' lanes.
                    #[cfg(target_arch = "x86_64")]
                    if let Some(simd) = pulp::x86::V3::try_new() {
                        let chunks = costs.as_chunks::<4>().0;
                        let wide = pulp::Simd::vectorize(
                            simd,
                            FourScans {
                                simd,
                                chunks,
                                bound,
                            },
                        );
                        let (best, at) = four_scans(chunks, bound);
                        assert_eq!(
                            (best.map(f64::to_bits), at),
                            (wide.0.map(f64::to_bits), wide.1)
                        );
                    }
                }
            }
        }
        assert_eq!(first_minimum_below(&[], 1.0), None);
        assert_eq!(
            first_minimum_below(&[f64::INFINITY; 5], f64::INFINITY),
            None
        );
    }

    /// The dispatched moves and draws give the same bits in baseline code as in the widest
    /// instructions the processor has (on a processor without AVX2 both are baseline), and the
    /// same as moving each particle alone from its stream (the parallel and sequential paths).
    #[test]
    fn dispatched_arithmetic_is_the_same_on_every_path() {
        // Rows of 3 dimensions (no block of four), 11 (two blocks and three left over), 12 and
        // 28 (also moved by code compiled for their length), 13.
        for d in [3, 11, 12, 13, 28] {
            same_arithmetic_on_every_path(9, d);
        }
    }

    fn same_arithmetic_on_every_path(n: usize, d: usize) {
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
                let mut own = streams.clone();
                for (i, s) in own.iter_mut().enumerate() {
                    let r = i * d..(i + 1) * d;
                    let (xi, vi, pi) = (&mut x[r.clone()], &mut v[r.clone()], &mut p[r]);
                    move_particle(xi, vi, pi, &mut f[i], &gbest, &bounds, k, s);
                }
                let alone: Rows = (bits(&x), bits(&v), bits(&p), f);
                // The whole swarm, its numbers drawn first as `move_all` draws them.
                let (mut pairs, mut draws) = (vec![0.0; 2 * n], vec![0; n * d]);
                let mut own = streams.clone();
                match random {
                    RandomCoefficients::PerParticle => {
                        let (r1, r2) = pairs.split_at_mut(n);
                        fill_pairs(&mut own, r1, r2);
                    }
                    RandomCoefficients::PerDimension => fill_rows(&mut own, &mut draws),
                }
                // `wide`: 0 baseline, 1 the dispatched loop (AVX2 where there is one), 2 as
                // `move_all` dispatches (for 12 and 28 dimensions, compiled for the length).
                let rows = |wide: u8| -> Rows {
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
                    match (wide, d) {
                        (0, _) => pulp::Simd::vectorize(pulp::Scalar::new(), Dispatched(op)),
                        (2, 12) => dispatch(MoveRowsOf::<12>(op)),
                        (2, 28) => dispatch(MoveRowsOf::<28>(op)),
                        _ => dispatch(op),
                    }
                    (bits(&x), bits(&v), bits(&p), f)
                };
                for wide in 0..3 {
                    assert_eq!(rows(wide), alone, "d = {d}, path {wide}, {random:?}");
                }
            }
            // Initial draws of particles 2..2 + n: one particle at a time from its stream, and
            // four at a time (two groups of four, with AVX2 and with AVX-512VL where there is;
            // each row two blocks of four dimensions and three left over; the ninth particle
            // is started alone by `start_all`).
            let (seed, first) = (8, 2);
            let (mut x, mut v) = (vec![0.0; n * d], vec![0.0; n * d]);
            let mut alone = streams.clone();
            for (i, s) in alone.iter_mut().enumerate() {
                let r = i * d..(i + 1) * d;
                *s = particle_stream(seed, first + i);
                initial_draw(&mut x[r.clone()], &mut v[r], &bounds, s);
            }
            #[cfg(target_arch = "x86_64")]
            {
                let (g, m) = (4 * (n / 4), 4 * (n / 4) * d);
                let groups = |draw: &DrawGroups<'_>| {
                    let (mut xs, mut vs, mut together) =
                        (vec![0.0; n * d], vec![0.0; n * d], streams.clone());
                    let op = DrawRows {
                        x: &mut xs[..m],
                        v: &mut vs[..m],
                        streams: &mut together[..g],
                        bounds: &bounds,
                        seed,
                        first,
                    };
                    draw(op);
                    assert_eq!(
                        (bits(&xs[..m]), bits(&vs[..m])),
                        (bits(&x[..m]), bits(&v[..m]))
                    );
                    assert_eq!(together[..g], alone[..g]);
                };
                if let Some(simd) = pulp::x86::V3::try_new() {
                    groups(&|op| pulp::Simd::vectorize(simd, InLanes(op, simd)));
                }
                if let Some(simd) = pulp::x86::V4::try_new() {
                    groups(&|op| pulp::Simd::vectorize(simd, InLanes(op, simd)));
                }
            }
        }
    }
}
