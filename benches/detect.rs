//! Rendering and hexagon detection on a 768×494 frame of the paper's 150° view (noise
//! σ = 2 grey levels), sharp and with a 0.6 px blur.
// A benchmark may stop at the first failure.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use basepose::hexagon::{detect_hexagon, DetectOptions, Subpixel};
use basepose::render::{render_target, RenderOptions};
use basepose::scene::Scene;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let scene = Scene::paper_150().expect("paper scene");
    let render = |blur: f64| {
        render_target(
            &scene.points,
            &scene.sensor,
            &scene.intrinsics,
            &scene.ref_from_camera,
            &RenderOptions::default()
                .with_noise_sigma(2.0)
                .with_blur_sigma(blur)
                .with_seed(1),
        )
        .expect("render")
    };
    c.bench_function("render_768x494_exact_noise2", |b| b.iter(|| black_box(render(0.0))));
    c.bench_function("render_768x494_exact_noise2_blur0.6", |b| {
        b.iter(|| black_box(render(0.6)))
    });
    for (name, blur) in [("sharp", 0.0), ("blur0.6", 0.6)] {
        let image = render(blur);
        for (method_name, method) in [
            ("edge_model", Subpixel::EdgeModel),
            ("gradient_lines", Subpixel::GradientLines),
            ("coarse", Subpixel::None),
        ] {
            let options = DetectOptions::default().with_subpixel(method);
            c.bench_function(&format!("detect_768x494_{name}_{method_name}"), |b| {
                b.iter(|| black_box(detect_hexagon(black_box(&image), &options).expect("detect")))
            });
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
