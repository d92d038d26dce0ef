//! Controller comparison over seeds: the paper's RMS tables (4, 7, 10) as mean ± std of our runs.
//!
//! [`compare`] runs [`crate::sim::run::run`] for every (controller, seed), one after the other (each
//! run already spreads its agents over the rayon pool, and running them in sequence keeps the
//! order of `on_run` calls and of the records fixed). A run that fails — a controller not
//! available in this build, an invalid setting, even a panic inside a controller — is recorded
//! as failed with its message; the other controllers are still reported. Only an interruption
//! (`on_run` or `on_step` returning false) stops the comparison.
//!
//! Statistics: mean and sample standard deviation (`n − 1` in the denominator; 0 for a single
//! run) over the successful runs of each controller.

use crate::settings::ControllerKind;
use crate::sim::error::SimError;
use crate::sim::metrics::{Rms, Summary};
use crate::sim::paper::{PaperTable, paper_table};
use crate::sim::run::run;
use crate::sim::scenario::Scenario;
use serde::Serialize;

/// Mean and sample standard deviation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct MeanStd {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for one value).
    pub std: f64,
}

impl MeanStd {
    /// Of `values`; `None` when empty.
    pub fn of(values: &[f64]) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let std = if values.len() > 1 {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
        Some(Self { mean, std })
    }
}

/// One run, flat (a row of a data frame).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunRow {
    /// Controller name.
    pub controller: String,
    /// Seed.
    pub seed: u64,
    /// Whether the run completed.
    pub ok: bool,
    /// The error of a failed run.
    pub error: Option<String>,
    /// RMS error along x (m).
    pub rms_x: Option<f64>,
    /// RMS error along y (m).
    pub rms_y: Option<f64>,
    /// RMS heading error (rad).
    pub rms_theta: Option<f64>,
    /// Mean consensus error (m²).
    pub consensus_mean: Option<f64>,
    /// Final consensus error (m²).
    pub consensus_final: Option<f64>,
    /// Smallest distance between two robots (m).
    pub min_robot_distance: Option<f64>,
    /// Smallest clearance to an obstacle (m).
    pub min_obstacle_clearance: Option<f64>,
    /// Safety violations (see [`crate::sim::metrics`]).
    pub safety_violations: Option<usize>,
    /// Solver fallbacks.
    pub solver_fallbacks: Option<usize>,
    /// Mean solve time per agent-step (µs).
    pub solve_time_mean_us: Option<f64>,
    /// Wall time of the run (s).
    pub wall_time_s: Option<f64>,
}

impl RunRow {
    fn from_summary(s: &Summary) -> Self {
        Self {
            controller: s.controller.clone(),
            seed: s.seed,
            ok: true,
            error: None,
            rms_x: Some(s.rms.x),
            rms_y: Some(s.rms.y),
            rms_theta: Some(s.rms.theta),
            consensus_mean: Some(s.consensus_error.mean),
            consensus_final: Some(s.consensus_error.final_),
            min_robot_distance: s.min_robot_distance,
            min_obstacle_clearance: s.min_obstacle_clearance,
            safety_violations: Some(s.safety_violations),
            solver_fallbacks: Some(s.solver_fallbacks),
            solve_time_mean_us: Some(s.solve_time_us.mean),
            wall_time_s: Some(s.wall_time_s),
        }
    }

    fn failed(controller: ControllerKind, seed: u64, error: String) -> Self {
        Self {
            controller: controller.as_str().to_owned(),
            seed,
            ok: false,
            error: Some(error),
            rms_x: None,
            rms_y: None,
            rms_theta: None,
            consensus_mean: None,
            consensus_final: None,
            min_robot_distance: None,
            min_obstacle_clearance: None,
            safety_violations: None,
            solver_fallbacks: None,
            solve_time_mean_us: None,
            wall_time_s: None,
        }
    }
}

/// One controller's statistics over the seeds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ControllerStats {
    /// The controller.
    pub controller: ControllerKind,
    /// Runs that completed.
    pub completed: usize,
    /// Runs that failed.
    pub failed: usize,
    /// The first failure's message, if any run failed.
    pub error: Option<String>,
    /// RMS x (m) over the completed runs.
    pub rms_x: Option<MeanStd>,
    /// RMS y (m).
    pub rms_y: Option<MeanStd>,
    /// RMS θ (rad).
    pub rms_theta: Option<MeanStd>,
    /// Mean consensus error (m²).
    pub consensus_mean: Option<MeanStd>,
    /// Smallest robot distance (m).
    pub min_robot_distance: Option<MeanStd>,
    /// Smallest obstacle clearance (m).
    pub min_obstacle_clearance: Option<MeanStd>,
    /// Safety violations.
    pub safety_violations: Option<MeanStd>,
    /// Solver fallbacks.
    pub solver_fallbacks: Option<MeanStd>,
    /// The paper's RMS errors for this controller, when the scenario names its table.
    pub paper: Option<Rms>,
}

/// The result of [`compare`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// Scenario name.
    pub scenario: String,
    /// The seeds run.
    pub seeds: Vec<u64>,
    /// Per controller, in the order asked.
    pub controllers: Vec<ControllerStats>,
    /// Every run, flat, controller-major.
    pub runs: Vec<RunRow>,
    /// The paper's table for this scenario (`paper_table` key), if any.
    pub paper: Option<PaperTable>,
}

/// Runs every controller on every seed and gathers the statistics. `on_run(controller, seed)`
/// is called before each run; returning false stops the comparison.
///
/// ## Errors
/// [`SimError::Interrupted`] when `on_run` returns false. Failing runs are not errors: they
/// are reported in the [`Comparison`].
pub fn compare(
    scenario: &Scenario,
    controllers: &[ControllerKind],
    seeds: &[u64],
    on_run: &mut dyn FnMut(ControllerKind, u64) -> bool,
) -> Result<Comparison, SimError> {
    compare_with_progress(scenario, controllers, seeds, on_run, &mut |_, _| true)
}

/// [`compare`] with an `on_step(steps done, total)` callback passed to each run (for progress
/// bars and Ctrl-C); returning false stops the comparison.
///
/// ## Errors
/// [`SimError::Interrupted`] when a callback returns false.
pub fn compare_with_progress(
    scenario: &Scenario,
    controllers: &[ControllerKind],
    seeds: &[u64],
    on_run: &mut dyn FnMut(ControllerKind, u64) -> bool,
    on_step: &mut dyn FnMut(usize, usize) -> bool,
) -> Result<Comparison, SimError> {
    compare_runs(scenario, controllers, seeds, on_run, &mut |c, seed| {
        run(scenario, c, seed, &mut *on_step).map(|r| r.summary)
    })
}

/// One run of the comparison: `(controller, seed) -> summary`.
type Runner<'a> = dyn FnMut(ControllerKind, u64) -> Result<Summary, SimError> + 'a;

fn compare_runs(
    scenario: &Scenario,
    controllers: &[ControllerKind],
    seeds: &[u64],
    on_run: &mut dyn FnMut(ControllerKind, u64) -> bool,
    runner: &mut Runner<'_>,
) -> Result<Comparison, SimError> {
    let paper = scenario.paper_table.and_then(paper_table);
    let mut runs = Vec::new();
    let mut stats = Vec::new();
    for &controller in controllers {
        let mut summaries = Vec::new();
        let mut first_error = None;
        let mut failed = 0;
        for &seed in seeds {
            if !on_run(controller, seed) {
                return Err(SimError::Interrupted);
            }
            // A baseline that panics is reported like one that errs: the comparison of the
            // others must not be lost with it.
            let outcome =
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| runner(controller, seed)));
            let result = match outcome {
                Ok(r) => r.map_err(|e| match e {
                    SimError::Interrupted => None,
                    other => Some(other.to_string()),
                }),
                Err(payload) => Err(Some(panic_message(payload.as_ref()))),
            };
            match result {
                Ok(summary) => {
                    runs.push(RunRow::from_summary(&summary));
                    summaries.push(summary);
                }
                Err(None) => return Err(SimError::Interrupted),
                Err(Some(message)) => {
                    failed += 1;
                    if first_error.is_none() {
                        first_error = Some(message.clone());
                    }
                    runs.push(RunRow::failed(controller, seed, message));
                }
            }
        }
        let of = |f: &dyn Fn(&Summary) -> Option<f64>| {
            MeanStd::of(&summaries.iter().filter_map(f).collect::<Vec<_>>())
        };
        stats.push(ControllerStats {
            controller,
            completed: summaries.len(),
            failed,
            error: first_error,
            rms_x: of(&|s| Some(s.rms.x)),
            rms_y: of(&|s| Some(s.rms.y)),
            rms_theta: of(&|s| Some(s.rms.theta)),
            consensus_mean: of(&|s| Some(s.consensus_error.mean)),
            min_robot_distance: of(&|s| s.min_robot_distance),
            min_obstacle_clearance: of(&|s| s.min_obstacle_clearance),
            safety_violations: of(&|s| Some(s.safety_violations as f64)),
            solver_fallbacks: of(&|s| Some(s.solver_fallbacks as f64)),
            paper: paper.as_ref().and_then(|p| p.rms(controller)),
        });
    }
    Ok(Comparison {
        scenario: scenario.name.clone(),
        seeds: seeds.to_vec(),
        controllers: stats,
        runs,
        paper,
    })
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    let text = payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_owned());
    format!("the run panicked: {text}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn mean_std_of_known_values() {
        // 2, 4, 4, 4, 5, 5, 7, 9: mean 5, sample variance 32/7.
        let m = MeanStd::of(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]).expect("non-empty");
        assert_relative_eq!(m.mean, 5.0);
        assert_relative_eq!(m.std, (32.0f64 / 7.0).sqrt());
        let one = MeanStd::of(&[3.0]).expect("non-empty");
        assert_relative_eq!(one.std, 0.0);
        assert!(MeanStd::of(&[]).is_none());
    }

    fn summary(controller: ControllerKind, seed: u64, x: f64) -> Summary {
        Summary {
            scenario: "s".into(),
            controller: controller.as_str().into(),
            seed,
            robots: 2,
            steps: 1,
            rms: Rms {
                x,
                y: 2.0 * x,
                theta: 0.1,
            },
            consensus_error: Default::default(),
            min_robot_distance: Some(1.0),
            min_obstacle_clearance: None,
            safety_violations: 0,
            solver_fallbacks: seed as usize,
            warnings: Vec::new(),
            control: Default::default(),
            messages: Default::default(),
            failures: Vec::new(),
            solve_time_us: Default::default(),
            wall_time_s: 0.0,
        }
    }

    #[test]
    fn failing_and_panicking_controllers_are_reported_the_others_kept() {
        let scenario = Scenario {
            paper_table: Some(7),
            ..Scenario::default()
        };
        let mut calls = Vec::new();
        let mut runner = |c: ControllerKind, seed: u64| match c {
            ControllerKind::Pso => Ok(summary(c, seed, seed as f64)),
            ControllerKind::Sqp => Err(crate::DmpcError::InvalidSetting {
                field: "sqp.x",
                expected: "something",
            }
            .into()),
            ControllerKind::Pid => panic!("not implemented"),
        };
        let c = compare_runs(
            &scenario,
            &ControllerKind::ALL,
            &[1, 2, 3],
            &mut |c, s| {
                calls.push((c, s));
                true
            },
            &mut runner,
        )
        .expect("a comparison");
        assert_eq!(calls.len(), 9);
        assert_eq!(c.runs.len(), 9);
        let pso = &c.controllers[0];
        assert_eq!((pso.completed, pso.failed), (3, 0));
        let x = pso.rms_x.expect("stats");
        assert_relative_eq!(x.mean, 2.0);
        assert_relative_eq!(x.std, 1.0);
        assert_relative_eq!(pso.rms_y.expect("stats").mean, 4.0);
        assert_relative_eq!(pso.paper.expect("Table 7").x, 0.0408);
        let sqp = &c.controllers[1];
        assert_eq!((sqp.completed, sqp.failed), (0, 3));
        assert!(sqp.error.as_deref().unwrap_or("").contains("sqp.x"));
        assert!(sqp.rms_x.is_none());
        let pid = &c.controllers[2];
        assert_eq!(pid.failed, 3);
        assert!(
            pid.error
                .as_deref()
                .unwrap_or("")
                .contains("not implemented")
        );
        assert!(!c.runs[3].ok && c.runs[3].rms_x.is_none());
    }

    #[test]
    fn interruption_stops_the_comparison() {
        let scenario = Scenario::default();
        let mut runner = |c: ControllerKind, seed: u64| {
            if seed == 2 {
                Err(SimError::Interrupted)
            } else {
                Ok(summary(c, seed, 1.0))
            }
        };
        let r = compare_runs(
            &scenario,
            &[ControllerKind::Pso],
            &[1, 2],
            &mut |_, _| true,
            &mut runner,
        );
        assert!(matches!(r, Err(SimError::Interrupted)));
        let r = compare_runs(
            &scenario,
            &[ControllerKind::Pso],
            &[1],
            &mut |_, _| false,
            &mut runner,
        );
        assert!(matches!(r, Err(SimError::Interrupted)));
    }
}
