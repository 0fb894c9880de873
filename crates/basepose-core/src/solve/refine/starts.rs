//! Starts of [`super::estimate_camera`] that are not the linear solutions themselves: the
//! undistortion at a provisional f, S for the linear starts, and the focal-length scan
//! that runs when no linear start is left.

use nalgebra::{Vector2, Vector3};

use super::chart::State;
use super::{reprojection_cost, EstimateOptions};
use crate::camera::{undistort_pixels, Distortion, Intrinsics, Sensor};
use crate::error::{Error, Result};
use crate::solve::estimate::StartKind;
use crate::solve::lines::{linear_solution, Axes};
use crate::solve::pnp::{pose_candidates, PoseStart};

/// The pose-only start of a focal-length scan: without f, focal lengths from a vertical
/// field of view of ~160° down to ~3° (with f given, that f), each with the homography
/// and DLT pose starts on the pixels undistorted at it; the best-reprojecting one (cost
/// with the distortion). A rare fallback: for noisy data where the linear solution has a
/// point behind the camera, and for a given distortion the provisional f cannot undo.
pub(super) fn focal_scan_start(
    object_points: &[Vector3<f64>],
    axes: &Axes,
    pixels: &[Vector2<f64>],
    sensor: &Sensor,
    options: &EstimateOptions,
    dist: &Distortion,
) -> Result<Option<(StartKind, State)>> {
    let focals: Vec<f64> = match options.focal_mm {
        Some(f) => vec![f],
        None => (0..16)
            .map(|k| 0.1 * 1.5f64.powi(k) * f64::from(sensor.height) * sensor.dy)
            .collect(),
    };
    let mut best: Option<(f64, StartKind, State)> = None;
    for f in focals {
        let ideal = Intrinsics::new(f, options.scale.unwrap_or(1.0))?;
        let intr = ideal.with_distortion(*dist);
        let Ok(und) = undistort_pixels(sensor, &intr, pixels) else {
            continue;
        };
        let Ok(c) = pose_candidates(object_points, axes, &und, sensor, &ideal) else {
            continue;
        };
        for (kind, pose) in c {
            let kind = match kind {
                PoseStart::Homography => StartKind::Homography,
                PoseStart::Dlt => StartKind::Dlt,
            };
            let st = State { intr, pose };
            if let Some(cost) = reprojection_cost(sensor, &intr, &pose, object_points, pixels) {
                if best.as_ref().is_none_or(|(b, _, _)| cost < *b) {
                    best = Some((cost, kind, st));
                }
            }
        }
    }
    Ok(best.map(|(_, kind, st)| (kind, st)))
}

/// The pixels undistorted at a provisional f, S: the given ones, or those of the linear
/// solution on the distorted pixels. Errors name the provisional values, which are
/// basepose's guess, not the caller's.
pub(super) fn provisional_undistortion(
    object_points: &[Vector3<f64>],
    axes: &Axes,
    pixels: &[Vector2<f64>],
    sensor: &Sensor,
    options: &EstimateOptions,
    dist: &Distortion,
) -> Result<Vec<Vector2<f64>>> {
    let (focal_mm, scale) = match (options.focal_mm, options.scale) {
        (Some(f), Some(s)) => (f, s),
        (f, s) => {
            let first =
                linear_solution(object_points, axes, pixels, sensor, &options.line).map_err(|e| Error::Degenerate {
                    what: "the provisional f of the undistortion",
                    reason: format!("the linear solution on the distorted pixels failed: {e}"),
                })?;
            (
                f.unwrap_or(first.intrinsics.focal_mm),
                s.unwrap_or(first.intrinsics.scale),
            )
        }
    };
    let approx = Intrinsics::new(focal_mm, scale)
        .map_err(|e| Error::Degenerate {
            what: "the provisional f of the undistortion",
            reason: format!("the linear solution on the distorted pixels gave f = {focal_mm} mm, S = {scale}: {e}"),
        })?
        .with_distortion(*dist);
    undistort_pixels(sensor, &approx, pixels).map_err(|e| Error::Degenerate {
        what: "the provisional f of the undistortion",
        reason: format!(
            "undistorting at basepose's provisional f = {focal_mm:.4} mm, S = {scale:.4} (the linear solution on the \
             distorted pixels, not a value you gave) failed: {e}"
        ),
    })
}
