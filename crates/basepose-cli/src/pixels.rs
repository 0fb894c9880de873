//! Reading pixel coordinates from CSV (`x,y` per line, optional header, `#` comments) or
//! JSON (`[[x, y], ...]` or `{"pixels": [[x, y], ...]}`).

use std::path::Path;

use nalgebra::Vector2;

use crate::fail::{Fail, FailExt};

/// Reads an (N, 2) pixel list from a file, by extension (`.json` or anything else as CSV).
pub fn read_pixels(path: &Path) -> Result<Vec<Vector2<f64>>, Fail> {
    let text = std::fs::read_to_string(path).usage(format!("cannot read pixels {}", path.display()))?;
    let is_json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
    if is_json {
        parse_json(&text).map_err(|m| Fail::usage(format!("pixels {}: {m}", path.display())))
    } else {
        parse_csv(&text).map_err(|m| Fail::usage(format!("pixels {}: {m}", path.display())))
    }
}

fn parse_json(text: &str) -> Result<Vec<Vector2<f64>>, String> {
    let v: serde_json::Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
    let arr = match &v {
        serde_json::Value::Array(a) => a,
        serde_json::Value::Object(o) => match o.get("pixels") {
            Some(serde_json::Value::Array(a)) => a,
            _ => return Err("expected an array [[x, y], ...] or an object with a \"pixels\" array".into()),
        },
        _ => return Err("expected an array [[x, y], ...]".into()),
    };
    arr.iter()
        .enumerate()
        .map(|(i, p)| {
            let xy = p
                .as_array()
                .filter(|a| a.len() == 2)
                .ok_or(format!("pixels[{i}] is not a pair [x, y]"))?;
            let x = xy[0].as_f64().ok_or(format!("pixels[{i}][0] is not a number"))?;
            let y = xy[1].as_f64().ok_or(format!("pixels[{i}][1] is not a number"))?;
            finite(i, x, y)
        })
        .collect()
}

fn finite(i: usize, x: f64, y: f64) -> Result<Vector2<f64>, String> {
    if x.is_finite() && y.is_finite() {
        Ok(Vector2::new(x, y))
    } else {
        Err(format!("point {i} is not finite ({x}, {y})"))
    }
}

fn parse_csv(text: &str) -> Result<Vec<Vector2<f64>>, String> {
    let mut out = Vec::new();
    let mut header_seen = false;
    for (lineno, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line
            .split([',', ';', '\t', ' '])
            .map(str::trim)
            .filter(|f| !f.is_empty())
            .collect();
        let parsed: Option<Vec<f64>> = fields.iter().map(|f| f.parse::<f64>().ok()).collect();
        match parsed {
            Some(v) if v.len() == 2 => {
                out.push(finite(out.len(), v[0], v[1]).map_err(|m| format!("line {}: {m}", lineno + 1))?)
            }
            None if out.is_empty() && !header_seen => header_seen = true, // one header line
            _ => return Err(format!("line {}: expected two numbers x,y, got {line:?}", lineno + 1)),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_and_json() {
        assert_eq!(
            parse_csv("x,y\n1,2\n# c\n3.5, 4\n").unwrap(),
            vec![Vector2::new(1.0, 2.0), Vector2::new(3.5, 4.0)]
        );
        assert!(parse_csv("1,2\n3\n").unwrap_err().contains("line 2"));
        assert_eq!(
            parse_json("{\"pixels\": [[1, 2]]}").unwrap(),
            vec![Vector2::new(1.0, 2.0)]
        );
        assert!(parse_json("[[1]]").unwrap_err().contains("pixels[0]"));
    }
}
