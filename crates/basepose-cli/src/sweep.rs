//! `basepose sweep`: the paper's Fig. 5, errors of the linear and refined estimates
//! against pixel noise, with the Cramér-Rao figure, as CSV (and a PNG plot). The trials
//! and every number come from `basepose_core::montecarlo::sweep`.
//!
//! The noise axis is in the paper's unit of 1/4 pixel: a level `n` is zero-mean noise of
//! standard deviation `n/4` px on each pixel coordinate (uniform, as the paper, or
//! Gaussian). A level of 0 has no noise to sweep and is skipped with a note.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use basepose_core::montecarlo::{sweep, NoiseKind, SweepOptions, SweepRow};
use basepose_core::refine::{DistortionMode, EstimateOptions};
use basepose_core::scene::{paper_pose, Scene, PAPER_VIEWS};
use basepose_core::Pose;
use serde_json::json;

use crate::commands::{commanded_camera, joints_or_config, locator};
use crate::config::Config;
use crate::fail::{Fail, FailExt};
use crate::output::{finite_or_null, Format};
use crate::plot::{two_panels, Panel, Series};

/// The scene of `basepose sweep` without `--config`: the paper's camera (Table 1: 768 × 494
/// px, dx = 0.0085 mm, dy = 0.0098 mm, centre (384, 247), f = 17.5 mm, S = 1) and bolt
/// head in cm, seen from the paper's 150° view (no `[arm]`).
pub const PAPER_SCENE: &str = r#"
[camera]
width = 768
height = 494
dx = 0.0085
dy = 0.0098
cx = 384.0
cy = 247.0
focal_mm = 17.5
scale = 1.0

[target]
units = "cm"
points = [[0.0, 4.0, 0.42], [-4.0, 3.0, 0.42], [-5.0, -2.0, 0.32], [-1.0, -4.0, 0.40], [3.0, -3.0, 0.40], [4.0, 2.0, 0.25]]
"#;

/// Pixels per unit of the noise axis (the paper's 1/4 px).
const PX_PER_NOISE_UNIT: f64 = 0.25;
/// More levels than this is a typo, not a sweep.
const MAX_LEVELS: usize = 1000;

/// The arguments of `basepose sweep`.
#[derive(Debug)]
pub struct SweepArgs {
    /// Config file (`None`: the paper's scene, [`PAPER_SCENE`]).
    pub config: Option<PathBuf>,
    /// `start:stop:step` (or one level) in units of 1/4 px.
    pub noise: String,
    /// Trials per level.
    pub trials: usize,
    /// CSV output.
    pub out: PathBuf,
    /// PNG plot output.
    pub plot: Option<PathBuf>,
    /// Noise seed.
    pub seed: u64,
    /// Gaussian instead of uniform noise.
    pub gaussian: bool,
    /// Joint values (default: arm.joints of the config).
    pub joints: Option<String>,
    /// Output format.
    pub format: Format,
}

/// Parses `--noise`: `start:stop:step` (inclusive of `stop`) or a single level, in units
/// of 1/4 px.
pub fn parse_noise(text: &str) -> Result<Vec<f64>, Fail> {
    let num = |name: &str, t: &str| -> Result<f64, Fail> {
        let v: f64 = t
            .trim()
            .parse()
            .map_err(|_| Fail::usage(format!("--noise: {name} {t:?} is not a number")))?;
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(Fail::usage(format!("--noise: {name} {v} must be finite and >= 0")))
        }
    };
    let parts: Vec<&str> = text.split(':').collect();
    match parts.as_slice() {
        [one] => Ok(vec![num("level", one)?]),
        [a, b, s] => {
            let (start, stop, step) = (num("start", a)?, num("stop", b)?, num("step", s)?);
            if !(step > 0.0) {
                return Err(Fail::usage("--noise: step must be > 0"));
            }
            if stop < start {
                return Err(Fail::usage(format!("--noise: stop {stop} is below start {start}")));
            }
            // Levels as start + i·step (no accumulated drift); stop is included up to a
            // rounding tolerance.
            let count = ((stop - start) / step + 1e-9).floor() as usize + 1;
            if count > MAX_LEVELS {
                return Err(Fail::usage(format!("--noise: {count} levels (at most {MAX_LEVELS})")));
            }
            Ok((0..count).map(|i| start + i as f64 * step).collect())
        }
        _ => Err(Fail::usage(format!(
            "--noise: {text:?} is not start:stop:step or one level (units of 1/4 px)"
        ))),
    }
}

/// The scene of the sweep and a description of where its camera pose came from, in the
/// target's units.
fn scene_of(cfg: &Config, file: &Path, joints: Option<&str>) -> Result<(Scene, &'static str), Fail> {
    let ctx = format!("config {}: [camera]", file.display());
    let sensor = cfg.sensor().usage(&ctx)?;
    let intr = cfg.known_intrinsics().usage(&ctx)?.ok_or_else(|| {
        Fail::usage(format!(
            "{ctx}: sweep needs focal_mm (and scale, default 1) or K: the true camera of the trials"
        ))
    })?;
    let metres_per_unit = cfg.target.units.metres();
    let (ref_from_camera, source) = if cfg.arm.is_some() {
        let loc = locator(cfg, file)?;
        let q = joints_or_config(joints, cfg, file)?;
        loc.chain().check_joints(&q, &Default::default()).usage("--joints")?;
        let (_, p) = commanded_camera(&loc, &q, file, "sweep")?;
        (
            Pose::new(p.rotation, p.translation / metres_per_unit),
            "commanded base pose, arm joints and hand-eye",
        )
    } else {
        if joints.is_some() {
            return Err(Fail::usage(format!(
                "--joints given but config {} has no [arm]",
                file.display()
            )));
        }
        // The paper's 150° view (Table 1), its camera centre given in cm.
        let (angle, centre_cm) = PAPER_VIEWS[1];
        let p = paper_pose(angle, centre_cm);
        (
            Pose::new(p.rotation, p.translation * (0.01 / metres_per_unit)),
            "the paper's 150° view (no [arm] in the config)",
        )
    };
    let scene = Scene::new(sensor, intr, ref_from_camera, cfg.points()).processing(format!(
        "config {}: the target seen from the sweep's camera pose ({source})",
        file.display()
    ))?;
    Ok((scene, source))
}

/// A CSV cell, six significant digits in plain decimal: non-finite figures (a level where
/// every trial failed) are left empty.
fn cell(v: f64) -> String {
    crate::output::sig(v, 6)
}

const CSV_HEADER: &str = "noise_quarter_px,sigma_px,trials,\
linear_rot_rms_deg,linear_rot_median_deg,linear_trans_rms_pct,linear_trans_median_pct,\
linear_f_rms_pct,linear_f_median_pct,linear_failures,\
refined_rot_rms_deg,refined_rot_median_deg,refined_trans_rms_pct,refined_trans_median_pct,\
refined_f_rms_pct,refined_f_median_pct,refined_failures,\
crlb_rot_deg,crlb_trans_pct,crlb_f_pct,refined_nees_mean,refined_nees_median,refined_nees_coverage_95";

fn csv(rows: &[(f64, SweepRow)]) -> String {
    let mut s = String::from(CSV_HEADER);
    s.push('\n');
    for (level, r) in rows {
        let mut fields = vec![format!("{level}"), cell(r.sigma_px), r.trials.to_string()];
        for e in [&r.linear, &r.refined] {
            fields.extend([
                cell(e.rotation_deg.rms),
                cell(e.rotation_deg.median),
                cell(100.0 * e.translation_rel.rms),
                cell(100.0 * e.translation_rel.median),
                cell(100.0 * e.focal_rel.rms),
                cell(100.0 * e.focal_rel.median),
                e.failures.to_string(),
            ]);
        }
        fields.extend([
            cell(r.bound.rotation_deg),
            cell(100.0 * r.bound.translation_rel),
            cell(100.0 * r.bound.focal_rel),
            r.nees_mean.map_or(String::new(), cell),
            r.nees_median.map_or(String::new(), cell),
            r.nees_coverage_95.map_or(String::new(), cell),
        ]);
        let _ = writeln!(s, "{}", fields.join(","));
    }
    s
}

fn row_json(level: f64, r: &SweepRow) -> serde_json::Value {
    let est = |e: &basepose_core::montecarlo::ErrorStats| {
        json!({
            "rotation_deg": {"rms": finite_or_null(e.rotation_deg.rms), "median": finite_or_null(e.rotation_deg.median)},
            "translation_pct": {"rms": finite_or_null(100.0 * e.translation_rel.rms), "median": finite_or_null(100.0 * e.translation_rel.median)},
            "focal_pct": {"rms": finite_or_null(100.0 * e.focal_rel.rms), "median": finite_or_null(100.0 * e.focal_rel.median)},
            "failures": e.failures,
        })
    };
    json!({
        "noise_quarter_px": level,
        "sigma_px": r.sigma_px,
        "trials": r.trials,
        "linear": est(&r.linear),
        "refined": est(&r.refined),
        "crlb": {
            "rotation_deg": finite_or_null(r.bound.rotation_deg),
            "translation_pct": finite_or_null(100.0 * r.bound.translation_rel),
            "focal_pct": finite_or_null(100.0 * r.bound.focal_rel),
        },
        "refined_nees_mean": r.nees_mean.map(finite_or_null),
        "refined_nees_median": r.nees_median.map(finite_or_null),
        "refined_nees_coverage_95": r.nees_coverage_95.map(finite_or_null),
    })
}

fn plot(path: &Path, rows: &[(f64, SweepRow)], trials: usize, gaussian: bool) -> Result<(), Fail> {
    let x: Vec<f64> = rows.iter().map(|(l, _)| *l).collect();
    let series = |f: &dyn Fn(&SweepRow) -> [f64; 3]| -> Vec<Series> {
        let cols: Vec<[f64; 3]> = rows.iter().map(|(_, r)| f(r)).collect();
        ["linear (RMS)", "refined (RMS)", "Cramér-Rao bound"]
            .iter()
            .enumerate()
            .map(|(k, name)| Series {
                name: (*name).to_string(),
                values: cols.iter().map(|c| c[k]).collect(),
            })
            .collect()
    };
    let rotation = Panel {
        title: "rotation error".into(),
        y_label: "rotation error (deg)".into(),
        series: series(&|r| {
            [
                r.linear.rotation_deg.rms,
                r.refined.rotation_deg.rms,
                r.bound.rotation_deg,
            ]
        }),
    };
    let translation = Panel {
        title: "translation error".into(),
        y_label: "translation error (% of |T|)".into(),
        series: series(&|r| {
            [
                100.0 * r.linear.translation_rel.rms,
                100.0 * r.refined.translation_rel.rms,
                100.0 * r.bound.translation_rel,
            ]
        }),
    };
    let title = format!(
        "Errors of the camera pose against pixel noise ({} noise, {trials} trials per level)",
        if gaussian { "Gaussian" } else { "uniform" }
    );
    two_panels(
        path,
        &title,
        "noise (units of 1/4 px, standard deviation)",
        &x,
        [rotation, translation],
    )
}

/// `basepose sweep`.
pub fn run(a: &SweepArgs) -> Result<(), Fail> {
    // Every output folder before the computation: a missing one neither fails late nor
    // loses the sweep.
    crate::output::ensure_parent(&a.out, "-o")?;
    if let Some(p) = &a.plot {
        crate::output::ensure_parent(p, "--plot")?;
    }
    let (cfg, config) = match &a.config {
        Some(path) => (Config::load(path)?, path.clone()),
        None => {
            let name = PathBuf::from("<built-in paper scene>");
            (Config::parse(PAPER_SCENE, false, &name)?, name)
        }
    };
    let levels = parse_noise(&a.noise)?;
    let (scene, source) = scene_of(&cfg, &config, a.joints.as_deref())?;
    let (zero, levels): (Vec<f64>, Vec<f64>) = levels.into_iter().partition(|&l| l == 0.0);
    if !zero.is_empty() {
        eprintln!("basepose: note: noise level 0 skipped (no noise to sweep; the estimates are exact there)");
    }
    if levels.is_empty() {
        return Err(Fail::usage(format!("--noise {:?}: no level above 0", a.noise)));
    }
    let sigmas: Vec<f64> = levels.iter().map(|l| l * PX_PER_NOISE_UNIT).collect();
    let distortion = match cfg
        .distortion()
        .usage(format!("config {}: [camera]", config.display()))?
    {
        d if d.is_zero() => DistortionMode::None,
        d => DistortionMode::Given(d),
    };
    let options = SweepOptions {
        trials: a.trials,
        seed: a.seed,
        noise: if a.gaussian {
            NoiseKind::Gaussian
        } else {
            NoiseKind::Uniform
        },
        estimate: EstimateOptions::default()
            .with_distortion(distortion)
            .with_line(cfg.line_options()),
        check_global: false,
    };
    let rows = sweep(&scene, &sigmas, &options).processing(format!("sweep of {}", config.display()))?;
    let rows: Vec<(f64, SweepRow)> = levels.into_iter().zip(rows).collect();
    std::fs::write(&a.out, csv(&rows)).processing(format!("cannot write {}", a.out.display()))?;
    if let Some(p) = &a.plot {
        plot(p, &rows, a.trials, a.gaussian)?;
    }
    match a.format {
        Format::Json => println!(
            "{}",
            json!({
                "config": config.display().to_string(),
                "camera_pose": source,
                "noise": if a.gaussian { "gaussian" } else { "uniform" },
                "noise_unit_px": PX_PER_NOISE_UNIT,
                "csv": a.out.display().to_string(),
                "plot": a.plot.as_ref().map(|p| p.display().to_string()),
                "rows": rows.iter().map(|(l, r)| row_json(*l, r)).collect::<Vec<_>>(),
            })
        ),
        Format::Human => {
            println!(
                "sweep of {} ({source}), {} noise, {} trials per level",
                config.display(),
                if a.gaussian { "Gaussian" } else { "uniform" },
                a.trials
            );
            println!(
                "{:>8} {:>8} | {:>10} {:>10} {:>10} | {:>10} {:>10} {:>10}",
                "noise", "σ px", "rot lin°", "rot ref°", "rot CRB°", "T lin %", "T ref %", "T CRB %"
            );
            for (l, r) in &rows {
                println!(
                    "{l:>8.3} {:>8.4} | {:>10.4} {:>10.4} {:>10.4} | {:>10.4} {:>10.4} {:>10.4}",
                    r.sigma_px,
                    r.linear.rotation_deg.rms,
                    r.refined.rotation_deg.rms,
                    r.bound.rotation_deg,
                    100.0 * r.linear.translation_rel.rms,
                    100.0 * r.refined.translation_rel.rms,
                    100.0 * r.bound.translation_rel
                );
            }
            print!("wrote {}", a.out.display());
            if let Some(p) = &a.plot {
                print!(" and {}", p.display());
            }
            println!();
        }
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn noise_ranges() {
        let v = parse_noise("0:2:0.25").unwrap();
        assert_eq!(v.len(), 9);
        assert!((v[8] - 2.0).abs() < 1e-12);
        assert_eq!(parse_noise("1").unwrap(), vec![1.0]);
        assert_eq!(parse_noise("0.5:0.5:1").unwrap(), vec![0.5]);
        for bad in ["", "a:1:1", "0:1:0", "1:0:0.5", "0:1", "-1", "0:1e9:1e-3"] {
            let e = parse_noise(bad).unwrap_err();
            assert_eq!(e.code, 2, "{bad}");
            assert!(e.message.starts_with("--noise"), "{bad}: {}", e.message);
        }
    }
}
