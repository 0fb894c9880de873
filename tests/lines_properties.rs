//! Property tests of the line-plane solver (issue 2): random poses and targets of 6–50
//! points — general 3-D sets, exactly planar sets and near-planar sets like the paper's
//! bolt — with f in 4–50 mm and S in 0.9–1.1 are recovered to 1e-8 without noise.
//!
//! The one exception is physical, not numerical: a planar target seen near the critical
//! configuration (SPEC §3.1) does not determine f and S at all. The solver must then
//! refuse with a "critical configuration" error, and the test checks that the view really
//! is critical: the Cramér-Rao figure at the truth exceeds 100 % of f per pixel of noise.

use basepose::lines::observability;
use basepose::lines::{solve_lines, LineMethod, LineOptions};
use basepose::scene::{Scene, SceneRng, TargetKind};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// Relative errors of f, S, R (Frobenius), T and whether f/S were flagged poorly determined.
fn relative_errors(scene: &Scene, method: LineMethod) -> Result<([f64; 4], bool), String> {
    let opts = LineOptions::default().with_method(method);
    let est = solve_lines(&scene.points, &scene.pixels, &scene.sensor, &opts).map_err(|e| e.to_string())?;
    let truth = &scene.ref_from_camera;
    Ok((
        [
            (est.intrinsics.focal_mm / scene.intrinsics.focal_mm - 1.0).abs(),
            (est.intrinsics.scale / scene.intrinsics.scale - 1.0).abs(),
            (est.ref_from_camera.rotation - truth.rotation).norm(),
            (est.ref_from_camera.translation - truth.translation).norm() / truth.translation.norm(),
        ],
        est.observability.poorly_determined,
    ))
}

fn kind_of(k: u8) -> TargetKind {
    match k % 3 {
        0 => TargetKind::General,
        1 => TargetKind::Planar,
        _ => TargetKind::NearPlanar,
    }
}

proptest! {
    // A fixed seed keeps CI deterministic; the cases are random scenes all the same.
    #![proptest_config(ProptestConfig { cases: 1200, rng_seed: RngSeed::Fixed(0x0ba5_e905e), ..ProptestConfig::default() })]

    #[test]
    fn exact_data_is_recovered(seed in any::<u64>(), kind in 0u8..3, n in 6usize..=50) {
        let mut rng = SceneRng::new(seed);
        let scene = Scene::random(&mut rng, kind_of(kind), n, (4.0, 50.0), (0.9, 1.1)).unwrap();
        let truth = observability(&scene.sensor, &scene.intrinsics, &scene.ref_from_camera, &scene.points, None, 0.1);
        let critical = truth.focal_rel_std_per_px > 1.0;
        match relative_errors(&scene, LineMethod::Homogeneous) {
            Ok((errs, flagged)) => {
                if critical {
                    // Unobservable f: any answer must carry the flag.
                    prop_assert!(flagged, "critical view not flagged (f std {:.3e} per px)", truth.focal_rel_std_per_px);
                } else {
                    prop_assert!(errs.iter().all(|e| *e < 1e-8), "{:?} n={}: errors f,S,R,T = {:?}", kind_of(kind), n, errs);
                }
            }
            Err(msg) => prop_assert!(
                critical && msg.contains("critical configuration"),
                "{:?} n={} failed: {} (f std at the truth: {:.3e} per px)", kind_of(kind), n, msg, truth.focal_rel_std_per_px
            ),
        }
    }

    #[test]
    fn paper_form_recovers_general_sets(seed in any::<u64>(), n in 6usize..=20) {
        let mut rng = SceneRng::new(seed);
        let scene = Scene::random(&mut rng, TargetKind::General, n, (4.0, 50.0), (0.9, 1.1)).unwrap();
        let r5 = scene.ref_from_camera.rotation[(1, 1)];
        prop_assume!(r5.abs() > 0.05);
        let (errs, _) = relative_errors(&scene, LineMethod::Paper).unwrap();
        prop_assert!(errs.iter().all(|e| *e < 1e-8), "errors f,S,R,T = {:?}", errs);
    }
}
