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

/// Checks that a scratch of `shape` can be made, leaving one in this thread's spares: a fleet's
/// robots, built on one thread, then check their shared shape once.
///
/// ## Errors
/// As [`Scratch::new`].
pub(super) fn prepare(shape: &Shape, model: &RobotModel) -> Result<(), PsoError> {
    let held = SPARES.with_borrow(|spares| spares.iter().any(|s| &s.shape == shape));
    if !held {
        give(Box::new(Scratch::new(shape, model)?));
    }
    Ok(())
}

/// Gives `scratch` to this thread's spares (the oldest dropped beyond [`MAX_SPARES`]).
fn give(scratch: Box<Scratch>) {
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

#[cfg(test)]
mod tests {
    use crate::controller::{Controller, Observation, Plan};
    use crate::controllers::pso::PsoDmpc;
    use crate::reference::Reference;
    use crate::settings::DmpcSettings;
    use mwmr_model::{Pose, RobotModel, RobotParams, State};
    use mwmr_pso::PsoOptions;

    /// A leader starting at `x` with `particles` particles, and where its plans took it.
    struct Leader(PsoDmpc, State);

    impl Leader {
        fn new(x: f64, particles: usize) -> Self {
            let model = RobotModel::new(RobotParams::default()).expect("model");
            let options = PsoOptions {
                particles,
                ..PsoOptions::default()
            };
            let c = PsoDmpc::new(1, model, &DmpcSettings::default(), &options, 3).expect("c");
            Self(c, State::new(Pose::new(x, 0.3, 0.2), Default::default()))
        }

        fn solve(&mut self, step: u64) -> Plan {
            let reference = Reference::Line {
                start: [0.0, 0.0],
                velocity: [0.5, 0.0],
                heading: 0.0,
            };
            let obs = Observation {
                id: 1,
                step,
                time: step as f64 * 0.025,
                state: &self.1,
                offset: [0.0, 0.0],
                reference: Some(&reference),
                inbox: &[],
                obstacles: &[],
            };
            let mut plan = Plan::default();
            self.0.solve(&obs, &mut plan);
            self.1 = plan.states[1];
            plan
        }
    }

    const LEADERS: [(f64, usize); 3] = [(0.0, 50), (1.0, 50), (0.0, 30)];

    #[test]
    fn a_solve_gives_the_same_plan_whoever_used_the_threads_scratch_before() {
        // Alone, each on a thread of its own (a fresh scratch).
        let alone: Vec<Vec<Plan>> = LEADERS
            .map(|(x, p)| {
                std::thread::spawn(move || {
                    let mut l = Leader::new(x, p);
                    (0..4).map(|k| l.solve(k)).collect()
                })
                .join()
                .expect("thread")
            })
            .into();
        // In turn on one thread: the first two share a shape, the third has its own.
        let mut leaders = LEADERS.map(|(x, p)| Leader::new(x, p));
        let mut interleaved = vec![Vec::new(); 3];
        for k in 0..4 {
            for (l, plans) in leaders.iter_mut().zip(&mut interleaved) {
                plans.push(l.solve(k));
            }
        }
        assert_eq!(alone, interleaved);
        // The swarm does shape the plan, so a scratch mixed up would show.
        assert_ne!(alone[0], alone[2]);
    }
}
