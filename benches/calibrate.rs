//! Multi-image intrinsics calibration: the Schur-complement solve of the arrow-structured
//! normal equations against one dense Cholesky, at V = 5, 20, 100 views of the bolt.
#![allow(clippy::expect_used, clippy::unwrap_used)]
use basepose::calibrate::{calibrate_intrinsics, CalibrateOptions, CalibrationView, NormalSolver};
use basepose::scene::{Scene, SceneRng};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut rng = SceneRng::new(1);
    let scenes: Vec<Scene> = (0..100).map(|_| Scene::random_paper_view(&mut rng).unwrap()).collect();
    let views: Vec<CalibrationView> = scenes
        .iter()
        .map(|s| CalibrationView::new(s.points.clone(), s.noisy_pixels_uniform(&mut rng, 0.25)))
        .collect();
    let sensor = scenes[0].sensor;
    let mut g = c.benchmark_group("calibrate_intrinsics");
    for v in [5usize, 20, 100] {
        for (name, solver) in [("schur", NormalSolver::Schur), ("dense", NormalSolver::Dense)] {
            let o = CalibrateOptions::default().with_solver(solver);
            g.bench_with_input(BenchmarkId::new(name, v), &v, |b, &v| {
                b.iter(|| calibrate_intrinsics(black_box(&views[..v]), &sensor, &o).unwrap())
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
