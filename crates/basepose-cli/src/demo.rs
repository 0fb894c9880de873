//! `basepose demo`: the paper's 150° scene end to end on built-in defaults — render the
//! bolt head as the youBot-class arm's wrist camera sees it, detect the six vertices,
//! estimate the camera (linear and refined), run FK, locate the base, and compare
//! everything with the truth and the Cramér-Rao figure.

use std::path::Path;

use basepose_core::crlb::crlb;
use basepose_core::locate::{camera_to_base_jacobian, Locator};
use basepose_core::rotation::rotation_angle;
use basepose_core::scene::ArmScene;
use basepose_core::{base, lines, Pose};
use nalgebra::SMatrix;
use serde_json::json;

use crate::fail::{Fail, FailExt};
use crate::output::{self, Format};

/// The simulated wheel slip: where the base really is, relative to where it was sent
/// (x m, y m, yaw rad).
const SLIP: (f64, f64, f64) = (0.03, -0.02, 0.035);
/// Image noise of the render, grey levels.
const IMAGE_NOISE: f64 = 2.0;
/// Vertex noise assumed for the covariance and the bound: the detector's measured
/// accuracy on such renders (BENCHMARKS.md: ~0.01 px).
const VERTEX_SIGMA_PX: f64 = 0.01;

/// Runs the demo; writes `demo.png` (annotated) and `demo.json` into `out`.
pub fn run(out: &Path, format: Format) -> Result<(), Fail> {
    std::fs::create_dir_all(out).usage(format!("--out {}: cannot create the directory", out.display()))?;
    let truth = ArmScene::paper_150_youbot().processing("building the demo scene")?;
    let view = &truth.view;
    let img = view.render(IMAGE_NOISE, 150).processing("rendering the bolt")?;
    // The base was commanded to a pose the wheels missed by SLIP.
    let slip = base::pose_from_planar(SLIP.0, SLIP.1, SLIP.2);
    let commanded = truth.ref_from_base * slip.inverse();
    let locator = Locator::new(
        view.sensor,
        view.points.clone(),
        truth.chain.clone(),
        truth.hand_from_camera,
    )
    .processing("building the demo locator")?
    .with_sigma_px(VERTEX_SIGMA_PX)
    .with_commanded(commanded)
    .with_floor_height(truth.ref_from_base.translation.z);
    let located = locator
        .locate(&img, &truth.joints)
        .processing("locating the base in the rendered frame")?;
    let known = locator
        .clone()
        .with_intrinsics(view.intrinsics)
        .locate_pixels(&located.vertices, &truth.joints)
        .processing("locating with known intrinsics")?;
    let linear = lines::solve_lines(
        &view.points,
        &located.vertices,
        &view.sensor,
        &lines::LineOptions::default(),
    )
    .processing("linear solve on the detected vertices")?;

    // Errors against the truth.
    let vertex_rms = (located
        .vertices
        .iter()
        .zip(&view.pixels)
        .map(|(a, b)| (a - b).norm_squared())
        .sum::<f64>()
        / view.pixels.len() as f64)
        .sqrt();
    let base_err = |p: &Pose| (p.translation - truth.ref_from_base.translation).norm();
    let linear_base = linear.ref_from_camera * (truth.ref_from_base.inverse() * view.ref_from_camera).inverse();
    // The Cramér-Rao figure of the base position for this setup (f, S free and known).
    let bound = |fix: bool| -> Result<f64, Fail> {
        let c = crlb(
            &view.points,
            &view.sensor,
            &view.intrinsics,
            &view.ref_from_camera,
            VERTEX_SIGMA_PX,
            fix,
        )
        .processing("Cramér-Rao bound")?;
        let k = if fix { 0 } else { 2 };
        let pose_block = SMatrix::<f64, 6, 6>::from_fn(|i, j| c[(k + i, k + j)]);
        let j = camera_to_base_jacobian(&view.ref_from_camera, &truth.ref_from_base);
        let cb = j * pose_block * j.transpose();
        Ok((cb[(3, 3)] + cb[(4, 4)] + cb[(5, 5)]).sqrt())
    };
    let (bound_free, bound_known) = (bound(false)?, bound(true)?);
    let true_correction = base::planar_correction(&commanded, &truth.ref_from_base);
    let png = out.join("demo.png");
    let annotation = crate::draw::Annotation::of_location(&locator, &located, &output::Lengths::from_metres(None))?;
    crate::draw::annotate(&img, &annotation, &png)?;
    let input_png = out.join("demo_input.png");
    std::fs::write(&input_png, img.to_png().processing("encoding the input image")?)
        .processing(format!("cannot write {}", input_png.display()))?;

    let (x, y, yaw) = located.planar;
    let (tx, ty, tyaw) = base::planar_pose(&truth.ref_from_base);
    let c = located.correction.unwrap_or((f64::NAN, f64::NAN, f64::NAN));
    let doc = json!({
        "scene": "paper 150° view (SPEC §5), bolt head, youBot-class arm, f = 17.5 mm, S = 1",
        "joints": truth.joints,
        "vertex_rms_error_px": vertex_rms,
        "truth": {"focal_mm": view.intrinsics.focal_mm, "scale": view.intrinsics.scale,
                  "base_planar": [tx, ty, tyaw], "correction": [true_correction.0, true_correction.1, true_correction.2]},
        "linear": {"focal_mm": linear.intrinsics.focal_mm, "scale": linear.intrinsics.scale,
                   "base_position_error_m": base_err(&linear_base)},
        "refined": {"focal_mm": located.camera.intrinsics.focal_mm, "scale": located.camera.intrinsics.scale,
                    "focal_std_mm": located.camera.std().map(|s| s[0]),
                    "base_planar": [x, y, yaw], "base_planar_std": [located.planar_std.0, located.planar_std.1, located.planar_std.2],
                    "base_position_error_m": base_err(&located.ref_from_base),
                    "base_rotation_error_rad": rotation_angle(&(located.ref_from_base.rotation * truth.ref_from_base.rotation.transpose())),
                    "crlb_base_position_m": bound_free,
                    "correction": [c.0, c.1, c.2],
                    "out_of_plane": {"dz_m": located.out_of_plane.dz, "tilt_rad": located.out_of_plane.tilt}},
        "known_intrinsics": {"base_position_error_m": base_err(&known.ref_from_base), "crlb_base_position_m": bound_known},
        "annotated_png": png.display().to_string(),
        "sigma_px_assumed": VERTEX_SIGMA_PX,
    });
    let json_path = out.join("demo.json");
    std::fs::write(&json_path, format!("{doc:#}\n")).processing(format!("cannot write {}", json_path.display()))?;
    match format {
        Format::Json => println!("{doc}"),
        Format::Human => {
            let mm = 1000.0;
            println!("basepose demo: the paper's 150° view of the bolt head, youBot-class arm, 768×494 camera");
            println!(
                "  rendered with {IMAGE_NOISE} grey levels of noise; detected vertex error {vertex_rms:.4} px RMS"
            );
            println!("                          truth        linear       refined (f, S free)");
            let std = located.camera.std().map_or(f64::NAN, |s| s[0]);
            println!(
                "  focal length (mm)   {:>9.4}    {:>9.4}    {}",
                view.intrinsics.focal_mm,
                linear.intrinsics.focal_mm,
                output::with_std(located.camera.intrinsics.focal_mm, std, 4, "")
            );
            println!(
                "  scale factor S      {:>9.5}    {:>9.5}    {:>9.5}",
                view.intrinsics.scale, linear.intrinsics.scale, located.camera.intrinsics.scale
            );
            // One unit per row: the base position in mm, its std too.
            println!(
                "  base x (mm)         {:>9.2}                 {}",
                tx * mm,
                output::with_std(x * mm, located.planar_std.0 * mm, 2, "")
            );
            println!(
                "  base y (mm)         {:>9.2}                 {}",
                ty * mm,
                output::with_std(y * mm, located.planar_std.1 * mm, 2, "")
            );
            println!(
                "  base yaw (deg)      {:>9.3}                 {}",
                tyaw.to_degrees(),
                output::with_std(yaw.to_degrees(), located.planar_std.2.to_degrees(), 3, "")
            );
            println!(
                "  base position error (mm): linear {:.3}, refined {:.3} (Cramér-Rao {:.3}), known f and S {:.3} (Cramér-Rao {:.3})",
                base_err(&linear_base) * mm,
                base_err(&located.ref_from_base) * mm,
                bound_free * mm,
                base_err(&known.ref_from_base) * mm,
                bound_known * mm
            );
            println!(
                "  planar correction (dx, dy m, dyaw deg): measured ({:.4}, {:.4}, {:.3}), true ({:.4}, {:.4}, {:.3})",
                c.0,
                c.1,
                c.2.to_degrees(),
                true_correction.0,
                true_correction.1,
                true_correction.2.to_degrees()
            );
            println!(
                "  wrote {} (annotated), {}, {}",
                png.display(),
                input_png.display(),
                json_path.display()
            );
        }
    }
    Ok(())
}
