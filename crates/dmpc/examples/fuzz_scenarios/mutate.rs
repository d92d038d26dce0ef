//! The mutators of the scenario fuzz harness: from a real scenario file and a case's seeded
//! generator, one mutant text.
//!
//! Half the cases edit the file's bytes (bit flips, TOML-significant characters, deletions,
//! insertions, duplicated, removed and swapped lines, truncation, numbers replaced by extremes,
//! deeply nested arrays and tables); half edit its TOML tree (a leaf or table of the file, or
//! any setting of the defaults, the file lacks: extremes such as ±1e308, 1e-320, −0.0, the `i64`
//! limits, NaN and ±inf as values and as strings, values just past the validation limits, scaled
//! numbers, type swaps, deleted keys and items, unknown keys, arrays of the wrong length, other
//! variants' names, sections spliced from another file) and write it back as TOML, sometimes with
//! a byte edit on top. Everything is drawn from the case's own generator.
//!
//! Shared by `examples/fuzz_scenarios` and `tests/scenario_fuzz.rs` (included by path).

use mwmr_dmpc::Scenario;
use mwmr_dmpc::sim::scenario::FieldPath;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use toml::Value;

/// The generator of one case: a function of the run's seed and the case's index only, so a case
/// is the same whatever the thread that draws it.
pub fn case_rng(seed: u64, case: u64) -> Xoshiro256PlusPlus {
    // SplitMix64's finaliser on each half, so that nearby seeds and cases give unrelated streams.
    let mix = |mut z: u64| {
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    Xoshiro256PlusPlus::seed_from_u64(mix(seed.wrapping_add(0x9e37_79b9_7f4a_7c15)) ^ mix(case))
}

/// One real scenario file, read and parsed once.
#[derive(Debug)]
pub struct Base {
    /// The file's name (used as the origin of its mutants' errors).
    pub name: String,
    /// The file's text.
    pub text: String,
    /// Its TOML tree.
    pub tree: Value,
    /// Dotted paths of every node of the tree (tables, arrays and leaves).
    pub paths: Vec<String>,
    /// The scenario it loads to (a mutant equal to it needs no run of its own).
    pub scenario: Scenario,
}

/// The files mutated, and what every mutant may borrow.
#[derive(Debug)]
pub struct Corpus {
    /// The scenario files.
    pub bases: Vec<Base>,
    /// Paths of every leaf of the default scenario's tree, with the default value: the settings
    /// a file may set without naming them.
    pub settings: Vec<(String, Value)>,
}

impl Corpus {
    /// The examples and the family under `scenarios` (sorted by name, so the corpus and with it
    /// every case is the same on any machine).
    ///
    /// # Panics
    /// If a file cannot be read or does not load: the corpus must be valid scenarios.
    pub fn load(scenarios: &std::path::Path) -> Corpus {
        let mut files: Vec<std::path::PathBuf> = Vec::new();
        for dir in [scenarios.to_path_buf(), scenarios.join("family")] {
            let entries = std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{dir:?}: {e}"));
            for entry in entries {
                let path = entry.expect("a directory entry").path();
                if path.extension().is_some_and(|x| x == "toml") {
                    files.push(path);
                }
            }
        }
        files.sort();
        let bases = files
            .iter()
            .map(|path| {
                let text = std::fs::read_to_string(path).expect("a scenario file");
                let name = path
                    .strip_prefix(scenarios)
                    .unwrap_or(path)
                    .display()
                    .to_string();
                let scenario = Scenario::from_toml_str(&text, &name)
                    .unwrap_or_else(|e| panic!("the corpus file must load: {e}"));
                let tree: Value = toml::from_str(&text).expect("TOML");
                let mut paths = Vec::new();
                collect_paths(&tree, String::new(), &mut paths);
                Base {
                    name,
                    text,
                    tree,
                    paths,
                    scenario,
                }
            })
            .collect();
        let defaults = Value::try_from(Scenario::default()).expect("the default scenario's tree");
        let mut leaves = Vec::new();
        collect_paths(&defaults, String::new(), &mut leaves);
        let settings = leaves
            .into_iter()
            .filter_map(|p| {
                let v = FieldPath::parse(&p).ok()?.get(&defaults)?.clone();
                (!matches!(v, Value::Table(_))).then_some((p, v))
            })
            .collect();
        Corpus { bases, settings }
    }
}

fn collect_paths(v: &Value, prefix: String, out: &mut Vec<String>) {
    match v {
        Value::Table(t) => {
            for (k, child) in t {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                out.push(p.clone());
                collect_paths(child, p, out);
            }
        }
        Value::Array(a) => {
            for (i, child) in a.iter().enumerate() {
                let p = format!("{prefix}[{i}]");
                out.push(p.clone());
                collect_paths(child, p, out);
            }
        }
        _ => {}
    }
}

/// How a mutant was made (the first edit decides).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Edits of the text.
    Bytes,
    /// Edits of the TOML tree.
    Values,
}

/// One mutant: the base it came from, how it was made, and its text.
#[derive(Debug)]
pub struct Mutant {
    /// Index of the base in [`Corpus::bases`].
    pub base: usize,
    /// How it was made.
    pub kind: Kind,
    /// The text to load.
    pub text: String,
}

/// The mutant of case `case` of a run seeded `seed`.
pub fn mutant(corpus: &Corpus, seed: u64, case: u64) -> Mutant {
    let mut rng = case_rng(seed, case);
    let base = rng.random_range(0..corpus.bases.len());
    let b = &corpus.bases[base];
    let edits = 1 + usize::from(rng.random_bool(0.3)) + usize::from(rng.random_bool(0.1));
    if rng.random_bool(0.5) {
        let mut text = b.text.clone().into_bytes();
        for _ in 0..edits {
            byte_edit(&mut rng, &mut text);
        }
        return Mutant {
            base,
            kind: Kind::Bytes,
            text: String::from_utf8_lossy(&text).into_owned(),
        };
    }
    let mut tree = b.tree.clone();
    for _ in 0..edits {
        value_edit(&mut rng, corpus, b, &mut tree);
    }
    // A tree the serializer cannot write (it has no such case today) falls back to the file.
    let mut text = toml::to_string(&tree).unwrap_or_else(|_| b.text.clone());
    if rng.random_bool(0.1) {
        let mut bytes = text.into_bytes();
        byte_edit(&mut rng, &mut bytes);
        text = String::from_utf8_lossy(&bytes).into_owned();
    }
    Mutant {
        base,
        kind: Kind::Values,
        text,
    }
}

/// Numbers that break arithmetic or sit at the edges of the types.
const EXTREME_TEXT: &[&str] = &[
    "nan",
    "+nan",
    "-nan",
    "inf",
    "+inf",
    "-inf",
    "0",
    "-0",
    "-0.0",
    "0.0",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "1e309",
    "1e-320",
    "5e-324",
    "2.2250738585072014e-308",
    "9223372036854775807",
    "-9223372036854775808",
    "9223372036854775808",
    "18446744073709551615",
    "4294967296",
    "-1",
    "1",
    "1e6",
    "1000001",
    "100.0000001",
    "0x7fffffffffffffff",
    "0o777",
    "0b1",
    "1_000_000_000_000",
    "1e",
    ".5",
    "\"nan\"",
    "\"x\"",
    "\"\"",
    "[]",
    "{}",
    "true",
    "1979-05-27T07:32:00Z",
];

/// Characters that mean something in TOML.
const SIGNIFICANT: &[u8] = b"[]{}=\"'.,#\n\\ -+e_:0129";

fn byte_edit(rng: &mut Xoshiro256PlusPlus, text: &mut Vec<u8>) {
    if text.is_empty() {
        text.extend_from_slice(EXTREME_TEXT[rng.random_range(0..EXTREME_TEXT.len())].as_bytes());
        return;
    }
    let n = text.len();
    let i = rng.random_range(0..n);
    match rng.random_range(0..12u32) {
        0 => text[i] ^= 1 << rng.random_range(0..8u32),
        1 => text[i] = SIGNIFICANT[rng.random_range(0..SIGNIFICANT.len())],
        2 => text[i] = rng.random(),
        3 => {
            let len = rng.random_range(1..=16usize).min(n - i);
            text.drain(i..i + len);
        }
        4 => {
            let token = EXTREME_TEXT[rng.random_range(0..EXTREME_TEXT.len())];
            text.splice(i..i, token.bytes());
        }
        5 => {
            let (s, e) = line_around(text, i);
            let line = text[s..e].to_vec();
            text.splice(e..e, line);
        }
        6 => {
            let (s, e) = line_around(text, i);
            text.drain(s..e);
        }
        7 => {
            let j = rng.random_range(0..n);
            let (a, b) = (line_around(text, i.min(j)), line_around(text, i.max(j)));
            if a.1 <= b.0 {
                let (la, lb) = (text[a.0..a.1].to_vec(), text[b.0..b.1].to_vec());
                text.splice(b.0..b.1, la);
                text.splice(a.0..a.1, lb);
            }
        }
        8 => text.truncate(i),
        9 => replace_number(rng, text, i),
        10 => {
            // A key at the start of a line with a deeply nested value.
            let depth = [2usize, 16, 128, 1000, 10_000][rng.random_range(0..5)];
            let (s, _) = line_around(text, i);
            let nested = if rng.random_bool(0.5) {
                format!("deep = {}1{}\n", "[".repeat(depth), "]".repeat(depth))
            } else {
                format!("deep = {}1{}\n", "{a = ".repeat(depth), "}".repeat(depth))
            };
            text.splice(s..s, nested.into_bytes());
        }
        _ => {
            // A table header with many dotted parts, or a huge run of one character.
            let (s, _) = line_around(text, i);
            let insert = if rng.random_bool(0.5) {
                let depth = [8usize, 100, 1000][rng.random_range(0..3)];
                format!("[{}]\n", vec!["t"; depth].join("."))
            } else {
                let c = SIGNIFICANT[rng.random_range(0..SIGNIFICANT.len())] as char;
                c.to_string().repeat(rng.random_range(1..10_000))
            };
            text.splice(s..s, insert.into_bytes());
        }
    }
}

/// The byte range of the line holding byte `i`, newline included.
fn line_around(text: &[u8], i: usize) -> (usize, usize) {
    let s = text[..i]
        .iter()
        .rposition(|&c| c == b'\n')
        .map_or(0, |k| k + 1);
    let e = text[i..]
        .iter()
        .position(|&c| c == b'\n')
        .map_or(text.len(), |k| i + k + 1);
    (s, e)
}

/// Replaces the first number at or after byte `i` by an extreme.
fn replace_number(rng: &mut Xoshiro256PlusPlus, text: &mut Vec<u8>, i: usize) {
    let starts = |c: u8| c.is_ascii_digit() || c == b'-' || c == b'+';
    let Some(st) = text[i..].iter().position(|&c| starts(c)).map(|k| i + k) else {
        return;
    };
    let end = text[st + 1..]
        .iter()
        .position(|&c| !(c.is_ascii_alphanumeric() || matches!(c, b'.' | b'-' | b'+' | b'_')))
        .map_or(text.len(), |k| st + 1 + k);
    let token = EXTREME_TEXT[rng.random_range(0..EXTREME_TEXT.len())];
    text.splice(st..end, token.bytes());
}

/// Names of every variant of the scenario's string-valued enums, and some that are not.
const VARIANTS: &[&str] = &[
    "pso",
    "sqp",
    "pid",
    "PSO",
    "line",
    "circle",
    "path",
    "rectangle",
    "straight",
    "arc",
    "paper",
    "body",
    "wheel",
    "hold",
    "trajectory",
    "sample",
    "substep",
    "explicit_euler",
    "semi_implicit_euler",
    "synchronous",
    "sequential",
    "per_dimension",
    "per_particle",
    "",
    "none",
    "nan",
    "inf",
    "-inf",
    "1e308",
];

/// A value of the kind that breaks things, possibly related to `old`.
fn strange_value(rng: &mut Xoshiro256PlusPlus, old: Option<&Value>) -> Value {
    let float = |x: f64| Value::Float(x);
    match rng.random_range(0..16u32) {
        0 => float(
            [
                1e308,
                -1e308,
                f64::MAX,
                f64::MIN,
                1e-320,
                -1e-320,
                5e-324,
                f64::MIN_POSITIVE,
                0.0,
                -0.0,
                1e6,
                -1e6,
                1e6 + 1.0,
                100.0,
                100.000_001,
                1e12,
            ][rng.random_range(0..16)],
        ),
        1 => float([f64::NAN, f64::INFINITY, f64::NEG_INFINITY][rng.random_range(0..3)]),
        2 => Value::Integer(
            [
                i64::MAX,
                i64::MIN,
                0,
                -1,
                1,
                2,
                1 << 53,
                u32::MAX as i64 + 1,
                1_000_000_000_000,
                100_001,
                1_000_001,
                10_001,
            ][rng.random_range(0..12)],
        ),
        3 => Value::String(VARIANTS[rng.random_range(0..VARIANTS.len())].to_owned()),
        4 => Value::String("x".repeat(rng.random_range(0..20_000))),
        5 => Value::Boolean(rng.random()),
        6 => Value::Array(Vec::new()),
        7 => Value::Table(toml::Table::new()),
        8 => "1979-05-27T07:32:00Z"
            .parse::<toml::value::Datetime>()
            .map_or(Value::Boolean(false), Value::Datetime),
        // Related to the old value: scaled, shifted, its type swapped, wrapped, resized.
        _ => match old {
            Some(Value::Float(x)) => match rng.random_range(0..5u32) {
                0 => float(
                    x * [-1.0, 10.0, 1e3, 1e-3, 1e6, 1e-9, 0.5, 1e100, 1e300, 1e-300]
                        [rng.random_range(0..10)],
                ),
                1 => float(x + [-1.0, 1.0, 1e-12, -1e-12][rng.random_range(0..4)]),
                2 => Value::Integer(*x as i64),
                3 => Value::String(x.to_string()),
                _ => Value::Array(vec![Value::Float(*x)]),
            },
            Some(Value::Integer(x)) => match rng.random_range(0..5u32) {
                0 => Value::Integer(
                    x.wrapping_mul([-1, 2, 10, 1000, 1 << 20][rng.random_range(0..5)]),
                ),
                1 => Value::Integer(x.wrapping_add([-1, 1, -2][rng.random_range(0..3)])),
                2 => float(*x as f64 + [0.0, 0.5][rng.random_range(0..2)]),
                3 => Value::String(x.to_string()),
                _ => Value::Boolean(*x != 0),
            },
            Some(Value::Array(a)) => {
                let mut a = a.clone();
                match rng.random_range(0..4u32) {
                    0 => {
                        a.pop();
                    }
                    1 => {
                        if let Some(x) = a.first().cloned() {
                            a.push(x);
                        }
                    }
                    2 => a.push(strange_value(rng, None)),
                    _ => a = vec![Value::Array(a)],
                }
                Value::Array(a)
            }
            Some(Value::String(s)) => match rng.random_range(0..3u32) {
                0 => Value::String(s.to_uppercase()),
                1 => Value::String(format!("{s} ")),
                _ => Value::Array(vec![Value::String(s.clone())]),
            },
            Some(Value::Boolean(b)) => match rng.random_range(0..3u32) {
                0 => Value::Boolean(!b),
                1 => Value::Integer(i64::from(*b)),
                _ => Value::String(b.to_string()),
            },
            Some(Value::Table(t)) => {
                let mut t = t.clone();
                t.insert("unknown_key".to_owned(), Value::Integer(1));
                Value::Table(t)
            }
            _ => strange_value(rng, None),
        },
    }
}

fn value_edit(rng: &mut Xoshiro256PlusPlus, corpus: &Corpus, base: &Base, tree: &mut Value) {
    let pick = |rng: &mut Xoshiro256PlusPlus, paths: &[String]| -> Option<FieldPath> {
        (!paths.is_empty())
            .then(|| FieldPath::parse(&paths[rng.random_range(0..paths.len())]).ok())
            .flatten()
    };
    match rng.random_range(0..10u32) {
        // A node of the file (the path may have gone with an earlier edit: then nothing).
        0..=3 => {
            if let Some(path) = pick(rng, &base.paths) {
                let old = path.get(tree).cloned();
                if old.is_some() {
                    let new = strange_value(rng, old.as_ref());
                    let _ = path.set(tree, Some(new));
                }
            }
        }
        // A setting, named or not in the file, from its default.
        4..=6 => {
            let (p, default) = &corpus.settings[rng.random_range(0..corpus.settings.len())];
            if let Ok(path) = FieldPath::parse(p) {
                let old = path.get(tree).cloned().unwrap_or_else(|| default.clone());
                let new = strange_value(rng, Some(&old));
                let _ = path.set(tree, Some(new));
            }
        }
        // A key or an item removed.
        7 => {
            if let Some(path) = pick(rng, &base.paths)
                && path.set(tree, None).is_err()
            {
                remove_item(tree, &path);
            }
        }
        // An unknown key in a table of the file or at the top.
        8 => {
            let key = ["unknown", "Robots", "duration ", "pso.particles", "ü", ""]
                [rng.random_range(0..6)]
            .to_owned();
            let value = strange_value(rng, None);
            let target =
                pick(rng, &base.paths).filter(|p| p.get(tree).is_some_and(Value::is_table));
            let table = match &target {
                Some(p) => lookup_mut(tree, p),
                None => Some(&mut *tree),
            };
            if let Some(Value::Table(t)) = table {
                t.insert(key, value);
            }
        }
        // A top-level section spliced from another file, or a preset.
        _ => {
            if rng.random_bool(0.2) {
                if let Value::Table(t) = tree {
                    t.insert("preset".to_owned(), Value::String("paper".to_owned()));
                }
                return;
            }
            let donor = &corpus.bases[rng.random_range(0..corpus.bases.len())].tree;
            if let (Value::Table(to), Value::Table(from)) = (tree, donor) {
                let keys: Vec<&String> = from.keys().collect();
                let k = keys[rng.random_range(0..keys.len())];
                to.insert(k.clone(), from[k.as_str()].clone());
            }
        }
    }
}

fn lookup_mut<'a>(tree: &'a mut Value, path: &FieldPath) -> Option<&'a mut Value> {
    use mwmr_dmpc::sim::scenario::FieldSegment;
    let mut node = tree;
    for s in path.segments() {
        node = match (s, node) {
            (FieldSegment::Key(k), Value::Table(t)) => t.get_mut(k)?,
            (FieldSegment::Index(i), Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(node)
}

/// Removes the list item at `path` (a path ending in an index).
fn remove_item(tree: &mut Value, path: &FieldPath) {
    use mwmr_dmpc::sim::scenario::FieldSegment;
    let segments = path.segments();
    let Some((FieldSegment::Index(i), parent)) = segments.split_last() else {
        return;
    };
    let mut node = tree;
    for s in parent {
        node = match (s, node) {
            (FieldSegment::Key(k), Value::Table(t)) => match t.get_mut(k) {
                Some(v) => v,
                None => return,
            },
            (FieldSegment::Index(j), Value::Array(a)) => match a.get_mut(*j) {
                Some(v) => v,
                None => return,
            },
            _ => return,
        };
    }
    if let Value::Array(a) = node
        && *i < a.len()
    {
        a.remove(*i);
    }
}
