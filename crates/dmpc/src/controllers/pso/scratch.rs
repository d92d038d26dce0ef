//! PSO-DMPC's solve scratch, the swarm ([`Pso`]) and the polish's buffers ([`Refiner`]), held
//! by the thread that solves rather than by each robot. Every solve resets what it reads, so
//! a result does not depend on which scratch it got; a fleet then works in its threads'
//! scratch (about 80 kB each) instead of its robots' (80 MB for 1,000, far beyond the cache).

use super::refine::Refiner;
use mwmr_model::{RobotModel, RobotParams};
use mwmr_pso::{Pso, PsoError, PsoOptions};
use std::cell::RefCell;

/// Most scratches a thread keeps (one per shape in use; a fleet has one shape).
const MAX_SPARES: usize = 4;

/// What fixes a scratch's sizes and contents: controllers of equal shapes share scratch.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Shape {
    pub(super) options: PsoOptions,
    /// The swarm's dimension and box.
    pub(super) dim: usize,
    pub(super) bounds: (f64, f64),
    /// The polish's horizon and steps (warm, cold), if it polishes.
    pub(super) refine: Option<(usize, usize, usize)>,
    /// The model the polish linearizes (a model is a function of its parameters).
    pub(super) params: RobotParams,
}

/// A swarm and the polish's buffers, for one [`Shape`].
pub(super) struct Scratch {
    shape: Shape,
    pub(super) pso: Pso,
    pub(super) refiner: Option<Refiner>,
}

impl Scratch {
    /// A scratch of `shape`, the polish linearizing `model`.
    ///
    /// ## Errors
    /// What [`Pso::new`] finds wrong with the options or the box.
    pub(super) fn new(shape: &Shape, model: &RobotModel) -> Result<Self, PsoError> {
        let (lo, hi) = shape.bounds;
        Ok(Self {
            pso: Pso::new(
                &vec![lo; shape.dim],
                &vec![hi; shape.dim],
                shape.options.clone(),
            )?,
            refiner: shape
                .refine
                .map(|(horizon, steps, cold)| Refiner::new(model.clone(), horizon, steps, cold)),
            shape: shape.clone(),
        })
    }
}

thread_local! {
    static SPARES: RefCell<Vec<Box<Scratch>>> = const { RefCell::new(Vec::new()) };
}

/// Gives `scratch` to this thread's spares (the oldest dropped beyond [`MAX_SPARES`]).
pub(super) fn give(scratch: Box<Scratch>) {
    SPARES.with_borrow_mut(|spares| {
        if spares.len() >= MAX_SPARES {
            spares.remove(0);
        }
        spares.push(scratch);
    });
}

/// Runs `f` with a scratch of `shape`: this thread's spare, or a new one when it has none
/// (its first solve, or a solve started inside another on the same thread).
///
/// ## Errors
/// As [`Scratch::new`].
pub(super) fn with_scratch<R>(
    shape: &Shape,
    model: &RobotModel,
    f: impl FnOnce(&mut Scratch) -> R,
) -> Result<R, PsoError> {
    let spare = SPARES.with_borrow_mut(|spares| {
        let i = spares.iter().position(|s| &s.shape == shape)?;
        Some(spares.swap_remove(i))
    });
    let mut scratch = match spare {
        Some(s) => s,
        None => Box::new(Scratch::new(shape, model)?),
    };
    let result = f(&mut scratch);
    give(scratch);
    Ok(result)
}
