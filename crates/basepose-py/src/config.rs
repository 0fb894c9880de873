//! Bindings of `basepose_config`: a config from a file path (str or os.PathLike) or from
//! a Python dict of the same schema.
//!
//! A dict goes through JSON, one value per line (`json.dumps(d, indent=1)`); a parse
//! error, which serde reports at a line and column of that text, is reported at the
//! dotted field path instead (`camera.width: invalid type ...`), since the caller never
//! saw the text. numpy arrays and scalars in the dict are taken as their lists and
//! numbers.

use std::path::{Path, PathBuf};

use basepose_config::Config;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{to_py, ConfigError, IntoPy};

/// The name of a dict config in messages and the base of its relative paths.
pub const DICT_SOURCE: &str = "<dict>";

/// A config and the path its relative file names are resolved against.
pub fn load(py: Python<'_>, config: &Bound<'_, PyAny>) -> PyResult<(Config, PathBuf)> {
    if let Ok(d) = config.cast::<PyDict>() {
        return Ok((from_dict(py, d)?, PathBuf::from(DICT_SOURCE)));
    }
    let path = crate::convert::path_arg(config, "config").map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err("config: expected a path (str or os.PathLike) or a dict")
    })?;
    Ok((Config::load(&path).py_err()?, path))
}

/// `numpy` values as plain lists and numbers for `json.dumps(default=...)`.
#[pyfunction]
fn json_default(obj: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
    if obj.hasattr("tolist")? {
        return Ok(obj.call_method0("tolist")?.unbind());
    }
    let ty = obj.get_type().name().map(|n| n.to_string()).unwrap_or_default();
    Err(pyo3::exceptions::PyTypeError::new_err(format!(
        "config: a value of type {ty} is not a number, string, list or dict"
    )))
}

fn from_dict(py: Python<'_>, d: &Bound<'_, PyDict>) -> PyResult<Config> {
    let kwargs = PyDict::new(py);
    kwargs.set_item("indent", 1)?;
    kwargs.set_item("default", wrap_pyfunction!(json_default, py)?)?;
    let text: String = py
        .import("json")?
        .call_method("dumps", (d,), Some(&kwargs))?
        .extract()?;
    Config::parse(&text, true, Path::new(DICT_SOURCE)).map_err(|e| {
        let message = e.to_string();
        match located(&message) {
            Some((head, line)) => ConfigError::new_err(with_field(head, &field_at(&text, line))),
            None => to_py(e),
        }
    })
}

/// Splits "… at line N column M" into the message before it and N.
fn located(message: &str) -> Option<(&str, usize)> {
    let (head, tail) = message.rsplit_once(" at line ")?;
    let (line, column) = tail.split_once(" column ")?;
    column.trim().parse::<usize>().ok()?;
    Some((head, line.trim().parse().ok()?))
}

/// "config <dict>: cause" → "config <dict>: field: cause".
fn with_field(head: &str, field: &str) -> String {
    let prefix = format!("config {DICT_SOURCE}: ");
    let cause = head.strip_prefix(&prefix).unwrap_or(head);
    if field.is_empty() {
        format!("{prefix}{cause}")
    } else {
        format!("{prefix}{field}: {cause}")
    }
}

/// One open container of the JSON text: its kind and the child being read.
#[derive(Debug)]
struct Open {
    object: bool,
    key: Option<String>,
    index: Option<usize>,
}

/// The dotted path (`target.points[2]`) of what line `line` (1-based) of `json.dumps(d,
/// indent=1)` text holds: the value on it, or the container a closing bracket ends.
fn field_at(text: &str, line: usize) -> String {
    let mut stack: Vec<Open> = Vec::new();
    for (n, raw) in text.lines().enumerate() {
        let s = raw.trim();
        let last = n + 1 == line;
        if s.starts_with('}') || s.starts_with(']') {
            if last {
                return path(&stack[..stack.len().saturating_sub(1)]);
            }
            stack.pop();
            continue;
        }
        let rest = match stack.last_mut() {
            Some(top) if top.object => {
                let (key, rest) = split_key(s);
                top.key = Some(key);
                rest
            }
            Some(top) => {
                top.index = Some(top.index.map_or(0, |i| i + 1));
                s
            }
            None => s,
        };
        if last {
            return path(&stack);
        }
        let rest = rest.trim_end_matches(',');
        if rest == "{" || rest == "[" {
            stack.push(Open {
                object: rest == "{",
                key: None,
                index: None,
            });
        }
    }
    path(&stack)
}

/// `"key": rest` → (key, rest), the key's JSON escapes left as written.
fn split_key(s: &str) -> (String, &str) {
    let body = s.strip_prefix('"').unwrap_or(s);
    let mut escaped = false;
    for (i, c) in body.char_indices() {
        match c {
            '\\' if !escaped => escaped = true,
            '"' if !escaped => {
                let rest = body[i + 1..].trim_start_matches(':').trim_start();
                return (body[..i].to_string(), rest);
            }
            _ => escaped = false,
        }
    }
    (body.to_string(), "")
}

fn path(stack: &[Open]) -> String {
    let mut out = String::new();
    for open in stack {
        match (&open.key, open.index) {
            (Some(k), _) if open.object => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(k);
            }
            (_, Some(i)) if !open.object => out.push_str(&format!("[{i}]")),
            _ => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "{\n \"camera\": {\n  \"width\": \"x\",\n  \"height\": 494\n },\n \"target\": {\n  \"points\": [\n   [\n    1,\n    2\n   ]\n  ]\n }\n}";

    #[test]
    fn paths_of_lines() {
        assert_eq!(field_at(TEXT, 1), "");
        assert_eq!(field_at(TEXT, 2), "camera");
        assert_eq!(field_at(TEXT, 3), "camera.width");
        assert_eq!(field_at(TEXT, 5), "camera");
        assert_eq!(field_at(TEXT, 10), "target.points[0][1]");
        assert_eq!(field_at(TEXT, 11), "target.points[0]");
        assert_eq!(field_at(TEXT, 12), "target.points");
    }

    #[test]
    fn location_split() {
        assert_eq!(
            located("config <dict>: unknown field `w` at line 3 column 7"),
            Some(("config <dict>: unknown field `w`", 3))
        );
        assert_eq!(located("config <dict>: [camera]: dx must be > 0"), None);
    }
}
