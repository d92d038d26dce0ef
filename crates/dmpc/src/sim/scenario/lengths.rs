//! Arrays longer than their field: the TOML reader fills a fixed-size field (`position = [x, y]`,
//! `dmpc.q`, an offset) from the first elements and ignores the rest, so `velocity = [1.0, 1.0,
//! 5.0]` would load as `[1.0, 1.0]` without a word (found by the scenario fuzz harness). Here
//! the file's tree is compared with the scenario read from it, array by array.

use super::ScenarioError;
use toml::Value;

/// The first array of `file` whose length differs from the same field of `read` (the scenario
/// as a tree), as an error naming its dotted path.
pub(super) fn check_lengths(file: &Value, read: &Value) -> Result<(), ScenarioError> {
    walk(file, read, &mut String::new())
}

fn walk(file: &Value, read: &Value, path: &mut String) -> Result<(), ScenarioError> {
    match (file, read) {
        (Value::Table(f), Value::Table(r)) => {
            for (key, fv) in f {
                if let Some(rv) = r.get(key) {
                    let len = path.len();
                    if !path.is_empty() {
                        path.push('.');
                    }
                    path.push_str(key);
                    walk(fv, rv, path)?;
                    path.truncate(len);
                }
            }
        }
        (Value::Array(f), Value::Array(r)) => {
            if f.len() != r.len() {
                return Err(ScenarioError::at_field(
                    path.clone(),
                    format!(
                        "an array of {} elements, found {} elements",
                        r.len(),
                        f.len()
                    ),
                ));
            }
            for (i, (fv, rv)) in f.iter().zip(r).enumerate() {
                let len = path.len();
                path.push_str(&format!("[{i}]"));
                walk(fv, rv, path)?;
                path.truncate(len);
            }
        }
        _ => {}
    }
    Ok(())
}
