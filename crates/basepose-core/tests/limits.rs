//! Size limits (issue #10): huge inputs are refused with `Error::TooLarge`, naming the limit
//! and the value, before they exhaust memory or time; the limits that a user could want
//! raised are options, and raising them lets the same input through.
// The helper below fails the test it is called from.
#![allow(clippy::panic)]

use basepose_core::kinematics::{MAX_JOINTS, MAX_PATH_JOINTS};
use basepose_core::lines::{DEFAULT_MAX_LINE_POINTS, MAX_POINTS};
use basepose_core::render::MAX_CLUTTER;
use basepose_core::scene::Scene;
use basepose_core::{
    crlb, decode_image, decode_image_limited, detect_hexagon, estimate_camera, render_polygons, solve_lines,
    solve_pose_linear, DetectOptions, DhConvention, DhRow, Error, ErrorKind, EstimateOptions, GrayImage, LineOptions,
    RenderOptions, SerialChain, DEFAULT_MAX_PIXELS,
};
use nalgebra::{Vector2, Vector3};

/// Unwraps a `TooLarge`, checking that its message carries both numbers.
fn too_large(result: Result<impl std::fmt::Debug, Error>) -> (u64, u64) {
    match result {
        Err(e @ Error::TooLarge { value, limit, .. }) => {
            let msg = e.to_string();
            assert!(
                msg.contains(&value.to_string()) && msg.contains(&limit.to_string()),
                "{msg}"
            );
            assert_eq!(e.kind(), ErrorKind::InvalidInput);
            (value, limit)
        }
        other => panic!("expected TooLarge, got {other:?}"),
    }
}

#[test]
fn decoding_refuses_a_header_claiming_too_many_pixels_before_allocating() {
    // 10⁵ × 10⁵ = 10¹⁰ pixels (10 GB) claimed in a 30-byte PGM.
    let bomb = b"P5\n100000 100000\n255\n\x00\x01\x02".to_vec();
    assert_eq!(too_large(decode_image(&bomb)), (10_000_000_000, DEFAULT_MAX_PIXELS));
}

#[test]
fn decode_limit_is_configurable() {
    let png = GrayImage::filled(17, 9, 100).to_png().unwrap();
    assert_eq!(too_large(decode_image_limited(&png, 152)), (153, 152));
    let img = decode_image_limited(&png, 153).unwrap();
    assert_eq!((img.width, img.height), (17, 9));
}

#[test]
fn detection_refuses_images_over_max_pixels() {
    let img = GrayImage::filled(20, 20, 7);
    let small = DetectOptions::default().with_max_pixels(399);
    assert_eq!(too_large(detect_hexagon(&img, &small)), (400, 399));
    // Within the limit the same image gets past the check (no contrast: not found).
    let roomy = DetectOptions::default().with_max_pixels(400);
    assert_eq!(detect_hexagon(&img, &roomy).unwrap_err().kind(), ErrorKind::NotFound);
}

#[test]
fn rendering_refuses_huge_sizes_without_allocating_and_limits_clutter() {
    let tri = vec![Vector2::new(1.0, 1.0), Vector2::new(8.0, 1.0), Vector2::new(4.0, 7.0)];
    // u32::MAX² pixels: refused by the size check, nothing allocated.
    let (value, limit) = too_large(render_polygons(
        u32::MAX,
        u32::MAX,
        std::slice::from_ref(&tri),
        &RenderOptions::default(),
    ));
    assert_eq!(
        (value, limit),
        (u64::from(u32::MAX) * u64::from(u32::MAX), DEFAULT_MAX_PIXELS)
    );
    let tight = RenderOptions::default().with_max_pixels(99);
    assert_eq!(
        too_large(render_polygons(10, 10, std::slice::from_ref(&tri), &tight)),
        (100, 99)
    );
    let raised = RenderOptions::default().with_max_pixels(100);
    assert_eq!(
        render_polygons(10, 10, std::slice::from_ref(&tri), &raised)
            .unwrap()
            .data
            .len(),
        100
    );
    let cluttered = RenderOptions::default().with_clutter(MAX_CLUTTER + 1);
    assert_eq!(
        too_large(render_polygons(10, 10, &[tri], &cluttered)),
        (MAX_CLUTTER as u64 + 1, MAX_CLUTTER as u64)
    );
}

#[test]
fn dh_chains_are_limited_to_max_joints() {
    let rows = |n: usize| vec![DhRow::revolute(0.1, 0.0, 0.0, 0.0); n];
    assert_eq!(
        SerialChain::from_dh(&rows(MAX_JOINTS), DhConvention::Classic)
            .unwrap()
            .dof(),
        MAX_JOINTS
    );
    assert_eq!(
        too_large(SerialChain::from_dh(&rows(MAX_JOINTS + 1), DhConvention::Classic)),
        (MAX_JOINTS as u64 + 1, MAX_JOINTS as u64)
    );
}

/// A URDF chain `l0 → l1 → … → l<n>` of `moving` revolute joints then fixed ones.
fn urdf_chain(n: usize, moving: usize) -> String {
    let mut xml = String::from("<robot name=\"long\">");
    for i in 0..=n {
        xml += &format!("<link name=\"l{i}\"/>");
    }
    for i in 0..n {
        let kind = if i < moving { "revolute" } else { "fixed" };
        xml += &format!(
            "<joint name=\"j{i}\" type=\"{kind}\"><parent link=\"l{i}\"/><child link=\"l{}\"/>\
             <axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>",
            i + 1
        );
    }
    xml + "</robot>"
}

#[test]
fn urdf_chains_are_limited_in_moving_and_total_joints() {
    let ok = SerialChain::from_urdf_str(&urdf_chain(MAX_JOINTS, MAX_JOINTS), "l0", &format!("l{MAX_JOINTS}")).unwrap();
    assert_eq!(ok.dof(), MAX_JOINTS);
    let n = MAX_JOINTS + 1;
    assert_eq!(
        too_large(SerialChain::from_urdf_str(&urdf_chain(n, n), "l0", &format!("l{n}"))),
        (n as u64, MAX_JOINTS as u64)
    );
    let n = MAX_PATH_JOINTS + 1;
    assert_eq!(
        too_large(SerialChain::from_urdf_str(&urdf_chain(n, 6), "l0", &format!("l{n}"))),
        (n as u64, MAX_PATH_JOINTS as u64)
    );
}

#[test]
fn the_pairwise_solver_limits_its_points_and_the_limit_is_an_option() {
    let sc = Scene::paper_150().unwrap();
    let n = DEFAULT_MAX_LINE_POINTS + 1;
    let points: Vec<Vector3<f64>> = (0..n).map(|i| sc.points[i % 6] * (1.0 + i as f64 * 1e-3)).collect();
    let pixels: Vec<Vector2<f64>> = (0..n).map(|i| sc.pixels[i % 6]).collect();
    assert_eq!(
        too_large(solve_lines(&points, &pixels, &sc.sensor, &LineOptions::default())),
        (n as u64, DEFAULT_MAX_LINE_POINTS as u64)
    );
    // estimate_camera with f and S free starts from the same solver.
    assert_eq!(
        too_large(estimate_camera(
            &points,
            &pixels,
            &sc.sensor,
            &EstimateOptions::default()
        )),
        (n as u64, DEFAULT_MAX_LINE_POINTS as u64)
    );
    // A lower option refuses the paper's six points; six passes with max_points = 6.
    let five = LineOptions::default().with_max_points(5);
    assert_eq!(
        too_large(solve_lines(&sc.points, &sc.pixels, &sc.sensor, &five)),
        (6, 5)
    );
    let six = LineOptions::default().with_max_points(6);
    assert!(solve_lines(&sc.points, &sc.pixels, &sc.sensor, &six).is_ok());
}

#[test]
fn every_solver_refuses_more_than_max_points() {
    let sc = Scene::paper_150().unwrap();
    let n = MAX_POINTS + 1;
    let points = vec![Vector3::new(1.0, 2.0, 3.0); n];
    let pixels = vec![Vector2::new(300.0, 200.0); n];
    let expected = (n as u64, MAX_POINTS as u64);
    assert_eq!(
        too_large(solve_pose_linear(&points, &pixels, &sc.sensor, &sc.intrinsics)),
        expected
    );
    let known = EstimateOptions::default()
        .with_focal_mm(Some(17.5))
        .with_scale(Some(1.0));
    assert_eq!(
        too_large(estimate_camera(&points, &pixels, &sc.sensor, &known)),
        expected
    );
    assert_eq!(
        too_large(crlb(
            &points,
            &sc.sensor,
            &sc.intrinsics,
            &sc.ref_from_camera,
            0.25,
            false
        )),
        expected
    );
}
