//! A driver for instruction-count profiling of the camera estimators (load-independent,
//! unlike wall time on a shared machine):
//!
//! ```sh
//! cargo build --release -p basepose-core --example estimate_profile
//! valgrind --tool=callgrind target/release/examples/estimate_profile full 1000
//! ```
//!
//! Modes: `lines` (solve_lines), `full` (estimate_camera, f and S free), `known` (f, S
//! fixed); `dump` prints the estimates (all digits) of n noisy trials on each paper view and
//! on random scenes, to compare outputs before and after a change. The input of the timed
//! modes is the criterion bench's: the paper's 150° view, uniform noise σ = 0.25 px, seed 1.
#![allow(clippy::expect_used, clippy::unwrap_used, clippy::panic)]
use basepose_core::lines::{solve_lines, LineOptions};
use basepose_core::refine::{estimate_camera, EstimateOptions};
use basepose_core::scene::{Scene, SceneRng, TargetKind};
use std::hint::black_box;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map(String::as_str).unwrap_or("full");
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1000);
    let sc = Scene::paper_150().expect("paper scene");
    let mut rng = SceneRng::new(1);
    let noisy = sc.noisy_pixels_uniform(&mut rng, 0.25);
    let (p, s) = (&sc.points, &sc.sensor);
    let known = EstimateOptions::default()
        .with_focal_mm(Some(sc.intrinsics.focal_mm))
        .with_scale(Some(1.0));
    let mut acc = 0.0;
    match mode {
        "lines" => {
            for _ in 0..n {
                acc += solve_lines(black_box(p), black_box(&noisy), s, &LineOptions::default())
                    .unwrap()
                    .rms_px;
            }
        }
        "full" => {
            for _ in 0..n {
                acc += estimate_camera(black_box(p), black_box(&noisy), s, &EstimateOptions::default())
                    .unwrap()
                    .rms_px;
            }
        }
        "known" => {
            for _ in 0..n {
                acc += estimate_camera(black_box(p), black_box(&noisy), s, &known)
                    .unwrap()
                    .rms_px;
            }
        }
        "dump" => dump(n),
        other => panic!("unknown mode {other}"),
    }
    println!("{mode} x{n}: {acc:.6}");
}

/// Every output number of `estimate_camera` (f, S free and fixed) and `solve_lines`.
fn dump(n: usize) {
    let mut rng = SceneRng::new(7);
    let mut scenes: Vec<Scene> = (0..5).map(|v| Scene::paper(v).unwrap()).collect();
    for kind in [TargetKind::General, TargetKind::NearPlanar, TargetKind::Planar] {
        for _ in 0..5 {
            scenes.push(Scene::random(&mut rng, kind, 8, (6.0, 30.0), (0.95, 1.05)).unwrap());
        }
    }
    for (k, sc) in scenes.iter().enumerate() {
        for trial in 0..n {
            let px = sc.noisy_pixels_uniform(&mut rng, 0.25);
            let known = EstimateOptions::default()
                .with_focal_mm(Some(sc.intrinsics.focal_mm))
                .with_scale(Some(sc.intrinsics.scale));
            let runs = [
                (
                    "lines",
                    solve_lines(&sc.points, &px, &sc.sensor, &LineOptions::default()),
                ),
                (
                    "full",
                    estimate_camera(&sc.points, &px, &sc.sensor, &EstimateOptions::default()),
                ),
                ("known", estimate_camera(&sc.points, &px, &sc.sensor, &known)),
            ];
            for (what, r) in runs {
                match r {
                    Ok(e) => {
                        let mut v = vec![e.intrinsics.focal_mm, e.intrinsics.scale, e.rms_px];
                        v.extend(e.ref_from_camera.rotation.iter());
                        v.extend(e.ref_from_camera.translation.iter());
                        v.extend(e.singular_values.iter());
                        v.extend(e.covariance.iter().flat_map(|c| c.iter().copied()));
                        v.push(e.observability.focal_rel_std_per_px);
                        v.push(e.observability.scale_std_per_px);
                        let rep = e
                            .report
                            .map(|r| (r.iterations, r.final_cost, r.start, r.starts_refined));
                        let nums: Vec<String> = v.iter().map(|x| format!("{x:e}")).collect();
                        println!("{k} {trial} {what} {:?} {rep:?} {}", e.method, nums.join(" "));
                    }
                    Err(err) => println!("{k} {trial} {what} error {err}"),
                }
            }
        }
    }
}
