//! AprilTag detection on the AprilTag library's own test photos
//! (`tests/data/real/apriltag/`) against the reference C library's detections in
//! `detections_reference.json` (pupil-apriltags, same settings), and on synthetic tags
//! with known corners.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::PathBuf;

use basepose::image::apriltag::{detect_apriltags, AprilTagOptions, TagFamily};
use basepose::image::render_patterns::render_tag36h11;
use basepose::nalgebra::Vector2;
use basepose::{read_image, ErrorKind, GrayImage, RenderOptions};

fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/real/apriltag")
}

#[test]
fn reference_tags_are_found_with_corners_near_the_c_library() {
    let text = std::fs::read_to_string(data_dir().join("detections_reference.json")).unwrap();
    let reference: serde_json::Value = serde_json::from_str(&text).unwrap();
    let images = reference["images"].as_object().unwrap();
    let (mut total, mut found, mut extra) = (0usize, 0usize, 0usize);
    let mut distances = Vec::new();
    for (name, tags) in images {
        let image = read_image(data_dir().join(name)).unwrap();
        let ours = detect_apriltags(&image, &AprilTagOptions::default()).unwrap();
        let mut used = vec![false; ours.len()];
        for tag in tags.as_array().unwrap() {
            total += 1;
            let id = tag["id"].as_u64().unwrap() as u32;
            // The C library's corners, moved to pixel centres at integers.
            let want: Vec<Vector2<f64>> = tag["corners"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| Vector2::new(p[0].as_f64().unwrap() - 0.5, p[1].as_f64().unwrap() - 0.5))
                .collect();
            let best = ours
                .iter()
                .enumerate()
                .filter(|(k, d)| d.id == id && !used[*k])
                .map(|(k, d)| (k, (0..4).map(|j| (d.corners[j] - want[j]).norm()).fold(0.0, f64::max)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((k, worst)) = best {
                if worst < 3.0 {
                    used[k] = true;
                    found += 1;
                    let d = &ours[k];
                    distances.extend((0..4).map(|j| (d.corners[j] - want[j]).norm()));
                }
            }
        }
        extra += used.iter().filter(|u| !**u).count();
    }
    distances.sort_by(f64::total_cmp);
    let median = distances[distances.len() / 2];
    let max = distances[distances.len() - 1];
    eprintln!("AprilTag photos: {found}/{total} reference tags found, {extra} extra; corner distance median {median:.4} px, max {max:.4} px");
    assert!(found + 1 >= total, "{found}/{total}");
    assert!(median <= 0.6, "median {median}");
}

/// Synthetic tag36h11 tags with known corners: blur 0.7 px, noise 2 grey levels.
#[test]
fn synthetic_tag_corners_are_sub_tenth_pixel() {
    let mut sum_sq = 0.0;
    let mut n = 0;
    for k in 0..24u32 {
        let t = f64::from(k);
        // A ~110 px tag, rotated and in perspective, at sub-pixel positions.
        let centre = Vector2::new(160.0 + 7.3 * (t * 0.7).sin(), 120.0 + 5.1 * (t * 1.3).cos());
        let a = 0.4 * t;
        let (c, s) = (a.cos(), a.sin());
        let local = [(-55.0, 55.0), (55.0, 55.0), (55.0, -55.0), (-55.0, -55.0)];
        let squash = 1.0 + 0.15 * (t * 0.9).sin();
        let corners: [Vector2<f64>; 4] = std::array::from_fn(|j| {
            let (x, y) = local[j];
            let y = if y > 0.0 { y * squash } else { y };
            centre + Vector2::new(c * x - s * y, s * x + c * y)
        });
        let options = RenderOptions::default()
            .with_blur_sigma(0.7)
            .with_noise_sigma(2.0)
            .with_seed(u64::from(k));
        let id = k % 16;
        let image = render_tag36h11(320, 240, id, &corners, &options).unwrap();
        let found = detect_apriltags(&image, &AprilTagOptions::default()).unwrap();
        assert_eq!(found.len(), 1, "render {k}");
        assert_eq!(found[0].id, id);
        for (j, corner) in corners.iter().enumerate() {
            let e = found[0].corners[j] - corner;
            assert!(e.norm() < 1.0, "render {k} corner {j}: order or position off by {e:?}");
            sum_sq += e.norm_squared();
            n += 1;
        }
    }
    let rms = (sum_sq / f64::from(n)).sqrt();
    eprintln!("synthetic tag36h11 (blur 0.7 px, noise 2): corner RMS {rms:.4} px over {n} corners");
    assert!(rms <= 0.1, "RMS {rms}");
}

#[test]
fn bad_inputs_are_errors() {
    let image = GrayImage::filled(32, 32, 0);
    let bad = |options: AprilTagOptions| detect_apriltags(&image, &options).unwrap_err().kind();
    assert_eq!(
        bad(AprilTagOptions {
            decimation: 0.5,
            ..AprilTagOptions::default()
        }),
        ErrorKind::InvalidInput
    );
    assert_eq!(
        bad(AprilTagOptions {
            decimation: f32::NAN,
            ..AprilTagOptions::default()
        }),
        ErrorKind::InvalidInput
    );
    assert_eq!(
        bad(AprilTagOptions {
            max_hamming: 4,
            ..AprilTagOptions::default()
        }),
        ErrorKind::InvalidInput
    );
    assert_eq!(
        bad(AprilTagOptions {
            threads: 0,
            ..AprilTagOptions::default()
        }),
        ErrorKind::InvalidInput
    );
    assert_eq!(
        bad(AprilTagOptions {
            max_pixels: 10,
            ..AprilTagOptions::default()
        }),
        ErrorKind::InvalidInput
    );
    let short = GrayImage {
        width: 32,
        height: 32,
        data: vec![0; 10],
    };
    assert_eq!(
        detect_apriltags(&short, &AprilTagOptions::default())
            .unwrap_err()
            .kind(),
        ErrorKind::InvalidInput
    );
    assert_eq!(TagFamily::parse("tag99h1").unwrap_err().kind(), ErrorKind::InvalidInput);
    for name in ["tag36h11", "tag25h9", "tag16h5", "tagStandard41h12"] {
        let family = TagFamily::parse(name).unwrap();
        assert_eq!(family.name(), name);
        // Every family builds a detector and finds nothing in a blank image.
        assert!(detect_apriltags(&image, &AprilTagOptions::for_family(family))
            .unwrap()
            .is_empty());
    }
}
