//! The commands other than `demo`: solve, locate, render, fk.

use std::path::Path;

use basepose_core::locate::Locator;
use basepose_core::render::{render_target, Antialias, RenderOptions};
use basepose_core::rotation::{quat_xyzw, rpy};
use basepose_core::{camera, kinematics::SerialChain, read_image, Pose};
use serde_json::json;

use crate::config::Config;
use crate::fail::{Fail, FailExt};
use crate::output::{self, Format, LengthUnit, Lengths};

/// Parses `--joints q1,q2,...`.
pub fn parse_joints(text: &str) -> Result<Vec<f64>, Fail> {
    text.split(',')
        .enumerate()
        .map(|(i, t)| {
            let v: f64 = t
                .trim()
                .parse()
                .map_err(|_| Fail::usage(format!("--joints: value {i} ({t:?}) is not a number")))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(Fail::usage(format!("--joints: value {i} is not finite")))
            }
        })
        .collect()
}

pub(crate) fn joints_or_config(joints: Option<&str>, cfg: &Config, file: &Path) -> Result<Vec<f64>, Fail> {
    match joints {
        Some(j) => parse_joints(j),
        None => cfg.arm.as_ref().and_then(|a| a.joints.clone()).ok_or_else(|| {
            Fail::usage(format!(
                "--joints not given and config {} has no arm.joints",
                file.display()
            ))
        }),
    }
}

fn mat_json(p: &Pose) -> serde_json::Value {
    mat_json_in(p, &Lengths::from_metres(None))
}

/// A pose as a 4×4 JSON array with its translation in the printed unit.
fn mat_json_in(p: &Pose, u: &Lengths) -> serde_json::Value {
    let scaled = Pose::new(p.rotation, p.translation * u.factor);
    let m = scaled.to_matrix();
    json!((0..4)
        .map(|i| (0..4).map(|j| m[(i, j)]).collect::<Vec<_>>())
        .collect::<Vec<_>>())
}

/// `basepose solve`.
pub fn solve(config: &Path, pixels: &Path, format: Format, units: Option<LengthUnit>) -> Result<(), Fail> {
    let cfg = Config::load(config)?;
    let px = crate::pixels::read_pixels(pixels)?;
    let sensor = cfg.sensor().usage(format!("config {}: [camera]", config.display()))?;
    let points = cfg.points();
    if px.len() != points.len() {
        return Err(Fail::usage(format!(
            "pixels {} has {} points but target.points in {} has {}",
            pixels.display(),
            px.len(),
            config.display(),
            points.len()
        )));
    }
    let est = basepose_core::solve_lines(&points, &px, &sensor, &cfg.line_options()).processing(format!(
        "solving {} with {}",
        pixels.display(),
        config.display()
    ))?;
    let units = Lengths::from_unit(cfg.target.units.metres(), cfg.target.units.name(), units);
    match format {
        Format::Json => println!("{}", output::estimate_json(&est, &units)),
        Format::Human => print!("{}", output::estimate_table(&est, &units)),
    }
    Ok(())
}

/// The locator a config describes (target in metres).
pub(crate) fn locator(cfg: &Config, file: &Path) -> Result<Locator, Fail> {
    Ok(cfg.locator(file)?)
}

/// `basepose locate`.
pub fn locate(
    config: &Path,
    image: &Path,
    joints: Option<&str>,
    annotate: Option<&Path>,
    format: Format,
    units: Option<LengthUnit>,
) -> Result<(), Fail> {
    let u = Lengths::from_metres(units);
    let cfg = Config::load(config)?;
    let loc = locator(&cfg, config)?;
    let q = joints_or_config(joints, &cfg, config)?;
    loc.chain().check_joints(&q, &Default::default()).usage("--joints")?;
    let img = read_image(image).usage(format!("--image {}", image.display()))?;
    let l = loc.locate(&img, &q).processing(format!("image {}", image.display()))?;
    if let Some(path) = annotate {
        let reproj = camera::project_points(
            loc.sensor(),
            &l.camera.intrinsics,
            &l.camera.ref_from_camera,
            loc.target_points(),
        )
        .processing("reprojecting the model")?;
        crate::draw::annotate(&img, &l.vertices, &reproj, loc.sensor().cx, loc.sensor().cy, path)?;
    }
    let (x, y, yaw) = (u.of(l.planar.0), u.of(l.planar.1), l.planar.2);
    let (sx, sy, syaw) = (u.of(l.planar_std.0), u.of(l.planar_std.1), l.planar_std.2);
    let correction = l.correction.map(|c| (u.of(c.0), u.of(c.1), c.2));
    let n = u.name;
    match format {
        Format::Json => {
            // The covariance stays in metres and radians (SI), like the URDF.
            let cov: Vec<Vec<f64>> = (0..6)
                .map(|i| (0..6).map(|j| l.base_covariance[(i, j)]).collect())
                .collect();
            let doc = json!({
                "image": image.display().to_string(),
                "units": n,
                "ref_from_base": mat_json_in(&l.ref_from_base, &u),
                "base_covariance_si": cov,
                "planar": [x, y, yaw],
                "planar_std": [sx, sy, syaw],
                "correction": correction.map(|c| [c.0, c.1, c.2]),
                "out_of_plane": {"dz": u.of(l.out_of_plane.dz), "roll": l.out_of_plane.roll, "pitch": l.out_of_plane.pitch},
                "vertices": l.vertices.iter().map(|v| [v.x, v.y]).collect::<Vec<_>>(),
                "camera": output::estimate_json(&l.camera, &u),
            });
            println!("{doc}");
        }
        Format::Human => {
            println!("base x, y       {x:.4}, {y:.4} {n}  (± {sx:.5}, {sy:.5} {n})");
            println!(
                "base yaw        {:.3} deg (± {:.3})",
                yaw.to_degrees(),
                syaw.to_degrees()
            );
            if let Some((dx, dy, dyaw)) = correction {
                println!(
                    "correction      dx {dx:.4} {n}, dy {dy:.4} {n}, dyaw {:.3} deg",
                    dyaw.to_degrees()
                );
            }
            println!(
                "out of plane    dz {:.4} {n}, tilt {:.3} deg",
                u.of(l.out_of_plane.dz),
                l.out_of_plane.tilt.to_degrees()
            );
            print!("{}", output::estimate_table(&l.camera, &u));
        }
    }
    Ok(())
}

/// The true camera a config describes at `joints`: its known intrinsics and
/// `ref_from_camera` (metres) = commanded `ref_from_base` · `base_from_hand(q)` ·
/// `hand_from_camera`. Shared by `render` and `sweep`; `what` names the command in errors.
pub(crate) fn commanded_camera(
    loc: &Locator,
    joints: &[f64],
    file: &Path,
    what: &str,
) -> Result<(camera::Intrinsics, Pose), Fail> {
    let intr = loc.intrinsics().copied().ok_or_else(|| {
        Fail::usage(format!(
            "config {}: [camera] needs focal_mm (or K) to {what}",
            file.display()
        ))
    })?;
    let ref_from_base = loc.commanded_ref_from_base().copied().ok_or_else(|| {
        Fail::usage(format!(
            "config {}: [base].commanded is needed to {what}",
            file.display()
        ))
    })?;
    let base_from_hand = loc.chain().base_from_tip(joints).usage("--joints")?;
    Ok((intr, ref_from_base * base_from_hand * *loc.hand_from_camera()))
}

/// The image of the configured target: the hexagon's filled outline, a chessboard's
/// squares or one tag36h11 tag (ids 0 to 15), through the pinhole (distortion bends the
/// hexagon's edges only).
fn render_configured(
    cfg: &Config,
    file: &Path,
    loc: &Locator,
    intr: &camera::Intrinsics,
    ref_from_camera: &Pose,
    opts: &RenderOptions,
) -> Result<basepose_core::GrayImage, Fail> {
    use basepose_config::BuiltTarget;
    use basepose_core::image::render_patterns::{render_chessboard, render_tag36h11};
    use basepose_core::nalgebra::Vector3;
    let s = loc.sensor();
    let quad = |points: &[Vector3<f64>]| -> Result<[basepose_core::nalgebra::Vector2<f64>; 4], Fail> {
        let px = camera::project_points(s, intr, ref_from_camera, points).processing("projecting the target")?;
        Ok([px[0], px[1], px[2], px[3]])
    };
    match cfg.target_m(file)? {
        BuiltTarget::Hexagon(_) => {
            render_target(loc.target_points(), s, intr, ref_from_camera, opts).processing("rendering")
        }
        BuiltTarget::Chessboard(b) => {
            let (w, h, q) = (b.cols() as f64 * b.square(), b.rows() as f64 * b.square(), b.square());
            let outline = quad(&[
                Vector3::new(-q, -q, 0.0),
                Vector3::new(w, -q, 0.0),
                Vector3::new(w, h, 0.0),
                Vector3::new(-q, h, 0.0),
            ])?;
            Ok(render_chessboard(s.width, s.height, b.cols(), b.rows(), &outline, opts)
                .processing("rendering")?
                .0)
        }
        BuiltTarget::AprilTags(t) if t.tags().len() == 1 => {
            let corners = quad(loc.target_points())?;
            render_tag36h11(s.width, s.height, t.tags()[0].id, &corners, opts)
                .processing("rendering the tag (tag36h11 ids 0 to 15)")
        }
        BuiltTarget::AprilTags(_) => Err(Fail::usage(format!(
            "config {}: render draws one AprilTag; this target has several",
            file.display()
        ))),
    }
}

/// `basepose render`: the image the arm's camera sees from the commanded base pose.
#[allow(clippy::too_many_arguments)]
pub fn render(
    config: &Path,
    joints: Option<&str>,
    out: &Path,
    noise: f64,
    blur: f64,
    seed: u64,
    format: Format,
) -> Result<(), Fail> {
    let cfg = Config::load(config)?;
    let loc = locator(&cfg, config)?;
    let q = joints_or_config(joints, &cfg, config)?;
    let (intr, ref_from_camera) = commanded_camera(&loc, &q, config, "render")?;
    let opts = RenderOptions {
        antialias: Antialias::Exact,
        noise_sigma: noise,
        blur_sigma: blur,
        seed,
        ..RenderOptions::default()
    };
    let img = render_configured(&cfg, config, &loc, &intr, &ref_from_camera, &opts)?;
    std::fs::write(out, img.to_png().processing("encoding PNG")?)
        .processing(format!("cannot write {}", out.display()))?;
    let px =
        camera::project_points(loc.sensor(), &intr, &ref_from_camera, loc.target_points()).processing("projecting")?;
    match format {
        Format::Json => println!(
            "{}",
            json!({"image": out.display().to_string(), "ref_from_camera": mat_json(&ref_from_camera),
                   "vertices": px.iter().map(|v| [v.x, v.y]).collect::<Vec<_>>()})
        ),
        Format::Human => {
            println!("wrote {} ({}×{})", out.display(), img.width, img.height);
            for (i, p) in px.iter().enumerate() {
                println!("  vertex {i}: ({:.4}, {:.4}) px", p.x, p.y);
            }
        }
    }
    Ok(())
}

/// `basepose fk`.
pub fn fk(
    urdf: &Path,
    base_link: &str,
    tip: &str,
    joints: &str,
    format: Format,
    units: Option<LengthUnit>,
) -> Result<(), Fail> {
    let u = Lengths::from_metres(units);
    let chain = SerialChain::from_urdf_file(urdf, base_link, tip).usage(format!("--urdf {}", urdf.display()))?;
    let q = parse_joints(joints)?;
    let p = chain.base_from_tip(&q).usage("--joints")?;
    let t = p.translation * u.factor;
    let n = u.name;
    let [r, pi, y] = rpy(&p.rotation);
    match format {
        Format::Json => println!(
            "{}",
            json!({"base_from_tip": mat_json_in(&p, &u), "units": n, "xyz": [t.x, t.y, t.z], "rpy": [r, pi, y],
                   "quat_xyzw": quat_xyzw(&p.rotation), "joint_names": chain.joint_names()})
        ),
        Format::Human => {
            println!(
                "{base_link} → {tip} ({} joints: {})",
                chain.dof(),
                chain.joint_names().join(", ")
            );
            println!("xyz  {:.6} {:.6} {:.6} {n}", t.x, t.y, t.z);
            println!("rpy  {r:.6} {pi:.6} {y:.6} rad");
            let m = Pose::new(p.rotation, t).to_matrix();
            for i in 0..4 {
                println!(
                    "  [{:>10.6} {:>10.6} {:>10.6} {:>10.6}]",
                    m[(i, 0)],
                    m[(i, 1)],
                    m[(i, 2)],
                    m[(i, 3)]
                );
            }
        }
    }
    Ok(())
}
