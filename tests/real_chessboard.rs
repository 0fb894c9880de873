//! Chessboard corners on OpenCV's own sample photos (`tests/data/real/opencv/`, 26 photos
//! of a 9×6 board) against OpenCV's `findChessboardCorners` + `cornerSubPix` corners in
//! `chessboard_corners_opencv.json` (made by `make_reference.py` there).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::PathBuf;

use basepose::image::chessboard::{detect_chessboard, ChessboardOptions};
use basepose::{read_image, ErrorKind, GrayImage};

fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/real/opencv")
}

fn reference() -> serde_json::Value {
    let text = std::fs::read_to_string(data_dir().join("chessboard_corners_opencv.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn all_26_sample_boards_match_opencv_corners_in_order() {
    let reference = reference();
    let images = reference["images"].as_object().expect("corners by image");
    assert_eq!(images.len(), 26);
    let (mut sum_sq, mut n, mut worst) = (0.0, 0usize, 0.0f64);
    let mut per_image = Vec::new();
    for (name, corners) in images {
        let image = read_image(data_dir().join(name)).unwrap();
        let found =
            detect_chessboard(&image, 9, 6, &ChessboardOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        let want: Vec<[f64; 2]> = corners
            .as_array()
            .unwrap()
            .iter()
            .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
            .collect();
        assert_eq!(found.len(), want.len(), "{name}");
        let mut image_sq = 0.0;
        for (p, q) in found.iter().zip(&want) {
            let d2 = (p.x - q[0]).powi(2) + (p.y - q[1]).powi(2);
            assert!(d2 < 1.0, "{name}: corner order or position differs: {p:?} vs {q:?}");
            image_sq += d2;
            worst = worst.max(d2.sqrt());
        }
        per_image.push((name.clone(), (image_sq / want.len() as f64).sqrt()));
        sum_sq += image_sq;
        n += want.len();
    }
    let rms = (sum_sq / n as f64).sqrt();
    for (name, r) in &per_image {
        eprintln!("{name}: RMS {r:.4} px");
    }
    eprintln!("26 boards, {n} corners: RMS {rms:.4} px, worst {worst:.4} px");
    assert!(rms <= 0.15, "RMS {rms} px");
}

#[test]
fn a_board_of_another_size_is_not_found() {
    let image = read_image(data_dir().join("left01.jpg")).unwrap();
    let err = detect_chessboard(&image, 8, 6, &ChessboardOptions::default()).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::NotFound, "{err}");
    assert!(err.to_string().contains("8×6"), "{err}");
}

#[test]
fn bad_arguments_are_errors() {
    let image = read_image(data_dir().join("left01.jpg")).unwrap();
    let err = detect_chessboard(&image, 1, 6, &ChessboardOptions::default()).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::InvalidInput, "{err}");
    let err = detect_chessboard(&image, 200, 200, &ChessboardOptions::default()).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::InvalidInput, "{err}");
    let bad = GrayImage {
        width: 10,
        height: 10,
        data: vec![0; 7],
    };
    assert_eq!(
        detect_chessboard(&bad, 9, 6, &ChessboardOptions::default())
            .unwrap_err()
            .kind(),
        ErrorKind::InvalidInput
    );
    let options = ChessboardOptions {
        max_pixels: 100,
        ..ChessboardOptions::default()
    };
    assert_eq!(
        detect_chessboard(&image, 9, 6, &options).unwrap_err().kind(),
        ErrorKind::InvalidInput
    );
}

/// Rendered 9×6 boards turned through the full circle: the order follows the board (first
/// corner next to the dark corner square, rows of 9), not the image axes, and the corners
/// are where they were drawn.
#[test]
fn rendered_boards_keep_their_order_at_every_rotation() {
    use basepose::image::render_patterns::render_chessboard;
    use basepose::nalgebra::Vector2;
    use basepose::RenderOptions;
    let mut sum_sq = 0.0;
    let mut n = 0;
    for k in 0..12u32 {
        let a = f64::from(k) * std::f64::consts::TAU / 12.0 + 0.1;
        let (c, s) = (a.cos(), a.sin());
        let centre = Vector2::new(320.0, 240.0);
        // 10 × 7 squares of 30 px; right-handed on screen (x right, y down).
        let local = [(-150.0, -105.0), (150.0, -105.0), (150.0, 105.0), (-150.0, 105.0)];
        let outline: [Vector2<f64>; 4] = std::array::from_fn(|j| {
            let (x, y) = local[j];
            centre + Vector2::new(c * x - s * y, s * x + c * y)
        });
        let options = RenderOptions::default()
            .with_blur_sigma(0.7)
            .with_noise_sigma(2.0)
            .with_seed(u64::from(k));
        let (image, truth) = render_chessboard(640, 480, 9, 6, &outline, &options).unwrap();
        let found =
            detect_chessboard(&image, 9, 6, &ChessboardOptions::default()).unwrap_or_else(|e| panic!("angle {a}: {e}"));
        for (p, q) in found.iter().zip(&truth) {
            assert!((p - q).norm() < 0.5, "angle {a}: {p:?} vs {q:?}");
            sum_sq += (p - q).norm_squared();
            n += 1;
        }
    }
    let rms = (sum_sq / f64::from(n)).sqrt();
    eprintln!("rendered 9×6 boards (blur 0.7 px, noise 2), 12 angles: corner RMS {rms:.4} px");
    assert!(rms < 0.1, "RMS {rms}");
}
