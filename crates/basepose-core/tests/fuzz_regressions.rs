//! One test per crash the fuzzers found (issue #10), in plain form; the crash inputs
//! themselves are in `fuzz/regressions/<target>/` and run by `fuzz_seeds.rs`.

use basepose_core::scene::Scene;
use basepose_core::{estimate_camera, Error, EstimateOptions, Sensor};

/// fuzz/regressions/solvers/crash-283f944e…: a subnormal pixel pitch (dx = 2.1e-314 mm)
/// made f/dx infinite; estimate_camera returned Ok with rms = inf and a NaN covariance.
#[test]
fn subnormal_pixel_pitch_is_refused_and_never_gives_a_nan_estimate() {
    let dx = f64::from_bits(0x0000_0000_ffff_ffff);
    let err = Sensor::with_centre(512, 65535, dx, 0.0098, 384.0, 247.0).unwrap_err();
    assert!(matches!(err, Error::InvalidValue { argument: "dx", .. }), "{err}");
    // The fields are public, so the estimator must cope with such a sensor too.
    let sc = Scene::paper_150().unwrap();
    let sensor = Sensor { dx, ..sc.sensor };
    match estimate_camera(&sc.points, &sc.pixels, &sensor, &EstimateOptions::default()) {
        Ok(e) => {
            assert!(e.rms_px.is_finite() && e.focal_mm().is_finite(), "{e:?}");
            assert!(e.covariance.is_none_or(|c| c.iter().all(|v| !v.is_nan())), "{e:?}");
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
}

/// fuzz/regressions/solvers/crash-caef16fa…: a known pixel σ of f64::MAX squared to inf
/// and the covariance came back with NaN (inf · 0); σ is now at most MAX_SIGMA_PX.
#[test]
fn huge_sigma_is_refused_instead_of_a_nan_covariance() {
    use basepose_core::refine::MAX_SIGMA_PX;
    let sc = Scene::paper_150().unwrap();
    for sigma in [f64::MAX, 1e300, MAX_SIGMA_PX * 2.0] {
        let o = EstimateOptions {
            scale: Some(1e12),
            sigma_px: Some(sigma),
            ..Default::default()
        };
        let err = estimate_camera(&sc.points, &sc.pixels, &sc.sensor, &o).unwrap_err();
        assert!(
            matches!(
                err,
                Error::InvalidValue {
                    argument: "sigma_px",
                    ..
                }
            ),
            "{err}"
        );
        let err = basepose_core::crlb(
            &sc.points,
            &sc.sensor,
            &sc.intrinsics,
            &sc.ref_from_camera,
            sigma,
            false,
        )
        .unwrap_err();
        assert!(
            matches!(
                err,
                Error::InvalidValue {
                    argument: "sigma_px",
                    ..
                }
            ),
            "{err}"
        );
    }
    // The largest accepted σ still gives a finite covariance.
    let o = EstimateOptions {
        sigma_px: Some(MAX_SIGMA_PX),
        ..Default::default()
    };
    let e = estimate_camera(&sc.points, &sc.pixels, &sc.sensor, &o).unwrap();
    assert!(e.covariance.unwrap().iter().all(|v| v.is_finite()));
}
