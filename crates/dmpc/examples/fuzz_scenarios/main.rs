//! The scenario fuzz harness (issue 17): a million mutants of the real scenario files, loaded,
//! validated and, when accepted, run a few steps with each controller. Zero panics, every
//! rejection an error naming a field or a position, no NaN or infinity in an accepted run.
//!
//! ```sh
//! cargo run --release -p mwmr-dmpc --example fuzz_scenarios -- --cases 1000000 [--seed S]
//!     [--threads N] [--from K] [--out DIR] [--show] [--check FILE]
//! ```
//! `--from K` starts at case K; `--show` prints each case's mutant and outcome instead (to replay
//! one: `--from K --cases 1 --show`); `--check FILE` judges one file as a case. Findings (each with its
//! mutated input) go to `DIR/case-<n>.toml` (default `fuzz-findings/`); the exit status is 1 when
//! there is any. The tally and its digest do not depend on `--threads`. docs/testing.md has the
//! rules and the figures.

mod check;
mod mutate;

use check::{CONTROLLERS, RUN_BUDGET, RUN_ROBOTS, RUN_STEPS, SQP_ROBOTS, Tally, run_cases};
use mutate::Corpus;
use std::time::Instant;

struct Args {
    cases: u64,
    seed: u64,
    from: u64,
    threads: usize,
    out: std::path::PathBuf,
    show: bool,
    check: Option<std::path::PathBuf>,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        cases: 10_000,
        seed: 0,
        from: 0,
        threads: 0,
        out: "fuzz-findings".into(),
        show: false,
        check: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        let number = |v: String| v.parse::<u64>().map_err(|e| format!("{flag}: {e}"));
        match flag.as_str() {
            "--cases" => args.cases = number(value()?)?,
            "--seed" => args.seed = number(value()?)?,
            "--from" => args.from = number(value()?)?,
            "--threads" => args.threads = number(value()?)? as usize,
            "--out" => args.out = value()?.into(),
            "--show" => args.show = true,
            "--check" => args.check = Some(value()?.into()),
            other => {
                return Err(format!(
                    "unknown argument `{other}`: expected --cases N, --seed S, --from K, \
                     --threads N, --out DIR, --show, --check FILE"
                ));
            }
        }
    }
    Ok(args)
}

fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("fuzz_scenarios: {e}");
            std::process::exit(2);
        }
    };
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    let corpus = Corpus::load(&root);
    if let Some(file) = &args.check {
        let text = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{file:?}: {e}"));
        println!("{}", check::describe_text(&corpus, None, &text));
        return;
    }
    if args.show {
        for case in args.from..args.from + args.cases {
            println!("{}", check::describe(&corpus, args.seed, case));
        }
        return;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .expect("a thread pool");
    let b = RUN_BUDGET;
    println!(
        "fuzz_scenarios: {} cases from {} (seed {}), {} files, {} threads; runs of {RUN_STEPS} \
         steps (1 beyond {RUN_ROBOTS} robots; SQP up to {SQP_ROBOTS} robots), PSO ≤ {} particles \
         × {} rounds, SQP ≤ {} iterations (QP ≤ {}), horizon ≤ {}, plant sub-steps ≤ {}",
        args.cases,
        args.from,
        args.seed,
        corpus.bases.len(),
        pool.current_num_threads(),
        b.particles,
        b.rounds,
        b.sqp_iterations,
        b.qp_iterations,
        b.horizon,
        b.substeps,
    );
    let start = Instant::now();
    // In chunks, to show progress on a long run; the tally does not depend on them.
    let chunk = (args.cases / 20).max(1000);
    let mut tally = Tally::default();
    let mut done = 0;
    while done < args.cases {
        let n = chunk.min(args.cases - done);
        let first = args.from + done;
        let part = pool.install(|| run_cases(&corpus, args.seed, first..first + n));
        tally = tally.merge(part);
        done += n;
        if done < args.cases {
            let s = start.elapsed().as_secs_f64();
            eprintln!(
                "  {done} cases, {:.0} s, {:.0} cases/s, {} panics, {} violations",
                s,
                done as f64 / s,
                tally.panics,
                tally.violations
            );
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    print_summary(&tally, seconds);
    if !tally.findings.is_empty() {
        std::fs::create_dir_all(&args.out).expect("the findings directory");
        for f in &tally.findings {
            let path = args.out.join(format!("case-{}.toml", f.case));
            let text = format!(
                "# fuzz finding: {} (case {}, seed {}, from {})\n# {}\n{}",
                f.kind,
                f.case,
                args.seed,
                f.base,
                f.message.replace('\n', "\n# "),
                f.text
            );
            std::fs::write(&path, text).expect("a finding file");
            println!(
                "  {}: {} — {}",
                path.display(),
                f.kind,
                first_line(&f.message)
            );
        }
    }
    if tally.panics + tally.violations > 0 {
        std::process::exit(1);
    }
}

fn first_line(s: &str) -> &str {
    let line = s.lines().next().unwrap_or("");
    match line.char_indices().nth(200) {
        Some((i, _)) => &line[..i],
        None => line,
    }
}

fn print_summary(t: &Tally, seconds: f64) {
    let pct = |n: u64| 100.0 * n as f64 / t.cases.max(1) as f64;
    println!(
        "cases      {:>9}  ({} byte edits, {} value edits)",
        t.cases,
        t.byte_mutants,
        t.cases - t.byte_mutants
    );
    println!(
        "accepted   {:>9}  ({:.1} %; {} equal to their file, not run again; {} not runnable \
         when cut down)",
        t.accepted,
        pct(t.accepted),
        t.unchanged,
        t.uncut
    );
    println!(
        "rejected   {:>9}  ({:.1} %): syntax {}, schema {}, validation {}",
        t.rejected(),
        pct(t.rejected()),
        t.rejected_syntax,
        t.rejected_schema,
        t.rejected_validation
    );
    println!(
        "  naming   field and position {}, field only {}, position only {}",
        t.named_field_and_position, t.named_field_only, t.named_position_only
    );
    let per: Vec<String> = CONTROLLERS
        .iter()
        .enumerate()
        .map(|(c, k)| {
            format!(
                "{} {} ok / {} diverged",
                k.as_str(),
                t.runs_ok[c],
                t.runs_diverged[c]
            )
        })
        .collect();
    println!("runs       {:>9}  ({})", t.runs(), per.join(", "));
    println!("panics     {:>9}", t.panics);
    println!("violations {:>9}", t.violations);
    println!("digest     {:016x}", t.digest);
    println!(
        "time       {seconds:.1} s, {:.0} cases/s; slowest case {} ({:.0} ms)",
        t.cases as f64 / seconds,
        t.slowest.1,
        t.slowest.0
    );
}
