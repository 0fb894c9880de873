//! One test per crash the fuzzers found (issue #10), in plain form; the crash inputs
//! themselves are in `fuzz/regressions/<target>/` and run by `fuzz_seeds.rs`.

use basepose_core::scene::Scene;
use basepose_core::{estimate_camera, Error, EstimateOptions, Sensor};

/// fuzz/regressions/solvers/crash-283f944e…: a subnormal pixel pitch (dx = 2.1e-314 mm)
/// made f/dx infinite; estimate_camera returned Ok with rms = inf and a NaN covariance.
#[test]
fn subnormal_pixel_pitch_is_refused_and_never_gives_a_nan_estimate() {
    let dx = f64::from_bits(0x0000_0000_ffff_ffff);
    let err = Sensor::with_centre(512, 65535, dx, 0.0098, 384.0, 247.0).unwrap_err();
    assert!(matches!(err, Error::InvalidValue { argument: "dx", .. }), "{err}");
    // The fields are public, so the estimator must cope with such a sensor too.
    let sc = Scene::paper_150().unwrap();
    let mut sensor = sc.sensor;
    sensor.dx = dx;
    match estimate_camera(&sc.points, &sc.pixels, &sensor, &EstimateOptions::default()) {
        Ok(e) => {
            assert!(e.rms_px.is_finite() && e.focal_mm().is_finite(), "{e:?}");
            assert!(e.covariance.is_none_or(|c| c.iter().all(|v| !v.is_nan())), "{e:?}");
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
}

/// fuzz/regressions/solvers/crash-caef16fa…: a known pixel σ of f64::MAX squared to inf
/// and the covariance came back with NaN (inf · 0); σ is now at most MAX_SIGMA_PX.
#[test]
fn huge_sigma_is_refused_instead_of_a_nan_covariance() {
    use basepose_core::refine::MAX_SIGMA_PX;
    let sc = Scene::paper_150().unwrap();
    for sigma in [f64::MAX, 1e300, MAX_SIGMA_PX * 2.0] {
        let o = EstimateOptions::default()
            .with_scale(Some(1e12))
            .with_sigma_px(Some(sigma));
        let err = estimate_camera(&sc.points, &sc.pixels, &sc.sensor, &o).unwrap_err();
        assert!(
            matches!(
                err,
                Error::InvalidValue {
                    argument: "sigma_px",
                    ..
                }
            ),
            "{err}"
        );
        let err = basepose_core::crlb(
            &sc.points,
            &sc.sensor,
            &sc.intrinsics,
            &sc.ref_from_camera,
            sigma,
            false,
        )
        .unwrap_err();
        assert!(
            matches!(
                err,
                Error::InvalidValue {
                    argument: "sigma_px",
                    ..
                }
            ),
            "{err}"
        );
    }
    // The largest accepted σ still gives a finite covariance.
    let o = EstimateOptions::default().with_sigma_px(Some(MAX_SIGMA_PX));
    let e = estimate_camera(&sc.points, &sc.pixels, &sc.sensor, &o).unwrap();
    assert!(e.covariance.unwrap().iter().all(|v| v.is_finite()));
}

/// fuzz/regressions/multiview/crash-2c5ba037…: `ref_from_camera` poses translated by
/// ~1e306 overflowed the squared pair residuals; calibrate_hand_eye (refined) returned Ok
/// with translation_residual = inf. Pose translations are now bounded by MAX_COORDINATE
/// (1e12) and a non-finite result is `Error::Degenerate`.
#[test]
fn huge_hand_eye_translations_are_refused_instead_of_an_infinite_residual() {
    use basepose_core::lines::MAX_COORDINATE;
    use basepose_core::scene::{ArmScene, SceneRng};
    use basepose_core::{calibrate_hand_eye, HandEyeMethod, Pose};
    use nalgebra::Vector3;
    let arm = ArmScene::paper_150_youbot().unwrap();
    let views = arm.views_around(&mut SceneRng::new(31), 4, 0.25, 30.0).unwrap();
    let base_from_hand: Vec<Pose> = views.iter().map(|(q, _)| arm.chain.base_from_tip(q).unwrap()).collect();
    let exact: Vec<Pose> = views.iter().map(|(_, v)| v.ref_from_camera).collect();
    for method in [
        HandEyeMethod::TsaiLenz,
        HandEyeMethod::ParkMartin,
        HandEyeMethod::Refined,
    ] {
        for big in [1e306, f64::MAX, MAX_COORDINATE * 2.0] {
            let mut cams = exact.clone();
            cams[1].translation = Vector3::new(-big, big / 2.0, big);
            let err = calibrate_hand_eye(&base_from_hand, &cams, method).unwrap_err();
            match err {
                Error::InRow {
                    argument: "ref_from_camera",
                    row: 1,
                    ref error,
                } => assert!(
                    matches!(
                        **error,
                        Error::InvalidValue {
                            argument: "ref_from_camera",
                            ..
                        }
                    ),
                    "{err}"
                ),
                _ => panic!("{method:?} {big}: {err}"),
            }
        }
        // The same views at a bounded distance still calibrate, finitely.
        let c = calibrate_hand_eye(&base_from_hand, &exact, method).unwrap();
        assert!(c.translation_residual.is_finite() && c.rotation_residual_deg.is_finite());
        assert!(c.hand_from_camera.translation.iter().all(|v| v.is_finite()));
    }
}

/// fuzz/regressions/multiview/timeout-4d407d01…: plan_views with a subnormal min_step
/// (2.9e-319) ran its compass search for 1,058 halvings and 746,760 passes (5.9 million
/// evaluations, 15 s for one view) chasing rounding noise. min_step is now at least
/// MIN_STEP (1e-12) and one search makes at most MAX_COMPASS_PASSES passes.
#[test]
fn tiny_plan_min_step_is_refused_and_the_compass_search_is_bounded() {
    use basepose_core::plan::{MAX_COMPASS_PASSES, MIN_STEP};
    use basepose_core::scene::ArmScene;
    use basepose_core::{plan_views, PlanOptions};
    let arm = ArmScene::paper_150_youbot().unwrap();
    let options = |min_step: f64| {
        PlanOptions::default()
            .with_focal_mm(21.49609375)
            .with_k(3)
            .with_samples(0)
            .with_seed(3)
            .with_starts(1)
            .with_min_step(min_step)
    };
    let plan = |o: &PlanOptions| {
        plan_views(
            &arm.view.points,
            &arm.view.sensor,
            &arm.chain,
            &arm.hand_from_camera,
            &arm.ref_from_base,
            &arm.joints,
            o,
        )
    };
    for min_step in [f64::from_bits(0xE_0000_0000), 1e-300, MIN_STEP / 2.0] {
        let err = plan(&options(min_step)).unwrap_err();
        assert!(
            matches!(
                err,
                Error::InvalidValue {
                    argument: "min_step",
                    ..
                }
            ),
            "{err}"
        );
    }
    // The smallest accepted step plans, with every search within its pass budget: k
    // views, each searched greedily from (starts + joints_now) starts and once more with
    // the others held, 2 evaluations per joint per pass.
    let p = plan(&options(MIN_STEP)).unwrap();
    let dof = arm.chain.dof();
    let searches = 3 * (1 + 1) + 3;
    assert!(
        p.evaluations <= searches * (MAX_COMPASS_PASSES * 2 * dof + 1) + 1,
        "{} evaluations",
        p.evaluations
    );
    assert!(p.joints.iter().flatten().all(|v| v.is_finite()));
    assert!(p.objective.is_finite() && p.predicted_std.0.is_finite());
}

/// fuzz/regressions/multiview/crash-a3fbbbca…: a commanded_ref_from_base with a NaN
/// rotation (from a rotation vector whose norm overflows) was not checked, and
/// locate_base_multi returned Ok with a NaN yaw in the planar correction. The commanded
/// pose (and hand_from_camera) are now checked: finite, rigid, within ±MAX_COORDINATE.
#[test]
fn bad_commanded_base_pose_is_refused_instead_of_a_nan_correction() {
    use basepose_core::lines::MAX_COORDINATE;
    use basepose_core::scene::{ArmScene, SceneRng};
    use basepose_core::{locate_base_multi, FuseOptions, Pose};
    use nalgebra::{Vector2, Vector3};
    let arm = ArmScene::paper_150_youbot().unwrap();
    let views = arm.views_around(&mut SceneRng::new(31), 2, 0.25, 30.0).unwrap();
    let obs: Vec<(Vec<Vector2<f64>>, Vec<f64>)> = views.iter().map(|(q, v)| (v.pixels.clone(), q.clone())).collect();
    let nan_rotation = Pose::from_rotation_vector(Vector3::new(1e300, 1e300, 0.0), Vector3::zeros());
    assert!(nan_rotation.rotation.iter().any(|v| v.is_nan()), "the fuzzer's pose");
    let far = Pose {
        translation: Vector3::new(2.0 * MAX_COORDINATE, 0.0, 0.0),
        ..arm.ref_from_base
    };
    let run = |commanded: Pose, hand_from_camera: &Pose| {
        let o = FuseOptions::default().with_commanded_ref_from_base(Some(commanded));
        locate_base_multi(
            &arm.view.points,
            &obs,
            &arm.view.sensor,
            &arm.chain,
            hand_from_camera,
            &o,
        )
    };
    for bad in [nan_rotation, far] {
        let err = run(bad, &arm.hand_from_camera).unwrap_err();
        assert!(
            matches!(
                err,
                Error::NonFinite {
                    argument: "commanded_ref_from_base",
                    ..
                } | Error::InvalidValue {
                    argument: "commanded_ref_from_base",
                    ..
                }
            ),
            "{err}"
        );
        let err = run(arm.ref_from_base, &bad).unwrap_err();
        assert!(err.to_string().contains("hand_from_camera"), "{err}");
    }
    // A valid commanded pose gives a finite correction (zero: it is the truth).
    let b = run(arm.ref_from_base, &arm.hand_from_camera).unwrap();
    let (dx, dy, dyaw) = b.correction.unwrap();
    assert!(
        dx.abs() < 1e-9 && dy.abs() < 1e-9 && dyaw.abs() < 1e-9,
        "{:?}",
        b.correction
    );
}

/// Found alongside crash-a3fbbbca (same class, by review): plan_views did not check its
/// pose arguments; a NaN `hand_from_camera` or `ref_from_base` is now refused by name.
#[test]
fn plan_views_refuses_bad_pose_arguments() {
    use basepose_core::scene::ArmScene;
    use basepose_core::{plan_views, PlanOptions, Pose};
    use nalgebra::Vector3;
    let arm = ArmScene::paper_150_youbot().unwrap();
    let nan_rotation = Pose::from_rotation_vector(Vector3::new(1e300, 1e300, 0.0), Vector3::zeros());
    let o = PlanOptions::default().with_samples(20).with_starts(1);
    let plan = |hand_from_camera: &Pose, ref_from_base: &Pose| {
        plan_views(
            &arm.view.points,
            &arm.view.sensor,
            &arm.chain,
            hand_from_camera,
            ref_from_base,
            &arm.joints,
            &o,
        )
    };
    let err = plan(&nan_rotation, &arm.ref_from_base).unwrap_err();
    assert!(err.to_string().contains("hand_from_camera"), "{err}");
    let err = plan(&arm.hand_from_camera, &nan_rotation).unwrap_err();
    assert!(err.to_string().contains("ref_from_base"), "{err}");
    let p = plan(&arm.hand_from_camera, &arm.ref_from_base).unwrap();
    assert!(p.objective.is_finite());
}
