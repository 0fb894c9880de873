//! Speed of the camera estimators on the paper's 6-point bolt (150° view).
#![allow(clippy::expect_used, clippy::unwrap_used)]
use basepose::lines::{solve_lines, LineMethod, LineOptions};
use basepose::refine::{estimate_camera, EstimateOptions};
use basepose::scene::{Scene, SceneRng};
use basepose::{crlb, solve_pose_linear};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let sc = Scene::paper_150().expect("paper scene");
    let mut rng = SceneRng::new(1);
    let noisy = sc.noisy_pixels_uniform(&mut rng, 0.25);
    let (p, s) = (&sc.points, &sc.sensor);
    c.bench_function("solve_lines bolt", |b| {
        b.iter(|| solve_lines(black_box(p), black_box(&noisy), s, &LineOptions::default()))
    });
    let planar = LineOptions::default().with_method(LineMethod::Planar);
    c.bench_function("solve_lines planar bolt", |b| {
        b.iter(|| solve_lines(black_box(p), black_box(&noisy), s, &planar))
    });
    let o = EstimateOptions::default();
    c.bench_function("estimate_camera bolt (all starts + LM)", |b| {
        b.iter(|| estimate_camera(black_box(p), black_box(&noisy), s, &o))
    });
    let known = EstimateOptions::default()
        .with_focal_mm(Some(sc.intrinsics.focal_mm))
        .with_scale(Some(1.0));
    c.bench_function("estimate_camera bolt known f,S (pose only)", |b| {
        b.iter(|| estimate_camera(black_box(p), black_box(&noisy), s, &known))
    });
    c.bench_function("solve_pose_linear bolt", |b| {
        b.iter(|| solve_pose_linear(black_box(p), black_box(&noisy), s, &sc.intrinsics))
    });
    c.bench_function("crlb bolt 8x8", |b| {
        b.iter(|| crlb(black_box(p), s, &sc.intrinsics, &sc.ref_from_camera, 0.25, false))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
