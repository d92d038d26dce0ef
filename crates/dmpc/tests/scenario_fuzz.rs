//! No input makes the scenario loader panic: random bytes, and random mutations of the example
//! files (byte flips, deletions, duplicated lines, numbers replaced by extremes).

mod common;

use common::example_path;
use mwmr_dmpc::Scenario;
use proptest::prelude::*;

fn examples() -> Vec<String> {
    (1..=3)
        .map(|n| std::fs::read_to_string(example_path(n)).expect("example file"))
        .collect()
}

fn load_and_validate(text: &str) {
    if let Ok(s) = Scenario::from_toml_str(text, "fuzz.toml") {
        // A loaded scenario is valid, serialises, and its derived quantities are defined.
        let _ = s.validate().expect("a loaded scenario validates");
        let _ = s.to_toml_string();
        let _ = s.steps();
    }
}

const EXTREMES: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "0",
    "-0.0",
    "1e308",
    "-1e308",
    "1e-320",
    "18446744073709551615",
    "-1",
    "\"x\"",
    "[]",
    "{}",
    "true",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, .. ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        load_and_validate(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn mutated_examples_never_panic(
        which in 0usize..3,
        edits in proptest::collection::vec((any::<u16>(), 0u8..4, any::<u8>(), 0usize..EXTREMES.len()), 1..6),
    ) {
        let mut text = examples()[which].clone().into_bytes();
        for (pos, kind, byte, ext) in edits {
            if text.is_empty() { break; }
            let i = pos as usize % text.len();
            match kind {
                0 => text[i] = byte,
                1 => { text.remove(i); }
                2 => {
                    // Replace the number (or word) starting at or after i by an extreme value.
                    let s = String::from_utf8_lossy(&text).into_owned();
                    let start = s[..].char_indices().map(|(k, _)| k).find(|&k| k >= i && s[k..].starts_with(|c: char| c.is_ascii_digit() || c == '-'));
                    if let Some(st) = start {
                        let end = s[st..].find(|c: char| !(c.is_ascii_alphanumeric() || c == '.' || c == '-' || c == '+')).map_or(s.len(), |e| st + e);
                        text = format!("{}{}{}", &s[..st], EXTREMES[ext], &s[end..]).into_bytes();
                    }
                }
                _ => {
                    // Duplicate the line containing i.
                    let s = String::from_utf8_lossy(&text).into_owned();
                    let i = (0..=i.min(s.len())).rev().find(|&k| s.is_char_boundary(k)).unwrap_or(0);
                    let ls = s[..i].rfind('\n').map_or(0, |k| k + 1);
                    let le = s[i..].find('\n').map_or(s.len(), |k| i + k);
                    text = format!("{}\n{}", &s[..le], &s[ls..]).into_bytes();
                }
            }
        }
        load_and_validate(&String::from_utf8_lossy(&text));
    }
}
