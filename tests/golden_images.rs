//! Golden images: a few rendered views of the paper's bolt (and of a hexagon among
//! clutter) stored as PNGs under `tests/data/`, with their true vertices in
//! `tests/data/golden_vertices.csv` (`image,vertex,x,y`, model order).
//!
//! The test checks that (1) the renderer still reproduces each PNG (±1 grey level, for
//! rounding differences between platforms' `exp`), and (2) decoding the PNG and detecting
//! the hexagon gives the true vertices. `BASEPOSE_REGENERATE=1 cargo test --test
//! golden_images` rewrites the files from the cases below.
// Test code: a failure is a panic.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::PathBuf;

use basepose::hexagon::{detect_hexagon, DetectOptions};
use basepose::render::{render_polygons, render_target, Polarity, RenderOptions};
use basepose::scene::{Scene, SceneRng};
use basepose::{decode_image, GrayImage};
use nalgebra::Vector2;

/// A golden case: its file name, the image and the true vertices, and the vertex tolerance.
struct Case {
    name: &'static str,
    image: GrayImage,
    vertices: Vec<Vector2<f64>>,
    tolerance_px: f64,
}

fn render_scene(scene: &Scene, options: &RenderOptions) -> GrayImage {
    render_target(
        &scene.points,
        &scene.sensor,
        &scene.intrinsics,
        &scene.ref_from_camera,
        options,
    )
    .unwrap()
}

fn cases() -> Vec<Case> {
    let mut out = Vec::new();
    let s150 = Scene::paper_150().unwrap();
    out.push(Case {
        name: "paper_150_sharp.png",
        image: render_scene(&s150, &RenderOptions::default()),
        vertices: s150.pixels.clone(),
        tolerance_px: 0.005,
    });
    let s140 = Scene::paper(4).unwrap();
    out.push(Case {
        name: "paper_140_dark_blur0.6.png",
        image: render_scene(
            &s140,
            &RenderOptions::default()
                .with_polarity(Polarity::Dark)
                .with_blur_sigma(0.6),
        ),
        vertices: s140.pixels.clone(),
        tolerance_px: 0.005,
    });
    // An irregular hexagon among clutter on a small noisy image.
    let mut rng = SceneRng::new(8);
    let hex: Vec<Vector2<f64>> = (0..6)
        .map(|i| {
            let a = 0.4 + i as f64 * std::f64::consts::TAU / 6.0 + rng.range(-0.1, 0.1);
            Vector2::new(150.0 + 60.0 * a.cos(), 100.0 + 45.0 * a.sin())
        })
        .collect();
    out.push(Case {
        name: "hexagon_clutter_noise2.png",
        image: render_polygons(
            320,
            200,
            std::slice::from_ref(&hex),
            &RenderOptions::default()
                .with_noise_sigma(2.0)
                .with_clutter(5)
                .with_seed(8),
        )
        .unwrap(),
        vertices: hex,
        tolerance_px: 0.03,
    });
    out
}

fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests").join("data")
}

fn read_truth() -> Vec<(String, usize, Vector2<f64>)> {
    let text = std::fs::read_to_string(data_dir().join("golden_vertices.csv"))
        .expect("tests/data/golden_vertices.csv (regenerate with BASEPOSE_REGENERATE=1)");
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 4, "bad CSV line {l:?}");
            (
                f[0].to_string(),
                f[1].parse().unwrap(),
                Vector2::new(f[2].parse().unwrap(), f[3].parse().unwrap()),
            )
        })
        .collect()
}

#[test]
fn golden_images_render_and_detect() {
    let cases = cases();
    if std::env::var("BASEPOSE_REGENERATE").is_ok_and(|v| v == "1") {
        std::fs::create_dir_all(data_dir()).unwrap();
        let mut csv = String::from("image,vertex,x,y\n");
        for c in &cases {
            std::fs::write(data_dir().join(c.name), c.image.to_png().unwrap()).unwrap();
            for (i, v) in c.vertices.iter().enumerate() {
                csv.push_str(&format!("{},{i},{:.12},{:.12}\n", c.name, v.x, v.y));
            }
        }
        std::fs::write(data_dir().join("golden_vertices.csv"), csv).unwrap();
    }
    let truth = read_truth();
    for c in &cases {
        let bytes = std::fs::read(data_dir().join(c.name)).unwrap();
        let stored = decode_image(&bytes).unwrap();
        assert_eq!((stored.width, stored.height), (c.image.width, c.image.height));
        let off: Vec<i32> = stored
            .data
            .iter()
            .zip(&c.image.data)
            .map(|(a, b)| (i32::from(*a) - i32::from(*b)).abs())
            .filter(|d| *d > 0)
            .collect();
        assert!(
            off.iter().all(|d| *d <= 1) && off.len() * 1000 <= stored.data.len(),
            "{}: the renderer no longer reproduces the golden image ({} pixels differ, max {})",
            c.name,
            off.len(),
            off.iter().max().unwrap_or(&0)
        );
        let want: Vec<Vector2<f64>> = truth.iter().filter(|t| t.0 == c.name).map(|t| t.2).collect();
        assert_eq!(want.len(), 6, "{}: vertices in the CSV", c.name);
        for (a, b) in want.iter().zip(&c.vertices) {
            assert!((a - b).norm() < 1e-9, "{}: CSV differs from the scene", c.name);
        }
        let det = detect_hexagon(&stored, &DetectOptions::default()).unwrap();
        for t in &want {
            let e = det
                .vertices
                .iter()
                .map(|v| (v - t).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(e < c.tolerance_px, "{}: vertex {t:?} found {e:.4} px off", c.name);
        }
    }
}
