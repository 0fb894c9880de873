//! One AprilTag seen nearly face on: the estimate reports the planar flip as its rival,
//! and a tag bundle on two faces of a bracket gives f and S from one view.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use basepose::image::apriltag::TagFamily;
use basepose::nalgebra::{Matrix3, Vector3};
use basepose::rng::SceneRng;
use basepose::target::{AprilTagTarget, TagSpec, Target};
use basepose::{estimate_camera, project_points, EstimateOptions, Intrinsics, Pose, Sensor};

fn tilted_view(tilt_deg: f64, distance: f64) -> Pose {
    let t = tilt_deg.to_radians();
    let r = Matrix3::new(1.0, 0.0, 0.0, 0.0, t.cos(), -t.sin(), 0.0, t.sin(), t.cos());
    Pose::new(r, -r.column(2).into_owned() * distance)
}

#[test]
fn one_tag_near_face_on_reports_its_planar_flip() {
    let sensor = Sensor::new(640, 480, 0.005, 0.005).unwrap();
    let intr = Intrinsics::new(4.0, 1.0).unwrap();
    let tag = AprilTagTarget::single(0, 0.1, TagFamily::Tag36h11).unwrap();
    let truth = tilted_view(5.0, 1.0);
    let clean = project_points(tag.object_points(), &sensor, &intr, &truth).unwrap();
    let mut rng = SceneRng::new(5);
    let noisy: Vec<_> = clean
        .iter()
        .map(|p| p + basepose::nalgebra::Vector2::new(0.3 * rng.gaussian(), 0.3 * rng.gaussian()))
        .collect();
    let options = EstimateOptions::default()
        .with_focal_mm(Some(4.0))
        .with_scale(Some(1.0))
        .with_sigma_px(Some(0.3));
    let est = estimate_camera(tag.object_points(), &noisy, &sensor, &options).unwrap();
    let rival = est.rival.as_ref().expect("the flip is a second minimum");
    assert!(
        rival.cost_ratio >= 1.0 && rival.cost_ratio.is_finite(),
        "{}",
        rival.cost_ratio
    );
    assert!(rival.rms_px >= est.rms_px);
    // The two poses differ by about twice the tilt.
    let angle = basepose::rotation::rotation_angle(
        &(rival.ref_from_camera.rotation * est.ref_from_camera.rotation.transpose()),
    );
    assert!(angle.to_degrees() > 2.0, "{}", angle.to_degrees());
    // Exact pixels: the truth fits exactly and the rival's ratio is infinite, never NaN.
    let exact = estimate_camera(tag.object_points(), &clean, &sensor, &options).unwrap();
    assert!(exact.rival.as_ref().is_none_or(|r| !r.cost_ratio.is_nan()));
}

#[test]
fn a_bracket_of_two_tags_gives_focal_length_from_one_view() {
    let sensor = Sensor::new(640, 480, 0.005, 0.005).unwrap();
    let intr = Intrinsics::new(4.0, 1.0).unwrap();
    // Tag 1 on the bracket's other face, turned 90° about y.
    let turned = Pose::new(
        Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0),
        Vector3::new(0.06, 0.0, 0.06),
    );
    let bundle = AprilTagTarget::new(
        vec![TagSpec::new(0, 0.08, Pose::identity()), TagSpec::new(1, 0.08, turned)],
        TagFamily::Tag36h11,
    )
    .unwrap();
    assert!(!bundle.is_planar());
    // Looking at the bracket's edge from 45° so both faces are seen.
    let look = Matrix3::new(
        std::f64::consts::FRAC_1_SQRT_2,
        0.0,
        std::f64::consts::FRAC_1_SQRT_2,
        0.0,
        1.0,
        0.0,
        -std::f64::consts::FRAC_1_SQRT_2,
        0.0,
        std::f64::consts::FRAC_1_SQRT_2,
    );
    let truth = Pose::new(look, Vector3::new(0.03, 0.0, 0.03) - look.column(2).into_owned() * 0.5);
    let px = project_points(bundle.object_points(), &sensor, &intr, &truth).unwrap();
    let est = estimate_camera(bundle.object_points(), &px, &sensor, &EstimateOptions::default()).unwrap();
    assert!((est.focal_mm() - 4.0).abs() < 1e-6, "{}", est.focal_mm());
    assert!((est.ref_from_camera.translation - truth.translation).norm() < 1e-6);
}
