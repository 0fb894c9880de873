//! Presentation: JSON documents and short human tables of results.

use basepose_core::lines::CameraEstimate;
use basepose_core::rotation::{euler_zyz, quat_xyzw, rpy};
use serde_json::{json, Value};

/// Length unit of the printed output (`--units`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LengthUnit {
    /// Metres.
    M,
    /// Centimetres.
    Cm,
    /// Millimetres.
    Mm,
}

impl LengthUnit {
    /// Metres per unit.
    pub fn metres(self) -> f64 {
        match self {
            LengthUnit::M => 1.0,
            LengthUnit::Cm => 0.01,
            LengthUnit::Mm => 0.001,
        }
    }
    /// The unit's name.
    pub fn name(self) -> &'static str {
        match self {
            LengthUnit::M => "m",
            LengthUnit::Cm => "cm",
            LengthUnit::Mm => "mm",
        }
    }
}

/// Lengths as printed: a value in `from` metres-per-unit, shown in `unit`.
#[derive(Debug, Clone, Copy)]
pub struct Lengths {
    /// Multiplies an input length to the printed unit.
    pub factor: f64,
    /// The printed unit's name.
    pub name: &'static str,
}

impl Lengths {
    /// Lengths given in metres, printed in `unit` (metres by default).
    pub fn from_metres(unit: Option<LengthUnit>) -> Self {
        let u = unit.unwrap_or(LengthUnit::M);
        Self {
            factor: 1.0 / u.metres(),
            name: u.name(),
        }
    }
    /// Lengths given in a unit of `metres_per_unit`, printed in `unit` (default: as given).
    pub fn from_unit(metres_per_unit: f64, given_name: &'static str, unit: Option<LengthUnit>) -> Self {
        match unit {
            Some(u) => Self {
                factor: metres_per_unit / u.metres(),
                name: u.name(),
            },
            None => Self {
                factor: 1.0,
                name: given_name,
            },
        }
    }
    /// A length in the printed unit.
    pub fn of(&self, v: f64) -> f64 {
        v * self.factor
    }
}

/// Output format of every command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// A short human-readable table.
    Human,
    /// One JSON document on stdout.
    Json,
}

fn mat_rows<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> Value {
    Value::Array(
        (0..R)
            .map(|i| Value::Array((0..C).map(|j| json!(m[(i, j)])).collect()))
            .collect(),
    )
}

/// The JSON form of a camera estimate (translation in `units`).
pub fn estimate_json(est: &CameraEstimate, units: &Lengths) -> Value {
    let p = &est.ref_from_camera;
    let zyz = euler_zyz(&p.rotation);
    let rpy = rpy(&p.rotation);
    let o = &est.observability;
    json!({
        "focal_mm": est.intrinsics.focal_mm,
        "scale": est.intrinsics.scale,
        "ref_from_camera": mat_rows(&p.to_matrix()),
        "rotation": mat_rows(&p.rotation),
        "camera_centre": [units.of(p.translation.x), units.of(p.translation.y), units.of(p.translation.z)],
        "units": units.name,
        "quat_xyzw": quat_xyzw(&p.rotation),
        "euler_zyz_deg": zyz.map(f64::to_degrees),
        "rpy_deg": rpy.map(f64::to_degrees),
        "rms_px": est.rms_px,
        "method": est.method.name(),
        "singular_values": est.singular_values,
        "observability": {
            "focal_rel_std_per_px": finite_or_null(o.focal_rel_std_per_px),
            "scale_std_per_px": finite_or_null(o.scale_std_per_px),
            "planar_condition": o.planar_condition.map(finite_or_null),
            "poorly_determined": o.poorly_determined,
        },
        "covariance": est.covariance.as_ref().map(mat_rows),
        "misfit": est.misfit.is_some(),
        "warning": est.warning(),
    })
}

/// JSON has no infinity: an unbounded figure is written as null.
pub fn finite_or_null(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// The human table of a camera estimate.
pub fn estimate_table(est: &CameraEstimate, units: &Lengths) -> String {
    let p = &est.ref_from_camera;
    let t = p.translation;
    let [a, b, g] = euler_zyz(&p.rotation).map(f64::to_degrees);
    let o = &est.observability;
    let std = est.std();
    // The value with the digits its std shows (or its usual digits without a covariance).
    let pm = |v: f64, i: usize, digits: usize, unit: &str| {
        std.map_or(with_std(v, f64::NAN, digits, unit), |s| with_std(v, s[i], digits, unit))
    };
    let mut s = String::new();
    match &est.report {
        Some(r) => {
            s += &format!(
                "estimate          refined ({} start, {} iterations, {})\n",
                r.start.name(),
                r.iterations,
                r.stop.name()
            )
        }
        None => s += &format!("estimate          linear ({})\n", est.method.name()),
    }
    s += &format!("focal length      {}\n", pm(est.intrinsics.focal_mm, 0, 4, "mm"));
    s += &format!("scale factor S    {}\n", pm(est.intrinsics.scale, 1, 5, ""));
    s += &format!(
        "camera centre     ({:.4}, {:.4}, {:.4}) {}\n",
        units.of(t.x),
        units.of(t.y),
        units.of(t.z),
        units.name
    );
    s += &format!("Z-Y-Z angles      ({a:.3}, {b:.3}, {g:.3}) deg\n");
    s += &format!("reprojection RMS  {:.4} px\n", est.rms_px);
    if est.estimated[0] || est.report.is_none() {
        s += &format!(
            "f observability   ±{:.2} % per px of noise{}\n",
            100.0 * o.focal_rel_std_per_px,
            if o.poorly_determined {
                "  (poorly determined from this view: fix f and S, or use more views)"
            } else {
                ""
            }
        );
    }
    if est.unobservable {
        s += "warning           some direction is not determined by this view (huge variance)\n";
    }
    if let Some(w) = est.warning() {
        s += &format!("warning           {w}\n");
    }
    s
}

/// The warnings of a located base on one line, separated by "; ".
pub fn warnings_text(warnings: &[basepose_core::HealthWarning]) -> String {
    warnings.iter().map(|w| w.to_string()).collect::<Vec<_>>().join("; ")
}

/// Creates the folder of an output file (nothing for a bare file name), before anything
/// is computed, so that a missing folder neither fails late nor loses a result.
pub fn ensure_parent(path: &std::path::Path, what: &str) -> Result<(), crate::fail::Fail> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => std::fs::create_dir_all(dir).map_err(|e| {
            crate::fail::Fail::usage(format!(
                "{what} {}: cannot create {}: {e}",
                path.display(),
                dir.display()
            ))
        }),
        _ => Ok(()),
    }
}

/// `v` with `digits` significant digits in plain decimal, trailing zeros trimmed
/// (`0.0625`, `169.123`); an exponent only for magnitudes below 1e-4 or from 1e9 on. Empty
/// for a non-finite value (a CSV cell where every trial failed).
pub fn sig(v: f64, digits: usize) -> String {
    if !v.is_finite() {
        return String::new();
    }
    if v == 0.0 {
        return "0".into();
    }
    let magnitude = v.abs().log10().floor() as i32;
    if !(-4..9).contains(&magnitude) {
        return format!("{:.*e}", digits.saturating_sub(1), v);
    }
    let decimals = (digits as i32 - 1 - magnitude).max(0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A value and its standard deviation as `value ± std unit`, both with the decimals that
/// show two significant digits of the std (`0.090145 ± 0.000012 m`); `value unit (fixed)`
/// for a zero std, the value with `fallback` decimals when the std is not finite.
pub fn with_std(v: f64, std: f64, fallback: usize, unit: &str) -> String {
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    if std == 0.0 {
        return format!("{v:.fallback$}{unit} (fixed)");
    }
    if !(std.is_finite() && std > 0.0) {
        return format!("{v:.fallback$}{unit}");
    }
    let decimals = (1 - std.log10().floor() as i32).clamp(0, 15) as usize;
    format!("{v:.decimals$} ± {std:.decimals$}{unit}")
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits() {
        assert_eq!(sig(0.0625, 6), "0.0625");
        assert_eq!(sig(169.1234567, 6), "169.123");
        assert_eq!(sig(10598.0, 6), "10598");
        assert_eq!(sig(2.0, 6), "2");
        assert_eq!(sig(-0.5, 6), "-0.5");
        assert_eq!(sig(1.5e-7, 3), "1.50e-7");
        assert_eq!(sig(f64::NAN, 6), "");
        assert_eq!(with_std(0.0901446848, 1.2e-5, 4, "m"), "0.090145 ± 0.000012 m");
        assert_eq!(with_std(17.5, 0.0, 4, "mm"), "17.5000 mm (fixed)");
        assert_eq!(with_std(-171.79, 0.37, 3, "deg"), "-171.79 ± 0.37 deg");
        assert_eq!(with_std(3.0, 25.0, 3, ""), "3 ± 25");
        assert_eq!(with_std(1.0, f64::NAN, 3, ""), "1.000");
    }
}
