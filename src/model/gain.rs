//! Gain files: the JSON that `advobs lqr --json` / `advobs design --json` write (key `"K"`), a
//! plain `{"K": [[..], ..]}`, or a bare list of rows. One reader for every command that takes a
//! gain (`certify`, `simulate`) and for the Python package.

use crate::Mat;
use serde_json::Value;
use std::path::Path;

/// Why a gain file was rejected: one line naming the file, the key and the entry.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {message}")]
pub struct GainFileError {
    /// The file.
    pub file: String,
    /// What is wrong, and where in the file.
    pub message: String,
}

/// Read the gain in `path` (see the module docs); it must be `m x n` with finite entries.
pub fn read_gain_file(path: &Path, m: usize, n: usize) -> Result<Mat, GainFileError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| GainFileError {
        file: file.clone(),
        message: format!("cannot read gain file: {e}"),
    })?;
    gain_from_json(&text, m, n, &file)
}

/// Parse a gain from JSON `text` (see the module docs); `origin` names it in errors.
pub fn gain_from_json(text: &str, m: usize, n: usize, origin: &str) -> Result<Mat, GainFileError> {
    let err = |message: String| GainFileError {
        file: origin.to_string(),
        message,
    };
    let value: Value =
        serde_json::from_str(text).map_err(|e| err(format!("not valid JSON: {e}")))?;
    let (k, what) = match &value {
        Value::Array(_) => (&value, "the gain (a bare list of rows)"),
        Value::Object(map) => match map.get("K") {
            Some(k) => (k, "key \"K\""),
            None => {
                return Err(err(
                    "no \"K\" key (expected the JSON of `advobs lqr --json` or `advobs design \
                     --json`, {\"K\": [[..], ..]} or a bare list of rows)"
                        .into(),
                ));
            }
        },
        other => {
            return Err(err(format!(
                "expected a JSON object with a \"K\" key or a list of rows, found {}",
                match other {
                    Value::Null => "null",
                    Value::Bool(_) => "a boolean",
                    Value::Number(_) => "a number",
                    _ => "a string",
                }
            )));
        }
    };
    let rows = k.as_array().ok_or_else(|| {
        err(format!(
            "{what}: K must be a list of rows [[..], ..] (an m x n matrix), found {k}"
        ))
    })?;
    let mut out: Vec<Vec<f64>> = Vec::with_capacity(rows.len());
    for (i, row) in rows.iter().enumerate() {
        let row = row.as_array().ok_or_else(|| {
            err(format!(
                "{what}: K row {} is not a list of numbers (found {row})",
                i + 1
            ))
        })?;
        let mut r = Vec::with_capacity(row.len());
        for (j, v) in row.iter().enumerate() {
            let x = v.as_f64().filter(|x| x.is_finite()).ok_or_else(|| {
                err(format!(
                    "{what}: K entry ({},{}) is not a finite number (found {v})",
                    i + 1,
                    j + 1
                ))
            })?;
            r.push(x);
        }
        out.push(r);
    }
    let cols = out.first().map_or(0, |r| r.len());
    if let Some((i, r)) = out.iter().enumerate().find(|(_, r)| r.len() != cols) {
        return Err(err(format!(
            "{what}: K is ragged: row {} has {} entries but row 1 has {cols}",
            i + 1,
            r.len()
        )));
    }
    if out.len() != m || cols != n {
        return Err(err(format!(
            "{what}: K must be {m}x{n} (inputs x states of the problem), got {}x{cols}",
            out.len()
        )));
    }
    crate::linalg::dense::from_rows(&out).ok_or_else(|| err(format!("{what}: K is ragged")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_three_forms_and_names_what_is_wrong() {
        let k = gain_from_json(r#"{"K": [[1.0, 2.0]], "status": "x"}"#, 1, 2, "k.json").unwrap();
        assert_eq!((k[(0, 0)], k[(0, 1)]), (1.0, 2.0));
        assert!(gain_from_json("[[1.0, 2.0]]", 1, 2, "k.json").is_ok());
        let e = gain_from_json(r#"{"K": [[1.0, 2.0], [3.0, 4.0]]}"#, 1, 2, "k.json").unwrap_err();
        let s = e.to_string();
        assert!(s.starts_with("k.json: key \"K\": K must be 1x2"), "{s}");
        assert!(s.contains("got 2x2"), "{s}");
        let e = gain_from_json(r#"{"K": [["a", 1.0]]}"#, 1, 2, "k.json").unwrap_err();
        assert!(e.to_string().contains("entry (1,1)"), "{e}");
        let e = gain_from_json("3", 1, 2, "k.json").unwrap_err();
        assert!(e.to_string().contains("expected a JSON object"), "{e}");
    }
}
