//! The error of a scenario that cannot be loaded or does not validate: which file, which
//! field (a dotted path such as `robots[2].position`), which line and column, and what was
//! expected.

/// A scenario that could not be loaded: which file, which field, what was expected.
///
/// The location details are boxed so that the error stays small inside [`crate::DmpcError`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct ScenarioError {
    /// The full human-readable message: `origin:line:col: field `path`: reason`, with the parts
    /// that are known.
    pub message: String,
    /// Where and what, as separate parts.
    pub detail: Box<ScenarioErrorDetail>,
}

/// The parts of a [`ScenarioError`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ScenarioErrorDetail {
    /// Where the scenario came from (a file path, or e.g. `<string>`), when known.
    pub origin: Option<String>,
    /// The dotted path of the offending field (`dmpc.horizon`, `robots[2].position`), when known.
    pub field: Option<String>,
    /// 1-based line of the offending text, when known.
    pub line: Option<usize>,
    /// 1-based column (in characters) of the offending text, when known.
    pub column: Option<usize>,
    /// What was wrong and what was expected, without the location.
    pub reason: String,
}

impl ScenarioError {
    /// An error about `field` (a dotted path), without a location yet.
    pub fn at_field(field: impl Into<String>, reason: impl Into<String>) -> Self {
        let field = field.into();
        let reason = reason.into();
        Self {
            message: format!("field `{field}`: {reason}"),
            detail: Box::new(ScenarioErrorDetail {
                field: Some(field),
                reason,
                ..ScenarioErrorDetail::default()
            }),
        }
    }

    /// An error about the scenario as a whole.
    pub fn general(reason: impl Into<String>) -> Self {
        let reason = reason.into();
        Self {
            message: reason.clone(),
            detail: Box::new(ScenarioErrorDetail {
                reason,
                ..ScenarioErrorDetail::default()
            }),
        }
    }

    /// The dotted path of the offending field, when known.
    pub fn field(&self) -> Option<&str> {
        self.detail.field.as_deref()
    }

    /// The 1-based line of the offending text, when known.
    pub fn line(&self) -> Option<usize> {
        self.detail.line
    }

    /// Sets the origin and location and rebuilds `message` as
    /// `origin:line:col: field `x`: reason`.
    pub(super) fn located(mut self, origin: &str, line: Option<(usize, usize)>) -> Self {
        let d = &mut self.detail;
        d.origin = Some(origin.to_owned());
        if let Some((l, c)) = line {
            d.line = Some(l);
            d.column = Some(c);
        }
        let mut m = String::from(origin);
        if let Some(l) = d.line {
            m.push_str(&format!(":{l}"));
            if let Some(c) = d.column {
                m.push_str(&format!(":{c}"));
            }
        }
        m.push_str(": ");
        if let Some(f) = &d.field {
            m.push_str(&format!("field `{f}`: "));
        }
        m.push_str(&d.reason);
        self.message = m;
        self
    }
}
