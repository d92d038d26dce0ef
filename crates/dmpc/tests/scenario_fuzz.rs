//! Bad input never makes the loader or a run panic, every rejection names a field or a position,
//! and no accepted scenario runs to NaN (issue 17): a sample of the fuzz harness's cases
//! (`examples/fuzz_scenarios`, whose mutators and rules this test includes by path), random
//! bytes, and the harness's independence of the thread count. docs/testing.md has the rules.

#[allow(dead_code)]
#[path = "../examples/fuzz_scenarios/check.rs"]
mod check;
#[allow(dead_code)]
#[path = "../examples/fuzz_scenarios/mutate.rs"]
mod mutate;

use check::{Tally, run_cases};
use mutate::Corpus;
use proptest::prelude::*;
use std::sync::OnceLock;

/// Cases of the sample: the first 10⁴ cases of seed 0 (about a minute in the dev profile on two
/// cores, docs/testing.md); `MWMR_FUZZ_CASES` changes it.
const SAMPLE: u64 = 10_000;

fn corpus() -> &'static Corpus {
    static CORPUS: OnceLock<Corpus> = OnceLock::new();
    CORPUS.get_or_init(|| {
        Corpus::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios"))
    })
}

fn assert_clean(t: &Tally) {
    let shown: Vec<String> = t
        .findings
        .iter()
        .take(5)
        .map(|f| {
            format!(
                "case {} ({}, from {}): {}\n--- mutant ---\n{}",
                f.case,
                f.kind,
                f.base,
                f.message,
                f.text.chars().take(3000).collect::<String>()
            )
        })
        .collect();
    assert_eq!(
        t.panics + t.violations,
        0,
        "{} panics, {} violations; replay one with `cargo run --release -p mwmr-dmpc --example \
         fuzz_scenarios -- --from N --cases 1`:\n{}",
        t.panics,
        t.violations,
        shown.join("\n\n")
    );
}

#[test]
fn a_sample_of_the_fuzz_cases_finds_nothing() {
    let cases = std::env::var("MWMR_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(SAMPLE);
    let t = run_cases(corpus(), 0, 0..cases);
    eprintln!(
        "{} cases: {} accepted ({} runs), {} rejected (syntax {}, schema {}, validation {})",
        t.cases,
        t.accepted,
        t.runs(),
        t.rejected(),
        t.rejected_syntax,
        t.rejected_schema,
        t.rejected_validation
    );
    assert_clean(&t);
    assert_eq!(t.cases, cases);
    // The sample exercises every stage: a fuzzer that only makes syntax errors tests little.
    assert!(t.accepted > cases / 20 && t.runs() > 0, "{t:?}");
    assert!(t.rejected_syntax > 0 && t.rejected_schema > 0 && t.rejected_validation > 0);
}

#[test]
fn the_tally_does_not_depend_on_the_thread_count() {
    let on = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a pool")
            .install(|| run_cases(corpus(), 7, 0..300))
    };
    let (one, two) = (on(1), on(2));
    assert_eq!(one.digest, two.digest);
    assert_eq!(
        (one.accepted, one.rejected(), one.runs()),
        (two.accepted, two.rejected(), two.runs())
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, .. ProptestConfig::default() })]

    /// Text that is not a scenario at all is rejected with a located error, never a panic.
    #[test]
    fn random_bytes_are_rejected_with_a_position(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        if let Err(e) = mwmr_dmpc::Scenario::from_toml_str(&text, "random.toml") {
            prop_assert!(
                e.message.starts_with("random.toml:") && (e.line().is_some() || e.field().is_some()),
                "{}", e.message
            );
        }
    }
}
