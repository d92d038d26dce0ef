//! One fuzz case, judged: the mutant is loaded and validated; a rejection must be an error that
//! names a field or a position; an accepted scenario must write itself back as TOML that loads to
//! the same scenario, and run a few steps with each controller to finite results or to
//! `SimError::Diverged`. Any panic, and any break of these rules, is a finding.
//!
//! "Names a field or a position", from the forms of `ScenarioError` (`origin:line:col: field
//! `path`: reason`, each part when known): the message starts with the origin and a colon, its
//! reason is not empty, and either its `field` parses as a `FieldPath` and the message holds
//! ``field `path`: ``, or its `line` and `column` are known, the line is within the text (at most
//! one past its last line) and the message starts with `origin:line:col: `.
//!
//! Shared by `examples/fuzz_scenarios` and `tests/scenario_fuzz.rs` (included by path).

use crate::mutate::{Corpus, Kind, mutant};
use mwmr_dmpc::sim::scenario::FieldPath;
use mwmr_dmpc::{ControllerKind, RunRecord, Scenario, ScenarioError, SimError, run};
use rayon::prelude::*;
use std::cell::RefCell;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Instant;

/// Steps of each run of an accepted mutant (its duration is cut to this many sampling periods)...
pub const RUN_STEPS: usize = 3;
/// ... or one step when it has more than this many robots.
pub const RUN_ROBOTS: usize = 16;
/// The run's budgets are cut to at most these (a scenario may validly ask for a million PSO
/// evaluations per solve, a second each, or 10⁵ plant sub-steps per step): PSO particles and
/// rounds, SQP iterations and QP iterations, the horizon, the plant's sub-steps.
pub const RUN_BUDGET: Budget = Budget {
    particles: 8,
    rounds: 3,
    sqp_iterations: 2,
    qp_iterations: 15,
    horizon: 20,
    substeps: 20,
};

/// Upper bounds on the work of a run (see [`RUN_BUDGET`]).
#[derive(Clone, Copy, Debug)]
pub struct Budget {
    /// `pso.particles`.
    pub particles: usize,
    /// `pso.iterations`.
    pub rounds: usize,
    /// `sqp.max_iterations`.
    pub sqp_iterations: usize,
    /// `sqp.qp_max_iterations`.
    pub qp_iterations: u32,
    /// `dmpc.horizon`.
    pub horizon: usize,
    /// `plant.substeps`.
    pub substeps: usize,
}

/// SQP-DMPC, a QP per agent-step, runs only the mutants of at most this many robots (the examples
/// and the 4-robot family files): on 16 and 64 robots it would take most of the harness's time.
pub const SQP_ROBOTS: usize = 4;
/// The controllers each accepted mutant runs with.
pub const CONTROLLERS: [ControllerKind; 3] = [
    ControllerKind::Pso,
    ControllerKind::Sqp,
    ControllerKind::Pid,
];
/// How many findings (panics and violations) a tally keeps, the lowest case numbers first.
pub const KEEP_FINDINGS: usize = 50;

/// A panic or a broken rule, with the input that caused it.
#[derive(Clone, Debug)]
pub struct Finding {
    /// The case number.
    pub case: u64,
    /// `panic`, `unnamed-rejection`, `late-rejection`, `not-finite`, `round-trip`.
    pub kind: &'static str,
    /// What happened.
    pub message: String,
    /// The base file.
    pub base: String,
    /// The mutant's text.
    pub text: String,
}

/// Counts over cases; adding and merging commute, so a tally is the same for any thread count.
#[derive(Clone, Debug, Default)]
pub struct Tally {
    /// Cases tried.
    pub cases: u64,
    /// Mutants made by byte edits (the rest by value edits).
    pub byte_mutants: u64,
    /// Mutants accepted by the loader.
    pub accepted: u64,
    /// Accepted mutants equal to their base file's scenario (comments, spacing): not run again.
    pub unchanged: u64,
    /// Accepted mutants whose cut-down copy ([`RUN_STEPS`], [`RUN_BUDGET`]) does not validate
    /// (e.g. a failure timed after the cut): not run.
    pub uncut: u64,
    /// Rejected as TOML (syntax).
    pub rejected_syntax: u64,
    /// Rejected by the scenario's schema (unknown keys, wrong types, missing fields).
    pub rejected_schema: u64,
    /// Rejected by `Scenario::validate` (values out of their domains, inconsistent sections).
    pub rejected_validation: u64,
    /// Rejections naming both a field and a line.
    pub named_field_and_position: u64,
    /// Rejections naming a field only.
    pub named_field_only: u64,
    /// Rejections naming a position only.
    pub named_position_only: u64,
    /// Runs, per controller of [`CONTROLLERS`]: finished with finite results.
    pub runs_ok: [u64; 3],
    /// Runs, per controller: stopped with `SimError::Diverged`.
    pub runs_diverged: [u64; 3],
    /// Panics.
    pub panics: u64,
    /// Broken rules other than panics.
    pub violations: u64,
    /// A digest of every case's outcome (order-free): equal digests, equal results.
    pub digest: u64,
    /// The first findings by case number.
    pub findings: Vec<Finding>,
    /// The slowest case (ms, case number): timing, so not part of the results.
    pub slowest: (f64, u64),
}

impl Tally {
    /// The sum of two tallies.
    pub fn merge(mut self, other: Tally) -> Tally {
        self.cases += other.cases;
        self.byte_mutants += other.byte_mutants;
        self.accepted += other.accepted;
        self.unchanged += other.unchanged;
        self.uncut += other.uncut;
        self.rejected_syntax += other.rejected_syntax;
        self.rejected_schema += other.rejected_schema;
        self.rejected_validation += other.rejected_validation;
        self.named_field_and_position += other.named_field_and_position;
        self.named_field_only += other.named_field_only;
        self.named_position_only += other.named_position_only;
        for c in 0..3 {
            self.runs_ok[c] += other.runs_ok[c];
            self.runs_diverged[c] += other.runs_diverged[c];
        }
        self.panics += other.panics;
        self.violations += other.violations;
        self.digest = self.digest.wrapping_add(other.digest);
        self.findings.extend(other.findings);
        self.findings.sort_by_key(|f| f.case);
        self.findings.truncate(KEEP_FINDINGS);
        if other.slowest.0 > self.slowest.0 {
            self.slowest = other.slowest;
        }
        self
    }

    /// Runs = accepted, changed mutants × controllers.
    pub fn runs(&self) -> u64 {
        self.runs_ok.iter().chain(&self.runs_diverged).sum()
    }

    /// Rejected mutants.
    pub fn rejected(&self) -> u64 {
        self.rejected_syntax + self.rejected_schema + self.rejected_validation
    }
}

/// Cases `cases` of the run seeded `seed`, in parallel over the current rayon pool.
pub fn run_cases(corpus: &Corpus, seed: u64, cases: std::ops::Range<u64>) -> Tally {
    install_quiet_panic_hook();
    cases
        .into_par_iter()
        .fold(Tally::default, |mut tally, case| {
            one_case(corpus, seed, case, &mut tally);
            tally
        })
        .reduce(Tally::default, Tally::merge)
}

thread_local! {
    static LAST_PANIC: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// Keeps panics quiet and records the last one's message and place for the case's finding.
pub fn install_quiet_panic_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        std::panic::set_hook(Box::new(|info| {
            LAST_PANIC.with(|p| *p.borrow_mut() = Some(info.to_string()));
        }));
    });
}

/// What became of one case, for the tally.
enum Outcome {
    Accepted {
        unchanged: bool,
        uncut: bool,
        runs: [RunEnd; 3],
    },
    Rejected {
        stage: Stage,
        named: Named,
    },
}

#[derive(Clone, Copy)]
enum RunEnd {
    Skipped,
    Ok,
    Diverged,
}

#[derive(Clone, Copy, Debug, Hash)]
enum Stage {
    Syntax,
    Schema,
    Validation,
}

#[derive(Clone, Copy, Debug, Hash)]
enum Named {
    FieldAndPosition,
    Field,
    Position,
}

/// A broken rule: its kind and message.
type Broken = (&'static str, String);

fn one_case(corpus: &Corpus, seed: u64, case: u64, tally: &mut Tally) {
    let start = Instant::now();
    let m = mutant(corpus, seed, case);
    let base = &corpus.bases[m.base];
    let result = catch_unwind(AssertUnwindSafe(|| judge(corpus, Some(m.base), &m.text)));
    tally.cases += 1;
    tally.byte_mutants += u64::from(m.kind == Kind::Bytes);
    let finding = |kind: &'static str, message: String| Finding {
        case,
        kind,
        message,
        base: base.name.clone(),
        text: m.text.clone(),
    };
    let key = match result {
        Ok(Ok(Outcome::Accepted {
            unchanged,
            uncut,
            runs,
        })) => {
            tally.accepted += 1;
            tally.unchanged += u64::from(unchanged);
            tally.uncut += u64::from(uncut);
            let mut key = 1u64;
            for (c, end) in runs.iter().enumerate() {
                match end {
                    RunEnd::Skipped => {}
                    RunEnd::Ok => tally.runs_ok[c] += 1,
                    RunEnd::Diverged => tally.runs_diverged[c] += 1,
                }
                key = key * 3 + *end as u64;
            }
            key
        }
        Ok(Ok(Outcome::Rejected { stage, named })) => {
            match stage {
                Stage::Syntax => tally.rejected_syntax += 1,
                Stage::Schema => tally.rejected_schema += 1,
                Stage::Validation => tally.rejected_validation += 1,
            }
            match named {
                Named::FieldAndPosition => tally.named_field_and_position += 1,
                Named::Field => tally.named_field_only += 1,
                Named::Position => tally.named_position_only += 1,
            }
            100 + 10 * stage as u64 + named as u64
        }
        Ok(Err((kind, message))) => {
            tally.violations += 1;
            tally.findings.push(finding(kind, message));
            1000
        }
        Err(payload) => {
            tally.panics += 1;
            let message = LAST_PANIC
                .with(|p| p.borrow_mut().take())
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic without a message".into());
            tally.findings.push(finding("panic", message));
            2000
        }
    };
    tally.findings.sort_by_key(|f| f.case);
    tally.findings.truncate(KEEP_FINDINGS);
    tally.digest = tally.digest.wrapping_add(mix(case, key));
    let ms = start.elapsed().as_secs_f64() * 1e3;
    if ms > tally.slowest.0 {
        tally.slowest = (ms, case);
    }
}

fn mix(case: u64, key: u64) -> u64 {
    let mut z = case.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ key.wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 30)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

fn judge(corpus: &Corpus, base: Option<usize>, text: &str) -> Result<Outcome, Broken> {
    let origin = "mutant.toml";
    let scenario = match Scenario::from_toml_str(text, origin) {
        Ok(s) => s,
        Err(e) => {
            let named = names_field_or_position(&e, text, origin).ok_or_else(|| {
                (
                    "unnamed-rejection",
                    format!("an error naming neither a field nor a position: {e}"),
                )
            })?;
            return Ok(Outcome::Rejected {
                stage: stage_of(text),
                named,
            });
        }
    };
    round_trip(&scenario)?;
    let unchanged = base.is_some_and(|b| scenario == corpus.bases[b].scenario);
    let mut runs = [RunEnd::Skipped; 3];
    if !unchanged {
        let short = shortened(&scenario);
        // A cut that no longer validates (an event after the cut end, say) is not run.
        if short.validate().is_err() {
            return Ok(Outcome::Accepted {
                unchanged,
                uncut: true,
                runs,
            });
        }
        for (c, kind) in CONTROLLERS.into_iter().enumerate() {
            if kind == ControllerKind::Sqp && short.robots.len() > SQP_ROBOTS {
                continue;
            }
            runs[c] = match run(&short, kind, short.seed, &mut |_, _| true) {
                Ok(record) => {
                    finite_record(&record, short.steps())
                        .map_err(|m| ("not-finite", format!("{}: {m}", kind.as_str())))?;
                    RunEnd::Ok
                }
                Err(SimError::Diverged { .. }) => RunEnd::Diverged,
                Err(e) => {
                    return Err((
                        "late-rejection",
                        format!("validated, then {} failed: {e}", kind.as_str()),
                    ));
                }
            };
        }
    }
    Ok(Outcome::Accepted {
        unchanged,
        uncut: false,
        runs,
    })
}

/// Case `case`'s mutant and what became of it, for replaying one case by hand.
pub fn describe(corpus: &Corpus, seed: u64, case: u64) -> String {
    let m = mutant(corpus, seed, case);
    let outcome = describe_text(corpus, Some(m.base), &m.text);
    let base = &corpus.bases[m.base].name;
    format!(
        "# case {case} from {base} ({:?} edits)\n{}\n# {outcome}",
        m.kind, m.text
    )
}

/// What becomes of `text` (a mutant of base `base`, or any text), judged as a case.
pub fn describe_text(corpus: &Corpus, base: Option<usize>, text: &str) -> String {
    install_quiet_panic_hook();
    match catch_unwind(AssertUnwindSafe(|| judge(corpus, base, text))) {
        Ok(Ok(Outcome::Accepted { unchanged, .. })) => format!("accepted (unchanged: {unchanged})"),
        Ok(Ok(Outcome::Rejected { stage, named })) => {
            let e = Scenario::from_toml_str(text, "mutant.toml").err();
            let message = e.map(|e| e.message).unwrap_or_default();
            format!("rejected ({stage:?}, {named:?}): {message}")
        }
        Ok(Err((kind, message))) => format!("{kind}: {message}"),
        Err(_) => {
            let message = LAST_PANIC.with(|p| p.borrow_mut().take());
            format!("panic: {}", message.unwrap_or_default())
        }
    }
}

/// The rule on rejections (module docs); `None` when it is broken.
fn names_field_or_position(e: &ScenarioError, text: &str, origin: &str) -> Option<Named> {
    let d = &e.detail;
    if !e.message.starts_with(&format!("{origin}:")) || d.reason.trim().is_empty() {
        return None;
    }
    let field = d.field.as_deref().is_some_and(|f| {
        FieldPath::parse(f).is_ok() && e.message.contains(&format!("field `{f}`: "))
    });
    let lines = text.lines().count() + 1;
    let position = match (d.line, d.column) {
        (Some(l), Some(c)) => {
            (1..=lines).contains(&l)
                && c >= 1
                && e.message.starts_with(&format!("{origin}:{l}:{c}: "))
        }
        _ => false,
    };
    match (field, position) {
        (true, true) => Some(Named::FieldAndPosition),
        (true, false) => Some(Named::Field),
        (false, true) => Some(Named::Position),
        (false, false) => None,
    }
}

/// Which stage rejected `text` (one more parse, on rejected mutants only).
fn stage_of(text: &str) -> Stage {
    match toml::from_str::<toml::Table>(text) {
        Err(_) => Stage::Syntax,
        Ok(table) => match toml::Value::Table(table).try_into::<Scenario>() {
            Err(_) => Stage::Schema,
            Ok(_) => Stage::Validation,
        },
    }
}

/// An accepted scenario writes itself as TOML that loads back to the same scenario.
fn round_trip(s: &Scenario) -> Result<(), Broken> {
    let text = s
        .to_toml_string()
        .map_err(|e| ("round-trip", format!("cannot be written back: {e}")))?;
    match Scenario::from_toml_str(&text, "written.toml") {
        Ok(back) if back == *s => Ok(()),
        Ok(_) => Err((
            "round-trip",
            "written back and read again, it is another scenario".into(),
        )),
        Err(e) => Err((
            "round-trip",
            format!("written back, it no longer loads: {e}"),
        )),
    }
}

/// `s` cut to [`RUN_STEPS`] steps (one beyond [`RUN_ROBOTS`] robots) and the budgets of [`RUN_BUDGET`].
fn shortened(s: &Scenario) -> Scenario {
    let mut short = s.clone();
    let steps = if short.robots.len() > RUN_ROBOTS {
        1
    } else {
        RUN_STEPS
    };
    if short.steps() > steps {
        short.duration = steps as f64 * short.robot.sample_time;
    }
    let b = RUN_BUDGET;
    short.pso.particles = short.pso.particles.min(b.particles);
    short.pso.iterations = short.pso.iterations.min(b.rounds);
    short.sqp.max_iterations = short.sqp.max_iterations.min(b.sqp_iterations);
    short.sqp.qp_max_iterations = short.sqp.qp_max_iterations.min(b.qp_iterations);
    short.dmpc.horizon = short.dmpc.horizon.min(b.horizon);
    short.plant.substeps = short.plant.substeps.min(b.substeps);
    short
}

/// Every summary figure finite (an absent minimum distance is fine), every recorded state,
/// torque, target, error, velocity and consensus error finite, distances and clearances finite or
/// `+∞` (none in range), and the record as long as the run.
fn finite_record(r: &RunRecord, steps: usize) -> Result<(), String> {
    let s = &r.summary;
    let figures = [
        ("rms.x", s.rms.x),
        ("rms.y", s.rms.y),
        ("rms.theta", s.rms.theta),
        ("consensus_error.mean", s.consensus_error.mean),
        ("consensus_error.final", s.consensus_error.final_),
        ("consensus_error.max", s.consensus_error.max),
        ("min_robot_distance", s.min_robot_distance.unwrap_or(0.0)),
        (
            "min_obstacle_clearance",
            s.min_obstacle_clearance.unwrap_or(0.0),
        ),
        (
            "control.mean_abs_torque_change",
            s.control.mean_abs_torque_change,
        ),
        ("control.max_wheel_speed", s.control.max_wheel_speed),
        ("solve_time_us.max", s.solve_time_us.max),
        ("wall_time_s", s.wall_time_s),
    ];
    for (name, v) in figures {
        if !v.is_finite() {
            return Err(format!("summary {name} = {v}"));
        }
    }
    if r.states.len() != steps + 1 || r.torques.len() != steps {
        return Err(format!(
            "{} states and {} torques for {steps} steps",
            r.states.len(),
            r.torques.len()
        ));
    }
    let finite = |v: f64| v.is_finite();
    let series: [(&str, bool); 9] = [
        ("time", r.time.iter().all(|v| finite(*v))),
        (
            "states",
            r.states
                .iter()
                .flatten()
                .all(|x| x.to_array().iter().all(|v| finite(*v))),
        ),
        (
            "torques",
            r.torques
                .iter()
                .flatten()
                .all(|u| u.iter().all(|v| finite(*v))),
        ),
        (
            "desired",
            r.desired
                .iter()
                .flatten()
                .all(|p| p.iter().all(|v| finite(*v))),
        ),
        (
            "errors",
            r.errors
                .iter()
                .flatten()
                .all(|p| p.iter().all(|v| finite(*v))),
        ),
        (
            "velocities",
            r.velocities
                .iter()
                .flatten()
                .all(|p| p.iter().all(|v| finite(*v))),
        ),
        (
            "consensus_error",
            r.consensus_error.iter().all(|v| finite(*v)),
        ),
        (
            "nearest",
            r.nearest
                .iter()
                .flatten()
                .chain(r.clearances.iter().flatten())
                .all(|v| !v.is_nan() && *v > f64::NEG_INFINITY),
        ),
        (
            "solve_time_us",
            r.solve_time_us.iter().flatten().all(|v| finite(*v)),
        ),
    ];
    match series.iter().find(|(_, ok)| !ok) {
        Some((name, _)) => Err(format!("the record's {name} are not all finite")),
        None => Ok(()),
    }
}
