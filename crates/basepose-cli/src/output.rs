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
    let pm = |i: usize| {
        std.map_or(String::new(), |s| {
            if s[i] > 0.0 {
                format!(" ± {:.4}", s[i])
            } else {
                " (fixed)".into()
            }
        })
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
    s += &format!("focal length      {:.4} mm{}\n", est.intrinsics.focal_mm, pm(0));
    s += &format!("scale factor S    {:.5}{}\n", est.intrinsics.scale, pm(1));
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
