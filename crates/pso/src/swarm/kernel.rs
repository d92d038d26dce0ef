//! One particle's arithmetic: the move (34)–(38), the initial draw of Algorithm 2 line 2, the
//! personal-best update, and the `Gbest` scan, in portable code.
//!
//! Everything here is `#[inline(always)]` and generic over [`Limits`], so that
//! `kernel_simd.rs` can compile the same code for AVX2 and for a box with one limit in every
//! dimension; the numbers do not depend on either (Rust never fuses a multiply and an add, and
//! packed operations round exactly as scalar ones).

use std::ops::Range;

use super::bounds::{Bounds, Limits, PerDim, Same};
use crate::options::RandomCoefficients;
use crate::rng::{Stream, particle_stream, split_uniforms, uniform_pair};

/// The scalars of one move, (34) with `w` from (36).
#[derive(Clone, Copy)]
pub(crate) struct MoveCoefficients {
    pub(crate) w: f64,
    pub(crate) c1: f64,
    pub(crate) c2: f64,
    pub(crate) random: RandomCoefficients,
}

/// Dimensions moved per block: the random draws of a block go to a stack buffer first, so
/// the arithmetic loop has no serial dependency and compiles to packed SIMD.
const BLOCK: usize = 32;

/// Moves one particle: velocity (34) clamped by (37), then position (35) clamped by (38).
/// `r1`, `r2` come from the particle's own stream: per dimension, one draw per dimension
/// (`r1` from its high half, `r2` from its low half); per particle, one draw per move.
///
/// If `fresh` (the last evaluation improved on `Pbest_i`, whose row has not been written yet:
/// see [`update_pbest`]), the move writes the position it leaves into the `pbest` row as it
/// goes, and clears `fresh`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn move_particle(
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

/// The moves of a whole swarm whose random numbers are already drawn: particle `i`'s `r1` at
/// `pairs[i]` and `r2` at `pairs[n + i]` (`n` particles), or row `i` of `draws` its draws per
/// dimension. The same numbers as [`move_particle`] for each.
pub(crate) struct MoveRows<'a> {
    pub(crate) x: &'a mut [f64],
    pub(crate) v: &'a mut [f64],
    pub(crate) pbest: &'a mut [f64],
    pub(crate) fresh: &'a mut [bool],
    pub(crate) gbest: &'a [f64],
    pub(crate) bounds: &'a Bounds,
    pub(crate) k: MoveCoefficients,
    pub(crate) pairs: &'a [f64],
    pub(crate) draws: &'a [u64],
}

impl MoveRows<'_> {
    /// The moves, with the limits in registers if the box has one limit in every dimension.
    #[inline(always)]
    pub(crate) fn run(self) {
        let bounds = self.bounds;
        match bounds.same {
            Some(limit) => self.rows(Same(limit)),
            None => self.rows(PerDim::of(bounds)),
        }
    }

    #[inline(always)]
    fn rows(self, limits: impl Limits) {
        let d = self.gbest.len();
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

/// Where a solve starts: its seed and the caller's warm starts (already checked).
#[derive(Clone, Copy)]
pub(crate) struct Start<'a> {
    pub(crate) seed: u64,
    pub(crate) warm_starts: &'a [&'a [f64]],
}

/// Algorithm 2 line 2 for particle `i`: seeds its stream; places warm start `i` (clamped into
/// the box, zero velocity) if there is one, else draws the position uniformly in the box and
/// the velocity in `[−v_max, v_max]`.
#[inline(always)]
pub(crate) fn start_particle(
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
pub(crate) fn place_warm(x: &mut [f64], v: &mut [f64], w: &[f64], b: &Bounds) {
    for (j, x) in x.iter_mut().enumerate() {
        *x = w[j].max(b.lower[j]).min(b.upper[j]);
    }
    v.fill(0.0);
}

/// Algorithm 2 line 2 for one particle: position uniform in the box, velocity uniform in
/// `[−v_max, v_max]`, one draw per dimension.
#[inline(always)]
pub(crate) fn initial_draw(x: &mut [f64], v: &mut [f64], b: &Bounds, stream: &mut Stream) {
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
pub(crate) fn place(x: &mut [f64], v: &mut [f64], limits: impl Limits, draws: &[u64]) {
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
/// a compare-and-blend chain per call; these compile to single `maxsd`/`minsd`.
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
/// anyway ([`move_particle`]), and `Gbest` is copied from the position row meanwhile, which
/// saves copying a row after every improving evaluation.
#[inline(always)]
pub(crate) fn update_pbest(cost: f64, pbest_cost: &mut f64, fresh: &mut bool, first: bool) {
    // Without branches: early rounds improve about every other particle at random, which no
    // predictor learns.
    let better = first | (cost < *pbest_cost);
    *pbest_cost = if better { cost } else { *pbest_cost };
    *fresh |= better;
}

/// The first index of the lowest of `costs` (none NaN) and that cost, if it is below `bound`:
/// what a scan that takes each cost below the best so far gives.
///
/// Four scans side by side, over indices `≡ k (mod 4)`, by `scans` over the whole chunks of
/// four ([`four_scans`] or a wider version of it); each keeps its earliest lowest, and the
/// earliest of the lowest of those is the answer. One scan is a chain of dependent compares
/// through the whole swarm; four independent ones do not wait on each other.
#[inline(always)]
pub(crate) fn first_minimum_below(
    costs: &[f64],
    bound: f64,
    scans: impl FnOnce(&[[f64; 4]], f64) -> ([f64; 4], [u64; 4]),
) -> Option<(usize, f64)> {
    let (chunks, rest) = costs.as_chunks::<4>();
    let (mut best, mut at) = scans(chunks, bound);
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
pub(crate) const NO_INDEX: usize = usize::MAX;

/// The four scans of [`first_minimum_below`] over whole chunks: each scan's lowest cost and its
/// index (`NO_INDEX` if none is below `bound`).
#[inline(always)]
pub(crate) fn four_scans(chunks: &[[f64; 4]], bound: f64) -> ([f64; 4], [u64; 4]) {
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

#[cfg(test)]
mod tests {
    use super::*;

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
                    let got = first_minimum_below(&costs, bound, four_scans);
                    assert_eq!(got, scan(&costs, bound), "{costs:?} below {bound}");
                }
            }
        }
        assert_eq!(first_minimum_below(&[], 1.0, four_scans), None);
        let never = [f64::INFINITY; 5];
        assert_eq!(first_minimum_below(&never, f64::INFINITY, four_scans), None);
    }
}
