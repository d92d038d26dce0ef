//! The three controllers behind [`crate::Controller`]: the paper's PSO-DMPC and its two
//! baselines, SQP-DMPC (clarabel) and PID.
//!
//! A new controller is a module here implementing [`crate::Controller`], its settings in
//! `settings/`, and a [`crate::ControllerKind`] variant that the harness's `build_controller`
//! maps to it (see `docs/architecture.md`).

pub mod pid;
pub mod pso;
pub mod sqp;

pub use pid::PidController;
pub use pso::PsoDmpc;
pub use sqp::SqpController;
