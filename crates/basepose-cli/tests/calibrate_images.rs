//! `basepose calibrate intrinsics --images … --board …` on OpenCV's real sample photos: the
//! calibration agrees with OpenCV's on its own corners, a photo without the board is
//! rejected by name, the camera file it writes loads back, and bad arguments name themselves.
#![allow(clippy::expect_used, clippy::unwrap_used, clippy::panic)]

use std::path::PathBuf;

mod common;
use common::{basepose, root, scratch_dir};

fn scratch(name: &str) -> PathBuf {
    scratch_dir("calib-images", name)
}

#[test]
fn left_camera_from_photos_matches_opencv_and_writes_a_camera_file() {
    // The left photos, and one AprilTag photo that has no chessboard.
    let dir = scratch("left");
    let real = root().join("tests/data/real");
    for e in std::fs::read_dir(real.join("opencv")).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with("left") && name.ends_with(".jpg") {
            std::fs::copy(&p, dir.join(&name)).unwrap();
        }
    }
    std::fs::copy(
        real.join("apriltag/33369213973_9d9bb4cc96_c.jpg"),
        dir.join("left99_no_board.jpg"),
    )
    .unwrap();
    let camera_file = dir.join("out/left.yaml");
    let coverage = dir.join("plots/coverage.png");
    let pattern = format!("{}/left*.jpg", dir.display());
    let out = basepose(&[
        "calibrate",
        "intrinsics",
        "--images",
        &pattern,
        "--board",
        "chessboard:9x6:25mm",
        "--distortion",
        "full",
        "-o",
        camera_file.to_str().unwrap(),
        "--coverage",
        coverage.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["views"].as_array().unwrap().len(), 13);
    let rejected = v["rejected"].as_array().unwrap();
    assert_eq!(rejected.len(), 1, "{rejected:?}");
    assert!(rejected[0]["image"].as_str().unwrap().ends_with("left99_no_board.jpg"));

    // OpenCV's calibrateCamera on its own corners of the same photos.
    let reference: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(real.join("opencv/calibration_opencv.json")).unwrap()).unwrap();
    let cv = &reference["cameras"]["left"];
    let k = &v["K"];
    for (i, j, name) in [(0, 0, "fx"), (1, 1, "fy"), (0, 2, "cx"), (1, 2, "cy")] {
        let (ours, theirs) = (k[i][j].as_f64().unwrap(), cv[name].as_f64().unwrap());
        // The corners are basepose's own (within 0.01 px RMS of OpenCV's), not OpenCV's.
        assert!((ours - theirs).abs() < 0.5, "{name} {ours} against OpenCV's {theirs}");
    }

    // The camera file loads back with the same K.
    let text = std::fs::read_to_string(&camera_file).unwrap();
    let (file, _) = basepose_config::camera_file::parse_camera_file(&text, "left.yaml").unwrap();
    assert!((file.k[0][0] - k[0][0].as_f64().unwrap()).abs() < 1e-9);
    assert_eq!(file.image_size("left.yaml").unwrap(), (640, 480));
    // The coverage plot is a PNG (its folder created).
    let png = std::fs::read(&coverage).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_image_arguments_name_the_argument() {
    let out = basepose(&[
        "calibrate",
        "intrinsics",
        "--images",
        "no/such/dir",
        "--board",
        "chessboard:9x6:25mm",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--images"));
    let out = basepose(&[
        "calibrate",
        "intrinsics",
        "--images",
        "tests/data/real/opencv",
        "--board",
        "chessboard:9x6:25furlongs",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--board"));
    // A board that is in no photo: every image is named with its reason.
    let out = basepose(&[
        "calibrate",
        "intrinsics",
        "--images",
        "tests/data/real/apriltag/*.jpg",
        "--board",
        "chessboard:9x6:25mm",
    ]);
    assert_ne!(out.status.code(), Some(0));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no image shows a 9x6 board") && err.contains("33369213973_9d9bb4cc96_c.jpg"),
        "{err}"
    );
}
