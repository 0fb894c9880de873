//! Tests of the multi-image calibration on synthetic views.

use super::solver::{solve_dense, solve_schur};
use super::*;
use crate::error::Error;
use crate::synth::scene::{ArmScene, Scene, SceneRng};
use nalgebra::Vector6;

/// The paper's 150° view reached by the youBot, and `count − 1` more views from the
/// same base with the arm moved.
fn arm_views(count: usize, seed: u64) -> Vec<Scene> {
    let arm = ArmScene::paper_150_youbot().unwrap();
    let mut rng = SceneRng::new(seed);
    arm.views_around(&mut rng, count, 0.2, 4.0)
        .unwrap()
        .into_iter()
        .map(|(_, v)| v)
        .collect()
}

fn views_of(scenes: &[Scene], mut pixels: impl FnMut(&Scene) -> Vec<Vector2<f64>>) -> Vec<CalibrationView> {
    scenes
        .iter()
        .map(|s| CalibrationView::new(s.points.clone(), pixels(s)))
        .collect()
}

#[test]
fn exact_views_recover_the_intrinsics_and_poses() {
    let scenes = arm_views(5, 1);
    let views = views_of(&scenes, |s| s.pixels.clone());
    for solver in [NormalSolver::Schur, NormalSolver::Dense] {
        let o = CalibrateOptions {
            solver,
            ..Default::default()
        };
        let c = calibrate_intrinsics(&views, &scenes[0].sensor, &o).unwrap();
        assert!(
            (c.focal_mm() / scenes[0].intrinsics.focal_mm - 1.0).abs() < 1e-9,
            "{c:?}"
        );
        assert!((c.scale() - 1.0).abs() < 1e-9);
        for (p, s) in c.ref_from_camera.iter().zip(&scenes) {
            let t = &s.ref_from_camera;
            assert!(crate::geometry::rotation::rotation_angle(&(p.rotation * t.rotation.transpose())) < 1e-9);
            assert!((p.translation - t.translation).norm() < 1e-9 * t.translation.norm());
        }
        assert!(c.rms_px.iter().all(|r| *r < 1e-8) && c.rms_px.len() == 5);
        assert!(c.report.stop.converged());
    }
}

#[test]
fn exact_views_recover_the_distortion() {
    let dist = Distortion {
        k1: -0.2,
        k2: 0.1,
        p1: 0.001,
        p2: -0.002,
        k3: 0.0,
    };
    let scenes: Vec<Scene> = arm_views(6, 2)
        .into_iter()
        .map(|s| {
            Scene::new(
                s.sensor,
                s.intrinsics.with_distortion(dist),
                s.ref_from_camera,
                s.points,
            )
            .unwrap()
        })
        .collect();
    let views = views_of(&scenes, |s| s.pixels.clone());
    let o = CalibrateOptions {
        distortion: DistortionMode::Estimate {
            k1k2: true,
            tangential: true,
            k3: false,
        },
        ..Default::default()
    };
    let c = calibrate_intrinsics(&views, &scenes[0].sensor, &o).unwrap();
    assert!((c.focal_mm() / 17.5 - 1.0).abs() < 1e-8, "{c:?}");
    let d = c.intrinsics.distortion;
    for (a, b) in d.to_opencv().iter().zip(dist.to_opencv()) {
        assert!((a - b).abs() < 1e-7, "{d:?}");
    }
    assert_eq!(c.estimated, [true, true, true, true, true, true, false, true, true]);
    // Given distortion is held and the views still fit exactly.
    let o = CalibrateOptions {
        distortion: DistortionMode::Given(dist),
        ..Default::default()
    };
    let c = calibrate_intrinsics(&views, &scenes[0].sensor, &o).unwrap();
    assert!((c.focal_mm() / 17.5 - 1.0).abs() < 1e-9);
    assert_eq!(c.intrinsics.distortion, dist);
}

/// The analytic gradient and Gauss-Newton matrix of the joint problem against central
/// differences of the cost.
#[test]
fn gradient_matches_central_differences() {
    let scenes = arm_views(3, 3);
    let mut rng = SceneRng::new(9);
    let views = views_of(&scenes, |s| s.noisy_pixels_gaussian(&mut rng, 0.5));
    let prob = Problem {
        views: &views,
        estimated: [true; SHARED_PARAMETERS],
        lm: LmOptions::default(),
    };
    let mut sensor = scenes[0].sensor;
    sensor.cx += 3.0;
    sensor.cy -= 2.0;
    let st = State {
        intr: Intrinsics::new(17.2, 1.01)
            .unwrap()
            .with_distortion(Distortion::from_opencv(&[0.05, -0.01, 0.001, 0.002, 0.01]).unwrap()),
        sensor,
        poses: scenes.iter().map(|s| s.ref_from_camera).collect(),
    };
    let n = prob.linearise(&st, true).unwrap();
    let h = 1e-6;
    let zeros = vec![Vector6::zeros(); views.len()];
    for k in 0..SHARED_PARAMETERS {
        let mut d = SVector::<f64, SHARED_PARAMETERS>::zeros();
        d[k] = h;
        let cp = prob.cost(&prob.apply(&st, &d, &zeros).unwrap()).unwrap();
        let cm = prob.cost(&prob.apply(&st, &(-d), &zeros).unwrap()).unwrap();
        let num = (cp - cm) / (2.0 * h);
        assert!(
            (num - n.gc[k]).abs() <= 1e-5 * (1.0 + n.gc[k].abs()),
            "shared {k}: {num} vs {}",
            n.gc[k]
        );
    }
    let dc = SVector::<f64, SHARED_PARAMETERS>::zeros();
    for v in 0..views.len() {
        for k in 0..6 {
            let mut dp = zeros.clone();
            dp[v][k] = h;
            let cp = prob.cost(&prob.apply(&st, &dc, &dp).unwrap()).unwrap();
            dp[v][k] = -h;
            let cm = prob.cost(&prob.apply(&st, &dc, &dp).unwrap()).unwrap();
            let num = (cp - cm) / (2.0 * h);
            assert!(
                (num - n.gv[v][k]).abs() <= 1e-5 * (1.0 + n.gv[v][k].abs()),
                "view {v} {k}: {num} vs {}",
                n.gv[v][k]
            );
        }
    }
    // The Schur and the dense solve give the same step.
    let (a, b) = solve_schur(&n, 1e-3, 1e-12, &prob.estimated).unwrap();
    let (c, d) = solve_dense(&n, 1e-3, 1e-12, &prob.estimated).unwrap();
    assert!((a - c).norm() <= 1e-9 * (1.0 + a.norm()));
    for (x, y) in b.iter().zip(&d) {
        assert!((x - y).norm() <= 1e-9 * (1.0 + x.norm()));
    }
}

/// Issue #9: at 0.25 px uniform noise, f and S from 5 views have at most half the RMS
/// error of the paper's 150° view alone; the covariance matches the spread.
#[test]
fn five_views_halve_the_single_view_errors() {
    let scenes = arm_views(5, 4);
    let sensor = scenes[0].sensor;
    let mut rng = SceneRng::new(2026);
    let trials = 500;
    let (mut f1, mut s1, mut f5, mut s5, mut nees) = (0.0, 0.0, 0.0, 0.0, 0.0);
    // The paper's camera has a known image centre; estimating it too costs f precision
    // (measured: the f ratio rises from below 0.5 to 0.75, NEES(f, S) stays 2.09).
    let o = CalibrateOptions {
        sigma_px: Some(0.25),
        ..Default::default()
    }
    .fix_principal_point(true);
    for _ in 0..trials {
        let views = views_of(&scenes, |s| s.noisy_pixels_uniform(&mut rng, 0.25));
        let one = estimate_camera(
            &views[0].object_points,
            &views[0].pixels,
            &sensor,
            &EstimateOptions::default(),
        )
        .unwrap();
        f1 += (one.focal_mm() / 17.5 - 1.0).powi(2);
        s1 += (one.scale() - 1.0).powi(2);
        let c = calibrate_intrinsics(&views, &sensor, &o).unwrap();
        let (df, ds) = (c.focal_mm() - 17.5, c.scale() - 1.0);
        f5 += (df / 17.5).powi(2);
        s5 += ds.powi(2);
        let cov = c.covariance.unwrap();
        let block = nalgebra::Matrix2::new(cov[(0, 0)], cov[(0, 1)], cov[(1, 0)], cov[(1, 1)]);
        let e = nalgebra::Vector2::new(df, ds);
        nees += (e.transpose() * block.try_inverse().unwrap() * e)[0];
    }
    let n = trials as f64;
    let (f1, s1, f5, s5) = ((f1 / n).sqrt(), (s1 / n).sqrt(), (f5 / n).sqrt(), (s5 / n).sqrt());
    let nees = nees / n;
    eprintln!("calibrate 0.25 px uniform, {trials} trials: f rms 1 view {f1:.4e} vs 5 views {f5:.4e} (ratio {:.3}); S {s1:.4e} vs {s5:.4e} (ratio {:.3}); NEES(f,S) {nees:.3}", f5 / f1, s5 / s1);
    assert!(f5 <= 0.5 * f1, "f: {f5} vs {f1}");
    assert!(s5 <= 0.5 * s1, "S: {s5} vs {s1}");
    assert!((nees - 2.0).abs() < 0.4, "NEES {nees}");
}

#[test]
fn bad_inputs_name_the_view() {
    let scenes = arm_views(4, 5);
    let sensor = scenes[0].sensor;
    let o = CalibrateOptions::default();
    let e = calibrate_intrinsics(&[], &sensor, &o).unwrap_err();
    assert!(matches!(e, Error::TooFewPoints { got: 0, .. }), "{e}");
    let mut views = views_of(&scenes, |s| s.pixels.clone());
    views[2].pixels.pop();
    let e = calibrate_intrinsics(&views, &sensor, &o).unwrap_err();
    assert!(
        matches!(&e, Error::InRow { argument: "views", row: 2, error } if matches!(**error, Error::LengthMismatch { .. })),
        "{e}"
    );
    assert!(e.to_string().starts_with("views row 2: length mismatch"), "{e}");
    let mut views = views_of(&scenes, |s| s.pixels.clone());
    views[3].object_points[1].y = f64::NAN;
    let e = calibrate_intrinsics(&views, &sensor, &o).unwrap_err();
    assert!(
        matches!(&e, Error::InRow { row: 3, error, .. } if matches!(**error, Error::NonFinite { .. })),
        "{e}"
    );
    let views = views_of(&scenes, |s| s.pixels.clone());
    let bad = CalibrateOptions {
        sigma_px: Some(-1.0),
        ..Default::default()
    };
    assert!(matches!(
        calibrate_intrinsics(&views, &sensor, &bad),
        Err(Error::InvalidValue {
            argument: "sigma_px",
            ..
        })
    ));
    // One view is allowed (2N = 12 > p = 8) and exact.
    // The bolt has relief: one view determines the principal point too.
    let c = calibrate_intrinsics(&views[..1], &sensor, &o).unwrap();
    assert!((c.focal_mm() / 17.5 - 1.0).abs() < 1e-9);
    assert!(!c.unobservable, "{c:?}");
    // One view of a flat target cannot tell f, S and the principal point from the pose:
    // flagged. (Held, the principal point stays; this view, tilted about the image x axis
    // only, is then still the critical configuration for f.)
    let flat: Vec<Vector3<f64>> = scenes[0].points.iter().map(|p| Vector3::new(p.x, p.y, 0.3)).collect();
    let px = crate::camera::project_points(&sensor, &scenes[0].intrinsics, &scenes[0].ref_from_camera, &flat).unwrap();
    let one = [CalibrationView::new(flat, px)];
    let c = calibrate_intrinsics(&one, &sensor, &o).unwrap();
    assert!(c.unobservable, "{c:?}");
    assert!(c.warning().unwrap().contains("not determined"), "{c:?}");
    let c = calibrate_intrinsics(&one, &sensor, &o.fix_principal_point(true)).unwrap();
    assert_eq!(c.principal_point(), Vector2::new(sensor.cx, sensor.cy));
    assert_eq!(c.k_std().map(|s| (s[2], s[3])), Some((0.0, 0.0)));
    // One view with k1..p2 estimated: 2N = 12 ≤ p = 12 is refused.
    let d = CalibrateOptions {
        distortion: DistortionMode::Estimate {
            k1k2: true,
            tangential: true,
            k3: false,
        },
        ..Default::default()
    };
    assert!(matches!(
        calibrate_intrinsics(&views[..1], &sensor, &d),
        Err(Error::TooFewPoints { .. })
    ));
}

#[test]
fn non_convergence_is_reported() {
    let scenes = arm_views(3, 6);
    let mut rng = SceneRng::new(1);
    let views = views_of(&scenes, |s| s.noisy_pixels_uniform(&mut rng, 0.5));
    let o = CalibrateOptions {
        lm: LmOptions {
            max_iterations: 1,
            ..Default::default()
        },
        ..Default::default()
    };
    match calibrate_intrinsics(&views, &scenes[0].sensor, &o) {
        Err(Error::NotConverged { what, reason }) => {
            assert_eq!(what, "calibrate_intrinsics");
            assert!(reason.contains("after 1 iterations"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}
