//! The coverage plot of a calibration (PNG): where the corners of every view fell in the
//! image, and each corner's residual (detected minus reprojected) as an arrow drawn
//! magnified, so that an uncovered corner of the image or a systematic residual pattern
//! shows at a glance.

use std::path::Path;

use basepose_core::calibrate::IntrinsicsCalibration;
use basepose_core::project_points;
use nalgebra::{Vector2, Vector3};
use plotters::prelude::*;

use crate::fail::Fail;

/// How many times the residual arrows are magnified.
pub const ARROW_GAIN: f64 = 20.0;

/// Writes the coverage plot of `c` for views of `points` seen at `pixels`.
pub fn write(
    path: &Path,
    c: &IntrinsicsCalibration,
    points: &[Vec<Vector3<f64>>],
    pixels: &[Vec<Vector2<f64>>],
) -> Result<(), Fail> {
    let fail = |e: &dyn std::fmt::Display| Fail::processing(format!("--coverage {}: {e}", path.display()));
    plotters::style::register_font("sans-serif", FontStyle::Normal, ttf_noto_sans::REGULAR)
        .map_err(|_| fail(&"the embedded font is not a valid TTF"))?;
    let (w, h) = (f64::from(c.sensor.width), f64::from(c.sensor.height));
    let scale = 900.0 / w.max(h);
    let size = ((w * scale) as u32 + 90, (h * scale) as u32 + 110);
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let title = format!(
        "{} views, RMS {:.3} px; arrows: residual x{ARROW_GAIN:.0}",
        pixels.len(),
        c.rms_px_all
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(50)
        // Image rows grow downwards, as on screen.
        .build_cartesian_2d(-0.5..w - 0.5, h - 0.5..-0.5)
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(|e| fail(&e))?;
    for (v, (obj, px)) in points.iter().zip(pixels).enumerate() {
        let colour = Palette99::pick(v).to_rgba();
        let Some(pose) = c.ref_from_camera.get(v) else {
            continue;
        };
        let reprojected = project_points(obj, &c.sensor, &c.intrinsics, pose).map_err(|e| fail(&e))?;
        chart
            .draw_series(px.iter().map(|p| Circle::new((p.x, p.y), 2, colour.filled())))
            .map_err(|e| fail(&e))?;
        chart
            .draw_series(px.iter().zip(&reprojected).map(|(p, q)| {
                let tip = q + (p - q) * ARROW_GAIN;
                PathElement::new(vec![(q.x, q.y), (tip.x, tip.y)], colour.stroke_width(1))
            }))
            .map_err(|e| fail(&e))?;
    }
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}
