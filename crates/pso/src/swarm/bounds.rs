//! The box `lower ≤ x ≤ upper` of (38) and the velocity limits (37) derived from it, and the
//! two ways the moves read them: one [`Limit`] shared by every dimension ([`Same`], kept in
//! registers) or one per dimension ([`PerDim`]). The same numbers either way.

use std::ops::Range;

use crate::error::PsoError;

/// Box bounds and the per-dimension velocity limits derived from them (`vmin = −vmax` and the
/// widths are stored, not recomputed in every move and draw).
#[derive(Debug)]
pub(crate) struct Bounds {
    pub(crate) lower: Vec<f64>,
    pub(crate) upper: Vec<f64>,
    /// `upper − lower`.
    pub(crate) width: Vec<f64>,
    pub(crate) vmax: Vec<f64>,
    pub(crate) vmin: Vec<f64>,
    /// The limits shared by every dimension, if the box has the same bounds in all of them
    /// (the DMPC agent's input box does): moves and draws then keep them in registers instead
    /// of loading four numbers per dimension. The same numbers either way.
    pub(crate) same: Option<Limit>,
}

/// One dimension's limits: the box `[lo, hi]`, its width and the velocity limits (37).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Limit {
    pub(crate) lo: f64,
    pub(crate) hi: f64,
    pub(crate) width: f64,
    pub(crate) vmin: f64,
    pub(crate) vmax: f64,
}

/// The limits of a run of dimensions, [`Same`] for all or [`PerDim`].
pub(crate) trait Limits: Copy {
    /// The limits of dimensions `range` (of those this covers).
    fn range(self, range: Range<usize>) -> Self;
    /// The limits of the `j`-th dimension covered.
    fn at(&self, j: usize) -> Limit;
}

/// One [`Limit`] for every dimension.
#[derive(Clone, Copy)]
pub(crate) struct Same(pub(crate) Limit);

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
pub(crate) struct PerDim<'a> {
    lo: &'a [f64],
    hi: &'a [f64],
    width: &'a [f64],
    vmin: &'a [f64],
    vmax: &'a [f64],
}

impl<'a> PerDim<'a> {
    pub(crate) fn of(b: &'a Bounds) -> Self {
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
    /// The box, checked ([`check_bounds`]), and its derived limits.
    pub(crate) fn new(lower: &[f64], upper: &[f64], velocity_limit: f64) -> Result<Self, PsoError> {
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
    pub(crate) fn derive(&mut self, velocity_limit: f64) {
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

/// Bounds of equal, non-zero lengths, finite, with `lower[j] ≤ upper[j]` and a finite width.
pub(crate) fn check_bounds(lower: &[f64], upper: &[f64]) -> Result<(), PsoError> {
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
