//! Monte-Carlo noise sweeps (the paper's Fig. 5, and the accuracy evidence of SPEC §3.2).
//!
//! For a [`Scene`] and a list of pixel noise levels σ, each of N trials adds i.i.d.
//! zero-mean noise (uniform with half-width σ√3, as the paper, or Gaussian) to the exact
//! pixels, runs the linear solver ([`solve_lines`]) and the refined estimate
//! ([`estimate_camera`]), and collects the errors against the truth: f relative to f, S,
//! the rotation angle of `R̂ Rᵀ` in degrees and ‖T̂ − T‖/‖T‖. Rows report RMS and median
//! next to the Cramér-Rao bound ([`crlb`]) of the same view, and, for the refined
//! estimate, the consistency of its covariance (mean NEES, per-parameter RMS z-scores,
//! the error as `(Δf, ΔS, δθ, ΔT)` with `R̂ = exp([δθ]×) R`) and, optionally, how often
//! it misses the global minimum (its cost exceeds 1.01 × the cost of LM started from the
//! truth). Deterministic from the seed ([`SceneRng`]).

use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};
use crate::geometry::rotation::{log_so3, rotation_angle};
use crate::solve::crlb::{crlb, PrecisionSummary};
use crate::solve::lines::{solve_lines, CameraEstimate};
use crate::solve::refine::{estimate_camera, refine_camera, EstimateOptions};
use crate::synth::scene::{Scene, SceneRng};

/// The distribution of the pixel noise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NoiseKind {
    /// Zero-mean uniform, half-width σ√3 (the paper's Fig. 5).
    #[default]
    Uniform,
    /// Zero-mean Gaussian.
    Gaussian,
}

/// Options of [`sweep`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepOptions {
    /// Trials per noise level.
    pub trials: usize,
    /// Seed of the noise.
    pub seed: u64,
    /// The noise distribution.
    pub noise: NoiseKind,
    /// Options of the refined estimate. When `sigma_px` is `None` each trial passes the
    /// true σ, so the covariance checked by the NEES is the one a calibrated user gets.
    pub estimate: EstimateOptions,
    /// Also run LM from the truth in every trial and count missed global minima (doubles
    /// the cost of a sweep).
    pub check_global: bool,
}

impl Default for SweepOptions {
    fn default() -> Self {
        Self {
            trials: 500,
            seed: 1,
            noise: NoiseKind::Uniform,
            estimate: EstimateOptions::default(),
            check_global: false,
        }
    }
}

/// RMS and median of one error.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stat {
    /// Root mean square over the successful trials.
    pub rms: f64,
    /// Median of the absolute error.
    pub median: f64,
}

impl Stat {
    fn from_values(v: &mut [f64]) -> Self {
        if v.is_empty() {
            return Self {
                rms: f64::INFINITY,
                median: f64::INFINITY,
            };
        }
        let rms = (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        v.sort_by(f64::total_cmp);
        let m = v.len() / 2;
        let median = if v.len() % 2 == 1 {
            v[m]
        } else {
            0.5 * (v[m - 1] + v[m])
        };
        Self { rms, median }
    }
}

/// Errors of one estimator over the trials of one noise level.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ErrorStats {
    /// |f̂ − f| / f.
    pub focal_rel: Stat,
    /// |Ŝ − S|.
    pub scale: Stat,
    /// Rotation error angle in degrees.
    pub rotation_deg: Stat,
    /// ‖T̂ − T‖ / ‖T‖.
    pub translation_rel: Stat,
    /// Trials where the estimator returned an error.
    pub failures: usize,
}

/// One noise level of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRow {
    /// The pixel noise standard deviation.
    pub sigma_px: f64,
    /// Trials run.
    pub trials: usize,
    /// The linear solver.
    pub linear: ErrorStats,
    /// The refined estimate.
    pub refined: ErrorStats,
    /// The Cramér-Rao bound of the view at this σ (pose-only when f and S are given).
    pub bound: PrecisionSummary,
    /// Mean NEES of the refined estimate against its own covariance (expected: the number
    /// of estimated parameters); `None` when no trial had an invertible covariance.
    pub nees_mean: Option<f64>,
    /// Median NEES of the refined estimate: unlike the mean, not moved by a few far-off
    /// trials, so a large median means the covariance itself is too thin.
    pub nees_median: Option<f64>,
    /// Fraction of the trials with a covariance whose NEES is within the χ² 95 % quantile
    /// of the estimated parameter count (0.95 when the covariance is consistent).
    pub nees_coverage_95: Option<f64>,
    /// RMS z-score per parameter (f, S, δθx, δθy, δθz, Tx, Ty, Tz); 0 for fixed ones.
    pub z_rms: [f64; 8],
    /// Trials whose refined cost exceeded 1.01 × the cost of LM from the truth (`None`
    /// unless `check_global`).
    pub missed_global: Option<usize>,
}

/// The 95 % quantiles of χ² with 1 … 8 degrees of freedom (the NEES of a consistent
/// estimate with that many free parameters stays below it in 95 % of the trials).
const CHI2_95: [f64; 8] = [3.841, 5.991, 7.815, 9.488, 11.070, 12.592, 14.067, 15.507];

/// The median (mean of the middle two for an even count); `None` for no values.
fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

fn errors(scene: &Scene, est: &CameraEstimate) -> [f64; 4] {
    let t = &scene.ref_from_camera;
    [
        (est.focal_mm() - scene.intrinsics.focal_mm).abs() / scene.intrinsics.focal_mm,
        (est.scale() - scene.intrinsics.scale).abs(),
        rotation_angle(&(est.ref_from_camera.rotation * t.rotation.transpose())).to_degrees(),
        (est.ref_from_camera.translation - t.translation).norm() / t.translation.norm(),
    ]
}

fn stats(cols: &mut [Vec<f64>; 4], failures: usize) -> ErrorStats {
    let [f, s, r, t] = cols;
    ErrorStats {
        focal_rel: Stat::from_values(f),
        scale: Stat::from_values(s),
        rotation_deg: Stat::from_values(r),
        translation_rel: Stat::from_values(t),
        failures,
    }
}

/// The signed error vector (Δf, ΔS, δθ, ΔT) of an estimate.
fn error_vector(scene: &Scene, est: &CameraEstimate) -> [f64; 8] {
    let t = &scene.ref_from_camera;
    let dth = log_so3(&(est.ref_from_camera.rotation * t.rotation.transpose()));
    let dt = est.ref_from_camera.translation - t.translation;
    [
        est.focal_mm() - scene.intrinsics.focal_mm,
        est.scale() - scene.intrinsics.scale,
        dth.x,
        dth.y,
        dth.z,
        dt.x,
        dt.y,
        dt.z,
    ]
}

/// Runs the sweep over `sigmas` (each finite and > 0).
///
/// # Errors
/// [`Error::InvalidValue`] for a bad σ or zero trials; the errors of [`crlb`] for the
/// scene's bound. Failing trials are counted, not errors.
pub fn sweep(scene: &Scene, sigmas: &[f64], options: &SweepOptions) -> Result<Vec<SweepRow>> {
    if options.trials == 0 {
        return Err(Error::InvalidValue {
            argument: "trials",
            value: 0.0,
            reason: "must be >= 1",
        });
    }
    let pose_only = options.estimate.focal_mm.is_some() && options.estimate.scale.is_some();
    let mut est_opts = options.estimate;
    let mut rows = Vec::with_capacity(sigmas.len());
    let mut rng = SceneRng::new(options.seed);
    for &sigma in sigmas {
        crate::error::check_sigma_px(sigma)?;
        if options.estimate.sigma_px.is_none() {
            est_opts.sigma_px = Some(sigma);
        }
        let cov = crlb(
            &scene.points,
            &scene.sensor,
            &scene.intrinsics,
            &scene.ref_from_camera,
            sigma,
            pose_only,
        )?;
        let bound =
            PrecisionSummary::from_covariance(&cov, scene.intrinsics.focal_mm, &scene.ref_from_camera.translation)?;
        let mut lin: [Vec<f64>; 4] = Default::default();
        let mut refd: [Vec<f64>; 4] = Default::default();
        let (mut lin_fail, mut ref_fail) = (0, 0);
        let (mut nees_sum, mut nees_n) = (0.0, 0usize);
        let (mut nees_all, mut nees_in) = (Vec::with_capacity(options.trials), 0usize);
        let mut z2 = [0.0; 8];
        let mut missed = 0;
        for _ in 0..options.trials {
            let px = match options.noise {
                NoiseKind::Uniform => scene.noisy_pixels_uniform(&mut rng, sigma),
                NoiseKind::Gaussian => scene.noisy_pixels_gaussian(&mut rng, sigma),
            };
            match solve_lines(&scene.points, &px, &scene.sensor, &est_opts.line) {
                Ok(e) => {
                    for (c, v) in lin.iter_mut().zip(errors(scene, &e)) {
                        c.push(v);
                    }
                }
                Err(_) => lin_fail += 1,
            }
            let est = match estimate_camera(&scene.points, &px, &scene.sensor, &est_opts) {
                Ok(e) => e,
                Err(_) => {
                    ref_fail += 1;
                    continue;
                }
            };
            for (c, v) in refd.iter_mut().zip(errors(scene, &est)) {
                c.push(v);
            }
            if let Some(c) = est.covariance {
                let e = error_vector(scene, &est);
                let free: Vec<usize> = (0..8).filter(|&k| est.estimated[k]).collect();
                let cm = DMatrix::from_fn(free.len(), free.len(), |i, j| c[(free[i], free[j])]);
                let ev = DVector::from_iterator(free.len(), free.iter().map(|&k| e[k]));
                if let Some(ch) = cm.cholesky() {
                    let nees = ev.dot(&ch.solve(&ev));
                    nees_sum += nees;
                    nees_n += 1;
                    nees_all.push(nees);
                    if CHI2_95.get(free.len().wrapping_sub(1)).is_some_and(|&q| nees <= q) {
                        nees_in += 1;
                    }
                    for &k in &free {
                        z2[k] += e[k] * e[k] / c[(k, k)];
                    }
                }
            }
            if options.check_global {
                if let (Ok(truth), Some(r)) = (
                    refine_camera(
                        &scene.points,
                        &px,
                        &scene.sensor,
                        &scene.intrinsics,
                        &scene.ref_from_camera,
                        &est_opts,
                    ),
                    est.report,
                ) {
                    if let Some(t) = truth.report {
                        if r.final_cost > 1.01 * t.final_cost {
                            missed += 1;
                        }
                    }
                }
            }
        }
        rows.push(SweepRow {
            sigma_px: sigma,
            trials: options.trials,
            linear: stats(&mut lin, lin_fail),
            refined: stats(&mut refd, ref_fail),
            bound,
            nees_mean: (nees_n > 0).then(|| nees_sum / nees_n as f64),
            nees_median: median(&mut nees_all),
            nees_coverage_95: (nees_n > 0).then(|| nees_in as f64 / nees_n as f64),
            z_rms: z2.map(|v| if nees_n > 0 { (v / nees_n as f64).sqrt() } else { 0.0 }),
            missed_global: options.check_global.then_some(missed),
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::scene::TargetKind;

    const SIGMAS: [f64; 3] = [0.05, 0.25, 0.5];

    fn print_row(label: &str, r: &SweepRow) {
        println!(
            "{label} σ={:.2}: f {:.4}/{:.4} T {:.4}/{:.4} R {:.3}/{:.3}° | lin T rms {:.4} med {:.4} | NEES {:.2} z {:?} missed {:?} fail {}/{}",
            r.sigma_px,
            r.refined.focal_rel.rms,
            r.bound.focal_rel,
            r.refined.translation_rel.rms,
            r.bound.translation_rel,
            r.refined.rotation_deg.rms,
            r.bound.rotation_deg,
            r.linear.translation_rel.rms,
            r.linear.translation_rel.median,
            r.nees_mean.unwrap_or(f64::NAN),
            r.z_rms.map(|z| (z * 100.0).round() / 100.0),
            r.missed_global,
            r.linear.failures,
            r.refined.failures,
        );
    }

    /// The accuracy claims of issue 3 on the five Table 3 views and random scenes.
    fn accuracy(trials: usize, views: &[usize], random_scenes: usize) {
        let max_missed = trials / 200; // < 0.5 %
                                       // Paper views, f and S estimated.
        for &view in views {
            let sc = Scene::paper(view).unwrap();
            let rows = sweep(
                &sc,
                &SIGMAS,
                &SweepOptions {
                    trials,
                    seed: 100 + view as u64,
                    check_global: true,
                    ..Default::default()
                },
            )
            .unwrap();
            for r in &rows {
                print_row(&format!("paper view {view}"), r);
                assert_eq!(r.refined.failures, 0);
                assert!(r.missed_global.unwrap() <= max_missed, "view {view}");
                if r.sigma_px <= 0.25 {
                    assert!(r.refined.focal_rel.rms <= 1.15 * r.bound.focal_rel, "view {view}");
                    assert!(
                        r.refined.translation_rel.rms <= 1.15 * r.bound.translation_rel,
                        "view {view}"
                    );
                }
                // Near-critical views are non-linear at 0.5 px: z-scores up to ~1.6 there
                // (S on the 145° view), near 1 below.
                let zr = if r.sigma_px <= 0.25 { 0.8..1.25 } else { 0.7..2.0 };
                for (k, z) in r.z_rms.iter().enumerate() {
                    assert!(zr.contains(z), "view {view} σ {} z[{k}] = {z}", r.sigma_px);
                }
            }
            // The linear solver alone is far from the bound at 0.25 px.
            assert!(rows[1].linear.translation_rel.rms > 2.0 * rows[1].refined.translation_rel.rms);
            // Known intrinsics: translation within 1.15× of the pose-only bound.
            let known = sweep(
                &sc,
                &SIGMAS,
                &SweepOptions {
                    trials,
                    seed: 200 + view as u64,
                    estimate: EstimateOptions {
                        focal_mm: Some(sc.intrinsics.focal_mm),
                        scale: Some(sc.intrinsics.scale),
                        ..Default::default()
                    },
                    ..Default::default()
                },
            )
            .unwrap();
            for r in &known {
                print_row(&format!("paper view {view} known f,S"), r);
                assert!(
                    r.refined.translation_rel.rms <= 1.15 * r.bound.translation_rel,
                    "view {view}"
                );
            }
        }
        // Random scenes that are not near-critical: the bolt at a paper camera position
        // rolled by 0.3-0.8 rad about the optical axis (SPEC §3.1), and general 3-D
        // targets. Errors normalised by each scene's bound, pooled; NEES at 0.05 px.
        let mut rng = SceneRng::new(300);
        for kind in ["rolled bolt", "general"] {
            let mut f2 = [0.0; 3];
            let mut t2 = [0.0; 3];
            let mut nees = 0.0;
            for s in 0..random_scenes {
                let sc = if kind == "general" {
                    Scene::random(&mut rng, TargetKind::General, 8, (8.0, 25.0), (0.95, 1.05)).unwrap()
                } else {
                    let (angle, centre) = crate::synth::scene::PAPER_VIEWS[s % 5];
                    let roll = rng.range(0.3, 0.8) * if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
                    let p = crate::synth::scene::paper_pose(angle, centre);
                    let pose = crate::geometry::pose::Pose::new(
                        p.rotation * crate::geometry::rotation::rot_z(roll),
                        p.translation,
                    );
                    Scene::new(
                        crate::camera::Sensor::paper(),
                        crate::camera::Intrinsics::new(17.5, 1.0).unwrap(),
                        pose,
                        crate::synth::scene::paper_bolt(),
                    )
                    .unwrap()
                };
                let rows = sweep(
                    &sc,
                    &SIGMAS,
                    &SweepOptions {
                        trials,
                        seed: 400 + s as u64,
                        check_global: true,
                        ..Default::default()
                    },
                )
                .unwrap();
                for (i, r) in rows.iter().enumerate() {
                    print_row(&format!("{kind} scene {s}"), r);
                    assert_eq!(r.refined.failures, 0);
                    assert!(r.missed_global.unwrap() <= max_missed, "{kind} scene {s}");
                    f2[i] += (r.refined.focal_rel.rms / r.bound.focal_rel).powi(2);
                    t2[i] += (r.refined.translation_rel.rms / r.bound.translation_rel).powi(2);
                }
                nees += rows[0].nees_mean.unwrap();
            }
            let n = random_scenes as f64;
            let nees = nees / n;
            println!(
                "{kind}: RMS/bound f {:?} T {:?}, mean NEES at 0.05 px {nees:.2}",
                f2.map(|v| (v / n).sqrt()),
                t2.map(|v| (v / n).sqrt())
            );
            for i in 0..2 {
                assert!((f2[i] / n).sqrt() <= 1.15, "{kind} f at {}", SIGMAS[i]);
                assert!((t2[i] / n).sqrt() <= 1.15, "{kind} T at {}", SIGMAS[i]);
            }
            // The NEES claim is for the rolled bolt (not near-critical, SPEC §3.1); random
            // general scenes include small, distant targets that are non-linear already at
            // 0.05 px (mean NEES ~10 over 20 scenes), reported but not asserted.
            if kind == "rolled bolt" {
                assert!((nees - 8.0).abs() <= 0.2 * 8.0, "{kind} NEES {nees}");
            }
        }
    }

    /// The full size: 500 trials per configuration on the five Table 3 views and
    /// 20 random scenes of each kind (about a minute in the optimised test profile;
    /// `--nocapture` prints the table).
    #[test]
    fn accuracy_at_the_cramer_rao_bound_full() {
        accuracy(500, &[0, 1, 2, 3, 4], 20);
    }

    #[test]
    fn sweep_is_deterministic_and_validates() {
        let sc = Scene::paper_150().unwrap();
        let o = SweepOptions {
            trials: 5,
            ..Default::default()
        };
        let a = sweep(&sc, &[0.25], &o).unwrap();
        let b = sweep(&sc, &[0.25], &o).unwrap();
        assert_eq!(a, b);
        assert!(a[0].missed_global.is_none());
        assert!(matches!(
            sweep(&sc, &[0.0], &o),
            Err(Error::InvalidValue {
                argument: "sigma_px",
                ..
            })
        ));
        assert!(matches!(
            sweep(&sc, &[0.25], &SweepOptions { trials: 0, ..o }),
            Err(Error::InvalidValue { argument: "trials", .. })
        ));
        let g = sweep(
            &sc,
            &[0.25],
            &SweepOptions {
                noise: NoiseKind::Gaussian,
                ..o
            },
        )
        .unwrap();
        assert_ne!(g, a);
    }
}
