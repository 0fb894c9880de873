//! Determinism (issue #10, item 5): the same input gives bit-identical output across runs
//! and across thread counts. Parallel work runs in local rayon pools of 1, 2 and 4
//! threads (`ThreadPoolBuilder::install`); outputs are compared through their `Debug`
//! text, which prints every f64 in its shortest round-trip form (so equal text means equal
//! bits, including the sign of zero), or through `f64::to_bits`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use basepose_core::hexagon::{detect_hexagon, DetectOptions};
use basepose_core::kinematics::examples;
use basepose_core::kinematics::FkOptions;
use basepose_core::locate::Locator;
use basepose_core::montecarlo::{sweep, NoiseKind, SweepOptions};
use basepose_core::refine::{estimate_camera, EstimateOptions};
use basepose_core::scene::{ArmScene, Scene, SceneRng};
use basepose_core::Pose;
use rayon::prelude::*;

const THREADS: [usize; 3] = [1, 2, 4];

/// Runs `f` in a local pool of `threads` threads.
fn in_pool<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a local rayon pool")
        .install(f)
}

fn pose_bits(p: &Pose) -> Vec<u64> {
    p.rotation
        .iter()
        .chain(p.translation.iter())
        .map(|v| v.to_bits())
        .collect()
}

/// Random joint rows of the youBot arm inside its limits, row-major.
fn joint_rows(rows: usize, seed: u64) -> (basepose_core::SerialChain, Vec<f64>) {
    let chain = examples::youbot().unwrap();
    let mut rng = SceneRng::new(seed);
    let (lo, hi) = (chain.lower().to_vec(), chain.upper().to_vec());
    let q = (0..rows)
        .flat_map(|_| (0..lo.len()).map(|k| rng.range(lo[k], hi[k])).collect::<Vec<_>>())
        .collect();
    (chain, q)
}

#[test]
fn fk_batch_is_bit_identical_across_thread_counts() {
    // 5000 rows: above the 4096 at which fk_batch goes parallel.
    let (chain, q) = joint_rows(5000, 1);
    let dof = chain.dof();
    let serial: Vec<Vec<u64>> = q
        .chunks_exact(dof)
        .map(|row| pose_bits(&chain.base_from_tip(row).unwrap()))
        .collect();
    let rows: Vec<Vec<f64>> = q.chunks_exact(dof).map(<[f64]>::to_vec).collect();
    for threads in THREADS {
        let (batch, into, by_rows) = in_pool(threads, || {
            let mut out = vec![0.0; 16 * rows.len()];
            chain.fk_batch_into(&q, &FkOptions::default(), &mut out).unwrap();
            (chain.fk_batch(&q).unwrap(), out, chain.fk_batch_rows(&rows).unwrap())
        });
        let batch: Vec<Vec<u64>> = batch.iter().map(pose_bits).collect();
        assert_eq!(batch, serial, "fk_batch with {threads} threads");
        let by_rows: Vec<Vec<u64>> = by_rows.iter().map(pose_bits).collect();
        assert_eq!(by_rows, serial, "fk_batch_rows with {threads} threads");
        for (m, want) in into.chunks_exact(16).zip(&serial) {
            // Row-major 4×4 against the column-major rotation then the translation.
            let got: Vec<u64> = [0, 4, 8, 1, 5, 9, 2, 6, 10, 3, 7, 11]
                .iter()
                .map(|&k| m[k].to_bits())
                .collect();
            assert_eq!(&got, want, "fk_batch_into with {threads} threads");
        }
    }
}

#[test]
fn estimate_camera_is_bit_identical_across_runs_and_threads() {
    let mut rng = SceneRng::new(4);
    let frames: Vec<(Scene, Vec<nalgebra::Vector2<f64>>)> = (0..24)
        .map(|_| {
            let s = Scene::random_paper_view(&mut rng).unwrap();
            let px = s.noisy_pixels_gaussian(&mut rng, 0.25);
            (s, px)
        })
        .collect();
    let opts = [
        EstimateOptions::default(),
        EstimateOptions::default()
            .with_focal_mm(Some(17.5))
            .with_scale(Some(1.0))
            .with_sigma_px(Some(0.25)),
    ];
    let run = || -> Vec<String> {
        frames
            .par_iter()
            .flat_map_iter(|(s, px)| {
                opts.iter()
                    .map(|o| format!("{:?}", estimate_camera(&s.points, px, &s.sensor, o)))
            })
            .collect()
    };
    let first: Vec<String> = frames
        .iter()
        .flat_map(|(s, px)| {
            opts.iter()
                .map(|o| format!("{:?}", estimate_camera(&s.points, px, &s.sensor, o)))
        })
        .collect();
    for threads in THREADS {
        assert_eq!(in_pool(threads, run), first, "estimate_camera with {threads} threads");
    }
}

#[test]
fn detection_and_locate_are_bit_identical_across_runs_and_threads() {
    let arm = ArmScene::paper_150_youbot().unwrap();
    let images: Vec<_> = (0..4).map(|seed| arm.view.render(2.0, seed).unwrap()).collect();
    let loc = Locator::for_arm_scene(&arm, false, None);
    let run = || -> Vec<String> {
        images
            .par_iter()
            .map(|img| {
                format!(
                    "{:?}\n{:?}",
                    detect_hexagon(img, &DetectOptions::default()),
                    loc.locate(img, &arm.joints)
                        .map(|l| (l.ref_from_base, l.base_covariance, l.camera))
                )
            })
            .collect()
    };
    let first = in_pool(1, run);
    assert!(first.iter().all(|s| !s.contains("Err(")), "{first:?}");
    for threads in THREADS {
        assert_eq!(in_pool(threads, run), first, "detection with {threads} threads");
    }
}

#[test]
fn sweep_is_bit_identical_across_runs_and_threads() {
    let scene = Scene::paper_150().unwrap();
    let opts = SweepOptions {
        trials: 40,
        seed: 9,
        noise: NoiseKind::Gaussian,
        check_global: true,
        ..SweepOptions::default()
    };
    let first = format!("{:?}", sweep(&scene, &[0.1, 0.5], &opts).unwrap());
    for threads in THREADS {
        let again = in_pool(threads, || format!("{:?}", sweep(&scene, &[0.1, 0.5], &opts).unwrap()));
        assert_eq!(again, first, "sweep with {threads} threads");
    }
}
