//! Fields of a scenario by dotted path (`dmpc.horizon`, `robots[2].position[0]`): the
//! [`FieldPath`] that reads and changes a scenario's TOML value tree (the Python bindings'
//! `Scenario.get` / `set`), and the best-effort search of a field's line in a scenario file.
//!
//! [`crate::ScenarioError`] names its field in the same notation, so its `field` parses as a
//! `FieldPath` of the scenario's tree. The line search works on the raw text instead, whose keys
//! may be quoted or dotted (`a.b = 1`, `[formation.changes]`), and so compares dotted strings.

use std::fmt;
use std::str::FromStr;

use toml::Value;

/// One step of a [`FieldPath`]: a key of a table or an index into an array.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum FieldSegment {
    /// A table key (`pso`, `particles`).
    Key(String),
    /// A 0-based array index (`[0]`).
    Index(usize),
}

/// A dotted path to one value of a scenario's TOML tree: keys joined by `.`, array indices in
/// brackets, always starting with a key (`pso.particles`, `robots[0].position`,
/// `formation.offsets[1][0]`).
///
/// ```
/// use mwmr_dmpc::sim::scenario::{FieldPath, FieldPathError};
/// let tree: toml::Value = toml::from_str("[[robots]]\nid = 1\nposition = [0.0, 2.0]").unwrap();
/// let p = FieldPath::parse("robots[0].position[1]").unwrap();
/// assert_eq!(p.get(&tree).and_then(toml::Value::as_float), Some(2.0));
/// assert_eq!(p.to_string(), "robots[0].position[1]");
///
/// let mut tree = tree;
/// FieldPath::parse("pso.particles").unwrap().set(&mut tree, Some(toml::Value::Integer(20))).unwrap();
/// assert_eq!(tree["pso"]["particles"].as_integer(), Some(20));
///
/// let missing = FieldPath::parse("robots[3].id").unwrap().lookup(&tree).unwrap_err();
/// assert_eq!(missing.to_string(), "the scenario has no setting `robots[3]`");
/// assert!(matches!(FieldPath::parse("robots[x]"), Err(FieldPathError::Invalid(_))));
/// ```
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct FieldPath {
    // Never empty, and the first segment is a key: `parse` is the only way to make one.
    segments: Vec<FieldSegment>,
}

/// A [`FieldPath`] that cannot be parsed or is not in a tree.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum FieldPathError {
    /// The text is not a dotted path.
    #[error("invalid setting path `{0}`: expected e.g. `pso.particles` or `robots[0].position`")]
    Invalid(String),
    /// The tree has no value at this path: the shortest prefix of the path asked for that is
    /// missing.
    #[error("the scenario has no setting `{0}`")]
    Missing(FieldPath),
}

impl FieldPath {
    /// Parses `robots[0].position` into `robots`, `0`, `position`.
    ///
    /// # Errors
    /// [`FieldPathError::Invalid`] for an empty key (`a..b`, `.a`, `[0]`), a bracket that is not
    /// closed, an index that is not an unsigned integer, or text after a `]` that is neither
    /// `[` nor `.`.
    pub fn parse(path: &str) -> Result<FieldPath, FieldPathError> {
        let bad = || FieldPathError::Invalid(path.to_owned());
        let mut segments = Vec::new();
        for part in path.split('.') {
            let (key, mut rest) = match part.find('[') {
                Some(i) => (&part[..i], &part[i..]),
                None => (part, ""),
            };
            if key.is_empty() {
                return Err(bad());
            }
            segments.push(FieldSegment::Key(key.to_owned()));
            while !rest.is_empty() {
                let close = rest.find(']').ok_or_else(bad)?;
                let index: usize = rest
                    .get(1..close)
                    .and_then(|s| s.parse().ok())
                    .ok_or_else(bad)?;
                segments.push(FieldSegment::Index(index));
                rest = &rest[close + 1..];
                if !rest.is_empty() && !rest.starts_with('[') {
                    return Err(bad());
                }
            }
        }
        Ok(FieldPath { segments })
    }

    /// The keys and indices, from the root.
    pub fn segments(&self) -> &[FieldSegment] {
        &self.segments
    }

    /// The first `len` segments (`len ≥ 1`, so the prefix still starts with a key).
    fn prefix(&self, len: usize) -> FieldPath {
        FieldPath {
            segments: self.segments[..len.clamp(1, self.segments.len())].to_vec(),
        }
    }

    /// The value at this path in `tree`, if there is one.
    pub fn get<'a>(&self, tree: &'a Value) -> Option<&'a Value> {
        self.lookup(tree).ok()
    }

    /// The value at this path in `tree`.
    ///
    /// # Errors
    /// [`FieldPathError::Missing`] with the first prefix that `tree` does not hold (`robots[3]`
    /// for `robots[3].id` in a scenario of two robots).
    pub fn lookup<'a>(&self, tree: &'a Value) -> Result<&'a Value, FieldPathError> {
        let mut node = tree;
        for (depth, s) in self.segments.iter().enumerate() {
            let next = match (s, node) {
                (FieldSegment::Key(k), Value::Table(t)) => t.get(k),
                (FieldSegment::Index(i), Value::Array(a)) => a.get(*i),
                _ => None,
            };
            node = next.ok_or_else(|| FieldPathError::Missing(self.prefix(depth + 1)))?;
        }
        Ok(node)
    }

    /// Puts `value` at this path in `tree`; `None` removes the key (a list item cannot be
    /// removed). Missing tables on the way are created; list items must exist.
    ///
    /// # Errors
    /// [`FieldPathError::Missing`] with the first prefix that is not there and cannot be created:
    /// an index past the end of a list, a key or index into a value of another kind, or `None`
    /// for a list item. `tree` may hold the tables created before the error.
    pub fn set(&self, tree: &mut Value, value: Option<Value>) -> Result<(), FieldPathError> {
        let Some((last, parents)) = self.segments.split_last() else {
            return Err(FieldPathError::Missing(self.clone()));
        };
        let mut node = tree;
        for (depth, s) in parents.iter().enumerate() {
            let missing = || FieldPathError::Missing(self.prefix(depth + 1));
            node = match (s, node) {
                (FieldSegment::Key(k), Value::Table(t)) => t
                    .entry(k.clone())
                    .or_insert_with(|| Value::Table(toml::Table::new())),
                (FieldSegment::Index(i), Value::Array(a)) => a.get_mut(*i).ok_or_else(missing)?,
                _ => return Err(missing()),
            };
        }
        match (last, node, value) {
            (FieldSegment::Key(k), Value::Table(t), Some(v)) => {
                t.insert(k.clone(), v);
            }
            (FieldSegment::Key(k), Value::Table(t), None) => {
                t.remove(k);
            }
            (FieldSegment::Index(i), Value::Array(a), Some(v)) if *i < a.len() => a[*i] = v,
            _ => return Err(FieldPathError::Missing(self.clone())),
        }
        Ok(())
    }
}

impl FromStr for FieldPath {
    type Err = FieldPathError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::parse(s)
    }
}

/// The dotted form, which [`FieldPath::parse`] reads back to an equal path.
impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (n, s) in self.segments.iter().enumerate() {
            match s {
                FieldSegment::Key(k) if n == 0 => f.write_str(k)?,
                FieldSegment::Key(k) => write!(f, ".{k}")?,
                FieldSegment::Index(i) => write!(f, "[{i}]")?,
            }
        }
        Ok(())
    }
}

/// 1-based (line, column) of byte offset `pos` in `text` (columns count characters).
pub(super) fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let bytes = text.as_bytes();
    let pos = pos.min(bytes.len());
    let before = &bytes[..pos];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    let col = String::from_utf8_lossy(&before[start..]).chars().count() + 1;
    (line, col)
}

/// A table header line: `[name]` or `[[name]]` (ignoring comments).
fn header(line: &str) -> Option<(bool, String)> {
    let t = line.split('#').next().unwrap_or("").trim();
    if let Some(inner) = t.strip_prefix("[[").and_then(|r| r.strip_suffix("]]")) {
        Some((true, inner.trim().to_owned()))
    } else {
        t.strip_prefix('[')
            .and_then(|r| r.strip_suffix(']'))
            .map(|inner| (false, inner.trim().to_owned()))
    }
}

/// The key of a `key = value` line.
fn key_of(line: &str) -> Option<&str> {
    let t = line.trim_start();
    if t.starts_with('#') || t.starts_with('[') {
        return None;
    }
    let (k, _) = t.split_once('=')?;
    let k = k.trim().trim_matches('"');
    (!k.is_empty()).then_some(k)
}

/// The dotted path of the table a header opens: `name`, or `name[i]` for the `i`-th (0-based)
/// `[[name]]` so far, counted in `counts`.
fn table_path(counts: &mut Vec<(String, usize)>, array: bool, name: String) -> String {
    if !array {
        return name;
    }
    let idx = match counts.iter_mut().find(|(k, _)| *k == name) {
        Some((_, c)) => {
            *c += 1;
            *c - 1
        }
        None => {
            counts.push((name.clone(), 1));
            0
        }
    };
    format!("{name}[{idx}]")
}

/// A best-effort dotted path of the field at byte offset `pos`: the enclosing table header
/// (with the index of arrays of tables) and the key on that line.
pub(super) fn field_at(text: &str, pos: usize) -> Option<String> {
    let (line_no, _) = line_col(text, pos);
    let mut table = String::new();
    let mut counts: Vec<(String, usize)> = Vec::new();
    let mut key = None;
    for (n, line) in text.lines().enumerate() {
        if n + 1 > line_no {
            break;
        }
        if let Some((array, name)) = header(line) {
            table = table_path(&mut counts, array, name);
            key = None;
        } else if n + 1 == line_no {
            key = key_of(line).map(str::to_owned);
        }
    }
    match (table.is_empty(), key) {
        (true, Some(k)) => Some(k),
        (false, Some(k)) => Some(format!("{table}.{k}")),
        (false, None) => Some(table),
        (true, None) => None,
    }
}

/// Best-effort (line, column) of the dotted `field` in `text`: the line of its key within its
/// table, or the table header, or nothing.
pub(super) fn locate_field(text: &str, field: &str) -> Option<(usize, usize)> {
    // `robots[2].position[0]` is on the `position` line after the third `[[robots]]` header.
    let mut best = None;
    let mut table = String::new();
    let mut counts: Vec<(String, usize)> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if let Some((array, name)) = header(line) {
            table = table_path(&mut counts, array, name);
            if field == table || field.starts_with(&format!("{table}.")) && best.is_none() {
                best = Some((n + 1, 1));
            }
        } else if let Some(k) = key_of(line) {
            let path = if table.is_empty() {
                k.to_owned()
            } else {
                format!("{table}.{k}")
            };
            let matches = field == path
                || field
                    .strip_prefix(path.as_str())
                    .is_some_and(|rest| rest.starts_with('[') || rest.starts_with('.'));
            if matches {
                let col = line.len() - line.trim_start().len() + 1;
                return Some((n + 1, col));
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path(s: &str) -> FieldPath {
        FieldPath::parse(s).expect("a valid path")
    }

    fn tree(text: &str) -> Value {
        toml::from_str(text).expect("valid TOML")
    }

    #[test]
    fn parse_splits_keys_and_indices() {
        let key = |k: &str| FieldSegment::Key(k.to_owned());
        assert_eq!(path("duration").segments(), [key("duration")]);
        assert_eq!(
            path("robots[0].position").segments(),
            [key("robots"), FieldSegment::Index(0), key("position")]
        );
        assert_eq!(
            path("formation.changes[1].offsets[2][0]").segments(),
            [
                key("formation"),
                key("changes"),
                FieldSegment::Index(1),
                key("offsets"),
                FieldSegment::Index(2),
                FieldSegment::Index(0)
            ]
        );
    }

    #[test]
    fn parse_rejects_what_is_not_a_path() {
        for bad in [
            "", ".", "a.", ".a", "a..b", "[0]", "a[", "a[0", "a[]", "a[-1]", "a[x]", "a[0]b",
            "a[0].", "a]0[", "a[0]]",
        ] {
            assert_eq!(
                FieldPath::parse(bad),
                Err(FieldPathError::Invalid(bad.to_owned())),
                "{bad:?}"
            );
        }
        assert_eq!(
            FieldPath::parse("a[x]").unwrap_err().to_string(),
            "invalid setting path `a[x]`: expected e.g. `pso.particles` or `robots[0].position`"
        );
    }

    #[test]
    fn display_is_the_dotted_form_and_reads_back() {
        for s in [
            "duration",
            "pso.particles",
            "robots[0].position",
            "formation.changes[1].offsets[2][0]",
            "a[3][4].b.c[5]",
        ] {
            assert_eq!(path(s).to_string(), s);
            assert_eq!(path(&path(s).to_string()), path(s));
            assert_eq!(s.parse::<FieldPath>(), Ok(path(s)));
        }
        // Indices are read as numbers, so their spelling is not kept.
        assert_eq!(path("robots[007]").to_string(), "robots[7]");
    }

    #[test]
    fn lookup_finds_values_and_names_the_first_missing_prefix() {
        let t = tree("duration = 2.0\n[pso]\nparticles = 50\n[[robots]]\nposition = [0.0, 1.5]\n");
        assert_eq!(path("pso.particles").get(&t), Some(&Value::Integer(50)));
        assert_eq!(
            path("robots[0].position[1]").get(&t),
            Some(&Value::Float(1.5))
        );
        assert!(matches!(path("pso").get(&t), Some(Value::Table(_))));
        for (asked, missing) in [
            ("no.such.setting", "no"),
            ("pso.inertia", "pso.inertia"),
            ("robots[1].position", "robots[1]"),
            ("robots[0].position[2]", "robots[0].position[2]"),
            ("duration.x", "duration.x"),
            ("pso[0]", "pso[0]"),
            ("robots.id", "robots.id"),
        ] {
            assert_eq!(
                path(asked).lookup(&t),
                Err(FieldPathError::Missing(path(missing))),
                "{asked}"
            );
            assert_eq!(path(asked).get(&t), None);
        }
        assert_eq!(
            path("robots[1].id").lookup(&t).unwrap_err().to_string(),
            "the scenario has no setting `robots[1]`"
        );
    }

    #[test]
    fn set_replaces_inserts_creates_tables_and_removes() {
        let mut t = tree("duration = 2.0\n[[robots]]\nposition = [0.0, 1.5]\n");
        path("duration")
            .set(&mut t, Some(Value::Float(3.0)))
            .unwrap();
        path("robots[0].position[0]")
            .set(&mut t, Some(Value::Float(-1.0)))
            .unwrap();
        path("dmpc.weights.q")
            .set(&mut t, Some(Value::Integer(1)))
            .unwrap();
        path("robots[0].leader")
            .set(&mut t, Some(Value::Boolean(true)))
            .unwrap();
        assert_eq!(
            t,
            tree(
                "duration = 3.0\n[[robots]]\nposition = [-1.0, 1.5]\nleader = true\n\
                 [dmpc.weights]\nq = 1\n"
            )
        );
        path("robots[0].leader").set(&mut t, None).unwrap();
        path("no_such_key").set(&mut t, None).unwrap();
        path("dmpc").set(&mut t, None).unwrap();
        assert_eq!(
            t,
            tree("duration = 3.0\n[[robots]]\nposition = [-1.0, 1.5]\n")
        );
    }

    #[test]
    fn set_names_what_cannot_be_reached() {
        let base = tree("duration = 2.0\n[[robots]]\nposition = [0.0, 1.5]\n");
        let one = Some(Value::Integer(1));
        for (asked, value, missing) in [
            ("robots[1].id", one.clone(), "robots[1]"),
            (
                "robots[0].position[2]",
                one.clone(),
                "robots[0].position[2]",
            ),
            ("robots[0].position[0]", None, "robots[0].position[0]"),
            ("duration.x", one.clone(), "duration.x"),
            ("duration[0]", one.clone(), "duration[0]"),
            ("robots.id", one.clone(), "robots.id"),
            // `pso` is created as a table, which has no index 0.
            ("pso[0].x", one.clone(), "pso[0]"),
            ("pso[0]", one.clone(), "pso[0]"),
        ] {
            let mut t = base.clone();
            assert_eq!(
                path(asked).set(&mut t, value),
                Err(FieldPathError::Missing(path(missing))),
                "{asked}"
            );
        }
    }

    #[test]
    fn line_col_counts_lines_and_characters() {
        let text = "a = 1\nbé = \"x\"\n";
        assert_eq!(line_col(text, 0), (1, 1));
        assert_eq!(line_col(text, 6), (2, 1));
        // `é` is two bytes and one column.
        assert_eq!(line_col(text, 6 + "bé = ".len()), (2, 6));
        assert_eq!(line_col(text, 1000), (3, 1));
    }

    const FILE: &str = "\
name = \"x\"
[dmpc]
horizon = 0
[[robots]]
id = 1
  position = [0.0, 0.0]
[[robots]]
id = 2
position = [1.0, 0.0]
[formation]
offsets = [[0.0, 0.0]]
";

    #[test]
    fn field_at_names_the_key_under_its_table() {
        let at = |line: usize| {
            let pos: usize = FILE.lines().take(line - 1).map(|l| l.len() + 1).sum();
            field_at(FILE, pos + 2)
        };
        assert_eq!(at(1).as_deref(), Some("name"));
        assert_eq!(at(2).as_deref(), Some("dmpc"));
        assert_eq!(at(3).as_deref(), Some("dmpc.horizon"));
        assert_eq!(at(6).as_deref(), Some("robots[0].position"));
        assert_eq!(at(9).as_deref(), Some("robots[1].position"));
        assert_eq!(at(11).as_deref(), Some("formation.offsets"));
        assert_eq!(field_at("# only a comment", 3), None);
    }

    #[test]
    fn locate_field_finds_the_key_line_or_the_table() {
        assert_eq!(locate_field(FILE, "name"), Some((1, 1)));
        assert_eq!(locate_field(FILE, "dmpc.horizon"), Some((3, 1)));
        assert_eq!(locate_field(FILE, "robots[0].position[1]"), Some((6, 3)));
        assert_eq!(locate_field(FILE, "robots[1].position"), Some((9, 1)));
        assert_eq!(locate_field(FILE, "formation.offsets[0][1]"), Some((11, 1)));
        // Not written in the file: its table's header, or nothing.
        assert_eq!(locate_field(FILE, "dmpc.r_obs"), Some((2, 1)));
        assert_eq!(locate_field(FILE, "robots[1].leader"), Some((7, 1)));
        assert_eq!(locate_field(FILE, "duration"), None);
        // A key is matched whole: `name` is not `names`.
        assert_eq!(locate_field(FILE, "names"), None);
    }
}
