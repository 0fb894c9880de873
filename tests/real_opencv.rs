//! basepose on OpenCV's sample chessboard photos (two real 640×480 cameras, 13 views
//! each): the corners and `cv2.calibrateCamera`'s results are OpenCV's own, committed in
//! `tests/data/real/opencv/` (`make_reference.py` regenerates them).
//!
//! basepose's distortion model is OpenCV's (coefficients (k1, k2, p1, p2, k3) on the
//! normalised point, then `u = fx x_d + cx`), so with the principal point and all five
//! coefficients free the two minimise the same cost and must agree.
// Test code: a failure is a panic.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use basepose_core::calibrate::{calibrate_intrinsics, CalibrateOptions, CalibrationView, IntrinsicsCalibration};
use basepose_core::nalgebra::{Vector2, Vector3};
use basepose_core::refine::DistortionMode;
use basepose_core::Sensor;
use serde_json::Value;

const CORNERS: &str = include_str!("data/real/opencv/chessboard_corners_opencv.json");
const OPENCV: &str = include_str!("data/real/opencv/calibration_opencv.json");

/// The pixel pitch the sensor is given (mm). The sample files carry none; pixel-unit
/// results (fx, fy, cx, cy) do not depend on it.
const PITCH_MM: f64 = 0.006;

/// OpenCV's reference for one camera.
struct Reference {
    names: Vec<String>,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    dist: Vec<f64>,
    rms: f64,
}

fn reference(camera: &str) -> Reference {
    let v: Value = serde_json::from_str(OPENCV).unwrap();
    let c = &v["cameras"][camera];
    let num = |k: &str| c[k].as_f64().unwrap();
    Reference {
        names: c["images"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_str().unwrap().to_string())
            .collect(),
        fx: num("fx"),
        fy: num("fy"),
        cx: num("cx"),
        cy: num("cy"),
        dist: c["dist"]
            .as_array()
            .unwrap()
            .iter()
            .map(|d| d.as_f64().unwrap())
            .collect(),
        rms: num("rms"),
    }
}

/// The board's corners in mm, in OpenCV's order: corner `row * 9 + col` at (25 col, 25 row, 0).
fn board() -> Vec<Vector3<f64>> {
    let v: Value = serde_json::from_str(CORNERS).unwrap();
    let cols = v["pattern"][0].as_u64().unwrap() as usize;
    let rows = v["pattern"][1].as_u64().unwrap() as usize;
    let square = v["square_mm"].as_f64().unwrap();
    (0..rows)
        .flat_map(|r| (0..cols).map(move |c| Vector3::new(c as f64 * square, r as f64 * square, 0.0)))
        .collect()
}

/// OpenCV's corners of one image.
fn corners(name: &str) -> Vec<Vector2<f64>> {
    let v: Value = serde_json::from_str(CORNERS).unwrap();
    v["images"][name]
        .as_array()
        .unwrap_or_else(|| panic!("no corners for {name}"))
        .iter()
        .map(|p| Vector2::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect()
}

fn sensor() -> Sensor {
    Sensor::new(640, 480, PITCH_MM, PITCH_MM).unwrap()
}

fn views(r: &Reference) -> Vec<CalibrationView> {
    let obj = board();
    r.names
        .iter()
        .map(|n| CalibrationView::new(obj.clone(), corners(n)))
        .collect()
}

const FULL: DistortionMode = DistortionMode::Estimate {
    k1k2: true,
    tangential: true,
    k3: true,
};

fn calibrate(camera: &str, fix_principal_point: bool) -> (IntrinsicsCalibration, Reference) {
    let r = reference(camera);
    let o = CalibrateOptions::default()
        .with_distortion(FULL)
        .fix_principal_point(fix_principal_point);
    (calibrate_intrinsics(&views(&r), &sensor(), &o).unwrap(), r)
}

#[test]
fn principal_point_free_matches_opencv_calibrate_camera() {
    for camera in ["left", "right"] {
        let (c, r) = calibrate(camera, false);
        let k = c.k_matrix();
        let got = [k[(0, 0)], k[(1, 1)], k[(0, 2)], k[(1, 2)]];
        let want = [r.fx, r.fy, r.cx, r.cy];
        eprintln!(
            "{camera}: basepose fx fy cx cy {got:.4?} vs OpenCV {want:.4?}; rms {:.5} vs {:.5}; K std {:.4?}",
            c.rms_px_all,
            r.rms,
            c.k_std().unwrap().as_slice()
        );
        for (name, (g, w)) in ["fx", "fy", "cx", "cy"].iter().zip(got.iter().zip(want)) {
            assert!((g - w).abs() < 0.05, "{camera} {name}: {g} vs OpenCV {w}");
        }
        assert_eq!(c.principal_point(), Vector2::new(k[(0, 2)], k[(1, 2)]));
        assert_eq!((c.sensor.cx, c.sensor.cy), (k[(0, 2)], k[(1, 2)]));
        // The same minimum: the same RMS and coefficients.
        assert!(
            (c.rms_px_all - r.rms).abs() < 1e-4,
            "{camera}: rms {} vs {}",
            c.rms_px_all,
            r.rms
        );
        for (g, w) in c.intrinsics.distortion.to_opencv().iter().zip(&r.dist) {
            assert!(
                (g - w).abs() < 2e-3 * (1.0 + w.abs()),
                "{camera}: distortion {g} vs {w}"
            );
        }
        // The principal point is measured: its std is a fraction of a pixel, not zero.
        let s = c.k_std().unwrap();
        assert!(s.iter().all(|v| *v > 0.0 && *v < 2.0), "{camera}: K std {s:?}");
        assert!(!c.unobservable && c.estimated[7] && c.estimated[8]);
    }
}

#[test]
fn fixed_principal_point_stays_at_the_centre() {
    let (c, _) = calibrate("left", true);
    assert_eq!(c.principal_point(), Vector2::new(319.5, 239.5));
    let s = c.k_std().unwrap();
    assert_eq!((s[2], s[3]), (0.0, 0.0));
    assert!(s[0] > 0.0 && s[1] > 0.0);
    // Held at the grid centre the fit is worse than with it free.
    let (free, _) = calibrate("left", false);
    eprintln!(
        "left rms: principal point fixed {:.4}, free {:.4}",
        c.rms_px_all, free.rms_px_all
    );
    assert!(c.rms_px_all > free.rms_px_all);
}

/// One view alone with the distortion of OpenCV's calibration known and f, S free: the
/// views whose provisional f (the linear solution on the distorted pixels, before any
/// undistortion) is half the true one. Solved with the principal point at OpenCV's value
/// and at the grid centre.
#[test]
fn single_views_with_known_distortion_solve() {
    use basepose_core::{estimate_camera, Distortion, EstimateOptions};
    for (camera, view) in [("left", "left11.jpg"), ("right", "right12.jpg")] {
        let r = reference(camera);
        let dist = Distortion::from_opencv(&r.dist).unwrap();
        let o = EstimateOptions::default().with_distortion(DistortionMode::Given(dist));
        for (cx, cy) in [(r.cx, r.cy), (319.5, 239.5)] {
            let sensor = Sensor::with_centre(640, 480, PITCH_MM, PITCH_MM, cx, cy).unwrap();
            // The provisional f these views defeat.
            let lin = basepose_core::solve_lines(&board(), &corners(view), &sensor, &Default::default());
            let provisional = lin.as_ref().map(|l| l.focal_mm() / PITCH_MM);
            eprintln!("{view}, centre ({cx:.1}, {cy:.1}): provisional fy {provisional:.1?} px");
            assert!(
                provisional.as_ref().map_or(true, |f| *f < 0.7 * r.fy),
                "{view}: {provisional:?}"
            );
            let e = estimate_camera(&board(), &corners(view), &sensor, &o).unwrap_or_else(|e| panic!("{view}: {e}"));
            let (fx, fy) = (e.intrinsics.fx(&sensor), e.intrinsics.fy(&sensor));
            eprintln!(
                "{view}: fx {fx:.2} fy {fy:.2} px (OpenCV, all views: {:.2} {:.2}); rms {:.4} px; start {:?}",
                r.fx,
                r.fy,
                e.rms_px,
                e.report.as_ref().map(|r| r.start)
            );
            assert!(e.rms_px < 0.6, "{view}: rms {}", e.rms_px);
            assert!((fy / r.fy - 1.0).abs() < 0.05, "{view}: fy {fy} vs {}", r.fy);
            assert!((fx / r.fx - 1.0).abs() < 0.05, "{view}: fx {fx} vs {}", r.fx);
        }
    }
}

/// Per-view f against its reported std (distortion and principal point known from
/// OpenCV's calibration, f and S free, σ from each view's residual): the scatter of f
/// over the views exceeds the single-view std, which holds the pixel noise only and not
/// the systematic errors (board flatness, corner bias) shared by a view's corners.
#[test]
fn per_view_focal_scatter_exceeds_its_reported_std() {
    use basepose_core::{estimate_camera, Distortion, EstimateOptions};
    for camera in ["left", "right"] {
        let r = reference(camera);
        let sensor = Sensor::with_centre(640, 480, PITCH_MM, PITCH_MM, r.cx, r.cy).unwrap();
        let o = EstimateOptions::default()
            .with_distortion(DistortionMode::Given(Distortion::from_opencv(&r.dist).unwrap()));
        let (mut fs, mut stds) = (Vec::new(), Vec::new());
        for view in &r.names {
            let e = estimate_camera(&board(), &corners(view), &sensor, &o).unwrap_or_else(|e| panic!("{view}: {e}"));
            fs.push(e.focal_mm() / PITCH_MM);
            stds.push(e.std().unwrap()[0] / PITCH_MM);
            assert!(e.misfit.is_none());
        }
        let n = fs.len() as f64;
        let mean = fs.iter().sum::<f64>() / n;
        let scatter = (fs.iter().map(|f| (f - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        stds.sort_by(f64::total_cmp);
        let median_std = stds[stds.len() / 2];
        eprintln!(
            "{camera}: per-view fy {:.1?} px; scatter {scatter:.2} px, median reported std {median_std:.2} px, ratio {:.2}",
            fs,
            scatter / median_std
        );
        assert!(scatter > median_std, "{camera}: scatter {scatter} vs std {median_std}");
    }
}

/// A stated σ the residual contradicts is flagged, and the covariance uses the residual's.
#[test]
fn stated_sigma_below_the_residual_is_a_misfit() {
    use basepose_core::{estimate_camera, Distortion, EstimateOptions};
    let (c, _) = calibrate("left", false);
    let r = reference("left");
    let o = CalibrateOptions::default()
        .with_distortion(FULL)
        .with_sigma_px(Some(0.02));
    let tight = calibrate_intrinsics(&views(&r), &sensor(), &o).unwrap();
    let m = tight.misfit.unwrap();
    assert_eq!(m.stated_sigma_px, 0.02);
    assert_eq!(Some(m.residual_sigma_px), c.sigma_px_used);
    assert_eq!(tight.sigma_px_used, c.sigma_px_used);
    assert!(tight.warning().unwrap().starts_with("model misfit"));
    assert!(c.misfit.is_none() && c.warning().is_none());
    // One view: the same.
    let sensor = Sensor::with_centre(640, 480, PITCH_MM, PITCH_MM, r.cx, r.cy).unwrap();
    let mut o = EstimateOptions::default()
        .with_distortion(DistortionMode::Given(Distortion::from_opencv(&r.dist).unwrap()))
        .with_sigma_px(Some(0.02));
    let e = estimate_camera(&board(), &corners("left01.jpg"), &sensor, &o).unwrap();
    assert!(e.misfit.is_some_and(|m| m.ratio() > 4.0), "{:?}", e.misfit);
    o.sigma_px = Some(0.5);
    let e = estimate_camera(&board(), &corners("left01.jpg"), &sensor, &o).unwrap();
    assert!(e.misfit.is_none() && e.warning().is_none());
}
